//! The photogrammetric camera: Brown/Australis interior orientation and the image-point
//! observation (collinearity with the "backward" distortion model).
//!
//! ## Frames and units
//!
//! * **Sensor frame** (`sensor`): mm on the image plane, origin at the outer corner of the
//!   first pixel row and column (top-left), x right, y **down** — pixel coordinates times the
//!   pixel pitch, with the pixel-centre convention of the reader (`x_mm = (col + 0.5)·pitch`
//!   when integer coordinates are pixel centres). The principal point `(xp, yp)` is stated in
//!   this frame, as DBAT and PhotoModeler report it.
//! * **Image frame** (`img`): mm relative to the principal point, x right, y **up**:
//!   `x̄ = x_s − xp`, `ȳ = −(y_s − yp)`.
//! * **Camera frame** (`cam`): x right, y up, z towards the viewer; the camera looks along −z.
//!
//! ## Model (DESIGN.md §3)
//!
//! ```text
//! r² = x̄² + ȳ²
//! Δx = x̄(K1r² + K2r⁴ + K3r⁶) + P1(r² + 2x̄²) + 2P2x̄ȳ + B1x̄ + B2ȳ
//! Δy = ȳ(K1r² + K2r⁴ + K3r⁶) + P2(r² + 2ȳ²) + 2P1x̄ȳ
//! p  = rot_cam_from_map · (X − X0)
//! x̄ + Δx = −c p_x / p_z,   ȳ + Δy = −c p_y / p_z
//! ```
//!
//! K1 in mm⁻², K2 mm⁻⁴, K3 mm⁻⁶, P1, P2 in mm⁻¹, B1, B2 unitless. The residual is the
//! backward form `(x̄ + Δx, ȳ + Δy) − (−c p_x/p_z, −c p_y/p_z)` in mm (DBAT's
//! `res_euler_brown`), weighted by the image point's σ in mm.
//!
//! DBAT reports (and its camera files) use the same parameter values as this model; its
//! model 3 places the x scale B1 before the distortion ([`Affinity::ScaleBeforeDistortion`]).

use std::ops::{Index, IndexMut};

use nalgebra::{Matrix2, Matrix2x3, Vector3};
use orient_ins::{quaternion_rotate, quaternion_rotate_jacobian};
use serde::{Deserialize, Serialize};

use crate::error::EvalError;
use crate::residual::{JacobianSlots, Residual};

/// The start of the [`EvalError`] message of an image point whose object point is not in front
/// of its camera (`p_z ≥ 0` in the camera frame); callers match a depth failure on it.
pub const NOT_IN_FRONT: &str = "object point not in front of the camera";

/// Index of each parameter in the interior-orientation block.
pub mod io {
    pub const C: usize = 0;
    pub const XP: usize = 1;
    pub const YP: usize = 2;
    pub const K1: usize = 3;
    pub const K2: usize = 4;
    pub const K3: usize = 5;
    pub const P1: usize = 6;
    pub const P2: usize = 7;
    pub const B1: usize = 8;
    pub const B2: usize = 9;
    /// Length of the block.
    pub const SIZE: usize = 10;
    /// Names, in block order, for reports.
    pub const NAMES: [&str; SIZE] = ["c", "xp", "yp", "K1", "K2", "K3", "P1", "P2", "B1", "B2"];
    /// Keys with their unit, in block order, for files (JSON documents and reports): the
    /// parameters are stored in these units (mm, and K1…P2 in the powers of mm of the module
    /// doc: `k1_per_mm2` is K1 in mm⁻² with `r` in mm; B1, B2 unitless).
    pub const KEYS: [&str; SIZE] = [
        "c_mm",
        "xp_mm",
        "yp_mm",
        "k1_per_mm2",
        "k2_per_mm4",
        "k3_per_mm6",
        "p1_per_mm",
        "p2_per_mm",
        "b1",
        "b2",
    ];
    /// The unit of each parameter, in block order (`""`: unitless).
    pub const UNITS: [&str; SIZE] = [
        "mm", "mm", "mm", "mm^-2", "mm^-4", "mm^-6", "mm^-1", "mm^-1", "", "",
    ];
}

/// Interior orientation `[c, xp, yp, K1, K2, K3, P1, P2, B1, B2]` in the block order of
/// [`io`], in the units of [`io::UNITS`] (mm; K1 mm⁻², K2 mm⁻⁴, K3 mm⁻⁶, P1, P2 mm⁻¹ with `r`
/// in mm; B1, B2 unitless), the principal point in the sensor frame (mm from the top-left
/// corner, y down; see the module doc). The one type of a camera's IO outside the solver: the
/// residuals evaluate the free functions ([`distortion`], [`ray_in_cam`]) on the solver's
/// parameter-block slices, and the methods here delegate to them.
///
/// Indexing by the [`io`] constants (`iop[io::C]`) reads and writes one parameter. Serialised
/// as the plain array of 10 numbers in block order (as `[f64; 10]` was).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct InteriorOrientation(pub [f64; io::SIZE]);

impl InteriorOrientation {
    /// Principal distance `c` (mm).
    pub fn c(&self) -> f64 {
        self.0[io::C]
    }
    /// Principal point x in the sensor frame (mm, from the left edge).
    pub fn xp(&self) -> f64 {
        self.0[io::XP]
    }
    /// Principal point y in the sensor frame (mm, from the top edge, y down).
    pub fn yp(&self) -> f64 {
        self.0[io::YP]
    }
    /// Radial distortion K1 (mm⁻²).
    pub fn k1(&self) -> f64 {
        self.0[io::K1]
    }
    /// Radial distortion K2 (mm⁻⁴).
    pub fn k2(&self) -> f64 {
        self.0[io::K2]
    }
    /// Radial distortion K3 (mm⁻⁶).
    pub fn k3(&self) -> f64 {
        self.0[io::K3]
    }
    /// Decentring distortion P1 (mm⁻¹).
    pub fn p1(&self) -> f64 {
        self.0[io::P1]
    }
    /// Decentring distortion P2 (mm⁻¹).
    pub fn p2(&self) -> f64 {
        self.0[io::P2]
    }
    /// Affinity B1 (x scale, unitless).
    pub fn b1(&self) -> f64 {
        self.0[io::B1]
    }
    /// Affinity B2 (shear, unitless).
    pub fn b2(&self) -> f64 {
        self.0[io::B2]
    }

    /// The parameters in [`io`] order, as the solver's parameter-block slice.
    pub fn as_slice(&self) -> &[f64] {
        &self.0
    }

    /// The parameters in [`io`] order.
    pub fn as_array(&self) -> &[f64; io::SIZE] {
        &self.0
    }

    /// `(Δx, Δy)` and `∂(x̄ + Δx, ȳ + Δy)/∂(x̄, ȳ)` at image point `(x̄, ȳ)` (mm):
    /// [`distortion`].
    pub fn distortion(&self, image_mm: [f64; 2]) -> ([f64; 2], Matrix2<f64>) {
        distortion(&self.0, image_mm)
    }

    /// The cam-frame ray `(x̄ + Δx, ȳ + Δy, −c)` (mm, not normalised) of a sensor-frame
    /// measurement (mm): [`ray_in_cam`].
    pub fn ray_in_cam(&self, sensor_mm: [f64; 2], affinity: Affinity) -> Vector3<f64> {
        ray_in_cam(&self.0, sensor_mm, affinity)
    }
}

impl From<[f64; io::SIZE]> for InteriorOrientation {
    fn from(values: [f64; io::SIZE]) -> Self {
        Self(values)
    }
}

impl From<InteriorOrientation> for [f64; io::SIZE] {
    fn from(iop: InteriorOrientation) -> Self {
        iop.0
    }
}

/// `iop[io::C]`: the parameter at an [`io`] index.
impl Index<usize> for InteriorOrientation {
    type Output = f64;
    fn index(&self, index: usize) -> &f64 {
        &self.0[index]
    }
}

impl IndexMut<usize> for InteriorOrientation {
    fn index_mut(&mut self, index: usize) -> &mut f64 {
        &mut self.0[index]
    }
}

/// Image-frame coordinates `(x̄, ȳ)` of a sensor-frame point for principal point `(xp, yp)`.
#[inline]
pub fn sensor_to_image(sensor: [f64; 2], xp: f64, yp: f64) -> [f64; 2] {
    [sensor[0] - xp, -(sensor[1] - yp)]
}

/// `(Δx, Δy)` and `∂(x̄ + Δx, ȳ + Δy)/∂(x̄, ȳ)` at image point `(x̄, ȳ)`.
pub fn distortion(iop: &[f64], xy: [f64; 2]) -> ([f64; 2], Matrix2<f64>) {
    let (x, y) = (xy[0], xy[1]);
    let (k1, k2, k3) = (iop[io::K1], iop[io::K2], iop[io::K3]);
    let (p1, p2, b1, b2) = (iop[io::P1], iop[io::P2], iop[io::B1], iop[io::B2]);
    let r2 = x * x + y * y;
    let radial = r2 * (k1 + r2 * (k2 + r2 * k3));
    let dradial = 2.0 * (k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3)); // ∂radial/∂(r²) · 2
    let dx = x * radial + p1 * (r2 + 2.0 * x * x) + 2.0 * p2 * x * y + b1 * x + b2 * y;
    let dy = y * radial + p2 * (r2 + 2.0 * y * y) + 2.0 * p1 * x * y;
    let m = Matrix2::new(
        1.0 + radial + x * x * dradial + 6.0 * p1 * x + 2.0 * p2 * y + b1,
        x * y * dradial + 2.0 * p1 * y + 2.0 * p2 * x + b2,
        x * y * dradial + 2.0 * p2 * x + 2.0 * p1 * y,
        1.0 + radial + y * y * dradial + 6.0 * p2 * y + 2.0 * p1 * x,
    );
    ([dx, dy], m)
}

/// The sensor-frame point that the backward model maps onto the ideal image point
/// `(−c p_x/p_z, −c p_y/p_z)` ([`Affinity::Additive`]): `x̄ = ideal − Δ(x̄)` by fixed-point
/// iteration (converges for any realistic distortion), then back to the sensor frame. The
/// forward model of simulations.
pub fn sensor_point_from_ideal(iop: &[f64], ideal: [f64; 2]) -> [f64; 2] {
    let mut xy = ideal;
    for _ in 0..60 {
        let (d, _) = distortion(iop, xy);
        let next = [ideal[0] - d[0], ideal[1] - d[1]];
        let done = (next[0] - xy[0]).abs().max((next[1] - xy[1]).abs()) < 1e-15;
        xy = next;
        if done {
            break;
        }
    }
    [xy[0] + iop[io::XP], iop[io::YP] - xy[1]]
}

/// How the affinity terms B1 (x scale) and B2 (shear) enter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Affinity {
    /// Australis / DESIGN.md §3: `Δx += B1 x̄ + B2 ȳ`, distortion evaluated at `(x̄, ȳ)`.
    #[default]
    Additive,
    /// DBAT model 3: the sensor x is scaled first, `x̄ = (1 + B1) x_s − xp`, distortion is
    /// evaluated at that point, then the shear `x ← x + B2 y` is applied to the corrected point.
    ScaleBeforeDistortion,
}

/// The corrected (backward) image point `T (x̄ + Δx, ȳ + Δy)` of a sensor-frame measurement and
/// its Jacobian with respect to the interior orientation (2 rows of [`io::SIZE`]; the column of
/// c is zero: c enters through the projection only).
pub fn corrected_image_point(
    iop: &[f64],
    sensor_mm: [f64; 2],
    affinity: Affinity,
) -> ([f64; 2], [[f64; io::SIZE]; 2]) {
    let mut jac = [[0.0; io::SIZE]; 2];
    let (xy, delta, m, shear) = match affinity {
        Affinity::Additive => {
            let xy = sensor_to_image(sensor_mm, iop[io::XP], iop[io::YP]);
            let (delta, m) = distortion(iop, xy);
            jac[0][io::B1] = xy[0];
            jac[0][io::B2] = xy[1];
            (xy, delta, m, 0.0)
        }
        Affinity::ScaleBeforeDistortion => {
            let mut plain = [0.0; io::SIZE];
            plain.copy_from_slice(&iop[..io::SIZE]);
            plain[io::B1] = 0.0;
            plain[io::B2] = 0.0;
            let scaled = [(1.0 + iop[io::B1]) * sensor_mm[0], sensor_mm[1]];
            let xy = sensor_to_image(scaled, iop[io::XP], iop[io::YP]);
            let (delta, m) = distortion(&plain, xy);
            jac[0][io::B1] = m[(0, 0)] * sensor_mm[0];
            jac[1][io::B1] = m[(1, 0)] * sensor_mm[0];
            (xy, delta, m, iop[io::B2])
        }
    };
    let (x, y) = (xy[0], xy[1]);
    let r2 = x * x + y * y;
    for i in 0..2 {
        jac[i][io::XP] = -m[(i, 0)];
        jac[i][io::YP] = m[(i, 1)];
        jac[i][io::K1] = xy[i] * r2;
        jac[i][io::K2] = xy[i] * r2 * r2;
        jac[i][io::K3] = xy[i] * r2 * r2 * r2;
    }
    jac[0][io::P1] = r2 + 2.0 * x * x;
    jac[1][io::P1] = 2.0 * x * y;
    jac[0][io::P2] = 2.0 * x * y;
    jac[1][io::P2] = r2 + 2.0 * y * y;
    let l = [x + delta[0], y + delta[1]];
    if affinity == Affinity::Additive {
        return (l, jac);
    }
    // Shear after distortion: corrected = [[1, B2], [0, 1]] l.
    let [row_x, row_y] = &mut jac;
    for (a, b) in row_x.iter_mut().zip(row_y.iter()) {
        *a += shear * b;
    }
    jac[0][io::B2] = l[1];
    ([l[0] + shear * l[1], l[1]], jac)
}

/// The cam-frame ray `(x̄, ȳ, −c)` of a corrected (distortion-free) image point `(x̄, ȳ)` (mm,
/// image frame) with principal distance `c` (mm): the direction from the projection centre to
/// the object point, not normalised (the camera looks along −z).
#[inline]
pub fn ray_from_image_point(image_mm: [f64; 2], c_mm: f64) -> Vector3<f64> {
    Vector3::new(image_mm[0], image_mm[1], -c_mm)
}

/// The cam-frame ray `(x̄ + Δx, ȳ + Δy, −c)` (mm, not normalised) of a sensor-frame measurement
/// (mm): the corrected point of [`corrected_image_point`] and [`ray_from_image_point`].
pub fn ray_in_cam(iop: &[f64], sensor_mm: [f64; 2], affinity: Affinity) -> Vector3<f64> {
    let (xy, _) = corrected_image_point(iop, sensor_mm, affinity);
    ray_from_image_point(xy, iop[io::C])
}

/// One measured image point in the sensor frame (mm), observed by one image.
///
/// Blocks, in order: interior orientation (10, [`io`]), `rot_cam_from_map` as a unit
/// quaternion `[w, x, y, z]` (4), projection centre `X0` in map (3), object point `X` in map (3).
/// Residual (2, mm): see the module doc. Fails to evaluate when the point is not in front of the
/// camera (`p_z ≥ 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImagePoint {
    pub sensor_mm: [f64; 2],
    pub affinity: Affinity,
}

const IMAGE_POINT_BLOCKS: [usize; 4] = [io::SIZE, 4, 3, 3];

impl Residual for ImagePoint {
    fn num_residuals(&self) -> usize {
        2
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &IMAGE_POINT_BLOCKS
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let (iop, q, x0, x) = (parameters[0], parameters[1], parameters[2], parameters[3]);
        let q = [q[0], q[1], q[2], q[3]];
        let d = Vector3::new(x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]);
        let p = quaternion_rotate(&q, &d);
        if p.z >= 0.0 || !p.z.is_finite() {
            return Err(EvalError::new(format!(
                "{NOT_IN_FRONT} (depth {:.6})",
                -p.z
            )));
        }
        let c = iop[io::C];
        let inv_z = 1.0 / p.z;
        let proj = [-c * p.x * inv_z, -c * p.y * inv_z];
        let (corrected, dcorr) = corrected_image_point(iop, self.sensor_mm, self.affinity);
        residuals[0] = corrected[0] - proj[0];
        residuals[1] = corrected[1] - proj[1];

        let Some(jac) = jacobians else {
            return Ok(());
        };
        // ∂r/∂p = −∂proj/∂p = c [1/p_z, 0, −p_x/p_z²; 0, 1/p_z, −p_y/p_z²].
        let dr_dp = Matrix2x3::new(
            c * inv_z,
            0.0,
            -c * p.x * inv_z * inv_z,
            0.0,
            c * inv_z,
            -c * p.y * inv_z * inv_z,
        );
        if let Some(j) = jac[0].as_deref_mut() {
            for i in 0..2 {
                let row = &mut j[i * io::SIZE..(i + 1) * io::SIZE];
                row.copy_from_slice(&dcorr[i]);
                row[io::C] = [p.x, p.y][i] * inv_z;
            }
        }
        if let Some(j) = jac[1].as_deref_mut() {
            let jq = dr_dp * quaternion_rotate_jacobian(&q, &d);
            for i in 0..2 {
                for k in 0..4 {
                    j[i * 4 + k] = jq[(i, k)];
                }
            }
        }
        let need_points = jac[2].is_some() || jac[3].is_some();
        if need_points {
            // ∂p/∂X = R(q): columns R e_k.
            let mut dr_dx = Matrix2x3::zeros();
            for k in 0..3 {
                let mut e = Vector3::zeros();
                e[k] = 1.0;
                let col = dr_dp * quaternion_rotate(&q, &e);
                dr_dx.set_column(k, &col);
            }
            if let Some(j) = jac[2].as_deref_mut() {
                for i in 0..2 {
                    for k in 0..3 {
                        j[i * 3 + k] = -dr_dx[(i, k)];
                    }
                }
            }
            if let Some(j) = jac[3].as_deref_mut() {
                for i in 0..2 {
                    for k in 0..3 {
                        j[i * 3 + k] = dr_dx[(i, k)];
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check_jacobians;
    use nalgebra::UnitQuaternion;

    fn sample_iop() -> [f64; io::SIZE] {
        [
            7.46, 3.6, 2.6, 4.6e-3, -4.3e-5, 1e-6, 2e-4, -1e-4, 1e-4, -2e-4,
        ]
    }

    #[test]
    fn image_point_jacobians_match_central_differences() {
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.4, 2.9));
        let q = [q.w, q.i, q.j, q.k];
        let x0 = [0.5, -1.0, 3.0];
        for point in [[0.1, 0.2, 0.0], [1.0, 0.9, 0.3], [-0.4, 0.3, -0.2]] {
            for affinity in [Affinity::Additive, Affinity::ScaleBeforeDistortion] {
                let res = ImagePoint {
                    sensor_mm: [1.2, 4.3],
                    affinity,
                };
                let iop = sample_iop();
                let check = check_jacobians(&res, &[&iop, &q, &x0, &point], 1e-7).unwrap();
                assert!(check.max_relative_error < 1e-6, "{affinity:?}: {check:?}");
            }
        }
    }

    #[test]
    fn a_projected_point_has_zero_residual() {
        // Project a point with the forward model solved by fixed-point iteration, then check
        // the backward residual vanishes.
        let iop = sample_iop();
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.1, 0.2, -0.3));
        let qa = [q.w, q.i, q.j, q.k];
        let x0 = [0.0, 0.0, 2.0];
        let point = [0.3, -0.2, 0.1];
        let p = q * (Vector3::from_column_slice(&point) - Vector3::from_column_slice(&x0));
        let ideal = [-iop[io::C] * p.x / p.z, -iop[io::C] * p.y / p.z];
        let sensor = sensor_point_from_ideal(&iop, ideal);
        let res = ImagePoint {
            sensor_mm: sensor,
            affinity: Affinity::Additive,
        };
        let mut r = [0.0; 2];
        res.evaluate(&[&iop, &qa, &x0, &point], &mut r, None)
            .unwrap();
        assert!(r[0].abs() < 1e-12 && r[1].abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn behind_the_camera_is_an_evaluation_error() {
        let res = ImagePoint {
            sensor_mm: [1.0, 1.0],
            affinity: Affinity::Additive,
        };
        let mut r = [0.0; 2];
        let err = res
            .evaluate(
                &[
                    &sample_iop(),
                    &[1.0, 0.0, 0.0, 0.0],
                    &[0.0; 3],
                    &[0.0, 0.0, 1.0],
                ],
                &mut r,
                None,
            )
            .unwrap_err();
        assert!(err.to_string().contains("not in front"), "{err}");
    }

    #[test]
    fn interior_orientation_names_the_block_and_delegates_bit_for_bit() {
        let values = sample_iop();
        let mut iop = InteriorOrientation::from(values);
        let named = [
            iop.c(),
            iop.xp(),
            iop.yp(),
            iop.k1(),
            iop.k2(),
            iop.k3(),
            iop.p1(),
            iop.p2(),
            iop.b1(),
            iop.b2(),
        ];
        for k in 0..io::SIZE {
            assert_eq!(named[k].to_bits(), values[k].to_bits(), "{}", io::NAMES[k]);
            assert_eq!(iop[k].to_bits(), values[k].to_bits());
        }
        assert_eq!(iop.as_slice(), &values[..]);
        assert_eq!(<[f64; io::SIZE]>::from(iop), values);
        for affinity in [Affinity::Additive, Affinity::ScaleBeforeDistortion] {
            let a = iop.ray_in_cam([1.3, 4.1], affinity);
            let b = ray_in_cam(&values, [1.3, 4.1], affinity);
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        }
        assert_eq!(
            iop.distortion([0.7, -0.2]),
            distortion(&values, [0.7, -0.2])
        );
        iop[io::C] = 8.0;
        assert_eq!(iop.c(), 8.0);
        assert_eq!(iop.as_array()[io::XP], values[io::XP]);
        let json = serde_json::to_string(&iop).unwrap();
        assert!(json.starts_with("[8.0,3.6,2.6,"), "{json}");
        let back: InteriorOrientation = serde_json::from_str(&json).unwrap();
        assert_eq!(back, iop);
    }
}
