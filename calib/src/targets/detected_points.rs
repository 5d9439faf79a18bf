//! The detections of one image in one form for every target design, for `orient detect`:
//! a row per detected point (id when identified, centre px, σ px, shape figures) and the
//! image's status. Pixel convention: integers at pixel centres ([`super::grey`]); PhotoModeler
//! and DBAT count from the outer corner of the top-left pixel (their x = ours + 0.5).

use super::chessboard::{detect_chessboard, ChessboardOptions};
use super::design::TargetDesign;
use super::detect::{detect_targets, CentreMethod, DetectOptions};
use super::grey::GreyImage;
use super::pm_sheet::{detect_pm_sheet, SheetOptions, SheetStatus};
use crate::error::CalibError;
use crate::target_range::TargetRangeSpec;

/// One detected point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectedPoint {
    /// Range id or corner number when identified (a ring code for ring-coded targets).
    pub id: Option<u64>,
    /// Centre (px, integers at pixel centres).
    pub px: [f64; 2],
    /// σ of the centre per axis (px).
    pub sigma_px: f64,
    /// Semi-axes of the fitted ellipse (px); 0 for chessboard corners.
    pub semi_axes_px: [f64; 2],
    /// Edge-fit RMS (px) of a dot; 0 for corners.
    pub fit_rms_px: f64,
    /// Contrast (DN): a dot's peak above its background, a corner's bright − dark.
    pub contrast: f64,
}

/// The detections of one image.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectedImage {
    pub image: String,
    pub width: usize,
    pub height: usize,
    /// `found`, `oriented`, or why the design was not found.
    pub status: String,
    pub points: Vec<DetectedPoint>,
}

/// Detects `design` in `image` (named `name`); `range` is the range of `ring-coded` and
/// `pm-sheet` (ignored for chessboards, required for the sheet).
pub fn detect_design(
    image: &GreyImage,
    name: &str,
    design: &TargetDesign,
    range: Option<&TargetRangeSpec>,
) -> Result<DetectedImage, CalibError> {
    match design {
        TargetDesign::Chessboard(board) => {
            let d = detect_chessboard(image, name, board, &ChessboardOptions::default())?;
            Ok(DetectedImage {
                image: d.image,
                width: d.width,
                height: d.height,
                status: d.status.to_string(),
                points: d
                    .corners
                    .iter()
                    .map(|c| DetectedPoint {
                        id: Some(u64::from(c.id)),
                        px: c.px,
                        sigma_px: c.sigma_px,
                        semi_axes_px: [0.0; 2],
                        fit_rms_px: 0.0,
                        contrast: c.contrast,
                    })
                    .collect(),
            })
        }
        TargetDesign::PmSheet => {
            let range = range.ok_or(CalibError::InvalidOption {
                name: "range",
                value: 0.0,
                message: "the pm-sheet design needs the range file of its dots",
            })?;
            let d = detect_pm_sheet(image, name, range, &SheetOptions::default())?;
            let oriented = d.status == SheetStatus::Oriented;
            Ok(DetectedImage {
                image: d.image,
                width: d.width,
                height: d.height,
                status: d.status.to_string(),
                points: d
                    .points
                    .iter()
                    .filter(|_| oriented)
                    .map(|p| DetectedPoint {
                        id: Some(u64::from(p.id)),
                        px: p.px,
                        sigma_px: p.sigma_px,
                        semi_axes_px: p.semi_axes_px,
                        fit_rms_px: p.fit_rms_px,
                        contrast: p.contrast,
                    })
                    .collect(),
            })
        }
        TargetDesign::RingCoded => {
            let d = detect_targets(image, name, &DetectOptions::default())?;
            Ok(DetectedImage {
                image: d.image,
                width: d.width,
                height: d.height,
                status: "found".to_string(),
                points: d
                    .targets
                    .iter()
                    .map(|t| DetectedPoint {
                        id: t.code.map(u64::from),
                        px: t.centre_px(),
                        sigma_px: t.sigma(CentreMethod::EllipseFit),
                        semi_axes_px: t.ellipse.map_or([0.0; 2], |e| [e.semi_major, e.semi_minor]),
                        fit_rms_px: t.fit_rms_px,
                        contrast: t.peak,
                    })
                    .collect(),
            })
        }
    }
}
