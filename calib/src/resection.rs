//! Space resection: the pose of one camera from ≥ 4 known object points and their image rays.
//!
//! The input is purely geometric — one *direction in the cam frame* per point — so the camera
//! model stays with the caller: for the photogrammetric model of DESIGN.md §3 the caller
//! corrects distortion and passes `d = (x̄, ȳ, −c)` (reduced image coordinates and principal
//! distance, any common unit); a fisheye or panoramic camera passes its own unit rays.
//!
//! Pose: `p = R · (X − X0)` with `R = rot_cam_from_map` and `X0 = centre_in_map`, the cam frame
//! of DESIGN.md §3 (x right, y up, z towards the viewer; a point in front of a frame camera has
//! `p_z < 0`). "In front" is judged along each ray: the point must satisfy `d · p > 0`, which for
//! a frame camera and a sane residual is the same as `p_z < 0`.
//!
//! # Algorithm
//!
//! 1. **Closed-form start: P3P (Grunert 1841, as reviewed by Haralick et al., IJCV 1994).**
//!    For a triple of points the three ray lengths `s1, s2, s3` satisfy the law of cosines
//!    `s_i² + s_j² − 2 s_i s_j cos θ_ij = |X_i − X_j|²`; with `u = s2/s1, v = s3/s1` this is a
//!    quartic in `v`. Its real roots (companion matrix, Newton-polished) give up to four
//!    candidate sets of lengths (polished once more by Newton on the three equations), hence
//!    camera-frame points, and the pose follows from an absolute orientation (Kabsch/Horn,
//!    SVD). P3P is used because it is minimal and indifferent to the point layout: it works for
//!    coplanar points (a calibration sheet) and for 3D points alike, needs only 4 points where a
//!    3D DLT needs 6, involves no homography decomposition, and — since it solves for positive
//!    ray lengths — never produces the mirrored "behind the camera" solution.
//! 2. **Choice.** Up to 20 triples are tried (all of them for ≤ 6 points, otherwise the triples
//!    among 6 rays spread over the field of view); every candidate is scored with all points by
//!    a truncated sum of squared residuals; candidates that put a point behind its ray are
//!    discarded.
//! 3. **Refinement.** The best few distinct candidates are refined by least squares over the 6
//!    pose parameters with `orient_ba`'s Levenberg–Marquardt (one `RayResidual` per point,
//!    `R` a unit quaternion with right perturbation, `X0` in coordinates centred on the points
//!    and divided by their spread); the lowest final cost wins. Running out of iterations is a
//!    termination reason ([`Resection::termination`]), not an error.
//!
//! # Residual
//!
//! The residual of a point is the gnomonic projection of the predicted ray `p` onto the
//! tangent plane of the observed unit ray `u`: `r = Bᵀp / (uᵀp)` with `B` an orthonormal basis
//! of `u⊥`. Its length is `tan θ`, θ the angle between the two rays, so it is the angle in
//! radians to within θ³/3, and at the principal point of a frame camera it is exactly the
//! normalized image error (`mm / c`). The caller scales by `c` for an image-plane figure.

use std::sync::Arc;

use nalgebra::{DMatrix, Matrix2x3, Matrix3, Point3, Quaternion, UnitQuaternion, Vector2, Vector3};
use orient_ba::{
    BaError, EvalError, JacobianSlots, Options, Residual, So3Quaternion, Summary, TerminationReason,
};
use orient_ins::{log_so3, nearest_rotation, quaternion_rotate, quaternion_rotate_jacobian};

use crate::CalibError;

/// The minimum number of point correspondences of a resection.
pub const MIN_RESECTION_POINTS: usize = 4;

/// Candidates refined by Levenberg–Marquardt (the best distinct ones after scoring).
const MAX_REFINED_CANDIDATES: usize = 4;

/// Triples are drawn from at most this many spread rays (C(6, 3) = 20 triples).
const SPREAD_RAYS: usize = 6;

/// The squared residual at which the candidate score saturates (tan² 45°).
const SCORE_CAP: f64 = 1.0;

/// The exterior orientation of a camera: `p_in_cam = rot_cam_from_map · (point_in_map − X0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// `R`, the rotation from map to cam (rows: the cam axes in map).
    pub rot_cam_from_map: Matrix3<f64>,
    /// `X0`, the projection centre in map.
    pub centre_in_map: Point3<f64>,
}

impl CameraPose {
    pub fn new(rot_cam_from_map: Matrix3<f64>, centre_in_map: Point3<f64>) -> Self {
        Self {
            rot_cam_from_map,
            centre_in_map,
        }
    }

    /// `p = R · (X − X0)`, a map point in the cam frame.
    pub fn point_in_cam(&self, point_in_map: &Point3<f64>) -> Vector3<f64> {
        self.rot_cam_from_map * (point_in_map - self.centre_in_map)
    }

    /// `Rᵀ · d`, a cam-frame direction in map (the ray of an image point).
    pub fn direction_in_map(&self, direction_in_cam: &Vector3<f64>) -> Vector3<f64> {
        self.rot_cam_from_map.transpose() * direction_in_cam
    }

    /// `R` as a unit quaternion.
    pub fn rot_cam_from_map_quaternion(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_matrix(&self.rot_cam_from_map)
    }
}

/// Options of [`resect_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResectionOptions {
    /// Levenberg–Marquardt iterations (steps tried) per candidate; running out of them is not
    /// an error but [`Resection::termination`] `MaxIterations` (the pose reached is returned).
    pub max_iterations: usize,
}

impl Default for ResectionOptions {
    fn default() -> Self {
        Self { max_iterations: 50 }
    }
}

/// The result of a resection.
#[derive(Debug, Clone, PartialEq)]
pub struct Resection {
    pub pose: CameraPose,
    /// `sqrt(Σ|r_i|² / n)`: the RMS tangent-plane residual (≈ rad; × c gives ≈ mm).
    pub rms: f64,
    /// `|r_i| = tan θ_i` per point, in input order.
    pub residuals: Vec<f64>,
    /// Levenberg–Marquardt iterations (steps tried) of the winning candidate.
    pub iterations: usize,
    /// Why the refinement of the winning candidate stopped (a tolerance, or the iteration
    /// limit: [`TerminationReason::is_converged`] tells).
    pub termination: TerminationReason,
}

/// [`resect_with`] with the default options.
pub fn resect(
    points_in_map: &[Point3<f64>],
    directions_in_cam: &[Vector3<f64>],
) -> Result<Resection, CalibError> {
    resect_with(
        points_in_map,
        directions_in_cam,
        &ResectionOptions::default(),
    )
}

/// Space resection from `n ≥ 4` correspondences `point_in_map[i] ↔ direction_in_cam[i]`.
///
/// The directions need not be normalized. Errors: fewer than 4 points, mismatched lengths,
/// non-finite data, zero directions, collinear (or coincident) points, parallel or coplanar
/// rays, no closed-form candidate, every candidate with points behind the camera, or a
/// refinement that does not converge.
///
/// ```
/// use nalgebra::{Matrix3, Point3, Vector3};
/// use orient_calib::{resect, CameraPose};
///
/// // A nadir camera 3 m above a 1 m sheet (cam x = map x, cam y = map y, looking down −z).
/// let truth = CameraPose::new(Matrix3::identity(), Point3::new(0.4, 0.6, 3.0));
/// let sheet = [[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0, 0.0]].map(|[x, y]| Point3::new(x, y, 0.0));
/// let c = 7.5; // mm
/// let image_rays: Vec<Vector3<f64>> = sheet
///     .iter()
///     .map(|x| {
///         let p = truth.point_in_cam(x);
///         Vector3::new(-c * p.x / p.z, -c * p.y / p.z, -c) // (x̄, ȳ, −c)
///     })
///     .collect();
/// let r = resect(&sheet, &image_rays).unwrap();
/// assert!((r.pose.centre_in_map - truth.centre_in_map).norm() < 1e-9);
/// assert!(r.rms < 1e-12);
/// ```
pub fn resect_with(
    points_in_map: &[Point3<f64>],
    directions_in_cam: &[Vector3<f64>],
    options: &ResectionOptions,
) -> Result<Resection, CalibError> {
    let n = points_in_map.len();
    if directions_in_cam.len() != n {
        return Err(CalibError::LengthMismatch {
            points: n,
            directions: directions_in_cam.len(),
        });
    }
    if n < MIN_RESECTION_POINTS {
        return Err(CalibError::TooFewPoints {
            count: n,
            required: MIN_RESECTION_POINTS,
        });
    }
    if let Some(index) = points_in_map
        .iter()
        .position(|x| !x.coords.iter().all(|c| c.is_finite()))
    {
        return Err(CalibError::NonFinitePoint { index });
    }
    let mut rays = Vec::with_capacity(n);
    for (index, d) in directions_in_cam.iter().enumerate() {
        let norm = d.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(CalibError::InvalidDirection { index });
        }
        rays.push(d / norm);
    }
    let scale = point_spread(points_in_map)?;
    check_ray_spread(&rays)?;
    let problem = Rays {
        points: points_in_map,
        rays: &rays,
        bases: rays.iter().map(tangent_basis).collect(),
        scale,
    };

    // Closed-form candidates, scored with all points.
    let mut candidates: Vec<(f64, usize, CameraPose)> = Vec::new();
    for [i, j, k] in candidate_triples(points_in_map, &rays) {
        let x = [&points_in_map[i], &points_in_map[j], &points_in_map[k]];
        let f = [&rays[i], &rays[j], &rays[k]];
        for pose in p3p(x, f) {
            let (score, behind) = problem.score(&pose);
            candidates.push((score, behind, pose));
        }
    }
    if candidates.is_empty() {
        return Err(CalibError::NoClosedFormSolution);
    }
    let min_behind = candidates.iter().map(|c| c.1).min().unwrap_or(n);
    if min_behind > 0 {
        return Err(CalibError::BehindCamera {
            count: min_behind,
            total: n,
        });
    }
    let mut eligible: Vec<(f64, CameraPose)> = candidates
        .into_iter()
        .filter(|c| c.1 == 0)
        .map(|c| (c.0, c.2))
        .collect();
    eligible.sort_by(|a, b| a.0.total_cmp(&b.0));

    // Refine the best distinct candidates.
    let mut starts: Vec<CameraPose> = Vec::new();
    for (_, pose) in &eligible {
        if starts.len() == MAX_REFINED_CANDIDATES {
            break;
        }
        let distinct = starts.iter().all(|s| {
            (s.centre_in_map - pose.centre_in_map).norm() > 1e-3 * scale
                || log_so3(&(s.rot_cam_from_map * pose.rot_cam_from_map.transpose())).norm() > 1e-3
        });
        if distinct {
            starts.push(*pose);
        }
    }
    let mut best: Option<(f64, CameraPose, Summary)> = None;
    let mut failure = None;
    for start in starts {
        match problem.refine(start, options.max_iterations) {
            Ok((cost, pose, summary)) => {
                if best.as_ref().is_none_or(|b| cost < b.0) {
                    best = Some((cost, pose, summary));
                }
            }
            Err(e) => failure = failure.or(Some(e)),
        }
    }
    let Some((cost, pose, summary)) = best else {
        return Err(failure.unwrap_or(CalibError::NoClosedFormSolution));
    };
    let residuals = (0..n)
        .map(|i| {
            problem
                .residual(&pose, i)
                .map_or(f64::INFINITY, |r| r.norm())
        })
        .collect();
    Ok(Resection {
        pose,
        rms: (cost / n as f64).sqrt(),
        residuals,
        iterations: summary.num_iterations(),
        termination: summary.termination,
    })
}

/// The RMS distance of the points from their centroid; an error when they are collinear.
fn point_spread(points: &[Point3<f64>]) -> Result<f64, CalibError> {
    let n = points.len() as f64;
    let centroid = points.iter().fold(Vector3::zeros(), |s, x| s + x.coords) / n;
    let mut centred = DMatrix::zeros(points.len(), 3);
    for (i, x) in points.iter().enumerate() {
        centred
            .row_mut(i)
            .copy_from(&(x.coords - centroid).transpose());
    }
    let singular = centred
        .try_svd(false, false, f64::EPSILON, 1000)
        .map(|svd| svd.singular_values)
        .ok_or(CalibError::CollinearPoints)?;
    let mut s: Vec<f64> = singular.iter().copied().collect();
    s.sort_by(|a, b| b.total_cmp(a));
    if s[0] <= 0.0 || s[1] <= 1e-9 * s[0] {
        return Err(CalibError::CollinearPoints);
    }
    Ok(s[0].hypot(s[1]).hypot(s[2]) / n.sqrt())
}

/// An error when the unit rays are parallel or lie in one plane through the camera.
fn check_ray_spread(rays: &[Vector3<f64>]) -> Result<(), CalibError> {
    let scatter = rays
        .iter()
        .fold(Matrix3::zeros(), |s, u| s + u * u.transpose());
    let eigen = nalgebra::SymmetricEigen::try_new(scatter, f64::EPSILON, 1000)
        .ok_or(CalibError::DegenerateRays)?;
    // Eigenvalues of Σuuᵀ are the squared singular values of the ray matrix.
    if eigen.eigenvalues.min() <= 1e-18 * eigen.eigenvalues.max() {
        return Err(CalibError::DegenerateRays);
    }
    Ok(())
}

/// An orthonormal basis of the plane perpendicular to the unit vector `u`.
fn tangent_basis(u: &Vector3<f64>) -> Matrix2x3<f64> {
    let (ax, ay, az) = (u.x.abs(), u.y.abs(), u.z.abs());
    let least = if ax <= ay && ax <= az {
        Vector3::x()
    } else if ay <= az {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let b1 = u.cross(&least).normalize();
    let b2 = u.cross(&b1);
    Matrix2x3::from_rows(&[b1.transpose(), b2.transpose()])
}

/// The triples the closed form is tried on: all of them for ≤ 6 points, else the triples among
/// 6 rays spread over the field of view (farthest-point sampling on the unit sphere). Triples
/// with (nearly) collinear object points are skipped.
fn candidate_triples(points: &[Point3<f64>], rays: &[Vector3<f64>]) -> Vec<[usize; 3]> {
    let n = rays.len();
    let chosen: Vec<usize> = if n <= SPREAD_RAYS {
        (0..n).collect()
    } else {
        let mean = rays.iter().sum::<Vector3<f64>>();
        // Start with the ray farthest from the mean direction (ties: the lowest index).
        let first = argmin(n, |i| {
            if mean.norm() > 0.0 {
                rays[i].dot(&mean)
            } else {
                i as f64
            }
        });
        let mut chosen = vec![first];
        while chosen.len() < SPREAD_RAYS {
            let next = argmin(n, |i| {
                chosen
                    .iter()
                    .map(|&j| rays[i].dot(&rays[j]))
                    .fold(f64::NEG_INFINITY, f64::max)
            });
            if chosen.contains(&next) {
                break;
            }
            chosen.push(next);
        }
        chosen
    };
    let mut triples = Vec::new();
    for a in 0..chosen.len() {
        for b in a + 1..chosen.len() {
            for c in b + 1..chosen.len() {
                let [i, j, k] = [chosen[a], chosen[b], chosen[c]];
                let e1 = points[j] - points[i];
                let e2 = points[k] - points[i];
                let e3 = points[k] - points[j];
                let longest = e1
                    .norm_squared()
                    .max(e2.norm_squared())
                    .max(e3.norm_squared());
                if e1.cross(&e2).norm() > 1e-9 * longest {
                    triples.push([i, j, k]);
                }
            }
        }
    }
    triples
}

/// The index in `0..n` minimising `f` (the first one on ties).
fn argmin(n: usize, f: impl Fn(usize) -> f64) -> usize {
    let mut best = 0;
    let mut best_value = f64::INFINITY;
    for i in 0..n {
        let v = f(i);
        if v < best_value {
            best = i;
            best_value = v;
        }
    }
    best
}

/// P3P after Grunert: the poses that map the three object points onto the three unit rays
/// (positive ray lengths only).
fn p3p(x: [&Point3<f64>; 3], f: [&Vector3<f64>; 3]) -> Vec<CameraPose> {
    // Haralick's notation: a = |X2 − X3|, b = |X1 − X3|, c = |X1 − X2|, α = ∠(f2, f3),
    // β = ∠(f1, f3), γ = ∠(f1, f2); s2 = u·s1, s3 = v·s1.
    let a2 = (x[1] - x[2]).norm_squared();
    let b2 = (x[0] - x[2]).norm_squared();
    let c2 = (x[0] - x[1]).norm_squared();
    let (ca, cb, cg) = (f[1].dot(f[2]), f[0].dot(f[2]), f[0].dot(f[1]));
    if b2 <= 0.0 {
        return Vec::new();
    }
    let q1 = (a2 - c2) / b2;
    let q2 = (a2 + c2) / b2;
    let q3 = (b2 - c2) / b2;
    let q4 = (b2 - a2) / b2;
    let (ca2, cb2, cg2) = (ca * ca, cb * cb, cg * cg);
    let quartic = [
        (q1 - 1.0).powi(2) - 4.0 * c2 / b2 * ca2,
        4.0 * (q1 * (1.0 - q1) * cb - (1.0 - q2) * ca * cg + 2.0 * c2 / b2 * ca2 * cb),
        2.0 * (q1 * q1 - 1.0 + 2.0 * q1 * q1 * cb2 + 2.0 * q3 * ca2 - 4.0 * q2 * ca * cb * cg
            + 2.0 * q4 * cg2),
        4.0 * (-q1 * (1.0 + q1) * cb + 2.0 * a2 / b2 * cg2 * cb - (1.0 - q2) * ca * cg),
        (1.0 + q1).powi(2) - 4.0 * a2 / b2 * cg2,
    ];
    let cosines = [ca, cb, cg];
    let squared = [a2, b2, c2];
    let mut poses = Vec::new();
    for v in real_roots(&quartic) {
        let positive = v > 0.0;
        if !positive {
            continue;
        }
        // u from Haralick's eq. (8) and, as fallbacks, both roots of the c/b relation
        // u² − 2u·cos γ + 1 − (c²/b²)(1 + v² − 2v·cos β) = 0; keep the one that best satisfies
        // the a/b relation a²(1 + v² − 2v cos β) = b²(u² + v² − 2uv cos α).
        let mut us = Vec::with_capacity(3);
        let den = 2.0 * (cg - v * ca);
        if den != 0.0 {
            us.push(((q1 - 1.0) * v * v - 2.0 * q1 * cb * v + 1.0 + q1) / den);
        }
        let w = 1.0 + v * v - 2.0 * v * cb;
        let disc = cg2 - 1.0 + c2 / b2 * w;
        if disc >= 0.0 {
            us.push(cg + disc.sqrt());
            us.push(cg - disc.sqrt());
        }
        let misfit = |u: f64| (a2 * w - b2 * (u * u + v * v - 2.0 * u * v * ca)).abs();
        let Some(u) = us
            .into_iter()
            .filter(|u| u.is_finite() && *u > 0.0)
            .min_by(|p, q| misfit(*p).total_cmp(&misfit(*q)))
        else {
            continue;
        };
        let positive = w > 0.0;
        if !positive {
            continue;
        }
        let s1 = (b2 / w).sqrt();
        let s = polish_lengths(Vector3::new(s1, u * s1, v * s1), &cosines, &squared);
        if !s.iter().all(|si| si.is_finite() && *si > 0.0) {
            continue;
        }
        let in_cam = [f[0] * s[0], f[1] * s[1], f[2] * s[2]];
        if let Some(pose) = absolute_orientation(x, in_cam) {
            poses.push(pose);
        }
    }
    poses
}

/// Newton on the three law-of-cosines equations `s_i² + s_j² − 2 s_i s_j cos θ_ij = d_ij²`
/// (pairs (2,3), (1,3), (1,2)); steps that do not reduce the misfit are not taken.
fn polish_lengths(mut s: Vector3<f64>, cosines: &[f64; 3], squared: &[f64; 3]) -> Vector3<f64> {
    const PAIRS: [(usize, usize); 3] = [(1, 2), (0, 2), (0, 1)];
    let misfit = |s: &Vector3<f64>| {
        Vector3::from_fn(|e, _| {
            let (i, j) = PAIRS[e];
            s[i] * s[i] + s[j] * s[j] - 2.0 * s[i] * s[j] * cosines[e] - squared[e]
        })
    };
    let mut r = misfit(&s);
    for _ in 0..5 {
        let mut jac = Matrix3::zeros();
        for (e, &(i, j)) in PAIRS.iter().enumerate() {
            jac[(e, i)] = 2.0 * s[i] - 2.0 * s[j] * cosines[e];
            jac[(e, j)] = 2.0 * s[j] - 2.0 * s[i] * cosines[e];
        }
        let Some(step) = jac.lu().solve(&r) else {
            break;
        };
        let trial = s - step;
        let r_trial = misfit(&trial);
        let improves = r_trial.norm() < r.norm();
        if !improves {
            break;
        }
        s = trial;
        r = r_trial;
    }
    s
}

/// The pose with `in_cam[i] = R · (x[i] − X0)` in the least-squares sense (Kabsch / Horn):
/// `R = nearest_rotation(Hᵀ)` for the cross-covariance `H = Σ (xᵢ − x̄)(pᵢ − p̄)ᵀ`, computed as
/// `nearest_rotation(H)ᵀ` (the same rotation), and `X0 = x̄ − Rᵀ p̄`.
fn absolute_orientation(x: [&Point3<f64>; 3], in_cam: [Vector3<f64>; 3]) -> Option<CameraPose> {
    let xm = (x[0].coords + x[1].coords + x[2].coords) / 3.0;
    let pm = (in_cam[0] + in_cam[1] + in_cam[2]) / 3.0;
    let mut h = Matrix3::zeros();
    for i in 0..3 {
        h += (x[i].coords - xm) * (in_cam[i] - pm).transpose();
    }
    let rot = nearest_rotation(&h)?.transpose();
    let centre = Point3::from(xm - rot.transpose() * pm);
    rot.iter()
        .chain(centre.coords.iter())
        .all(|c| c.is_finite())
        .then_some(CameraPose::new(rot, centre))
}

/// The real roots of `a[0]·v⁴ + a[1]·v³ + … + a[4]` (any degree): eigenvalues of the
/// companion matrix, nearly real ones kept by their real part and Newton-polished.
fn real_roots(a: &[f64]) -> Vec<f64> {
    let largest = a.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    if !(largest > 0.0 && largest.is_finite()) {
        return Vec::new();
    }
    let Some(lead) = a.iter().position(|c| c.abs() > 1e-12 * largest) else {
        return Vec::new();
    };
    let p = &a[lead..];
    let degree = p.len() - 1;
    if degree == 0 {
        return Vec::new();
    }
    let mut companion = DMatrix::zeros(degree, degree);
    for k in 0..degree {
        companion[(0, k)] = -p[k + 1] / p[0];
        if k + 1 < degree {
            companion[(k + 1, k)] = 1.0;
        }
    }
    let Some(schur) = nalgebra::Schur::try_new(companion, f64::EPSILON, 1000) else {
        return Vec::new();
    };
    let eval = |v: f64| {
        p.iter()
            .fold((0.0, 0.0), |(y, dy), c| (y * v + c, dy * v + y))
    };
    let mut roots = Vec::new();
    for z in schur.complex_eigenvalues().iter() {
        if z.im.abs() > 0.1 * (1.0 + z.re.abs()) {
            continue;
        }
        let mut v = z.re;
        let mut y = eval(v).0;
        for _ in 0..8 {
            let (value, slope) = eval(v);
            if slope == 0.0 {
                break;
            }
            let trial = v - value / slope;
            let y_trial = eval(trial).0;
            let improves = y_trial.abs() < y.abs();
            if !improves {
                break;
            }
            v = trial;
            y = y_trial;
        }
        roots.push(v);
    }
    roots
}

/// The data of one resection: object points, unit rays, their tangent bases, object scale.
struct Rays<'a> {
    points: &'a [Point3<f64>],
    rays: &'a [Vector3<f64>],
    bases: Vec<Matrix2x3<f64>>,
    scale: f64,
}

/// The tangent-plane residual `r = Bᵀp / (uᵀp)` of the predicted ray `p` on the observed unit
/// ray `u` (basis `B` of `u⊥`) and `∂r/∂p = (Bᵀ − r uᵀ) / (uᵀp)`; `None` when the point is not
/// in front of its ray (`uᵀp ≤ 0`).
fn tangent_residual(
    basis: &Matrix2x3<f64>,
    ray: &Vector3<f64>,
    p: &Vector3<f64>,
) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
    let along = ray.dot(p);
    if along.is_nan() || along <= 0.0 {
        return None;
    }
    let r = basis * p / along;
    Some((r, (basis - r * ray.transpose()) / along))
}

impl Rays<'_> {
    /// The tangent-plane residual of point `i`, `None` when the point is not in front of its
    /// ray (`u · p ≤ 0`).
    fn residual(&self, pose: &CameraPose, i: usize) -> Option<Vector2<f64>> {
        let p = pose.point_in_cam(&self.points[i]);
        tangent_residual(&self.bases[i], &self.rays[i], &p).map(|(r, _)| r)
    }

    /// The truncated cost `Σ min(|r_i|², cap)` (points behind count `cap`) and the number of
    /// points behind their rays.
    fn score(&self, pose: &CameraPose) -> (f64, usize) {
        let mut cost = 0.0;
        let mut behind = 0;
        for i in 0..self.points.len() {
            match self.residual(pose, i) {
                Some(r) => cost += r.norm_squared().min(SCORE_CAP),
                None => {
                    behind += 1;
                    cost += SCORE_CAP;
                }
            }
        }
        (cost, behind)
    }

    /// `Σ|r_i|²`, `None` if a point is behind its ray.
    fn cost(&self, pose: &CameraPose) -> Option<f64> {
        (0..self.points.len())
            .map(|i| self.residual(pose, i).map(|r| r.norm_squared()))
            .sum()
    }

    /// Least squares over the 6 pose parameters from `start` by `orient_ba`'s solver
    /// ([`RayResidual`] per point, the object space centred on the points and divided by their
    /// spread so that the tolerances are relative to the object's size):
    /// `(cost Σ|r_i|², pose, solver summary)`.
    fn refine(
        &self,
        start: CameraPose,
        max_iterations: usize,
    ) -> Result<(f64, CameraPose, Summary), CalibError> {
        let n = self.points.len();
        let centroid = self
            .points
            .iter()
            .fold(Vector3::zeros(), |s, x| s + x.coords)
            / n as f64;
        let reduce = |x: &Point3<f64>| (x.coords - centroid) / self.scale;
        let q = UnitQuaternion::from_matrix(&start.rot_cam_from_map);
        let mut problem = orient_ba::Problem::new();
        let rot = problem
            .add_parameter_block_on(&[q.w, q.i, q.j, q.k], Arc::new(So3Quaternion))
            .map_err(solver_error)?;
        let centre = problem.add_parameter_block(reduce(&start.centre_in_map).as_slice());
        for i in 0..n {
            let residual = RayResidual {
                point: reduce(&self.points[i]).into(),
                ray: self.rays[i],
                basis: self.bases[i],
            };
            problem
                .add_residual(residual, &[rot, centre])
                .map_err(solver_error)?;
        }
        let summary = match orient_ba::solve(&mut problem, &solver_options(max_iterations)) {
            Ok(summary) => summary,
            // The start itself cannot be evaluated: a point behind its ray.
            Err(BaError::InitialEvaluation { .. }) => {
                return Err(CalibError::BehindCamera { count: 1, total: n })
            }
            Err(source) => return Err(solver_error(source)),
        };
        // Only consecutive non-positive-definite steps end a solve without a result.
        if let TerminationReason::Failure(_) = summary.termination {
            return Err(CalibError::DegenerateRays);
        }
        let q = problem.parameters(rot);
        let q = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
        let c = problem.parameters(centre);
        let pose = CameraPose::new(
            *q.to_rotation_matrix().matrix(),
            Point3::from(centroid + Vector3::new(c[0], c[1], c[2]) * self.scale),
        );
        let cost = self
            .cost(&pose)
            .ok_or(CalibError::BehindCamera { count: 1, total: n })?;
        Ok((cost, pose, summary))
    }
}

/// An engine error of the refinement (not expected for valid input: the problem is built here).
fn solver_error(source: BaError) -> CalibError {
    CalibError::Solver {
        task: "resection refinement".into(),
        source,
    }
}

/// The solver settings of the refinement: `orient_ba`'s Levenberg–Marquardt run to rounding
/// (no function tolerance, parameter tolerance 1e-12 of the object's size and 1e-12 rad,
/// gradient 1e-16) on one thread — a resection is small, and its pose is the start of a bundle
/// adjustment.
fn solver_options(max_iterations: usize) -> Options {
    Options {
        max_num_iterations: max_iterations,
        function_tolerance: 0.0,
        parameter_tolerance: 1e-12,
        gradient_tolerance: 1e-16,
        num_threads: 1,
        ..Options::default()
    }
}

/// One ray of a resection as an `orient_ba` residual: the tangent-plane residual of the module
/// doc (2, ≈ rad) of an object point `X` (map, reduced to the resection's centroid and spread)
/// on its observed unit ray `u` (cam).
///
/// Blocks: `rot_cam_from_map` `R` as a unit quaternion `[w, x, y, z]` (4), the projection
/// centre `X0` (3, reduced like `X`). `p = R (X − X0)`, `r = Bᵀp / (uᵀp)`;
/// `∂r/∂q = ∂r/∂p · ∂(R(q) d)/∂q`, `∂r/∂X0 = −∂r/∂p · R`. Fails to evaluate when the point is not
/// in front of its ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RayResidual {
    point: Point3<f64>,
    ray: Vector3<f64>,
    basis: Matrix2x3<f64>,
}

const RAY_BLOCKS: [usize; 2] = [4, 3];

impl Residual for RayResidual {
    fn num_residuals(&self) -> usize {
        2
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &RAY_BLOCKS
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let (q, x0) = (parameters[0], parameters[1]);
        let q = [q[0], q[1], q[2], q[3]];
        let d = self.point.coords - Vector3::new(x0[0], x0[1], x0[2]);
        let p = quaternion_rotate(&q, &d);
        let Some((r, dr_dp)) = tangent_residual(&self.basis, &self.ray, &p) else {
            return Err(EvalError::new("object point behind its ray"));
        };
        residuals.copy_from_slice(r.as_slice());
        let Some(jac) = jacobians else {
            return Ok(());
        };
        if let Some(j) = jac[0].as_deref_mut() {
            let jq = dr_dp * quaternion_rotate_jacobian(&q, &d);
            for i in 0..2 {
                for k in 0..4 {
                    j[i * 4 + k] = jq[(i, k)];
                }
            }
        }
        if let Some(j) = jac[1].as_deref_mut() {
            for k in 0..3 {
                let mut e = Vector3::zeros();
                e[k] = 1.0;
                let col = -(dr_dp * quaternion_rotate(&q, &e));
                j[k] = col[0];
                j[3 + k] = col[1];
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{directions, look_at, rotation_error, Rng};
    use orient_ins::exp_so3;

    fn sheet() -> Vec<Point3<f64>> {
        // The camcal control points 1001–1004.
        vec![
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
        ]
    }

    fn cube(rng: &mut Rng, n: usize) -> Vec<Point3<f64>> {
        (0..n)
            .map(|_| Point3::new(rng.uniform(), rng.uniform(), rng.uniform()))
            .collect()
    }

    /// The standard errors `σ·sqrt(tr Q)` of the rotation (rad) and the centre (m) that the
    /// noise `σ` per ray component implies at the true pose, `Q = (JᵀJ)⁻¹`.
    fn predicted_errors(points: &[Point3<f64>], truth: &CameraPose, sigma: f64) -> (f64, f64) {
        let rays: Vec<_> = directions(truth, points)
            .iter()
            .map(|d| d.normalize())
            .collect();
        // JᵀJ for the perturbation R ← Exp(δφ)·R, X0 ← X0 + δX0: ∂p/∂δφ = −[p]×, ∂p/∂δX0 = −R.
        let mut jtj = nalgebra::Matrix6::zeros();
        for (x, u) in points.iter().zip(&rays) {
            let p = truth.point_in_cam(x);
            let (_, dr_dp) = tangent_residual(&tangent_basis(u), u, &p).unwrap();
            let mut jac = nalgebra::Matrix2x6::zeros();
            jac.fixed_view_mut::<2, 3>(0, 0)
                .copy_from(&(-dr_dp * orient_ins::skew(&p)));
            jac.fixed_view_mut::<2, 3>(0, 3)
                .copy_from(&(-dr_dp * truth.rot_cam_from_map));
            jtj += jac.transpose() * jac;
        }
        let q = jtj.try_inverse().unwrap();
        let rot = (q[(0, 0)] + q[(1, 1)] + q[(2, 2)]).sqrt() * sigma;
        let centre = (q[(3, 3)] + q[(4, 4)] + q[(5, 5)]).sqrt() * sigma;
        (rot, centre)
    }

    /// Oblique cameras 3 m from the sheet centre, in many directions and rolls.
    fn oblique_poses() -> Vec<CameraPose> {
        let centre = Point3::new(0.5, 0.5, 0.0);
        let mut poses = Vec::new();
        for (k, tilt_deg) in [0.0_f64, 5.0, 20.0, 35.0, 50.0, 65.0].iter().enumerate() {
            for azimuth_deg in [0.0_f64, 70.0, 145.0, 230.0, 300.0] {
                let (t, a) = (tilt_deg.to_radians(), azimuth_deg.to_radians());
                let offset = Vector3::new(t.sin() * a.cos(), t.sin() * a.sin(), t.cos()) * 3.0;
                let roll = (k as f64 * 1.1 + azimuth_deg / 50.0).sin() * 3.0;
                poses.push(look_at(centre + offset, centre, roll));
            }
        }
        poses
    }

    #[test]
    fn four_coplanar_points_noise_free() {
        let points = sheet();
        let mut worst: (f64, f64) = (0.0, 0.0);
        for truth in oblique_poses() {
            let d = directions(&truth, &points);
            let r = resect(&points, &d).unwrap();
            let dr = rotation_error(&r.pose.rot_cam_from_map, &truth.rot_cam_from_map);
            let dx = (r.pose.centre_in_map - truth.centre_in_map).norm();
            assert!(
                dr < 1e-9 && dx < 1e-9,
                "rotation {dr:e} rad, centre {dx:e} m"
            );
            assert!(r.rms < 1e-12, "rms {:e}", r.rms);
            assert!(truth.point_in_cam(&points[0]).z < 0.0);
            worst = (worst.0.max(dr), worst.1.max(dx));
        }
        eprintln!(
            "4 coplanar points, 30 poses: worst rotation error {:.1e} rad, centre {:.1e} m",
            worst.0, worst.1
        );
    }

    #[test]
    fn unnormalised_and_reversed_order_directions_give_the_same_pose() {
        let points = sheet();
        let truth = look_at(Point3::new(2.5, -1.2, 1.7), Point3::new(0.5, 0.5, 0.0), 0.7);
        let d: Vec<_> = directions(&truth, &points)
            .iter()
            .enumerate()
            .map(|(i, d)| d * (0.01 + i as f64))
            .collect();
        let a = resect(&points, &d).unwrap();
        let rp: Vec<_> = points.iter().rev().copied().collect();
        let rd: Vec<_> = d.iter().rev().copied().collect();
        let b = resect(&rp, &rd).unwrap();
        for r in [a, b] {
            assert!((r.pose.centre_in_map - truth.centre_in_map).norm() < 1e-9);
        }
    }

    #[test]
    fn four_coplanar_points_with_noise() {
        let points = sheet();
        let sigma = 1e-4;
        let mut rng = Rng::new(7);
        let (mut rot_sq, mut centre_sq, mut rms_sq, mut count) = (0.0, 0.0, 0.0, 0.0);
        let (mut pred_rot_sq, mut pred_centre_sq) = (0.0, 0.0);
        for truth in oblique_poses() {
            let d: Vec<_> = directions(&truth, &points)
                .iter()
                .map(|d| rng.perturb(d, sigma))
                .collect();
            let r = resect(&points, &d).unwrap();
            let dr = rotation_error(&r.pose.rot_cam_from_map, &truth.rot_cam_from_map);
            let dx = (r.pose.centre_in_map - truth.centre_in_map).norm();
            let (sr, sx) = predicted_errors(&points, &truth, sigma);
            assert!(
                dr < 4.0 * sr && dx < 4.0 * sx,
                "rotation {dr:e} rad (σ {sr:e}), centre {dx:e} m (σ {sx:e})"
            );
            assert!(r.rms < 5.0 * sigma, "rms {:e}", r.rms);
            rot_sq += dr * dr;
            centre_sq += dx * dx;
            pred_rot_sq += sr * sr;
            pred_centre_sq += sx * sx;
            rms_sq += r.rms * r.rms;
            count += 1.0;
        }
        eprintln!(
            "4 coplanar points, noise 1e-4: RMS rotation error {:.2e} rad (predicted {:.2e}), \
             centre {:.2e} m (predicted {:.2e}), residual RMS {:.2e}",
            (rot_sq / count).sqrt(),
            (pred_rot_sq / count).sqrt(),
            (centre_sq / count).sqrt(),
            (pred_centre_sq / count).sqrt(),
            (rms_sq / count).sqrt()
        );
    }

    #[test]
    fn many_coplanar_points_with_noise() {
        let mut rng = Rng::new(3);
        let points: Vec<_> = (0..100)
            .map(|k| Point3::new((k % 10) as f64 / 9.0, (k / 10) as f64 / 9.0, 0.0))
            .collect();
        let sigma = 1e-4;
        let (mut rot_sq, mut centre_sq, mut count) = (0.0, 0.0, 0.0);
        let (mut pred_rot_sq, mut pred_centre_sq) = (0.0, 0.0);
        for truth in oblique_poses() {
            let d: Vec<_> = directions(&truth, &points)
                .iter()
                .map(|d| rng.perturb(d, sigma))
                .collect();
            let r = resect(&points, &d).unwrap();
            let dr = rotation_error(&r.pose.rot_cam_from_map, &truth.rot_cam_from_map);
            let dx = (r.pose.centre_in_map - truth.centre_in_map).norm();
            let (sr, sx) = predicted_errors(&points, &truth, sigma);
            assert!(
                dr < 4.0 * sr && dx < 4.0 * sx,
                "rotation {dr:e} rad (σ {sr:e}), centre {dx:e} m (σ {sx:e})"
            );
            // Two tangent components of σ each, 6 of 200 degrees of freedom absorbed.
            assert!(
                (r.rms / sigma - 2f64.sqrt()).abs() < 0.15,
                "rms {:e}",
                r.rms
            );
            rot_sq += dr * dr;
            centre_sq += dx * dx;
            pred_rot_sq += sr * sr;
            pred_centre_sq += sx * sx;
            count += 1.0;
        }
        eprintln!(
            "100 coplanar points, noise 1e-4: RMS rotation error {:.2e} rad (predicted {:.2e}), \
             centre {:.2e} m (predicted {:.2e})",
            (rot_sq / count).sqrt(),
            (pred_rot_sq / count).sqrt(),
            (centre_sq / count).sqrt(),
            (pred_centre_sq / count).sqrt()
        );
    }

    #[test]
    fn three_dimensional_points() {
        let mut rng = Rng::new(11);
        for n in [4, 5, 6, 8, 30] {
            for truth in oblique_poses().iter().step_by(3) {
                let points = cube(&mut rng, n);
                let d = directions(truth, &points);
                let r = resect(&points, &d).unwrap();
                let dr = rotation_error(&r.pose.rot_cam_from_map, &truth.rot_cam_from_map);
                let dx = (r.pose.centre_in_map - truth.centre_in_map).norm();
                assert!(dr < 1e-9 && dx < 1e-9, "n {n}: {dr:e} rad, {dx:e} m");
            }
        }
    }

    #[test]
    fn panoramic_rays_all_around_the_camera() {
        // Ray-based: points on every side of the camera (no frame camera could see them).
        let mut rng = Rng::new(5);
        let truth = CameraPose::new(
            exp_so3(&Vector3::new(0.4, -1.1, 2.0)),
            Point3::new(0.3, -0.2, 0.1),
        );
        let points: Vec<_> = (0..12)
            .map(|_| {
                Point3::new(
                    4.0 * rng.uniform() - 2.0,
                    4.0 * rng.uniform() - 2.0,
                    4.0 * rng.uniform() - 2.0,
                )
            })
            .collect();
        let d: Vec<_> = points.iter().map(|x| truth.point_in_cam(x)).collect();
        assert!(d.iter().any(|p| p.z > 0.0) && d.iter().any(|p| p.z < 0.0));
        let r = resect(&points, &d).unwrap();
        assert!((r.pose.centre_in_map - truth.centre_in_map).norm() < 1e-9);
        assert!(rotation_error(&r.pose.rot_cam_from_map, &truth.rot_cam_from_map) < 1e-9);
    }

    #[test]
    fn degenerate_input_is_an_error() {
        let points = sheet();
        let truth = look_at(Point3::new(2.0, -1.0, 2.0), Point3::new(0.5, 0.5, 0.0), 0.3);
        let d = directions(&truth, &points);
        assert_eq!(
            resect(&points[..3], &d[..3]),
            Err(CalibError::TooFewPoints {
                count: 3,
                required: 4
            })
        );
        assert_eq!(
            resect(&points, &d[..3]),
            Err(CalibError::LengthMismatch {
                points: 4,
                directions: 3
            })
        );
        let line: Vec<_> = (0..5)
            .map(|k| Point3::new(k as f64, 0.5 * k as f64, 0.0))
            .collect();
        let dl = directions(&truth, &line);
        assert_eq!(resect(&line, &dl), Err(CalibError::CollinearPoints));
        let same = vec![Point3::new(1.0, 2.0, 3.0); 4];
        assert_eq!(resect(&same, &d), Err(CalibError::CollinearPoints));
        let mut zero = d.clone();
        zero[2] = Vector3::zeros();
        assert_eq!(
            resect(&points, &zero),
            Err(CalibError::InvalidDirection { index: 2 })
        );
        let mut nan = d.clone();
        nan[1].x = f64::NAN;
        assert_eq!(
            resect(&points, &nan),
            Err(CalibError::InvalidDirection { index: 1 })
        );
        let mut inf = points.clone();
        inf[3].z = f64::INFINITY;
        assert_eq!(
            resect(&inf, &d),
            Err(CalibError::NonFinitePoint { index: 3 })
        );
        // All rays identical, or in one plane (image points on a line).
        let parallel = vec![Vector3::new(0.0, 0.0, -1.0); 4];
        assert_eq!(resect(&points, &parallel), Err(CalibError::DegenerateRays));
        let fan: Vec<_> = (0..4).map(|k| Vector3::new(k as f64, 0.0, -7.5)).collect();
        assert_eq!(resect(&points, &fan), Err(CalibError::DegenerateRays));
    }

    #[test]
    fn a_point_behind_the_camera_is_an_error() {
        let mut rng = Rng::new(2);
        let points = cube(&mut rng, 8);
        let truth = look_at(Point3::new(3.0, 1.0, 2.0), Point3::new(0.5, 0.5, 0.5), 0.2);
        let mut d = directions(&truth, &points);
        d[0] = -d[0];
        match resect(&points, &d) {
            Err(CalibError::BehindCamera { count, total: 8 }) => assert!(count >= 1),
            other => panic!("expected BehindCamera, got {other:?}"),
        }
    }

    #[test]
    fn running_out_of_iterations_is_a_termination_reason() {
        let points = sheet();
        let truth = look_at(Point3::new(2.0, -1.0, 2.0), Point3::new(0.5, 0.5, 0.0), 0.3);
        let mut rng = Rng::new(9);
        let d: Vec<_> = directions(&truth, &points)
            .iter()
            .map(|d| rng.perturb(d, 1e-3))
            .collect();
        // Against `orient_ba`'s rule the refinement used to fail here with `NotConverged`.
        let options = ResectionOptions { max_iterations: 0 };
        let r = resect_with(&points, &d, &options).unwrap();
        assert_eq!(
            (r.iterations, &r.termination),
            (0, &TerminationReason::MaxIterations)
        );
        assert!(r.rms > 0.0);
        let full = resect(&points, &d).unwrap();
        assert!(full.termination.is_converged(), "{:?}", full.termination);
        assert!(full.rms <= r.rms);
        let message = CalibError::NotConverged {
            iterations: 50,
            rms: 1e-3,
        }
        .to_string();
        assert!(
            message.contains("did not converge in 50 iterations"),
            "{message}"
        );
    }

    #[test]
    fn ray_residual_jacobians_match_central_differences() {
        let truth = look_at(Point3::new(2.5, -1.2, 1.7), Point3::new(0.5, 0.5, 0.0), 0.7);
        let q = UnitQuaternion::from_matrix(&truth.rot_cam_from_map);
        let q = [q.w, q.i, q.j, q.k];
        let x0 = truth.centre_in_map.coords;
        for (k, point) in sheet().iter().enumerate() {
            // An observed ray a little off the predicted one.
            let ray = (truth.point_in_cam(point) + Vector3::new(0.01, -0.02, 0.015) * k as f64)
                .normalize();
            let residual = RayResidual {
                point: *point,
                ray,
                basis: tangent_basis(&ray),
            };
            let check = orient_ba::check_jacobians(&residual, &[&q, x0.as_slice()], 1e-7).unwrap();
            assert!(check.max_relative_error < 1e-6, "point {k}: {check:?}");
        }
    }

    #[test]
    fn quartic_roots() {
        // (v − 1)(v − 2)(v + 3)(v² + 1) = v⁵ − 6v³ + 6v² − 7v + 6 has the real roots 1, 2, −3; leading zeros are trimmed.
        let mut roots = real_roots(&[0.0, 1.0, 0.0, -6.0, 6.0, -7.0, 6.0]);
        roots.sort_by(f64::total_cmp);
        assert_eq!(roots.len(), 3, "{roots:?}");
        for (r, e) in roots.iter().zip([-3.0, 1.0, 2.0]) {
            assert!((r - e).abs() < 1e-12, "{r} vs {e}");
        }
        // v⁴ − 10v³ + 35v² − 50v + 24 = (v − 1)(v − 2)(v − 3)(v − 4).
        let mut roots = real_roots(&[1.0, -10.0, 35.0, -50.0, 24.0]);
        roots.sort_by(f64::total_cmp);
        for (r, e) in roots.iter().zip([1.0, 2.0, 3.0, 4.0]) {
            assert!((r - e).abs() < 1e-12);
        }
        assert!(real_roots(&[0.0, 0.0, 1.0]).is_empty());
        assert!(real_roots(&[]).is_empty());
    }
}
