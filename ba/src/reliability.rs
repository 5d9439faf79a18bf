//! [`reliability`]: Baarda's internal reliability of every observation component at the
//! current solution — redundancy numbers, normalised residuals for the w-test, minimal
//! detectable biases — from the sparse cofactor blocks, never a dense `Q_vv`.
//!
//! For a residual block with whitened residual `ṽ = W r` (`WᵀW = Σ⁻¹`, a priori σ0 = 1) and
//! whitened Jacobian `J̃ = W J` over the estimated blocks it touches, the whitened cofactor
//! of the residuals is `R = I − J̃ Q J̃ᵀ` (m × m; `Q` the cofactor of those blocks, the
//! cross blocks of [`crate::covariance_with_cross`]). For component `k` of the original
//! observation (`e_k`):
//!
//! * redundancy number `r_k = (Q_vv P)_kk = (W⁻¹ R W)_kk`; `Σ r_k` over all components is the
//!   redundancy `n − u`;
//! * normalised residual `w_k = (Wᵀ ṽ)_k / √(Wᵀ R W)_kk`, standard normal for a correct
//!   observation when σ0 = 1 (the w-test);
//! * minimal detectable bias `∇_k = δ0 / √(Wᵀ R W)_kk` (the unit of the residual) with
//!   `δ0 = z(1 − α/2) + z(β)` (α the test's significance, β its power: 4.13 for 0.1 %, 80 %);
//! * bias-to-noise ratio `λ_k = δ0 √((1 − r_k) / r_k)` (external reliability: the effect of
//!   an undetected `∇_k` on the estimates, in σ units of the estimates at most).
//!
//! For uncorrelated observations (`W` diagonal) these are the textbook `r = R_kk`,
//! `w = ṽ_k / √r`, `∇ = δ0 σ_k / √r`. With a robust loss the Jacobian and residual are the
//! engine's robustified ones (the IRLS weights at the solution).

use nalgebra::DMatrix;

use crate::covariance::Covariance;
use crate::engine::layout::NONE;
use crate::engine::Engine;
use crate::error::BaError;
use crate::options::LinearSolverType;
use crate::problem::{BlockId, Problem, ResidualId};

/// The reliability figures of one observation component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComponentReliability {
    pub residual: ResidualId,
    /// Component of the residual block (0..m).
    pub component: usize,
    /// Redundancy number `r` in [0, 1] (0: not controlled, 1: fully controlled).
    pub redundancy: f64,
    /// Normalised residual `w` (a priori σ0 = 1); NaN where `r` ≈ 0 (not testable).
    pub w: f64,
    /// Minimal detectable bias in the residual's unit; infinite where `r` ≈ 0.
    pub mdb: f64,
    /// Bias-to-noise ratio `λ = δ0 √((1 − r)/r)`.
    pub bnr: f64,
}

/// Redundancy number below which a component is not testable (no w, no MDB).
pub const MIN_TESTABLE_REDUNDANCY: f64 = 1e-6;

/// `δ0 = z(1 − α/2) + z(β)`: the non-centrality a bias must reach to be found by a two-sided
/// w-test of significance `alpha` with probability `power` (`alpha` in (0, 1), `power` in
/// (0.5, 1)).
pub fn non_centrality(alpha: f64, power: f64) -> f64 {
    critical_w(alpha) + orient_ins::gate::chi2_quantile(2.0 * power - 1.0, 1).sqrt()
}

/// The critical value `z(1 − α/2)` of the two-sided w-test (`√χ²₁(1 − α)`): 3.29 for
/// α = 0.001.
pub fn critical_w(alpha: f64) -> f64 {
    orient_ins::gate::chi2_quantile(1.0 - alpha, 1).sqrt()
}

/// The critical value of Pope's τ-test (`τ = w / σ̂0` with σ̂0 from the same adjustment of
/// redundancy `f`): `τ_c = √f · t / √(f − 1 + t²)` with `t` the `1 − α/2` quantile of Student's
/// t with `f − 1` degrees of freedom; it tends to [`critical_w`] as `f` grows. `f` ≥ 2.
pub fn critical_tau(alpha: f64, redundancy: usize) -> f64 {
    let f = redundancy.max(2) as f64;
    let t = student_t_quantile(1.0 - alpha / 2.0, f - 1.0);
    f.sqrt() * t / (f - 1.0 + t * t).sqrt()
}

/// The `p` quantile (p > 0.5) of Student's t with `nu` degrees of freedom, by bisection on
/// `P(|T| ≤ t) = 1 − I_{ν/(ν+t²)}(ν/2, 1/2)` to 1e-12 relative.
fn student_t_quantile(p: f64, nu: f64) -> f64 {
    let two_sided = 2.0 * p - 1.0;
    let inside = |t: f64| 1.0 - incomplete_beta(nu / (nu + t * t), nu / 2.0, 0.5);
    let (mut lo, mut hi) = (0.0, 1.0);
    while inside(hi) < two_sided && hi < 1e12 {
        lo = hi;
        hi *= 2.0;
    }
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if inside(mid) < two_sided {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The regularized incomplete beta function `I_x(a, b)` (continued fraction by the modified
/// Lentz method, with the symmetry `I_x(a, b) = 1 − I_{1−x}(b, a)` where it converges
/// faster).
fn incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - incomplete_beta(1.0 - x, b, a);
    }
    const TINY: f64 = 1e-300;
    let (mut c, mut d) = (1.0, 1.0 - (a + b) * x / (a + 1.0));
    d = 1.0 / if d.abs() < TINY { TINY } else { d };
    let mut h = d;
    for m in 1..500 {
        let m = m as f64;
        for num in [
            m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)),
        ] {
            d = 1.0 + num * d;
            d = 1.0 / if d.abs() < TINY { TINY } else { d };
            c = 1.0 + num / c;
            if c.abs() < TINY {
                c = TINY;
            }
            h *= d * c;
        }
        if (d * c - 1.0).abs() < 1e-15 {
            break;
        }
    }
    (ln_front.exp() * h / a).clamp(0.0, 1.0)
}

/// `ln Γ(x)` for x > 0 (Lanczos, g = 7, 9 terms: ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = G[0];
    for (k, g) in G.iter().enumerate().skip(1) {
        sum += g / (x + k as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// The reliability of every component of every residual block of `problem` at its current
/// values, in residual order, given its cofactor `q` (which must hold the cross blocks
/// of eliminated and free blocks: [`crate::covariance_with_cross`], or a dense cofactor) and
/// `delta0` ([`non_centrality`]).
pub fn reliability(
    problem: &Problem,
    q: &Covariance,
    delta0: f64,
) -> Result<Vec<ComponentReliability>, BaError> {
    let mut engine = Engine::new(problem, LinearSolverType::DenseSchur, usize::MAX)?;
    engine
        .linearize()
        .map_err(|(residual, source)| BaError::InitialEvaluation { residual, source })?;
    let layout = &engine.layout;
    let mut out = Vec::with_capacity(layout.num_residuals);
    for (ri, rl) in layout.residuals.iter().enumerate() {
        let m = rl.m;
        // The estimated slots: block id and unscaled Jacobian (m × t).
        let slots: Vec<(BlockId, DMatrix<f64>)> = layout.slots[rl.slots.clone()]
            .iter()
            .filter(|s| s.jac_offset != NONE)
            .map(|s| {
                let b = &layout.blocks[s.block];
                let j = &engine.jacobian[s.jac_offset..s.jac_offset + m * b.tangent];
                let scale = &engine.scale[b.tangent_offset..b.tangent_offset + b.tangent];
                (
                    BlockId(s.block),
                    DMatrix::from_fn(m, b.tangent, |r, c| j[r * b.tangent + c] / scale[c]),
                )
            })
            .collect();
        let mut h = DMatrix::<f64>::zeros(m, m);
        for (a, ja) in &slots {
            for (b, jb) in &slots {
                let qab = q.pair(*a, *b).ok_or_else(|| BaError::ResidualBlock {
                    residual: ri,
                    message: format!(
                        "reliability: no cofactor between {} and {}",
                        problem.tangent_name(*a, 0),
                        problem.tangent_name(*b, 0)
                    ),
                })?;
                h += ja * qab * jb.transpose();
            }
        }
        let redundancy = DMatrix::<f64>::identity(m, m) - h;
        let v =
            nalgebra::DVector::from_column_slice(&engine.residuals[rl.r_offset..rl.r_offset + m]);
        let w = match &problem.residuals[ri].sqrt_information {
            Some(w) => DMatrix::from_row_slice(m, m, w),
            None => DMatrix::identity(m, m),
        };
        let w_inv = w
            .clone()
            .try_inverse()
            .ok_or_else(|| BaError::ResidualBlock {
                residual: ri,
                message: "reliability: the square-root information is singular".into(),
            })?;
        let r_obs = &w_inv * &redundancy * &w;
        let p_qvv_p = w.transpose() * &redundancy * &w;
        let wt_v = w.transpose() * v;
        for k in 0..m {
            let r = r_obs[(k, k)].clamp(0.0, 1.0);
            let d = p_qvv_p[(k, k)];
            let testable = r > MIN_TESTABLE_REDUNDANCY && d > 0.0;
            out.push(ComponentReliability {
                residual: ResidualId(ri),
                component: k,
                redundancy: r_obs[(k, k)],
                w: if testable {
                    wt_v[k] / d.sqrt()
                } else {
                    f64::NAN
                },
                mdb: if testable {
                    delta0 / d.sqrt()
                } else {
                    f64::INFINITY
                },
                bnr: if testable {
                    delta0 * ((1.0 - r) / r).sqrt()
                } else {
                    f64::INFINITY
                },
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::covariance::{covariance_with_cross, dense_normal_matrix};
    use crate::error::EvalError;
    use crate::models::priors::Prior;
    use crate::problem::{BlockState, ResidualBlock};
    use crate::residual::{JacobianSlots, Residual};

    #[test]
    fn baarda_constants() {
        // z(0.9995) = 3.2905, z(0.80) = 0.8416.
        assert!((critical_w(0.001) - 3.2905).abs() < 1e-3);
        assert!((non_centrality(0.001, 0.80) - 4.1321).abs() < 1e-3);
    }

    /// Student's t quantiles and τ critical values against tables.
    #[test]
    fn student_t_and_tau() {
        // t(0.975; 10) = 2.228139, t(0.9995; 5) = 6.868827, t(0.995; 1) = 63.65674.
        assert!((student_t_quantile(0.975, 10.0) - 2.228139).abs() < 1e-5);
        assert!((student_t_quantile(0.9995, 5.0) - 6.868827).abs() < 1e-5);
        assert!((student_t_quantile(0.995, 1.0) - 63.65674).abs() < 1e-3);
        // τ_c ≤ √f, and → z as f grows.
        assert!(critical_tau(0.001, 6) < 6f64.sqrt());
        assert!((critical_tau(0.001, 1_000_000) - critical_w(0.001)).abs() < 1e-4);
        assert!(critical_tau(0.001, 50) < critical_w(0.001));
    }

    /// `y = a + b t` through one eliminated 2-parameter block and a free offset: a line fit
    /// whose redundancy numbers are `1 − h_ii` of the hat matrix.
    struct Line {
        t: f64,
        y: f64,
    }

    impl Residual for Line {
        fn num_residuals(&self) -> usize {
            1
        }
        fn parameter_block_sizes(&self) -> &[usize] {
            &[2, 1]
        }
        fn evaluate(
            &self,
            p: &[&[f64]],
            r: &mut [f64],
            j: Option<JacobianSlots<'_, '_>>,
        ) -> Result<(), EvalError> {
            r[0] = p[0][0] + p[0][1] * self.t + p[1][0] - self.y;
            if let Some(j) = j {
                if let Some(a) = j[0].as_deref_mut() {
                    a.copy_from_slice(&[1.0, self.t]);
                }
                if let Some(b) = j[1].as_deref_mut() {
                    b[0] = 1.0;
                }
            }
            Ok(())
        }
    }

    /// Sparse redundancy numbers equal the dense `I − A N⁻¹ Aᵀ P`, and sum to n − u.
    #[test]
    fn redundancy_numbers_match_the_dense_hat_matrix() {
        let mut problem = Problem::new();
        let line = problem.add_parameter_block(&[0.5, 1.0]);
        problem.set_block_state(line, BlockState::Eliminated);
        let offset = problem.add_parameter_block(&[0.0]);
        let ts = [0.0, 1.0, 2.0, 3.5, 5.0, 7.0];
        for (i, &t) in ts.iter().enumerate() {
            let y = 1.0 + 0.3 * t + 0.01 * (i as f64 - 2.0).powi(2);
            problem
                .add_residual_block(
                    ResidualBlock::new(Line { t, y }, &[line, offset])
                        .with_sigma(0.1 + 0.02 * i as f64),
                )
                .unwrap();
        }
        // A prior on the offset makes the problem regular.
        problem
            .add_residual_block(ResidualBlock::new(Prior::new(&[0.05]), &[offset]).with_sigma(0.2))
            .unwrap();
        let q = covariance_with_cross(&problem).unwrap();
        let rel = reliability(&problem, &q, 4.13).unwrap();
        let total: f64 = rel.iter().map(|c| c.redundancy).sum();
        assert!((total - (7.0 - 3.0)).abs() < 1e-9, "Σr = {total}");

        let (normal, _) = dense_normal_matrix(&problem).unwrap();
        let n_inv = normal.try_inverse().unwrap();
        // Rows of the whitened design matrix in the dense index order (offset, line a, b).
        let mut sigmas: Vec<f64> = (0..6).map(|i| 0.1 + 0.02 * i as f64).collect();
        sigmas.push(0.2);
        for (i, c) in rel.iter().enumerate() {
            let row = if i < 6 {
                nalgebra::RowDVector::from_vec(vec![1.0, 1.0, ts[i]])
            } else {
                nalgebra::RowDVector::from_vec(vec![1.0, 0.0, 0.0])
            } / sigmas[i];
            let h = (&row * &n_inv * row.transpose())[(0, 0)];
            assert!(
                (c.redundancy - (1.0 - h)).abs() < 1e-12,
                "r_{i} = {} against {}",
                c.redundancy,
                1.0 - h
            );
            if i == 6 {
                // The prior alone separates the offset from `a`: not controlled, not testable.
                assert!(c.redundancy.abs() < 1e-9 && c.mdb.is_infinite() && c.w.is_nan());
                continue;
            }
            let mdb = 4.13 * sigmas[i] / (1.0 - h).sqrt();
            assert!(
                (c.mdb - mdb).abs() < 1e-9 * mdb,
                "MDB_{i} {} against {mdb}",
                c.mdb
            );
        }
    }
}
