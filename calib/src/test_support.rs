//! Synthetic geometry for the unit tests: look-at poses, seeded noise.

use nalgebra::{Matrix3, Point3, Vector3};
use orient_ins::rot_cam_from_map_looking_at;

use crate::CameraPose;

/// A camera at `centre` whose axis (−z) points at `target`, rolled by `roll` (rad) about it.
pub fn look_at(centre: Point3<f64>, target: Point3<f64>, roll: f64) -> CameraPose {
    let z = (centre - target).normalize(); // towards the viewer
    let up = if z.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::y()
    };
    let rot = rot_cam_from_map_looking_at(&centre.coords, &target.coords, &up, roll)
        .expect("test poses are not on their target");
    CameraPose::new(rot, centre)
}

/// Frame-camera directions `(x̄, ȳ, −c)` of the points (c = 7.5).
pub fn directions(pose: &CameraPose, points: &[Point3<f64>]) -> Vec<Vector3<f64>> {
    points
        .iter()
        .map(|x| {
            let p = pose.point_in_cam(x);
            p * (7.5 / -p.z)
        })
        .collect()
}

/// The rotation angle between two rotations (rad).
pub fn rotation_error(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    orient_ins::log_so3(&(a * b.transpose())).norm()
}

/// A small seeded generator (xorshift64*) with normal deviates (Box–Muller).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        (bits as f64 + 0.5) / (1u64 << 53) as f64
    }

    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// `d/|d| + σ·n`, n standard normal per component.
    pub fn perturb(&mut self, d: &Vector3<f64>, sigma: f64) -> Vector3<f64> {
        d.normalize() + Vector3::new(self.normal(), self.normal(), self.normal()) * sigma
    }
}
