//! Robust loss functions ρ(s) of the squared whitened residual norm `s = |r|²`.
//!
//! The cost of a residual block is `½ ρ(s)`; with [`RobustLoss::Trivial`] `ρ(s) = s` and the
//! cost is the ordinary `½|r|²`. The solver linearises a robust block with the Triggs
//! correction (as Ceres's `Corrector`): with `ρ′, ρ″` at `s` and `α` the root of
//! `½α² − α − (ρ″/ρ′)·s = 0` in [0, 1),
//!
//! `r̃ = √ρ′/(1 − α) · r`, `J̃ = √ρ′ · (I − α · r rᵀ/|r|²) · J`,
//!
//! so that `J̃ᵀJ̃` and `J̃ᵀr̃` are the Gauss–Newton approximations of the robust cost's Hessian
//! and gradient.

/// The robust losses orient offers; `a` is the scale where the loss leaves the quadratic
/// (in units of the whitened residual, i.e. in σ).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum RobustLoss {
    /// `ρ(s) = s`.
    #[default]
    Trivial,
    /// `ρ(s) = s` for `s ≤ a²`, `2a√s − a²` above.
    Huber(f64),
    /// `ρ(s) = a² ln(1 + s/a²)`.
    Cauchy(f64),
}

impl RobustLoss {
    /// `[ρ(s), ρ′(s), ρ″(s)]`.
    pub fn evaluate(&self, s: f64) -> [f64; 3] {
        match *self {
            RobustLoss::Trivial => [s, 1.0, 0.0],
            RobustLoss::Huber(a) => {
                let b = a * a;
                if s > b {
                    let r = s.sqrt();
                    [2.0 * a * r - b, a / r, -0.5 * a / (s * r)]
                } else {
                    [s, 1.0, 0.0]
                }
            }
            RobustLoss::Cauchy(a) => {
                let b = a * a;
                let c = 1.0 / b;
                let sum = 1.0 + s * c;
                let inv = 1.0 / sum;
                [b * sum.ln(), inv, -c * inv * inv]
            }
        }
    }

    /// Whether the scale is usable (finite and positive).
    pub fn is_valid(&self) -> bool {
        match *self {
            RobustLoss::Trivial => true,
            RobustLoss::Huber(a) | RobustLoss::Cauchy(a) => a.is_finite() && a > 0.0,
        }
    }
}

/// The Triggs correction of one residual block (module doc): scales for `r` and `J`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Corrector {
    sqrt_rho1: f64,
    residual_scaling: f64,
    alpha_sq_norm: f64,
}

impl Corrector {
    /// The correction at `s = |r|²` with `rho = [ρ, ρ′, ρ″]`.
    pub(crate) fn new(s: f64, rho: [f64; 3]) -> Self {
        let sqrt_rho1 = rho[1].sqrt();
        if s == 0.0 || rho[2] <= 0.0 {
            return Self {
                sqrt_rho1,
                residual_scaling: sqrt_rho1,
                alpha_sq_norm: 0.0,
            };
        }
        let d = 1.0 + 2.0 * s * rho[2] / rho[1];
        let alpha = 1.0 - d.max(0.0).sqrt();
        Self {
            sqrt_rho1,
            residual_scaling: sqrt_rho1 / (1.0 - alpha),
            alpha_sq_norm: alpha / s,
        }
    }

    /// `J ← √ρ′ (I − α r rᵀ/|r|²) J` for a row-major `m × n` Jacobian; `r` uncorrected.
    pub(crate) fn correct_jacobian(&self, r: &[f64], jac: &mut [f64], n: usize) {
        let m = r.len();
        if self.alpha_sq_norm == 0.0 {
            for v in jac.iter_mut() {
                *v *= self.sqrt_rho1;
            }
            return;
        }
        for c in 0..n {
            let mut rt_j = 0.0;
            for i in 0..m {
                rt_j += r[i] * jac[i * n + c];
            }
            for i in 0..m {
                let v = &mut jac[i * n + c];
                *v = self.sqrt_rho1 * (*v - self.alpha_sq_norm * r[i] * rt_j);
            }
        }
    }

    /// `r ← √ρ′/(1 − α) · r`.
    pub(crate) fn correct_residuals(&self, r: &mut [f64]) {
        for v in r.iter_mut() {
            *v *= self.residual_scaling;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        for loss in [RobustLoss::Huber(1.5), RobustLoss::Cauchy(0.7)] {
            for s in [0.1, 1.0, 4.0, 30.0] {
                let h = 1e-6 * s;
                let [_, d1, d2] = loss.evaluate(s);
                let (p, m) = (loss.evaluate(s + h), loss.evaluate(s - h));
                assert!(
                    ((p[0] - m[0]) / (2.0 * h) - d1).abs() < 1e-7,
                    "{loss:?} ρ′ at {s}"
                );
                assert!(
                    ((p[1] - m[1]) / (2.0 * h) - d2).abs() < 1e-6,
                    "{loss:?} ρ″ at {s}"
                );
            }
        }
    }

    /// The corrected Gauss–Newton gradient J̃ᵀr̃ equals the true gradient ρ′ Jᵀr.
    #[test]
    fn corrected_gradient_is_exact() {
        let loss = RobustLoss::Cauchy(0.5);
        let r = [1.2, -0.7];
        let jac = [0.3, 1.0, -2.0, 0.5, 0.1, 0.4];
        let s = r[0] * r[0] + r[1] * r[1];
        let rho = loss.evaluate(s);
        let corrector = Corrector::new(s, rho);
        let (mut rc, mut jc) = (r, jac);
        corrector.correct_jacobian(&r, &mut jc, 3);
        corrector.correct_residuals(&mut rc);
        for c in 0..3 {
            let exact = rho[1] * (r[0] * jac[c] + r[1] * jac[3 + c]);
            let corrected = rc[0] * jc[c] + rc[1] * jc[3 + c];
            assert!((exact - corrected).abs() < 1e-12);
        }
    }
}
