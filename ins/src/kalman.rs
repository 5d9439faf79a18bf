//! The generic Kalman filter steps of the error-state filter (as KF-GINS: one prediction, one
//! update for every measurement type), with χ² gating.
//!
//! ```text
//! predict:  x⁻ = Φ x,   P⁻ = Φ P Φᵀ + Q
//! update:   S = H P Hᵀ + R,  K = P Hᵀ S⁻¹,  x⁺ = x + K (z − H x),
//!           P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ          (Joseph form, stays symmetric PSD)
//! gate:     the innovation's squared Mahalanobis distance ν = (z − Hx)ᵀ S⁻¹ (z − Hx) is χ²
//!           distributed with dim(z) degrees of freedom; above the gate the update is refused.
//! ```

pub use crate::error::KalmanError;
use nalgebra::{DMatrix, DVector};

use crate::error::InsError;

/// What an update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateOutcome {
    /// `νᵀ S⁻¹ ν`.
    pub mahalanobis2: f64,
    /// False when the gate refused the measurement (state and covariance unchanged).
    pub accepted: bool,
}

/// State and covariance of a (error-state) Kalman filter.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanFilter {
    pub x: DVector<f64>,
    pub p: DMatrix<f64>,
}

/// The 0.999 quantile of χ² with k = 1…6 degrees of freedom (a gate that refuses one good
/// measurement in a thousand).
pub const CHI2_999: [f64; 6] = [10.828, 13.816, 16.266, 18.467, 20.515, 22.458];

impl KalmanFilter {
    pub fn new(x: DVector<f64>, p: DMatrix<f64>) -> Result<Self, InsError> {
        if p.nrows() != x.len() || p.ncols() != x.len() {
            return Err(KalmanError::CovarianceDimension {
                state: x.len(),
                rows: p.nrows(),
                cols: p.ncols(),
            }
            .into());
        }
        Ok(Self { x, p })
    }

    /// `x ← Φx`, `P ← ΦPΦᵀ + Q`.
    pub fn predict(&mut self, phi: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<(), InsError> {
        let n = self.x.len();
        if phi.shape() != (n, n) || q.shape() != (n, n) {
            return Err(KalmanError::PredictDimension {
                phi: phi.shape(),
                q: q.shape(),
                state: n,
            }
            .into());
        }
        self.x = phi * &self.x;
        self.p = phi * &self.p * phi.transpose() + q;
        self.p = (&self.p + self.p.transpose()) * 0.5;
        Ok(())
    }

    /// The update with measurement `z = Hx + v`, `v ~ N(0, R)`; refused (and reported) when
    /// `νᵀS⁻¹ν > gate` (`f64::INFINITY` disables the gate).
    pub fn update(
        &mut self,
        z: &DVector<f64>,
        h: &DMatrix<f64>,
        r: &DMatrix<f64>,
        gate: f64,
    ) -> Result<UpdateOutcome, InsError> {
        let (m, n) = (z.len(), self.x.len());
        if h.shape() != (m, n) || r.shape() != (m, m) {
            return Err(KalmanError::UpdateDimension {
                z: m,
                h: h.shape(),
                r: r.shape(),
                state: n,
            }
            .into());
        }
        let innovation = z - h * &self.x;
        let s = h * &self.p * h.transpose() + r;
        let s_inv = s
            .clone()
            .cholesky()
            .ok_or(KalmanError::SingularInnovation)?
            .inverse();
        let mahalanobis2 = (innovation.transpose() * &s_inv * &innovation)[(0, 0)];
        if mahalanobis2 > gate {
            return Ok(UpdateOutcome {
                mahalanobis2,
                accepted: false,
            });
        }
        let k = &self.p * h.transpose() * s_inv;
        self.x += &k * innovation;
        let i_kh = DMatrix::identity(n, n) - &k * h;
        self.p = &i_kh * &self.p * i_kh.transpose() + &k * r * k.transpose();
        self.p = (&self.p + self.p.transpose()) * 0.5;
        Ok(UpdateOutcome {
            mahalanobis2,
            accepted: true,
        })
    }
}

/// One epoch of a forward pass kept for the smoother: the predicted and the updated state
/// and covariance, and the transition `Φ` from the previous epoch to this one.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardEpoch {
    pub predicted: KalmanFilter,
    pub updated: KalmanFilter,
    pub transition: DMatrix<f64>,
}

/// One backward step of the Rauch–Tung–Striebel smoother from epoch `k+1` to `k`:
/// `G = P_k⁺ Φ_{k+1}ᵀ (P_{k+1}⁻)⁻¹` (solved with the Cholesky factor of `P⁻`, no inverse), and
/// returns `(G d, P_k⁺ + G (P_{k+1}^s − P_{k+1}⁻) Gᵀ)` for `d = x_{k+1}^s − x_{k+1}⁻`. The one
/// implementation of the recursion, for [`rts_smooth`] and the closed-loop
/// [`crate::smoother`].
///
/// A state with zero variance in `P⁻` (zero initial σ and no process noise, e.g. KF-GINS
/// `gsstd: 0`) is fixed: its row and column of `P⁻` are zero, no update moves it, and `G` is
/// solved on the other states only (`G[:, fixed] = 0`, the pseudo-inverse of `P⁻`), so it never
/// makes the step singular.
pub fn rts_step(
    updated_p: &DMatrix<f64>,
    next_predicted_p: &DMatrix<f64>,
    next_transition: &DMatrix<f64>,
    next_difference: &DVector<f64>,
    next_smoothed_p: &DMatrix<f64>,
) -> Result<(DVector<f64>, DMatrix<f64>), InsError> {
    let n = next_predicted_p.nrows();
    let free: Vec<usize> = (0..n).filter(|&i| next_predicted_p[(i, i)] > 0.0).collect();
    // P⁻ Gᵀ = Φ P⁺ (P⁻, P⁺ symmetric), on the rows and columns of the free states.
    let chol = next_predicted_p
        .select_rows(&free)
        .select_columns(&free)
        .cholesky()
        .ok_or(KalmanError::SingularInnovation)?;
    let free_gain_t = chol.solve(&(next_transition * updated_p).select_rows(&free));
    let mut gain = DMatrix::zeros(n, n);
    for (row, &i) in free.iter().enumerate() {
        gain.column_mut(i).tr_copy_from(&free_gain_t.row(row));
    }
    let mut p = updated_p + &gain * (next_smoothed_p - next_predicted_p) * gain.transpose();
    p = (&p + p.transpose()) * 0.5;
    Ok((&gain * next_difference, p))
}

/// The fixed-interval Rauch–Tung–Striebel smoother over an open-loop forward pass:
/// `x_k^s = x_k⁺ + G_k (x_{k+1}^s − x_{k+1}⁻)` with [`rts_step`]. Returns the smoothed states,
/// first to last.
pub fn rts_smooth(forward: &[ForwardEpoch]) -> Result<Vec<KalmanFilter>, InsError> {
    let Some(last) = forward.last() else {
        return Ok(Vec::new());
    };
    let mut smoothed = vec![last.updated.clone()];
    for k in (0..forward.len() - 1).rev() {
        let (cur, next) = (&forward[k], &forward[k + 1]);
        let next_s = smoothed.last().expect("non-empty");
        let (dx, p) = rts_step(
            &cur.updated.p,
            &next.predicted.p,
            &next.transition,
            &(&next_s.x - &next.predicted.x),
            &next_s.p,
        )?;
        smoothed.push(KalmanFilter {
            x: &cur.updated.x + dx,
            p,
        });
    }
    smoothed.reverse();
    Ok(smoothed)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mismatched shapes are refused with the shapes in the message.
    #[test]
    fn dimension_errors_name_the_shapes() {
        let e = KalmanFilter::new(DVector::zeros(2), DMatrix::zeros(3, 2)).unwrap_err();
        assert_eq!(
            e,
            InsError::Kalman(KalmanError::CovarianceDimension {
                state: 2,
                rows: 3,
                cols: 2
            })
        );
        assert_eq!(
            e.to_string(),
            "dimension mismatch: state 2 but covariance 3×2"
        );
        let mut kf = KalmanFilter::new(DVector::zeros(2), DMatrix::identity(2, 2)).unwrap();
        let e = kf
            .predict(&DMatrix::identity(2, 2), &DMatrix::zeros(1, 1))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "dimension mismatch: Φ (2, 2) and Q (1, 1) for a state of 2"
        );
        let (z, h, r) = (
            DVector::zeros(1),
            DMatrix::zeros(1, 3),
            DMatrix::zeros(1, 1),
        );
        let e = kf.update(&z, &h, &r, f64::INFINITY).unwrap_err();
        assert_eq!(
            e.to_string(),
            "dimension mismatch: z 1, H (1, 3), R (1, 1) for a state of 2"
        );
    }

    /// A constant-velocity track observed in position: the filter's covariance matches the
    /// closed-form least-squares one, and an outlier is refused by the gate.
    #[test]
    fn constant_velocity_track() {
        let dt = 1.0;
        let phi = DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]);
        let q = DMatrix::zeros(2, 2);
        let h = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let r = DMatrix::from_element(1, 1, 0.01);
        let mut kf = KalmanFilter::new(DVector::zeros(2), DMatrix::identity(2, 2) * 1e6).unwrap();
        // Truth x(t) = 2 + 0.5 t, observed with ±0.1 alternating errors.
        for k in 0..20 {
            if k > 0 {
                kf.predict(&phi, &q).unwrap();
            }
            let t = k as f64;
            let z = DVector::from_element(1, 2.0 + 0.5 * t + if k % 2 == 0 { 0.1 } else { -0.1 });
            let out = kf.update(&z, &h, &r, CHI2_999[0]).unwrap();
            assert!(out.accepted, "epoch {k}: {out:?}");
        }
        // Least squares for (x0, v) with x(t) = x0 + v t, then propagated to t = 19: the velocity
        // variance is σ² / Σ(t − t̄)².
        let n = 20.0;
        let tbar = 9.5;
        let stt: f64 = (0..20).map(|t| (t as f64 - tbar).powi(2)).sum();
        let var_v = 0.01 / stt;
        assert!(
            (kf.p[(1, 1)] - var_v).abs() < 1e-6 * var_v,
            "{} vs {var_v}",
            kf.p[(1, 1)]
        );
        let var_x = 0.01 * (1.0 / n + (19.0 - tbar).powi(2) / stt);
        assert!((kf.p[(0, 0)] - var_x).abs() < 1e-6 * var_x);
        assert!((kf.x[1] - 0.5).abs() < 0.02, "velocity {}", kf.x[1]);
        // An outlier of 1 m (10 σ) is refused; the state does not move.
        kf.predict(&phi, &q).unwrap();
        let before = kf.clone();
        let out = kf
            .update(
                &DVector::from_element(1, 2.0 + 0.5 * 20.0 + 1.0),
                &h,
                &r,
                CHI2_999[0],
            )
            .unwrap();
        assert!(!out.accepted && out.mahalanobis2 > 50.0, "{out:?}");
        assert_eq!(kf, before);
        assert!(
            kf.update(&DVector::zeros(2), &h, &r, 1.0).is_err(),
            "dimension check"
        );
    }

    /// Smoothing a constant-velocity track gives the batch least-squares covariance at every
    /// epoch: `Var(x(t)) = σ² (1/n + (t − t̄)²/Σ(t − t̄)²)`.
    #[test]
    fn rts_smoother_equals_batch_least_squares() {
        let phi = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
        let q = DMatrix::zeros(2, 2);
        let h = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let r = DMatrix::from_element(1, 1, 0.01);
        let mut kf = KalmanFilter::new(DVector::zeros(2), DMatrix::identity(2, 2) * 1e4).unwrap();
        let mut forward = Vec::new();
        for k in 0..20 {
            if k > 0 {
                kf.predict(&phi, &q).unwrap();
            }
            let predicted = kf.clone();
            let z = DVector::from_element(
                1,
                2.0 + 0.5 * k as f64 + if k % 3 == 0 { 0.1 } else { -0.05 },
            );
            kf.update(&z, &h, &r, f64::INFINITY).unwrap();
            forward.push(ForwardEpoch {
                predicted,
                updated: kf.clone(),
                transition: phi.clone(),
            });
        }
        let smoothed = rts_smooth(&forward).unwrap();
        let stt: f64 = (0..20).map(|t| (t as f64 - 9.5).powi(2)).sum();
        for (k, s) in smoothed.iter().enumerate() {
            let want = 0.01 * (1.0 / 20.0 + (k as f64 - 9.5).powi(2) / stt);
            assert!(
                (s.p[(0, 0)] - want).abs() < 1e-6 * want,
                "epoch {k}: {} vs {want}",
                s.p[(0, 0)]
            );
            assert!(
                (s.x[1] - smoothed[0].x[1]).abs() < 1e-9,
                "one velocity for the whole track"
            );
        }
        assert!(
            smoothed[0].p[(0, 0)] < forward[0].updated.p[(0, 0)] * 0.2,
            "the smoother helps"
        );
    }

    /// A third state with zero σ and no process noise (a fixed state): smoothing runs and gives
    /// the smoothed covariance of the two-state track exactly, with the fixed state's row and
    /// column zero.
    #[test]
    fn a_zero_sigma_state_is_fixed_in_the_smoother() {
        let track = |n: usize| {
            let mut phi = DMatrix::identity(n, n);
            phi[(0, 1)] = 1.0;
            if n == 3 {
                phi[(0, 2)] = 0.5;
            }
            let mut h = DMatrix::zeros(1, n);
            h[(0, 0)] = 1.0;
            let r = DMatrix::from_element(1, 1, 0.01);
            let mut p0 = DMatrix::identity(n, n) * 1e4;
            if n == 3 {
                p0[(2, 2)] = 0.0;
            }
            let mut kf = KalmanFilter::new(DVector::zeros(n), p0).unwrap();
            let mut forward = Vec::new();
            for k in 0..10 {
                if k > 0 {
                    kf.predict(&phi, &DMatrix::zeros(n, n)).unwrap();
                }
                let predicted = kf.clone();
                let z = DVector::from_element(1, 1.0 + 0.3 * k as f64 + 0.02 * (k % 3) as f64);
                kf.update(&z, &h, &r, f64::INFINITY).unwrap();
                forward.push(ForwardEpoch {
                    predicted,
                    updated: kf.clone(),
                    transition: phi.clone(),
                });
            }
            rts_smooth(&forward).unwrap()
        };
        let (two, three) = (track(2), track(3));
        for (a, b) in two.iter().zip(&three) {
            assert!((a.p.view((0, 0), (2, 2)) - b.p.view((0, 0), (2, 2))).amax() < 1e-12);
            assert!((a.x.rows(0, 2) - b.x.rows(0, 2)).amax() < 1e-12);
            assert_eq!(b.x[2], 0.0);
            assert!(b
                .p
                .row(2)
                .iter()
                .chain(b.p.column(2).iter())
                .all(|v| *v == 0.0));
        }
    }
}
