//! # orient-ins — the navigation core and the one home of geometry
//!
//! Everything about rotations, frames, the Earth model and geodesy lives here and nowhere else
//! in orient (DESIGN.md §2): the adjustment (`orient-ba`), the calibration workflows and the
//! simulators all call these functions rather than writing their own.
//!
//! Modules, one concept each:
//!
//! * [`rotation`] — SO(3): `Exp`, `Log`, their Jacobians, quaternion rotation with Jacobian,
//!   the nearest rotation (orthogonal Procrustes); [`similarity`] — the similarity fit between
//!   two point sets (Umeyama);
//! * [`euler`] — roll-pitch-heading (seed eq. 3) and ω-φ-κ (seed eq. 12), at the edges only;
//! * [`geodesy`] — ellipsoids, geodetic ↔ ECEF ↔ ENU/NED, radii, normal gravity, Earth and
//!   transport rates; [`tmerc`] — transverse Mercator / UTM; [`crs`] — user coordinates
//!   (geodetic, ECEF, UTM) to and from the local map frame;
//! * [`mechanization`] — strapdown mechanization on increments in NED and its inverse;
//! * [`alignment`] — stationary coarse alignment, heading from GNSS velocity;
//!   [`motion_alignment`] — in-motion alignment of a land vehicle from GNSS course and levelling;
//! * [`trajectory`] — motion plans → truth and ideal IMU increments (the simulator's core);
//! * [`sampling`] — `NavSample` at any time (e.g. camera exposures), the pose at a time offset;
//! * [`kalman`] — the generic prediction, (χ²-gated, Joseph-form) update and RTS smoother;
//! * [`time`] — [`GpsTime`], an epoch in GPS seconds (of week, as the files give it);
//! * [`sensors`] — IMU errors by grade and GNSS fixes for simulation (seeded);
//! * [`error`] — [`InsError`], the one error of every public function here, with the
//!   modules' detail enums attached.
//!
//! * [`error_state`] — the AIMS error state (seed eq. 5, Appendix A): layout, `F`, `Φ`, `Q`;
//! * [`integration`] — the GNSS/INS forward filter (closed loop, lever arm, ZUPT, χ² gate);
//! * [`gate`] — the χ² gate and its re-acquisition after a run of refusals;
//! * [`smoother`] — the RTS smoother over it and the solution at every epoch;
//! * [`zupt`] — stillness detection for automatic zero-velocity updates;
//! * [`nhc`] — non-holonomic constraints of a wheeled vehicle;
//! * [`diagnose`] — IMU–GNSS time offset and mounting yaw of a land-vehicle data set;
//! * [`withheld`] — GNSS outages imposed on a run and a solution's errors at GNSS fixes.
//!
//! ## Conventions
//!
//! * Rotations are *active* and act on column vectors: `p_in_a = rot_a_from_b * p_in_b`.
//! * A rotation vector (angle-axis) `φ` has angle `|φ|` in radians about the unit axis `φ/|φ|`.
//! * `[v]×` is the skew-symmetric matrix with `[v]× w = v × w`.

pub mod alignment;
pub mod crs;
pub mod data_set;
pub mod diagnose;
pub mod error;
pub mod error_state;
pub mod euler;
pub mod gate;
pub mod geodesy;
pub mod integration;
pub mod kalman;
pub mod mechanization;
pub mod motion_alignment;
pub mod nhc;
pub mod processing;
pub mod progress;
pub mod rotation;
pub mod sampling;
pub mod sensors;
pub mod similarity;
pub mod smoother;
pub mod time;
pub mod tmerc;
pub mod trajectory;
pub mod withheld;
pub mod zupt;

pub use alignment::{coarse_alignment, heading_from_velocity, AlignmentError};
pub use crs::{Crs, CrsError};
pub use error::InsError;
pub use euler::{
    omega_phi_kappa_from_rot, roll_pitch_heading_from_rot_nav_from_body, rot_from_omega_phi_kappa,
    rot_nav_from_body_from_roll_pitch_heading,
};
pub use geodesy::{
    rot_ecef_from_enu, rot_ecef_from_ned, rot_ned_from_enu, Ellipsoid, Geodetic, LocalFrame,
};
pub use mechanization::{mechanize, ImuIncrement, NavState};
pub use progress::{Progress, ProgressFn};
pub use rotation::{
    exp_and_left_jacobian_so3, exp_so3, left_jacobian_so3, log_so3, nearest_rotation,
    quaternion_rotate, quaternion_rotate_jacobian, right_jacobian_inv_so3, right_jacobian_so3,
    rot_cam_from_map_looking_at, skew, ARCSEC,
};
pub use sampling::{BodyPose, LocalNavSample, NavSample, SamplingError, Trajectory};
pub use similarity::{fit_similarity, Similarity};
pub use time::GpsTime;
pub use tmerc::{GridPoint, TransverseMercator};
