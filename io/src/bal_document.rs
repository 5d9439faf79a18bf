//! The result document of `orient bal --json` / `orient demo-bal --json`: the solver summary of
//! a BAL problem (costs in pixel² / 2 as Ceres reports them, times in seconds).

use orient_ba::models::bal::BalProblem;
use orient_ba::Summary;
use serde::{Deserialize, Serialize};

/// The document (module doc; keys in `docs/json-schema.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BalDocument {
    /// [`crate::JSON_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// `½ Σ r²` before and after (px²).
    pub initial_cost: f64,
    pub final_cost: f64,
    pub iterations: usize,
    pub successful_iterations: usize,
    /// The termination as an identifier and as a sentence.
    pub termination: String,
    pub termination_message: String,
    pub converged: bool,
    /// What the termination does not say (`Summary::warnings`: parameters no residual
    /// constrains at the solution).
    pub warnings: Vec<String>,
    /// Wall-clock time end to end and of the solve (s).
    pub wall_seconds: f64,
    pub solve_seconds: f64,
    pub num_cameras: usize,
    pub num_points: usize,
    pub num_observations: usize,
    /// Observations with the point behind the camera (residual zeroed).
    pub num_behind_camera: usize,
    pub num_residuals: usize,
    pub num_parameters: usize,
    pub threads: usize,
    pub linear_solver: String,
    pub timings_s: TimingsDocument,
}

/// Where the solve spent its time (s; [`orient_ba::summary::Timings`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimingsDocument {
    pub preprocessing: f64,
    pub residual_evaluation: f64,
    pub jacobian_evaluation: f64,
    pub schur_reduction: f64,
    pub factorization: f64,
    pub back_substitution: f64,
    pub total: f64,
}

impl BalDocument {
    /// The document of `summary` of `problem` (`behind`: observations behind the camera).
    pub fn new(
        problem: &BalProblem,
        summary: &Summary,
        behind: usize,
        wall_seconds: f64,
        solve_seconds: f64,
    ) -> Self {
        let t = &summary.timings;
        BalDocument {
            schema_version: crate::JSON_SCHEMA_VERSION,
            initial_cost: summary.initial_cost,
            final_cost: summary.final_cost,
            iterations: summary.num_iterations(),
            successful_iterations: summary.num_successful_steps,
            termination: summary.termination.name().to_string(),
            termination_message: summary.termination.to_string(),
            converged: summary.termination.is_converged(),
            warnings: summary.warnings.clone(),
            wall_seconds,
            solve_seconds,
            num_cameras: problem.cameras.len(),
            num_points: problem.points.len(),
            num_observations: problem.observations.len(),
            num_behind_camera: behind,
            num_residuals: summary.num_residuals,
            num_parameters: summary.num_parameters,
            threads: summary.num_threads,
            linear_solver: summary.linear_solver.name().to_string(),
            timings_s: TimingsDocument {
                preprocessing: t.preprocessing,
                residual_evaluation: t.residual_evaluation,
                jacobian_evaluation: t.jacobian_evaluation,
                schur_reduction: t.schur_reduction,
                factorization: t.factorization,
                back_substitution: t.back_substitution,
                total: t.total,
            },
        }
    }
}
