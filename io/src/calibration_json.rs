//! The result document of a camera calibration from images (`orient calibrate --json`,
//! `adjustment.json` of its `--out`), and its text report rendered from it: the adjustment
//! document ([`AdjustmentDocument`], flattened: σ0, the camera with σ and correlations, the
//! orientations, the largest residuals), then the calibration's own keys — σ0 history, datum,
//! rejected observations, the eccentricity correction, the per-image table and the OpenCV
//! refit. Lengths in mm (in px when no pixel pitch was given), residuals in px.

use std::fmt::Write as _;

use orient_calib::image_calibration::{Datum, ImageCalibration, ImageCalibrationOptions};
use orient_calib::model_conversion::{OpenCvCamera, Refit, RefitOptions};
use serde::{Deserialize, Serialize};

use crate::adjustment_document::AdjustmentDocument;

/// One image of the calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageJson {
    pub name: String,
    pub detected: usize,
    pub coded: usize,
    pub rejected_blobs: usize,
    pub coded_identified: usize,
    pub plain_identified: usize,
    pub unmatched: usize,
    pub ambiguous: usize,
    pub observations: usize,
    pub resection_rms_px: f64,
    pub residual_rms_px: f64,
}

/// An image left out of the calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExcludedJson {
    pub name: String,
    pub reason: String,
}

/// The document of `orient calibrate` (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationJson {
    #[serde(flatten)]
    pub adjustment: AdjustmentDocument,
    /// `false`: `--pixel-mm` not given, every length labelled mm is in px.
    pub pixel_pitch_given: bool,
    /// σ0 of the first adjustment and before the eccentricity correction.
    pub sigma0_first: f64,
    pub sigma0_before_eccentricity: f64,
    pub image_size_px: [usize; 2],
    pub initial_focal_mm: f64,
    /// `control` or `inner`.
    pub datum: String,
    pub control_points: usize,
    /// Observations dropped above `reject_sigma` · σ0 · σ.
    pub rejected_observations: usize,
    pub reject_sigma: f64,
    pub eccentricity_corrected: usize,
    pub eccentricity_rms_px: f64,
    pub eccentricity_max_px: f64,
    /// Why the eccentricity correction was not applied (`null`: applied).
    pub eccentricity_not_applied: Option<String>,
    pub images: Vec<ImageJson>,
    /// RMS reprojection error (px): `√(Σ |r|² / n)` over the n observed points, r the 2-D
    /// residual (OpenCV's `calibrateCamera` figure).
    pub rms_px: f64,
    /// Images left out (the design not found in them), with the reason.
    pub excluded_images: Vec<ExcludedJson>,
    pub opencv_refit_rms_px: Option<f64>,
    pub opencv_refit_max_px: Option<f64>,
    pub opencv_coefficients: Option<usize>,
    /// The refit's grid (points per side).
    pub opencv_refit_grid: Option<usize>,
}

impl CalibrationJson {
    /// The document of `calibration` (camera 0) of `num_images` images on the range
    /// `range_name`, with the OpenCV refit when one was made; `seconds` is the wall-clock time.
    pub fn new(
        calibration: &ImageCalibration,
        range_name: &str,
        pixel_pitch_given: bool,
        refit: Option<&Refit<OpenCvCamera>>,
        seconds: f64,
    ) -> Self {
        let title = format!(
            "calibration of {} images on `{range_name}`",
            calibration.images.len()
        );
        let adjustment = AdjustmentDocument::of_network(
            &title,
            &calibration.network,
            &calibration.result,
            &[],
            None,
            seconds,
        );
        let images = calibration
            .images
            .iter()
            .map(|im| ImageJson {
                name: im.name.clone(),
                detected: im.detected,
                coded: im.coded,
                rejected_blobs: im.rejected_blobs,
                coded_identified: im.coded_identified,
                plain_identified: im.plain_identified,
                unmatched: im.unmatched,
                ambiguous: im.ambiguous,
                observations: im.observations,
                resection_rms_px: im.resection_rms_px,
                residual_rms_px: im.residual_rms_px,
            })
            .collect();
        CalibrationJson {
            adjustment,
            pixel_pitch_given,
            sigma0_first: calibration.sigma0_first,
            sigma0_before_eccentricity: calibration.sigma0_before_eccentricity,
            image_size_px: calibration.image_size_px,
            initial_focal_mm: calibration.initial_focal_mm,
            datum: match calibration.datum {
                Datum::Control => "control",
                Datum::Inner => "inner",
            }
            .to_string(),
            control_points: calibration.control_points,
            rejected_observations: calibration.rejected_observations,
            reject_sigma: ImageCalibrationOptions::default().reject_sigma,
            eccentricity_corrected: calibration.eccentricity_corrected,
            eccentricity_rms_px: calibration.eccentricity_rms_px,
            eccentricity_max_px: calibration.eccentricity_max_px,
            eccentricity_not_applied: calibration.eccentricity_note.clone(),
            images,
            rms_px: calibration.rms_px,
            excluded_images: calibration
                .excluded
                .iter()
                .map(|e| ExcludedJson {
                    name: e.name.clone(),
                    reason: e.reason.clone(),
                })
                .collect(),
            opencv_refit_rms_px: refit.map(|r| r.residual.rms_px),
            opencv_refit_max_px: refit.map(|r| r.residual.max_px),
            opencv_coefficients: refit.map(|r| r.camera.distortion.count()),
            opencv_refit_grid: refit.map(|_| RefitOptions::default().grid),
        }
    }

    /// The text report: the adjustment report, a note when no pixel pitch was given, the
    /// calibration summary and per-image table, the OpenCV refit's residuals.
    pub fn text(&self) -> String {
        let mut s = self.adjustment.text();
        s.push('\n');
        if !self.pixel_pitch_given {
            s.push_str(
                "NOTE: --pixel-mm not given: every length labelled mm is in pixels (pitch 1).\n\n",
            );
        }
        let _ = writeln!(s, "Calibration from images");
        let _ = writeln!(
            s,
            "  images {} ({} × {} px), initial c {:.3} mm, datum: {}{}",
            self.images.len(),
            self.image_size_px[0],
            self.image_size_px[1],
            self.initial_focal_mm,
            match self.datum.as_str() {
                "control" => "weighted control",
                _ => "inner constraints",
            },
            match self.datum.as_str() {
                "control" => format!(" ({} control targets)", self.control_points),
                _ => String::new(),
            }
        );
        let _ = writeln!(
            s,
            "  sigma0: first adjustment {:.3}, after re-identification {:.3}, final {:.3}",
            self.sigma0_first, self.sigma0_before_eccentricity, self.adjustment.sigma0
        );
        let _ = writeln!(
            s,
            "  observations rejected (> {} sigma0): {}",
            self.reject_sigma, self.rejected_observations
        );
        let _ = writeln!(
            s,
            "  RMS reprojection error {:.4} px (sqrt of the mean squared 2-D residual)",
            self.rms_px
        );
        for e in &self.excluded_images {
            let _ = writeln!(s, "  left out: {} ({})", short_name(&e.name), e.reason);
        }
        let _ = match &self.eccentricity_not_applied {
            None => writeln!(
                s,
                "  eccentricity correction: {} observations, RMS {:.4} px, max {:.4} px",
                self.eccentricity_corrected, self.eccentricity_rms_px, self.eccentricity_max_px
            ),
            Some(why) => writeln!(s, "  eccentricity correction: not applied ({why})"),
        };
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "  {:<28} {:>6} {:>6} {:>7} {:>6} {:>6} {:>6} {:>6} {:>6} {:>9} {:>9}",
            "image",
            "found",
            "coded",
            "rejblob",
            "id-cod",
            "id-pl",
            "unmat",
            "ambig",
            "obs",
            "resec px",
            "rms px"
        );
        for im in &self.images {
            let _ = writeln!(
                s,
                "  {:<28} {:>6} {:>6} {:>7} {:>6} {:>6} {:>6} {:>6} {:>6} {:>9.2} {:>9.4}",
                short_name(&im.name),
                im.detected,
                im.coded,
                im.rejected_blobs,
                im.coded_identified,
                im.plain_identified,
                im.unmatched,
                im.ambiguous,
                im.observations,
                im.resection_rms_px,
                im.residual_rms_px
            );
        }
        if let (Some(n), Some(grid), Some(rms), Some(max)) = (
            self.opencv_coefficients,
            self.opencv_refit_grid,
            self.opencv_refit_rms_px,
            self.opencv_refit_max_px,
        ) {
            let _ = writeln!(
                s,
                "\nOpenCV export ({n} coefficients, refit on a {grid}² grid): RMS {rms:.2e} px, max {max:.2e} px",
            );
        }
        s
    }
}

/// The file name of a path (for the report table).
fn short_name(name: &str) -> &str {
    name.rsplit(['/', '\\']).next().unwrap_or(name)
}

#[cfg(test)]
mod tests {
    use super::short_name;

    #[test]
    fn short_names() {
        assert_eq!(short_name("/tmp/a/b.tif"), "b.tif");
        assert_eq!(short_name("c:\\x\\y.png"), "y.png");
    }
}
