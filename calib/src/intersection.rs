//! Forward intersection: the point closest to ≥ 2 rays in the least-squares sense.
//!
//! A ray is `(X0, d)`: its origin (a projection centre) and its direction, both in map; for
//! an image point, `d = pose.direction_in_map(direction_in_cam)`. The point minimises the sum
//! of squared perpendicular distances, `Σ |(I − u_i u_iᵀ)(X − X0_i)|²` with `u_i = d_i/|d_i|`,
//! whose normal equations `Σ(I − u_i u_iᵀ) · X = Σ(I − u_i u_iᵀ) · X0_i` are solved directly.

use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};

use crate::CalibError;

/// The default smallest acceptable intersection angle: 1° (in radians).
pub const MIN_INTERSECTION_ANGLE: f64 = 1.0 * std::f64::consts::PI / 180.0;

/// The result of an intersection.
#[derive(Debug, Clone, PartialEq)]
pub struct Intersection {
    pub point_in_map: Point3<f64>,
    /// The largest angle between two of the rays taken as lines, in `[0, π/2]` (rad): two rays
    /// meeting head-on are as weak as two parallel ones.
    pub max_angle: f64,
    /// `sqrt(Σ dist_i² / n)`, the RMS perpendicular distance of the point from the rays (map
    /// units).
    pub rms_distance: f64,
    /// The perpendicular distance from each ray, in input order.
    pub distances: Vec<f64>,
    /// The rays the point lies behind (`u_i · (X − X0_i) ≤ 0`), in input order.
    pub behind: Vec<usize>,
    /// `max_angle < MIN_INTERSECTION_ANGLE`: the point is poorly determined along the rays.
    pub weak: bool,
}

/// Least-squares intersection of `rays = [(X0, direction_in_map), …]`.
///
/// Errors: fewer than 2 rays, a non-finite origin or a zero / non-finite direction, or rays
/// so close to parallel (angle below ~2e-6 rad) that the normal matrix is singular. Weak
/// geometry and points behind a ray are reported in the result, not as errors.
pub fn intersect(rays: &[(Point3<f64>, Vector3<f64>)]) -> Result<Intersection, CalibError> {
    let n = rays.len();
    if n < 2 {
        return Err(CalibError::TooFewRays { count: n });
    }
    let mut units = Vec::with_capacity(n);
    for (index, (origin, direction)) in rays.iter().enumerate() {
        let norm = direction.norm();
        if !(norm.is_finite() && norm > 0.0 && origin.coords.iter().all(|c| c.is_finite())) {
            return Err(CalibError::InvalidRay { index });
        }
        units.push(direction / norm);
    }
    // Centred on the mean origin for conditioning.
    let mean = rays.iter().fold(Vector3::zeros(), |s, r| s + r.0.coords) / n as f64;
    let mut normal = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for ((origin, _), u) in rays.iter().zip(&units) {
        let projector = Matrix3::identity() - u * u.transpose();
        normal += projector;
        rhs += projector * (origin.coords - mean);
    }
    let eigen =
        SymmetricEigen::try_new(normal, f64::EPSILON, 1000).ok_or(CalibError::ParallelRays)?;
    let largest = eigen.eigenvalues.max();
    if eigen.eigenvalues.min() <= 1e-12 * largest {
        return Err(CalibError::ParallelRays);
    }
    let v = &eigen.eigenvectors;
    let inverse_eigen = eigen.eigenvalues.map(|l| 1.0 / l);
    let solution = v * Matrix3::from_diagonal(&inverse_eigen) * v.transpose() * rhs;
    let point_in_map = Point3::from(mean + solution);

    let mut distances = Vec::with_capacity(n);
    let mut behind = Vec::new();
    for (index, ((origin, _), u)) in rays.iter().zip(&units).enumerate() {
        let offset = point_in_map - origin;
        distances.push(offset.cross(u).norm());
        let in_front = offset.dot(u) > 0.0;
        if !in_front {
            behind.push(index);
        }
    }
    let mut max_angle: f64 = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            let angle = units[i]
                .cross(&units[j])
                .norm()
                .atan2(units[i].dot(&units[j]).abs());
            max_angle = max_angle.max(angle);
        }
    }
    let rms_distance = (distances.iter().map(|d| d * d).sum::<f64>() / n as f64).sqrt();
    Ok(Intersection {
        point_in_map,
        max_angle,
        rms_distance,
        distances,
        behind,
        weak: max_angle < MIN_INTERSECTION_ANGLE,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::Rng;

    fn rays_to(point: &Point3<f64>, origins: &[Point3<f64>]) -> Vec<(Point3<f64>, Vector3<f64>)> {
        origins.iter().map(|o| (*o, (point - o) * 0.37)).collect()
    }

    #[test]
    fn two_exact_rays() {
        let x = Point3::new(0.3, 0.7, 0.1);
        let rays = rays_to(
            &x,
            &[Point3::new(-1.0, 0.0, 2.0), Point3::new(2.0, 0.5, 1.5)],
        );
        let r = intersect(&rays).unwrap();
        assert!((r.point_in_map - x).norm() < 1e-13);
        assert!(r.rms_distance < 1e-13);
        assert!(r.behind.is_empty() && !r.weak);
        let (a, b) = (rays[0].1.normalize(), rays[1].1.normalize());
        assert!((r.max_angle - a.dot(&b).abs().acos()).abs() < 1e-12);
    }

    #[test]
    fn many_noisy_rays() {
        let mut rng = Rng::new(4);
        let x = Point3::new(0.5, 0.5, 0.0);
        let origins: Vec<_> = (0..12)
            .map(|k| {
                let a = k as f64 * 0.5;
                Point3::new(0.5 + 1.5 * a.cos(), 0.5 + 1.5 * a.sin(), 1.6)
            })
            .collect();
        let sigma = 1e-4;
        let rays: Vec<_> = rays_to(&x, &origins)
            .into_iter()
            .map(|(o, d)| (o, rng.perturb(&d, sigma)))
            .collect();
        let r = intersect(&rays).unwrap();
        // ~2.2 m rays, 1e-4 rad: 0.2 mm per ray, /√12 per coordinate.
        let error = (r.point_in_map - x).norm();
        assert!(error < 5e-4, "error {error:e}");
        assert!(
            r.rms_distance > 1e-4 && r.rms_distance < 5e-4,
            "{}",
            r.rms_distance
        );
        assert!(r.max_angle > 1.0, "{}", r.max_angle);
        assert_eq!(r.distances.len(), 12);
    }

    #[test]
    fn flags_weak_geometry_and_points_behind() {
        let x = Point3::new(0.0, 0.0, 0.0);
        // 0.5° apart at 10 m: weak, but solvable.
        let half = 0.25_f64.to_radians();
        let origins = [
            Point3::new(10.0 * half.sin(), 0.0, 10.0 * half.cos()),
            Point3::new(-10.0 * half.sin(), 0.0, 10.0 * half.cos()),
        ];
        let r = intersect(&rays_to(&x, &origins)).unwrap();
        assert!(r.weak && (r.max_angle.to_degrees() - 0.5).abs() < 1e-9);
        assert!((r.point_in_map - x).norm() < 1e-9);
        // Reversing one ray puts the point behind it.
        let mut rays = rays_to(
            &x,
            &[Point3::new(1.0, 0.0, 1.0), Point3::new(-1.0, 0.0, 1.0)],
        );
        rays[1].1 = -rays[1].1;
        let r = intersect(&rays).unwrap();
        assert_eq!(r.behind, vec![1]);
        // Rays meeting head-on are as weak as parallel ones.
        let opposite = rays_to(
            &x,
            &[Point3::new(0.0, 0.0, 1.0), Point3::new(1e-3, 0.0, -1.0)],
        );
        assert!(intersect(&opposite).unwrap().max_angle < 2e-3);
    }

    #[test]
    fn degenerate_input_is_an_error() {
        let x = Point3::new(0.0, 0.0, 0.0);
        let one = rays_to(&x, &[Point3::new(1.0, 0.0, 1.0)]);
        assert_eq!(intersect(&one), Err(CalibError::TooFewRays { count: 1 }));
        assert_eq!(intersect(&[]), Err(CalibError::TooFewRays { count: 0 }));
        let parallel = vec![
            (Point3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, -1.0)),
            (Point3::new(1.0, 0.0, 1.0), Vector3::new(0.0, 0.0, -2.0)),
        ];
        assert_eq!(intersect(&parallel), Err(CalibError::ParallelRays));
        let mut zero = rays_to(
            &x,
            &[Point3::new(1.0, 0.0, 1.0), Point3::new(0.0, 1.0, 1.0)],
        );
        zero[1].1 = Vector3::zeros();
        assert_eq!(intersect(&zero), Err(CalibError::InvalidRay { index: 1 }));
        zero[1] = (Point3::new(f64::NAN, 0.0, 0.0), Vector3::x());
        assert_eq!(intersect(&zero), Err(CalibError::InvalidRay { index: 1 }));
    }
}
