//! The text tables a script names: control/check points, images, image points and prior EO,
//! one record a line; their record types, the standalone readers (`read_object_points`, …)
//! and the duplicate checks.

use std::collections::HashMap;
use std::path::Path;

use super::columns::{
    eo_format, sigma_span, table_format, AngleUnit, Col, TableFormat, IMAGE_COLUMNS,
    IMAGE_POINT_COLUMNS, OBJECT_COLUMNS,
};
use crate::text::{
    is_blank_or_comment, number, numbered_lines, parse_error, positive, read_text, show,
    split_record, unsigned,
};
use crate::IoError;

/// A control or check point: one record of a control-point table.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectPoint {
    pub id: u64,
    /// The `label` column, if the format has one.
    pub label: Option<String>,
    /// x, y, z in project units (`<meta><project_unit>`, m), as in the file.
    pub pos: [f64; 3],
    /// σ of x, y, z in project units; `None` where the format has no σ for that coordinate
    /// (a fixed coordinate in DBAT).
    pub sigma: [Option<f64>; 3],
    /// Index into [`DbatScript::sources`](super::DbatScript::sources) (0 for [`read_object_points`]).
    pub source: usize,
    /// 1-based line in that file.
    pub line: usize,
}

/// One record of the images table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    pub id: u64,
    /// The `label` column, or (as in DBAT) the last component of `path`.
    pub label: String,
    /// The path as in the table.
    pub path: String,
    /// `path` after substitution and prefixing with the image base directory; may contain
    /// `$DBAT`. The image files are not needed and not opened.
    pub resolved_path: String,
    pub source: usize,
    pub line: usize,
}

/// One measured image point (one observation of a point in an image).
#[derive(Debug, Clone, PartialEq)]
pub struct ImagePoint {
    /// The `im` column: an image id of [`DbatScript::images`](super::DbatScript::images).
    pub image_id: u64,
    /// The `id` column: a control, check or tie point id.
    pub point_id: u64,
    /// Pixels as in the file (top-left origin, y down; see the module docs).
    pub x_px: f64,
    pub y_px: f64,
    /// σ of x and y in pixels: from the table, replaced by the `sxy`/`sx`/`sy` attribute of
    /// the `<file>` element if present; `None` if neither gives one.
    pub sigma_px: [Option<f64>; 2],
    pub source: usize,
    pub line: usize,
}

/// One record of a prior-EO table (camera-station priors).
#[derive(Debug, Clone, PartialEq)]
pub struct PriorEo {
    /// The image id (`id` column).
    pub id: Option<u64>,
    /// The `label` column (orient extension, e.g. an image file name).
    pub label: Option<String>,
    /// Camera position in project units, if the format has x, y, z.
    pub position: Option<[f64; 3]>,
    pub sigma_position: [Option<f64>; 3],
    /// ω, φ, κ in [`DbatScript::prior_eo_angle_unit`](super::DbatScript::prior_eo_angle_unit), if the format has them.
    pub angles_omega_phi_kappa: Option<[f64; 3]>,
    pub sigma_angles: [Option<f64>; 3],
    pub source: usize,
    pub line: usize,
}

/// Reads a control/check-point table with a DBAT `format` string (e.g. `id,label,x,y,z,sxyz`).
/// A bad format is [`IoError::Invalid`] with field `format`.
pub fn read_object_points(path: &Path, format: &str) -> Result<Vec<ObjectPoint>, IoError> {
    let file = path.display().to_string();
    let cols = table_format(format, OBJECT_COLUMNS, &["id", "x", "y", "z"])
        .map_err(|m| invalid_format(&file, m))?;
    let text = read_text(path)?;
    let points = object_points(&text, &file, &cols, 0)?;
    check_unique_ids(&points, |p| (p.id, p.line), &file)?;
    Ok(points)
}

/// Reads an images table with a DBAT `format` string (e.g. `id,path`); paths are kept as
/// written (`resolved_path` = `path`).
pub fn read_images(path: &Path, format: &str) -> Result<Vec<Image>, IoError> {
    let file = path.display().to_string();
    let cols = table_format(format, IMAGE_COLUMNS, &["id", "path"])
        .map_err(|m| invalid_format(&file, m))?;
    let text = read_text(path)?;
    let images = images(&text, &file, &cols, 0, &|p: &str| p.to_owned())?;
    check_unique_ids(&images, |i| (i.id, i.line), &file)?;
    Ok(images)
}

/// Reads an image-point table with a DBAT `format` string (e.g. `im,id,x,y,sxy`).
pub fn read_image_points(path: &Path, format: &str) -> Result<Vec<ImagePoint>, IoError> {
    let file = path.display().to_string();
    let cols = table_format(format, IMAGE_POINT_COLUMNS, &["id", "im", "x", "y"])
        .map_err(|m| invalid_format(&file, m))?;
    let text = read_text(path)?;
    let points = image_points(&text, &file, &cols, 0)?;
    check_unique_observations(&points, &|_| file.clone())?;
    Ok(points)
}

/// Reads a prior-EO table with a DBAT `format` string (e.g. `id,x,y,z,sxyz`, or
/// `label,x,y,z,sxyz` for `fake-camera-positions.txt`). Angles are kept as given; a format with
/// angles needs `angle_unit`, as in DBAT.
pub fn read_prior_eo(
    path: &Path,
    format: &str,
    angle_unit: Option<AngleUnit>,
) -> Result<Vec<PriorEo>, IoError> {
    let file = path.display().to_string();
    let cols = eo_format(format, angle_unit).map_err(|m| invalid_format(&file, m))?;
    let text = read_text(path)?;
    prior_eo(&text, &file, &cols, 0)
}

fn invalid_format(file: &str, message: String) -> IoError {
    IoError::Invalid {
        file: file.to_owned(),
        field: "format".to_owned(),
        message,
    }
}

/// Calls `row` with the fields of every data line, after checking their number.
pub(super) fn for_each_record(
    text: &str,
    file: &str,
    format: &TableFormat,
    mut row: impl FnMut(usize, &[&str]) -> Result<(), IoError>,
) -> Result<(), IoError> {
    for (line, content) in numbered_lines(text) {
        if is_blank_or_comment(content) {
            continue;
        }
        let fields = split_record(content);
        if fields.len() != format.cols.len() {
            return Err(parse_error(
                file,
                line,
                "record",
                format!(
                    "expected {} values (format `{}`), found {}",
                    format.cols.len(),
                    show(&format.text),
                    fields.len()
                ),
            ));
        }
        row(line, &fields)?;
    }
    Ok(())
}

pub(super) fn object_points(
    text: &str,
    file: &str,
    format: &TableFormat,
    source: usize,
) -> Result<Vec<ObjectPoint>, IoError> {
    let mut points = Vec::new();
    for_each_record(text, file, format, |line, fields| {
        let mut p = ObjectPoint {
            id: 0,
            label: None,
            pos: [0.0; 3],
            sigma: [None; 3],
            source,
            line,
        };
        for ((col, name), field) in format.cols.iter().zip(&format.names).zip(fields) {
            match col {
                Col::Id => p.id = unsigned(file, line, name, field)?,
                Col::Label => p.label = Some((*field).to_owned()),
                Col::X => p.pos[0] = number(file, line, name, field)?,
                Col::Y => p.pos[1] = number(file, line, name, field)?,
                Col::Z => p.pos[2] = number(file, line, name, field)?,
                c => {
                    if let Some((first, n)) = sigma_span(*c) {
                        let s = positive(file, line, name, field)?;
                        p.sigma[first..first + n].fill(Some(s));
                    }
                }
            }
        }
        points.push(p);
        Ok(())
    })?;
    Ok(points)
}

pub(super) fn images(
    text: &str,
    file: &str,
    format: &TableFormat,
    source: usize,
    resolve: &dyn Fn(&str) -> String,
) -> Result<Vec<Image>, IoError> {
    let mut images = Vec::new();
    for_each_record(text, file, format, |line, fields| {
        let mut id = 0;
        let mut label = None;
        let mut path = String::new();
        for ((col, name), field) in format.cols.iter().zip(&format.names).zip(fields) {
            match col {
                Col::Id => id = unsigned(file, line, name, field)?,
                Col::Label => label = Some((*field).to_owned()),
                Col::Path => {
                    if field.is_empty() {
                        return Err(parse_error(file, line, name, "empty image path"));
                    }
                    path = (*field).to_owned();
                }
                _ => {}
            }
        }
        let label = label.unwrap_or_else(|| {
            path.rsplit(['/', '\\'])
                .next()
                .unwrap_or(path.as_str())
                .to_owned()
        });
        images.push(Image {
            id,
            label,
            resolved_path: resolve(&path),
            path,
            source,
            line,
        });
        Ok(())
    })?;
    Ok(images)
}

pub(super) fn image_points(
    text: &str,
    file: &str,
    format: &TableFormat,
    source: usize,
) -> Result<Vec<ImagePoint>, IoError> {
    let mut points = Vec::new();
    for_each_record(text, file, format, |line, fields| {
        let mut p = ImagePoint {
            image_id: 0,
            point_id: 0,
            x_px: 0.0,
            y_px: 0.0,
            sigma_px: [None; 2],
            source,
            line,
        };
        for ((col, name), field) in format.cols.iter().zip(&format.names).zip(fields) {
            match col {
                Col::Id => p.point_id = unsigned(file, line, name, field)?,
                Col::Im => p.image_id = unsigned(file, line, name, field)?,
                Col::X => p.x_px = number(file, line, name, field)?,
                Col::Y => p.y_px = number(file, line, name, field)?,
                c => {
                    if let Some((first, n)) = sigma_span(*c) {
                        let s = positive(file, line, name, field)?;
                        p.sigma_px[first..first + n].fill(Some(s));
                    }
                }
            }
        }
        points.push(p);
        Ok(())
    })?;
    Ok(points)
}

pub(super) fn prior_eo(
    text: &str,
    file: &str,
    format: &TableFormat,
    source: usize,
) -> Result<Vec<PriorEo>, IoError> {
    let has_position = format.has(Col::X);
    let has_angles = format.has(Col::Omega);
    let mut records = Vec::new();
    for_each_record(text, file, format, |line, fields| {
        let mut e = PriorEo {
            id: None,
            label: None,
            position: has_position.then_some([0.0; 3]),
            sigma_position: [None; 3],
            angles_omega_phi_kappa: has_angles.then_some([0.0; 3]),
            sigma_angles: [None; 3],
            source,
            line,
        };
        for ((col, name), field) in format.cols.iter().zip(&format.names).zip(fields) {
            let set = |slot: &mut Option<[f64; 3]>, i: usize| -> Result<(), IoError> {
                if let Some(v) = slot.as_mut() {
                    v[i] = number(file, line, name, field)?;
                }
                Ok(())
            };
            match col {
                Col::Id => e.id = Some(unsigned(file, line, name, field)?),
                Col::Label => e.label = Some((*field).to_owned()),
                Col::X => set(&mut e.position, 0)?,
                Col::Y => set(&mut e.position, 1)?,
                Col::Z => set(&mut e.position, 2)?,
                Col::Omega => set(&mut e.angles_omega_phi_kappa, 0)?,
                Col::Phi => set(&mut e.angles_omega_phi_kappa, 1)?,
                Col::Kappa => set(&mut e.angles_omega_phi_kappa, 2)?,
                c @ (Col::So | Col::Sp | Col::Sk | Col::Sang) => {
                    let (first, n) = sigma_span(*c).unwrap_or((0, 0));
                    let s = positive(file, line, name, field)?;
                    e.sigma_angles[first..first + n].fill(Some(s));
                }
                c => {
                    if let Some((first, n)) = sigma_span(*c) {
                        let s = positive(file, line, name, field)?;
                        e.sigma_position[first..first + n].fill(Some(s));
                    }
                }
            }
        }
        records.push(e);
        Ok(())
    })?;
    Ok(records)
}

/// Duplicate ids in one list: the error names the second record's line and the first's.
pub(super) fn check_unique_ids<T>(
    items: &[T],
    key: impl Fn(&T) -> (u64, usize),
    file: &str,
) -> Result<(), IoError> {
    let mut seen: HashMap<u64, usize> = HashMap::new();
    for item in items {
        let (id, line) = key(item);
        if let Some(first) = seen.insert(id, line) {
            return Err(parse_error(
                file,
                line,
                "id",
                format!("duplicate id {id} (first on line {first})"),
            ));
        }
    }
    Ok(())
}

/// Duplicate (image, point) pairs; `name` gives the file name of a source index.
pub(super) fn check_unique_observations(
    points: &[ImagePoint],
    name: &dyn Fn(usize) -> String,
) -> Result<(), IoError> {
    let mut seen: HashMap<(u64, u64), (usize, usize)> = HashMap::new();
    for p in points {
        if let Some((source, line)) = seen.insert((p.image_id, p.point_id), (p.source, p.line)) {
            return Err(parse_error(
                &name(p.source),
                p.line,
                "id",
                format!(
                    "point {} is measured twice in image {} (first at {}:{line})",
                    p.point_id,
                    p.image_id,
                    name(source)
                ),
            ));
        }
    }
    Ok(())
}
