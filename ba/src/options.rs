//! [`Options`] of the Levenberg–Marquardt solver, each with its default and meaning.

use crate::error::BaError;

/// How the reduced (camera) system `S δ = −g` is factorised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolverType {
    /// Dense Schur when the reduced system has at most [`Options::dense_schur_max_size`]
    /// unknowns, sparse Schur above.
    #[default]
    Auto,
    /// Points eliminated, reduced system as a dense matrix, dense Cholesky (faer).
    DenseSchur,
    /// Points eliminated, reduced system as a sparse matrix, supernodal sparse Cholesky (faer)
    /// with the fill-reducing ordering and elimination tree computed once per solve.
    SparseSchur,
}

impl LinearSolverType {
    pub fn name(self) -> &'static str {
        match self {
            LinearSolverType::Auto => "auto",
            LinearSolverType::DenseSchur => "dense-schur",
            LinearSolverType::SparseSchur => "sparse-schur",
        }
    }
}

impl std::str::FromStr for LinearSolverType {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(Self::Auto),
            "dense-schur" => Ok(Self::DenseSchur),
            "sparse-schur" => Ok(Self::SparseSchur),
            _ => Err(format!(
                "unknown linear solver `{s}` (auto, dense-schur, sparse-schur)"
            )),
        }
    }
}

/// Solver settings. The defaults are those of Ceres Solver 2.2, so results compare one to one.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Iterations (accepted and rejected steps) before stopping with
    /// [`crate::TerminationReason::MaxIterations`]. Default 50.
    pub max_num_iterations: usize,
    /// Converged when `|Δcost| ≤ function_tolerance · cost` for a step. Default 1e-6.
    pub function_tolerance: f64,
    /// Converged when `max_i |x_i − (x ⊞ −g)_i| ≤ gradient_tolerance`. Default 1e-10.
    pub gradient_tolerance: f64,
    /// Converged when `|Δx| ≤ parameter_tolerance · (|x| + parameter_tolerance)`. Default 1e-8.
    pub parameter_tolerance: f64,
    /// Initial trust-region radius `1/μ₀` (the LM damping is `μ = 1/radius`). Default 1e4.
    pub initial_trust_region_radius: f64,
    /// Largest trust-region radius. Default 1e16.
    pub max_trust_region_radius: f64,
    /// Converged (no further progress possible) below this radius. Default 1e-32.
    pub min_trust_region_radius: f64,
    /// A step is accepted when the gain ratio (actual / predicted decrease) exceeds this.
    /// Default 1e-3.
    pub min_relative_decrease: f64,
    /// The LM damping `μ·D` uses `D = diag(JᵀJ)` clamped to `[min_lm_diagonal,
    /// max_lm_diagonal]`. Defaults 1e-6 and 1e32.
    pub min_lm_diagonal: f64,
    pub max_lm_diagonal: f64,
    /// Consecutive steps whose linear solve or evaluation fails before giving up. Default 5.
    pub max_num_consecutive_invalid_steps: usize,
    /// Default [`LinearSolverType::Auto`].
    pub linear_solver: LinearSolverType,
    /// Threshold of [`LinearSolverType::Auto`]: dense Schur up to this many reduced unknowns.
    /// Default 1000.
    pub dense_schur_max_size: usize,
    /// Worker threads for evaluation and the Schur complement; 0 = all cores. Results do not
    /// depend on it. Default 0.
    pub num_threads: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            max_num_iterations: 50,
            function_tolerance: 1e-6,
            gradient_tolerance: 1e-10,
            parameter_tolerance: 1e-8,
            initial_trust_region_radius: 1e4,
            max_trust_region_radius: 1e16,
            min_trust_region_radius: 1e-32,
            min_relative_decrease: 1e-3,
            min_lm_diagonal: 1e-6,
            max_lm_diagonal: 1e32,
            max_num_consecutive_invalid_steps: 5,
            linear_solver: LinearSolverType::Auto,
            dense_schur_max_size: 1000,
            num_threads: 0,
        }
    }
}

impl Options {
    /// Checks every field; the error names the offending option.
    pub fn validate(&self) -> Result<(), BaError> {
        let positive = |option: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(BaError::InvalidOption {
                    option,
                    message: format!("must be finite and > 0, got {v}"),
                })
            }
        };
        let non_negative = |option: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(BaError::InvalidOption {
                    option,
                    message: format!("must be finite and ≥ 0, got {v}"),
                })
            }
        };
        non_negative("function_tolerance", self.function_tolerance)?;
        non_negative("gradient_tolerance", self.gradient_tolerance)?;
        non_negative("parameter_tolerance", self.parameter_tolerance)?;
        positive(
            "initial_trust_region_radius",
            self.initial_trust_region_radius,
        )?;
        positive("max_trust_region_radius", self.max_trust_region_radius)?;
        positive("min_trust_region_radius", self.min_trust_region_radius)?;
        positive("min_lm_diagonal", self.min_lm_diagonal)?;
        positive("max_lm_diagonal", self.max_lm_diagonal)?;
        if self.min_trust_region_radius > self.initial_trust_region_radius
            || self.initial_trust_region_radius > self.max_trust_region_radius
        {
            return Err(BaError::InvalidOption {
                option: "initial_trust_region_radius",
                message: "must lie between min_ and max_trust_region_radius".into(),
            });
        }
        if self.min_lm_diagonal > self.max_lm_diagonal {
            return Err(BaError::InvalidOption {
                option: "min_lm_diagonal",
                message: "must not exceed max_lm_diagonal".into(),
            });
        }
        if !(self.min_relative_decrease >= 0.0 && self.min_relative_decrease < 1.0) {
            return Err(BaError::InvalidOption {
                option: "min_relative_decrease",
                message: format!("must lie in [0, 1), got {}", self.min_relative_decrease),
            });
        }
        if self.max_num_consecutive_invalid_steps == 0 {
            return Err(BaError::InvalidOption {
                option: "max_num_consecutive_invalid_steps",
                message: "must be ≥ 1".into(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        Options::default().validate().unwrap();
        let bad = Options {
            function_tolerance: -1.0,
            ..Options::default()
        };
        let err = bad.validate().unwrap_err().to_string();
        assert!(err.contains("function_tolerance"), "{err}");
        let bad = Options {
            initial_trust_region_radius: f64::NAN,
            ..Options::default()
        };
        assert!(bad.validate().is_err());
    }
}
