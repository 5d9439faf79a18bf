//! Per-chunk scratch buffers of the evaluation (`evaluate.rs`): allocated once in
//! `Engine::new`, one per fixed chunk of residuals, reused every iteration.

use super::layout::Layout;
use crate::error::EvalError;

/// An evaluation failure: the residual block and why.
pub(crate) type Failure = (usize, EvalError);

/// Per-chunk buffers and partial results.
pub(crate) struct ChunkScratch {
    /// Ambient Jacobians of non-Euclidean blocks, before projection.
    pub(super) ambient_jacobian: Vec<f64>,
    /// One whitened Jacobian or residual being formed.
    pub(super) tmp: Vec<f64>,
    /// A residual vector that is not stored (candidate evaluations), and `J δ`.
    pub(super) residual: Vec<f64>,
    pub(super) cost: f64,
    /// `rᵀ J δ` and `|J δ|²` of the chunk.
    pub(super) model: [f64; 2],
    pub(super) failure: Option<Failure>,
}

impl ChunkScratch {
    pub(crate) fn new(layout: &Layout) -> Self {
        let max_tangent_cols = layout
            .residuals
            .iter()
            .map(|r| r.jac.len().max(r.m))
            .max()
            .unwrap_or(0);
        Self {
            ambient_jacobian: vec![0.0; layout.max_ambient_jac_len],
            tmp: vec![0.0; max_tangent_cols],
            residual: vec![0.0; layout.max_m],
            cost: 0.0,
            model: [0.0; 2],
            failure: None,
        }
    }
}
