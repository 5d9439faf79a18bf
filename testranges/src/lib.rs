//! # orient-testranges — synthetic truth for every job of orient
//!
//! Generators of scenes whose truth is known, so the adjustment, the calibration and the
//! navigation core can be tested end to end (DESIGN.md §2): calibration ranges, airborne blocks
//! and land mobile-mapping runs grow here with their issues. Every generator takes a seed and
//! gives the same scene for the same seed on every machine and thread count.
//!
//! Today: [`bal_scene`], a BAL-style scene (Snavely cameras around a point cloud) for the
//! solver tests and `orient demo-bal`; [`aims`], the seed's AIMS airborne block (and the
//! boresight calibration flights) flown through the navigation core (simulated IMU + GNSS →
//! filter and smoother → the trajectory at every exposure) with a true boresight, offset, lever
//! arm, time offset and GNSS strip shifts, and [`aims_network`], its adjustment networks;
//! [`mobile_mapping`], a land van with a stereo pair (2 m base, façades at 5–20 m), a
//! calibration range and a survey circuit with GNSS outages.
//! [`target_range`]: the indoor 3D calibration range (~300 retro targets, a third ring-coded),
//! the BigShot and a small-format camera, convergent networks with rolled images; [`render`]:
//! 8- and 16-bit images of it through the true camera model, with the truth of every target.

pub mod aims;
pub mod aims_network;
pub mod aims_user_data;
pub mod bal_scene;
pub mod circle_grid;
pub mod demo;
pub mod ins_simulation;
pub mod mobile_mapping;
pub mod render;
pub mod target_range;
