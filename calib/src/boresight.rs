//! Two-step boresight calibration (seed eq. 8–12): the boresight of a camera on an INS from
//! exposures oriented twice — by aerial triangulation (`rot_map_from_cam`, `X0`) and by the
//! GPS/INS trajectory (`rot_map_from_body`, `pos_ins`) — as least squares over all epochs.
//!
//! ```text
//! per epoch i:  R_bc,i = R_mb,iᵀ · R_mc,i(AT)              (eq. 11–12)
//!               o_i    = R_mb,iᵀ · (X0,i(AT) − pos_ins,i)   (eq. 8–10)
//! estimate:     R̄_bc = argmin Σ ‖R − R_bc,i‖²_F = nearest_rotation(Σ R_bc,i)
//!               (the chordal mean: U Vᵀ of the SVD U Σ Vᵀ, det fixed to +1);  ō = mean of o_i
//! precision:    δ_i = Log(R̄_bcᵀ R_bc,i) (about the camera axes), σ = std(δ) / √n per axis;
//!               σ(ō) = std(o) / √n per axis
//! ```
//!
//! Both are closed-form least-squares solutions (no iteration); the integrated estimate of the
//! same quantities is the adjustment's (`orient_ba::models::sensor_orientation`).

use nalgebra::{Matrix3, Point3, Vector3};
use orient_ins::{log_so3, nearest_rotation};

use crate::CalibError;

/// One exposure oriented by AT and by GPS/INS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoresightEpoch {
    pub rot_map_from_cam: Matrix3<f64>,
    pub centre_in_map: Point3<f64>,
    pub rot_map_from_body: Matrix3<f64>,
    pub pos_ins_in_map: Point3<f64>,
}

/// The two-step estimate with its precision from the scatter over the epochs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoStepBoresight {
    pub rot_body_from_cam: Matrix3<f64>,
    pub offset_in_body: Vector3<f64>,
    /// σ of the mean rotation about the camera axes (rad) and of the mean offset (m).
    pub sigma_rotation: Vector3<f64>,
    pub sigma_offset: Vector3<f64>,
    /// RMS scatter of one epoch's rotation (rad, per axis) and offset (m, per axis).
    pub scatter_rotation: Vector3<f64>,
    pub scatter_offset: Vector3<f64>,
    pub epochs: usize,
}

/// The two-step boresight over `epochs` (at least two; see the module doc).
pub fn two_step_boresight(epochs: &[BoresightEpoch]) -> Result<TwoStepBoresight, CalibError> {
    let n = epochs.len();
    if n < 2 {
        return Err(CalibError::TooFewPoints {
            count: n,
            required: 2,
        });
    }
    for (index, e) in epochs.iter().enumerate() {
        let finite = e.rot_map_from_cam.iter().all(|v| v.is_finite())
            && e.rot_map_from_body.iter().all(|v| v.is_finite())
            && e.centre_in_map.iter().all(|v| v.is_finite())
            && e.pos_ins_in_map.iter().all(|v| v.is_finite());
        if !finite {
            return Err(CalibError::NonFinitePoint { index });
        }
    }
    let per_epoch: Vec<(Matrix3<f64>, Vector3<f64>)> = epochs
        .iter()
        .map(|e| {
            let rbm = e.rot_map_from_body.transpose();
            (
                rbm * e.rot_map_from_cam,
                rbm * (e.centre_in_map - e.pos_ins_in_map),
            )
        })
        .collect();
    let sum = per_epoch.iter().fold(Matrix3::zeros(), |s, (r, _)| s + r);
    let mean_rot = nearest_rotation(&sum).ok_or(CalibError::DegenerateRays)?;
    let mean_offset = per_epoch.iter().fold(Vector3::zeros(), |s, (_, o)| s + o) / n as f64;
    let (mut var_rot, mut var_off) = (Vector3::zeros(), Vector3::zeros());
    for (r, o) in &per_epoch {
        let d = log_so3(&(mean_rot.transpose() * r));
        var_rot += d.component_mul(&d);
        let e = o - mean_offset;
        var_off += e.component_mul(&e);
    }
    let dof = (n - 1) as f64;
    let scatter_rotation = (var_rot / dof).map(f64::sqrt);
    let scatter_offset = (var_off / dof).map(f64::sqrt);
    let root_n = (n as f64).sqrt();
    Ok(TwoStepBoresight {
        rot_body_from_cam: mean_rot,
        offset_in_body: mean_offset,
        sigma_rotation: scatter_rotation / root_n,
        sigma_offset: scatter_offset / root_n,
        scatter_rotation,
        scatter_offset,
        epochs: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use orient_ins::exp_so3;

    /// Epochs with a known boresight, INS attitudes of a block, and AT errors of a few
    /// arc-seconds and centimetres (a fixed pseudo-random sequence).
    fn epochs(
        n: usize,
        noise_rad: f64,
        noise_m: f64,
    ) -> (Vec<BoresightEpoch>, Matrix3<f64>, Vector3<f64>) {
        let truth_rot = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
            * exp_so3(&Vector3::new(0.004, -0.0026, 0.006));
        let truth_offset = Vector3::new(0.1, 0.05, 0.3);
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let out = (0..n)
            .map(|i| {
                let heading = 0.3 + std::f64::consts::PI * (i % 2) as f64;
                let rot_map_from_body =
                    exp_so3(&Vector3::new(0.01 * next(), 0.01 * next(), heading));
                let pos = Point3::new(100.0 * i as f64, 50.0, 300.0);
                let err_rot =
                    exp_so3(&(Vector3::new(next(), next(), next()) * noise_rad * 3f64.sqrt()));
                let err_pos = Vector3::new(next(), next(), next()) * noise_m * 3f64.sqrt();
                BoresightEpoch {
                    rot_map_from_cam: rot_map_from_body * truth_rot * err_rot,
                    centre_in_map: pos + rot_map_from_body * truth_offset + err_pos,
                    rot_map_from_body,
                    pos_ins_in_map: pos,
                }
            })
            .collect();
        (out, truth_rot, truth_offset)
    }

    #[test]
    fn noise_free_epochs_give_the_boresight_exactly() {
        let (e, rot, offset) = epochs(10, 0.0, 0.0);
        let b = two_step_boresight(&e).unwrap();
        assert!((b.rot_body_from_cam - rot).amax() < 1e-12);
        assert!((b.offset_in_body - offset).amax() < 1e-12);
        assert!(b.sigma_rotation.amax() < 1e-12);
    }

    #[test]
    fn noisy_epochs_agree_with_the_truth_within_their_sigma() {
        let arcsec = 1.0 / orient_ins::ARCSEC;
        let (e, rot, offset) = epochs(60, 10.0 * arcsec, 0.03);
        let b = two_step_boresight(&e).unwrap();
        let err = log_so3(&(rot.transpose() * b.rot_body_from_cam));
        for k in 0..3 {
            assert!(
                err[k].abs() < 3.5 * b.sigma_rotation[k],
                "axis {k}: {} vs σ {}",
                err[k],
                b.sigma_rotation[k]
            );
            assert!((b.offset_in_body[k] - offset[k]).abs() < 3.5 * b.sigma_offset[k]);
            // One epoch's scatter is the AT noise (10″, 3 cm per axis) to within sampling.
            assert!((b.scatter_rotation[k] / (10.0 * arcsec) - 1.0).abs() < 0.35);
            assert!((b.scatter_offset[k] / 0.03 - 1.0).abs() < 0.35);
        }
        assert!(two_step_boresight(&e[..1]).is_err());
        let mut bad = e.clone();
        bad[3].centre_in_map.x = f64::NAN;
        assert_eq!(
            two_step_boresight(&bad),
            Err(CalibError::NonFinitePoint { index: 3 })
        );
    }
}
