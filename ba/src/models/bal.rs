//! The BAL ("Bundle Adjustment in the Large", Agarwal et al. 2010) problem and its
//! Snavely camera model, exactly as Ceres's `SnavelyReprojectionError`.
//!
//! Camera block (9 values): angle-axis rotation `φ` (3, `rot_cam_from_world = Exp(φ)`),
//! translation `t` (3), focal length `f`, radial distortion `k1`, `k2`.
//! Point block (3 values): `X` in the world frame.
//!
//! ```text
//! P = Exp(φ) X + t          (camera frame; the camera looks along −z)
//! p = −P / P.z
//! d = 1 + k1 |p|² + k2 |p|⁴
//! predicted = f d p,        residual = predicted − observed   (2 values, pixels)
//! ```
//!
//! **Points behind the camera.** Where `−P.z < ε` (ε = `f64::EPSILON`) the projection is not
//! defined; as in COLMAP's cost function, the residual and its Jacobians are then zero. The
//! rule is re-decided at every evaluation, and the Ceres peer harness (`benches/peers/`)
//! applies the same one.

/// One observation: camera and point index and the measured image coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalObservation {
    pub camera: usize,
    pub point: usize,
    pub x: f64,
    pub y: f64,
}

/// A whole BAL problem as read from a file (see `orient_io::bal`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BalProblem {
    /// `[φx, φy, φz, tx, ty, tz, f, k1, k2]` per camera.
    pub cameras: Vec<[f64; 9]>,
    /// `[X, Y, Z]` per point.
    pub points: Vec<[f64; 3]>,
    pub observations: Vec<BalObservation>,
}
