//! Agisoft Metashape's frame camera model (PhotoScan ≥ 1.3, Metashape 1.5–2.x).
//!
//! From the Agisoft Metashape User Manual (Professional Edition), Appendix C "Camera models",
//! *Frame cameras*: for a point `(X, Y, Z)` in the camera frame (x right, y down, z forward),
//! `x = X/Z`, `y = Y/Z`, `r² = x² + y²`,
//!
//! ```text
//! x' = x(1 + K1r² + K2r⁴ + K3r⁶ + K4r⁸) + (P1(r² + 2x²) + 2P2·xy)(1 + P3r² + P4r⁴)
//! y' = y(1 + K1r² + K2r⁴ + K3r⁶ + K4r⁸) + (P2(r² + 2y²) + 2P1·xy)(1 + P3r² + P4r⁴)
//! u  = w·0.5 + cx + x'f + x'B1 + y'B2
//! v  = h·0.5 + cy + y'f
//! ```
//!
//! f, cx, cy, B1, B2 in px; K, P unitless; `(cx, cy)` is the principal point's offset from the
//! image centre `(w/2, h/2)`. Metashape's image coordinates start at the **outer top-left
//! corner** of the image (the centre of the top-left pixel is (0.5, 0.5), the centre of the
//! frame is `(w/2, h/2)`, as the formula's `w·0.5` for `cx = 0` says; Agisoft's own COLMAP
//! exporter, `export_for_gaussian_splatting.py` in agisoft-llc/metashape-scripts, writes COLMAP's
//! corner-origin principal point as `cx + w/2` unshifted), so in the OpenCV pixel convention of
//! this module `u_opencv = u − 0.5`.
//!
//! **P1 and P2 are swapped against OpenCV's**: Metashape's P1 multiplies `(r² + 2x²)` in x' and
//! `2xy` in y' — OpenCV's p2 does that, OpenCV's p1 multiplies `2xy` in x'' and `(r² + 2y²)` in
//! y''. Without P3, P4, K4, B1, B2 a Metashape camera is the OpenCV camera with
//! `p1_opencv = P2`, `p2_opencv = P1`, `fx = fy = f`, `cx_opencv = w/2 + cx − 0.5`.

use orient_ba::{EvalError, JacobianSlots, Residual};

use super::{
    check_size, check_value, invert_forward, CameraProblem, ConversionError, Pinhole, PixelRayModel,
};
use crate::error::CalibError;

/// Index of each parameter in the refit block of a Metashape camera.
pub mod metashape_param {
    pub const F: usize = 0;
    pub const CX: usize = 1;
    pub const CY: usize = 2;
    pub const B1: usize = 3;
    pub const B2: usize = 4;
    pub const K1: usize = 5;
    pub const K2: usize = 6;
    pub const K3: usize = 7;
    pub const K4: usize = 8;
    pub const P1: usize = 9;
    pub const P2: usize = 10;
    pub const P3: usize = 11;
    pub const P4: usize = 12;
    /// Length of the block.
    pub const SIZE: usize = 13;
    /// Names, in block order (the element names of Metashape's calibration XML).
    pub const NAMES: [&str; SIZE] = [
        "f", "cx", "cy", "b1", "b2", "k1", "k2", "k3", "k4", "p1", "p2", "p3", "p4",
    ];
}

use metashape_param as m;

/// A Metashape frame camera (module doc for the model and units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetashapeCamera {
    /// Width w and height h (px).
    pub image_size_px: [u32; 2],
    pub f: f64,
    /// Principal point offset from the image centre (px).
    pub cx: f64,
    pub cy: f64,
    /// Affinity (x scale) and non-orthogonality (skew), px.
    pub b1: f64,
    pub b2: f64,
    /// K1–K4.
    pub k: [f64; 4],
    /// P1–P4 in Metashape's numbering (not OpenCV's: module doc).
    pub p: [f64; 4],
}

impl MetashapeCamera {
    /// What [`super::refit_metashape`] estimates by default: everything except P3 and P4.
    pub const DEFAULT_ESTIMATE: [bool; m::SIZE] = [
        true, true, true, true, true, true, true, true, true, true, true, false, false,
    ];

    /// The refit block ([`metashape_param`] order).
    pub fn parameters(&self) -> [f64; m::SIZE] {
        let mut v = [0.0; m::SIZE];
        v[m::F] = self.f;
        v[m::CX] = self.cx;
        v[m::CY] = self.cy;
        v[m::B1] = self.b1;
        v[m::B2] = self.b2;
        v[m::K1..m::K1 + 4].copy_from_slice(&self.k);
        v[m::P1..m::P1 + 4].copy_from_slice(&self.p);
        v
    }

    pub(crate) fn from_parameters(image_size_px: [u32; 2], v: &[f64]) -> Self {
        Self {
            image_size_px,
            f: v[m::F],
            cx: v[m::CX],
            cy: v[m::CY],
            b1: v[m::B1],
            b2: v[m::B2],
            k: [v[m::K1], v[m::K2], v[m::K3], v[m::K4]],
            p: [v[m::P1], v[m::P2], v[m::P3], v[m::P4]],
        }
    }

    pub(crate) fn pinhole(image_size_px: [u32; 2], pinhole: Pinhole) -> Self {
        let (w, h) = (f64::from(image_size_px[0]), f64::from(image_size_px[1]));
        Self {
            image_size_px,
            f: pinhole.fy,
            cx: pinhole.cx + 0.5 - 0.5 * w,
            cy: pinhole.cy + 0.5 - 0.5 * h,
            b1: pinhole.fx - pinhole.fy,
            b2: 0.0,
            k: [0.0; 4],
            p: [0.0; 4],
        }
    }
}

impl PixelRayModel for MetashapeCamera {
    fn model_name(&self) -> &'static str {
        "Metashape"
    }

    fn image_size_px(&self) -> [u32; 2] {
        self.image_size_px
    }

    fn ray_from_pixel(&self, px: [f64; 2]) -> Option<[f64; 2]> {
        let v = self.parameters();
        let (w, h) = (
            f64::from(self.image_size_px[0]),
            f64::from(self.image_size_px[1]),
        );
        let pinhole = Pinhole {
            fx: self.f + self.b1,
            fy: self.f,
            cx: 0.5 * w + self.cx - 0.5,
            cy: 0.5 * h + self.cy - 0.5,
        };
        invert_forward(
            |ray| project(&v, self.image_size_px, ray, None),
            px,
            pinhole,
        )
    }

    fn pixel_from_ray(&self, ray: [f64; 2]) -> Option<[f64; 2]> {
        project(&self.parameters(), self.image_size_px, ray, None).map(|(px, _)| px)
    }

    fn validate(&self) -> Result<(), CalibError> {
        check_size("Metashape", self.image_size_px)?;
        let v = self.parameters();
        for (k, name) in m::NAMES.iter().enumerate() {
            check_value("Metashape", name, v[k], k == m::F)?;
        }
        if self.f + self.b1 <= 0.0 {
            return Err(ConversionError::InvalidCamera {
                model: "Metashape",
                field: "b1",
                problem: CameraProblem::FocalPlusB1NotPositive(self.f + self.b1),
            }
            .into());
        }
        Ok(())
    }
}

/// The pixel (OpenCV convention) of `ray` for the refit block `v` ([`metashape_param`]), the
/// Jacobian `∂(u, v)/∂(x, y)`, and on request `∂(u, v)/∂v` (2 rows of
/// [`metashape_param::SIZE`]).
pub(crate) fn project(
    v: &[f64],
    image_size_px: [u32; 2],
    ray: [f64; 2],
    d_params: Option<&mut [[f64; m::SIZE]; 2]>,
) -> Option<([f64; 2], [[f64; 2]; 2])> {
    let [x, y] = ray;
    let (f, b1, b2) = (v[m::F], v[m::B1], v[m::B2]);
    let (k1, k2, k3, k4) = (v[m::K1], v[m::K2], v[m::K3], v[m::K4]);
    let (p1, p2, p3, p4) = (v[m::P1], v[m::P2], v[m::P3], v[m::P4]);
    let r2 = x * x + y * y;
    let rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * (k3 + r2 * k4)));
    let d_rad = k1 + r2 * (2.0 * k2 + r2 * (3.0 * k3 + 4.0 * r2 * k4)); // ∂/∂(r²)
    let tx = p1 * (r2 + 2.0 * x * x) + 2.0 * p2 * x * y;
    let ty = p2 * (r2 + 2.0 * y * y) + 2.0 * p1 * x * y;
    let t = 1.0 + r2 * (p3 + r2 * p4);
    let d_t = p3 + 2.0 * p4 * r2;
    let xd = x * rad + tx * t;
    let yd = y * rad + ty * t;
    let jx = [
        rad + 2.0 * x * x * d_rad + (6.0 * p1 * x + 2.0 * p2 * y) * t + 2.0 * x * tx * d_t,
        2.0 * x * y * d_rad + (2.0 * p1 * y + 2.0 * p2 * x) * t + 2.0 * y * tx * d_t,
    ];
    let jy = [
        2.0 * x * y * d_rad + (2.0 * p2 * x + 2.0 * p1 * y) * t + 2.0 * x * ty * d_t,
        rad + 2.0 * y * y * d_rad + (6.0 * p2 * y + 2.0 * p1 * x) * t + 2.0 * y * ty * d_t,
    ];
    let (w, h) = (f64::from(image_size_px[0]), f64::from(image_size_px[1]));
    let pixel = [
        0.5 * w + v[m::CX] + xd * (f + b1) + yd * b2 - 0.5,
        0.5 * h + v[m::CY] + yd * f - 0.5,
    ];
    if !(pixel[0].is_finite() && pixel[1].is_finite()) {
        return None;
    }
    let d_ray = [
        [(f + b1) * jx[0] + b2 * jy[0], (f + b1) * jx[1] + b2 * jy[1]],
        [f * jy[0], f * jy[1]],
    ];
    if let Some(jac) = d_params {
        *jac = [[0.0; m::SIZE]; 2];
        jac[0][m::F] = xd;
        jac[1][m::F] = yd;
        jac[0][m::CX] = 1.0;
        jac[1][m::CY] = 1.0;
        jac[0][m::B1] = xd;
        jac[0][m::B2] = yd;
        let (r4, r6) = (r2 * r2, r2 * r2 * r2);
        // ∂(x', y')/∂q.
        let g: [(usize, [f64; 2]); 8] = [
            (m::K1, [x * r2, y * r2]),
            (m::K2, [x * r4, y * r4]),
            (m::K3, [x * r6, y * r6]),
            (m::K4, [x * r6 * r2, y * r6 * r2]),
            (m::P1, [(r2 + 2.0 * x * x) * t, 2.0 * x * y * t]),
            (m::P2, [2.0 * x * y * t, (r2 + 2.0 * y * y) * t]),
            (m::P3, [tx * r2, ty * r2]),
            (m::P4, [tx * r4, ty * r4]),
        ];
        for (q, gq) in g {
            jac[0][q] = (f + b1) * gq[0] + b2 * gq[1];
            jac[1][q] = f * gq[1];
        }
    }
    Some((pixel, d_ray))
}

/// Refit residual: `project(v, ray) − pixel` (2, px), one block: the Metashape parameters
/// ([`metashape_param`], 13).
pub(crate) struct MetashapeRay {
    pub pixel: [f64; 2],
    pub ray: [f64; 2],
    pub image_size_px: [u32; 2],
}

const METASHAPE_BLOCKS: [usize; 1] = [m::SIZE];

impl Residual for MetashapeRay {
    fn num_residuals(&self) -> usize {
        2
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &METASHAPE_BLOCKS
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let mut jac = [[0.0; m::SIZE]; 2];
        let want = jacobians.as_ref().is_some_and(|j| j[0].is_some());
        let (px, _) = project(
            parameters[0],
            self.image_size_px,
            self.ray,
            want.then_some(&mut jac),
        )
        .ok_or_else(|| EvalError::new("Metashape projection is not finite"))?;
        residuals[0] = px[0] - self.pixel[0];
        residuals[1] = px[1] - self.pixel[1];
        if let Some(j) = jacobians.and_then(|j| j[0].as_deref_mut()) {
            j[..m::SIZE].copy_from_slice(&jac[0]);
            j[m::SIZE..].copy_from_slice(&jac[1]);
        }
        Ok(())
    }
}
