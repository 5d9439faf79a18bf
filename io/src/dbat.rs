//! DBAT script projects: the XML documents of the Damped Bundle Adjustment Toolbox (Börlin &
//! Grussenmeyer, <https://github.com/niclasborlin/dbat>, `data/script/*/*.xml`) and every
//! table they name.
//!
//! [`read_dbat_script`] returns a [`DbatScript`]: plain data that mirrors the files, with no
//! adjustment logic and no unit conversion. The lead that maps it onto the bundle adjustment
//! reads the conventions below.
//!
//! # The XML document
//!
//! ```text
//! <document dbat_script_version="1.0.0">
//!   <meta> name, date, author, project_unit, purpose, … (free form) </meta>
//!   <input base_dir="$HERE">
//!     <ctrl_pts>  <file format="id,label,x,y,z">reference/camcal-fixed.txt</file>
//!                 <filter id="351,410">remove</filter> (0 or more) </ctrl_pts>
//!     <check_pts> same as ctrl_pts </check_pts>
//!     <images image_base_dir="$DBAT"> <file format="id,path">images/images.txt</file> </images>
//!     <image_pts> <file format="im,id,x,y,sxy" sxy="0.5">…</file> (1 or more) </image_pts>
//!     <prior_eo>  <file format="id,x,y,z,sxyz" units="degrees">…</file> </prior_eo>
//!     <cameras>   <camera> id, name, unit, sensor, image, aspect, focal, cc, pp, model,
//!                          nK, nP, K, P, skew, all, calibrated, … </camera>
//!                 or <file>camera.xml</file> (a `dbat_camera_version` document) </cameras>
//!   </input>
//!   <operations> <operation …>…</operation> (in order) </operations>
//!   <output> … (not read) </output>
//! </document>
//! ```
//!
//! `<c>` elements are DBAT's comments (it does not support `<!-- -->`) and are ignored
//! everywhere, whatever they contain. An unknown element inside `<document>`, `<input>` or one
//! of its sections is an error (as in DBAT, which rejects unknown fields); an unknown
//! *operation* is kept as [`OperationKind::Other`].
//!
//! # Paths
//!
//! `$HERE` is replaced by the folder of the XML file (as the caller named it, not
//! canonicalised), `$HOME` by the environment's `HOME`; `$DBAT` (the DBAT installation folder)
//! is left as it is. A path is absolute if it starts with `/`, `\` or a drive letter and colon
//! (`X:`), as in DBAT; otherwise the section's base directory is prepended: `base_dir` of
//! `<input>` (the XML's folder if absent or relative) for every `<file>`, and for the image
//! paths *inside* the images table `image_base_dir` of `<images>` (default: the base
//! directory). Image files are never opened, so their paths stay strings
//! ([`Image::resolved_path`], e.g. `$DBAT/data/dbat/images/cam/P8250021.JPG`); a table that
//! must be read but whose path still contains `$DBAT` is an error.
//!
//! # Tables
//!
//! Every named table is text with one record a line; blank lines and lines whose first
//! non-blank character is `#` are comments. A line with a comma is split at commas (fields
//! trimmed, so a label or path may contain blanks); a line without one at whitespace. LF, CRLF
//! and CR CR LF line ends are accepted. The `format` attribute names the columns, in order,
//! separated by commas (whitespace ignored); each line must have exactly that many fields. The
//! column names are DBAT's:
//!
//! | table | columns | required |
//! |---|---|---|
//! | control / check points | `id`, `label`, `x`, `y`, `z`, `sx`, `sy`, `sz`, `sxy` (= sx, sy), `sxyz` (= sx, sy, sz), `dummy`/`ignored` | `id`, `x`, `y`, `z` |
//! | images | `id`, `label`, `path`, `dummy`/`ignored` | `id`, `path` |
//! | image points | `id` (point), `im` (image), `x`, `y`, `sx`, `sy`, `sxy`, `ignored`/`dummy` | `id`, `im`, `x`, `y` |
//! | prior EO | `id`, `label` (an orient extension), `x`, `y`, `z`, `sx`, `sy`, `sz`, `sxy`, `sxyz`, `omega`, `phi`, `kappa`, `so`, `sp`, `sk`, `sang` (= so, sp, sk), `ignored`/`dummy` | `id` or `label` |
//!
//! An unknown column name is an error naming it; so is a column that sets a value another
//! column already sets (`sx,sxy`). Ids and image numbers are non-negative integers; every other
//! numeric field is a finite number; every standard deviation, in a table or in an `sxy`/`sx`/
//! `sy` attribute, must be > 0 (a fixed control point is one *without* σ columns, as in
//! `camcal-fixed.txt`; DBAT's own default σ = 0 means "fixed").
//!
//! # Units and conventions, as found in the DBAT files
//!
//! * **Object space** (control, check points, prior camera positions): project units, named by
//!   `<meta><project_unit>` (`m` in both shipped projects). Values are kept as in the file.
//! * **Image points**: pixels, as in the file. The camcal measurements are the same numbers as
//!   PhotoModeler's marked points (see [`crate::photomodeler`]), whose convention was verified
//!   by re-projecting PhotoModeler's own orientation: **origin at the top-left corner of the
//!   image, x to the right (columns), y down (rows)**; re-projection residuals are below 1 px
//!   on both camcal and sxb. Whether integer coordinates are pixel centres or pixel corners is
//!   stated neither by DBAT nor by the files, and a half-pixel shift cannot be seen at that
//!   accuracy: **uncertain**.
//! * **σ of image points**: pixels (`sxy` 0.1 in camcal; in sxb the XML overrides with
//!   `sxy="0.5"` for `markpts.txt` and `sxy="1.0"` for `smartpts.txt`, which have no σ
//!   column). An attribute σ replaces a table σ, as in DBAT.
//! * **Cameras**: `sensor`, `focal`, `cc`, `pp` are in the camera's `unit` (`mm` in both).
//!   `sensor` is `width,height` where the width may be `auto` (computed by DBAT from the height,
//!   the image size and `aspect`: square pixels for `aspect` 1); `image` is `width,height` in
//!   pixels. The principal point `pp` appears to be measured like PhotoModeler's (from the
//!   top-left corner of the sensor, y down): DBAT's camcal result (3.615, 2.613 mm) matches
//!   PhotoModeler's (3.617, 2.613 mm) and sxb's (26.577, 38.811 mm) is near the centre of its
//!   53.148 × 77.976 mm sensor; DBAT does not state it: **uncertain**. The sign convention of
//!   `K` and `P` belongs to DBAT's `model` (3 in both) and is not interpreted here.
//! * **Prior EO angles**: ω, φ, κ in the unit of the `units` attribute (`radian`, `degrees`,
//!   `gon`), kept as given; DBAT rejects angles without a unit, and so does this reader.
//!
//! # Check points in sxb
//!
//! `sxb.xml` loads the *same* file `reference/sxb-control.txt` (16 points) twice: under
//! `<ctrl_pts>` with `<filter id="351,410">remove</filter>` and under `<check_pts>` with
//! `<filter id="351,410">keep</filter>`. Filters are applied here as DBAT applies them, in
//! order, so [`DbatScript::control_points`] has 14 points and [`DbatScript::check_points`]
//! the two points 351 and 410; the filters are kept in [`SourceFile::filters`]. A point that
//! ends up both a control and a check point is an error (as in DBAT). Neither shipped script
//! has a `<prior_eo>`: sxb's camera-position priors of the paper (`fake-camera-positions.txt`,
//! σ 0.05 m) belong to DBAT's MATLAB demo, not to the XML; [`read_prior_eo`] reads that file
//! with the format `label,x,y,z,sxyz`.
//!
//! # Errors
//!
//! * a malformed XML document: [`IoError::Xml`] with line and column;
//! * a table named in the XML that cannot be opened: [`IoError::MissingFile`] naming the XML,
//!   the line and path of the element (`input/ctrl_pts/file`) and the resolved path;
//! * everything else: [`IoError::Parse`] naming the file (XML or table), the line and the
//!   field, for example
//!
//!   ```text
//!   markpts.txt:17: field `x`: expected a number, found `1o2.5`
//!   markpts.txt:3: field `sxy`: must be > 0, found `0`
//!   images.txt:5: field `id`: duplicate id 3 (first at images.txt:4)
//!   sxb.xml:52: field `input/ctrl_pts/file/@format`: unknown column `weight` in format …
//!   ```
//!
//! Image points whose point id is neither a control nor a check point are tie points, not an
//! error. [`DbatScript::validate`] checks the references the reader does not: that every image
//! id of an image point (and of a prior EO) is in the images list.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use roxmltree::{Document, Node};

use crate::text::{
    is_blank_or_comment, number, numbered_lines, parse_error, positive, read_text, show,
    split_record, unsigned,
};
use crate::IoError;

// =============================================================================================
// Public data types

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

/// A directory of the script: the attribute as written and as resolved.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScriptDir {
    /// The attribute as written (`$HERE`, `$DBAT`, …); `None` if absent.
    pub raw: Option<String>,
    /// After substitution of `$HERE`/`$HOME` and making it absolute or relative to the XML's
    /// folder; `$DBAT` stays in the string.
    pub resolved: String,
}

/// What a file named by the script holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceRole {
    ControlPoints,
    CheckPoints,
    Images,
    ImagePoints,
    PriorEo,
    /// A DBAT camera XML document (`<cameras><file>`).
    Cameras,
}

/// A file named by a `<file>` element.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceFile {
    pub role: SourceRole,
    /// The resolved path that was read.
    pub path: PathBuf,
    /// The path as written in the XML.
    pub raw_path: String,
    /// 1-based line of the `<file>` element in the XML.
    pub line: usize,
    /// The `format` attribute, if any.
    pub format: Option<String>,
    /// The other attributes of `<file>` (`sxy`, `units`, …) as written.
    pub attributes: Vec<(String, String)>,
    /// The `<filter>` elements of the section (control and check points), in order; they
    /// apply to all files of the section and are recorded on each.
    pub filters: Vec<PointFilter>,
}

/// `<filter id="351,410">keep</filter>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PointFilter {
    pub ids: Vec<u64>,
    pub action: FilterAction,
    /// 1-based line of the `<filter>` element.
    pub line: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterAction {
    /// Keep only the listed ids.
    Keep,
    /// Drop the listed ids.
    Remove,
}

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
    /// Index into [`DbatScript::sources`] (0 for [`read_object_points`]).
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
    /// The `im` column: an image id of [`DbatScript::images`].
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
    /// ω, φ, κ in [`DbatScript::prior_eo_angle_unit`], if the format has them.
    pub angles_omega_phi_kappa: Option<[f64; 3]>,
    pub sigma_angles: [Option<f64>; 3],
    pub source: usize,
    pub line: usize,
}

/// The `units` attribute of a prior-EO file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AngleUnit {
    Radian,
    Degrees,
    Gon,
}

/// A `<camera>` element; every field is optional as in the XML. Lengths are in [`Self::unit`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Camera {
    /// `<id>`. DBAT gives a single camera without id the id 1; this reader leaves `None`.
    pub id: Option<u64>,
    pub name: Option<String>,
    /// `<unit>`: the unit of `sensor`, `focal`, `cc` and `pp` (`mm`).
    pub unit: Option<String>,
    /// `<sensor>width,height</sensor>`.
    pub sensor: Option<SensorSize>,
    /// `<image>width,height</image>` in pixels.
    pub image_size_px: Option<[u32; 2]>,
    /// `<aspect>`: pixel aspect ratio (width/height of a pixel), or `auto`.
    pub aspect: Option<AutoOr>,
    /// `<focal>`: nominal focal length.
    pub focal: Option<f64>,
    /// `<cc>`: camera constant, or `focal` (= the focal length).
    pub cc: Option<CameraConstant>,
    /// `<pp>x,y</pp>`: principal point, or `default` (the sensor centre).
    pub pp: Option<PrincipalPoint>,
    /// `<model>`: DBAT's distortion model number (3 = its default Brown model).
    pub model: Option<i64>,
    /// `<nK>`, `<nP>`: number of radial and tangential coefficients.
    pub n_k: Option<u32>,
    pub n_p: Option<u32>,
    /// `<K>`, `<P>`: comma-separated coefficients.
    pub k: Option<Vec<f64>>,
    pub p: Option<Vec<f64>>,
    /// `<skew>`.
    pub skew: Option<f64>,
    /// `<all>` (DBAT knows `default`: all parameters at their defaults).
    pub all: Option<String>,
    /// `<calibrated>yes|no</calibrated>`.
    pub calibrated: Option<bool>,
    /// Any other child element (e.g. `calibration_info`) as `(tag, XML source of its
    /// content)`.
    pub other: Vec<(String, String)>,
    /// `None` if the camera is inline in the script, else the index into
    /// [`DbatScript::sources`] of the camera XML.
    pub source: Option<usize>,
    /// 1-based line of `<camera>` in its file.
    pub line: usize,
}

/// `<sensor>`: width and height in the camera unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSize {
    /// `auto`: computed by DBAT from the height, the image size and the aspect.
    pub width: AutoOr,
    pub height: f64,
}

/// A number or the word `auto`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AutoOr {
    Auto,
    Value(f64),
}

/// `<cc>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraConstant {
    /// `focal`: the camera constant equals the focal length.
    Focal,
    Value(f64),
}

/// `<pp>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PrincipalPoint {
    /// `default`: the centre of the sensor.
    Default,
    Value([f64; 2]),
}

/// One `<operation>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Operation {
    /// 1-based line of `<operation>`.
    pub line: usize,
    /// The attributes of `<operation>` as written (e.g. `min_rays`).
    pub attributes: Vec<(String, String)>,
    pub kind: OperationKind,
}

/// What an operation does. The names are DBAT's; unknown ones are kept, not rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum OperationKind {
    /// `<operation min_rays="2">check_ray_count</operation>`: every non-control object point
    /// must be seen in at least `min_rays` images (DBAT's default 2).
    CheckRayCount { min_rays: Option<u32> },
    /// `<set_initial_values>`: where initial values come from (`default`, `loaded`, …).
    SetInitialValues(ParamGroups),
    /// `<set_bundle_estimate_params>`: which parameters the bundle estimates.
    SetBundleEstimateParams(ParamGroups),
    /// `spatial_resection` of every image from the control points.
    SpatialResection,
    /// `forward_intersection` of every object point.
    ForwardIntersection,
    /// `bundle_adjustment` (its attributes, if any, are in [`Operation::attributes`]).
    BundleAdjustment,
    /// Any other operation: a text operation `<operation>name</operation>` (empty
    /// `attributes`, `children`), or a structured one `<operation><name …>…</name>`
    /// with that element's attributes and the XML source of its content.
    Other {
        name: String,
        attributes: Vec<(String, String)>,
        children: String,
    },
}

/// The `io`, `eo` and `op` children of `set_initial_values` / `set_bundle_estimate_params`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamGroups {
    pub io: Option<ParamSetting>,
    pub eo: Option<ParamSetting>,
    pub op: Option<ParamSetting>,
}

/// One group setting: either plain text (`<io>loaded</io>`, `<io>false</io>`) or a map of
/// parameter → value (`<io><all>true</all><skew>false</skew></io>`), in document order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ParamSetting {
    Value(String),
    Map(Vec<(String, String)>),
}

impl ParamSetting {
    /// The value of `key` in a map setting.
    pub fn get(&self, key: &str) -> Option<&str> {
        match self {
            ParamSetting::Value(_) => None,
            ParamSetting::Map(entries) => entries
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.as_str()),
        }
    }
}

impl DbatScript {
    /// Checks the references the reader leaves alone: every image point and every prior EO
    /// with an id must name an image of [`Self::images`]. Point ids are not checked: image
    /// points of ids that are neither control nor check points are tie points.
    ///
    /// The error names the first offending record (file, line, field `im` or `id`) and how
    /// many records name unknown images in all, with the first few unknown ids.
    pub fn validate(&self) -> Result<(), IoError> {
        let known: std::collections::HashSet<u64> = self.images.iter().map(|i| i.id).collect();
        let mut unknown_ids: Vec<u64> = Vec::new();
        let mut first: Option<(usize, usize, &'static str, u64)> = None;
        let mut count = 0usize;
        let mut note = |source: usize, line: usize, field: &'static str, id: u64| {
            count += 1;
            if !unknown_ids.contains(&id) {
                unknown_ids.push(id);
            }
            if first.is_none() {
                first = Some((source, line, field, id));
            }
        };
        for p in &self.image_points {
            if !known.contains(&p.image_id) {
                note(p.source, p.line, "im", p.image_id);
            }
        }
        for e in &self.prior_eo {
            if let Some(id) = e.id.filter(|id| !known.contains(id)) {
                note(e.source, e.line, "id", id);
            }
        }
        let Some((source, line, field, id)) = first else {
            return Ok(());
        };
        let file = self.source_name(source);
        let images_file = self
            .sources
            .iter()
            .find(|s| s.role == SourceRole::Images)
            .map(|s| s.path.display().to_string())
            .unwrap_or_else(|| "the images list".to_owned());
        unknown_ids.sort_unstable();
        let shown: Vec<String> = unknown_ids.iter().take(10).map(u64::to_string).collect();
        let more = if unknown_ids.len() > 10 { ", …" } else { "" };
        Err(parse_error(
            &file,
            line,
            field,
            format!(
                "unknown image id {id} (not in `{images_file}`); {count} record(s) name unknown \
                 images, ids {}{more}",
                shown.join(", ")
            ),
        ))
    }

    /// The display name of `sources[source]` (the XML's if out of range).
    fn source_name(&self, source: usize) -> String {
        self.sources
            .get(source)
            .map(|s| s.path.display().to_string())
            .unwrap_or_else(|| self.path.display().to_string())
    }
}

// =============================================================================================
// Entry points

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

// =============================================================================================
// XML plumbing

fn read_xml_text(path: &Path, file: &str) -> Result<String, IoError> {
    let bytes = std::fs::read(path).map_err(|source| match source.kind() {
        std::io::ErrorKind::NotFound | std::io::ErrorKind::PermissionDenied => IoError::Open {
            path: path.to_path_buf(),
            source,
        },
        _ => IoError::Read {
            path: path.to_path_buf(),
            source,
        },
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + valid.iter().filter(|&&b| b == b'\n').count();
        let column = 1 + valid.iter().rev().take_while(|&&b| b != b'\n').count();
        IoError::Xml {
            file: file.to_owned(),
            line,
            column,
            message: "the document is not valid UTF-8".to_owned(),
        }
    })
}

fn parse_xml<'input>(text: &'input str, file: &str) -> Result<Document<'input>, IoError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    Document::parse(text).map_err(|e| {
        let pos = e.pos();
        IoError::Xml {
            file: file.to_owned(),
            line: pos.row as usize,
            column: pos.col as usize,
            message: e.to_string(),
        }
    })
}

/// The element children of `node`, without DBAT comments (`<c>`).
fn elements<'a, 'input>(node: Node<'a, 'input>) -> impl Iterator<Item = Node<'a, 'input>> {
    node.children()
        .filter(|n| n.is_element() && n.tag_name().name() != "c")
}

fn tag<'a>(node: Node<'a, '_>) -> &'a str {
    node.tag_name().name()
}

/// `input/ctrl_pts/file`: the tags from below the root down to `node`.
fn element_path(node: Node<'_, '_>) -> String {
    let mut tags: Vec<&str> = node
        .ancestors()
        .filter(|n| n.is_element() && n.parent().is_some_and(|p| p.is_element()))
        .map(tag)
        .collect();
    tags.reverse();
    if tags.is_empty() {
        tag(node).to_owned()
    } else {
        tags.join("/")
    }
}

fn attributes_of(node: Node<'_, '_>) -> Vec<(String, String)> {
    node.attributes()
        .map(|a| (a.name().to_owned(), a.value().to_owned()))
        .collect()
}

/// Text of `node` and its descendants, skipping `<c>`, whitespace collapsed.
fn plain_text(node: Node<'_, '_>) -> String {
    fn collect(node: Node<'_, '_>, out: &mut Vec<String>) {
        for child in node.children() {
            if child.is_text() {
                out.extend(
                    child
                        .text()
                        .unwrap_or("")
                        .split_whitespace()
                        .map(str::to_owned),
                );
            } else if child.is_element() && tag(child) != "c" {
                collect(child, out);
            }
        }
    }
    let mut words = Vec::new();
    collect(node, &mut words);
    words.join(" ")
}

/// The XML source of the content of `node` (between its tags), trimmed.
fn inner_source<'input>(doc: &Document<'input>, node: Node<'_, 'input>) -> String {
    match (node.first_child(), node.last_child()) {
        (Some(first), Some(last)) => doc.input_text()[first.range().start..last.range().end]
            .trim()
            .to_owned(),
        _ => String::new(),
    }
}

/// Which columns a table kind knows, by format name.
type ColumnSet = &'static [(&'static str, Col)];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Col {
    Id,
    Im,
    Label,
    Path,
    Skip,
    X,
    Y,
    Z,
    Sx,
    Sy,
    Sz,
    Sxy,
    Sxyz,
    Omega,
    Phi,
    Kappa,
    So,
    Sp,
    Sk,
    Sang,
}

const OBJECT_COLUMNS: ColumnSet = &[
    ("id", Col::Id),
    ("label", Col::Label),
    ("dummy", Col::Skip),
    ("ignored", Col::Skip),
    ("x", Col::X),
    ("y", Col::Y),
    ("z", Col::Z),
    ("sx", Col::Sx),
    ("sy", Col::Sy),
    ("sz", Col::Sz),
    ("sxy", Col::Sxy),
    ("sxyz", Col::Sxyz),
];

const IMAGE_COLUMNS: ColumnSet = &[
    ("id", Col::Id),
    ("label", Col::Label),
    ("path", Col::Path),
    ("dummy", Col::Skip),
    ("ignored", Col::Skip),
];

const IMAGE_POINT_COLUMNS: ColumnSet = &[
    ("id", Col::Id),
    ("im", Col::Im),
    ("ignored", Col::Skip),
    ("dummy", Col::Skip),
    ("x", Col::X),
    ("y", Col::Y),
    ("sx", Col::Sx),
    ("sy", Col::Sy),
    ("sxy", Col::Sxy),
];

const EO_COLUMNS: ColumnSet = &[
    ("id", Col::Id),
    ("label", Col::Label),
    ("ignored", Col::Skip),
    ("dummy", Col::Skip),
    ("x", Col::X),
    ("y", Col::Y),
    ("z", Col::Z),
    ("sx", Col::Sx),
    ("sy", Col::Sy),
    ("sz", Col::Sz),
    ("sxy", Col::Sxy),
    ("sxyz", Col::Sxyz),
    ("omega", Col::Omega),
    ("phi", Col::Phi),
    ("kappa", Col::Kappa),
    ("so", Col::So),
    ("sp", Col::Sp),
    ("sk", Col::Sk),
    ("sang", Col::Sang),
];

/// The values a column sets, as bit flags (to reject `sx,sxy`).
fn col_targets(col: Col) -> u32 {
    const ID: u32 = 1;
    const IM: u32 = 1 << 1;
    const LABEL: u32 = 1 << 2;
    const PATH: u32 = 1 << 3;
    const X: u32 = 1 << 4;
    const Y: u32 = 1 << 5;
    const Z: u32 = 1 << 6;
    const SX: u32 = 1 << 7;
    const SY: u32 = 1 << 8;
    const SZ: u32 = 1 << 9;
    const O: u32 = 1 << 10;
    const P: u32 = 1 << 11;
    const K: u32 = 1 << 12;
    const SO: u32 = 1 << 13;
    const SP: u32 = 1 << 14;
    const SK: u32 = 1 << 15;
    match col {
        Col::Id => ID,
        Col::Im => IM,
        Col::Label => LABEL,
        Col::Path => PATH,
        Col::Skip => 0,
        Col::X => X,
        Col::Y => Y,
        Col::Z => Z,
        Col::Sx => SX,
        Col::Sy => SY,
        Col::Sz => SZ,
        Col::Sxy => SX | SY,
        Col::Sxyz => SX | SY | SZ,
        Col::Omega => O,
        Col::Phi => P,
        Col::Kappa => K,
        Col::So => SO,
        Col::Sp => SP,
        Col::Sk => SK,
        Col::Sang => SO | SP | SK,
    }
}

/// A parsed `format` attribute: the columns and their names as written.
#[derive(Debug, Clone)]
struct TableFormat {
    cols: Vec<Col>,
    names: Vec<String>,
    text: String,
}

impl TableFormat {
    fn has(&self, col: Col) -> bool {
        self.cols.contains(&col)
    }
}

/// Parses a `format` string against the known columns; `required` are names that must be
/// present. Errors are one-line messages.
fn table_format(format: &str, known: ColumnSet, required: &[&str]) -> Result<TableFormat, String> {
    let names: Vec<String> = format
        .split(',')
        .map(|part| part.split_whitespace().collect::<String>())
        .collect();
    if names.iter().all(String::is_empty) {
        return Err("the format is empty".to_owned());
    }
    let mut unknown = Vec::new();
    let mut cols = Vec::new();
    for name in &names {
        match known.iter().find(|(n, _)| n == name) {
            Some(&(_, col)) => cols.push(col),
            None => unknown.push(format!("`{}`", show(name))),
        }
    }
    if !unknown.is_empty() {
        let known_names: Vec<&str> = known.iter().map(|(n, _)| *n).collect();
        return Err(format!(
            "unknown column{} {} in format `{}` (known: {})",
            if unknown.len() > 1 { "s" } else { "" },
            unknown.join(", "),
            show(format),
            known_names.join(", ")
        ));
    }
    let mut set = 0u32;
    for (col, name) in cols.iter().zip(&names) {
        let targets = col_targets(*col);
        if set & targets != 0 {
            return Err(format!(
                "column `{name}` sets a value that an earlier column of format `{}` already sets",
                show(format)
            ));
        }
        set |= targets;
    }
    let missing: Vec<String> = required
        .iter()
        .filter(|r| !names.iter().any(|n| n == *r))
        .map(|r| format!("`{r}`"))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "format `{}` lacks the required column{} {}",
            show(format),
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", ")
        ));
    }
    Ok(TableFormat {
        cols,
        names,
        text: format.trim().to_owned(),
    })
}

fn eo_format(format: &str, angle_unit: Option<AngleUnit>) -> Result<TableFormat, String> {
    let f = table_format(format, EO_COLUMNS, &[])?;
    if !f.has(Col::Id) && !f.has(Col::Label) {
        return Err(format!(
            "format `{}` needs an `id` or a `label` column",
            show(format)
        ));
    }
    let groups: [(&str, [Col; 3]); 2] = [
        ("x, y, z", [Col::X, Col::Y, Col::Z]),
        ("omega, phi, kappa", [Col::Omega, Col::Phi, Col::Kappa]),
    ];
    for (names, group) in groups {
        let present = group.iter().filter(|c| f.has(**c)).count();
        if present != 0 && present != 3 {
            return Err(format!(
                "format `{}` has only some of {names}: give all three or none",
                show(format)
            ));
        }
    }
    if f.has(Col::Omega) && angle_unit.is_none() {
        return Err(format!(
            "format `{}` has angles but no angle unit is given (`units` = radian, degrees or gon)",
            show(format)
        ));
    }
    Ok(f)
}

// =============================================================================================
// Table readers

/// Calls `row` with the fields of every data line, after checking their number.
fn for_each_record(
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

/// The σ a column sets: (first coordinate, count).
fn sigma_span(col: Col) -> Option<(usize, usize)> {
    match col {
        Col::Sx | Col::So => Some((0, 1)),
        Col::Sy | Col::Sp => Some((1, 1)),
        Col::Sz | Col::Sk => Some((2, 1)),
        Col::Sxy => Some((0, 2)),
        Col::Sxyz | Col::Sang => Some((0, 3)),
        _ => None,
    }
}

fn object_points(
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

fn images(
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

fn image_points(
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

fn prior_eo(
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
fn check_unique_ids<T>(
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
fn check_unique_observations(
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

// =============================================================================================
// The script

struct Ctx<'a, 'input> {
    doc: &'a Document<'input>,
    file: &'a str,
    /// The XML's folder, for `$HERE` and relative base directories.
    here: String,
}

/// Collects the parts of `<input>` as they are read.
#[derive(Default)]
struct InputParts {
    base_dir: Option<ScriptDir>,
    control_points: Option<Vec<ObjectPoint>>,
    check_points: Option<Vec<ObjectPoint>>,
    image_base_dir: Option<ScriptDir>,
    images: Option<Vec<Image>>,
    image_points: Option<Vec<ImagePoint>>,
    cameras: Option<Vec<Camera>>,
    prior_eo: Option<Vec<PriorEo>>,
    prior_eo_angle_unit: Option<AngleUnit>,
    sources: Vec<SourceFile>,
}

impl<'a, 'input> Ctx<'a, 'input> {
    fn line(&self, node: Node<'_, '_>) -> usize {
        self.doc.text_pos_at(node.range().start).row as usize
    }

    fn error(
        &self,
        node: Node<'_, '_>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> IoError {
        parse_error(self.file, self.line(node), field, message)
    }

    /// An error at an attribute of `node` (its own line).
    fn attr_error(&self, node: Node<'_, '_>, name: &str, message: impl Into<String>) -> IoError {
        let pos = node
            .attributes()
            .find(|a| a.name() == name)
            .map(|a| a.range().start)
            .unwrap_or(node.range().start);
        parse_error(
            self.file,
            self.doc.text_pos_at(pos).row as usize,
            format!("{}/@{name}", element_path(node)),
            message,
        )
    }

    fn unknown_element(&self, node: Node<'_, '_>, parent: &str, known: &[&str]) -> IoError {
        self.error(
            node,
            element_path(node),
            format!(
                "unknown element `<{}>` in `<{parent}>` (known: {})",
                tag(node),
                known.join(", ")
            ),
        )
    }

    /// The text of a leaf element (no element children other than `<c>`), trimmed.
    fn leaf_text(&self, node: Node<'_, '_>) -> Result<String, IoError> {
        if let Some(child) = elements(node).next() {
            return Err(self.error(
                child,
                element_path(node),
                format!("expected text, found element `<{}>`", tag(child)),
            ));
        }
        let text: String = node
            .children()
            .filter(|n| n.is_text())
            .filter_map(|n| n.text())
            .collect();
        Ok(text.trim().to_owned())
    }

    fn substitute(&self, raw: &str) -> String {
        let mut s = raw.trim().replace("$HERE", &self.here);
        if s.contains("$HOME") {
            if let Some(home) = std::env::var_os("HOME") {
                s = s.replace("$HOME", &home.to_string_lossy());
            }
        }
        s
    }

    /// A base directory attribute: substituted, and relative to the XML's folder unless
    /// absolute or starting with a `$` variable.
    fn resolve_dir(&self, raw: Option<&str>) -> ScriptDir {
        let resolved = match raw {
            None => self.here.clone(),
            Some(raw) => {
                let s = self.substitute(raw);
                // `$HERE/…` and `$HOME/…` are complete once substituted, even when the XML
                // was named by a relative path.
                if is_absolute(&s) || s.starts_with('$') || raw.trim_start().starts_with('$') {
                    s
                } else if s.is_empty() {
                    self.here.clone()
                } else {
                    join(&self.here, &s)
                }
            }
        };
        ScriptDir {
            raw: raw.map(str::to_owned),
            resolved,
        }
    }

    fn resolve_file(&self, raw: &str, base: &str) -> String {
        let s = self.substitute(raw);
        if is_absolute(&s) || s.starts_with('$') || raw.trim_start().starts_with('$') {
            s
        } else {
            join(base, &s)
        }
    }

    /// Resolves and reads the table named by a `<file>` element.
    fn read_named(
        &self,
        node: Node<'_, '_>,
        base: &str,
    ) -> Result<(String, PathBuf, String), IoError> {
        let raw = self.leaf_text(node)?;
        if raw.is_empty() {
            return Err(self.error(node, element_path(node), "the element names no file"));
        }
        let resolved = self.resolve_file(&raw, base);
        if resolved.contains('$') {
            return Err(self.error(
                node,
                element_path(node),
                format!(
                    "path `{}` still has a `$` variable after substitution (orient resolves \
                     $HERE and $HOME, not $DBAT)",
                    show(&resolved)
                ),
            ));
        }
        let path = PathBuf::from(&resolved);
        let text = read_text(&path).map_err(|e| match e {
            IoError::Open { path, source } => IoError::MissingFile {
                file: self.file.to_owned(),
                line: self.line(node),
                element: element_path(node),
                path,
                source,
            },
            other => other,
        })?;
        Ok((raw, path, text))
    }

    fn script(&self, path: &Path) -> Result<DbatScript, IoError> {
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

    fn meta(&self, node: Node<'_, '_>) -> Meta {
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

    fn input(&self, node: Node<'_, '_>) -> Result<InputParts, IoError> {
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
    fn file_format(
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

    fn source_file(
        &self,
        node: Node<'_, '_>,
        role: SourceRole,
        raw_path: String,
        path: PathBuf,
    ) -> SourceFile {
        SourceFile {
            role,
            path,
            raw_path,
            line: self.line(node),
            format: node.attribute("format").map(str::to_owned),
            attributes: node
                .attributes()
                .filter(|a| a.name() != "format")
                .map(|a| (a.name().to_owned(), a.value().to_owned()))
                .collect(),
            filters: Vec::new(),
        }
    }

    fn point_section(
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
        let mut seen: HashMap<u64, (usize, usize)> = HashMap::new();
        for p in &points {
            if let Some((source, line)) = seen.insert(p.id, (p.source, p.line)) {
                let name = |s: usize| sources[s].path.display().to_string();
                return Err(parse_error(
                    &name(p.source),
                    p.line,
                    "id",
                    format!("duplicate id {} (first at {}:{line})", p.id, name(source)),
                ));
            }
        }
        Ok(points)
    }

    fn filter(&self, node: Node<'_, '_>) -> Result<PointFilter, IoError> {
        let Some(ids_text) = node.attribute("id") else {
            return Err(self.error(
                node,
                format!("{}/@id", element_path(node)),
                "the `<filter>` element has no `id` attribute",
            ));
        };
        let mut ids = Vec::new();
        for token in ids_text
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|t| !t.is_empty())
        {
            match token.parse::<u64>() {
                Ok(id) => ids.push(id),
                Err(_) => {
                    return Err(self.attr_error(
                        node,
                        "id",
                        format!(
                            "expected a list of non-negative integer ids, found `{}`",
                            show(token)
                        ),
                    ))
                }
            }
        }
        let action = match self.leaf_text(node)?.as_str() {
            "keep" => FilterAction::Keep,
            "remove" => FilterAction::Remove,
            other => {
                return Err(self.error(
                    node,
                    element_path(node),
                    format!("unknown filter `{}` (known: keep, remove)", show(other)),
                ))
            }
        };
        Ok(PointFilter {
            ids,
            action,
            line: self.line(node),
        })
    }

    fn images_section(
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
        let mut seen: HashMap<u64, (usize, usize)> = HashMap::new();
        for i in &all {
            if let Some((source, line)) = seen.insert(i.id, (i.source, i.line)) {
                let name = |s: usize| sources[s].path.display().to_string();
                return Err(parse_error(
                    &name(i.source),
                    i.line,
                    "id",
                    format!("duplicate id {} (first at {}:{line})", i.id, name(source)),
                ));
            }
        }
        Ok(all)
    }

    fn image_points_section(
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

    fn prior_eo_section(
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
        let mut seen: HashMap<u64, (usize, usize)> = HashMap::new();
        for e in &all {
            let Some(id) = e.id else { continue };
            if let Some((source, line)) = seen.insert(id, (e.source, e.line)) {
                let name = |s: usize| sources[s].path.display().to_string();
                return Err(parse_error(
                    &name(e.source),
                    e.line,
                    "id",
                    format!("duplicate id {id} (first at {}:{line})", name(source)),
                ));
            }
        }
        Ok((all, unit))
    }

    fn cameras_section(
        &self,
        node: Node<'_, '_>,
        base: &str,
        sources: &mut Vec<SourceFile>,
    ) -> Result<Vec<Camera>, IoError> {
        let mut cameras = Vec::new();
        for child in elements(node) {
            match tag(child) {
                "camera" => cameras.push(self.camera(child, None)?),
                "file" => {
                    let (raw, path, text) = self.read_named(child, base)?;
                    let source = sources.len();
                    sources.push(self.source_file(child, SourceRole::Cameras, raw, path.clone()));
                    cameras.extend(read_camera_document(&text, &path, source)?);
                }
                _ => return Err(self.unknown_element(child, "cameras", &["camera", "file", "c"])),
            }
        }
        if cameras.is_empty() {
            return Err(self.error(node, element_path(node), "`<cameras>` has no camera"));
        }
        let mut seen: HashMap<u64, usize> = HashMap::new();
        for cam in &cameras {
            let Some(id) = cam.id else { continue };
            if let Some(first) = seen.insert(id, cam.line) {
                let file = match cam.source {
                    Some(s) => sources[s].path.display().to_string(),
                    None => self.file.to_owned(),
                };
                return Err(parse_error(
                    &file,
                    cam.line,
                    "camera/id",
                    format!("duplicate camera id {id} (first on line {first})"),
                ));
            }
        }
        Ok(cameras)
    }

    fn camera(&self, node: Node<'_, '_>, source: Option<usize>) -> Result<Camera, IoError> {
        let mut cam = Camera {
            source,
            line: self.line(node),
            ..Camera::default()
        };
        for child in elements(node) {
            let name = tag(child);
            let field = element_path(child);
            let num = |text: &str| -> Result<f64, IoError> {
                match text.trim().parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(self.error(
                        child,
                        &field,
                        format!("expected a number, found `{}`", show(text)),
                    )),
                }
            };
            let list = |text: &str| -> Result<Vec<f64>, IoError> {
                text.split(',')
                    .map(str::trim)
                    .filter(|t| !t.is_empty())
                    .map(num)
                    .collect()
            };
            let pair = |text: &str| -> Result<[f64; 2], IoError> {
                let v = list(text)?;
                <[f64; 2]>::try_from(v.as_slice()).map_err(|_| {
                    self.error(
                        child,
                        &field,
                        format!(
                            "expected two comma-separated numbers, found `{}`",
                            show(text)
                        ),
                    )
                })
            };
            let integer = |text: &str| -> Result<i64, IoError> {
                text.trim().parse::<i64>().map_err(|_| {
                    self.error(
                        child,
                        &field,
                        format!("expected an integer, found `{}`", show(text)),
                    )
                })
            };
            let count = |text: &str| -> Result<u32, IoError> {
                text.trim().parse::<u32>().map_err(|_| {
                    self.error(
                        child,
                        &field,
                        format!("expected a non-negative integer, found `{}`", show(text)),
                    )
                })
            };
            match name {
                "id" => {
                    let t = self.leaf_text(child)?;
                    cam.id = Some(t.parse::<u64>().map_err(|_| {
                        self.error(
                            child,
                            &field,
                            format!("expected a non-negative integer, found `{}`", show(&t)),
                        )
                    })?);
                }
                "name" => cam.name = Some(self.leaf_text(child)?),
                "unit" => cam.unit = Some(self.leaf_text(child)?),
                "sensor" => {
                    let t = self.leaf_text(child)?;
                    let parts: Vec<&str> = t.split(',').map(str::trim).collect();
                    let [w, h] = parts.as_slice() else {
                        return Err(self.error(
                            child,
                            &field,
                            format!(
                                "expected `width,height` (width may be `auto`), found `{}`",
                                show(&t)
                            ),
                        ));
                    };
                    let width = if *w == "auto" {
                        AutoOr::Auto
                    } else {
                        AutoOr::Value(num(w)?)
                    };
                    cam.sensor = Some(SensorSize {
                        width,
                        height: num(h)?,
                    });
                }
                "image" => {
                    let t = self.leaf_text(child)?;
                    let parts: Vec<&str> = t.split(',').map(str::trim).collect();
                    let size = match parts.as_slice() {
                        [w, h] => match (w.parse::<u32>(), h.parse::<u32>()) {
                            (Ok(w), Ok(h)) => Some([w, h]),
                            _ => None,
                        },
                        _ => None,
                    };
                    cam.image_size_px = Some(size.ok_or_else(|| {
                        self.error(
                            child,
                            &field,
                            format!("expected `width,height` in pixels, found `{}`", show(&t)),
                        )
                    })?);
                }
                "aspect" => {
                    let t = self.leaf_text(child)?;
                    cam.aspect = Some(if t == "auto" {
                        AutoOr::Auto
                    } else {
                        AutoOr::Value(num(&t)?)
                    });
                }
                "focal" => cam.focal = Some(num(&self.leaf_text(child)?)?),
                "cc" => {
                    let t = self.leaf_text(child)?;
                    cam.cc = Some(if t == "focal" {
                        CameraConstant::Focal
                    } else {
                        CameraConstant::Value(num(&t)?)
                    });
                }
                "pp" => {
                    let t = self.leaf_text(child)?;
                    cam.pp = Some(if t == "default" {
                        PrincipalPoint::Default
                    } else {
                        PrincipalPoint::Value(pair(&t)?)
                    });
                }
                "model" => cam.model = Some(integer(&self.leaf_text(child)?)?),
                "nK" => cam.n_k = Some(count(&self.leaf_text(child)?)?),
                "nP" => cam.n_p = Some(count(&self.leaf_text(child)?)?),
                "K" => cam.k = Some(list(&self.leaf_text(child)?)?),
                "P" => cam.p = Some(list(&self.leaf_text(child)?)?),
                "skew" => cam.skew = Some(num(&self.leaf_text(child)?)?),
                "all" => cam.all = Some(self.leaf_text(child)?),
                "calibrated" => {
                    let t = self.leaf_text(child)?;
                    cam.calibrated = Some(match t.as_str() {
                        "yes" => true,
                        "no" => false,
                        _ => {
                            return Err(self.error(
                                child,
                                &field,
                                format!("expected `yes` or `no`, found `{}`", show(&t)),
                            ))
                        }
                    });
                }
                _ => cam
                    .other
                    .push((name.to_owned(), inner_source(self.doc, child))),
            }
        }
        Ok(cam)
    }

    fn operations(&self, node: Node<'_, '_>) -> Result<Vec<Operation>, IoError> {
        let mut ops = Vec::new();
        for child in elements(node) {
            if tag(child) != "operation" {
                return Err(self.unknown_element(child, "operations", &["operation", "c"]));
            }
            ops.push(self.operation(child)?);
        }
        Ok(ops)
    }

    fn operation(&self, node: Node<'_, '_>) -> Result<Operation, IoError> {
        let line = self.line(node);
        let attributes = attributes_of(node);
        let structured: Vec<Node> = elements(node).collect();
        let kind = match structured.as_slice() {
            [] => {
                let name = self.leaf_text(node)?;
                match name.as_str() {
                    "check_ray_count" => {
                        let min_rays = match node.attribute("min_rays") {
                            None => None,
                            Some(v) => Some(v.trim().parse::<u32>().map_err(|_| {
                                self.attr_error(
                                    node,
                                    "min_rays",
                                    format!("expected a non-negative integer, found `{}`", show(v)),
                                )
                            })?),
                        };
                        OperationKind::CheckRayCount { min_rays }
                    }
                    "spatial_resection" => OperationKind::SpatialResection,
                    "forward_intersection" => OperationKind::ForwardIntersection,
                    "bundle_adjustment" => OperationKind::BundleAdjustment,
                    "" => {
                        return Err(self.error(node, element_path(node), "an empty `<operation>`"))
                    }
                    _ => OperationKind::Other {
                        name,
                        attributes: Vec::new(),
                        children: String::new(),
                    },
                }
            }
            [op] => {
                let has_text = node
                    .children()
                    .any(|n| n.is_text() && !n.text().unwrap_or("").trim().is_empty());
                if has_text {
                    return Err(self.error(
                        node,
                        element_path(node),
                        format!("text beside the element `<{}>` of the operation", tag(*op)),
                    ));
                }
                match tag(*op) {
                    "set_initial_values" => {
                        OperationKind::SetInitialValues(self.param_groups(*op)?)
                    }
                    "set_bundle_estimate_params" => {
                        OperationKind::SetBundleEstimateParams(self.param_groups(*op)?)
                    }
                    name => OperationKind::Other {
                        name: name.to_owned(),
                        attributes: attributes_of(*op),
                        children: inner_source(self.doc, *op),
                    },
                }
            }
            [_, second, ..] => {
                return Err(self.error(
                    *second,
                    element_path(node),
                    "an `<operation>` holds one operation element; found more",
                ))
            }
        };
        Ok(Operation {
            line,
            attributes,
            kind,
        })
    }

    fn param_groups(&self, node: Node<'_, '_>) -> Result<ParamGroups, IoError> {
        let mut groups = ParamGroups::default();
        for child in elements(node) {
            let slot = match tag(child) {
                "io" => &mut groups.io,
                "eo" => &mut groups.eo,
                "op" => &mut groups.op,
                _ => return Err(self.unknown_element(child, tag(node), &["io", "eo", "op", "c"])),
            };
            if slot.is_some() {
                return Err(self.error(
                    child,
                    element_path(child),
                    format!("a second `<{}>`", tag(child)),
                ));
            }
            let entries: Vec<Node> = elements(child).collect();
            *slot = Some(if entries.is_empty() {
                ParamSetting::Value(self.leaf_text(child)?)
            } else {
                let has_text = child
                    .children()
                    .any(|n| n.is_text() && !n.text().unwrap_or("").trim().is_empty());
                if has_text {
                    return Err(self.error(
                        child,
                        element_path(child),
                        "text beside parameter elements",
                    ));
                }
                let mut map = Vec::new();
                for e in entries {
                    map.push((tag(e).to_owned(), self.leaf_text(e)?));
                }
                ParamSetting::Map(map)
            });
        }
        Ok(groups)
    }
}

/// The cameras of a DBAT camera XML document (`<document dbat_camera_version><cameras>
/// <camera>…`), e.g. `c4040z.xml`.
fn read_camera_document(text: &str, path: &Path, source: usize) -> Result<Vec<Camera>, IoError> {
    let file = path.display().to_string();
    let doc = parse_xml(text, &file)?;
    let here = path
        .parent()
        .map(|p| p.to_string_lossy().into_owned())
        .unwrap_or_else(|| ".".to_owned());
    let ctx = Ctx {
        doc: &doc,
        file: &file,
        here,
    };
    let root = doc.root_element();
    if tag(root) != "document" {
        return Err(ctx.error(
            root,
            tag(root),
            format!(
                "the root element is `<{}>`, expected `<document>`",
                tag(root)
            ),
        ));
    }
    let mut cameras = Vec::new();
    for node in elements(root) {
        if tag(node) != "cameras" {
            return Err(ctx.unknown_element(node, "document", &["cameras", "c"]));
        }
        for cam in elements(node) {
            if tag(cam) != "camera" {
                return Err(ctx.unknown_element(cam, "cameras", &["camera", "c"]));
            }
            cameras.push(ctx.camera(cam, Some(source))?);
        }
    }
    Ok(cameras)
}

fn is_absolute(path: &str) -> bool {
    let b = path.as_bytes();
    path.starts_with('/')
        || path.starts_with('\\')
        || (b.len() >= 2 && b[0].is_ascii_alphabetic() && b[1] == b':')
}

fn join(base: &str, rel: &str) -> String {
    if base.is_empty() {
        rel.to_owned()
    } else if base.ends_with('/') || base.ends_with('\\') {
        format!("{base}{rel}")
    } else {
        format!("{base}/{rel}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{shared_file, temp_files};

    // ---- small inline projects ----

    const CAMERA: &str = "<cameras><camera><id>1</id><unit>mm</unit>\
        <sensor>auto,4.8</sensor><image>640,480</image><focal>5</focal></camera></cameras>";

    const CTRL: &str = "# id,label,x,y,z\n1001,CP1,0,1,0\n1002,CP2,1,1,0\n1003,CP3,0,0,0\n";
    const IMAGES: &str = "# id, path\n1, img/a.jpg\n2, img/b.jpg\n";
    const PTS: &str = "# im,id,x,y,sxy\n1, 1001, 10.5, 20.25, 0.1\n1, 1002, 11, 21, 0.1\n\
                       2, 1001, 12, 22, 0.1\n2, 7, 13, 23, 0.1\n";

    fn script(ctrl: &str, image_pts: &str, ops: &str) -> String {
        format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<document dbat_script_version="1.0">
  <c>comment <!-- an XML comment inside --> <anything/></c>
  <meta><name>t</name><project_unit>m</project_unit></meta>
  <input base_dir="$HERE">
    {ctrl}
    <images image_base_dir="$DBAT"><file format="id,path">images.txt</file></images>
    {image_pts}
    {CAMERA}
  </input>
  <operations>{ops}</operations>
</document>
"#
        )
    }

    const CTRL_ELEMENT: &str =
        r#"<ctrl_pts><file format="id,label,x,y,z">ctrl.txt</file></ctrl_pts>"#;
    const PTS_ELEMENT: &str =
        r#"<image_pts><file format="im,id,x,y,sxy">pts.txt</file></image_pts>"#;

    /// Writes a project with `xml` and the default tables, `overrides` replacing or adding
    /// files, and reads it.
    fn read_project(
        name: &str,
        xml: &str,
        overrides: &[(&str, &str)],
    ) -> Result<DbatScript, IoError> {
        let mut files: Vec<(&str, &str)> = vec![
            ("project.xml", xml),
            ("ctrl.txt", CTRL),
            ("images.txt", IMAGES),
            ("pts.txt", PTS),
        ];
        for (f, content) in overrides {
            files.retain(|(g, _)| g != f);
            files.push((f, content));
        }
        let dir = temp_files(name, &files);
        let result = read_dbat_script(&dir.join("project.xml"));
        std::fs::remove_dir_all(&dir).unwrap();
        result
    }

    fn line_of(text: &str, needle: &str) -> usize {
        1 + text
            .lines()
            .position(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("`{needle}` not in the text"))
    }

    fn assert_parse(e: &IoError, file_ends: &str, line: usize, field: &str, message_has: &str) {
        match e {
            IoError::Parse {
                file,
                line: l,
                field: f,
                message,
            } => {
                assert!(file.ends_with(file_ends), "{e}");
                assert_eq!((*l, f.as_str()), (line, field), "{e}");
                assert!(message.contains(message_has), "{e}");
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    #[test]
    fn reads_a_small_project() {
        let ops = r#"<operation min_rays="3">check_ray_count</operation>
            <operation><set_initial_values><io>loaded</io><op><all>loaded</all></op></set_initial_values></operation>
            <operation>bundle_adjustment</operation>
            <operation>plot_everything</operation>
            <operation><datum type="gauge"><c>x</c><point>1001</point></datum></operation>"#;
        let s = read_project("small", &script(CTRL_ELEMENT, PTS_ELEMENT, ops), &[]).unwrap();
        assert_eq!(s.script_version.as_deref(), Some("1.0"));
        assert_eq!(s.meta.name.as_deref(), Some("t"));
        assert_eq!(s.meta.project_unit.as_deref(), Some("m"));
        assert_eq!(s.control_points.len(), 3);
        assert_eq!(s.control_points[2].id, 1003);
        assert_eq!(s.control_points[2].label.as_deref(), Some("CP3"));
        assert_eq!(s.control_points[1].pos, [1.0, 1.0, 0.0]);
        assert_eq!(s.control_points[1].sigma, [None; 3]);
        assert_eq!(
            (s.control_points[1].source, s.control_points[1].line),
            (0, 3)
        );
        assert!(s.check_points.is_empty());
        assert_eq!(s.images.len(), 2);
        assert_eq!(s.images[1].label, "b.jpg");
        assert_eq!(s.images[1].resolved_path, "$DBAT/img/b.jpg");
        assert_eq!(s.image_base_dir.raw.as_deref(), Some("$DBAT"));
        assert_eq!(s.image_points.len(), 4);
        let p = &s.image_points[0];
        assert_eq!(
            (p.image_id, p.point_id, p.x_px, p.y_px, p.sigma_px),
            (1, 1001, 10.5, 20.25, [Some(0.1); 2])
        );
        // Point 7 is a tie point: not an error.
        assert_eq!(s.image_points[3].point_id, 7);
        s.validate().unwrap();
        assert_eq!(s.cameras.len(), 1);
        let cam = &s.cameras[0];
        assert_eq!(
            cam.sensor,
            Some(SensorSize {
                width: AutoOr::Auto,
                height: 4.8
            })
        );
        assert_eq!(cam.image_size_px, Some([640, 480]));
        assert_eq!(s.sources.len(), 3);
        assert_eq!(
            s.sources.iter().map(|x| x.role).collect::<Vec<_>>(),
            [
                SourceRole::ControlPoints,
                SourceRole::Images,
                SourceRole::ImagePoints
            ]
        );
        let kinds: Vec<&OperationKind> = s.operations.iter().map(|o| &o.kind).collect();
        assert_eq!(
            kinds[0],
            &OperationKind::CheckRayCount { min_rays: Some(3) }
        );
        assert_eq!(
            kinds[1],
            &OperationKind::SetInitialValues(ParamGroups {
                io: Some(ParamSetting::Value("loaded".into())),
                eo: None,
                op: Some(ParamSetting::Map(vec![("all".into(), "loaded".into())])),
            })
        );
        assert_eq!(kinds[2], &OperationKind::BundleAdjustment);
        assert_eq!(
            kinds[3],
            &OperationKind::Other {
                name: "plot_everything".into(),
                attributes: vec![],
                children: String::new()
            }
        );
        let OperationKind::Other {
            name,
            attributes,
            children,
        } = kinds[4]
        else {
            panic!("{:?}", kinds[4]);
        };
        assert_eq!(name, "datum");
        assert_eq!(attributes, &[("type".to_owned(), "gauge".to_owned())]);
        assert_eq!(children, "<c>x</c><point>1001</point>");
        assert_eq!(
            s.operations[0].attributes,
            [("min_rays".to_owned(), "3".to_owned())]
        );
    }

    #[test]
    fn missing_file_names_the_xml_the_element_and_the_path() {
        let xml = script(CTRL_ELEMENT, PTS_ELEMENT, "");
        let dir = temp_files(
            "missing",
            &[
                ("project.xml", &xml),
                ("images.txt", IMAGES),
                ("pts.txt", PTS),
            ],
        );
        let e = read_dbat_script(&dir.join("project.xml")).unwrap_err();
        let IoError::MissingFile {
            file,
            line,
            element,
            path,
            ..
        } = &e
        else {
            panic!("{e:?}")
        };
        assert!(file.ends_with("project.xml"), "{e}");
        assert_eq!(*line, line_of(&xml, "ctrl.txt"));
        assert_eq!(element, "input/ctrl_pts/file");
        assert_eq!(path, &dir.join("ctrl.txt"));
        let shown = e.to_string();
        assert!(
            shown.contains("project.xml:") && shown.contains("`input/ctrl_pts/file`"),
            "{shown}"
        );
        assert!(
            shown.contains(&dir.join("ctrl.txt").display().to_string()),
            "{shown}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn malformed_number_names_file_line_and_field() {
        let pts = "# im,id,x,y,sxy\n1, 1001, 10.5, 20.25, 0.1\n1, 1002, 1o1, 21, 0.1\n";
        let e = read_project(
            "number",
            &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
            &[("pts.txt", pts)],
        )
        .unwrap_err();
        assert_parse(&e, "pts.txt", 3, "x", "expected a number, found `1o1`");
        assert!(
            e.to_string()
                .ends_with("pts.txt:3: field `x`: expected a number, found `1o1`"),
            "{e}"
        );
        // A record with the wrong number of values.
        let pts = "1, 1001, 10.5, 20.25\n";
        let e = read_project(
            "count",
            &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
            &[("pts.txt", pts)],
        )
        .unwrap_err();
        assert_parse(&e, "pts.txt", 1, "record", "expected 5 values");
    }

    #[test]
    fn sigma_must_be_positive() {
        let pts = "1, 1001, 10.5, 20.25, 0.1\n1, 1002, 11, 21, 0\n";
        let e = read_project(
            "sxy",
            &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
            &[("pts.txt", pts)],
        )
        .unwrap_err();
        assert_parse(&e, "pts.txt", 2, "sxy", "must be > 0");
        let ctrl = "1001,CP1,0,1,0,0.001\n1002,CP2,1,1,0,-0.001\n";
        let element = r#"<ctrl_pts><file format="id,label,x,y,z,sxyz">ctrl.txt</file></ctrl_pts>"#;
        let e = read_project(
            "sxyz",
            &script(element, PTS_ELEMENT, ""),
            &[("ctrl.txt", ctrl)],
        )
        .unwrap_err();
        assert_parse(&e, "ctrl.txt", 2, "sxyz", "must be > 0");
        // In an attribute of the XML.
        let element = r#"<image_pts><file format="im,id,x,y" sxy="0">pts2.txt</file></image_pts>"#;
        let xml = script(CTRL_ELEMENT, element, "");
        let e = read_project("sxy-attr", &xml, &[("pts2.txt", "1,1001,1,2\n")]).unwrap_err();
        assert_parse(
            &e,
            "project.xml",
            line_of(&xml, "pts2.txt"),
            "input/image_pts/file/@sxy",
            "must be > 0",
        );
    }

    #[test]
    fn attribute_sigma_replaces_the_table_sigma() {
        let element = r#"<image_pts><file format="im,id,x,y,sxy" sy="0.25">pts.txt</file>
                         <file format="id,im,x,y" sxy="1.0">more.txt</file></image_pts>"#;
        let s = read_project(
            "sigma",
            &script(CTRL_ELEMENT, element, ""),
            &[("more.txt", "1003, 2, 5, 6\n")],
        )
        .unwrap();
        assert_eq!(s.image_points[0].sigma_px, [Some(0.1), Some(0.25)]);
        let last = s.image_points.last().unwrap();
        assert_eq!(
            (last.image_id, last.point_id, last.sigma_px),
            (2, 1003, [Some(1.0); 2])
        );
        assert_eq!(last.source, 3);
        assert_eq!(
            s.sources[3].attributes,
            [("sxy".to_owned(), "1.0".to_owned())]
        );
    }

    #[test]
    fn unknown_image_id_is_reported_by_validate() {
        let pts = "1, 1001, 10.5, 20.25, 0.1\n3, 1002, 11, 21, 0.1\n9, 1002, 11, 21, 0.1\n3, 1001, 1, 2, 0.1\n";
        let s = read_project(
            "unknown-image",
            &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
            &[("pts.txt", pts)],
        )
        .unwrap();
        let e = s.validate().unwrap_err();
        assert_parse(&e, "pts.txt", 2, "im", "unknown image id 3");
        assert!(
            e.to_string()
                .contains("3 record(s) name unknown images, ids 3, 9"),
            "{e}"
        );
    }

    #[test]
    fn duplicate_ids_are_errors() {
        let ctrl = "1001,CP1,0,1,0\n1002,CP2,1,1,0\n1001,CP3,0,0,0\n";
        let e = read_project(
            "dup-ctrl",
            &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
            &[("ctrl.txt", ctrl)],
        )
        .unwrap_err();
        assert_parse(&e, "ctrl.txt", 3, "id", "duplicate id 1001");
        let images = "1, a.jpg\n2, b.jpg\n2, c.jpg\n";
        let e = read_project(
            "dup-images",
            &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
            &[("images.txt", images)],
        )
        .unwrap_err();
        assert_parse(&e, "images.txt", 3, "id", "duplicate id 2");
        let pts = "1, 1001, 10.5, 20.25, 0.1\n1, 1001, 11, 21, 0.1\n";
        let e = read_project(
            "dup-obs",
            &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
            &[("pts.txt", pts)],
        )
        .unwrap_err();
        assert_parse(
            &e,
            "pts.txt",
            2,
            "id",
            "point 1001 is measured twice in image 1",
        );
        // A control point that is also a check point.
        let both = format!(
            "{CTRL_ELEMENT}<check_pts><file format=\"id,label,x,y,z\">check.txt</file></check_pts>"
        );
        let e = read_project(
            "ctrl-and-check",
            &script(&both, PTS_ELEMENT, ""),
            &[("check.txt", "5,C5,0,0,0\n1002,X,1,1,0\n")],
        )
        .unwrap_err();
        assert_parse(
            &e,
            "check.txt",
            2,
            "id",
            "both a check point and a control point",
        );
    }

    #[test]
    fn malformed_xml_has_line_and_column() {
        let xml = "<?xml version=\"1.0\"?>\n<document>\n  <input>\n  </inpt>\n</document>\n";
        let e = read_project("bad-xml", xml, &[]).unwrap_err();
        let IoError::Xml { file, line, .. } = &e else {
            panic!("{e:?}")
        };
        assert!(file.ends_with("project.xml"));
        assert_eq!(*line, 4, "{e}");
        assert!(e.to_string().contains("project.xml:4:"), "{e}");
        // Not UTF-8.
        let dir = temp_files("not-utf8", &[]);
        std::fs::write(
            dir.join("p.xml"),
            b"<document>\n<meta>\xff</meta></document>",
        )
        .unwrap();
        let e = read_dbat_script(&dir.join("p.xml")).unwrap_err();
        assert!(
            matches!(
                e,
                IoError::Xml {
                    line: 2,
                    column: 7,
                    ..
                }
            ),
            "{e:?}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unknown_columns_and_elements_are_errors() {
        let element =
            r#"<ctrl_pts><file format="id,label,x,y,z,weight,colour">ctrl.txt</file></ctrl_pts>"#;
        let xml = script(element, PTS_ELEMENT, "");
        let e = read_project("columns", &xml, &[]).unwrap_err();
        assert_parse(
            &e,
            "project.xml",
            line_of(&xml, "weight"),
            "input/ctrl_pts/file/@format",
            "unknown columns `weight`, `colour`",
        );
        let element = r#"<ctrl_pts><file format="id,label,x,y">ctrl.txt</file></ctrl_pts>"#;
        let e = read_project("required", &script(element, PTS_ELEMENT, ""), &[]).unwrap_err();
        assert!(
            e.to_string().contains("lacks the required column `z`"),
            "{e}"
        );
        let element =
            r#"<ctrl_pts><file format="id,label,x,y,z,sx,sxyz">ctrl.txt</file></ctrl_pts>"#;
        let e = read_project("overlap", &script(element, PTS_ELEMENT, ""), &[]).unwrap_err();
        assert!(e.to_string().contains("column `sxyz` sets a value"), "{e}");
        let element = format!("{CTRL_ELEMENT}<gcp_pts/>");
        let e = read_project("element", &script(&element, PTS_ELEMENT, ""), &[]).unwrap_err();
        assert!(
            e.to_string()
                .contains("unknown element `<gcp_pts>` in `<input>`"),
            "{e}"
        );
        let xml = script(CTRL_ELEMENT, "", "");
        let e = read_project("no-image-pts", &xml, &[]).unwrap_err();
        assert!(e.to_string().contains("has no `<image_pts>`"), "{e}");
    }

    #[test]
    fn paths_with_dbat_are_kept_for_images_only() {
        let element = r#"<ctrl_pts><file format="id,label,x,y,z">$DBAT/ctrl.txt</file></ctrl_pts>"#;
        let e = read_project("dbat-var", &script(element, PTS_ELEMENT, ""), &[]).unwrap_err();
        assert!(e.to_string().contains("$DBAT"), "{e}");
        // An absolute path is not prefixed; a relative base_dir is relative to the XML.
        let dir = temp_files(
            "abs",
            &[
                ("sub/ctrl.txt", CTRL),
                ("sub/images.txt", IMAGES),
                ("sub/pts.txt", PTS),
            ],
        );
        let abs = dir.join("sub/ctrl.txt").display().to_string();
        let xml = script(
            &format!(r#"<ctrl_pts><file format="id,label,x,y,z">{abs}</file></ctrl_pts>"#),
            PTS_ELEMENT,
            "",
        )
        .replace("base_dir=\"$HERE\"", "base_dir=\"sub\"");
        std::fs::write(dir.join("project.xml"), &xml).unwrap();
        let s = read_dbat_script(&dir.join("project.xml")).unwrap();
        assert_eq!(s.sources[0].path, PathBuf::from(&abs));
        assert_eq!(s.base_dir.resolved, format!("{}/sub", dir.display()));
        assert_eq!(s.images[0].resolved_path, "$DBAT/img/a.jpg");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn filters_split_one_file_into_control_and_check_points() {
        let ctrl =
            "# id,label,x,y,z,sx,sy,sz\n1001,A,0,1,0,0.02,0.02,0.04\n1002,B,1,1,0,0.02,0.02,0.04\n\
                    1003,C,0,0,0,0.02,0.02,0.04\n";
        let fmt = "id,label,x,y,z,sx,sy,sz";
        let element = format!(
            r#"<ctrl_pts><file format="{fmt}">ctrl.txt</file><filter id="1002">remove</filter></ctrl_pts>
               <check_pts><file format="{fmt}">ctrl.txt</file><filter id=" 1002, 99 ">keep</filter></check_pts>"#
        );
        let s = read_project(
            "filters",
            &script(&element, PTS_ELEMENT, ""),
            &[("ctrl.txt", ctrl)],
        )
        .unwrap();
        assert_eq!(
            s.control_points.iter().map(|p| p.id).collect::<Vec<_>>(),
            [1001, 1003]
        );
        assert_eq!(
            s.check_points.iter().map(|p| p.id).collect::<Vec<_>>(),
            [1002]
        );
        assert_eq!(
            s.check_points[0].sigma,
            [Some(0.02), Some(0.02), Some(0.04)]
        );
        assert_eq!(s.sources[1].filters[0].ids, [1002, 99]);
        assert_eq!(s.sources[1].filters[0].action, FilterAction::Keep);
        let element = r#"<ctrl_pts><file format="id,label,x,y,z">ctrl.txt</file><filter id="1">drop</filter></ctrl_pts>"#;
        let e = read_project("bad-filter", &script(element, PTS_ELEMENT, ""), &[]).unwrap_err();
        assert!(e.to_string().contains("unknown filter `drop`"), "{e}");
    }

    #[test]
    fn prior_eo_and_camera_files() {
        let element = format!(
            r#"{CTRL_ELEMENT}<prior_eo><file format="id,x,y,z,sxyz,omega,phi,kappa,sang" units="degrees">eo.txt</file></prior_eo>"#
        );
        let eo = "1, 10, 20, 30, 0.05, 1, 2, 3, 0.1\n2, 11, 21, 31, 0.05, 4, 5, 6, 0.1\n";
        let xml = script(&element, PTS_ELEMENT, "")
            .replace(CAMERA, "<cameras><file>cam.xml</file></cameras>");
        let cam = r#"<?xml version="1.0"?><document dbat_camera_version="1.0"><cameras><camera>
            <id>4</id><cc>focal</cc><pp>default</pp><aspect>auto</aspect><K>1e-3,0,0</K>
            <calibration_info><std><cc>1e-5</cc></std></calibration_info></camera></cameras></document>"#;
        let s = read_project("prior-eo", &xml, &[("eo.txt", eo), ("cam.xml", cam)]).unwrap();
        assert_eq!(s.prior_eo_angle_unit, Some(AngleUnit::Degrees));
        assert_eq!(s.prior_eo.len(), 2);
        assert_eq!(s.prior_eo[1].position, Some([11.0, 21.0, 31.0]));
        assert_eq!(s.prior_eo[1].angles_omega_phi_kappa, Some([4.0, 5.0, 6.0]));
        assert_eq!(s.prior_eo[1].sigma_angles, [Some(0.1); 3]);
        s.validate().unwrap();
        let c = &s.cameras[0];
        assert_eq!(
            (c.id, c.cc, c.pp, c.aspect),
            (
                Some(4),
                Some(CameraConstant::Focal),
                Some(PrincipalPoint::Default),
                Some(AutoOr::Auto)
            )
        );
        assert_eq!(c.k.as_deref(), Some(&[1e-3, 0.0, 0.0][..]));
        assert_eq!(
            c.other,
            [(
                "calibration_info".to_owned(),
                "<std><cc>1e-5</cc></std>".to_owned()
            )]
        );
        assert_eq!(c.source, Some(s.sources.len() - 1));
        // Angles without a unit are rejected, as in DBAT.
        let element = format!(
            r#"{CTRL_ELEMENT}<prior_eo><file format="id,omega,phi,kappa">eo.txt</file></prior_eo>"#
        );
        let e = read_project(
            "no-unit",
            &script(&element, PTS_ELEMENT, ""),
            &[("eo.txt", "1,0,0,0\n")],
        )
        .unwrap_err();
        assert!(e.to_string().contains("no angle unit"), "{e}");
        // A prior for an unknown image is reported by validate.
        let element =
            format!(r#"{CTRL_ELEMENT}<prior_eo><file format="id,x,y,z">eo.txt</file></prior_eo>"#);
        let s = read_project(
            "eo-unknown",
            &script(&element, PTS_ELEMENT, ""),
            &[("eo.txt", "1,0,0,0\n5,0,0,0\n")],
        )
        .unwrap();
        assert_parse(
            &s.validate().unwrap_err(),
            "eo.txt",
            2,
            "id",
            "unknown image id 5",
        );
    }

    #[test]
    fn camera_values_are_checked() {
        let xml = script(CTRL_ELEMENT, PTS_ELEMENT, "")
            .replace("<focal>5</focal>", "<focal>five</focal>");
        let e = read_project("bad-focal", &xml, &[]).unwrap_err();
        assert_parse(
            &e,
            "project.xml",
            line_of(&xml, "five"),
            "input/cameras/camera/focal",
            "expected a number",
        );
        let xml = script(CTRL_ELEMENT, PTS_ELEMENT, "").replace("auto,4.8", "4.8");
        let e = read_project("bad-sensor", &xml, &[]).unwrap_err();
        assert!(
            e.to_string()
                .contains("field `input/cameras/camera/sensor`"),
            "{e}"
        );
    }

    // ---- the shipped scripts (DESIGN.md §5) ----

    #[test]
    fn reads_camcaldemo() {
        let Some(path) = shared_file("dbat/script/camcaldemo/camcaldemo.xml") else {
            return;
        };
        let s = read_dbat_script(&path).unwrap();
        s.validate().unwrap();
        assert_eq!(s.script_version.as_deref(), Some("1.0.0"));
        assert_eq!(s.meta.name.as_deref(), Some("Camcaldemo"));
        assert_eq!(s.meta.project_unit.as_deref(), Some("m"));
        assert_eq!(s.base_dir.raw.as_deref(), Some("$HERE"));
        assert_eq!(PathBuf::from(&s.base_dir.resolved), path.parent().unwrap());

        assert_eq!(s.control_points.len(), 4);
        let ids: Vec<u64> = s.control_points.iter().map(|p| p.id).collect();
        assert_eq!(ids, [1001, 1002, 1003, 1004]);
        assert_eq!(s.control_points[0].label.as_deref(), Some("CP1"));
        assert_eq!(s.control_points[0].pos, [0.0, 1.0, 0.0]);
        assert_eq!(s.control_points[3].pos, [1.0, 0.0, 0.0]);
        assert!(s.control_points.iter().all(|p| p.sigma == [None; 3]));
        assert!(s.check_points.is_empty());
        assert!(s.prior_eo.is_empty());

        assert_eq!(s.images.len(), 21);
        assert_eq!(s.images[0].id, 1);
        assert_eq!(s.images[0].path, "data/dbat/images/cam/P8250021.JPG");
        assert_eq!(s.images[0].label, "P8250021.JPG");
        assert_eq!(
            s.images[20].resolved_path,
            "$DBAT/data/dbat/images/cam/P8250041.JPG"
        );

        assert_eq!(s.image_points.len(), 2074);
        let first = &s.image_points[0];
        assert_eq!(
            (
                first.image_id,
                first.point_id,
                first.x_px,
                first.y_px,
                first.sigma_px
            ),
            (1, 2, 1429.1871, 1456.4278, [Some(0.1); 2])
        );
        let last = s.image_points.last().unwrap();
        assert_eq!(
            (last.image_id, last.point_id, last.x_px, last.y_px),
            (21, 90, 1516.1312, 57.9018)
        );
        assert!(s.image_points.iter().all(|p| p.sigma_px == [Some(0.1); 2]));
        let mut point_ids: Vec<u64> = s.image_points.iter().map(|p| p.point_id).collect();
        point_ids.sort_unstable();
        point_ids.dedup();
        assert_eq!(point_ids.len(), 100);

        assert_eq!(s.cameras.len(), 1);
        let c = &s.cameras[0];
        assert_eq!(c.id, Some(1));
        assert_eq!(c.name.as_deref(), Some("Olympus Camedia C4040Z"));
        assert_eq!(c.unit.as_deref(), Some("mm"));
        assert_eq!(
            c.sensor,
            Some(SensorSize {
                width: AutoOr::Auto,
                height: 5.43764
            })
        );
        assert_eq!(c.image_size_px, Some([2272, 1704]));
        assert_eq!(c.aspect, Some(AutoOr::Value(1.0)));
        assert_eq!(c.focal, Some(7.5));
        assert_eq!((c.model, c.n_k, c.n_p), (Some(3), Some(3), Some(2)));
        assert_eq!((c.cc, c.pp, c.k.as_ref(), c.skew), (None, None, None, None));

        let kinds: Vec<&OperationKind> = s.operations.iter().map(|o| &o.kind).collect();
        let map = |pairs: &[(&str, &str)]| {
            Some(ParamSetting::Map(
                pairs
                    .iter()
                    .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
                    .collect(),
            ))
        };
        assert_eq!(
            kinds,
            [
                &OperationKind::CheckRayCount { min_rays: Some(2) },
                &OperationKind::SetInitialValues(ParamGroups {
                    io: map(&[("all", "default")]),
                    eo: None,
                    op: map(&[("all", "loaded")]),
                }),
                &OperationKind::SetBundleEstimateParams(ParamGroups {
                    io: map(&[("all", "true"), ("skew", "false")]),
                    eo: map(&[("all", "true")]),
                    op: map(&[("all", "default")]),
                }),
                &OperationKind::SpatialResection,
                &OperationKind::ForwardIntersection,
                &OperationKind::BundleAdjustment,
            ]
        );
    }

    #[test]
    fn reads_sxb_with_its_check_points() {
        let Some(path) = shared_file("dbat/script/sxb/sxb.xml") else {
            return;
        };
        let s = read_dbat_script(&path).unwrap();
        s.validate().unwrap();
        assert_eq!(s.script_version.as_deref(), Some("1.0"));
        assert_eq!(s.images.len(), 5);
        assert_eq!(s.images[4].label, "9111.jpg");

        // 16 points in reference/sxb-control.txt; 351 and 410 are check points.
        assert_eq!(s.control_points.len(), 14);
        assert_eq!(s.check_points.len(), 2);
        let check: Vec<(u64, Option<&str>)> = s
            .check_points
            .iter()
            .map(|p| (p.id, p.label.as_deref()))
            .collect();
        assert_eq!(check, [(410, Some("B3.11")), (351, Some("B4.6"))]);
        assert!(!s.control_points.iter().any(|p| p.id == 351 || p.id == 410));
        let all = read_object_points(&s.sources[0].path, "id,label,x,y,z,sx,sy,sz").unwrap();
        assert_eq!(all.len(), 16);
        assert_eq!(s.sources[0].path, s.sources[1].path);
        assert_eq!(s.sources[0].filters[0].action, FilterAction::Remove);
        assert_eq!(s.sources[1].filters[0].action, FilterAction::Keep);
        assert_eq!(s.sources[1].filters[0].ids, [351, 410]);
        let p317 = &s.control_points[0];
        assert_eq!(p317.id, 317);
        assert_eq!(p317.pos, [999604.580, 112344.443, 139.453]);
        assert_eq!(p317.sigma, [Some(0.02), Some(0.02), Some(0.04)]);

        // 47 marked points with σ 0.5 px and 1149 smart points with σ 1.0 px (XML attributes).
        assert_eq!(s.image_points.len(), 47 + 1149);
        let (marked, smart) = s.image_points.split_at(47);
        assert!(marked.iter().all(|p| p.sigma_px == [Some(0.5); 2]));
        assert!(smart.iter().all(|p| p.sigma_px == [Some(1.0); 2]));
        assert_eq!(
            (
                marked[0].point_id,
                marked[0].image_id,
                marked[0].x_px,
                marked[0].y_px
            ),
            (317, 1, 5007.6667, 7275.6667)
        );
        let last = smart.last().unwrap();
        assert_eq!(
            (last.point_id, last.image_id, last.x_px, last.y_px),
            (67475, 5, 4236.3790, 10617.6950)
        );
        // Every control and check point is measured.
        for p in s.control_points.iter().chain(&s.check_points) {
            assert!(marked.iter().any(|m| m.point_id == p.id), "{}", p.id);
        }

        let c = &s.cameras[0];
        assert_eq!(c.id, None);
        assert_eq!(c.name.as_deref(), Some("Aerial camera"));
        assert_eq!(
            c.sensor,
            Some(SensorSize {
                width: AutoOr::Value(53.148),
                height: 77.976
            })
        );
        assert_eq!(c.image_size_px, Some([8858, 12996]));
        assert_eq!(
            (c.focal, c.cc),
            (Some(123.0), Some(CameraConstant::Value(123.9392)))
        );
        assert_eq!(c.pp, Some(PrincipalPoint::Value([26.577, 38.811])));
        assert_eq!(c.k.as_deref(), Some(&[0.0; 3][..]));
        assert_eq!(c.p.as_deref(), Some(&[0.0; 2][..]));
        assert_eq!(
            (c.model, c.skew, c.aspect),
            (Some(3), Some(0.0), Some(AutoOr::Value(1.0)))
        );
        assert_eq!((c.n_k, c.n_p), (None, None));

        assert_eq!(s.operations.len(), 6);
        assert_eq!(
            s.operations[1].kind,
            OperationKind::SetInitialValues(ParamGroups {
                io: Some(ParamSetting::Value("loaded".into())),
                eo: None,
                op: Some(ParamSetting::Value("loaded".into())),
            })
        );
        let OperationKind::SetBundleEstimateParams(groups) = &s.operations[2].kind else {
            panic!("{:?}", s.operations[2]);
        };
        assert_eq!(groups.io, Some(ParamSetting::Value("false".into())));
        assert_eq!(groups.eo.as_ref().and_then(|g| g.get("all")), Some("true"));
        assert_eq!(
            groups.op.as_ref().and_then(|g| g.get("all")),
            Some("default")
        );
    }

    #[test]
    fn reads_the_camera_documents_and_the_fake_camera_positions() {
        // DBAT's full-precision camcal result.
        // The values as written (17+ digits), parsed as the reader parses them.
        let f = |text: &str| text.parse::<f64>().unwrap();
        if let Some(path) = shared_file("dbat/script/camcaldemo/result/c4040z.xml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let cams = read_camera_document(&text, &path, 0).unwrap();
            assert_eq!(cams.len(), 1);
            let c = &cams[0];
            assert_eq!(c.name.as_deref(), Some("Olympus Camedia C4040Z"));
            assert_eq!(c.calibrated, Some(true));
            assert_eq!(c.image_size_px, Some([2272, 1704]));
            assert_eq!(
                c.sensor,
                Some(SensorSize {
                    width: AutoOr::Value(f("7.25301132255482273")),
                    height: f("5.43764000000000003")
                })
            );
            assert_eq!(c.aspect, Some(AutoOr::Value(f("0.999610402322309577"))));
            assert_eq!(c.cc, Some(CameraConstant::Value(f("7.45699532273933752"))));
            assert_eq!(
                c.pp,
                Some(PrincipalPoint::Value([
                    f("3.61546239970888994"),
                    f("2.61329279848268081")
                ]))
            );
            assert_eq!(
                c.k.as_deref(),
                Some(
                    &[
                        f("0.00458860662755811253"),
                        f("-4.51350997187018702e-05"),
                        f("-2.05253370760761127e-06")
                    ][..]
                )
            );
            assert_eq!(c.p.as_ref().map(Vec::len), Some(2));
        }
        // The camera file beside camcaldemo.xml (not named by it) is a template whose `<cc>` is
        // `0,0`: two values where DBAT reads one (its `sscanf` silently takes the first); this
        // reader rejects it.
        if let Some(path) = shared_file("dbat/script/camcaldemo/c4040z.xml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let e = read_camera_document(&text, &path, 0).unwrap_err();
            assert_parse(
                &e,
                "c4040z.xml",
                16,
                "cameras/camera/cc",
                "expected a number, found `0,0`",
            );
        }
        let Some(path) = shared_file("dbat/prague2016/sxb/ref/fake-camera-positions.txt") else {
            return;
        };
        let eo = read_prior_eo(&path, "label,x,y,z,sxyz", None).unwrap();
        assert_eq!(eo.len(), 4);
        assert_eq!(eo[0].label.as_deref(), Some("8811.jpg"));
        assert_eq!(eo[0].position, Some([999660.44, 112368.17, 1916.55]));
        assert_eq!(eo[3].sigma_position, [Some(0.05); 3]);
        assert_eq!(eo[0].angles_omega_phi_kappa, None);
    }
}
