//! What `orient calibrate` reports after an image calibration
//! ([`crate::image_calibration::calibrate_from_detections`]): the text report (the adjustment
//! report, the per-image table, the note on a missing pixel pitch, the OpenCV refit line) and
//! the calibration as an OpenCV camera by a refit on a dense grid
//! ([`crate::model_conversion::refit_opencv`]).

use crate::image_calibration::ImageCalibration;
use crate::model_conversion::{
    refit_opencv, CameraProblem, ConversionError, FrameCamera, OpenCvCamera, OpenCvDistortion,
    Refit, RefitOptions,
};
use crate::text_report;
use crate::CalibError;

/// Largest acceptable refit residual of the 5-term OpenCV model (px).
pub const OPENCV_MAX_PX: f64 = 0.01;

/// The OpenCV refit of a calibration.
#[derive(Debug, Clone)]
pub struct OpenCvExport {
    pub refit: Refit<OpenCvCamera>,
    /// Why the rational model (k1..k6) was tried instead of the five Brown terms, when it was.
    pub note: Option<String>,
}

/// The calibrated camera as an OpenCV camera: the five Brown terms (k1, k2, p1, p2, k3) when
/// they reproduce our model to [`OPENCV_MAX_PX`] over the frame, else the rational model
/// (k1–k6, p1, p2) — a forward model needs it for strong backward distortion at the corners
/// of a large sensor — if it fits better.
pub fn opencv_export(calibration: &ImageCalibration) -> Result<OpenCvExport, CalibError> {
    let size = calibration.image_size_px;
    let side = |v: usize, field: &'static str| {
        u32::try_from(v).map_err(|_| {
            CalibError::from(ConversionError::InvalidCamera {
                model: "frame",
                field,
                problem: CameraProblem::SideTooLarge(v),
            })
        })
    };
    let frame = FrameCamera {
        camera: calibration.network.cameras[0].clone(),
        image_size_px: [side(size[0], "width")?, side(size[1], "height")?],
    };
    let brown = refit_opencv(&frame, OpenCvDistortion::Brown5, &RefitOptions::default())?;
    if brown.residual.max_px <= OPENCV_MAX_PX {
        return Ok(OpenCvExport {
            refit: brown,
            note: None,
        });
    }
    let rational = refit_opencv(
        &frame,
        OpenCvDistortion::Rational8,
        &RefitOptions::default(),
    )?;
    let note = format!(
        "OpenCV k1 k2 p1 p2 k3 refit: max {:.3} px > {OPENCV_MAX_PX} px; using the rational \
         model (k1..k6, p1, p2): max {:.2e} px",
        brown.residual.max_px, rational.residual.max_px
    );
    let refit = if rational.residual.max_px < brown.residual.max_px {
        rational
    } else {
        brown
    };
    Ok(OpenCvExport {
        refit,
        note: Some(note),
    })
}

/// The text report of a calibration of `num_images` images on the range `range_name`:
/// [`text_report`], a note when no pixel pitch was given (`pixel_pitch_given` false: lengths
/// labelled mm are in px), [`ImageCalibration::images_report`] and the OpenCV refit's
/// residuals.
pub fn calibration_report(
    calibration: &ImageCalibration,
    num_images: usize,
    range_name: &str,
    pixel_pitch_given: bool,
    refit: Option<&Refit<OpenCvCamera>>,
    seconds: f64,
) -> String {
    let title = format!("calibration of {num_images} images on `{range_name}`");
    let mut text = text_report(
        &title,
        &calibration.network,
        &calibration.result,
        &[],
        seconds,
    );
    text.push('\n');
    if !pixel_pitch_given {
        text.push_str(
            "NOTE: --pixel-mm not given: every length labelled mm is in pixels (pitch 1).\n\n",
        );
    }
    text.push_str(&calibration.images_report());
    if let Some(r) = refit {
        text.push_str(&format!(
            "\nOpenCV export ({} coefficients, refit on a {}² grid): RMS {:.2e} px, max {:.2e} px\n",
            r.camera.distortion.count(),
            RefitOptions::default().grid,
            r.residual.rms_px,
            r.residual.max_px
        ));
    }
    text
}
