//! # orient-ba — the sparse least-squares engine of orient
//!
//! One solver for every adjustment in orient (DESIGN.md §2): a [`Problem`] of parameter blocks
//! (on [`Manifold`]s: Euclidean, SO(3) with right perturbation) and residual blocks (each a
//! [`Residual`], with square-root information, an optional [`RobustLoss`] and an observation
//! group), minimised by Levenberg–Marquardt as a trust-region method ([`solve`], configured by
//! [`Options`], reporting a [`Summary`]).
//!
//! Blocks are [`BlockState::Free`] (in the reduced system), [`BlockState::Fixed`], or
//! [`BlockState::Eliminated`] (object points: removed by the Schur complement, recovered by
//! back-substitution). The reduced system is solved by faer's dense or sparse Cholesky; the
//! sparse symbolic analysis is done once per solve.
//!
//! The engine knows nothing about cameras. Observation models live in [`models`].
//!
//! ## Conventions
//!
//! * cost = ½ Σᵢ ρᵢ(|Wᵢ rᵢ|²) with `WᵢᵀWᵢ = Σᵢ⁻¹` (as Ceres).
//! * Jacobians are row-major `m × ambient` per block; the solver applies manifolds.
//! * Every reduction runs over fixed chunks in a fixed order, so results are identical for any
//!   number of threads.

pub mod covariance;
pub mod error;
pub mod gradient_check;
pub mod loss;
pub mod manifold;
pub mod models;
pub mod options;
pub mod problem;
pub mod reliability;
pub mod residual;
pub mod summary;

mod engine;
mod solver;

pub use covariance::{
    constrained_cofactor, covariance, covariance_with_cross, dense_normal_matrix, Covariance,
    DenseIndex,
};
pub use engine::Engine;
pub use error::{BaError, EvalError};
pub use gradient_check::{check_jacobians, JacobianCheck};
pub use loss::RobustLoss;
pub use manifold::{Euclidean, Manifold, So3Quaternion, So3RotationVector, Subset};
pub use options::{LinearSolverType, Options};
pub use problem::{BlockId, BlockState, GroupId, Problem, ResidualBlock, ResidualId};
pub use residual::{JacobianSlots, Residual, MAX_BLOCKS_PER_RESIDUAL};
pub use solver::{solve, solve_with_callback};
pub use summary::{GroupCost, IterationSummary, Outcome, Summary, TerminationReason, Timings};
