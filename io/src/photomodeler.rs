//! PhotoModeler files as used by DBAT (<https://github.com/niclasborlin/dbat>, `data/dbat`,
//! `data/prague2016`): the "Bundle Soln" text export ([`read_pm_export`]), PhotoModeler's 2D
//! and 3D point tables ([`read_pm_2d_table`], [`read_pm_3d_table`]) and the control-point files
//! beside them ([`read_control_points`]).
//!
//! Every reader returns plain data that mirrors the file: values and units as in the file, the
//! unit in the field name where the file fixes it.
//!
//! # The "Bundle Soln" export (`*-pmexport.txt`)
//!
//! Whitespace-separated numbers in blank-line-separated sections; the layout below is the one
//! DBAT's reader `loadpm.m` expects and the shipped files have (`N` = 0-based photo number):
//!
//! ```text
//! title                                         e.g. "Bundle Soln PhotoModeler Calibration Project"
//! tolerance max_iterations [width_px height_px]
//! σ_photo σ_control σ_object σX0 σY0 σZ0 σκ σφ σω          default σ (9 values)
//! c xp yp fw fh K1 K2 K3 P1 P2                  default (project) camera
//! σ of the 10 camera values
//! N image-file-name                             ┐
//! N X0 Y0 Z0 κ φ ω                              │ one block per photo, the blocks end at a
//! N σX0 σY0 σZ0 σκ σφ σω                        │ blank line; the covariance line is blank in
//! [N cov_xy cov_xz cov_yz]   (usually blank)    │ all shipped files
//! N c xp yp fw fh K1 K2 K3 P1 P2                │ (the photo's camera)
//! N σ of the 10 camera values                   ┘
//!
//! id X Y Z σX σY σZ                             control points (the section may be empty)
//!
//! id X Y Z σX σY σZ                             object points (control points included)
//!
//! N id x y σx σy                                marked points (observations)
//!
//! feature n id_1 … id_n                         features
//!
//! N feature                                     feature visibility
//! ```
//!
//! Anything after the feature-visibility section is an error; a file may end after any
//! complete section. Photo numbers within a block must agree, and must be unique.
//!
//! ## Units and conventions
//!
//! * **Camera** ([`PmCamera`]): focal length, principal point and format size in mm; K1 in
//!   mm⁻², K2 in mm⁻⁴, K3 in mm⁻⁶, P1, P2 in mm⁻¹. The principal point (xp, yp) is measured from
//!   the **top-left corner** of the format, **xp to the right, yp down**.
//! * **Image coordinates** of marked points: **pixels, origin at the top-left corner of the
//!   image, x to the right, y down**. The pixel pitch is format size / image size
//!   (camcal: 5.43764 mm / 1704 px in y, 7.25319 mm / 2272 px in x: not exactly square).
//!   Whether integer coordinates are pixel centres or corners is not stated: **uncertain**.
//! * **Exterior orientation**: camera position (X0, Y0, Z0) in project units (m) and three
//!   angles in degrees, **in the file order κ, φ, ω** (DBAT's `loadpm.m`/`prob2dbatstruct.m`
//!   read them so: "stored as kappa, phi, omega in PM file"). They give the photogrammetric
//!   ω-φ-κ rotation (seed eq. 12) `rot_cam_from_map = R3(κ)·R2(φ)·R1(ω)` with the passive
//!   elementary rotations `R1(ω) = [[1,0,0],[0,cos ω,sin ω],[0,−sin ω,cos ω]]`,
//!   `R2(φ) = [[cos φ,0,−sin φ],[0,1,0],[sin φ,0,cos φ]]`,
//!   `R3(κ) = [[cos κ,sin κ,0],[−sin κ,cos κ,0],[0,0,1]]`; with `p = rot_cam_from_map·(X − X0)`
//!   the camera looks along −z and the collinearity equations are those of DESIGN.md §3:
//!   `x̄ + Δx = −c·p_x/p_z`, `ȳ + Δy = −c·p_y/p_z`, where `x̄ = u·pitch − xp` and
//!   `ȳ = yp − v·pitch` (mm, y up) for pixel coordinates (u, v), `r² = x̄² + ȳ²`,
//!   `Δx = x̄(K1r² + K2r⁴ + K3r⁶) + P1(r² + 2x̄²) + 2P2x̄ȳ`,
//!   `Δy = ȳ(K1r² + K2r⁴ + K3r⁶) + P2(r² + 2ȳ²) + 2P1x̄ȳ` — PhotoModeler's K and P enter with
//!   the *same* sign as in DESIGN.md's model. This was verified by re-projecting the object
//!   points with the exported (rounded) orientation: RMS 0.2–1.0 px per image on camcal (the
//!   opposite distortion sign gives 20–45 px, y up gives ~800 px) and 0.5–1.0 px on sxb. (DBAT's
//!   `prob2dbatstruct` negates yp, K and P when it converts to its own convention.)
//! * **Object points and control points**: project units (m); σ as exported. In the
//!   prague2016 *fixed* project every control σ is −1.778088, apparently PhotoModeler's marker
//!   of a fixed point; values are kept as given, negative or not.
//! * **Marked-point σ**: the file's last two columns, taken by DBAT as pixels (0.1 in camcal,
//!   as the DBAT script says; `loadpm.m`'s comment says mm). SmartPoints have σ 0 (sxb), which
//!   is how `loadpm.m` tells them apart; kept as given.
//! * **Frames**: the prague2016 exports are in PhotoModeler's internal frame, a translation of
//!   the control frame: cam `(−0.5, 0.5, 0)` for control point 1001 at `(0, 1, 0)`, i.e. an
//!   offset of (0.5, 0.5, 0) m; sxb an offset of (999779.506, 112260.591, 139.832) m. The
//!   offset is in no file; the 2D/3D tables are in the control frame ("Translate - Active").
//!   The `dbat/pmexports/camcal-pmexport.txt` export is in the control frame.
//! * Object point ids are not checked for uniqueness: `loadpm.m` renumbers SmartPoint ids that
//!   collide with normal ids, so a valid file may repeat an id.
//!
//! # PhotoModeler tables (`*-2dpts.txt`, `*-2dsmartpts.txt`, `*-3dpts.txt`, `*-3dsmartpts.txt`)
//!
//! A preamble (`Project Units: meters`, `Units & Scale - Active, …`), a blank line, a header
//! line naming the columns, then one comma-separated row per point or observation; fields may
//! be `"`-quoted (lists such as `"1,2,3"`), lines end in CR CR LF in the shipped files.
//! Columns are found by name, so their order and number may vary (the 3D and 3D-smart tables
//! differ); known columns are typed, the others are kept as text in `extra`. In these tables
//! **photo numbers are 1-based** (`Photo #` 1 is photo 0 of the export). The residuals of the 2D
//! table are in pixels; their sign convention (observed − computed or the reverse) is not
//! stated: **uncertain**. A precision of `fixed` (fixed control points) is
//! [`PmPrecision::Fixed`].
//!
//! # Control-point files (`ref/ctrlpts-*.txt`, `ref/camcal-*.txt`)
//!
//! DBAT tables (see [`crate::dbat`]): `#` comments, comma or whitespace separated, one point a
//! line: `id,x,y,z` (4 fields), `id,label,x,y,z` (5), `id,label,x,y,z,σxyz` (6) or
//! `id,label,x,y,z,σx,σy,σz` (8), the layout chosen by the first data line; every σ > 0.
//!
//! # Errors
//!
//! [`IoError::Parse`] with file, line and field (`image[3].omega_deg`,
//! `marked_point[17].x_px`, `X (pixels)`, …); a file that cannot be opened is
//! [`IoError::Open`].

use std::collections::HashMap;
use std::path::Path;

use crate::dbat::{self, ObjectPoint};
use crate::text::{
    is_blank_or_comment, number, numbered_lines, parse_error, read_text, show, split_quoted_csv,
    split_record, unsigned,
};
use crate::IoError;

// =============================================================================================
// The "Bundle Soln" export

/// A PhotoModeler "Bundle Soln" text export.
#[derive(Debug, Clone, PartialEq)]
pub struct PmExport {
    /// Line 1.
    pub title: String,
    /// Line 2: the required solution tolerance.
    pub tolerance: f64,
    /// Line 2: the maximum number of iterations.
    pub max_iterations: u64,
    /// Line 2, if present: image width and height in pixels.
    pub image_size_px: Option<[u32; 2]>,
    /// Line 3.
    pub default_sigmas: PmDefaultSigmas,
    /// Line 4: the project's (default) camera.
    pub camera: PmCamera,
    /// Line 5: σ of [`Self::camera`], same units.
    pub camera_sigma: PmCamera,
    pub images: Vec<PmImage>,
    pub control_points: Vec<PmPoint>,
    /// Object points, control points included.
    pub object_points: Vec<PmPoint>,
    /// Marked points: the image observations.
    pub marked_points: Vec<PmMarkedPoint>,
    pub features: Vec<PmFeature>,
    pub feature_visibility: Vec<PmFeatureVisibility>,
}

/// Line 3 of the export: default standard deviations (as `loadpm.m` names them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PmDefaultSigmas {
    /// Photo coordinates; `loadpm.m` documents mm, the value is 1.0 in every shipped file, and
    /// the marked-point σ are pixels: the unit is **uncertain**.
    pub photo_coordinate: f64,
    /// Control points, project units (m).
    pub control_point: f64,
    /// Object points, project units (m).
    pub object_point: f64,
    /// Camera position X0, Y0, Z0, project units (m).
    pub camera_position: [f64; 3],
    /// Camera angles in degrees, in the file's order κ, φ, ω.
    pub camera_angles_kappa_phi_omega_deg: [f64; 3],
}

/// A PhotoModeler camera (or the σ of one, same units): the ten values of line 4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PmCamera {
    /// Calibrated focal length c.
    pub focal_mm: f64,
    /// (xp, yp) from the top-left corner of the format, x right, y down.
    pub principal_point_mm: [f64; 2],
    /// Format (sensor) width and height.
    pub format_size_mm: [f64; 2],
    pub k1_per_mm2: f64,
    pub k2_per_mm4: f64,
    pub k3_per_mm6: f64,
    pub p1_per_mm: f64,
    pub p2_per_mm: f64,
}

/// Exterior orientation (or its σ) as exported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PmExteriorOrientation {
    /// Camera position X0, Y0, Z0 in project units (m).
    pub position: [f64; 3],
    /// κ, φ, ω in degrees (file columns 5, 6, 7; see the module docs for the rotation).
    pub kappa_deg: f64,
    pub phi_deg: f64,
    pub omega_deg: f64,
}

/// One photo block of the export.
#[derive(Debug, Clone, PartialEq)]
pub struct PmImage {
    /// The 0-based photo number `N` of the block (used by the marked points).
    pub photo: u64,
    /// The image file name as exported (e.g. `data/dbat/images/cam/P8250021.JPG`).
    pub name: String,
    pub eo: PmExteriorOrientation,
    pub eo_sigma: PmExteriorOrientation,
    /// Camera-position covariances (xy, xz, yz), if the line is not blank.
    pub position_covariance: Option<[f64; 3]>,
    /// The photo's camera.
    pub camera: PmCamera,
    pub camera_sigma: PmCamera,
    /// 1-based line of the block's first line.
    pub line: usize,
}

/// A control or object point of the export.
#[derive(Debug, Clone, PartialEq)]
pub struct PmPoint {
    pub id: u64,
    /// X, Y, Z in project units (m).
    pub pos: [f64; 3],
    /// σ of X, Y, Z as exported (may be negative for fixed control; see the module docs).
    pub sigma: [f64; 3],
    pub line: usize,
}

/// A marked point: one observation.
#[derive(Debug, Clone, PartialEq)]
pub struct PmMarkedPoint {
    /// 0-based photo number (as in [`PmImage::photo`]).
    pub photo: u64,
    pub id: u64,
    /// Pixels, origin top-left, y down.
    pub x_px: f64,
    pub y_px: f64,
    /// σ of x, y (pixels as DBAT uses them; 0 for SmartPoints).
    pub sigma_px: [f64; 2],
    pub line: usize,
}

/// A feature: a numbered list of point ids.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PmFeature {
    pub id: u64,
    pub points: Vec<u64>,
    pub line: usize,
}

/// Feature visibility: `feature` is seen in (0-based) `photo`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PmFeatureVisibility {
    pub photo: u64,
    pub feature: u64,
    pub line: usize,
}

/// Reads a PhotoModeler "Bundle Soln" export. See the module docs.
pub fn read_pm_export(path: &Path) -> Result<PmExport, IoError> {
    let text = read_text(path)?;
    parse_pm_export(&text, &path.display().to_string())
}

/// Parses the text of a "Bundle Soln" export; `file` names it in errors.
pub fn parse_pm_export(text: &str, file: &str) -> Result<PmExport, IoError> {
    let mut c = Cursor {
        lines: numbered_lines(text).collect(),
        pos: 0,
        file,
    };
    let (_, title) = c.expect("title")?;
    let title = title.trim().to_owned();

    let (line, content) = c.expect("tolerance")?;
    let tokens: Vec<&str> = content.split_whitespace().collect();
    if tokens.len() != 2 && tokens.len() != 4 {
        return Err(parse_error(
            file,
            line,
            "header.tolerance",
            format!(
                "expected `tolerance max_iterations [width height]` (2 or 4 values), found {}",
                tokens.len()
            ),
        ));
    }
    let tolerance = number(file, line, "header.tolerance", tokens[0])?;
    let max_iterations = unsigned(file, line, "header.max_iterations", tokens[1])?;
    let image_size_px = if tokens.len() == 4 {
        let w = pixels(file, line, "header.width_px", tokens[2])?;
        let h = pixels(file, line, "header.height_px", tokens[3])?;
        Some([w, h])
    } else {
        None
    };

    let (line, content) = c.expect("default_sigma")?;
    let s = numbers(file, line, content, &DEFAULT_SIGMA_NAMES, "default_sigma")?;
    let default_sigmas = PmDefaultSigmas {
        photo_coordinate: s[0],
        control_point: s[1],
        object_point: s[2],
        camera_position: [s[3], s[4], s[5]],
        camera_angles_kappa_phi_omega_deg: [s[6], s[7], s[8]],
    };
    let (line, content) = c.expect("camera")?;
    let camera = pm_camera(&numbers(file, line, content, &CAMERA_NAMES, "camera")?);
    let (line, content) = c.expect("camera_sigma")?;
    let camera_sigma = pm_camera(&numbers(
        file,
        line,
        content,
        &CAMERA_NAMES,
        "camera_sigma",
    )?);

    // Photo blocks, up to a blank line (or the end of the file).
    let mut images: Vec<PmImage> = Vec::new();
    let mut first_line_of_photo: HashMap<u64, usize> = HashMap::new();
    while let Some((line, content)) = c.next_line() {
        if content.trim().is_empty() {
            break;
        }
        let i = images.len();
        let field = |name: &str| format!("image[{i}].{name}");
        let trimmed = content.trim_start();
        let number_end = trimmed
            .find(|ch: char| ch.is_whitespace())
            .unwrap_or(trimmed.len());
        let photo = unsigned(file, line, &field("photo"), &trimmed[..number_end])?;
        let name = trimmed[number_end..].trim().to_owned();
        if name.is_empty() {
            return Err(parse_error(
                file,
                line,
                field("name"),
                "the photo has no image name",
            ));
        }
        if let Some(first) = first_line_of_photo.insert(photo, line) {
            return Err(parse_error(
                file,
                line,
                field("photo"),
                format!("duplicate photo number {photo} (first on line {first})"),
            ));
        }
        let block_line = |c: &mut Cursor, what: &str| -> Result<(usize, Vec<f64>), IoError> {
            let (line, content) = c.expect(&field(what))?;
            let tokens: Vec<&str> = content.split_whitespace().collect();
            Ok((
                line,
                tokens_after_photo(file, line, &field(what), &tokens, photo)?,
            ))
        };
        let (l, eo) = block_line(&mut c, "eo")?;
        let eo = pm_eo(file, l, &field("eo"), &eo)?;
        let (l, eo_sigma) = block_line(&mut c, "eo_sigma")?;
        let eo_sigma = pm_eo(file, l, &field("eo_sigma"), &eo_sigma)?;
        let (l, content) = c.expect(&field("position_covariance"))?;
        let position_covariance = if content.trim().is_empty() {
            None
        } else {
            let tokens: Vec<&str> = content.split_whitespace().collect();
            let v = tokens_after_photo(file, l, &field("position_covariance"), &tokens, photo)?;
            Some(exactly::<3>(file, l, &field("position_covariance"), &v)?)
        };
        let (l, cam) = block_line(&mut c, "camera")?;
        let cam = exactly::<10>(file, l, &field("camera"), &cam)?;
        let (l, cam_sigma) = block_line(&mut c, "camera_sigma")?;
        let cam_sigma = exactly::<10>(file, l, &field("camera_sigma"), &cam_sigma)?;
        images.push(PmImage {
            photo,
            name,
            eo,
            eo_sigma,
            position_covariance,
            camera: pm_camera(&cam),
            camera_sigma: pm_camera(&cam_sigma),
            line,
        });
    }

    let control_points =
        c.section(|line, tokens, i| pm_point(file, line, tokens, "control_point", i))?;
    let object_points =
        c.section(|line, tokens, i| pm_point(file, line, tokens, "object_point", i))?;
    let marked_points = c.section(|line, tokens, i| {
        let v = |k: usize, name: &str| {
            number(file, line, &format!("marked_point[{i}].{name}"), tokens[k])
        };
        count_is(
            file,
            line,
            tokens,
            6,
            &format!("marked_point[{i}]"),
            "photo id x y σx σy",
        )?;
        Ok(PmMarkedPoint {
            photo: unsigned(file, line, &format!("marked_point[{i}].photo"), tokens[0])?,
            id: unsigned(file, line, &format!("marked_point[{i}].id"), tokens[1])?,
            x_px: v(2, "x_px")?,
            y_px: v(3, "y_px")?,
            sigma_px: [v(4, "sigma_x_px")?, v(5, "sigma_y_px")?],
            line,
        })
    })?;
    let features = c.section(|line, tokens, i| {
        let field = format!("feature[{i}]");
        if tokens.len() < 2 {
            return Err(parse_error(
                file,
                line,
                &field,
                "expected `feature n id_1 … id_n`",
            ));
        }
        let id = unsigned(file, line, &format!("{field}.id"), tokens[0])?;
        let n = unsigned(file, line, &format!("{field}.count"), tokens[1])?;
        if n != (tokens.len() - 2) as u64 {
            return Err(parse_error(
                file,
                line,
                format!("{field}.count"),
                format!("says {n} points, the line has {}", tokens.len() - 2),
            ));
        }
        let points = tokens[2..]
            .iter()
            .map(|t| unsigned(file, line, &format!("{field}.point"), t))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(PmFeature { id, points, line })
    })?;
    let feature_visibility = c.section(|line, tokens, i| {
        let field = format!("feature_visibility[{i}]");
        count_is(file, line, tokens, 2, &field, "photo feature")?;
        Ok(PmFeatureVisibility {
            photo: unsigned(file, line, &format!("{field}.photo"), tokens[0])?,
            feature: unsigned(file, line, &format!("{field}.feature"), tokens[1])?,
            line,
        })
    })?;
    while let Some((line, content)) = c.next_line() {
        if !content.trim().is_empty() {
            return Err(parse_error(
                file,
                line,
                "end of file",
                format!(
                    "unexpected content after the feature-visibility section: `{}`",
                    show(content.trim())
                ),
            ));
        }
    }
    Ok(PmExport {
        title,
        tolerance,
        max_iterations,
        image_size_px,
        default_sigmas,
        camera,
        camera_sigma,
        images,
        control_points,
        object_points,
        marked_points,
        features,
        feature_visibility,
    })
}

const DEFAULT_SIGMA_NAMES: [&str; 9] = [
    "photo_coordinate",
    "control_point",
    "object_point",
    "x0",
    "y0",
    "z0",
    "kappa_deg",
    "phi_deg",
    "omega_deg",
];

const CAMERA_NAMES: [&str; 10] = [
    "focal_mm",
    "xp_mm",
    "yp_mm",
    "format_width_mm",
    "format_height_mm",
    "k1",
    "k2",
    "k3",
    "p1",
    "p2",
];

const EO_NAMES: [&str; 6] = ["x0", "y0", "z0", "kappa_deg", "phi_deg", "omega_deg"];

struct Cursor<'a> {
    lines: Vec<(usize, &'a str)>,
    pos: usize,
    file: &'a str,
}

impl<'a> Cursor<'a> {
    fn next_line(&mut self) -> Option<(usize, &'a str)> {
        let line = self.lines.get(self.pos).copied();
        self.pos += usize::from(line.is_some());
        line
    }

    /// The next line, or an end-of-file error naming `field`.
    fn expect(&mut self, field: &str) -> Result<(usize, &'a str), IoError> {
        self.next_line().ok_or_else(|| {
            let last = self.lines.last().map_or(1, |(n, _)| *n);
            parse_error(self.file, last, field, "unexpected end of file")
        })
    }

    /// Parses lines up to a blank line (consumed) or the end of the file.
    fn section<T>(
        &mut self,
        mut row: impl FnMut(usize, &[&str], usize) -> Result<T, IoError>,
    ) -> Result<Vec<T>, IoError> {
        let mut out = Vec::new();
        while let Some((line, content)) = self.next_line() {
            let tokens: Vec<&str> = content.split_whitespace().collect();
            if tokens.is_empty() {
                break;
            }
            out.push(row(line, &tokens, out.len())?);
        }
        Ok(out)
    }
}

fn pixels(file: &str, line: usize, field: &str, token: &str) -> Result<u32, IoError> {
    let v = unsigned(file, line, field, token)?;
    u32::try_from(v)
        .map_err(|_| parse_error(file, line, field, format!("image size {v} is too large")))
}

fn count_is(
    file: &str,
    line: usize,
    tokens: &[&str],
    n: usize,
    field: &str,
    layout: &str,
) -> Result<(), IoError> {
    if tokens.len() == n {
        Ok(())
    } else {
        Err(parse_error(
            file,
            line,
            field,
            format!("expected {n} values (`{layout}`), found {}", tokens.len()),
        ))
    }
}

/// Exactly `names.len()` numbers on a line.
fn numbers(
    file: &str,
    line: usize,
    content: &str,
    names: &[&str],
    prefix: &str,
) -> Result<Vec<f64>, IoError> {
    let tokens: Vec<&str> = content.split_whitespace().collect();
    if tokens.len() != names.len() {
        return Err(parse_error(
            file,
            line,
            prefix,
            format!(
                "expected {} values ({}), found {}",
                names.len(),
                names.join(" "),
                tokens.len()
            ),
        ));
    }
    tokens
        .iter()
        .zip(names)
        .map(|(t, n)| number(file, line, &format!("{prefix}.{n}"), t))
        .collect()
}

/// The numbers of a photo-block line after its leading photo number, which must be `photo`.
fn tokens_after_photo(
    file: &str,
    line: usize,
    field: &str,
    tokens: &[&str],
    photo: u64,
) -> Result<Vec<f64>, IoError> {
    let Some((first, rest)) = tokens.split_first() else {
        return Err(parse_error(
            file,
            line,
            field,
            "unexpected blank line inside a photo block",
        ));
    };
    let n = unsigned(file, line, &format!("{field}.photo"), first)?;
    if n != photo {
        return Err(parse_error(
            file,
            line,
            format!("{field}.photo"),
            format!("photo number {n} inside the block of photo {photo}"),
        ));
    }
    let names: Vec<String> = match rest.len() {
        6 => EO_NAMES.iter().map(|s| (*s).to_owned()).collect(),
        10 => CAMERA_NAMES.iter().map(|s| (*s).to_owned()).collect(),
        n => (0..n).map(|k| format!("value[{k}]")).collect(),
    };
    rest.iter()
        .zip(&names)
        .map(|(t, n)| number(file, line, &format!("{field}.{n}"), t))
        .collect()
}

fn exactly<const N: usize>(
    file: &str,
    line: usize,
    field: &str,
    values: &[f64],
) -> Result<[f64; N], IoError> {
    <[f64; N]>::try_from(values).map_err(|_| {
        parse_error(
            file,
            line,
            field,
            format!(
                "expected the photo number and {N} values, found {} values",
                values.len()
            ),
        )
    })
}

fn pm_eo(
    file: &str,
    line: usize,
    field: &str,
    v: &[f64],
) -> Result<PmExteriorOrientation, IoError> {
    let v = exactly::<6>(file, line, field, v)?;
    Ok(PmExteriorOrientation {
        position: [v[0], v[1], v[2]],
        kappa_deg: v[3],
        phi_deg: v[4],
        omega_deg: v[5],
    })
}

fn pm_camera(v: &[f64]) -> PmCamera {
    PmCamera {
        focal_mm: v[0],
        principal_point_mm: [v[1], v[2]],
        format_size_mm: [v[3], v[4]],
        k1_per_mm2: v[5],
        k2_per_mm4: v[6],
        k3_per_mm6: v[7],
        p1_per_mm: v[8],
        p2_per_mm: v[9],
    }
}

fn pm_point(
    file: &str,
    line: usize,
    tokens: &[&str],
    kind: &str,
    i: usize,
) -> Result<PmPoint, IoError> {
    let field = |name: &str| format!("{kind}[{i}].{name}");
    count_is(
        file,
        line,
        tokens,
        7,
        &format!("{kind}[{i}]"),
        "id X Y Z σX σY σZ",
    )?;
    let v = |k: usize, name: &str| number(file, line, &field(name), tokens[k]);
    Ok(PmPoint {
        id: unsigned(file, line, &field("id"), tokens[0])?,
        pos: [v(1, "x")?, v(2, "y")?, v(3, "z")?],
        sigma: [v(4, "sigma_x")?, v(5, "sigma_y")?, v(6, "sigma_z")?],
        line,
    })
}

// =============================================================================================
// PhotoModeler tables

/// A precision cell of the 3D table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PmPrecision {
    /// `fixed`: a fixed control point.
    Fixed,
    /// A standard deviation in project units (m).
    Sigma(f64),
}

/// The preamble and header of a PhotoModeler table.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PmTableHeader {
    /// `Project Units: meters` → `meters`.
    pub project_units: Option<String>,
    /// The non-blank lines before the header line, as written.
    pub preamble: Vec<String>,
    /// The column names of the header line, in order.
    pub columns: Vec<String>,
}

/// A PhotoModeler 2D point table (`*-2dpts.txt`, `*-2dsmartpts.txt`).
#[derive(Debug, Clone, PartialEq)]
pub struct PmTable2d {
    pub header: PmTableHeader,
    pub rows: Vec<PmObservation2d>,
}

/// One row of a 2D table: an observation with PhotoModeler's residual.
#[derive(Debug, Clone, PartialEq)]
pub struct PmObservation2d {
    /// `Object Point ID`.
    pub point_id: u64,
    /// `Photo #`: **1-based** photo number.
    pub photo: u64,
    /// `X (pixels)`, `Y (pixels)`: origin top-left, y down.
    pub x_px: f64,
    pub y_px: f64,
    /// `Residual X`, `Residual Y`, `Residual Vector` (pixels; sign convention not stated).
    pub residual_x_px: Option<f64>,
    pub residual_y_px: Option<f64>,
    pub residual_vector_px: Option<f64>,
    /// `Mark Type` (`LSM Circular`, `Non-sub-pixel`, `SmartPoint`, …).
    pub mark_type: Option<String>,
    pub layer: Option<String>,
    pub material: Option<String>,
    pub tagged: Option<String>,
    /// Other columns as `(name, text)`.
    pub extra: Vec<(String, String)>,
    pub line: usize,
}

/// A PhotoModeler 3D point table (`*-3dpts.txt`, `*-3dsmartpts.txt`).
#[derive(Debug, Clone, PartialEq)]
pub struct PmTable3d {
    pub header: PmTableHeader,
    pub rows: Vec<PmPoint3d>,
}

/// One row of a 3D table. Empty cells and `n/a` are `None`.
#[derive(Debug, Clone, PartialEq)]
pub struct PmPoint3d {
    /// `Id`.
    pub id: u64,
    /// `Name`.
    pub name: Option<String>,
    /// `Photos (used)`: 1-based photo numbers.
    pub photos_used: Option<Vec<u64>>,
    /// `X/Y/Z (project units)`.
    pub pos: [f64; 3],
    /// `X/Y/Z Precision` (project units) or `fixed`.
    pub precision: Option<[PmPrecision; 3]>,
    /// `Precision Vector Length`.
    pub precision_vector_length: Option<PmPrecision>,
    /// `Tightness (percent)`.
    pub tightness_percent: Option<f64>,
    /// `Tightness (project units)`.
    pub tightness: Option<f64>,
    /// `Angle (deg.)`: the largest intersection angle.
    pub angle_deg: Option<f64>,
    /// `Control Name`.
    pub control_name: Option<String>,
    /// `RMS Residual (pixels)`, `Largest Residual (pixels)`.
    pub rms_residual_px: Option<f64>,
    pub largest_residual_px: Option<f64>,
    /// `Photo Largest Residual` (1-based).
    pub photo_largest_residual: Option<u64>,
    /// `Type` (`Control`, `Regular`, `SmartPoint`).
    pub point_type: Option<String>,
    /// `Use In Processing`, `Frozen` (`yes`/`no`).
    pub use_in_processing: Option<bool>,
    pub frozen: Option<bool>,
    /// `Photos (marked)`: 1-based photo numbers.
    pub photos_marked: Option<Vec<u64>>,
    /// Other columns as `(name, text)`.
    pub extra: Vec<(String, String)>,
    pub line: usize,
}

/// Reads a PhotoModeler 2D point table. Required columns: `Object Point ID`, `Photo #`,
/// `X (pixels)`, `Y (pixels)`.
pub fn read_pm_2d_table(path: &Path) -> Result<PmTable2d, IoError> {
    let text = read_text(path)?;
    let file = path.display().to_string();
    let table = Table::parse(
        &text,
        &file,
        "Object Point ID",
        &["Photo #", "X (pixels)", "Y (pixels)"],
    )?;
    let mut rows = Vec::new();
    for (line, cells) in &table.rows {
        let r = Row {
            table: &table,
            cells,
            line: *line,
            file: &file,
        };
        rows.push(PmObservation2d {
            point_id: r.required_unsigned("Object Point ID")?,
            photo: r.required_unsigned("Photo #")?,
            x_px: r.required_number("X (pixels)")?,
            y_px: r.required_number("Y (pixels)")?,
            residual_x_px: r.number("Residual X")?,
            residual_y_px: r.number("Residual Y")?,
            residual_vector_px: r.number("Residual Vector")?,
            mark_type: r.text("Mark Type"),
            layer: r.text("Layer"),
            material: r.text("Material"),
            tagged: r.text("Tagged"),
            extra: r.extra(&[
                "Object Point ID",
                "Photo #",
                "X (pixels)",
                "Y (pixels)",
                "Residual X",
                "Residual Y",
                "Residual Vector",
                "Mark Type",
                "Layer",
                "Material",
                "Tagged",
            ]),
            line: *line,
        });
    }
    Ok(PmTable2d {
        header: table.header,
        rows,
    })
}

/// Reads a PhotoModeler 3D point table. Required columns: `Id`, `X (project units)`,
/// `Y (project units)`, `Z (project units)`.
pub fn read_pm_3d_table(path: &Path) -> Result<PmTable3d, IoError> {
    let text = read_text(path)?;
    let file = path.display().to_string();
    const X: &str = "X (project units)";
    const Y: &str = "Y (project units)";
    const Z: &str = "Z (project units)";
    let table = Table::parse(&text, &file, "Id", &[X, Y, Z])?;
    const KNOWN: [&str; 21] = [
        "Id",
        "Name",
        "Photos (used)",
        X,
        Y,
        Z,
        "X Precision",
        "Y Precision",
        "Z Precision",
        "Precision Vector Length",
        "Tightness (percent)",
        "Tightness (project units)",
        "Angle (deg.)",
        "Control Name",
        "RMS Residual (pixels)",
        "Largest Residual (pixels)",
        "Photo Largest Residual",
        "Type",
        "Use In Processing",
        "Frozen",
        "Photos (marked)",
    ];
    let mut rows = Vec::new();
    for (line, cells) in &table.rows {
        let r = Row {
            table: &table,
            cells,
            line: *line,
            file: &file,
        };
        let precision = match (
            r.precision("X Precision")?,
            r.precision("Y Precision")?,
            r.precision("Z Precision")?,
        ) {
            (Some(x), Some(y), Some(z)) => Some([x, y, z]),
            _ => None,
        };
        rows.push(PmPoint3d {
            id: r.required_unsigned("Id")?,
            name: r.text("Name"),
            photos_used: r.list("Photos (used)")?,
            pos: [
                r.required_number(X)?,
                r.required_number(Y)?,
                r.required_number(Z)?,
            ],
            precision,
            precision_vector_length: r.precision("Precision Vector Length")?,
            tightness_percent: r.number("Tightness (percent)")?,
            tightness: r.number("Tightness (project units)")?,
            angle_deg: r.number("Angle (deg.)")?,
            control_name: r.text("Control Name"),
            rms_residual_px: r.number("RMS Residual (pixels)")?,
            largest_residual_px: r.number("Largest Residual (pixels)")?,
            photo_largest_residual: r.unsigned("Photo Largest Residual")?,
            point_type: r.text("Type"),
            use_in_processing: r.yes_no("Use In Processing")?,
            frozen: r.yes_no("Frozen")?,
            photos_marked: r.list("Photos (marked)")?,
            extra: r.extra(&KNOWN),
            line: *line,
        });
    }
    Ok(PmTable3d {
        header: table.header,
        rows,
    })
}

/// A table split into header and rows of cells.
struct Table {
    header: PmTableHeader,
    index: HashMap<String, usize>,
    rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    /// The header is the first line whose first cell is `key`; `required` more columns must
    /// be present.
    fn parse(text: &str, file: &str, key: &str, required: &[&str]) -> Result<Table, IoError> {
        let mut header = PmTableHeader::default();
        let mut lines = numbered_lines(text);
        let mut header_line = 0;
        for (line, content) in lines.by_ref() {
            if content.trim().is_empty() {
                continue;
            }
            let cells =
                split_quoted_csv(content).map_err(|m| parse_error(file, line, "header", m))?;
            if cells.first().map(String::as_str) == Some(key) {
                header.columns = cells;
                header_line = line;
                break;
            }
            if let Some(units) = content.trim().strip_prefix("Project Units:") {
                header.project_units = Some(units.trim().to_owned());
            }
            header.preamble.push(content.trim().to_owned());
        }
        if header.columns.is_empty() {
            return Err(parse_error(
                file,
                numbered_lines(text).last().map_or(1, |(n, _)| n),
                "header",
                format!("no header line starting with the column `{key}`"),
            ));
        }
        let mut index = HashMap::new();
        for (i, name) in header.columns.iter().enumerate() {
            if index.insert(name.clone(), i).is_some() {
                return Err(parse_error(
                    file,
                    header_line,
                    "header",
                    format!("duplicate column `{}`", show(name)),
                ));
            }
        }
        let missing: Vec<String> = required
            .iter()
            .filter(|c| !index.contains_key(**c))
            .map(|c| format!("`{c}`"))
            .collect();
        if !missing.is_empty() {
            return Err(parse_error(
                file,
                header_line,
                "header",
                format!("missing column(s) {}", missing.join(", ")),
            ));
        }
        let mut rows = Vec::new();
        for (line, content) in lines {
            if content.trim().is_empty() {
                continue;
            }
            let cells = split_quoted_csv(content).map_err(|m| parse_error(file, line, "row", m))?;
            if cells.len() != header.columns.len() {
                return Err(parse_error(
                    file,
                    line,
                    "row",
                    format!(
                        "expected {} cells (the header's columns), found {}",
                        header.columns.len(),
                        cells.len()
                    ),
                ));
            }
            rows.push((line, cells));
        }
        Ok(Table {
            header,
            index,
            rows,
        })
    }
}

struct Row<'a> {
    table: &'a Table,
    cells: &'a [String],
    line: usize,
    file: &'a str,
}

impl Row<'_> {
    /// The cell of `column`; `None` if the column is absent or the cell empty or `n/a`.
    fn cell(&self, column: &str) -> Option<&str> {
        let i = *self.table.index.get(column)?;
        let cell = self.cells[i].as_str();
        (!cell.is_empty() && cell != "n/a").then_some(cell)
    }

    fn text(&self, column: &str) -> Option<String> {
        self.cell(column).map(str::to_owned)
    }

    fn number(&self, column: &str) -> Result<Option<f64>, IoError> {
        self.cell(column)
            .map(|c| number(self.file, self.line, column, c))
            .transpose()
    }

    fn unsigned(&self, column: &str) -> Result<Option<u64>, IoError> {
        self.cell(column)
            .map(|c| unsigned(self.file, self.line, column, c))
            .transpose()
    }

    fn required_number(&self, column: &str) -> Result<f64, IoError> {
        self.number(column)?.ok_or_else(|| {
            parse_error(
                self.file,
                self.line,
                column,
                "empty cell, expected a number",
            )
        })
    }

    fn required_unsigned(&self, column: &str) -> Result<u64, IoError> {
        self.unsigned(column)?.ok_or_else(|| {
            parse_error(
                self.file,
                self.line,
                column,
                "empty cell, expected a non-negative integer",
            )
        })
    }

    fn precision(&self, column: &str) -> Result<Option<PmPrecision>, IoError> {
        match self.cell(column) {
            None => Ok(None),
            Some("fixed") => Ok(Some(PmPrecision::Fixed)),
            Some(c) => Ok(Some(PmPrecision::Sigma(number(
                self.file, self.line, column, c,
            )?))),
        }
    }

    fn yes_no(&self, column: &str) -> Result<Option<bool>, IoError> {
        match self.cell(column) {
            None => Ok(None),
            Some("yes") => Ok(Some(true)),
            Some("no") => Ok(Some(false)),
            Some(c) => Err(parse_error(
                self.file,
                self.line,
                column,
                format!("expected `yes` or `no`, found `{}`", show(c)),
            )),
        }
    }

    fn list(&self, column: &str) -> Result<Option<Vec<u64>>, IoError> {
        self.cell(column)
            .map(|c| {
                c.split(',')
                    .map(str::trim)
                    .filter(|t| !t.is_empty())
                    .map(|t| unsigned(self.file, self.line, column, t))
                    .collect()
            })
            .transpose()
    }

    fn extra(&self, known: &[&str]) -> Vec<(String, String)> {
        self.table
            .header
            .columns
            .iter()
            .zip(self.cells)
            .filter(|(name, _)| !known.contains(&name.as_str()))
            .map(|(name, cell)| (name.clone(), cell.clone()))
            .collect()
    }
}

// =============================================================================================
// Control-point files

/// Reads a control-point file such as `prague2016/*/ref/ctrlpts-*.txt` or
/// `dbat/ref/camcal-*.txt`: the layout (`id,x,y,z`, `id,label,x,y,z`, `id,label,x,y,z,sxyz`
/// or `id,label,x,y,z,sx,sy,sz`) follows from the number of fields of the first data line and
/// every line must have it. Coordinates and σ in project units (m).
pub fn read_control_points(path: &Path) -> Result<Vec<ObjectPoint>, IoError> {
    let text = read_text(path)?;
    let file = path.display().to_string();
    let Some((line, first)) = numbered_lines(&text).find(|(_, l)| !is_blank_or_comment(l)) else {
        return Ok(Vec::new());
    };
    let format = match split_record(first).len() {
        4 => "id,x,y,z",
        5 => "id,label,x,y,z",
        6 => "id,label,x,y,z,sxyz",
        8 => "id,label,x,y,z,sx,sy,sz",
        n => {
            return Err(parse_error(
                &file,
                line,
                "record",
                format!(
                    "expected 4 (id,x,y,z), 5 (id,label,x,y,z), 6 (…,σxyz) or 8 (…,σx,σy,σz) \
                     values, found {n}"
                ),
            ))
        }
    };
    dbat::read_object_points(path, format)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{shared_file, temp_files};

    const SMALL_EXPORT: &str = "Bundle Soln test\n\
 0.000500 20 640 480\n\
 1.00000  0.10000 10.00000 100.00000 100.00000 100.00000 20.00000 20.00000 20.00000\n\
 5.0 2.4 1.8 4.8 3.6 1e-3 0 0 0 0\n\
 0.00000  0.00725  0.00544 0.500000 0.500000 0.001000 0.000100 0.000100 0.001000 0.001000\n\
   0 images/a.jpg\n\
   0    0.5    1.5    2.0 -179.0   -1.0  -39.0\n\
   0   0.0002   0.0002   0.0002   0.0029   0.0080   0.0090\n\
\n\
   0   5.0 2.4 1.8 4.8 3.6 1e-3 0 0 0 0\n\
   0  0.00000  0.00725  0.00544 0.500000 0.500000 0.001000 0.000100 0.000100 0.001000 0.001000\n\
   1 images/b c.jpg\n\
   1    0.6    1.6    2.1 -90.0   -1.0  -39.0\n\
   1   0.0002   0.0002   0.0002   0.0029   0.0080   0.0090\n\
   1   1e-6 2e-6 3e-6\n\
   1   5.0 2.4 1.8 4.8 3.6 1e-3 0 0 0 0\n\
   1  0.00000  0.00725  0.00544 0.500000 0.500000 0.001000 0.000100 0.000100 0.001000 0.001000\n\
\n\
    1001    0.0    1.0    0.0  -1.778088  -1.778088  -1.778088\n\
\n\
       2    0.28573    1.14303   -0.00098   0.000042   0.000041   0.000072\n\
    1001    0.0    1.0    0.0  0.5  0.5  0.5\n\
\n\
   0        2 100.5 200.25  0.10000  0.10000\n\
   1     1001 300.0 400.0  0.10000  0.10000\n\
\n\
   1    2        2 1001 \n\
\n\
   0    1\n\
   1    1\n\
\n";

    fn parse_err(text: &str) -> IoError {
        parse_pm_export(text, "x.txt").unwrap_err()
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

    fn replace_line(text: &str, line: usize, with: &str) -> String {
        text.lines()
            .enumerate()
            .map(|(i, l)| if i + 1 == line { with } else { l })
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn parses_a_small_export() {
        let e = parse_pm_export(SMALL_EXPORT, "x.txt").unwrap();
        assert_eq!(e.title, "Bundle Soln test");
        assert_eq!(
            (e.tolerance, e.max_iterations, e.image_size_px),
            (0.0005, 20, Some([640, 480]))
        );
        assert_eq!(
            e.default_sigmas.camera_angles_kappa_phi_omega_deg,
            [20.0; 3]
        );
        assert_eq!(e.camera.focal_mm, 5.0);
        assert_eq!(e.camera.principal_point_mm, [2.4, 1.8]);
        assert_eq!(e.camera.format_size_mm, [4.8, 3.6]);
        assert_eq!(e.camera.k1_per_mm2, 1e-3);
        assert_eq!(e.camera_sigma.principal_point_mm, [0.00725, 0.00544]);
        assert_eq!(e.images.len(), 2);
        assert_eq!(e.images[1].name, "images/b c.jpg");
        assert_eq!(e.images[1].line, 12);
        assert_eq!(e.images[0].position_covariance, None);
        assert_eq!(e.images[1].position_covariance, Some([1e-6, 2e-6, 3e-6]));
        let eo = e.images[0].eo;
        assert_eq!(
            (eo.position, eo.kappa_deg, eo.phi_deg, eo.omega_deg),
            ([0.5, 1.5, 2.0], -179.0, -1.0, -39.0)
        );
        assert_eq!(e.control_points.len(), 1);
        assert_eq!(e.control_points[0].sigma, [-1.778088; 3]);
        assert_eq!(e.object_points.len(), 2);
        assert_eq!(e.marked_points.len(), 2);
        let m = &e.marked_points[1];
        assert_eq!(
            (m.photo, m.id, m.x_px, m.y_px, m.sigma_px),
            (1, 1001, 300.0, 400.0, [0.1; 2])
        );
        assert_eq!(
            e.features,
            [PmFeature {
                id: 1,
                points: vec![2, 1001],
                line: 27
            }]
        );
        assert_eq!(e.feature_visibility.len(), 2);
        // The file may end after any complete section.
        let head: String = SMALL_EXPORT
            .lines()
            .take(22)
            .map(|l| format!("{l}\n"))
            .collect();
        let e = parse_pm_export(&head, "x.txt").unwrap();
        assert_eq!(
            (
                e.images.len(),
                e.control_points.len(),
                e.object_points.len()
            ),
            (2, 1, 2)
        );
        assert!(e.marked_points.is_empty());
    }

    #[test]
    fn export_errors_name_line_and_field() {
        let e = parse_err(&replace_line(
            SMALL_EXPORT,
            7,
            "   0    0.5    1.5    2.0 -179.0   -1.0  x",
        ));
        assert_parse(
            &e,
            "x.txt",
            7,
            "image[0].eo.omega_deg",
            "expected a number, found `x`",
        );
        let e = parse_err(&replace_line(
            SMALL_EXPORT,
            8,
            "   3   0.0002   0.0002   0.0002   0.0029   0.0080   0.0090",
        ));
        assert_parse(
            &e,
            "x.txt",
            8,
            "image[0].eo_sigma.photo",
            "photo number 3 inside the block of photo 0",
        );
        let e = parse_err(&replace_line(
            SMALL_EXPORT,
            24,
            "   0        2 100.5 200.25  0.10000",
        ));
        assert_parse(&e, "x.txt", 24, "marked_point[0]", "expected 6 values");
        let e = parse_err(&replace_line(SMALL_EXPORT, 12, "   0 images/b.jpg"));
        assert_parse(
            &e,
            "x.txt",
            12,
            "image[1].photo",
            "duplicate photo number 0",
        );
        let e = parse_err(&replace_line(SMALL_EXPORT, 27, "   1    3        2 1001 "));
        assert_parse(
            &e,
            "x.txt",
            27,
            "feature[0].count",
            "says 3 points, the line has 2",
        );
        let e = parse_err(&replace_line(SMALL_EXPORT, 2, " 0.0005"));
        assert_parse(&e, "x.txt", 2, "header.tolerance", "2 or 4 values");
        let e = parse_err(&format!("{SMALL_EXPORT}\n  junk\n"));
        assert_parse(&e, "x.txt", 33, "end of file", "unexpected content");
        // Truncated inside a photo block.
        let head: String = SMALL_EXPORT
            .lines()
            .take(8)
            .map(|l| format!("{l}\n"))
            .collect();
        let e = parse_err(&head);
        assert_parse(
            &e,
            "x.txt",
            8,
            "image[0].position_covariance",
            "unexpected end of file",
        );
    }

    #[test]
    fn table_errors_name_line_and_column() {
        let head =
            "Project Units: meters\n\nObject Point ID,Photo #,X (pixels),Y (pixels),Residual X\n";
        let dir = temp_files(
            "pm-tables",
            &[
                (
                    "ok.txt",
                    &format!("{head}2,1,10.5,20.5,-0.1\n\n7,3,1,2, \n"),
                ),
                ("bad.txt", &format!("{head}2,1,10.5,2o.5,-0.1\n")),
                ("cells.txt", &format!("{head}2,1,10.5\n")),
                ("columns.txt", "Object Point ID,Photo #,X (pixels)\n"),
                ("ctrl.txt", "# id, x, y, z\n1, 0, 0, 0\n2, 1, 0, 0, 0.01\n"),
                ("ctrl3.txt", "1, 0, 0\n"),
                ("ctrl-sigma.txt", "1, A, 0, 0, 0, 0.0\n"),
            ],
        );
        let t = read_pm_2d_table(&dir.join("ok.txt")).unwrap();
        assert_eq!(t.header.project_units.as_deref(), Some("meters"));
        assert_eq!(t.rows.len(), 2);
        assert_eq!(
            (t.rows[1].point_id, t.rows[1].photo, t.rows[1].residual_x_px),
            (7, 3, None)
        );
        assert_eq!(t.rows[1].line, 6);
        let e = read_pm_2d_table(&dir.join("bad.txt")).unwrap_err();
        assert_parse(
            &e,
            "bad.txt",
            4,
            "Y (pixels)",
            "expected a number, found `2o.5`",
        );
        let e = read_pm_2d_table(&dir.join("cells.txt")).unwrap_err();
        assert_parse(&e, "cells.txt", 4, "row", "expected 5 cells");
        let e = read_pm_2d_table(&dir.join("columns.txt")).unwrap_err();
        assert_parse(
            &e,
            "columns.txt",
            1,
            "header",
            "missing column(s) `Y (pixels)`",
        );
        let e = read_control_points(&dir.join("ctrl.txt")).unwrap_err();
        assert_parse(&e, "ctrl.txt", 3, "record", "expected 4 values");
        let e = read_control_points(&dir.join("ctrl3.txt")).unwrap_err();
        assert_parse(&e, "ctrl3.txt", 1, "record", "found 3");
        let e = read_control_points(&dir.join("ctrl-sigma.txt")).unwrap_err();
        assert_parse(&e, "ctrl-sigma.txt", 1, "sxyz", "must be > 0");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    // ---- the shipped files (DESIGN.md §5) ----

    /// Per-image RMS (px) of re-projecting the object points with the exported orientation
    /// and camera, using the conventions of the module docs.
    fn reprojection_rms_px(e: &PmExport, distortion_sign: f64) -> Vec<f64> {
        let [w, h] = e.image_size_px.unwrap();
        let cam = e.camera;
        let pitch = [
            cam.format_size_mm[0] / w as f64,
            cam.format_size_mm[1] / h as f64,
        ];
        let points: HashMap<u64, [f64; 3]> =
            e.object_points.iter().map(|p| (p.id, p.pos)).collect();
        e.images
            .iter()
            .map(|im| {
                let (k, p, o) = (
                    im.eo.kappa_deg.to_radians(),
                    im.eo.phi_deg.to_radians(),
                    im.eo.omega_deg.to_radians(),
                );
                let r1 = [
                    [1.0, 0.0, 0.0],
                    [0.0, o.cos(), o.sin()],
                    [0.0, -o.sin(), o.cos()],
                ];
                let r2 = [
                    [p.cos(), 0.0, -p.sin()],
                    [0.0, 1.0, 0.0],
                    [p.sin(), 0.0, p.cos()],
                ];
                let r3 = [
                    [k.cos(), k.sin(), 0.0],
                    [-k.sin(), k.cos(), 0.0],
                    [0.0, 0.0, 1.0],
                ];
                let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| {
                    let mut c = [[0.0; 3]; 3];
                    for i in 0..3 {
                        for j in 0..3 {
                            c[i][j] = (0..3).map(|l| a[i][l] * b[l][j]).sum();
                        }
                    }
                    c
                };
                let rot = mul(r3, mul(r2, r1));
                let (mut sum, mut n) = (0.0, 0usize);
                for m in e.marked_points.iter().filter(|m| m.photo == im.photo) {
                    let d: Vec<f64> = (0..3)
                        .map(|j| points[&m.id][j] - im.eo.position[j])
                        .collect();
                    let q: Vec<f64> = (0..3)
                        .map(|i| (0..3).map(|j| rot[i][j] * d[j]).sum())
                        .collect();
                    let (x, y) = (-cam.focal_mm * q[0] / q[2], -cam.focal_mm * q[1] / q[2]);
                    let xm = m.x_px * pitch[0] - cam.principal_point_mm[0];
                    let ym = cam.principal_point_mm[1] - m.y_px * pitch[1];
                    let r2 = xm * xm + ym * ym;
                    let radial = cam.k1_per_mm2 * r2
                        + cam.k2_per_mm4 * r2 * r2
                        + cam.k3_per_mm6 * r2 * r2 * r2;
                    let dx = xm * radial
                        + cam.p1_per_mm * (r2 + 2.0 * xm * xm)
                        + 2.0 * cam.p2_per_mm * xm * ym;
                    let dy = ym * radial
                        + cam.p2_per_mm * (r2 + 2.0 * ym * ym)
                        + 2.0 * cam.p1_per_mm * xm * ym;
                    let ex = (xm + distortion_sign * dx - x) / pitch[0];
                    let ey = (ym + distortion_sign * dy - y) / pitch[1];
                    sum += ex * ex + ey * ey;
                    n += 1;
                }
                (sum / n as f64).sqrt()
            })
            .collect()
    }

    #[test]
    fn reads_the_camcal_export_and_confirms_its_conventions() {
        let Some(path) = shared_file("dbat/dbat/pmexports/camcal-pmexport.txt") else {
            return;
        };
        let e = read_pm_export(&path).unwrap();
        assert_eq!(e.title, "Bundle Soln PhotoModeler Calibration Project");
        assert_eq!(
            (e.tolerance, e.max_iterations, e.image_size_px),
            (0.0005, 20, Some([2272, 1704]))
        );
        assert_eq!(
            e.default_sigmas,
            PmDefaultSigmas {
                photo_coordinate: 1.0,
                control_point: 0.1,
                object_point: 10.0,
                camera_position: [100.0; 3],
                camera_angles_kappa_phi_omega_deg: [20.0; 3],
            }
        );
        assert_eq!(
            e.camera,
            PmCamera {
                focal_mm: 7.4653,
                principal_point_mm: [3.6173, 2.6128],
                format_size_mm: [7.25319, 5.43764],
                k1_per_mm2: 0.00498,
                k2_per_mm4: -0.00010,
                k3_per_mm6: 0.0,
                p1_per_mm: -0.00006,
                p2_per_mm: -0.00004,
            }
        );
        assert_eq!(e.images.len(), 21);
        assert!(e
            .images
            .iter()
            .enumerate()
            .all(|(i, im)| im.photo == i as u64));
        assert_eq!(e.images[0].name, "data/dbat/images/cam/P8250021.JPG");
        let eo = e.images[0].eo;
        assert_eq!(
            (eo.position, eo.kappa_deg, eo.phi_deg, eo.omega_deg),
            ([0.455, 1.794, 1.468], -179.839, -1.181, -39.420)
        );
        assert_eq!(e.images[0].eo_sigma.omega_deg, 0.0090);
        assert!(e.images.iter().all(|im| im.position_covariance.is_none()));
        assert_eq!(e.images[20].camera.focal_mm, 7.465);
        assert!(e.control_points.is_empty());
        assert_eq!(e.object_points.len(), 100);
        let mut ctrl: Vec<u64> = e
            .object_points
            .iter()
            .map(|p| p.id)
            .filter(|&id| id > 1000)
            .collect();
        ctrl.sort_unstable();
        assert_eq!(ctrl, [1001, 1002, 1003, 1004]);
        // 2074 marked points = 4148 observations.
        assert_eq!(e.marked_points.len(), 2074);
        assert!(e.marked_points.iter().all(|m| m.sigma_px == [0.1; 2]));
        assert_eq!((e.features.len(), e.feature_visibility.len()), (107, 2081));

        // The conventions of the module docs: top-left origin, y down, κ-φ-ω file order,
        // rot_cam_from_map = R3(κ)R2(φ)R1(ω), PhotoModeler's K and P as in DESIGN.md.
        let rms = reprojection_rms_px(&e, 1.0);
        assert!(rms.iter().all(|&r| r < 1.5), "{rms:?}");
        let wrong = reprojection_rms_px(&e, -1.0);
        assert!(wrong.iter().all(|&r| r > 15.0), "{wrong:?}");

        // DBAT's camcaldemo measurements are PhotoModeler's marked points (image id = photo + 1).
        let Some(markpts) = shared_file("dbat/script/camcaldemo/measurements/markpts.txt") else {
            return;
        };
        let dbat_points = dbat::read_image_points(&markpts, "im,id,x,y,sxy").unwrap();
        assert_eq!(dbat_points.len(), e.marked_points.len());
        for (d, m) in dbat_points.iter().zip(&e.marked_points) {
            assert_eq!(
                (d.image_id, d.point_id, d.x_px, d.y_px),
                (m.photo + 1, m.id, m.x_px, m.y_px)
            );
        }
    }

    #[test]
    fn reads_the_prague2016_exports() {
        for (rel, fixed) in [
            (
                "dbat/prague2016/cam/pmexports/fixed-with-orient-pmexport.txt",
                true,
            ),
            (
                "dbat/prague2016/cam/pmexports/weighted-with-orient-pmexport.txt",
                false,
            ),
        ] {
            let Some(path) = shared_file(rel) else {
                continue;
            };
            let e = read_pm_export(&path).unwrap();
            assert_eq!(e.images.len(), 21, "{rel}");
            assert_eq!(e.camera.focal_mm, 7.4693);
            assert_eq!(e.camera.k1_per_mm2, 4.981e-3);
            let ids: Vec<u64> = e.control_points.iter().map(|p| p.id).collect();
            assert_eq!(ids, [1001, 1002, 1004, 1003], "{rel}");
            // PhotoModeler's frame: control point 1001 (0, 1, 0) is at (−0.5, 0.5, 0).
            let c = &e.control_points[0];
            assert!(
                (c.pos[0] + 0.5).abs() < 1e-3 && (c.pos[1] - 0.5).abs() < 1e-3,
                "{c:?}"
            );
            if fixed {
                assert!(e.control_points.iter().all(|p| p.sigma == [-1.778088; 3]));
            } else {
                assert!(e
                    .control_points
                    .iter()
                    .all(|p| p.sigma[0] > 0.0 && p.sigma[0] < 0.002));
            }
            assert_eq!(e.object_points.len(), 100);
            assert_eq!(e.marked_points.len(), 2074);
            assert_eq!((e.features.len(), e.feature_visibility.len()), (100, 2074));
            let rms = reprojection_rms_px(&e, 1.0);
            assert!(rms.iter().all(|&r| r < 1.5), "{rel}: {rms:?}");
        }
        let Some(path) =
            shared_file("dbat/prague2016/sxb/pmexports/wsmart-with-orient-pmexport.txt")
        else {
            return;
        };
        let e = read_pm_export(&path).unwrap();
        assert_eq!(e.title, "Bundle Soln");
        assert_eq!(e.image_size_px, Some([8858, 12996]));
        assert_eq!(e.camera.focal_mm, 123.939);
        assert_eq!(e.camera.format_size_mm, [53.148, 77.976]);
        assert_eq!(e.images.len(), 5);
        assert_eq!(e.images[4].name, "data/prague2016/sxb/images/9111.jpg");
        assert_eq!(e.control_points.len(), 16);
        assert_eq!(e.object_points.len(), 16 + 365);
        assert_eq!(e.marked_points.len(), 1196);
        let smart = e
            .marked_points
            .iter()
            .filter(|m| m.sigma_px == [0.0; 2])
            .count();
        let normal = e
            .marked_points
            .iter()
            .filter(|m| m.sigma_px == [1.0; 2])
            .count();
        assert_eq!((normal, smart), (47, 1149));
        assert_eq!((e.features.len(), e.feature_visibility.len()), (381, 1196));
        let rms = reprojection_rms_px(&e, 1.0);
        assert!(rms.iter().all(|&r| r < 1.5), "{rms:?}");
    }

    #[test]
    fn reads_the_point_tables() {
        for (rel, rows, photos) in [
            (
                "dbat/prague2016/cam/pmexports/fixed-with-orient-2dpts.txt",
                2074,
                21,
            ),
            (
                "dbat/prague2016/cam/pmexports/weighted-with-orient-2dpts.txt",
                2074,
                21,
            ),
            (
                "dbat/prague2016/sxb/pmexports/wsmart-with-orient-2dpts.txt",
                47,
                5,
            ),
            (
                "dbat/prague2016/sxb/pmexports/wsmart-with-orient-2dsmartpts.txt",
                1149,
                5,
            ),
        ] {
            let Some(path) = shared_file(rel) else {
                continue;
            };
            let t = read_pm_2d_table(&path).unwrap();
            assert_eq!(t.header.project_units.as_deref(), Some("meters"), "{rel}");
            assert_eq!(t.header.columns.len(), 11);
            assert_eq!(t.rows.len(), rows, "{rel}");
            assert!(
                t.rows.iter().all(|r| (1..=photos).contains(&r.photo)),
                "{rel}"
            );
            assert!(t
                .rows
                .iter()
                .all(|r| r.residual_x_px.is_some() && r.extra.is_empty()));
        }
        if let Some(path) = shared_file("dbat/prague2016/cam/pmexports/fixed-with-orient-2dpts.txt")
        {
            let t = read_pm_2d_table(&path).unwrap();
            let r = &t.rows[0];
            assert_eq!(
                (
                    r.point_id,
                    r.photo,
                    r.x_px,
                    r.y_px,
                    r.residual_x_px,
                    r.residual_y_px
                ),
                (
                    2,
                    1,
                    1429.187065,
                    1456.427823,
                    Some(-0.164541),
                    Some(0.182824)
                )
            );
            assert_eq!(r.mark_type.as_deref(), Some("LSM Circular"));
            assert_eq!(r.tagged, None);
            // The same observations as the export (photo numbers 1-based here, 0-based there).
            if let Some(export) =
                shared_file("dbat/prague2016/cam/pmexports/fixed-with-orient-pmexport.txt")
            {
                let e = read_pm_export(&export).unwrap();
                let marked: HashMap<(u64, u64), (f64, f64)> = e
                    .marked_points
                    .iter()
                    .map(|m| ((m.photo + 1, m.id), (m.x_px, m.y_px)))
                    .collect();
                for r in &t.rows {
                    let (x, y) = marked[&(r.photo, r.point_id)];
                    assert!(
                        (x - r.x_px).abs() < 1e-4 && (y - r.y_px).abs() < 1e-4,
                        "{r:?}"
                    );
                }
            }
        }
        for (rel, rows, control) in [
            (
                "dbat/prague2016/cam/pmexports/fixed-with-orient-3dpts.txt",
                100,
                4,
            ),
            (
                "dbat/prague2016/cam/pmexports/weighted-with-orient-3dpts.txt",
                100,
                4,
            ),
            (
                "dbat/prague2016/sxb/pmexports/wsmart-with-orient-3dpts.txt",
                16,
                16,
            ),
            (
                "dbat/prague2016/sxb/pmexports/wsmart-with-orient-3dsmartpts.txt",
                365,
                0,
            ),
        ] {
            let Some(path) = shared_file(rel) else {
                continue;
            };
            let t = read_pm_3d_table(&path).unwrap();
            assert_eq!(t.rows.len(), rows, "{rel}");
            let n_control = t
                .rows
                .iter()
                .filter(|r| r.point_type.as_deref() == Some("Control"))
                .count();
            assert_eq!(n_control, control, "{rel}");
            assert!(t
                .rows
                .iter()
                .all(|r| r.use_in_processing == Some(true) && r.frozen == Some(false)));
            // Every point is used in two or more photos except control point 403 of sxb, a
            // weighted control point seen in photo 1 only.
            for r in &t.rows {
                let used = r.photos_used.as_deref().unwrap();
                assert!(
                    used.len() >= 2 || (r.id == 403 && used == [1]),
                    "{rel}: {r:?}"
                );
            }
            let fixed = t
                .rows
                .iter()
                .filter(|r| r.precision == Some([PmPrecision::Fixed; 3]))
                .count();
            assert_eq!(fixed, if rel.contains("/fixed-") { 4 } else { 0 }, "{rel}");
            if rel.ends_with("3dsmartpts.txt") {
                assert!(t
                    .rows
                    .iter()
                    .all(|r| r.point_type.as_deref() == Some("SmartPoint")));
                // No `Control Name` column; Material, Layer, Tagged are kept as text.
                assert!(!t.header.columns.iter().any(|c| c == "Control Name"));
                let extra: Vec<&str> = t.rows[0].extra.iter().map(|(n, _)| n.as_str()).collect();
                assert_eq!(extra, ["Material", "Layer", "Tagged"]);
            } else {
                // Material, Layer, Tagged, #Constraints, Target Code, Target Bits,
                // Ref. Check Tag, Color (R), (G), (B).
                assert_eq!(t.rows[0].extra.len(), 10, "{rel}");
            }
        }
        if let Some(path) =
            shared_file("dbat/prague2016/sxb/pmexports/wsmart-with-orient-3dpts.txt")
        {
            let t = read_pm_3d_table(&path).unwrap();
            let r = &t.rows[0];
            assert_eq!(r.id, 317);
            assert_eq!(r.name, None);
            assert_eq!(r.photos_used.as_deref(), Some(&[1, 2, 3, 4][..]));
            assert_eq!(r.pos, [999604.584834, 112344.423959, 139.437785]);
            assert_eq!(
                r.precision,
                Some([
                    PmPrecision::Sigma(0.019865),
                    PmPrecision::Sigma(0.019763),
                    PmPrecision::Sigma(0.041839)
                ])
            );
            assert_eq!(r.control_name.as_deref(), Some("216"));
            assert_eq!(
                (r.angle_deg, r.photo_largest_residual),
                (Some(14.880135), Some(1))
            );
        }
    }

    #[test]
    fn reads_the_control_files() {
        for (rel, sigma) in [
            ("dbat/prague2016/cam/ref/ctrlpts-fixed.txt", None),
            (
                "dbat/prague2016/cam/ref/ctrlpts-weighted.txt",
                Some([0.001; 3]),
            ),
            (
                "dbat/prague2016/sxb/ref/ctrlpts-weighted.txt",
                Some([0.02, 0.02, 0.04]),
            ),
            ("dbat/dbat/ref/camcal-fixed.txt", None),
            ("dbat/dbat/ref/camcal-1mm.txt", Some([1e-3; 3])),
        ] {
            let Some(path) = shared_file(rel) else {
                continue;
            };
            let points = read_control_points(&path).unwrap();
            let expected = if rel.contains("sxb") { 16 } else { 4 };
            assert_eq!(points.len(), expected, "{rel}");
            assert_eq!(
                points[0].sigma,
                sigma.map_or([None; 3], |s: [f64; 3]| s.map(Some)),
                "{rel}"
            );
            if !rel.contains("sxb") {
                let ids: Vec<u64> = points.iter().map(|p| p.id).collect();
                assert_eq!(ids, [1001, 1002, 1003, 1004]);
                assert_eq!(points[0].label.as_deref(), Some("CP1"));
                assert_eq!(points[0].pos, [0.0, 1.0, 0.0]);
            }
        }
    }
}
