//! [`solve`]: Levenberg–Marquardt as a trust-region method (Ceres's `TrustRegionMinimizer`
//! with its `LevenbergMarquardtStrategy`).
//!
//! Each iteration solves `(JᵀJ + μD) δ = −g` with `μ = 1/radius` (see
//! [`crate::engine::Engine`]), forms `x⁺ = x ⊞ δ` and its cost, and compares the actual
//! decrease with the decrease of the Gauss–Newton model `L(0) − L(δ) = −(rᵀJδ + ½|Jδ|²)`:
//!
//! * gain ratio ρ = (F(x) − F(x⁺)) / (L(0) − L(δ)) > `min_relative_decrease` → accept,
//!   `radius ← min(max_radius, radius / max(1/3, 1 − (2ρ − 1)³))`, decrease factor ← 2
//!   (Nielsen's update);
//! * otherwise reject, `radius ← radius / factor`, `factor ← 2·factor`;
//! * a step whose linear system is not positive definite or whose model decrease is not
//!   positive is *invalid*: it is rejected the same way, and
//!   `max_num_consecutive_invalid_steps` of them in a row end the solve as a failure.
//!
//! Stopping rules (in the order they are tested each iteration, as in Ceres): iteration limit,
//! trust-region floor, parameter tolerance `|x⁺ − x| ≤ ε_p(|x| + ε_p)`, function tolerance
//! `|F(x) − F(x⁺)| ≤ ε_f F(x)` (the candidate is then not taken), and after an accepted step the
//! gradient tolerance `max|x − (x ⊞ −g)| ≤ ε_g`.
//!
//! Two outcomes that look like convergence are failures: the parameter tolerance met by a step
//! whose model decrease is still more than 0.1 % of the cost and more than rounding (false
//! convergence, see [`FALSE_CONVERGENCE_DECREASE`], [`NEGLIGIBLE_SQUARED_RESIDUAL`]), and a
//! final cost that is not finite. Estimated parameters that no residual constrains at the end (a
//! zero Jacobian column: BAL points behind all their cameras) are named in
//! [`Summary::warnings`]: the rest of the solution stands. A problem whose
//! Jacobian is zero at the start (no residual sees the unknowns) fails at once.

use std::time::Instant;

use crate::engine::Engine;
use crate::error::BaError;
use crate::options::Options;
use crate::problem::Problem;
use crate::summary::{GroupCost, IterationSummary, Summary, TerminationReason, Timings};

/// A step below the parameter tolerance whose Gauss–Newton model still predicts a decrease of
/// more than this fraction of the cost is a false convergence (a failure): the tolerance is
/// relative to `|x|`, which one parameter orders of magnitude off (a point at 1e20) inflates
/// until every real step looks negligible.
const FALSE_CONVERGENCE_DECREASE: f64 = 1e-3;

/// A predicted decrease below this mean squared whitened residual (residuals of 1e-6 σ) is
/// no decrease at all: a problem solved to rounding is not a false convergence.
const NEGLIGIBLE_SQUARED_RESIDUAL: f64 = 1e-12;

/// Minimises the problem's cost from its current parameter values and writes the estimates
/// back into its blocks. Errors are problems with the input (options, an initial point where a
/// residual cannot be evaluated); a solve that runs but does not converge returns `Ok` with
/// the reason in [`Summary::termination`].
pub fn solve(problem: &mut Problem, options: &Options) -> Result<Summary, BaError> {
    solve_with_callback(problem, options, &mut |_| {})
}

/// [`solve`], calling `callback` after iteration 0 and every iteration (for progress output).
pub fn solve_with_callback(
    problem: &mut Problem,
    options: &Options,
    callback: &mut (dyn FnMut(&IterationSummary) + Send),
) -> Result<Summary, BaError> {
    options.validate()?;
    if problem.num_residual_blocks() == 0 {
        return Err(BaError::ResidualBlock {
            residual: 0,
            message: "the problem has no residual blocks".into(),
        });
    }
    let threads = if options.num_threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        options.num_threads
    };
    let pool = thread_pool(threads)?;
    let (summary, x) = pool.install(|| minimize(problem, options, threads, callback))?;
    let mut offset = 0;
    for b in &mut problem.blocks {
        let n = b.values.len();
        b.values.copy_from_slice(&x[offset..offset + n]);
        offset += n;
    }
    Ok(summary)
}

/// The rayon pool of `threads` workers, started on first use and kept for later solves: a
/// small problem (a resection, 6 unknowns) solves in far less time than a pool takes to start.
fn thread_pool(threads: usize) -> Result<std::sync::Arc<rayon::ThreadPool>, BaError> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let mut pools = POOLS
        .get_or_init(|| Mutex::new(HashMap::new()))
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(pool) = pools.get(&threads) {
        return Ok(Arc::clone(pool));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BaError::InvalidOption {
            option: "num_threads",
            message: format!("cannot start {threads} threads: {e}"),
        })?;
    let pool = Arc::new(pool);
    pools.insert(threads, Arc::clone(&pool));
    Ok(pool)
}

fn minimize(
    problem: &Problem,
    options: &Options,
    threads: usize,
    callback: &mut (dyn FnMut(&IterationSummary) + Send),
) -> Result<(Summary, Vec<f64>), BaError> {
    let start = Instant::now();
    let mut timings = Timings::default();
    let mut engine = Engine::new(problem, options.linear_solver, options.dense_schur_max_size)?;
    timings.preprocessing = start.elapsed().as_secs_f64();

    let t = Instant::now();
    let mut cost = engine
        .linearize()
        .map_err(|(residual, source)| BaError::InitialEvaluation { residual, source })?;
    timings.jacobian_evaluation += t.elapsed().as_secs_f64();
    let initial_cost = cost;
    let mut gradient_norm = engine.gradient_max_norm();
    let mut radius = options.initial_trust_region_radius;
    let mut decrease_factor = 2.0;

    let first = IterationSummary {
        iteration: 0,
        cost,
        cost_change: 0.0,
        gradient_max_norm: gradient_norm,
        step_norm: 0.0,
        relative_decrease: 0.0,
        trust_region_radius: radius,
        step_is_successful: true,
        linear_solver_seconds: 0.0,
        iteration_seconds: start.elapsed().as_secs_f64(),
        cumulative_seconds: start.elapsed().as_secs_f64(),
    };
    callback(&first);
    let mut log = IterationLog {
        start,
        iterations: vec![first],
        callback,
    };

    let (mut successful, mut unsuccessful, mut consecutive_invalid) = (0, 0, 0);
    let mut termination = (gradient_norm <= options.gradient_tolerance)
        .then_some(TerminationReason::GradientTolerance);
    if !engine.jtj_diagonal.is_empty() && engine.jtj_diagonal.iter().all(|&d| d == 0.0) {
        termination = Some(TerminationReason::Failure(
            "no residual depends on the estimated parameters (every Jacobian is zero at the \
             start, e.g. every point behind its camera)"
                .into(),
        ));
    }

    while termination.is_none() {
        if successful + unsuccessful >= options.max_num_iterations {
            termination = Some(TerminationReason::MaxIterations);
            break;
        }
        if radius < options.min_trust_region_radius {
            termination = Some(TerminationReason::MinTrustRegionRadius);
            break;
        }
        let iteration_start = Instant::now();
        let mut it = IterationSummary {
            iteration: successful + unsuccessful + 1,
            cost,
            cost_change: 0.0,
            gradient_max_norm: gradient_norm,
            step_norm: 0.0,
            relative_decrease: 0.0,
            trust_region_radius: radius,
            step_is_successful: false,
            linear_solver_seconds: 0.0,
            iteration_seconds: 0.0,
            cumulative_seconds: 0.0,
        };

        // The LM step.
        engine.set_damping(radius, options.min_lm_diagonal, options.max_lm_diagonal);
        let t = Instant::now();
        let mut valid = engine.reduce();
        timings.schur_reduction += t.elapsed().as_secs_f64();
        if valid {
            let t = Instant::now();
            valid = engine.factorize();
            timings.factorization += t.elapsed().as_secs_f64();
        }
        let mut model_cost_change = 0.0;
        if valid {
            let t = Instant::now();
            engine.back_substitute();
            model_cost_change = engine.model_cost_change();
            timings.back_substitution += t.elapsed().as_secs_f64();
            valid = model_cost_change > 0.0 && model_cost_change.is_finite();
        }
        it.linear_solver_seconds = iteration_start.elapsed().as_secs_f64();

        if !valid {
            unsuccessful += 1;
            consecutive_invalid += 1;
            radius /= decrease_factor;
            decrease_factor *= 2.0;
            if consecutive_invalid >= options.max_num_consecutive_invalid_steps {
                termination = Some(TerminationReason::Failure(format!(
                    "{consecutive_invalid} consecutive invalid steps: the damped normal \
                     equations are not positive definite"
                )));
            }
            log.finish(&mut it, radius, iteration_start);
            continue;
        }
        consecutive_invalid = 0;

        it.step_norm = engine.form_candidate();
        let x_norm = engine.x_norm();
        if it.step_norm <= options.parameter_tolerance * (x_norm + options.parameter_tolerance) {
            let material = model_cost_change > FALSE_CONVERGENCE_DECREASE * cost
                && 2.0 * model_cost_change
                    > NEGLIGIBLE_SQUARED_RESIDUAL * engine.layout.num_residuals as f64;
            termination = Some(if material {
                TerminationReason::Failure(format!(
                    "false convergence: the step is below the parameter tolerance relative \
                         to |x| = {x_norm:.3e}, yet it was predicted to reduce the cost by \
                         {:.1} %; a parameter is probably orders of magnitude off",
                    100.0 * model_cost_change / cost
                ))
            } else {
                TerminationReason::ParameterTolerance
            });
            unsuccessful += 1;
            log.finish(&mut it, radius, iteration_start);
            break;
        }

        let t = Instant::now();
        let candidate_cost = engine.candidate_cost().unwrap_or(f64::INFINITY);
        timings.residual_evaluation += t.elapsed().as_secs_f64();
        it.cost_change = cost - candidate_cost;
        if it.cost_change.abs() <= options.function_tolerance * cost {
            termination = Some(TerminationReason::FunctionTolerance);
            unsuccessful += 1;
            log.finish(&mut it, radius, iteration_start);
            break;
        }

        let rho = it.cost_change / model_cost_change;
        it.relative_decrease = rho;
        if rho > options.min_relative_decrease {
            engine.accept_candidate();
            let t = Instant::now();
            cost = match engine.linearize() {
                Ok(c) => c,
                Err((residual, e)) => {
                    termination = Some(TerminationReason::Failure(format!(
                        "residual block {residual} cannot be differentiated at an accepted \
                         point: {e}"
                    )));
                    candidate_cost
                }
            };
            timings.jacobian_evaluation += t.elapsed().as_secs_f64();
            gradient_norm = engine.gradient_max_norm();
            let factor = (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            radius = (radius / factor).min(options.max_trust_region_radius);
            decrease_factor = 2.0;
            successful += 1;
            it.step_is_successful = true;
            it.cost = cost;
            it.gradient_max_norm = gradient_norm;
            if termination.is_none() && gradient_norm <= options.gradient_tolerance {
                termination = Some(TerminationReason::GradientTolerance);
            }
        } else {
            radius /= decrease_factor;
            decrease_factor *= 2.0;
            unsuccessful += 1;
        }
        log.finish(&mut it, radius, iteration_start);
    }

    let group_costs = engine
        .group_costs(problem.num_groups())
        .unwrap_or_else(|_| vec![f64::NAN; problem.num_groups()]);
    let mut groups: Vec<GroupCost> = (0..problem.num_groups())
        .map(|g| GroupCost {
            name: problem.groups[g].clone(),
            num_residual_blocks: 0,
            num_residuals: 0,
            cost: group_costs[g],
        })
        .collect();
    for rb in &problem.residuals {
        let g = &mut groups[rb.group.index()];
        g.num_residual_blocks += 1;
        g.num_residuals += rb.residual.num_residuals();
    }
    timings.total = start.elapsed().as_secs_f64();
    let layout = &engine.layout;
    let mut termination = termination.unwrap_or(TerminationReason::MaxIterations);
    if !cost.is_finite() {
        termination = TerminationReason::Failure(format!("the final cost is {cost}"));
    }
    let warnings: Vec<String> = unconstrained(problem, &engine).into_iter().collect();
    let summary = Summary {
        termination,
        initial_cost,
        final_cost: cost,
        iterations: log.iterations,
        num_successful_steps: successful,
        num_unsuccessful_steps: unsuccessful,
        num_parameter_blocks: problem.num_parameter_blocks(),
        num_parameters: problem.num_parameters(),
        num_effective_parameters: layout.num_tangent,
        num_eliminated_blocks: layout.eliminated_blocks.len(),
        num_reduced_parameters: layout.num_reduced,
        num_residual_blocks: problem.num_residual_blocks(),
        num_residuals: layout.num_residuals,
        linear_solver: engine.linear_solver(),
        num_threads: threads,
        timings,
        groups,
        warnings,
    };
    Ok((summary, std::mem::take(&mut engine.x)))
}

/// Names the estimated parameters no residual constrains at the solution (a zero column of
/// the Jacobian: e.g. a point whose observations are all behind their cameras, zeroed; they
/// keep their start values), or `None` when every one is constrained.
fn unconstrained(problem: &Problem, engine: &Engine) -> Option<String> {
    let layout = &engine.layout;
    let mut names = Vec::new();
    let mut count = 0;
    for (bi, b) in layout.blocks.iter().enumerate() {
        if b.tangent_offset == crate::engine::layout::NONE {
            continue;
        }
        for k in 0..b.tangent {
            if engine.jtj_diagonal[b.tangent_offset + k] == 0.0 {
                count += 1;
                if names.len() < 5 {
                    names.push(problem.tangent_name(crate::problem::BlockId(bi), k));
                }
            }
        }
    }
    (count > 0).then(|| {
        format!(
            "{count} estimated parameter(s) are not constrained by any residual at the solution \
             and keep their start values (every Jacobian entry zero, e.g. a point whose \
             observations are all behind their cameras): {}{}",
            names.join(", "),
            if count > names.len() { ", …" } else { "" }
        )
    })
}

/// The iteration history and the progress callback.
struct IterationLog<'a> {
    start: Instant,
    iterations: Vec<IterationSummary>,
    callback: &'a mut (dyn FnMut(&IterationSummary) + Send),
}

impl IterationLog<'_> {
    /// Completes `it` (radius after the update, timings), reports it and keeps it.
    fn finish(&mut self, it: &mut IterationSummary, radius: f64, iteration_start: Instant) {
        it.trust_region_radius = radius;
        it.iteration_seconds = iteration_start.elapsed().as_secs_f64();
        it.cumulative_seconds = self.start.elapsed().as_secs_f64();
        (self.callback)(it);
        self.iterations.push(it.clone());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::priors::Prior;

    /// `a` must move by 5 while `b` sits at 1e20: the step is below the parameter tolerance
    /// relative to |x| although it would remove the whole cost.
    #[test]
    fn a_negligible_step_that_would_remove_the_cost_is_a_false_convergence() {
        let mut problem = Problem::new();
        let x = problem.add_parameter_block(&[0.0, 1e20]);
        problem
            .add_residual(Prior::new(&[5.0, 1e20]), &[x])
            .unwrap();
        let summary = solve(&mut problem, &Options::default()).unwrap();
        match &summary.termination {
            TerminationReason::Failure(m) => assert!(m.contains("false convergence"), "{m}"),
            t => panic!("{t}"),
        }
    }

    /// Solved to rounding: the parameter tolerance is a convergence.
    #[test]
    fn a_problem_solved_to_rounding_converges() {
        let mut problem = Problem::new();
        let x = problem.add_parameter_block(&[5.0 + 1e-12, 1e20]);
        problem
            .add_residual(Prior::new(&[5.0, 1e20]), &[x])
            .unwrap();
        let summary = solve(&mut problem, &Options::default()).unwrap();
        assert!(
            summary.termination.is_converged(),
            "{}",
            summary.termination
        );
    }
}
