//! The camera of an image calibration
//! ([`crate::image_calibration::calibrate_from_detections`]) with its image size, and as an
//! OpenCV camera by a refit on a dense grid ([`crate::model_conversion::refit_opencv`]).

pub use crate::camera_export::{OpenCvExport, OPENCV_MAX_PX};
use crate::image_calibration::ImageCalibration;
use crate::model_conversion::{CameraProblem, ConversionError, FrameCamera};
use crate::CalibError;

/// The calibrated camera of `calibration` with its image size.
///
/// # Errors
/// [`ConversionError::InvalidCamera`] when a side does not fit in `u32`.
pub fn frame_camera(calibration: &ImageCalibration) -> Result<FrameCamera, CalibError> {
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
    Ok(FrameCamera {
        camera: calibration.network.cameras[0].clone(),
        image_size_px: [side(size[0], "width")?, side(size[1], "height")?],
    })
}

/// The calibration as an OpenCV camera ([`crate::camera_export::opencv_export`]).
pub fn opencv_export(calibration: &ImageCalibration) -> Result<OpenCvExport, CalibError> {
    crate::camera_export::opencv_export(&frame_camera(calibration)?)
}
