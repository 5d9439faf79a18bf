//! Observation models on top of the engine. Each is a [`crate::Residual`] with its formula,
//! frames and block order in its doc comment.

pub mod bal;
pub mod camera;
pub mod gnss_ins;
pub mod network;
pub mod priors;
pub mod sensor_orientation;
