//! Observations of integrated sensor orientation (ISO) and boresight calibration: the GPS/INS
//! exterior orientation of an image ([`InsPose`]) and the GNSS antenna position at an exposure
//! ([`GnssAntenna`]), seed eq. 6–7 and §6.1.
//!
//! ## Frames, symbols, units
//!
//! * `map` (m): the object space of the adjustment (local ENU tangent plane, or ECEF).
//! * `body` (b): the IMU, x forward, y right, z down. `nav` (n): local-level NED at the vehicle.
//! * `cam` (c): photogrammetric camera frame, x right, y up, z towards the viewer.
//! * `R_cm` = `rot_cam_from_map` (the image's attitude block, as in
//!   [`crate::models::camera::ImagePoint`]); `R_mc = R_cmᵀ` = `rot_map_from_cam`.
//! * `R_mb` = `rot_map_from_body` (INS attitude C_b^m), `R_bc` = `rot_body_from_cam` (the
//!   boresight matrix R_C^BINS), `X0` the projection centre in map.
//!
//! Georeferencing (seed eq. 6): `point_in_map = pos_ins(t) + R_mb(t)·(s·R_bc·p_cam +
//! offset_in_body)`. With `p_cam = 0` this is the projection centre, and comparing with the
//! collinearity `point_in_map = X0 + s·R_mc·p_cam`:
//!
//! ```text
//! X0   = pos_ins + R_mb · offset_in_body
//! R_mc = R_mb · R_bc
//! ```
//!
//! which is what [`InsPose`] observes.
//!
//! ## Time offset
//!
//! `t_ins = t_camera + dt` (and `t_gnss = t_camera + dt` for [`GnssAntenna`]): the exposure
//! stamped `t` by the camera happened at `t + dt` on the navigation clock. The observation is
//! the trajectory sampled at the camera's time stamp `t`; the residual moves it to `t + dt` to
//! first order with the velocity and angular rate at `t` (exact for constant velocity and
//! rate), which is accurate for the millisecond offsets being estimated.
//!
//! ## Quaternion blocks
//!
//! Quaternion blocks (`[w, x, y, z]`, Hamilton, as in `ImagePoint` and
//! [`crate::So3Quaternion`]) are normalised inside: the residual is a function of the
//! rotation only, and the ambient Jacobians (4 columns) have no component along `q`. At a unit
//! quaternion the tangent Jacobian the solver forms with the manifold is the same as with any
//! other extension. A quaternion with a non-finite entry or a norm below 1e-6 is an
//! [`EvalError`]; so is any non-finite residual or Jacobian (e.g. an attitude residual of
//! exactly π, where the logarithm is not differentiable).
//!
//! Every block can be free or fixed by the caller (fixed blocks get no Jacobian slot); known
//! and estimated calibration use the same residual.

use nalgebra::{Matrix3, Matrix4, Matrix6, SMatrix, UnitQuaternion, Vector3};
use orient_ins::{log_so3, quaternion_rotate, quaternion_rotate_jacobian, right_jacobian_inv_so3};

use crate::error::{BaError, EvalError};
use crate::residual::{JacobianSlots, Residual};

/// Smallest quaternion norm accepted before normalisation.
const MIN_QUATERNION_NORM: f64 = 1e-6;

/// A quaternion block normalised: `q̂ = q/|q|`, `R(q̂)` and, on request, `∂R(q̂)/∂q_j` for the
/// four ambient components `q_j`.
struct RotationBlock {
    rot: Matrix3<f64>,
    unit: [f64; 4],
    /// `∂q̂/∂q = (I − q̂q̂ᵀ)/|q|`.
    normalise_jacobian: Matrix4<f64>,
}

impl RotationBlock {
    fn new(block: &[f64], name: &str) -> Result<Self, EvalError> {
        let q = nalgebra::Vector4::new(block[0], block[1], block[2], block[3]);
        let norm = q.norm();
        if !norm.is_finite() || norm < MIN_QUATERNION_NORM {
            return Err(EvalError::new(format!(
                "{name}: degenerate quaternion [{}, {}, {}, {}]",
                q[0], q[1], q[2], q[3]
            )));
        }
        let u = q / norm;
        let unit = [u[0], u[1], u[2], u[3]];
        let mut rot = Matrix3::zeros();
        for k in 0..3 {
            rot.set_column(k, &quaternion_rotate(&unit, &Vector3::ith(k, 1.0)));
        }
        Ok(Self {
            rot,
            unit,
            normalise_jacobian: (Matrix4::identity() - u * u.transpose()) / norm,
        })
    }

    /// `∂R(q̂)/∂q_j`, j = 0..4 (w, x, y, z).
    fn derivatives(&self) -> [Matrix3<f64>; 4] {
        let mut d = [Matrix3::zeros(); 4];
        for k in 0..3 {
            // ∂(R e_k)/∂q = ∂(R e_k)/∂q̂ · ∂q̂/∂q (3 × 4).
            let col = quaternion_rotate_jacobian(&self.unit, &Vector3::ith(k, 1.0))
                * self.normalise_jacobian;
            for (j, dj) in d.iter_mut().enumerate() {
                dj.set_column(k, &col.column(j));
            }
        }
        d
    }
}

/// `vee(½(A − Aᵀ))`: the vector of the skew part of `A` (for `A = Eᵀ dE` with `E` a rotation,
/// the body-frame rotation increment of `dE`).
fn vee_of_skew_part(a: &Matrix3<f64>) -> Vector3<f64> {
    0.5 * Vector3::new(
        a[(2, 1)] - a[(1, 2)],
        a[(0, 2)] - a[(2, 0)],
        a[(1, 0)] - a[(0, 1)],
    )
}

/// Writes `m` into rows `row0..row0 + 3` of a row-major Jacobian slot with `C` columns.
fn write_block<const C: usize>(slot: &mut [f64], row0: usize, m: &SMatrix<f64, 3, C>) {
    for i in 0..3 {
        for k in 0..C {
            slot[(row0 + i) * C + k] = m[(i, k)];
        }
    }
}

fn check_finite(what: &str, values: &[f64]) -> Result<(), EvalError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(EvalError::new(format!("{what} is not finite")))
    }
}

fn check_jacobians_finite(what: &str, jac: &JacobianSlots<'_, '_>) -> Result<(), EvalError> {
    for slot in jac.iter().flatten() {
        check_finite(what, slot)?;
    }
    Ok(())
}

/// `W = L⁻¹` with `Σ = L Lᵀ` (Cholesky), so that `WᵀW = Σ⁻¹`.
fn sqrt_information_of<const D: usize>(
    what: &str,
    cov: &SMatrix<f64, D, D>,
) -> Result<SMatrix<f64, D, D>, BaError> {
    if cov.iter().any(|v| !v.is_finite()) {
        return Err(BaError::InvalidCovariance(format!(
            "{what} covariance is not finite"
        )));
    }
    let scale = cov.amax().max(f64::MIN_POSITIVE);
    if (cov - cov.transpose()).amax() > 1e-9 * scale {
        return Err(BaError::InvalidCovariance(format!(
            "{what} covariance is not symmetric"
        )));
    }
    let chol = nalgebra::Cholesky::new(*cov).ok_or_else(|| {
        BaError::InvalidCovariance(format!("{what} covariance is not positive definite"))
    })?;
    let l = chol.l();
    let w = l
        .solve_lower_triangular(&SMatrix::<f64, D, D>::identity())
        .ok_or_else(|| {
            BaError::InvalidCovariance(format!("{what} covariance is not positive definite"))
        })?;
    if w.iter().any(|v| !v.is_finite()) {
        return Err(BaError::InvalidCovariance(format!(
            "{what} covariance is numerically singular"
        )));
    }
    Ok(w)
}

/// A square matrix in the row-major layout of
/// [`crate::ResidualBlock::with_sqrt_information`].
pub fn row_major<const D: usize>(m: &SMatrix<f64, D, D>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

/// The GPS/INS exterior orientation of one image as an observation (ISO, boresight and
/// offset calibration, camera–INS time offset).
///
/// Data: the smoothed trajectory sampled at the exposure's camera time stamp `t`:
/// `pos_ins_in_map` `p` (m), `rot_map_from_body` `R_mb` (C_b^m), `vel_in_map` `v` (m/s) and
/// `rate_in_body` `ω` (ω_mb^b ≈ ω_nb^b, rad/s; the difference, transport rate and Earth
/// rotation seen from a local map, is negligible over a time offset).
///
/// Blocks, in order ([`InsPose::ROT_CAM_FROM_MAP`] …):
///
/// | # | block | size | unit |
/// |---|---|---|---|
/// | 0 | image `rot_cam_from_map` `R_cm`, quaternion `[w, x, y, z]` | 4 | – |
/// | 1 | image projection centre `X0` in map | 3 | m |
/// | 2 | boresight `rot_body_from_cam` `R_bc`, quaternion `[w, x, y, z]` | 4 | – |
/// | 3 | `offset_in_body` `o`: projection centre relative to the INS centre, body frame | 3 | m |
/// | 4 | time offset `dt`, `t_ins = t_camera + dt` | 1 | s |
/// | 5 | `shift_in_map` `s`: position shift of the GPS/INS (e.g. of its strip), map axes | 3 | m |
///
/// Block 5 is the per-strip GNSS/INS position shift when estimated (one free block per strip);
/// a known (zero) shift is a fixed block shared by the observations — one residual type for
/// both. With the trajectory moved to the exposure, `p(dt) = p + v·dt`, `R_mb(dt) = R_mb·Exp(ω·dt)`,
/// the residual (6) is
///
/// ```text
/// r_pos = X0 − (p(dt) + s + R_mb(dt)·o)                   (m, map axes)
/// r_att = Log(R_mb(dt)ᵀ · R_mc · R_bcᵀ),  R_mc = R_cmᵀ    (rad, rotation vector, body axes)
/// ```
///
/// `r_att` is zero exactly when `rot_map_from_cam = rot_map_from_body(dt) · rot_body_from_cam`.
/// It is the right (body-frame) perturbation that takes the INS attitude to the attitude the
/// image and boresight imply: `R_mc·R_cb = R_mb(dt)·Exp(r_att)`.
///
/// Weight it with [`InsPose::sqrt_information`] of the covariance in this order (position in
/// map axes, attitude error about body axes), e.g. from the smoother's NED covariance through
/// [`orient_ins::sampling::nav_covariance_in_map`] (the smoother's NED covariance in these frames; it neglects the attitude error's motion of `R_mb·offset_in_body`, sub-millimetre, and the turn of the attitude axes by `Exp(ω·dt)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InsPose {
    pub pos_ins_in_map: Vector3<f64>,
    pub rot_map_from_body: UnitQuaternion<f64>,
    pub vel_in_map: Vector3<f64>,
    pub rate_in_body: Vector3<f64>,
}

const INS_POSE_BLOCKS: [usize; 6] = [4, 3, 4, 3, 1, 3];

impl InsPose {
    pub const ROT_CAM_FROM_MAP: usize = 0;
    pub const CENTRE_IN_MAP: usize = 1;
    pub const ROT_BODY_FROM_CAM: usize = 2;
    pub const OFFSET_IN_BODY: usize = 3;
    pub const TIME_OFFSET: usize = 4;
    pub const SHIFT_IN_MAP: usize = 5;

    /// `W = L⁻¹` for the 6 × 6 covariance `Σ = L Lᵀ` of the residual, in residual order:
    /// position (m², map axes) then attitude error (rad², about the body axes, as a
    /// right perturbation `R_mb,true = R_mb·Exp(ε_b)`), with their cross-covariance. Then
    /// `WᵀW = Σ⁻¹`; pass it with [`row_major`] to
    /// [`crate::ResidualBlock::with_sqrt_information`].
    ///
    /// Fails when `Σ` is not finite, not symmetric or not positive definite.
    pub fn sqrt_information(cov6: &Matrix6<f64>) -> Result<Matrix6<f64>, BaError> {
        sqrt_information_of("INS pose", cov6)
    }

    /// The displacement `v·dt` (map, m) and attitude `R_mb(dt) = R_mb·Exp(ω·dt)` over the time
    /// offset `dt` (s, `t_ins = t_camera + dt`): [`orient_ins::sampling::motion_over_time_offset`].
    pub fn motion_over(&self, dt: f64) -> (Vector3<f64>, Matrix3<f64>) {
        orient_ins::sampling::motion_over_time_offset(
            &self.vel_in_map,
            &self.rot_map_from_body.to_rotation_matrix().into_inner(),
            &self.rate_in_body,
            dt,
        )
    }

    /// The INS pose at the exposure: `p(dt) = p + v·dt`, `R_mb(dt)` ([`Self::motion_over`]).
    pub fn at_time_offset(&self, dt: f64) -> orient_ins::BodyPose {
        let (displacement, rot_map_from_body) = self.motion_over(dt);
        orient_ins::BodyPose {
            pos_in_map: self.pos_ins_in_map + displacement,
            rot_map_from_body,
        }
    }
}

impl Residual for InsPose {
    fn num_residuals(&self) -> usize {
        6
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &INS_POSE_BLOCKS
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let cam = RotationBlock::new(parameters[Self::ROT_CAM_FROM_MAP], "rot_cam_from_map")?;
        let x0 = Vector3::from_column_slice(parameters[Self::CENTRE_IN_MAP]);
        let bore = RotationBlock::new(parameters[Self::ROT_BODY_FROM_CAM], "rot_body_from_cam")?;
        let offset = Vector3::from_column_slice(parameters[Self::OFFSET_IN_BODY]);
        let dt = parameters[Self::TIME_OFFSET][0];
        let shift = Vector3::from_column_slice(parameters[Self::SHIFT_IN_MAP]);

        let omega = self.rate_in_body;
        let (displacement, rot_mb_dt) = self.motion_over(dt);
        let rot_mb_dt_offset = rot_mb_dt * offset;
        // X0 − p first: both are large map coordinates, their difference is small and exact
        // enough, the dt terms are added to it.
        let r_pos = (x0 - self.pos_ins_in_map) - (shift + displacement + rot_mb_dt_offset);
        // E = R_mb(dt)ᵀ · R_mc · R_cb (body ← body).
        let rot_bm_dt = rot_mb_dt.transpose();
        let rot_mc = cam.rot.transpose();
        let rot_cb = bore.rot.transpose();
        let e = rot_bm_dt * rot_mc * rot_cb;
        let r_att = log_so3(&e);
        residuals[..3].copy_from_slice(r_pos.as_slice());
        residuals[3..6].copy_from_slice(r_att.as_slice());
        check_finite("INS pose residual", residuals)?;

        let Some(jac) = jacobians else {
            return Ok(());
        };
        let jr_inv = right_jacobian_inv_so3(&r_att);
        let et = e.transpose();
        // ∂r_att/∂q_j = J_r⁻¹(r_att) · vee(Eᵀ ∂E/∂q_j); ∂r_pos/∂q = 0.
        if let Some(j) = jac[Self::ROT_CAM_FROM_MAP].as_deref_mut() {
            j.fill(0.0);
            let d = cam.derivatives();
            let mut m = SMatrix::<f64, 3, 4>::zeros();
            for (k, dk) in d.iter().enumerate() {
                let de = rot_bm_dt * dk.transpose() * rot_cb;
                m.set_column(k, &(jr_inv * vee_of_skew_part(&(et * de))));
            }
            write_block(j, 3, &m);
        }
        if let Some(j) = jac[Self::CENTRE_IN_MAP].as_deref_mut() {
            j.fill(0.0);
            write_block(j, 0, &Matrix3::identity());
        }
        if let Some(j) = jac[Self::ROT_BODY_FROM_CAM].as_deref_mut() {
            j.fill(0.0);
            let d = bore.derivatives();
            let mut m = SMatrix::<f64, 3, 4>::zeros();
            for (k, dk) in d.iter().enumerate() {
                let de = rot_bm_dt * rot_mc * dk.transpose();
                m.set_column(k, &(jr_inv * vee_of_skew_part(&(et * de))));
            }
            write_block(j, 3, &m);
        }
        if let Some(j) = jac[Self::OFFSET_IN_BODY].as_deref_mut() {
            j.fill(0.0);
            write_block(j, 0, &(-rot_mb_dt));
        }
        if let Some(j) = jac[Self::TIME_OFFSET].as_deref_mut() {
            // ∂R_mb(dt)/∂dt = R_mb(dt)[ω]×, ∂E/∂dt = −[ω]× E, so vee(Eᵀ ∂E/∂dt) = −Eᵀω.
            let dpos = -self.vel_in_map - rot_mb_dt * omega.cross(&offset);
            let datt = -(jr_inv * (et * omega));
            j[..3].copy_from_slice(dpos.as_slice());
            j[3..6].copy_from_slice(datt.as_slice());
        }
        if let Some(j) = jac[Self::SHIFT_IN_MAP].as_deref_mut() {
            j.fill(0.0);
            write_block(j, 0, &(-Matrix3::identity()));
        }
        check_jacobians_finite("INS pose Jacobian", &jac)
    }
}

/// GNSS-supported aerial triangulation: the antenna phase-centre position at the exposure,
/// observed (seed §6).
///
/// Data: `antenna_in_map` (m), the GNSS antenna trajectory sampled at the exposure's camera
/// time stamp `t`; `antenna_vel_in_map` (m/s) at `t`; `strip_time` = `t − t0` of the image's
/// strip (s), the argument of the strip drift.
///
/// Blocks, in order ([`GnssAntenna::ROT_CAM_FROM_MAP`] …):
///
/// | # | block | size | unit |
/// |---|---|---|---|
/// | 0 | image `rot_cam_from_map` `R_cm`, quaternion `[w, x, y, z]` | 4 | – |
/// | 1 | image projection centre `X0` in map | 3 | m |
/// | 2 | `lever_arm_in_cam` `l`: antenna phase centre relative to the projection centre, cam frame | 3 | m |
/// | 3 | strip `shift_in_map` `a` | 3 | m |
/// | 4 | strip `drift_in_map` `b` | 3 | m/s |
/// | 5 | time offset `dt`, `t_gnss = t_camera + dt` | 1 | s |
///
/// Residual (3, m, map axes):
///
/// ```text
/// r = X0 + R_mc·l − (antenna + vel·dt) − (a + b·strip_time),   R_mc = R_cmᵀ
/// ```
///
/// So `a + b·strip_time` is the correction *added* to the GNSS positions (GNSS error =
/// −(a + b·strip_time)). The lever arm is in the camera frame (GNSS-only AT with a camera
/// rigidly carrying the antenna). With an INS the lever arm is usually measured in the body
/// frame, `X_ant = X0 + R_mc·R_bcᵀ·(lever_arm_in_body − offset_in_body)`, which needs the
/// boresight as a block; there the smoother already reduces GNSS to the INS centre, and
/// [`InsPose`] is the observation to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnssAntenna {
    pub antenna_in_map: Vector3<f64>,
    pub antenna_vel_in_map: Vector3<f64>,
    pub strip_time: f64,
}

const GNSS_ANTENNA_BLOCKS: [usize; 6] = [4, 3, 3, 3, 3, 1];

impl GnssAntenna {
    pub const ROT_CAM_FROM_MAP: usize = 0;
    pub const CENTRE_IN_MAP: usize = 1;
    pub const LEVER_ARM_IN_CAM: usize = 2;
    pub const SHIFT_IN_MAP: usize = 3;
    pub const DRIFT_IN_MAP: usize = 4;
    pub const TIME_OFFSET: usize = 5;

    /// `W = L⁻¹` for the 3 × 3 covariance `Σ = L Lᵀ` of the antenna position (m², map axes);
    /// see [`InsPose::sqrt_information`].
    pub fn sqrt_information(cov3: &Matrix3<f64>) -> Result<Matrix3<f64>, BaError> {
        sqrt_information_of("GNSS antenna", cov3)
    }
}

impl Residual for GnssAntenna {
    fn num_residuals(&self) -> usize {
        3
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &GNSS_ANTENNA_BLOCKS
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let cam = RotationBlock::new(parameters[Self::ROT_CAM_FROM_MAP], "rot_cam_from_map")?;
        let x0 = Vector3::from_column_slice(parameters[Self::CENTRE_IN_MAP]);
        let lever = Vector3::from_column_slice(parameters[Self::LEVER_ARM_IN_CAM]);
        let shift = Vector3::from_column_slice(parameters[Self::SHIFT_IN_MAP]);
        let drift = Vector3::from_column_slice(parameters[Self::DRIFT_IN_MAP]);
        let dt = parameters[Self::TIME_OFFSET][0];
        let rot_mc = cam.rot.transpose();
        // X0 − antenna first (large map coordinates, small difference).
        let r = (x0 - self.antenna_in_map) + rot_mc * lever
            - self.antenna_vel_in_map * dt
            - (shift + drift * self.strip_time);
        residuals[..3].copy_from_slice(r.as_slice());
        check_finite("GNSS antenna residual", residuals)?;

        let Some(jac) = jacobians else {
            return Ok(());
        };
        if let Some(j) = jac[Self::ROT_CAM_FROM_MAP].as_deref_mut() {
            let d = cam.derivatives();
            let mut m = SMatrix::<f64, 3, 4>::zeros();
            for (k, dk) in d.iter().enumerate() {
                m.set_column(k, &(dk.transpose() * lever));
            }
            write_block(j, 0, &m);
        }
        if let Some(j) = jac[Self::CENTRE_IN_MAP].as_deref_mut() {
            write_block(j, 0, &Matrix3::identity());
        }
        if let Some(j) = jac[Self::LEVER_ARM_IN_CAM].as_deref_mut() {
            write_block(j, 0, &rot_mc);
        }
        if let Some(j) = jac[Self::SHIFT_IN_MAP].as_deref_mut() {
            write_block(j, 0, &(-Matrix3::identity()));
        }
        if let Some(j) = jac[Self::DRIFT_IN_MAP].as_deref_mut() {
            write_block(j, 0, &(-Matrix3::identity() * self.strip_time));
        }
        if let Some(j) = jac[Self::TIME_OFFSET].as_deref_mut() {
            j.copy_from_slice((-self.antenna_vel_in_map).as_slice());
        }
        check_jacobians_finite("GNSS antenna Jacobian", &jac)
    }
}

/// A prior on a rotation block (quaternion `[w, x, y, z]`, e.g. the boresight
/// `rot_body_from_cam`): `r = Log(R₀ᵀ·R)` (rad, the right perturbation `R = R₀·Exp(r)`, i.e.
/// about the axes of the rotated frame, as the tangent of [`crate::So3Quaternion`]). Weight
/// it with `diag(1/σ)` per axis. Block: the quaternion (4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationPrior {
    pub mean: UnitQuaternion<f64>,
}

const ROTATION_PRIOR_BLOCKS: [usize; 1] = [4];

impl Residual for RotationPrior {
    fn num_residuals(&self) -> usize {
        3
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &ROTATION_PRIOR_BLOCKS
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let q = RotationBlock::new(parameters[0], "rotation prior")?;
        let rot0t = self.mean.to_rotation_matrix().into_inner().transpose();
        let e = rot0t * q.rot;
        let r = log_so3(&e);
        residuals.copy_from_slice(r.as_slice());
        check_finite("rotation prior residual", residuals)?;
        let Some(jac) = jacobians else {
            return Ok(());
        };
        if let Some(j) = jac[0].as_deref_mut() {
            let jr_inv = right_jacobian_inv_so3(&r);
            let et = e.transpose();
            let mut m = SMatrix::<f64, 3, 4>::zeros();
            for (k, dk) in q.derivatives().iter().enumerate() {
                m.set_column(k, &(jr_inv * vee_of_skew_part(&(et * rot0t * dk))));
            }
            write_block(j, 0, &m);
        }
        check_jacobians_finite("rotation prior Jacobian", &jac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check_jacobians;
    use orient_ins::{exp_so3, rot_ned_from_enu};

    fn quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
        [q.w, q.i, q.j, q.k]
    }

    fn rot(phi: [f64; 3]) -> UnitQuaternion<f64> {
        UnitQuaternion::from_scaled_axis(Vector3::from(phi))
    }

    /// A trajectory sample, boresight, offset and time offset, and the image pose they imply
    /// by seed eq. 6 under constant velocity and body rate.
    struct Truth {
        ins: InsPose,
        rot_body_from_cam: UnitQuaternion<f64>,
        offset_in_body: Vector3<f64>,
        dt: f64,
        rot_cam_from_map: UnitQuaternion<f64>,
        centre_in_map: Vector3<f64>,
    }

    fn truth() -> Truth {
        // A "true" motion: p(τ) = p0 + v τ, R_mb(τ) = R_mb0 Exp(ω τ) on the INS time axis.
        let p0 = Vector3::new(512_345.25, 180.5, 1_210.75);
        let vel = Vector3::new(61.5, -12.25, 0.8);
        let rot_mb0 = rot([0.05, -0.08, 2.3]);
        let omega = Vector3::new(0.02, -0.015, 0.03);
        let rot_body_from_cam = rot([0.01, -0.02, 1.57]);
        let offset_in_body = Vector3::new(0.35, -0.12, -0.8);
        let dt = 0.0137;
        let t_cam = 4.25; // camera time stamp (relative), sampled there by the smoother
        let t_ins = t_cam + dt; // the exposure on the INS clock
        let sample = InsPose {
            pos_ins_in_map: p0 + vel * t_cam,
            rot_map_from_body: rot_mb0 * UnitQuaternion::from_scaled_axis(omega * t_cam),
            vel_in_map: vel,
            rate_in_body: omega,
        };
        let pos_at_exposure = p0 + vel * t_ins;
        let rot_mb_at_exposure = rot_mb0 * UnitQuaternion::from_scaled_axis(omega * t_ins);
        // Seed eq. 6: point = pos + R_mb (s R_bc p_cam + offset), split as pos + the part
        // relative to the INS centre (no cancellation of large map coordinates). p_cam = 0
        // gives X0; the map directions of camera rays give R_mc = R_mb R_bc.
        let from_ins = |s: f64, p_cam: Vector3<f64>| {
            rot_mb_at_exposure * (s * (rot_body_from_cam * p_cam) + offset_in_body)
        };
        let georef = |s: f64, p_cam: Vector3<f64>| pos_at_exposure + from_ins(s, p_cam);
        let centre_in_map = georef(0.0, Vector3::zeros());
        let mut rot_map_from_cam = Matrix3::zeros();
        for k in 0..3 {
            rot_map_from_cam.set_column(
                k,
                &(from_ins(1.0, Vector3::ith(k, 1.0)) - from_ins(0.0, Vector3::zeros())),
            );
        }
        let rot_cam_from_map = UnitQuaternion::from_matrix(&rot_map_from_cam.transpose());
        // The collinearity form of the same point: X0 + s R_mc p_cam.
        let p_cam = Vector3::new(0.01, -0.02, -0.05);
        let s = 6000.0;
        let expected = centre_in_map + s * (rot_cam_from_map.inverse() * p_cam);
        assert!((georef(s, p_cam) - expected).norm() < 1e-9);
        Truth {
            ins: sample,
            rot_body_from_cam,
            offset_in_body,
            dt,
            rot_cam_from_map,
            centre_in_map,
        }
    }

    fn ins_params(t: &Truth) -> [Vec<f64>; 6] {
        [
            quat(&t.rot_cam_from_map).to_vec(),
            t.centre_in_map.as_slice().to_vec(),
            quat(&t.rot_body_from_cam).to_vec(),
            t.offset_in_body.as_slice().to_vec(),
            vec![t.dt],
            vec![0.0; 3],
        ]
    }

    fn slices<const N: usize>(p: &[Vec<f64>; N]) -> Vec<&[f64]> {
        p.iter().map(|v| v.as_slice()).collect()
    }

    #[test]
    fn gnss_ins_pose_is_zero_at_a_consistent_configuration() {
        let t = truth();
        let p = ins_params(&t);
        let mut r = [1.0; 6];
        t.ins.evaluate(&slices(&p), &mut r, None).unwrap();
        // Position: map coordinates of ~5e5 m, so relative rounding ~1e-10 m.
        assert!(r[..3].iter().all(|v| v.abs() < 1e-9), "{r:?}");
        assert!(r[3..].iter().all(|v| v.abs() < 1e-14), "{r:?}");
        // The sign of dt matters: the opposite convention leaves a residual of v·2dt.
        let mut wrong = p.clone();
        wrong[4][0] = -t.dt;
        t.ins.evaluate(&slices(&wrong), &mut r, None).unwrap();
        assert!(r[0].abs() > 1.0, "{r:?}");
    }

    #[test]
    fn gnss_ins_pose_jacobians_match_central_differences() {
        let base = truth();
        // Consistent, and perturbed away from consistency (non-zero residuals).
        let mut perturbed = ins_params(&base);
        perturbed[0] = quat(&(base.rot_cam_from_map * rot([0.02, -0.01, 0.03]))).to_vec();
        perturbed[1][0] += 0.3;
        perturbed[1][2] -= 0.2;
        perturbed[2] = quat(&rot([0.4, -0.3, 2.5])).to_vec();
        perturbed[3] = vec![1.2, 0.4, -0.3];
        perturbed[4] = vec![-0.021];
        perturbed[5] = vec![0.04, -0.07, 0.11];
        for p in [ins_params(&base), perturbed] {
            for omega in [base.ins.rate_in_body, Vector3::new(0.4, -0.7, 0.25)] {
                let res = InsPose {
                    rate_in_body: omega,
                    ..base.ins
                };
                let check = check_jacobians(&res, &slices(&p), 1e-7).unwrap();
                assert!(check.max_relative_error < 1e-6, "{check:?}");
            }
        }
    }

    #[test]
    fn gnss_ins_pose_fixed_blocks_give_the_same_residual_and_free_jacobians() {
        let t = truth();
        let p = ins_params(&t);
        let params = slices(&p);
        let mut all: Vec<Vec<f64>> = INS_POSE_BLOCKS.iter().map(|&n| vec![0.0; 6 * n]).collect();
        let mut r_all = [0.0; 6];
        {
            let mut slots: Vec<Option<&mut [f64]>> =
                all.iter_mut().map(|j| Some(j.as_mut_slice())).collect();
            t.ins
                .evaluate(&params, &mut r_all, Some(&mut slots))
                .unwrap();
        }
        // Boresight and time offset free, the rest fixed.
        let mut bore = vec![0.0; 24];
        let mut dt = vec![0.0; 6];
        let mut r = [0.0; 6];
        {
            let mut slots: Vec<Option<&mut [f64]>> =
                vec![None, None, Some(&mut bore), None, Some(&mut dt), None];
            t.ins.evaluate(&params, &mut r, Some(&mut slots)).unwrap();
        }
        assert_eq!(r, r_all);
        assert_eq!(bore, all[2]);
        assert_eq!(dt, all[4]);
    }

    #[test]
    fn gnss_ins_strip_shift_enters_the_position_residual_with_minus_identity() {
        let t = truth();
        let p = ins_params(&t);
        let mut shifted = p.clone();
        let s = Vector3::new(0.03, -0.02, 0.05);
        shifted[5] = s.as_slice().to_vec();
        let (mut r0, mut r1) = ([0.0; 6], [0.0; 6]);
        t.ins.evaluate(&slices(&p), &mut r0, None).unwrap();
        t.ins.evaluate(&slices(&shifted), &mut r1, None).unwrap();
        for a in 0..3 {
            assert!((r1[a] - r0[a] + s[a]).abs() < 1e-9, "{r0:?} {r1:?}");
            assert_eq!(r1[a + 3], r0[a + 3]);
        }
        // The same as moving the observed INS position by the shift.
        let mut ins = t.ins;
        ins.pos_ins_in_map += s;
        let mut r2 = [0.0; 6];
        ins.evaluate(&slices(&p), &mut r2, None).unwrap();
        assert!((0..6).all(|i| (r1[i] - r2[i]).abs() < 1e-9));
        let mut jac = vec![0.0; 18];
        {
            let mut slots: Vec<Option<&mut [f64]>> =
                vec![None, None, None, None, None, Some(&mut jac)];
            t.ins
                .evaluate(&slices(&shifted), &mut r2, Some(&mut slots))
                .unwrap();
        }
        let expected: Vec<f64> = (0..18)
            .map(|k| if k < 9 && k % 4 == 0 { -1.0 } else { 0.0 })
            .collect();
        assert_eq!(jac, expected);
    }

    #[test]
    fn rotation_prior_is_the_right_perturbation_with_consistent_jacobians() {
        let mean = rot([0.01, -0.02, 1.57]);
        let delta = Vector3::new(2e-3, -5e-4, 1e-3);
        let prior = RotationPrior { mean };
        let q = mean * UnitQuaternion::from_scaled_axis(delta);
        let mut r = [0.0; 3];
        prior.evaluate(&[&quat(&q)], &mut r, None).unwrap();
        assert!((Vector3::from(r) - delta).norm() < 1e-12, "{r:?}");
        prior.evaluate(&[&quat(&mean)], &mut r, None).unwrap();
        assert!(r.iter().all(|v| v.abs() < 1e-14));
        for p in [quat(&mean), quat(&q), quat(&rot([0.4, -0.3, 2.5]))] {
            let check = check_jacobians(&prior, &[&p], 1e-7).unwrap();
            assert!(check.max_relative_error < 1e-6, "{check:?}");
        }
    }

    #[test]
    fn gnss_ins_degenerate_quaternions_are_evaluation_errors() {
        let t = truth();
        let mut r = [0.0; 6];
        for bad in [[0.0; 4], [f64::NAN, 0.0, 0.0, 1.0], [1e-9, 0.0, 0.0, 0.0]] {
            for block in [0, 2] {
                let mut p = ins_params(&t);
                p[block] = bad.to_vec();
                let err = t.ins.evaluate(&slices(&p), &mut r, None).unwrap_err();
                assert!(err.to_string().contains("quaternion"), "{err}");
            }
            let g = GnssAntenna {
                antenna_in_map: Vector3::zeros(),
                antenna_vel_in_map: Vector3::zeros(),
                strip_time: 0.0,
            };
            let z = [0.0; 3];
            let mut r3 = [0.0; 3];
            assert!(g
                .evaluate(&[&bad, &z, &z, &z, &z, &[0.0]], &mut r3, None)
                .is_err());
        }
        // A non-finite observation is an error, not NaN.
        let mut ins = t.ins;
        ins.vel_in_map.x = f64::INFINITY;
        assert!(ins
            .evaluate(&slices(&ins_params(&t)), &mut r, None)
            .is_err());
        // A scaled quaternion is the same rotation.
        let mut p = ins_params(&t);
        let (mut r1, mut r2) = ([0.0; 6], [0.0; 6]);
        t.ins.evaluate(&slices(&p), &mut r1, None).unwrap();
        p[0].iter_mut().for_each(|v| *v *= -1.7);
        t.ins.evaluate(&slices(&p), &mut r2, None).unwrap();
        assert!(
            (0..6).all(|i| (r1[i] - r2[i]).abs() < 1e-9),
            "{r1:?} {r2:?}"
        );
    }

    #[test]
    fn gnss_ins_attitude_residual_is_the_body_frame_error() {
        // Camera attitude turned by a small body-frame rotation δ relative to the INS one:
        // R_mc R_cb = R_mb(dt) Exp(δ) ⇒ r_att = δ.
        let t = truth();
        let delta = Vector3::new(2e-3, -1e-3, 4e-3);
        let rot_mb_dt =
            t.ins.rot_map_from_body * UnitQuaternion::from_scaled_axis(t.ins.rate_in_body * t.dt);
        let rot_mc = rot_mb_dt * UnitQuaternion::from_scaled_axis(delta) * t.rot_body_from_cam;
        let mut p = ins_params(&t);
        p[0] = quat(&rot_mc.inverse()).to_vec();
        let mut r = [0.0; 6];
        t.ins.evaluate(&slices(&p), &mut r, None).unwrap();
        assert!(
            (Vector3::new(r[3], r[4], r[5]) - delta).norm() < 1e-14,
            "{r:?}"
        );
    }

    #[test]
    fn gnss_ins_sqrt_information_whitens_the_covariance() {
        let a = Matrix6::from_fn(|i, j| {
            ((i * 7 + j * 3) % 5) as f64 * 0.1 + if i == j { 1.0 } else { 0.0 }
        });
        let scale =
            Matrix6::from_diagonal(&nalgebra::Vector6::new(0.05, 0.05, 0.08, 2e-5, 2e-5, 5e-5));
        let cov = scale * (a * a.transpose()) * scale;
        let w = InsPose::sqrt_information(&cov).unwrap();
        let white = w * cov * w.transpose();
        assert!((white - Matrix6::identity()).amax() < 1e-9, "{white}");
        let info = w.transpose() * w;
        assert!((info * cov - Matrix6::identity()).amax() < 1e-8);
        // Row-major layout for the engine.
        let rm = row_major(&w);
        assert_eq!(rm[1], w[(0, 1)]);
        assert_eq!(rm[6], w[(1, 0)]);
        let mut singular = cov;
        singular.fixed_view_mut::<1, 6>(5, 0).fill(0.0);
        singular.fixed_view_mut::<6, 1>(0, 5).fill(0.0);
        assert!(InsPose::sqrt_information(&singular).is_err());
        let mut asym = cov;
        asym[(0, 1)] += 1e-3;
        assert!(InsPose::sqrt_information(&asym).is_err());
        let mut nan = cov;
        nan[(2, 2)] = f64::NAN;
        assert!(InsPose::sqrt_information(&nan).is_err());
        let g =
            GnssAntenna::sqrt_information(&Matrix3::from_diagonal(&Vector3::new(4e-4, 4e-4, 9e-4)))
                .unwrap();
        assert!((g - Matrix3::from_diagonal(&Vector3::new(50.0, 50.0, 1.0 / 0.03))).amax() < 1e-9);
    }

    #[test]
    fn gnss_ins_covariance_rotation_matches_the_linearised_residual() {
        // INS errors (δp_n, ε_n) in NED: p' = p + R_mn δp_n, R_mb' = R_mn Exp(ε_n) R_nb. With a
        // zero offset and dt the residual changes by −T (δp_n, ε_n), T = diag(R_mn, R_bn), so
        // its covariance is T Σ_ned Tᵀ.
        let t = truth();
        let rot_map_from_nav = rot_ned_from_enu().transpose();
        let rot_mb = t.ins.rot_map_from_body.to_rotation_matrix().into_inner();
        let rot_nb = rot_map_from_nav.transpose() * rot_mb;
        let x0 = t.ins.pos_ins_in_map;
        let rot_mc = UnitQuaternion::from_matrix(
            &(rot_mb * t.rot_body_from_cam.to_rotation_matrix().into_inner()),
        );
        let params: [Vec<f64>; 6] = [
            quat(&rot_mc.inverse()).to_vec(),
            x0.as_slice().to_vec(),
            quat(&t.rot_body_from_cam).to_vec(),
            vec![0.0; 3],
            vec![0.0],
            vec![0.0; 3],
        ];
        let h = 1e-6;
        let mut jac = Matrix6::zeros();
        for k in 0..6 {
            let mut e = nalgebra::Vector6::zeros();
            e[k] = h;
            let dp = Vector3::new(e[0], e[1], e[2]);
            let eps = Vector3::new(e[3], e[4], e[5]);
            let ins = InsPose {
                pos_ins_in_map: x0 + rot_map_from_nav * dp,
                rot_map_from_body: UnitQuaternion::from_matrix(
                    &(rot_map_from_nav * exp_so3(&eps) * rot_nb),
                ),
                ..t.ins
            };
            let mut r = [0.0; 6];
            ins.evaluate(&slices(&params), &mut r, None).unwrap();
            for i in 0..6 {
                jac[(i, k)] = -r[i] / h;
            }
        }
        let a = Matrix6::from_fn(|i, j| {
            ((i * 5 + j * 2) % 7) as f64 * 0.1 + if i == j { 1.0 } else { 0.0 }
        });
        let cov_ned = a * a.transpose();
        let expected = jac * cov_ned * jac.transpose();
        let got = orient_ins::sampling::nav_covariance_in_map(&cov_ned, &rot_map_from_nav, &rot_mb);
        assert!(
            (got - expected).amax() < 1e-4 * expected.amax(),
            "{got}\n{expected}"
        );
        assert!((got - got.transpose()).amax() < 1e-12);
    }

    fn antenna_case() -> (GnssAntenna, [Vec<f64>; 6]) {
        let t = truth();
        let lever = Vector3::new(0.12, 0.95, -0.33);
        let shift = Vector3::new(0.08, -0.05, 0.12);
        let drift = Vector3::new(1e-4, -2e-4, 5e-5);
        let strip_time = 37.5;
        let vel = Vector3::new(61.5, -12.25, 0.8);
        // The true antenna at the exposure, the GNSS positions corrected by shift + drift.
        let antenna_true = t.centre_in_map + t.rot_cam_from_map.inverse() * lever;
        let antenna_at_stamp = antenna_true - vel * t.dt - (shift + drift * strip_time);
        let obs = GnssAntenna {
            antenna_in_map: antenna_at_stamp,
            antenna_vel_in_map: vel,
            strip_time,
        };
        let p = [
            quat(&t.rot_cam_from_map).to_vec(),
            t.centre_in_map.as_slice().to_vec(),
            lever.as_slice().to_vec(),
            shift.as_slice().to_vec(),
            drift.as_slice().to_vec(),
            vec![t.dt],
        ];
        (obs, p)
    }

    #[test]
    fn gnss_antenna_is_zero_at_a_consistent_configuration() {
        let (obs, p) = antenna_case();
        let mut r = [1.0; 3];
        obs.evaluate(&slices(&p), &mut r, None).unwrap();
        assert!(r.iter().all(|v| v.abs() < 1e-9), "{r:?}");
    }

    #[test]
    fn gnss_antenna_jacobians_match_central_differences() {
        let (obs, base) = antenna_case();
        let mut perturbed = base.clone();
        perturbed[0] = quat(&rot([-0.9, 0.4, 2.2])).to_vec();
        perturbed[1][1] += 0.5;
        perturbed[2] = vec![-0.4, 1.3, 0.7];
        perturbed[3] = vec![0.3, 0.1, -0.2];
        perturbed[4] = vec![0.01, -0.02, 0.005];
        perturbed[5] = vec![0.03];
        for p in [base, perturbed] {
            let check = check_jacobians(&obs, &slices(&p), 1e-7).unwrap();
            assert!(check.max_relative_error < 1e-6, "{check:?}");
        }
    }
}
