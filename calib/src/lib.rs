//! # orient-calib — calibration workflows
//!
//! The workflows that turn a set of images of a target range or a survey block into a
//! calibrated camera or a calibrated boresight, on top of the adjustment of `orient-ba` and the
//! geometry of `orient-ins` (DESIGN.md §1–2): target detection and sub-pixel centroiding, range
//! calibration (self-calibrating bundle adjustment of c, xp, yp, K1–K3, P1–P2, B1–B2),
//! boresight and lever-arm calibration (integrated, and the two-step method of seed eq. 8–12),
//! determinability analysis, reports and conversions to other camera conventions.
//!
//! Today the crate holds the first step of every one of them: **initial values when the user
//! has none** — so a range calibration can start from the nominal focal length and a few
//! control points alone:
//!
//! * [`resect`]: space resection of one image from ≥ 4 known points, coplanar (a calibration
//!   sheet) or not — closed-form P3P start, Levenberg–Marquardt refinement;
//! * [`intersect`]: least-squares forward intersection of ≥ 2 rays, with the intersection
//!   angle and the rays the point lies behind;
//! * [`initial_network`]: the bootstrap loop — resect what can be resected, intersect what can
//!   be intersected, repeat — giving poses per image and points per id with their source.
//!
//! These work on *rays*, not on image coordinates: the caller applies its camera model (a
//! frame camera with reduced image coordinates `(x̄, ȳ)` and principal distance `c` gives the
//! direction `(x̄, ȳ, −c)` in the cam frame of DESIGN.md §3), so they serve any camera model.
//! Poses are `rot_cam_from_map` with the projection centre `X0` in map:
//! `p_in_cam = rot_cam_from_map · (point_in_map − X0)`.
//!
//! [`boresight`] is the two-step boresight calibration (seed eq. 8–12) from AT and GPS/INS
//! orientations of the same exposures. [`georef`] is direct georeferencing (seed eq. 7): monoplotting on a height or a DEM, with the
//! ground point's covariance propagated from the GPS/INS and boresight σ.
//!
//! Errors are [`CalibError`], returned by every public function (the image calibration's and
//! the model conversion's detail enums attached to it, see [`error`]); nothing here panics on
//! user data.

pub mod adjustment_tables;
pub mod boresight;
pub mod calibration_output;
pub mod camera_export;
pub mod check_points;
pub mod distortion_curves;
pub mod error;
pub mod georef;
pub mod homography;
pub mod image_calibration;
pub mod init;
pub mod intersection;
pub mod model_conversion;
pub mod project;
pub mod range;
pub mod report;
pub mod resection;
pub mod sensor_orientation;
pub mod snooping;
pub mod target_range;
pub mod targets;
pub mod variance_components;

pub use check_points::{
    evaluate_check_points, CheckPoint, CheckPointOptions, CheckPointResult, CheckPointSummary,
};
pub use error::CalibError;
pub use init::{
    initial_network, InitialNetwork, NetworkOptions, NetworkPoint, Observations, OrientedImage,
    PointSource,
};
pub use intersection::{intersect, Intersection, MIN_INTERSECTION_ANGLE};
pub use range::{bootstrap, Bootstrap};
pub use report::{high_io_correlations, CheckPointLine};
pub use resection::{
    resect, resect_with, CameraPose, Resection, ResectionOptions, MIN_RESECTION_POINTS,
};

#[cfg(test)]
mod test_support;
