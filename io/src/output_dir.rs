//! The output folder of `orient adjust --out DIR` and `orient calibrate --out DIR`: every
//! result of an adjusted network as a file, rendered completely before the first is written,
//! each written atomically ([`crate::write_atomically`]).
//!
//! | file | content | module |
//! |---|---|---|
//! | `adjustment.json` | the JSON document of the command (`--json`); with GNSS/INS it holds the system calibration that `orient georef --calibration` reads | [`crate::adjustment_json`] |
//! | `report.txt` | the text report | – |
//! | `orientations.csv` | adjusted exterior orientations (centre, ω φ κ, σ, roll/pitch/heading) | [`crate::orientations_csv`] |
//! | `points.csv`, `points.ply` | adjusted object points with σ | [`crate::points_csv`], [`crate::points_ply`] |
//! | `residuals.csv` | per-observation image residuals | [`crate::residuals_csv`] |
//! | `camera_opencv.yaml` | camera 0 as OpenCV YAML (refit; [`orient_calib::camera_export`]) | [`crate::interchange::opencv_yaml`] |
//! | `cameras.txt` | camera 0 as COLMAP `cameras.txt` (exact conversion of the OpenCV refit) | [`crate::interchange::colmap`] |
//! | `camera_metashape.xml` | camera 0 as Metashape calibration XML (refit) | [`crate::interchange::metashape_xml`] |
//! | `camera_dbat.xml` | camera 0 as a DBAT camera XML document (our model, no refit) | [`crate::dbat_camera`] |
//!
//! The calibration files are those of [`CalibrationFormat`] asked for; the refits need the
//! image size. Of the default set, a format the camera cannot be written in is left out and
//! named in [`OutputReport::skipped`]; a format the user named is written or is an error.

use std::path::{Path, PathBuf};

use nalgebra::Point3;
use orient_ba::models::network::{AdjustmentResult, Network};
use orient_calib::adjustment_tables::{adjusted_points, image_orientations, image_residuals};
use orient_calib::camera_export::{metashape_export, opencv_export, OpenCvExport};
use orient_calib::model_conversion::FrameCamera;
use orient_calib::sensor_orientation::SystemCalibration;

use crate::dbat_write::DbatCamera;
use crate::interchange::colmap::{format_colmap_cameras, ColmapCamera};
use crate::interchange::metashape_xml::format_metashape_calibration;
use crate::interchange::opencv_yaml::format_opencv_yaml;
use crate::orientations_csv::orientations_csv;
use crate::points_csv::points_csv;
use crate::points_ply::points_ply;
use crate::residuals_csv::residuals_csv;
use crate::user_crs::UserCrs;
use crate::{write_atomically, IoError};

/// A calibration file format of the output folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CalibrationFormat {
    /// OpenCV `cv::FileStorage` YAML.
    OpenCv,
    /// COLMAP `cameras.txt`.
    Colmap,
    /// Agisoft Metashape calibration XML.
    Metashape,
    /// DBAT camera XML.
    Dbat,
}

impl CalibrationFormat {
    /// Every format.
    pub const ALL: [CalibrationFormat; 4] =
        [Self::OpenCv, Self::Colmap, Self::Metashape, Self::Dbat];

    /// The file name in the output folder.
    pub fn file_name(self) -> &'static str {
        match self {
            Self::OpenCv => "camera_opencv.yaml",
            Self::Colmap => "cameras.txt",
            Self::Metashape => "camera_metashape.xml",
            Self::Dbat => "camera_dbat.xml",
        }
    }
}

/// What goes into the output folder.
#[derive(Debug, Clone)]
pub struct AdjustmentOutputs<'a> {
    pub network: &'a Network,
    pub result: &'a AdjustmentResult,
    /// `(id, "control" | "check", map position)` of the control and check points
    /// ([`orient_calib::project::ProjectAdjustment::points`]; empty for a calibration).
    pub labelled: &'a [(u64, &'static str, Point3<f64>)],
    pub system: Option<&'a SystemCalibration>,
    /// The user CRS: centres and points are also written in it.
    pub crs: Option<&'a UserCrs>,
    /// The image size of camera 0 (px), needed by the OpenCV, COLMAP and Metashape files.
    pub image_size_px: Option<[u32; 2]>,
    pub formats: FormatChoice,
    /// The adjustment's result document (the summary of the `--html` page is rendered from
    /// it, as the text report is), the command's JSON document (for `calibrate` a superset)
    /// and text report.
    pub document: &'a crate::adjustment_document::AdjustmentDocument,
    pub json: &'a serde_json::Value,
    pub report: &'a str,
}

/// The calibration formats to write.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FormatChoice {
    pub formats: Vec<CalibrationFormat>,
    /// Whether the user named them. A format the camera cannot be written in (no image size
    /// for a refit, an additive affinity for DBAT) is then an error; otherwise (the default
    /// set) it is skipped and [`OutputReport::skipped`] says why.
    pub given: bool,
}

impl Default for FormatChoice {
    /// Every format, not named by the user.
    fn default() -> Self {
        Self {
            formats: CalibrationFormat::ALL.to_vec(),
            given: false,
        }
    }
}

/// One file of the folder and a line about it (e.g. a refit's residual).
#[derive(Debug, Clone, PartialEq)]
pub struct WrittenFile {
    pub path: PathBuf,
    pub note: String,
}

/// A file of the folder, rendered and not yet written: its line and its bytes.
type RenderedFile = (WrittenFile, Vec<u8>);

/// What [`write_outputs`] wrote, and the default calibration files it left out (with why).
#[derive(Debug, Clone, PartialEq)]
pub struct OutputReport {
    pub written: Vec<WrittenFile>,
    pub skipped: Vec<String>,
}

fn invalid(file: &Path, field: &str, message: String) -> IoError {
    IoError::Invalid {
        file: file.display().to_string(),
        field: field.to_string(),
        message,
    }
}

/// The calibration files of `out` (rendered, not written), and the reasons of the default
/// formats skipped ([`FormatChoice::given`]).
fn calibration_files(
    dir: &Path,
    out: &AdjustmentOutputs<'_>,
) -> Result<(Vec<RenderedFile>, Vec<String>), IoError> {
    let mut files = Vec::new();
    let mut skipped = Vec::new();
    let mut opencv = None;
    for &format in &out.formats.formats {
        match calibration_file(dir, out, format, &mut opencv) {
            Ok(Some(file)) => files.push(file),
            Ok(None) => {}
            Err(e) if !out.formats.given => skipped.push(e.to_string()),
            Err(e) => return Err(e),
        }
    }
    Ok((files, skipped))
}

/// The file of one calibration format (`None` without a camera); `opencv` keeps the OpenCV
/// refit that the OpenCV and COLMAP files share.
fn calibration_file(
    dir: &Path,
    out: &AdjustmentOutputs<'_>,
    format: CalibrationFormat,
    opencv: &mut Option<OpenCvExport>,
) -> Result<Option<RenderedFile>, IoError> {
    let Some(camera) = out.network.cameras.first() else {
        return Ok(None);
    };
    let frame = |path: &Path| {
        out.image_size_px
            .map(|image_size_px| FrameCamera {
                camera: camera.clone(),
                image_size_px,
            })
            .ok_or_else(|| {
                invalid(
                    path,
                    "image size",
                    "unknown (the project does not give it): the camera cannot be written in \
                     this format"
                        .into(),
                )
            })
    };
    let path = dir.join(format.file_name());
    let file = path.display().to_string();
    let refit_error = |e: orient_calib::CalibError| invalid(&path, "camera", e.to_string());
    let (text, note) = match format {
        CalibrationFormat::OpenCv | CalibrationFormat::Colmap => {
            if opencv.is_none() {
                *opencv = Some(opencv_export(&frame(&path)?).map_err(refit_error)?);
            }
            let export = opencv
                .as_ref()
                .ok_or_else(|| invalid(&path, "camera", "no refit".into()))?;
            let r = &export.refit;
            let note = format!(
                "OpenCV refit ({} coefficients): RMS {:.2e} px, max {:.2e} px{}",
                r.camera.distortion.count(),
                r.residual.rms_px,
                r.residual.max_px,
                export
                    .note
                    .as_ref()
                    .map_or(String::new(), |n| format!("; {n}"))
            );
            let text = if format == CalibrationFormat::OpenCv {
                format_opencv_yaml(&r.camera, &file)?
            } else {
                format_colmap_cameras(&[ColmapCamera::from_opencv(1, &r.camera)?], &file)?
            };
            (text, note)
        }
        CalibrationFormat::Metashape => {
            let r = metashape_export(&frame(&path)?).map_err(refit_error)?;
            let note = format!(
                "Metashape refit: RMS {:.2e} px, max {:.2e} px",
                r.residual.rms_px, r.residual.max_px
            );
            (format_metashape_calibration(&r.camera, &file)?, note)
        }
        CalibrationFormat::Dbat => {
            let size = frame(&path)?.image_size_px;
            let d = DbatCamera::from_camera(camera, 1, size, &file)?;
            (
                crate::dbat_camera::dbat_camera_xml(&d, &file)?,
                "DBAT model 3, no refit".to_string(),
            )
        }
    };
    Ok(Some((WrittenFile { path, note }, text.into_bytes())))
}

/// Renders every file of the folder (module doc), then creates `dir` and writes them.
///
/// # Errors
/// [`IoError`] naming the file: a value a format cannot hold (nothing is written then), or a
/// failed write (the files before it are complete).
pub fn write_outputs(dir: &Path, out: &AdjustmentOutputs<'_>) -> Result<OutputReport, IoError> {
    let file = |name: &str| dir.join(name);
    let plain = |name: &str, bytes: Vec<u8>| {
        (
            WrittenFile {
                path: file(name),
                note: String::new(),
            },
            bytes,
        )
    };
    let (net, result) = (out.network, out.result);
    let orientations = image_orientations(net, result, out.system);
    let points = adjusted_points(net, result, out.labelled);
    let residuals = image_residuals(net, result);
    let name = |n: &str| file(n).display().to_string();
    let mut files = vec![
        plain("adjustment.json", format!("{}\n", out.json).into_bytes()),
        plain("report.txt", out.report.as_bytes().to_vec()),
        plain(
            "orientations.csv",
            orientations_csv(&orientations, out.crs, &name("orientations.csv"))?,
        ),
        plain(
            "points.csv",
            points_csv(&points, out.crs, &name("points.csv"))?,
        ),
        plain(
            "points.ply",
            points_ply(&points, &name("points.ply"))?.into_bytes(),
        ),
        plain(
            "residuals.csv",
            residuals_csv(&residuals, &name("residuals.csv"))?,
        ),
    ];
    let (calibration, skipped) = calibration_files(dir, out)?;
    files.extend(calibration);
    std::fs::create_dir_all(dir).map_err(|source| IoError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    for (w, bytes) in files {
        write_atomically(&w.path, &bytes)?;
        written.push(w);
    }
    Ok(OutputReport { written, skipped })
}
