//! Manifolds: how a parameter block is updated by a step in its tangent space.
//!
//! A parameter block stores `ambient_size` numbers `x`; the solver moves it by a tangent vector
//! `δ` of `tangent_size` numbers through `x ⊞ δ` ([`Manifold::plus`]). Residuals give their
//! Jacobians with respect to the ambient `x`; the solver multiplies them by the *plus Jacobian*
//! `P(x) = ∂(x ⊞ δ)/∂δ |δ=0` (`ambient_size × tangent_size`, row-major) so cost functions never
//! know which manifold their blocks live on (as in Ceres).
//!
//! | manifold | ambient | tangent | `x ⊞ δ` |
//! |---|---|---|---|
//! | [`Euclidean`] | n | n | `x + δ` |
//! | [`So3Quaternion`] | 4: `[w, x, y, z]`, unit | 3 | `q ⊗ q(Exp(δ))` (right perturbation) |
//! | [`So3RotationVector`] | 3: φ | 3 | `Log(Exp(φ) · Exp(δ))` (right perturbation) |
//! | [`Subset`] | n | n − #fixed | `x + Sδ`: only the free components move |
//!
//! The right perturbation means `δ` is a small rotation in the block's own ("from") frame:
//! for `rot_a_from_b`, `rot_a_from_b ⊞ δ = rot_a_from_b · Exp(δ)` with δ in frame b.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use orient_ins::{exp_so3, log_so3, right_jacobian_inv_so3};

/// The update rule of a parameter block (see the module doc for the maths).
pub trait Manifold: Send + Sync + std::fmt::Debug {
    /// Numbers stored in the block.
    fn ambient_size(&self) -> usize;
    /// Degrees of freedom: the length of a step δ.
    fn tangent_size(&self) -> usize;
    /// `out = x ⊞ delta`.
    fn plus(&self, x: &[f64], delta: &[f64], out: &mut [f64]);
    /// `∂(x ⊞ δ)/∂δ` at δ = 0, row-major `ambient_size × tangent_size`.
    fn plus_jacobian(&self, x: &[f64], out: &mut [f64]);
    /// True when `x ⊞ δ = x + δ` (the solver then skips the Jacobian product).
    fn is_euclidean(&self) -> bool {
        false
    }
    /// The ambient component a tangent direction moves alone, when there is one (Euclidean
    /// and subset blocks); `None` for rotations. Used to name parameters in reports.
    fn tangent_to_ambient(&self, k: usize) -> Option<usize> {
        let _ = k;
        None
    }
}

/// `x ⊞ δ = x + δ` on ℝⁿ.
#[derive(Debug, Clone, Copy)]
pub struct Euclidean(pub usize);

impl Manifold for Euclidean {
    fn ambient_size(&self) -> usize {
        self.0
    }
    fn tangent_size(&self) -> usize {
        self.0
    }
    fn plus(&self, x: &[f64], delta: &[f64], out: &mut [f64]) {
        for ((o, a), d) in out.iter_mut().zip(x).zip(delta) {
            *o = a + d;
        }
    }
    fn plus_jacobian(&self, _x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for i in 0..self.0 {
            out[i * self.0 + i] = 1.0;
        }
    }
    fn is_euclidean(&self) -> bool {
        true
    }
    fn tangent_to_ambient(&self, k: usize) -> Option<usize> {
        Some(k)
    }
}

/// A rotation stored as a unit Hamilton quaternion `[w, x, y, z]`, updated on the right:
/// `q ⊞ δ = q ⊗ [cos(|δ|/2), sin(|δ|/2) δ/|δ|]`, renormalised.
///
/// Plus Jacobian at δ = 0: `½ · [−x −y −z; w −z y; z w −x; −y x w]`.
#[derive(Debug, Clone, Copy, Default)]
pub struct So3Quaternion;

impl Manifold for So3Quaternion {
    fn ambient_size(&self) -> usize {
        4
    }
    fn tangent_size(&self) -> usize {
        3
    }
    fn plus(&self, x: &[f64], delta: &[f64], out: &mut [f64]) {
        let q = UnitQuaternion::from_quaternion(Quaternion::new(x[0], x[1], x[2], x[3]));
        let dq = UnitQuaternion::from_scaled_axis(Vector3::new(delta[0], delta[1], delta[2]));
        let r = (q * dq).into_inner();
        out.copy_from_slice(&[r.w, r.i, r.j, r.k]);
    }
    fn plus_jacobian(&self, x: &[f64], out: &mut [f64]) {
        let (w, a, b, c) = (0.5 * x[0], 0.5 * x[1], 0.5 * x[2], 0.5 * x[3]);
        out.copy_from_slice(&[-a, -b, -c, w, -c, b, c, w, -a, -b, a, w]);
    }
}

/// A rotation stored as a rotation vector φ (rad), updated on the right:
/// `φ ⊞ δ = Log(Exp(φ) · Exp(δ))`, plus Jacobian `J_r⁻¹(φ)`.
#[derive(Debug, Clone, Copy, Default)]
pub struct So3RotationVector;

impl Manifold for So3RotationVector {
    fn ambient_size(&self) -> usize {
        3
    }
    fn tangent_size(&self) -> usize {
        3
    }
    fn plus(&self, x: &[f64], delta: &[f64], out: &mut [f64]) {
        let phi = Vector3::new(x[0], x[1], x[2]);
        let d = Vector3::new(delta[0], delta[1], delta[2]);
        let r = log_so3(&(exp_so3(&phi) * exp_so3(&d)));
        out.copy_from_slice(r.as_slice());
    }
    fn plus_jacobian(&self, x: &[f64], out: &mut [f64]) {
        let j = right_jacobian_inv_so3(&Vector3::new(x[0], x[1], x[2]));
        for r in 0..3 {
            for c in 0..3 {
                out[r * 3 + c] = j[(r, c)];
            }
        }
    }
}

/// ℝⁿ with some components held constant: `x ⊞ δ = x + S δ`, where `S` (n × t) scatters the
/// t free components (Ceres's `SubsetManifold`). This is how single parameters of a block are
/// fixed (e.g. K3 of a camera while K1, K2 are estimated).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Subset {
    size: usize,
    /// Indices of the free components, ascending.
    free: Vec<usize>,
}

impl Subset {
    /// `size` components, those in `fixed` held constant. Out-of-range indices are ignored.
    pub fn new(size: usize, fixed: &[usize]) -> Self {
        Self {
            size,
            free: (0..size).filter(|i| !fixed.contains(i)).collect(),
        }
    }

    /// Indices of the free components.
    pub fn free(&self) -> &[usize] {
        &self.free
    }
}

impl Manifold for Subset {
    fn ambient_size(&self) -> usize {
        self.size
    }
    fn tangent_size(&self) -> usize {
        self.free.len()
    }
    fn plus(&self, x: &[f64], delta: &[f64], out: &mut [f64]) {
        out.copy_from_slice(x);
        for (&i, d) in self.free.iter().zip(delta) {
            out[i] += d;
        }
    }
    fn tangent_to_ambient(&self, k: usize) -> Option<usize> {
        self.free.get(k).copied()
    }
    fn plus_jacobian(&self, _x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        let t = self.free.len();
        for (k, &i) in self.free.iter().enumerate() {
            out[i * t + k] = 1.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks `plus_jacobian` against central differences of `plus` at δ = 0.
    fn check_plus_jacobian(m: &dyn Manifold, x: &[f64]) {
        let (a, t) = (m.ambient_size(), m.tangent_size());
        let mut jac = vec![0.0; a * t];
        m.plus_jacobian(x, &mut jac);
        let h = 1e-6;
        let (mut plus, mut minus) = (vec![0.0; a], vec![0.0; a]);
        for k in 0..t {
            let mut d = vec![0.0; t];
            d[k] = h;
            m.plus(x, &d, &mut plus);
            d[k] = -h;
            m.plus(x, &d, &mut minus);
            for i in 0..a {
                let numeric = (plus[i] - minus[i]) / (2.0 * h);
                assert!(
                    (numeric - jac[i * t + k]).abs() < 1e-8,
                    "{m:?} entry ({i},{k}): {numeric} vs {}",
                    jac[i * t + k]
                );
            }
        }
        let zero = vec![0.0; t];
        m.plus(x, &zero, &mut plus);
        for i in 0..a {
            assert!((plus[i] - x[i]).abs() < 1e-14, "x ⊞ 0 = x");
        }
    }

    #[test]
    fn plus_jacobians_match_finite_differences() {
        check_plus_jacobian(&Euclidean(3), &[1.0, -2.0, 3.0]);
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.5, 1.2)).into_inner();
        check_plus_jacobian(&So3Quaternion, &[q.w, q.i, q.j, q.k]);
        check_plus_jacobian(&So3RotationVector, &[0.3, -0.5, 1.2]);
        check_plus_jacobian(&So3RotationVector, &[0.0, 0.0, 0.0]);
        check_plus_jacobian(&Subset::new(5, &[1, 3]), &[1.0, 2.0, 3.0, 4.0, 5.0]);
    }

    #[test]
    fn quaternion_and_rotation_vector_agree() {
        let phi = [0.2, 0.1, -0.4];
        let delta = [0.01, -0.03, 0.02];
        let q = UnitQuaternion::from_scaled_axis(Vector3::from_column_slice(&phi)).into_inner();
        let mut q_out = [0.0; 4];
        So3Quaternion.plus(&[q.w, q.i, q.j, q.k], &delta, &mut q_out);
        let mut phi_out = [0.0; 3];
        So3RotationVector.plus(&phi, &delta, &mut phi_out);
        let from_q = UnitQuaternion::from_quaternion(Quaternion::new(
            q_out[0], q_out[1], q_out[2], q_out[3],
        ))
        .scaled_axis();
        assert!((from_q - Vector3::from_column_slice(&phi_out)).norm() < 1e-14);
    }
}
