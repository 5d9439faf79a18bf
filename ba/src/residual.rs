//! The one extension point for observations: the [`Residual`] trait.
//!
//! A residual is a cost function `r(x₁, …, x_k) ∈ ℝᵐ` of `k` parameter blocks. It declares its
//! shape (`num_residuals`, `parameter_block_sizes`, checked when the residual is added to a
//! [`crate::Problem`]) and evaluates `r` and, on request, the Jacobians `∂r/∂x_i` with respect to
//! the *ambient* parameters of each block. Weights (square-root information), robust losses and
//! manifolds are applied by the solver around it, so a residual never knows about them.
//!
//! A new observation type is one struct implementing this trait, a doc comment with its formula,
//! frames and block order, and a Jacobian test with [`crate::check_jacobians`].

use crate::error::EvalError;

/// Most parameter blocks a single residual may depend on.
pub const MAX_BLOCKS_PER_RESIDUAL: usize = 16;

/// The Jacobian outputs of one evaluation: for each parameter block, `None` when that Jacobian
/// is not needed (the block is fixed), or a row-major `num_residuals × block_size` slice to fill.
pub type JacobianSlots<'a, 'b> = &'a mut [Option<&'b mut [f64]>];

/// A cost function of a fixed number of parameter blocks (see the module doc).
pub trait Residual: Send + Sync {
    /// m, the length of the residual vector.
    fn num_residuals(&self) -> usize;

    /// The ambient size of each parameter block, in the order the blocks are passed.
    fn parameter_block_sizes(&self) -> &[usize];

    /// Writes `r(x)` into `residuals` (length m) and, when `jacobians` is `Some`, the requested
    /// Jacobians (row-major m × size of block i into slot i when that slot is `Some`).
    ///
    /// Returns an [`EvalError`] when `r` is not defined at `parameters` (never NaN).
    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError>;
}
