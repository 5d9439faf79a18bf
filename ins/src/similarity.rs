//! The similarity (Helmert) transformation between two point sets, fitted in closed form.
//!
//! ```text
//! y ≈ s · R · x + t                              (x in frame a, y in frame b, R = rot_b_from_a)
//! x̄, ȳ the centroids,  Σ_xy = 1/n Σ (yᵢ − ȳ)(xᵢ − x̄)ᵀ,  σ²_x = 1/n Σ |xᵢ − x̄|²
//! R = nearest_rotation(Σ_xy) = U · diag(1, 1, d) · Vᵀ     (Σ_xy = U D Vᵀ, d = sign det(U Vᵀ))
//! s = tr(diag(1, 1, d) · D) / σ²_x,   t = ȳ − s · R · x̄
//! ```
//!
//! Umeyama (1991), "Least-squares estimation of transformation parameters between two point
//! patterns": the least-squares minimiser of `Σ |yᵢ − (s R xᵢ + t)|²`. The units of `t` are those
//! of `y`; `s` is unitless when both sets share a unit.

use nalgebra::{Matrix3, Point3, Vector3};

use crate::rotation::procrustes;

/// `y = scale · rot · x + shift`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    pub scale: f64,
    /// `R`, from the frame of `x` to the frame of `y`.
    pub rot: Matrix3<f64>,
    pub shift: Vector3<f64>,
}

impl Similarity {
    /// `s · R · x + t`.
    pub fn apply(&self, x: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.scale * (self.rot * x.coords) + self.shift)
    }
}

/// The similarity fitting `x` onto `y` in least squares (see the module doc). `None` when the
/// sets are empty or of different lengths, when the points `x` all coincide, or when the data
/// are not finite.
pub fn fit_similarity(x: &[Point3<f64>], y: &[Point3<f64>]) -> Option<Similarity> {
    if x.is_empty() || x.len() != y.len() {
        return None;
    }
    let n = x.len() as f64;
    let mx = x.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    let my = y.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    let mut sigma = Matrix3::zeros();
    let mut var_x = 0.0;
    for (a, b) in x.iter().zip(y) {
        let (dx, dy) = (a.coords - mx, b.coords - my);
        sigma += dy * dx.transpose();
        var_x += dx.norm_squared();
    }
    sigma /= n;
    var_x /= n;
    if !(var_x > 0.0 && var_x.is_finite()) {
        return None;
    }
    let (rot, signed_singular_values) = procrustes(&sigma)?;
    let scale = signed_singular_values.sum() / var_x;
    let shift = my - scale * rot * mx;
    shift
        .iter()
        .all(|v| v.is_finite())
        .then_some(Similarity { scale, rot, shift })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exp_so3;

    fn points() -> Vec<Point3<f64>> {
        (0..12)
            .map(|k| {
                let f = k as f64;
                Point3::new((0.7 * f).sin(), (1.3 * f).cos(), 0.4 * (0.5 * f).sin())
            })
            .collect()
    }

    #[test]
    fn a_known_similarity_is_recovered_and_round_trips() {
        let truth = Similarity {
            scale: 1.7,
            rot: exp_so3(&Vector3::new(0.4, -1.2, 2.1)),
            shift: Vector3::new(100.0, -20.0, 3.5),
        };
        let x = points();
        let y: Vec<_> = x.iter().map(|p| truth.apply(p)).collect();
        let fit = fit_similarity(&x, &y).unwrap();
        assert!((fit.scale - truth.scale).abs() < 1e-13);
        assert!((fit.rot - truth.rot).norm() < 1e-13);
        assert!((fit.shift - truth.shift).norm() < 1e-11);
        // The inverse fit undoes it.
        let back = fit_similarity(&y, &x).unwrap();
        for p in &x {
            assert!((back.apply(&fit.apply(p)) - p).norm() < 1e-12);
        }
    }

    #[test]
    fn a_mirrored_set_still_gives_a_rotation_and_bad_input_is_none() {
        let x = points();
        let y: Vec<_> = x.iter().map(|p| Point3::new(p.x, p.y, -p.z)).collect();
        let fit = fit_similarity(&x, &y).unwrap();
        assert!((fit.rot.determinant() - 1.0).abs() < 1e-12);
        assert!(fit_similarity(&x, &y[..3]).is_none());
        assert!(fit_similarity(&[], &[]).is_none());
        let same = vec![Point3::new(1.0, 2.0, 3.0); 4];
        assert!(fit_similarity(&same, &y[..4]).is_none());
        let mut nan = x.clone();
        nan[0].x = f64::NAN;
        assert!(fit_similarity(&nan, &y).is_none());
    }
}
