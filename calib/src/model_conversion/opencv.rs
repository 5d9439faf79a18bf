//! OpenCV's camera model (`cv::projectPoints`, calib3d), which is also COLMAP's `OPENCV` and
//! `FULL_OPENCV` up to the pixel origin.
//!
//! For a ray `(x, y) = (X/Z, Y/Z)` (camera frame x right, y down, z forward), with
//! `r² = x² + y²` and the 14 coefficients in OpenCV's order
//! `(k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4, τx, τy)`:
//!
//! ```text
//! x'' = x·(1 + k1r² + k2r⁴ + k3r⁶)/(1 + k4r² + k5r⁴ + k6r⁶) + 2p1·xy + p2(r² + 2x²) + s1r² + s2r⁴
//! y'' = y·(1 + k1r² + k2r⁴ + k3r⁶)/(1 + k4r² + k5r⁴ + k6r⁶) + p1(r² + 2y²) + 2p2·xy + s3r² + s4r⁴
//! (a, b, c)ᵀ = M(τx, τy)·(x'', y'', 1)ᵀ,   x''' = a/c,   y''' = b/c
//! u = fx·x''' + cx,   v = fy·y''' + cy
//! ```
//!
//! `M = P(R)·R`, `R = R_y(τy)·R_x(τx)` with `R_x = [[1, 0, 0], [0, cos τx, sin τx], [0, −sin τx,
//! cos τx]]`, `R_y = [[cos τy, 0, −sin τy], [0, 1, 0], [sin τy, 0, cos τy]]` and
//! `P = [[R₂₂, 0, −R₀₂], [0, R₂₂, −R₁₂], [0, 0, 1]]` (OpenCV's `computeTiltProjectionMatrix`);
//! τ in radians. Pixels `(u, v)` have the centre of the top-left pixel at (0, 0). The camera
//! matrix's skew element is not part of the model (OpenCV's projection ignores it).
//!
//! Note the tangential terms: OpenCV's **p1 multiplies 2xy in x and (r² + 2y²) in y**, p2
//! multiplies (r² + 2x²) in x — the reverse of Metashape's and of our P1, P2.

use nalgebra::{Matrix3, Vector3};
use orient_ba::{EvalError, JacobianSlots, Residual};

use super::{
    check_size, check_value, invert_forward, CameraProblem, ConversionError, Pinhole, PixelRayModel,
};
use crate::error::CalibError;

/// Index of each parameter in the refit block of an OpenCV camera: the camera matrix terms,
/// then the 14 distortion coefficients in OpenCV's order.
pub mod opencv_param {
    pub const FX: usize = 0;
    pub const FY: usize = 1;
    pub const CX: usize = 2;
    pub const CY: usize = 3;
    pub const K1: usize = 4;
    pub const K2: usize = 5;
    pub const P1: usize = 6;
    pub const P2: usize = 7;
    pub const K3: usize = 8;
    pub const K4: usize = 9;
    pub const K5: usize = 10;
    pub const K6: usize = 11;
    pub const S1: usize = 12;
    pub const S2: usize = 13;
    pub const S3: usize = 14;
    pub const S4: usize = 15;
    pub const TAU_X: usize = 16;
    pub const TAU_Y: usize = 17;
    /// Length of the block.
    pub const SIZE: usize = 18;
    /// Number of distortion coefficients.
    pub const NUM_COEFFICIENTS: usize = 14;
    /// Names of the coefficients, in OpenCV's order.
    pub const COEFFICIENT_NAMES: [&str; NUM_COEFFICIENTS] = [
        "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "tau_x", "tau_y",
    ];
}

use opencv_param as p;

/// Which of OpenCV's distortion terms a camera has: the length of its `distCoeffs` vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OpenCvDistortion {
    /// `(k1, k2, p1, p2)` — also COLMAP `OPENCV`.
    Brown4,
    /// `(k1, k2, p1, p2, k3)` — `cv::calibrateCamera`'s default.
    Brown5,
    /// `+ (k4, k5, k6)`: `CALIB_RATIONAL_MODEL` — also COLMAP `FULL_OPENCV`.
    Rational8,
    /// `+ (s1, s2, s3, s4)`: `CALIB_THIN_PRISM_MODEL`.
    ThinPrism12,
    /// `+ (τx, τy)`: `CALIB_TILTED_MODEL`.
    Tilted14,
}

impl OpenCvDistortion {
    /// The number of coefficients (4, 5, 8, 12 or 14).
    pub fn count(self) -> usize {
        match self {
            Self::Brown4 => 4,
            Self::Brown5 => 5,
            Self::Rational8 => 8,
            Self::ThinPrism12 => 12,
            Self::Tilted14 => 14,
        }
    }

    /// The model of a `distCoeffs` vector of `n` coefficients (`None` unless 4, 5, 8, 12, 14).
    pub fn from_count(n: usize) -> Option<Self> {
        match n {
            4 => Some(Self::Brown4),
            5 => Some(Self::Brown5),
            8 => Some(Self::Rational8),
            12 => Some(Self::ThinPrism12),
            14 => Some(Self::Tilted14),
            _ => None,
        }
    }
}

/// An OpenCV camera: camera matrix `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]` (px, centre of the
/// top-left pixel at (0, 0)) and distortion coefficients (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct OpenCvCamera {
    /// Width and height (px).
    pub image_size_px: [u32; 2],
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub distortion: OpenCvDistortion,
    /// All 14 coefficients in OpenCV's order; those beyond `distortion.count()` are ignored.
    pub coefficients: [f64; opencv_param::NUM_COEFFICIENTS],
}

impl OpenCvCamera {
    /// A camera from its matrix terms and a `distCoeffs` vector of 4, 5, 8, 12 or 14 values.
    pub fn new(
        image_size_px: [u32; 2],
        [fx, fy, cx, cy]: [f64; 4],
        coefficients: &[f64],
    ) -> Result<Self, CalibError> {
        let distortion = OpenCvDistortion::from_count(coefficients.len()).ok_or(
            ConversionError::InvalidCamera {
                model: "OpenCV",
                field: "distortion_coefficients",
                problem: CameraProblem::CoefficientCount(coefficients.len()),
            },
        )?;
        let mut all = [0.0; p::NUM_COEFFICIENTS];
        all[..coefficients.len()].copy_from_slice(coefficients);
        let camera = Self {
            image_size_px,
            fx,
            fy,
            cx,
            cy,
            distortion,
            coefficients: all,
        };
        camera.validate()?;
        Ok(camera)
    }

    /// The `distCoeffs` vector (its length is `distortion.count()`).
    pub fn distortion_coefficients(&self) -> &[f64] {
        &self.coefficients[..self.distortion.count()]
    }

    /// The refit block ([`opencv_param`] order), coefficients beyond the model zeroed.
    pub fn parameters(&self) -> [f64; p::SIZE] {
        let mut v = [0.0; p::SIZE];
        v[p::FX] = self.fx;
        v[p::FY] = self.fy;
        v[p::CX] = self.cx;
        v[p::CY] = self.cy;
        let n = self.distortion.count();
        v[p::K1..p::K1 + n].copy_from_slice(&self.coefficients[..n]);
        v
    }

    pub(crate) fn from_parameters(
        image_size_px: [u32; 2],
        distortion: OpenCvDistortion,
        v: &[f64],
    ) -> Self {
        let mut coefficients = [0.0; p::NUM_COEFFICIENTS];
        let n = distortion.count();
        coefficients[..n].copy_from_slice(&v[p::K1..p::K1 + n]);
        Self {
            image_size_px,
            fx: v[p::FX],
            fy: v[p::FY],
            cx: v[p::CX],
            cy: v[p::CY],
            distortion,
            coefficients,
        }
    }

    pub(crate) fn pinhole(
        image_size_px: [u32; 2],
        pinhole: Pinhole,
        distortion: OpenCvDistortion,
    ) -> Self {
        Self {
            image_size_px,
            fx: pinhole.fx,
            fy: pinhole.fy,
            cx: pinhole.cx,
            cy: pinhole.cy,
            distortion,
            coefficients: [0.0; p::NUM_COEFFICIENTS],
        }
    }
}

impl PixelRayModel for OpenCvCamera {
    fn model_name(&self) -> &'static str {
        "OpenCV"
    }

    fn image_size_px(&self) -> [u32; 2] {
        self.image_size_px
    }

    fn ray_from_pixel(&self, px: [f64; 2]) -> Option<[f64; 2]> {
        let v = self.parameters();
        let pinhole = Pinhole {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
        };
        invert_forward(|ray| project(&v, ray, None), px, pinhole)
    }

    fn pixel_from_ray(&self, ray: [f64; 2]) -> Option<[f64; 2]> {
        project(&self.parameters(), ray, None).map(|(px, _)| px)
    }

    fn validate(&self) -> Result<(), CalibError> {
        check_size("OpenCV", self.image_size_px)?;
        check_value("OpenCV", "fx", self.fx, true)?;
        check_value("OpenCV", "fy", self.fy, true)?;
        check_value("OpenCV", "cx", self.cx, false)?;
        check_value("OpenCV", "cy", self.cy, false)?;
        for (k, &c) in self.distortion_coefficients().iter().enumerate() {
            check_value("OpenCV", p::COEFFICIENT_NAMES[k], c, false)?;
        }
        Ok(())
    }
}

/// OpenCV's tilt matrix `M(τx, τy)` and its derivatives `∂M/∂τx`, `∂M/∂τy` (module doc).
fn tilt(tau_x: f64, tau_y: f64) -> [Matrix3<f64>; 3] {
    let (sx, cx) = tau_x.sin_cos();
    let (sy, cy) = tau_y.sin_cos();
    let rot_x = Matrix3::new(1.0, 0.0, 0.0, 0.0, cx, sx, 0.0, -sx, cx);
    let rot_y = Matrix3::new(cy, 0.0, -sy, 0.0, 1.0, 0.0, sy, 0.0, cy);
    let rot = rot_y * rot_x;
    let proj = |r: &Matrix3<f64>, one: f64| {
        Matrix3::new(
            r[(2, 2)],
            0.0,
            -r[(0, 2)],
            0.0,
            r[(2, 2)],
            -r[(1, 2)],
            0.0,
            0.0,
            one,
        )
    };
    let p = proj(&rot, 1.0);
    let d_rot_x = rot_y * Matrix3::new(0.0, 0.0, 0.0, 0.0, -sx, cx, 0.0, -cx, -sx);
    let d_rot_y = Matrix3::new(-sy, 0.0, -cy, 0.0, 0.0, 0.0, cy, 0.0, -sy) * rot_x;
    let d = |dr: &Matrix3<f64>| p * dr + proj(dr, 0.0) * rot;
    [p * rot, d(&d_rot_x), d(&d_rot_y)]
}

/// The pixel of `ray` for the refit block `v` ([`opencv_param`] order), the Jacobian
/// `∂(u, v)/∂(x, y)`, and on request `∂(u, v)/∂v` (2 rows of [`opencv_param::SIZE`]).
/// `None` at a pole of the rational term or of the tilt projection.
pub(crate) fn project(
    v: &[f64],
    ray: [f64; 2],
    d_params: Option<&mut [[f64; p::SIZE]; 2]>,
) -> Option<([f64; 2], [[f64; 2]; 2])> {
    let [x, y] = ray;
    let (k1, k2, k3) = (v[p::K1], v[p::K2], v[p::K3]);
    let (k4, k5, k6) = (v[p::K4], v[p::K5], v[p::K6]);
    let (p1, p2) = (v[p::P1], v[p::P2]);
    let (s1, s2, s3, s4) = (v[p::S1], v[p::S2], v[p::S3], v[p::S4]);
    let r2 = x * x + y * y;
    let (r4, r6) = (r2 * r2, r2 * r2 * r2);
    let num = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
    let den = 1.0 + k4 * r2 + k5 * r4 + k6 * r6;
    if den == 0.0 || !den.is_finite() {
        return None;
    }
    let rad = num / den;
    let d_num = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
    let d_den = k4 + 2.0 * k5 * r2 + 3.0 * k6 * r4;
    let d_rad = (d_num - rad * d_den) / den; // ∂rad/∂(r²)
    let (a1, a2, a3) = (2.0 * x * y, r2 + 2.0 * x * x, r2 + 2.0 * y * y);
    let xd0 = x * rad + p1 * a1 + p2 * a2 + s1 * r2 + s2 * r4;
    let yd0 = y * rad + p1 * a3 + p2 * a1 + s3 * r2 + s4 * r4;
    let (prism_x, prism_y) = (s1 + 2.0 * s2 * r2, s3 + 2.0 * s4 * r2); // ∂/∂(r²)
    let j0 = [
        [
            rad + 2.0 * x * x * d_rad + 2.0 * p1 * y + 6.0 * p2 * x + 2.0 * x * prism_x,
            2.0 * x * y * d_rad + 2.0 * p1 * x + 2.0 * p2 * y + 2.0 * y * prism_x,
        ],
        [
            2.0 * x * y * d_rad + 2.0 * p1 * x + 2.0 * p2 * y + 2.0 * x * prism_y,
            rad + 2.0 * y * y * d_rad + 6.0 * p1 * y + 2.0 * p2 * x + 2.0 * y * prism_y,
        ],
    ];
    let [m, dm_x, dm_y] = tilt(v[p::TAU_X], v[p::TAU_Y]);
    let d0 = Vector3::new(xd0, yd0, 1.0);
    let t = m * d0;
    if t.z == 0.0 || !t.z.is_finite() {
        return None;
    }
    let (xd, yd) = (t.x / t.z, t.y / t.z);
    // H = ∂(x''', y''')/∂(x'', y'').
    let h = [
        [
            (m[(0, 0)] - xd * m[(2, 0)]) / t.z,
            (m[(0, 1)] - xd * m[(2, 1)]) / t.z,
        ],
        [
            (m[(1, 0)] - yd * m[(2, 0)]) / t.z,
            (m[(1, 1)] - yd * m[(2, 1)]) / t.z,
        ],
    ];
    let (fx, fy) = (v[p::FX], v[p::FY]);
    let scale = [fx, fy];
    let pixel = [fx * xd + v[p::CX], fy * yd + v[p::CY]];
    let mut d_ray = [[0.0; 2]; 2];
    for i in 0..2 {
        for k in 0..2 {
            d_ray[i][k] = scale[i] * (h[i][0] * j0[0][k] + h[i][1] * j0[1][k]);
        }
    }
    if let Some(jac) = d_params {
        *jac = [[0.0; p::SIZE]; 2];
        jac[0][p::FX] = xd;
        jac[0][p::CX] = 1.0;
        jac[1][p::FY] = yd;
        jac[1][p::CY] = 1.0;
        // ∂(x'', y'')/∂q for each coefficient q.
        let g: [(usize, [f64; 2]); 12] = [
            (p::K1, [x * r2 / den, y * r2 / den]),
            (p::K2, [x * r4 / den, y * r4 / den]),
            (p::K3, [x * r6 / den, y * r6 / den]),
            (p::K4, [-x * rad * r2 / den, -y * rad * r2 / den]),
            (p::K5, [-x * rad * r4 / den, -y * rad * r4 / den]),
            (p::K6, [-x * rad * r6 / den, -y * rad * r6 / den]),
            (p::P1, [a1, a3]),
            (p::P2, [a2, a1]),
            (p::S1, [r2, 0.0]),
            (p::S2, [r4, 0.0]),
            (p::S3, [0.0, r2]),
            (p::S4, [0.0, r4]),
        ];
        for (q, gq) in g {
            for i in 0..2 {
                jac[i][q] = scale[i] * (h[i][0] * gq[0] + h[i][1] * gq[1]);
            }
        }
        for (q, dm) in [(p::TAU_X, dm_x), (p::TAU_Y, dm_y)] {
            let dt = dm * d0;
            jac[0][q] = fx * (dt.x - xd * dt.z) / t.z;
            jac[1][q] = fy * (dt.y - yd * dt.z) / t.z;
        }
    }
    Some((pixel, d_ray))
}

/// Refit residual: `project(v, ray) − pixel` (2, px), one block: the OpenCV parameters
/// ([`opencv_param`], 18).
pub(crate) struct OpenCvRay {
    pub pixel: [f64; 2],
    pub ray: [f64; 2],
}

const OPENCV_BLOCKS: [usize; 1] = [p::SIZE];

impl Residual for OpenCvRay {
    fn num_residuals(&self) -> usize {
        2
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &OPENCV_BLOCKS
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let mut jac = [[0.0; p::SIZE]; 2];
        let want = jacobians.as_ref().is_some_and(|j| j[0].is_some());
        let (px, _) = project(parameters[0], self.ray, want.then_some(&mut jac))
            .ok_or_else(|| EvalError::new("OpenCV projection at a pole of its distortion"))?;
        residuals[0] = px[0] - self.pixel[0];
        residuals[1] = px[1] - self.pixel[1];
        if let Some(j) = jacobians.and_then(|j| j[0].as_deref_mut()) {
            j[..p::SIZE].copy_from_slice(&jac[0]);
            j[p::SIZE..].copy_from_slice(&jac[1]);
        }
        Ok(())
    }
}
