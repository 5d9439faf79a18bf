//! A BAL-style scene: cameras on a ring looking at a cloud of points, with Snavely cameras
//! (angle-axis, translation, f, k1, k2), noisy observations and perturbed initial values.
//!
//! Camera i sits at `C_i` on a circle of radius `ring_radius` around the cloud, at a height
//! that alternates between ±`ring_radius/4`, and looks at the cloud centre: its rotation
//! `rot_cam_from_world` has rows x (right), y (up), z (from the centre towards the camera), so
//! the centre has depth `P.z < 0` as the Snavely model requires. `t = −R C`.

use nalgebra::Vector3;
use orient_ba::models::bal::{snavely_project, BalObservation, BalProblem};
use orient_ins::{exp_so3, log_so3, rot_cam_from_map_looking_at};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct BalSceneSpec {
    pub num_cameras: usize,
    pub num_points: usize,
    /// Points uniform in a cube of this half-size around the origin.
    pub cloud_half_size: f64,
    pub ring_radius: f64,
    /// True focal length (px) and distortion.
    pub focal_px: f64,
    pub k1: f64,
    pub k2: f64,
    /// Half-size of the image (px): points projecting outside are not observed.
    pub image_half_size_px: f64,
    /// Probability that a point inside the image is observed.
    pub visibility: f64,
    /// σ of the observation noise (px).
    pub noise_px: f64,
    /// σ of the perturbation of the initial values: rotation (rad), position, point (world
    /// units), relative focal length.
    pub perturb_rotation: f64,
    pub perturb_position: f64,
    pub perturb_point: f64,
    pub perturb_focal: f64,
    pub seed: u64,
}

impl Default for BalSceneSpec {
    fn default() -> Self {
        Self {
            num_cameras: 24,
            num_points: 2000,
            cloud_half_size: 1.0,
            ring_radius: 6.0,
            focal_px: 600.0,
            k1: -0.08,
            k2: 0.02,
            image_half_size_px: 500.0,
            visibility: 0.5,
            noise_px: 0.5,
            perturb_rotation: 0.002,
            perturb_position: 0.02,
            perturb_point: 0.02,
            perturb_focal: 0.01,
            seed: 20261213,
        }
    }
}

/// A generated scene: the perturbed problem to solve, and the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct BalScene {
    /// Observations with noise; cameras and points perturbed, distortion starting at 0.
    pub problem: BalProblem,
    /// True cameras and points (observations without noise).
    pub truth: BalProblem,
    pub noise_px: f64,
    pub seed: u64,
}

impl BalSceneSpec {
    /// The scene for this spec (deterministic in `seed`).
    pub fn generate(&self) -> BalScene {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let unit = Normal::new(0.0, 1.0).expect("σ = 1 is valid");
        let gauss = |rng: &mut ChaCha8Rng, s: f64| s * unit.sample(rng);

        let mut cameras = Vec::with_capacity(self.num_cameras);
        for i in 0..self.num_cameras {
            let a = std::f64::consts::TAU * i as f64 / self.num_cameras as f64;
            let h = if i % 2 == 0 { 0.25 } else { -0.25 } * self.ring_radius;
            let centre = Vector3::new(self.ring_radius * a.cos(), self.ring_radius * a.sin(), h);
            let rot = rot_cam_from_map_looking_at(&centre, &Vector3::zeros(), &Vector3::z(), 0.0)
                .expect("ring cameras are never vertical above the centre");
            let phi = log_so3(&rot);
            let t = -rot * centre;
            cameras.push([
                phi.x,
                phi.y,
                phi.z,
                t.x,
                t.y,
                t.z,
                self.focal_px,
                self.k1,
                self.k2,
            ]);
        }
        let points: Vec<[f64; 3]> = (0..self.num_points)
            .map(|_| {
                let s = self.cloud_half_size;
                [
                    rng.random_range(-s..s),
                    rng.random_range(-s..s),
                    rng.random_range(-s..s),
                ]
            })
            .collect();

        let mut observations = Vec::new();
        let mut true_observations = Vec::new();
        for (pi, x) in points.iter().enumerate() {
            for (ci, cam) in cameras.iter().enumerate() {
                let Some(uv) = snavely_project(cam, x) else {
                    continue;
                };
                let visible = rng.random::<f64>() < self.visibility;
                let noise = [
                    gauss(&mut rng, self.noise_px),
                    gauss(&mut rng, self.noise_px),
                ];
                if !visible || uv[0].abs() > self.image_half_size_px {
                    continue;
                }
                if uv[1].abs() > self.image_half_size_px {
                    continue;
                }
                true_observations.push(BalObservation {
                    camera: ci,
                    point: pi,
                    x: uv[0],
                    y: uv[1],
                });
                observations.push(BalObservation {
                    camera: ci,
                    point: pi,
                    x: uv[0] + noise[0],
                    y: uv[1] + noise[1],
                });
            }
        }

        let perturbed_cameras = cameras
            .iter()
            .map(|c| {
                let d = Vector3::new(
                    gauss(&mut rng, self.perturb_rotation),
                    gauss(&mut rng, self.perturb_rotation),
                    gauss(&mut rng, self.perturb_rotation),
                );
                let phi = log_so3(&(exp_so3(&Vector3::new(c[0], c[1], c[2])) * exp_so3(&d)));
                [
                    phi.x,
                    phi.y,
                    phi.z,
                    c[3] + gauss(&mut rng, self.perturb_position),
                    c[4] + gauss(&mut rng, self.perturb_position),
                    c[5] + gauss(&mut rng, self.perturb_position),
                    c[6] * (1.0 + gauss(&mut rng, self.perturb_focal)),
                    0.0,
                    0.0,
                ]
            })
            .collect();
        let perturbed_points = points
            .iter()
            .map(|p| {
                [
                    p[0] + gauss(&mut rng, self.perturb_point),
                    p[1] + gauss(&mut rng, self.perturb_point),
                    p[2] + gauss(&mut rng, self.perturb_point),
                ]
            })
            .collect();

        BalScene {
            problem: BalProblem {
                cameras: perturbed_cameras,
                points: perturbed_points,
                observations,
            },
            truth: BalProblem {
                cameras,
                points,
                observations: true_observations,
            },
            noise_px: self.noise_px,
            seed: self.seed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_scene_and_every_point_is_seen_twice_or_more() {
        let spec = BalSceneSpec {
            num_points: 200,
            ..BalSceneSpec::default()
        };
        let a = spec.generate();
        assert_eq!(a, spec.generate());
        let mut seen = vec![0; 200];
        for o in &a.problem.observations {
            seen[o.point] += 1;
        }
        assert!(seen.iter().all(|&n| n >= 2), "{seen:?}");
        assert_eq!(a.problem.num_behind_camera(), 0);
    }
}
