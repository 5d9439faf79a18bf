//! The χ² gate of the GNSS/INS filter and its re-acquisition: a gate that cannot lock the filter
//! out of its aiding.
//!
//! An update of dimension `m` with innovation `ν` and innovation covariance `S` is refused when
//! its NIS `νᵀS⁻¹ν` exceeds the `probability` quantile of χ²(m). A filter whose covariance is
//! too small for a real step in the fixes (e.g. a 1 m jump of RTK positions against a σ of a few
//! cm) refuses every later fix and runs free-inertial to the end. So: when a measurement kind
//! (position, velocity) has been refused `max_refusals` times in a row, or for `max_refused_s`
//! seconds, the next refused measurement of that kind **re-acquires** — its covariance block is
//! opened to the innovation ([`Reacquire`]) and the measurement is applied without the gate.
//!
//! Defaults ([`GateOptions::default`]): probability 0.999 (one good 3-D fix in a thousand
//! refused), 1 refusal or 5 s, [`Reacquire::Inflate`]: a single outlier is refused, a second
//! refusal in a row re-acquires — at 1–2 Hz fixes a real step is taken within 1–2 s. Waiting
//! longer is worse, not safer: a MEMS filter's covariance grows while it refuses, until a fix of
//! the new level passes the gate by itself and is taken as a velocity and attitude error, which
//! then locks the filter out again (the `gate_recovery` test: 1 m step at 2 s, 1 Hz fixes —
//! re-acquired at 3 s, 0.067 m RMS after 10 s; after 2 refusals: 0.14 m, three re-acquisitions;
//! after 3: 0.19 m; never: 924 m).

/// What a re-acquisition does to the covariance before the measurement is applied (`z`: the
/// innovation N, E, D; `τ`: seconds since the last accepted update of that kind, at least 1 s).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reacquire {
    /// Never re-acquire: refused measurements stay refused (the filter can lock itself out).
    Off,
    /// Add `diag(z²)` to the measured block (position or velocity) and, for a position,
    /// `diag((z/τ)²)` to the velocity block: the correlations are kept.
    Inflate,
    /// As `Inflate`, with the correlations of position and velocity first dropped (their rows
    /// and columns cleared, their variances kept): a restart of position and velocity at the
    /// measurement.
    Reset,
}

impl Reacquire {
    /// The name used in configurations and summaries (`off`, `inflate`, `reset`).
    pub fn name(self) -> &'static str {
        match self {
            Reacquire::Off => "off",
            Reacquire::Inflate => "inflate",
            Reacquire::Reset => "reset",
        }
    }

    /// The reaction named `name` (as [`Reacquire::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        [Reacquire::Off, Reacquire::Inflate, Reacquire::Reset]
            .into_iter()
            .find(|r| r.name() == name)
    }
}

/// The gate and its re-acquisition rule (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateOptions {
    /// The χ² probability of the gate, in (0, 1).
    pub probability: f64,
    /// Consecutive refusals of one kind after which the next refused one re-acquires (≥ 1).
    pub max_refusals: usize,
    /// Seconds from the first refusal of a run after which the next refused one re-acquires.
    pub max_refused_s: f64,
    pub reaction: Reacquire,
}

impl Default for GateOptions {
    fn default() -> Self {
        Self {
            probability: 0.999,
            max_refusals: 1,
            max_refused_s: 5.0,
            reaction: Reacquire::Inflate,
        }
    }
}

impl GateOptions {
    /// The NIS above which an update of `dof` components is refused.
    pub fn threshold(&self, dof: usize) -> f64 {
        chi2_quantile(self.probability, dof)
    }
}

/// The χ²(k) distribution function `P(k/2, x/2)` (regularized lower incomplete gamma, by its
/// power series `P(a, y) = yᵃ e⁻ʸ / Γ(a+1) · Σₙ yⁿ / ((a+1)…(a+n))`; `k` ≥ 1, `x` ≥ 0).
pub fn chi2_cdf(x: f64, k: usize) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let (a, y) = (k as f64 / 2.0, x / 2.0);
    // ln Γ(a + 1) for a half-integer: Γ(1/2) = √π, Γ(1) = 1, Γ(b + 1) = b Γ(b).
    let (mut b, mut ln_gamma) = if k % 2 == 0 {
        (1.0, 0.0)
    } else {
        (0.5, 0.5 * std::f64::consts::PI.ln())
    };
    while b < a + 1.0 - 1e-9 {
        ln_gamma += b.ln();
        b += 1.0;
    }
    let (mut term, mut sum, mut n) = (1.0, 1.0, 1.0);
    while term > 1e-17 * sum && n < 10_000.0 {
        term *= y / (a + n);
        sum += term;
        n += 1.0;
    }
    (a * y.ln() - y - ln_gamma + sum.ln()).exp().min(1.0)
}

/// The `p` quantile of χ²(k) (bisection on [`chi2_cdf`] to 1e-10 relative).
pub fn chi2_quantile(p: f64, k: usize) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    while chi2_cdf(hi, k) < p && hi < 1e6 {
        hi *= 2.0;
    }
    while hi - lo > 1e-10 * hi {
        let mid = 0.5 * (lo + hi);
        if chi2_cdf(mid, k) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kalman::CHI2_999;

    /// The quantiles of the table `CHI2_999` (1–6 degrees of freedom) and the 0.95 ones.
    #[test]
    fn chi2_quantiles_match_the_tables() {
        for (k, want) in CHI2_999.iter().enumerate() {
            let q = chi2_quantile(0.999, k + 1);
            assert!((q - want).abs() < 1e-3, "k = {}: {q} vs {want}", k + 1);
        }
        for (k, want) in [(1, 3.841), (3, 7.815), (9, 16.919)] {
            assert!((chi2_quantile(0.95, k) - want).abs() < 1e-3, "k = {k}");
        }
        assert_eq!(chi2_cdf(0.0, 3), 0.0);
        assert!((chi2_cdf(3.0, 3) - 0.608_375).abs() < 1e-6);
    }
}
