//! The BAL ("Bundle Adjustment in the Large", Agarwal et al. 2010) problem and its
//! Snavely camera model, exactly as Ceres's `SnavelyReprojectionError`.
//!
//! Camera block (9 values): angle-axis rotation `φ` (3, `rot_cam_from_world = Exp(φ)`),
//! translation `t` (3), focal length `f`, radial distortion `k1`, `k2`.
//! Point block (3 values): `X` in the world frame.
//!
//! ```text
//! P = Exp(φ) X + t          (camera frame; the camera looks along −z)
//! p = −P / P.z
//! d = 1 + k1 |p|² + k2 |p|⁴
//! predicted = f d p,        residual = predicted − observed   (2 values, pixels)
//! ```
//!
//! **Points behind the camera.** Where `−P.z < ε` (ε = `f64::EPSILON`) the projection is not
//! defined; as in COLMAP's cost function, the residual and its Jacobians are then zero. The
//! rule is re-decided at every evaluation, and the Ceres peer harness (`benches/peers/`)
//! applies the same one.

/// One observation: camera and point index and the measured image coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalObservation {
    pub camera: usize,
    pub point: usize,
    pub x: f64,
    pub y: f64,
}

/// A whole BAL problem as read from a file (see `orient_io::bal`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BalProblem {
    /// `[φx, φy, φz, tx, ty, tz, f, k1, k2]` per camera.
    pub cameras: Vec<[f64; 9]>,
    /// `[X, Y, Z]` per point.
    pub points: Vec<[f64; 3]>,
    pub observations: Vec<BalObservation>,
}

use std::sync::Arc;

use nalgebra::{Matrix2, Matrix2x3, Vector3};
use orient_ins::{exp_and_left_jacobian_so3, exp_so3, skew};

use crate::error::{BaError, EvalError};
use crate::manifold::Euclidean;
use crate::problem::{BlockId, BlockState, Problem};
use crate::residual::{JacobianSlots, Residual};

/// The Snavely reprojection error of one BAL observation (module doc).
///
/// Blocks: camera (9, Euclidean angle-axis as in Ceres's BAL example), point (3).
/// Jacobians (ambient):
/// `∂P/∂φ = −[Exp(φ)X]× J_l(φ)`, `∂P/∂t = I`, `∂P/∂X = Exp(φ)`;
/// `∂p/∂P = [−1/P_z, 0, P_x/P_z²; 0, −1/P_z, P_y/P_z²]`;
/// `∂pred/∂p = f (d I + 2 (k1 + 2 k2 |p|²) p pᵀ)`, `∂pred/∂(f, k1, k2) = (d p, f|p|² p, f|p|⁴ p)`.
#[derive(Debug, Clone, Copy)]
pub struct SnavelyReprojection {
    pub observed: [f64; 2],
}

const SNAVELY_BLOCKS: [usize; 2] = [9, 3];

impl Residual for SnavelyReprojection {
    fn num_residuals(&self) -> usize {
        2
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &SNAVELY_BLOCKS
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let (cam, x) = (parameters[0], parameters[1]);
        let phi = Vector3::new(cam[0], cam[1], cam[2]);
        let (rot, left_jacobian) = exp_and_left_jacobian_so3(&phi);
        let point = Vector3::new(x[0], x[1], x[2]);
        let rotated = rot * point;
        let p_cam = rotated + Vector3::new(cam[3], cam[4], cam[5]);
        let (f, k1, k2) = (cam[6], cam[7], cam[8]);

        if -p_cam.z < f64::EPSILON {
            // Behind (or on) the camera plane: zero residual, zero Jacobian (COLMAP's rule).
            residuals.fill(0.0);
            if let Some(jac) = jacobians {
                for j in jac.iter_mut().flatten() {
                    j.fill(0.0);
                }
            }
            return Ok(());
        }
        let inv_z = 1.0 / p_cam.z;
        let (px, py) = (-p_cam.x * inv_z, -p_cam.y * inv_z);
        let r2 = px * px + py * py;
        let d = 1.0 + r2 * (k1 + k2 * r2);
        residuals[0] = f * d * px - self.observed[0];
        residuals[1] = f * d * py - self.observed[1];

        let Some(jac) = jacobians else {
            return Ok(());
        };
        // ∂pred/∂P = ∂pred/∂p · ∂p/∂P  (2×3).
        let dd = 2.0 * (k1 + 2.0 * k2 * r2);
        let dpred_dp = Matrix2::new(
            f * (d + dd * px * px),
            f * dd * px * py,
            f * dd * px * py,
            f * (d + dd * py * py),
        );
        let dp_dp = Matrix2x3::new(-inv_z, 0.0, -px * inv_z, 0.0, -inv_z, -py * inv_z);
        let dpred_dpcam = dpred_dp * dp_dp;
        if let Some(jc) = jac[0].as_deref_mut() {
            let d_phi = dpred_dpcam * (-skew(&rotated) * left_jacobian);
            for i in 0..2 {
                let row = &mut jc[i * 9..(i + 1) * 9];
                for c in 0..3 {
                    row[c] = d_phi[(i, c)];
                    row[3 + c] = dpred_dpcam[(i, c)];
                }
                let pi = if i == 0 { px } else { py };
                row[6] = d * pi;
                row[7] = f * r2 * pi;
                row[8] = f * r2 * r2 * pi;
            }
        }
        if let Some(jp) = jac[1].as_deref_mut() {
            let d_x: Matrix2x3<f64> = dpred_dpcam * rot;
            for i in 0..2 {
                for c in 0..3 {
                    jp[i * 3 + c] = d_x[(i, c)];
                }
            }
        }
        Ok(())
    }
}

/// `P = Exp(φ) X + t`: the point in the camera frame.
fn camera_point(cam: &[f64], x: &[f64]) -> Vector3<f64> {
    exp_so3(&Vector3::new(cam[0], cam[1], cam[2])) * Vector3::new(x[0], x[1], x[2])
        + Vector3::new(cam[3], cam[4], cam[5])
}

/// The predicted image point `f d p` of world point `x` (3) seen by camera `cam` (9), or `None`
/// when the point is not in front of the camera (the model's rule, see the module doc).
pub fn snavely_project(cam: &[f64], x: &[f64]) -> Option<[f64; 2]> {
    if -camera_point(cam, x).z < f64::EPSILON {
        return None;
    }
    let mut predicted = [0.0; 2];
    SnavelyReprojection { observed: [0.0; 2] }
        .evaluate(&[cam, x], &mut predicted, None)
        .ok()?;
    Some(predicted)
}

/// The blocks of a BAL problem inside a [`Problem`].
pub struct BalBlocks {
    pub cameras: Vec<BlockId>,
    pub points: Vec<BlockId>,
}

impl BalProblem {
    /// Number of observations whose point is behind its camera (zeroed by the model);
    /// observations with an index out of range are not counted.
    pub fn num_behind_camera(&self) -> usize {
        self.observations
            .iter()
            .filter(|o| {
                let (Some(c), Some(x)) = (self.cameras.get(o.camera), self.points.get(o.point))
                else {
                    return false;
                };
                -camera_point(c, x).z < f64::EPSILON
            })
            .count()
    }

    /// Builds the least-squares problem: cameras free (reduced system), points eliminated,
    /// one unweighted [`SnavelyReprojection`] per observation.
    pub fn build_problem(&self) -> Result<(Problem, BalBlocks), BaError> {
        let mut problem = Problem::new();
        let euclid9: Arc<Euclidean> = Arc::new(Euclidean(9));
        let euclid3: Arc<Euclidean> = Arc::new(Euclidean(3));
        let cameras = self
            .cameras
            .iter()
            .map(|c| problem.add_parameter_block_on(c, euclid9.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        let points = self
            .points
            .iter()
            .map(|p| {
                let id = problem.add_parameter_block_on(p, euclid3.clone())?;
                problem.set_block_state(id, BlockState::Eliminated);
                Ok(id)
            })
            .collect::<Result<Vec<_>, BaError>>()?;
        for (i, o) in self.observations.iter().enumerate() {
            let (Some(&c), Some(&p)) = (cameras.get(o.camera), points.get(o.point)) else {
                return Err(BaError::ResidualBlock {
                    residual: i,
                    message: format!(
                        "observation {i} refers to camera {} / point {} that do not exist",
                        o.camera, o.point
                    ),
                });
            };
            problem.add_residual(
                SnavelyReprojection {
                    observed: [o.x, o.y],
                },
                &[c, p],
            )?;
        }
        Ok((problem, BalBlocks { cameras, points }))
    }

    /// Copies the estimates of a solved problem back into the cameras and points.
    pub fn update_from(&mut self, problem: &Problem, blocks: &BalBlocks) {
        for (c, &id) in self.cameras.iter_mut().zip(&blocks.cameras) {
            c.copy_from_slice(problem.parameters(id));
        }
        for (p, &id) in self.points.iter_mut().zip(&blocks.points) {
            p.copy_from_slice(problem.parameters(id));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check_jacobians;

    #[test]
    fn snavely_jacobians_match_central_differences() {
        let cams = [
            [0.1, -0.2, 0.3, 0.5, -0.4, -8.0, 500.0, -0.1, 0.02],
            [1.2, 0.4, -2.0, -0.2, 0.3, -5.0, 800.0, 0.3, -0.05],
            [0.0, 0.0, 0.0, 0.0, 0.0, -3.0, 400.0, 0.0, 0.0],
        ];
        let points = [[0.3, 0.2, 1.0], [-0.5, 0.8, -0.4], [0.0, 0.0, 0.0]];
        for cam in &cams {
            for x in &points {
                let res = SnavelyReprojection {
                    observed: [3.0, -2.0],
                };
                let check = check_jacobians(&res, &[cam, x], 1e-6).unwrap();
                assert!(
                    check.max_relative_error < 1e-6,
                    "{check:?} at {cam:?} {x:?}"
                );
            }
        }
    }

    #[test]
    fn behind_the_camera_is_zero() {
        let res = SnavelyReprojection {
            observed: [3.0, -2.0],
        };
        let cam = [0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 500.0, 0.0, 0.0];
        let mut r = [1.0; 2];
        let mut jc = [1.0; 18];
        let mut jp = [1.0; 6];
        res.evaluate(
            &[&cam, &[0.0, 0.0, 1.0]],
            &mut r,
            Some(&mut [Some(&mut jc[..]), Some(&mut jp[..])]),
        )
        .unwrap();
        assert_eq!(r, [0.0; 2]);
        assert!(jc.iter().chain(&jp).all(|&v| v == 0.0));
    }
}
