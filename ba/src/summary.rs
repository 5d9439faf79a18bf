//! [`Summary`]: what a solve did — termination reason, cost history, timings, reports.

use std::fmt::Write;

use crate::options::LinearSolverType;

/// Why the solver stopped. Only [`TerminationReason::Failure`] means no usable result; hitting
/// the iteration limit is a normal outcome, reported as such.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TerminationReason {
    /// `|Δcost| ≤ function_tolerance · cost`.
    FunctionTolerance,
    /// `max |x − (x ⊞ −g)| ≤ gradient_tolerance`.
    GradientTolerance,
    /// `|Δx| ≤ parameter_tolerance · (|x| + parameter_tolerance)`.
    ParameterTolerance,
    /// The trust region shrank below `min_trust_region_radius`: no step decreases the cost.
    MinTrustRegionRadius,
    /// `max_num_iterations` reached before convergence.
    MaxIterations,
    /// The problem could not be solved (e.g. every step failed); the message says why.
    Failure(String),
}

/// What a termination means for the result (the CLI maps it to its exit code).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// A tolerance was met: the estimates are the solution.
    Converged,
    /// The iteration limit stopped the solve: the estimates are the last accepted point,
    /// not a solution.
    NoConvergence,
    /// No usable result (every step failed, a non-finite cost, a false convergence).
    Failure,
}

impl Outcome {
    /// `CONVERGENCE`, `NO_CONVERGENCE` or `FAILURE`, as the reports print it.
    pub fn label(self) -> &'static str {
        match self {
            Outcome::Converged => "CONVERGENCE",
            Outcome::NoConvergence => "NO_CONVERGENCE",
            Outcome::Failure => "FAILURE",
        }
    }
}

impl TerminationReason {
    /// What the termination means for the result.
    pub fn outcome(&self) -> Outcome {
        match self {
            Self::MaxIterations => Outcome::NoConvergence,
            Self::Failure(_) => Outcome::Failure,
            _ => Outcome::Converged,
        }
    }

    /// True for the three tolerance criteria and the trust-region floor.
    pub fn is_converged(&self) -> bool {
        matches!(
            self,
            Self::FunctionTolerance
                | Self::GradientTolerance
                | Self::ParameterTolerance
                | Self::MinTrustRegionRadius
        )
    }

    /// Short machine-readable name (used in `--json`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::FunctionTolerance => "function_tolerance",
            Self::GradientTolerance => "gradient_tolerance",
            Self::ParameterTolerance => "parameter_tolerance",
            Self::MinTrustRegionRadius => "min_trust_region_radius",
            Self::MaxIterations => "max_iterations",
            Self::Failure(_) => "failure",
        }
    }
}

impl std::fmt::Display for TerminationReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::FunctionTolerance => write!(f, "CONVERGENCE (function tolerance reached)"),
            Self::GradientTolerance => write!(f, "CONVERGENCE (gradient tolerance reached)"),
            Self::ParameterTolerance => write!(f, "CONVERGENCE (parameter tolerance reached)"),
            Self::MinTrustRegionRadius => {
                write!(f, "CONVERGENCE (minimum trust region radius reached)")
            }
            Self::MaxIterations => write!(f, "NO_CONVERGENCE (maximum number of iterations)"),
            Self::Failure(m) => write!(f, "FAILURE ({m})"),
        }
    }
}

/// One line of the iteration log (Ceres's `IterationSummary`). Iteration 0 is the start.
#[derive(Debug, Clone, PartialEq)]
pub struct IterationSummary {
    pub iteration: usize,
    /// ½Σρ at the current (accepted) point after this iteration.
    pub cost: f64,
    /// Cost before minus cost of the candidate (negative for a rejected uphill step).
    pub cost_change: f64,
    /// `max |x − (x ⊞ −g)|` at the current point.
    pub gradient_max_norm: f64,
    /// `|x ⊞ δ − x|` of the step tried.
    pub step_norm: f64,
    /// Gain ratio: actual over predicted cost decrease.
    pub relative_decrease: f64,
    /// Radius after this iteration's update.
    pub trust_region_radius: f64,
    pub step_is_successful: bool,
    /// Seconds spent in the linear solve (Schur reduction, factorisation, back-substitution).
    pub linear_solver_seconds: f64,
    pub iteration_seconds: f64,
    pub cumulative_seconds: f64,
}

/// Wall-clock seconds spent in each part of the solve.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// Building the internal layout and the symbolic factorisation.
    pub preprocessing: f64,
    /// Residual-only evaluations (candidate points).
    pub residual_evaluation: f64,
    /// Residual + Jacobian evaluations, including gradient and diagonal.
    pub jacobian_evaluation: f64,
    /// Forming the reduced camera system.
    pub schur_reduction: f64,
    /// Numeric Cholesky of the reduced system.
    pub factorization: f64,
    /// Reduced solve and recovery of the eliminated blocks.
    pub back_substitution: f64,
    pub total: f64,
}

/// Cost of one observation group at the solution.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupCost {
    pub name: String,
    pub num_residual_blocks: usize,
    pub num_residuals: usize,
    /// ½Σρ over the group's residuals.
    pub cost: f64,
}

/// Everything about one solve (Ceres's `Solver::Summary`).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub termination: TerminationReason,
    pub initial_cost: f64,
    pub final_cost: f64,
    /// Iteration 0 (the start) and every step tried, accepted or not.
    pub iterations: Vec<IterationSummary>,
    pub num_successful_steps: usize,
    pub num_unsuccessful_steps: usize,
    pub num_parameter_blocks: usize,
    /// Σ ambient sizes of all blocks.
    pub num_parameters: usize,
    /// Σ tangent sizes of the estimated (free and eliminated) blocks.
    pub num_effective_parameters: usize,
    pub num_eliminated_blocks: usize,
    /// Unknowns of the reduced (camera) system.
    pub num_reduced_parameters: usize,
    pub num_residual_blocks: usize,
    pub num_residuals: usize,
    /// The linear solver actually used (never `Auto`).
    pub linear_solver: LinearSolverType,
    pub num_threads: usize,
    pub timings: Timings,
    pub groups: Vec<GroupCost>,
    /// What the result holds that the termination does not say (e.g. parameters no residual
    /// constrains at the solution), one sentence each.
    pub warnings: Vec<String>,
}

impl Summary {
    /// Steps tried: accepted plus rejected (Ceres's "Iterations" in its reports).
    pub fn num_iterations(&self) -> usize {
        self.num_successful_steps + self.num_unsuccessful_steps
    }

    /// One line, as Ceres's `BriefReport`.
    pub fn brief_report(&self) -> String {
        format!(
            "orient-ba: iterations {}, initial cost {}, final cost {}, termination {}",
            self.num_iterations(),
            sci(self.initial_cost, 6),
            sci(self.final_cost, 6),
            self.termination
        )
    }

    /// The header of the iteration log printed by [`Summary::iteration_line`].
    pub fn iteration_header() -> String {
        format!(
            "{:>4} {:>12} {:>10} {:>10} {:>10} {:>9} {:>9} {:>8} {:>10} {:>10}",
            "iter",
            "cost",
            "cost_change",
            "|gradient|",
            "|step|",
            "tr_ratio",
            "tr_radius",
            "ls_time",
            "iter_time",
            "total_time"
        )
    }

    /// A Ceres-style progress line for one iteration.
    pub fn iteration_line(it: &IterationSummary) -> String {
        format!(
            "{:4} {:>12} {:>10} {:>10} {:>10} {:>9} {:>9} {:>8} {:>10} {:>10}{}",
            it.iteration,
            sci(it.cost, 6),
            sci(it.cost_change, 2),
            sci(it.gradient_max_norm, 2),
            sci(it.step_norm, 2),
            sci(it.relative_decrease, 2),
            sci(it.trust_region_radius, 2),
            sci(it.linear_solver_seconds, 2),
            sci(it.iteration_seconds, 2),
            sci(it.cumulative_seconds, 2),
            if it.iteration > 0 && !it.step_is_successful {
                "  (rejected)"
            } else {
                ""
            }
        )
    }

    /// A multi-line report: problem size, solver, costs, timings, termination (Ceres's
    /// `FullReport`).
    pub fn full_report(&self) -> String {
        let mut s = String::new();
        let t = &self.timings;
        let _ = writeln!(s, "Solver Summary (orient-ba)");
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "{:<36}{:>12}",
            "Parameter blocks", self.num_parameter_blocks
        );
        let _ = writeln!(s, "{:<36}{:>12}", "Parameters", self.num_parameters);
        let _ = writeln!(
            s,
            "{:<36}{:>12}",
            "Effective parameters", self.num_effective_parameters
        );
        let _ = writeln!(
            s,
            "{:<36}{:>12}",
            "Eliminated blocks", self.num_eliminated_blocks
        );
        let _ = writeln!(
            s,
            "{:<36}{:>12}",
            "Reduced system size", self.num_reduced_parameters
        );
        let _ = writeln!(
            s,
            "{:<36}{:>12}",
            "Residual blocks", self.num_residual_blocks
        );
        let _ = writeln!(s, "{:<36}{:>12}", "Residuals", self.num_residuals);
        let _ = writeln!(s);
        let _ = writeln!(s, "{:<36}{:>12}", "Minimizer", "LEVENBERG_MARQUARDT");
        let _ = writeln!(
            s,
            "{:<36}{:>12}",
            "Linear solver",
            self.linear_solver.name()
        );
        let _ = writeln!(s, "{:<36}{:>12}", "Threads", self.num_threads);
        let _ = writeln!(s);
        let _ = writeln!(s, "{:<36}{:>12}", "Initial cost", sci(self.initial_cost, 6));
        let _ = writeln!(s, "{:<36}{:>12}", "Final cost", sci(self.final_cost, 6));
        let _ = writeln!(
            s,
            "{:<36}{:>12}",
            "Change",
            sci(self.initial_cost - self.final_cost, 6)
        );
        if self.groups.len() > 1 {
            for g in &self.groups {
                let _ = writeln!(
                    s,
                    "  group {:<28}{:>12}  ({} residual blocks)",
                    g.name,
                    sci(g.cost, 6),
                    g.num_residual_blocks
                );
            }
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "{:<36}{:>12}",
            "Successful steps", self.num_successful_steps
        );
        let _ = writeln!(
            s,
            "{:<36}{:>12}",
            "Unsuccessful steps", self.num_unsuccessful_steps
        );
        let _ = writeln!(s);
        let _ = writeln!(s, "Time (in seconds):");
        let _ = writeln!(s, "{:<36}{:>12.4}", "  Preprocessing", t.preprocessing);
        let _ = writeln!(
            s,
            "{:<36}{:>12.4}",
            "  Residual evaluation", t.residual_evaluation
        );
        let _ = writeln!(
            s,
            "{:<36}{:>12.4}",
            "  Jacobian evaluation", t.jacobian_evaluation
        );
        let _ = writeln!(s, "{:<36}{:>12.4}", "  Schur reduction", t.schur_reduction);
        let _ = writeln!(s, "{:<36}{:>12.4}", "  Factorization", t.factorization);
        let _ = writeln!(
            s,
            "{:<36}{:>12.4}",
            "  Back-substitution", t.back_substitution
        );
        let _ = writeln!(s, "{:<36}{:>12.4}", "Total", t.total);
        let _ = writeln!(s);
        let _ = writeln!(s, "Termination: {}", self.termination);
        for w in &self.warnings {
            let _ = writeln!(s, "Warning: {w}");
        }
        s
    }
}

/// `v` in C's `%.{digits}e` form (`8.508021e+05`), as Ceres prints.
pub fn sci(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$e}");
    match s.split_once('e') {
        Some((mantissa, exp)) => {
            let (sign, digits) = match exp.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', exp),
            };
            format!("{mantissa}e{sign}{digits:0>2}")
        }
        None => s, // inf, NaN
    }
}

#[cfg(test)]
mod tests {
    use super::sci;

    #[test]
    fn scientific_format_as_c() {
        assert_eq!(sci(850802.1, 6), "8.508021e+05");
        assert_eq!(sci(0.000123, 2), "1.23e-04");
        assert_eq!(sci(0.0, 2), "0.00e+00");
        assert_eq!(sci(-1.5e100, 1), "-1.5e+100");
        assert_eq!(sci(f64::INFINITY, 2), "inf");
    }
}
