//! The project as a whole: [`DbatScript`] and its bookkeeping ([`Meta`], the files read),
//! [`read_dbat_script`], and the `<document>` root that dispatches to the sections.

use std::path::{Path, PathBuf};

use roxmltree::Node;

use super::cameras::Camera;
use super::columns::AngleUnit;
use super::nodes::{elements, plain_text, tag, Ctx};
use super::operations::Operation;
use super::paths::ScriptDir;
use super::sources::SourceFile;
use super::tables::{Image, ImagePoint, ObjectPoint, PriorEo};
use crate::xml::{parse_xml, read_xml_text};
use crate::IoError;

/// A DBAT script project: the XML document and every table it names.
#[derive(Debug, Clone, PartialEq)]
pub struct DbatScript {
    /// The XML file, as given to [`read_dbat_script`].
    pub path: PathBuf,
    /// `dbat_script_version` of `<document>` (`1.0.0` in camcaldemo, `1.0` in sxb).
    pub script_version: Option<String>,
    pub meta: Meta,
    /// `base_dir` of `<input>`.
    pub base_dir: ScriptDir,
    /// Control points after the `<ctrl_pts>` filters, in file order.
    pub control_points: Vec<ObjectPoint>,
    /// Check points after the `<check_pts>` filters, in file order.
    pub check_points: Vec<ObjectPoint>,
    /// `image_base_dir` of `<images>` (the base directory if absent).
    pub image_base_dir: ScriptDir,
    pub images: Vec<Image>,
    /// Image points of every `<image_pts>` file, in file order.
    pub image_points: Vec<ImagePoint>,
    pub cameras: Vec<Camera>,
    /// Prior exterior orientations (`<prior_eo>`), empty if the script has none.
    pub prior_eo: Vec<PriorEo>,
    /// The `units` attribute of the `<prior_eo>` file: the unit of its angles.
    pub prior_eo_angle_unit: Option<AngleUnit>,
    /// The `<operations>` section, in order.
    pub operations: Vec<Operation>,
    /// Every file read besides the XML, in the order read; records point here with `source`.
    pub sources: Vec<SourceFile>,
}

/// The `<meta>` section: free-form bookkeeping.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Meta {
    /// `<name>`.
    pub name: Option<String>,
    /// `<project_unit>`: the unit of object-space coordinates (`m`).
    pub project_unit: Option<String>,
    /// Every child element (name included) as `(tag, text)`, in order; the text of nested
    /// elements (`version_history`) is joined, whitespace collapsed to single blanks.
    pub entries: Vec<(String, String)>,
}

/// Reads a DBAT script XML and every table it names (not the images). See the module docs for
/// the format, the conventions and the errors.
pub fn read_dbat_script(path: &Path) -> Result<DbatScript, IoError> {
    let file = path.display().to_string();
    let text = read_xml_text(path, &file)?;
    let doc = parse_xml(&text, &file)?;
    let here = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let ctx = Ctx {
        doc: &doc,
        file: &file,
        here: here.to_string_lossy().into_owned(),
    };
    ctx.script(path)
}

impl<'a, 'input> Ctx<'a, 'input> {
    pub(super) fn script(&self, path: &Path) -> Result<DbatScript, IoError> {
        let root = self.doc.root_element();
        if tag(root) != "document" {
            return Err(self.error(
                root,
                tag(root),
                format!(
                    "the root element is `<{}>`, expected `<document>`",
                    tag(root)
                ),
            ));
        }
        let mut meta = Meta::default();
        let mut input = None;
        let mut operations = Vec::new();
        for node in elements(root) {
            match tag(node) {
                "meta" => meta = self.meta(node),
                "input" => {
                    if input.is_some() {
                        return Err(self.error(node, "input", "a second `<input>` section"));
                    }
                    input = Some(self.input(node)?);
                }
                "operations" => operations.extend(self.operations(node)?),
                "output" => {}
                _ => {
                    return Err(self.unknown_element(
                        node,
                        "document",
                        &["meta", "input", "operations", "output", "c"],
                    ))
                }
            }
        }
        let Some(input) = input else {
            return Err(self.error(root, "input", "the document has no `<input>` section"));
        };
        let required = |part: &Option<_>, name: &str| -> Result<(), IoError> {
            match part {
                Some(_) => Ok(()),
                None => Err(self.error(
                    root,
                    format!("input/{name}"),
                    format!("the `<input>` section has no `<{name}>`"),
                )),
            }
        };
        required(&input.images.as_ref().map(|_| ()), "images")?;
        required(&input.image_points.as_ref().map(|_| ()), "image_pts")?;
        required(&input.cameras.as_ref().map(|_| ()), "cameras")?;
        let base_dir = input.base_dir.unwrap_or_else(|| self.resolve_dir(None));
        let image_base_dir = input.image_base_dir.unwrap_or_else(|| base_dir.clone());
        Ok(DbatScript {
            path: path.to_path_buf(),
            script_version: root.attribute("dbat_script_version").map(str::to_owned),
            meta,
            base_dir,
            control_points: input.control_points.unwrap_or_default(),
            check_points: input.check_points.unwrap_or_default(),
            image_base_dir,
            images: input.images.unwrap_or_default(),
            image_points: input.image_points.unwrap_or_default(),
            cameras: input.cameras.unwrap_or_default(),
            prior_eo: input.prior_eo.unwrap_or_default(),
            prior_eo_angle_unit: input.prior_eo_angle_unit,
            operations,
            sources: input.sources,
        })
    }

    pub(super) fn meta(&self, node: Node<'_, '_>) -> Meta {
        let mut meta = Meta::default();
        for child in elements(node) {
            let text = plain_text(child);
            match tag(child) {
                "name" => meta.name = Some(text.clone()),
                "project_unit" => meta.project_unit = Some(text.clone()),
                _ => {}
            }
            meta.entries.push((tag(child).to_owned(), text));
        }
        meta
    }
}
