//! SO(3): exponential and logarithm maps, their Jacobians, skew matrices, the nearest rotation.
//!
//! Formulas (φ a rotation vector, θ = |φ|, K = `[φ]×`):
//!
//! * `Exp(φ) = I + sin θ/θ · K + (1 − cos θ)/θ² · K²` (Rodrigues);
//! * left Jacobian `J_l(φ) = I + (1 − cos θ)/θ² · K + (θ − sin θ)/θ³ · K²`, with
//!   `Exp(φ + δ) ≈ Exp(J_l(φ) δ) · Exp(φ)`;
//! * right Jacobian `J_r(φ) = J_l(−φ)`, with `Exp(φ + δ) ≈ Exp(φ) · Exp(J_r(φ) δ)`, and its
//!   inverse `J_r⁻¹(φ) = I + ½K + (1/θ² − (1 + cos θ)/(2θ sin θ)) · K²`, so that
//!   `Log(Exp(φ) · Exp(δ)) ≈ φ + J_r⁻¹(φ) δ`.
//!
//! Near θ = 0 every coefficient switches to its Taylor series, so all functions are smooth and
//! exact to rounding at and around the identity.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Arcseconds per radian (`180 · 3600 / π`): angles in ″ are `rad · ARCSEC`.
pub const ARCSEC: f64 = 206_264.806_247_096_36;

/// Below this angle (rad) the Taylor series replace the closed forms: the series truncation
/// error is then far below 1 ulp while the closed forms lose digits to cancellation.
const SMALL_ANGLE: f64 = 1e-4;

/// `[v]×`, the matrix of the cross product: `skew(v) * w == v.cross(&w)`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The coefficients `(sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³)` of Rodrigues' formula and
/// the left Jacobian, for θ² given.
fn rodrigues_coefficients(theta2: f64) -> (f64, f64, f64) {
    if theta2 < SMALL_ANGLE * SMALL_ANGLE {
        (
            1.0 - theta2 / 6.0,
            0.5 - theta2 / 24.0,
            1.0 / 6.0 - theta2 / 120.0,
        )
    } else {
        let theta = theta2.sqrt();
        let (s, c) = theta.sin_cos();
        (
            s / theta,
            (1.0 - c) / theta2,
            (theta - s) / (theta2 * theta),
        )
    }
}

/// `Exp(φ)`: the rotation matrix of the rotation vector `φ` (rad).
///
/// ```
/// use nalgebra::Vector3;
/// let r = orient_ins::exp_so3(&Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
/// let x = r * Vector3::x();
/// assert!((x - Vector3::y()).norm() < 1e-15);
/// ```
pub fn exp_so3(phi: &Vector3<f64>) -> Matrix3<f64> {
    let (a, b, _) = rodrigues_coefficients(phi.norm_squared());
    let k = skew(phi);
    Matrix3::identity() + k * a + k * k * b
}

/// `Log(R)`: the rotation vector (rad, angle in [0, π]) of the rotation matrix `R`.
///
/// Through the unit quaternion `[w, v]` (Shepperd's extraction, stable near π):
/// `φ = 2·atan2(|v|, w) · v/|v|`, which keeps full relative precision for tiny angles
/// (an `acos` of the trace would lose half the digits).
pub fn log_so3(rot: &Matrix3<f64>) -> Vector3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rot));
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let s = v.norm();
    if s < 1e-300 {
        return 2.0 * v;
    }
    v * (2.0 * s.atan2(w) / s)
}

/// `J_l(φ)`, the left Jacobian of SO(3): `Exp(φ + δ) ≈ Exp(J_l(φ) δ) · Exp(φ)`.
///
/// It is also the derivative of a rotated vector: `∂(Exp(φ) x)/∂φ = −[Exp(φ) x]× J_l(φ)`.
pub fn left_jacobian_so3(phi: &Vector3<f64>) -> Matrix3<f64> {
    let (_, b, c) = rodrigues_coefficients(phi.norm_squared());
    let k = skew(phi);
    Matrix3::identity() + k * b + k * k * c
}

/// `(Exp(φ), J_l(φ))` together, sharing one `sin_cos` (the hot path of reprojection
/// Jacobians).
pub fn exp_and_left_jacobian_so3(phi: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let (a, b, c) = rodrigues_coefficients(phi.norm_squared());
    let k = skew(phi);
    let k2 = k * k;
    (
        Matrix3::identity() + k * a + k2 * b,
        Matrix3::identity() + k * b + k2 * c,
    )
}

/// `J_r(φ) = J_l(−φ)`, the right Jacobian of SO(3): `Exp(φ + δ) ≈ Exp(φ) · Exp(J_r(φ) δ)`.
pub fn right_jacobian_so3(phi: &Vector3<f64>) -> Matrix3<f64> {
    left_jacobian_so3(&(-phi))
}

/// `J_r⁻¹(φ)`: `Log(Exp(φ) · Exp(δ)) ≈ φ + J_r⁻¹(φ) δ`.
///
/// Singular at θ = 2π; valid for the principal range θ < 2π the logarithm returns.
pub fn right_jacobian_inv_so3(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = phi.norm_squared();
    let d = if theta2 < SMALL_ANGLE * SMALL_ANGLE {
        1.0 / 12.0 + theta2 / 720.0
    } else {
        let theta = theta2.sqrt();
        let (s, c) = theta.sin_cos();
        1.0 / theta2 - (1.0 + c) / (2.0 * theta * s)
    };
    let k = skew(phi);
    Matrix3::identity() + k * 0.5 + k * k * d
}

/// `R(q) v` for a Hamilton quaternion `q = [w, x, y, z]` with vector part `u`, by the
/// polynomial `v + 2w (u × v) + 2 u × (u × v)` (the rotation for unit `q`).
pub fn quaternion_rotate(q: &[f64; 4], v: &Vector3<f64>) -> Vector3<f64> {
    let (w, u) = (q[0], Vector3::new(q[1], q[2], q[3]));
    let uv = u.cross(v);
    v + 2.0 * w * uv + 2.0 * u.cross(&uv)
}

/// `∂(R(q) v)/∂q` (3 × 4, columns w, x, y, z) of [`quaternion_rotate`]'s polynomial:
/// `∂/∂w = 2 u × v`, `∂/∂u = −2w [v]× + 2((u·v) I + u vᵀ − 2 v uᵀ)`.
pub fn quaternion_rotate_jacobian(q: &[f64; 4], v: &Vector3<f64>) -> nalgebra::Matrix3x4<f64> {
    let (w, u) = (q[0], Vector3::new(q[1], q[2], q[3]));
    let dw = 2.0 * u.cross(v);
    let du = -2.0 * w * skew(v)
        + 2.0 * (Matrix3::identity() * u.dot(v) + u * v.transpose() - 2.0 * v * u.transpose());
    let mut j = nalgebra::Matrix3x4::zeros();
    j.set_column(0, &dw);
    j.fixed_view_mut::<3, 3>(0, 1).copy_from(&du);
    j
}

/// The SVD's convergence tolerance of [`nearest_rotation`] (nalgebra's default for `svd`, so
/// the results equal those of `m.svd(true, true)`) and its iteration cap (a finite matrix
/// converges in a handful; the cap turns a non-finite one into `None` instead of a hang).
const SVD_EPS: f64 = 5.0 * f64::EPSILON;
const SVD_MAX_ITERATIONS: usize = 1000;

/// The rotation nearest to `m` and the singular values of `m` with the sign of the last one
/// flipped when the determinant was fixed: `(R, (σ₁, σ₂, d·σ₃))` (see [`nearest_rotation`]).
pub(crate) fn procrustes(m: &Matrix3<f64>) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let svd = m.try_svd(true, true, SVD_EPS, SVD_MAX_ITERATIONS)?;
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut fix = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        fix[(2, 2)] = -1.0;
    }
    let rot = u * fix * v_t;
    let signed =
        svd.singular_values
            .component_mul(&Vector3::new(fix[(0, 0)], fix[(1, 1)], fix[(2, 2)]));
    rot.iter().all(|v| v.is_finite()).then_some((rot, signed))
}

/// The rotation nearest to `m` in the Frobenius norm: the orthogonal Procrustes solution
///
/// ```text
/// R = argmin_{R ∈ SO(3)} ‖R − m‖_F = argmax tr(Rᵀ m) = U · diag(1, 1, d) · Vᵀ,
///     m = U Σ Vᵀ (SVD),  d = sign det(U Vᵀ)  (so that det R = +1)
/// ```
///
/// Frames are unchanged: for `m` a (noisy, summed or cross-covariance) `rot_a_from_b`, `R` is a
/// `rot_a_from_b`. Uses: the chordal mean of rotations (`m = Σ Rᵢ`), absolute orientation and
/// similarity fits (`m = Σ (yᵢ − ȳ)(xᵢ − x̄)ᵀ` gives `y ≈ R x + t`, see
/// [`crate::similarity`]). `None` when the SVD does not converge (non-finite entries).
///
/// ```
/// use nalgebra::{Matrix3, Vector3};
/// let r = orient_ins::exp_so3(&Vector3::new(0.3, -0.2, 1.1));
/// let nearest = orient_ins::nearest_rotation(&(r * 2.5)).unwrap();
/// assert!((nearest - r).norm() < 1e-14);
/// ```
pub fn nearest_rotation(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    procrustes(m).map(|(rot, _)| rot)
}

/// `rot_cam_from_map` of a camera at `centre` looking at `target` in the photogrammetric cam
/// frame (the camera looks along −z, so cam z points from the target to the camera), with cam x
/// perpendicular to `up`, then rolled by `roll` (rad) about the viewing axis. `None` when the
/// viewing direction is parallel to `up` or the camera sits on the target.
pub fn rot_cam_from_map_looking_at(
    centre: &Vector3<f64>,
    target: &Vector3<f64>,
    up: &Vector3<f64>,
    roll: f64,
) -> Option<Matrix3<f64>> {
    let z = (centre - target).try_normalize(1e-12)?;
    let x = up.cross(&z).try_normalize(1e-12)?;
    let y = z.cross(&x);
    let base = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    Some(exp_so3(&Vector3::new(0.0, 0.0, roll)) * base)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: f64 = 1e-12;

    fn samples() -> Vec<Vector3<f64>> {
        vec![
            Vector3::zeros(),
            Vector3::new(1e-9, -2e-9, 3e-10),
            Vector3::new(3e-5, 1e-5, -2e-5),
            Vector3::new(0.3, -0.2, 0.1),
            Vector3::new(-1.2, 0.4, 2.0),
            Vector3::new(0.0, 3.0, 0.1),
        ]
    }

    #[test]
    fn exp_is_a_rotation_and_log_inverts_it() {
        for phi in samples() {
            let r = exp_so3(&phi);
            assert!((r.transpose() * r - Matrix3::identity()).norm() < TOL);
            assert!((r.determinant() - 1.0).abs() < TOL);
            assert!((log_so3(&r) - phi).norm() < 1e-10 * (1.0 + phi.norm()));
        }
    }

    #[test]
    fn fused_exp_and_jacobian_match_the_separate_ones() {
        for phi in samples() {
            let (r, jl) = exp_and_left_jacobian_so3(&phi);
            assert_eq!(r, exp_so3(&phi));
            assert_eq!(jl, left_jacobian_so3(&phi));
        }
    }

    #[test]
    fn exp_matches_nalgebra_reference() {
        for phi in samples() {
            let reference = Rotation3::new(phi).into_inner();
            assert!((exp_so3(&phi) - reference).norm() < TOL);
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let h = 1e-6;
        for phi in samples() {
            let r = exp_so3(&phi);
            let jl = left_jacobian_so3(&phi);
            let jr = right_jacobian_so3(&phi);
            let jr_inv = right_jacobian_inv_so3(&phi);
            assert!((jr * jr_inv - Matrix3::identity()).norm() < 1e-9);
            for k in 0..3 {
                let mut d = Vector3::zeros();
                d[k] = h;
                // Exp(φ + δ) Exp(φ)ᵀ ≈ Exp(J_l δ); Exp(φ)ᵀ Exp(φ + δ) ≈ Exp(J_r δ).
                let left = log_so3(&(exp_so3(&(phi + d)) * r.transpose())) / h;
                let right = log_so3(&(r.transpose() * exp_so3(&(phi + d)))) / h;
                assert!(
                    (left - jl.column(k)).norm() < 1e-6,
                    "J_l column {k} at {phi:?}"
                );
                assert!(
                    (right - jr.column(k)).norm() < 1e-6,
                    "J_r column {k} at {phi:?}"
                );
                let log_step = (log_so3(&(r * exp_so3(&d))) - phi) / h;
                assert!(
                    (log_step - jr_inv.column(k)).norm() < 1e-5,
                    "J_r⁻¹ column {k}"
                );
            }
        }
    }

    #[test]
    fn skew_is_the_cross_product() {
        let v = Vector3::new(1.0, -2.0, 0.5);
        let w = Vector3::new(0.3, 0.7, -1.1);
        assert!((skew(&v) * w - v.cross(&w)).norm() < TOL);
    }

    #[test]
    fn quaternion_rotation_and_its_jacobian() {
        let uq = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7));
        let q = [uq.w, uq.i, uq.j, uq.k];
        let v = Vector3::new(1.5, -0.2, 0.8);
        assert!((quaternion_rotate(&q, &v) - uq * v).norm() < TOL);
        let j = quaternion_rotate_jacobian(&q, &v);
        let h = 1e-6;
        for k in 0..4 {
            let (mut a, mut b) = (q, q);
            a[k] += h;
            b[k] -= h;
            let numeric = (quaternion_rotate(&a, &v) - quaternion_rotate(&b, &v)) / (2.0 * h);
            assert!((numeric - j.column(k)).norm() < 1e-8, "column {k}");
        }
    }

    #[test]
    fn nearest_rotation_recovers_a_rotation_and_projects_a_perturbed_one() {
        for phi in samples() {
            let r = exp_so3(&phi);
            // A rotation, scaled: itself.
            let n = nearest_rotation(&(r * 3.0)).unwrap();
            assert!((n - r).norm() < TOL, "{phi:?}");
            // R·S with S symmetric positive definite (polar decomposition): R.
            let s = Matrix3::new(2.0, 0.3, -0.1, 0.3, 1.5, 0.2, -0.1, 0.2, 1.0);
            let n = nearest_rotation(&(r * s)).unwrap();
            assert!((n - r).norm() < 1e-12, "{phi:?}");
            // The reference: R maximises tr(Rᵀ m), so no small rotation of it does better.
            let m = r * s + Matrix3::new(0.01, -0.02, 0.0, 0.03, 0.0, 0.01, 0.0, 0.02, -0.01);
            let n = nearest_rotation(&m).unwrap();
            assert!((n.transpose() * n - Matrix3::identity()).norm() < TOL);
            assert!((n.determinant() - 1.0).abs() < TOL);
            let best = (n.transpose() * m).trace();
            for k in 0..3 {
                let mut d = Vector3::zeros();
                d[k] = 1e-4;
                for sign in [1.0, -1.0] {
                    let moved = n * exp_so3(&(d * sign));
                    assert!((moved.transpose() * m).trace() < best);
                }
            }
        }
        // A reflection (det < 0): the determinant is fixed to +1.
        let mirror = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0))
            * exp_so3(&Vector3::new(0.2, 0.1, -0.4));
        let n = nearest_rotation(&mirror).unwrap();
        assert!((n.determinant() - 1.0).abs() < TOL);
        assert!(nearest_rotation(&Matrix3::from_element(f64::NAN)).is_none());
    }

    #[test]
    fn looking_at_puts_the_target_on_the_optical_axis() {
        let (c, t) = (Vector3::new(3.0, -2.0, 5.0), Vector3::new(0.5, 1.0, 0.0));
        let r = rot_cam_from_map_looking_at(&c, &t, &Vector3::z(), 0.4).unwrap();
        let p = r * (t - c);
        assert!(p.x.abs() < 1e-12 && p.y.abs() < 1e-12 && p.z < 0.0, "{p}");
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        assert!(rot_cam_from_map_looking_at(&c, &c, &Vector3::z(), 0.0).is_none());
    }
}
