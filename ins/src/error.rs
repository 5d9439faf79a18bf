//! The error type of `orient-ins`: one public enum, [`InsError`], returned by every public
//! function of the crate (docs/architecture.md, "Errors").
//!
//! A module with a family of failures of its own keeps them in a detail enum next to its code
//! ([`AlignmentError`], [`KalmanError`], [`IntegrationError`], [`CrsError`],
//! [`SamplingError`]); each is attached here by one `#[from]` variant that is
//! `#[error(transparent)]`, so the message (and its source chain) is the detail's, unchanged.
//! Callers match the crate variant, then the detail:
//!
//! ```
//! use orient_ins::{sampling::SamplingError, InsError, Trajectory};
//!
//! let empty = Trajectory::new(orient_ins::Ellipsoid::WGS84, Vec::new(), 1.0).unwrap();
//! match empty.sample_at(10.0) {
//!     Err(InsError::Sampling(SamplingError::OutsideTrajectory { time, .. })) => {
//!         assert_eq!(time, 10.0)
//!     }
//!     other => panic!("{other:?}"),
//! }
//! ```

use thiserror::Error;

pub use crate::alignment::AlignmentError;
pub use crate::crs::CrsError;
pub use crate::integration::IntegrationError;
pub use crate::kalman::KalmanError;
pub use crate::sampling::SamplingError;

/// Why a computation of the navigation core failed: the detail enum of the module that
/// refused, with the values, limits, indices and times involved.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InsError {
    /// Stationary coarse alignment or heading from velocity ([`crate::alignment`]).
    #[error(transparent)]
    Alignment(#[from] AlignmentError),
    /// A generic Kalman filter or RTS step ([`crate::kalman`], [`crate::smoother`]).
    #[error(transparent)]
    Kalman(#[from] KalmanError),
    /// The GNSS/INS forward filter's input or run ([`crate::integration`]).
    #[error(transparent)]
    Integration(#[from] IntegrationError),
    /// A CRS name or user coordinate ([`crate::crs`]).
    #[error(transparent)]
    Crs(#[from] CrsError),
    /// A trajectory's samples or a time to sample it at ([`crate::sampling`]).
    #[error(transparent)]
    Sampling(#[from] SamplingError),
}
