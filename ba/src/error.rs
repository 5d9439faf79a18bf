//! The error type of `orient-ba`.

use thiserror::Error;

/// Why a residual could not be evaluated at the given parameters.
///
/// Returned by [`crate::Residual::evaluate`] instead of writing NaN: the solver treats it as
/// an invalid point (a rejected step inside the iteration, a failure at the start).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{0}")]
pub struct EvalError(pub String);

impl EvalError {
    pub fn new(message: impl Into<String>) -> Self {
        Self(message.into())
    }
}

/// Errors of problem construction, option validation and solving.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BaError {
    #[error("parameter block {block}: {message}")]
    ParameterBlock { block: usize, message: String },
    #[error("residual block {residual}: {message}")]
    ResidualBlock { residual: usize, message: String },
    #[error("invalid option `{option}`: {message}")]
    InvalidOption {
        option: &'static str,
        message: String,
    },
    #[error("residual block {residual} cannot be evaluated at the initial parameters: {source}")]
    InitialEvaluation { residual: usize, source: EvalError },
    #[error("linear solver: {0}")]
    LinearSolver(String),
    #[error("not determinable: {0}")]
    RankDeficient(String),
    #[error("invalid covariance: {0}")]
    InvalidCovariance(String),
}
