//! The `<input>` section: its parts in document order (control and check points, images,
//! image points, prior EO, cameras), each `<file>` read with its `format` and σ attributes,
//! and the checks across files (duplicate ids, a point both control and check point).

use std::collections::HashMap;

use roxmltree::Node;

use super::cameras::Camera;
use super::columns::{
    eo_format, table_format, AngleUnit, TableFormat, IMAGE_COLUMNS, IMAGE_POINT_COLUMNS,
    OBJECT_COLUMNS,
};
use super::filters::FilterAction;
use super::nodes::{element_path, elements, tag, Ctx};
use super::paths::ScriptDir;
use super::sources::{SourceFile, SourceRole};
use super::tables::{
    check_unique_observations, image_points, images, object_points, prior_eo, Image, ImagePoint,
    ObjectPoint, PriorEo,
};
use crate::text::{parse_error, show};
use crate::IoError;

/// Collects the parts of `<input>` as they are read.
#[derive(Default)]
pub(super) struct InputParts {
    pub(super) base_dir: Option<ScriptDir>,
    pub(super) control_points: Option<Vec<ObjectPoint>>,
    pub(super) check_points: Option<Vec<ObjectPoint>>,
    pub(super) image_base_dir: Option<ScriptDir>,
    pub(super) images: Option<Vec<Image>>,
    pub(super) image_points: Option<Vec<ImagePoint>>,
    pub(super) cameras: Option<Vec<Camera>>,
    pub(super) prior_eo: Option<Vec<PriorEo>>,
    pub(super) prior_eo_angle_unit: Option<AngleUnit>,
    pub(super) sources: Vec<SourceFile>,
}

impl<'a, 'input> Ctx<'a, 'input> {
    pub(super) fn input(&self, node: Node<'_, '_>) -> Result<InputParts, IoError> {
        let mut parts = InputParts {
            base_dir: Some(self.resolve_dir(node.attribute("base_dir"))),
            ..InputParts::default()
        };
        // Sections are read in document order; the image base directory is only needed for
        // the images section itself.
        for child in elements(node) {
            let name = tag(child);
            let again = || self.error(child, element_path(child), format!("a second `<{name}>`"));
            match name {
                "ctrl_pts" | "check_pts" => {
                    let role = if name == "ctrl_pts" {
                        SourceRole::ControlPoints
                    } else {
                        SourceRole::CheckPoints
                    };
                    let slot = if role == SourceRole::ControlPoints {
                        &parts.control_points
                    } else {
                        &parts.check_points
                    };
                    if slot.is_some() {
                        return Err(again());
                    }
                    let base = parts
                        .base_dir
                        .as_ref()
                        .map(|d| d.resolved.clone())
                        .unwrap_or_default();
                    let points = self.point_section(child, role, &base, &mut parts.sources)?;
                    if role == SourceRole::ControlPoints {
                        parts.control_points = Some(points);
                    } else {
                        parts.check_points = Some(points);
                    }
                }
                "images" => {
                    if parts.images.is_some() {
                        return Err(again());
                    }
                    let base_dir = parts
                        .base_dir
                        .clone()
                        .unwrap_or_else(|| self.resolve_dir(None));
                    let image_base_dir = match child.attribute("image_base_dir") {
                        Some(raw) => self.resolve_dir(Some(raw)),
                        None => base_dir.clone(),
                    };
                    let images = self.images_section(
                        child,
                        &base_dir.resolved,
                        &image_base_dir.resolved,
                        &mut parts.sources,
                    )?;
                    parts.images = Some(images);
                    parts.image_base_dir = Some(image_base_dir);
                }
                "image_pts" => {
                    if parts.image_points.is_some() {
                        return Err(again());
                    }
                    let base = parts
                        .base_dir
                        .as_ref()
                        .map(|d| d.resolved.clone())
                        .unwrap_or_default();
                    parts.image_points =
                        Some(self.image_points_section(child, &base, &mut parts.sources)?);
                }
                "cameras" => {
                    if parts.cameras.is_some() {
                        return Err(again());
                    }
                    let base = parts
                        .base_dir
                        .as_ref()
                        .map(|d| d.resolved.clone())
                        .unwrap_or_default();
                    parts.cameras = Some(self.cameras_section(child, &base, &mut parts.sources)?);
                }
                "prior_eo" => {
                    if parts.prior_eo.is_some() {
                        return Err(again());
                    }
                    let base = parts
                        .base_dir
                        .as_ref()
                        .map(|d| d.resolved.clone())
                        .unwrap_or_default();
                    let (records, unit) =
                        self.prior_eo_section(child, &base, &mut parts.sources)?;
                    parts.prior_eo = Some(records);
                    parts.prior_eo_angle_unit = unit;
                }
                _ => {
                    return Err(self.unknown_element(
                        child,
                        "input",
                        &[
                            "ctrl_pts",
                            "check_pts",
                            "images",
                            "image_pts",
                            "prior_eo",
                            "cameras",
                            "c",
                        ],
                    ))
                }
            }
        }
        // A point may not be both a control and a check point (DBAT rejects it too).
        if let (Some(ctrl), Some(check)) = (&parts.control_points, &parts.check_points) {
            let ctrl_ids: HashMap<u64, &ObjectPoint> = ctrl.iter().map(|p| (p.id, p)).collect();
            for p in check {
                if let Some(c) = ctrl_ids.get(&p.id) {
                    let name = |s: usize| parts.sources[s].path.display().to_string();
                    return Err(parse_error(
                        &name(p.source),
                        p.line,
                        "id",
                        format!(
                            "point {} is both a check point and a control point (at {}:{})",
                            p.id,
                            name(c.source),
                            c.line
                        ),
                    ));
                }
            }
        }
        Ok(parts)
    }

    /// The `format` attribute of a `<file>`, parsed.
    pub(super) fn file_format(
        &self,
        file: Node<'_, '_>,
        parse: impl FnOnce(&str) -> Result<TableFormat, String>,
    ) -> Result<TableFormat, IoError> {
        let Some(format) = file.attribute("format") else {
            return Err(self.error(
                file,
                format!("{}/@format", element_path(file)),
                "the `<file>` element has no `format` attribute",
            ));
        };
        parse(format).map_err(|m| self.attr_error(file, "format", m))
    }

    pub(super) fn point_section(
        &self,
        node: Node<'_, '_>,
        role: SourceRole,
        base: &str,
        sources: &mut Vec<SourceFile>,
    ) -> Result<Vec<ObjectPoint>, IoError> {
        let mut points = Vec::new();
        let mut filters = Vec::new();
        let first_source = sources.len();
        for child in elements(node) {
            match tag(child) {
                "file" => {
                    let format = self.file_format(child, |f| {
                        table_format(f, OBJECT_COLUMNS, &["id", "x", "y", "z"])
                    })?;
                    let (raw, path, text) = self.read_named(child, base)?;
                    let source = sources.len();
                    let name = path.display().to_string();
                    points.extend(object_points(&text, &name, &format, source)?);
                    sources.push(self.source_file(child, role, raw, path));
                }
                "filter" => filters.push(self.filter(child)?),
                _ => return Err(self.unknown_element(child, tag(node), &["file", "filter", "c"])),
            }
        }
        if sources.len() == first_source {
            return Err(self.error(
                node,
                element_path(node),
                format!("`<{}>` names no `<file>`", tag(node)),
            ));
        }
        for filter in &filters {
            points.retain(|p| filter.ids.contains(&p.id) == (filter.action == FilterAction::Keep));
        }
        for source in &mut sources[first_source..] {
            source.filters = filters.clone();
        }
        check_unique_ids(&points, |p| Some((p.id, p.source, p.line)), sources)?;
        Ok(points)
    }

    pub(super) fn images_section(
        &self,
        node: Node<'_, '_>,
        base: &str,
        image_base: &str,
        sources: &mut Vec<SourceFile>,
    ) -> Result<Vec<Image>, IoError> {
        let mut all = Vec::new();
        for child in elements(node) {
            if tag(child) != "file" {
                return Err(self.unknown_element(child, "images", &["file", "c"]));
            }
            let format =
                self.file_format(child, |f| table_format(f, IMAGE_COLUMNS, &["id", "path"]))?;
            let (raw, path, text) = self.read_named(child, base)?;
            let source = sources.len();
            let name = path.display().to_string();
            let resolve = |p: &str| self.resolve_file(p, image_base);
            all.extend(images(&text, &name, &format, source, &resolve)?);
            sources.push(self.source_file(child, SourceRole::Images, raw, path));
        }
        if !elements(node).any(|c| tag(c) == "file") {
            return Err(self.error(node, element_path(node), "`<images>` names no `<file>`"));
        }
        check_unique_ids(&all, |i| Some((i.id, i.source, i.line)), sources)?;
        Ok(all)
    }

    pub(super) fn image_points_section(
        &self,
        node: Node<'_, '_>,
        base: &str,
        sources: &mut Vec<SourceFile>,
    ) -> Result<Vec<ImagePoint>, IoError> {
        let mut all = Vec::new();
        let mut any_file = false;
        for child in elements(node) {
            if tag(child) != "file" {
                return Err(self.unknown_element(child, "image_pts", &["file", "c"]));
            }
            any_file = true;
            let format = self.file_format(child, |f| {
                table_format(f, IMAGE_POINT_COLUMNS, &["id", "im", "x", "y"])
            })?;
            // σ attributes override the table (DBAT applies sxy, then sx, then sy).
            let mut sigma: [Option<f64>; 2] = [None; 2];
            for (attr, slots) in [("sxy", 0..2), ("sx", 0..1), ("sy", 1..2)] {
                if let Some(value) = child.attribute(attr) {
                    let s = match value.trim().parse::<f64>() {
                        Ok(s) if s.is_finite() && s > 0.0 => s,
                        Ok(_) => {
                            return Err(self.attr_error(
                                child,
                                attr,
                                format!("must be > 0, found `{}`", show(value)),
                            ))
                        }
                        Err(_) => {
                            return Err(self.attr_error(
                                child,
                                attr,
                                format!("expected a number, found `{}`", show(value)),
                            ))
                        }
                    };
                    sigma[slots].fill(Some(s));
                }
            }
            let (raw, path, text) = self.read_named(child, base)?;
            let source = sources.len();
            let name = path.display().to_string();
            let mut points = image_points(&text, &name, &format, source)?;
            for p in &mut points {
                for (slot, s) in p.sigma_px.iter_mut().zip(sigma) {
                    if s.is_some() {
                        *slot = s;
                    }
                }
            }
            all.extend(points);
            sources.push(self.source_file(child, SourceRole::ImagePoints, raw, path));
        }
        if !any_file {
            return Err(self.error(node, element_path(node), "`<image_pts>` names no `<file>`"));
        }
        let names: Vec<String> = sources
            .iter()
            .map(|s| s.path.display().to_string())
            .collect();
        check_unique_observations(&all, &|s| names.get(s).cloned().unwrap_or_default())?;
        Ok(all)
    }

    pub(super) fn prior_eo_section(
        &self,
        node: Node<'_, '_>,
        base: &str,
        sources: &mut Vec<SourceFile>,
    ) -> Result<(Vec<PriorEo>, Option<AngleUnit>), IoError> {
        let mut all = Vec::new();
        let mut unit = None;
        let mut any_file = false;
        for child in elements(node) {
            if tag(child) != "file" {
                return Err(self.unknown_element(child, "prior_eo", &["file", "c"]));
            }
            any_file = true;
            let file_unit = match child.attribute("units").map(str::trim) {
                None => None,
                Some("radian") => Some(AngleUnit::Radian),
                Some("degrees") => Some(AngleUnit::Degrees),
                Some("gon") => Some(AngleUnit::Gon),
                Some(other) => {
                    return Err(self.attr_error(
                        child,
                        "units",
                        format!(
                            "unknown angle unit `{}` (known: radian, degrees, gon)",
                            show(other)
                        ),
                    ))
                }
            };
            if unit.is_some() && file_unit.is_some() && unit != file_unit {
                return Err(self.attr_error(
                    child,
                    "units",
                    "differs from an earlier `<file>` of `<prior_eo>`",
                ));
            }
            unit = unit.or(file_unit);
            let format = self.file_format(child, |f| eo_format(f, file_unit))?;
            let (raw, path, text) = self.read_named(child, base)?;
            let source = sources.len();
            let name = path.display().to_string();
            all.extend(prior_eo(&text, &name, &format, source)?);
            sources.push(self.source_file(child, SourceRole::PriorEo, raw, path));
        }
        if !any_file {
            return Err(self.error(node, element_path(node), "`<prior_eo>` names no `<file>`"));
        }
        check_unique_ids(&all, |e| e.id.map(|id| (id, e.source, e.line)), sources)?;
        Ok((all, unit))
    }
}

/// Duplicate ids across the files of one section: `key` gives a record's (id, source, line), or
/// `None` for a record without id. The error names the second record's file and line and the
/// first's.
fn check_unique_ids<T>(
    items: &[T],
    key: impl Fn(&T) -> Option<(u64, usize, usize)>,
    sources: &[SourceFile],
) -> Result<(), IoError> {
    let mut seen: HashMap<u64, (usize, usize)> = HashMap::new();
    for (id, item_source, item_line) in items.iter().filter_map(key) {
        if let Some((source, line)) = seen.insert(id, (item_source, item_line)) {
            let name = |s: usize| sources[s].path.display().to_string();
            return Err(parse_error(
                &name(item_source),
                item_line,
                "id",
                format!("duplicate id {id} (first at {}:{line})", name(source)),
            ));
        }
    }
    Ok(())
}
