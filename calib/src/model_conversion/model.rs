//! What every camera model of the conversion shares: the [`PixelRayModel`] trait, the pinhole
//! start of a refit, the 2-D Newton inversion and the parameter checks.

use crate::error::{CalibError, CameraProblem, ConversionError};

/// A Newton inversion of a model (pixel → ray or ray → pixel) has converged when the image
/// residual is below this (px).
const INVERSION_TOLERANCE_PX: f64 = 1e-10;
/// Iterations of a Newton inversion before giving up.
const INVERSION_ITERATIONS: usize = 60;

/// A camera model as a map between pixels and rays (conventions: the module doc).
pub trait PixelRayModel {
    /// A short name for messages (`OpenCV`, `Metashape`, `photogrammetric`).
    fn model_name(&self) -> &'static str;
    /// Width and height of the image in px.
    fn image_size_px(&self) -> [u32; 2];
    /// The ray `(x, y)` imaged at pixel `px`; `None` where the model cannot be inverted.
    fn ray_from_pixel(&self, px: [f64; 2]) -> Option<[f64; 2]>;
    /// The pixel of ray `(x, y)`; `None` where the model is not defined.
    fn pixel_from_ray(&self, ray: [f64; 2]) -> Option<[f64; 2]>;
    /// Checks the parameters (finite, focal length > 0, non-empty image).
    fn validate(&self) -> Result<(), CalibError>;
}

/// A pinhole with an affine pixel grid, `u = fx·x + cx`, `v = fy·y + cy` (px, OpenCV pixel
/// convention): the starting point of every refit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pinhole {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// Solves `f(z) = target` for z by Newton's method from `start`; `f` returns its value and
/// Jacobian `∂f/∂z` (row-major 2 × 2). `tolerance` is on `|f(z) − target|`. `None` when the
/// iteration fails (singular Jacobian, undefined `f`, no convergence).
pub(crate) fn newton_2d(
    f: impl Fn([f64; 2]) -> Option<([f64; 2], [[f64; 2]; 2])>,
    target: [f64; 2],
    start: [f64; 2],
    tolerance: f64,
) -> Option<[f64; 2]> {
    let mut z = start;
    for _ in 0..INVERSION_ITERATIONS {
        let (value, j) = f(z)?;
        let r = [target[0] - value[0], target[1] - value[1]];
        if r[0].abs().max(r[1].abs()) <= tolerance {
            return Some(z);
        }
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let dz = [
            (j[1][1] * r[0] - j[0][1] * r[1]) / det,
            (j[0][0] * r[1] - j[1][0] * r[0]) / det,
        ];
        z = [z[0] + dz[0], z[1] + dz[1]];
        if !(z[0].is_finite() && z[1].is_finite()) {
            return None;
        }
    }
    let (value, _) = f(z)?;
    let r = (target[0] - value[0])
        .abs()
        .max((target[1] - value[1]).abs());
    (r <= tolerance * 1e3).then_some(z)
}

/// The ray of a pixel under a forward model `pixel = project(ray)` (OpenCV, Metashape), by
/// Newton from the pinhole ray.
pub(crate) fn invert_forward(
    project: impl Fn([f64; 2]) -> Option<([f64; 2], [[f64; 2]; 2])>,
    px: [f64; 2],
    pinhole: Pinhole,
) -> Option<[f64; 2]> {
    let start = [
        (px[0] - pinhole.cx) / pinhole.fx,
        (px[1] - pinhole.cy) / pinhole.fy,
    ];
    newton_2d(project, px, start, INVERSION_TOLERANCE_PX)
}

/// Checks that a camera parameter is finite (and, with `positive`, > 0).
pub(crate) fn check_value(
    model: &'static str,
    field: &'static str,
    value: f64,
    positive: bool,
) -> Result<(), ConversionError> {
    if !value.is_finite() || (positive && value <= 0.0) {
        return Err(ConversionError::InvalidCamera {
            model,
            field,
            problem: if positive {
                CameraProblem::NotPositive(value)
            } else {
                CameraProblem::NotFinite(value)
            },
        });
    }
    Ok(())
}

/// Checks that an image has a non-zero size.
pub(crate) fn check_size(model: &'static str, size: [u32; 2]) -> Result<(), ConversionError> {
    if size[0] == 0 || size[1] == 0 {
        return Err(ConversionError::InvalidCamera {
            model,
            field: "image_size_px",
            problem: CameraProblem::EmptyImage {
                width: size[0],
                height: size[1],
            },
        });
    }
    Ok(())
}
