//! Plane-to-image homographies and the principal distance from them (Zhang 2000), the initial
//! values of a calibration on a planar target when no nominal focal length is given.
//!
//! * [`homography`]: the normalised DLT (Hartley): board points `(X, Y)` and image points
//!   `(x, y)` translated to their centroids and scaled to a mean distance of √2, `A h = 0`
//!   solved by the eigenvector of `AᵀA` with the smallest eigenvalue, the scaling undone.
//!   `(x, y, 1)ᵀ ∼ H (X, Y, 1)ᵀ`.
//! * [`principal_distance_from_homographies`]: with the principal point `(x0, y0)` known (the
//!   frame centre), square pixels and no skew, the image of the absolute conic is
//!   `ω = diag(1, 1, c²)` in coordinates relative to the principal point; with `h1, h2` the
//!   first two columns of `T H` (`T` the shift to the principal point), Zhang's constraints
//!   `h1ᵀ ω⁻¹ h2 = 0` and `h1ᵀ ω⁻¹ h1 = h2ᵀ ω⁻¹ h2` are linear in `w = 1 / c²`:
//!   `(h11 h12 + h21 h22) w + h31 h32 = 0`,
//!   `(h11² + h21² − h12² − h22²) w + h31² − h32² = 0`, solved by least squares over all
//!   images (each row scaled to unit norm). Units: `c` in the units of the image points.

use nalgebra::{DMatrix, Matrix3, SymmetricEigen};

use crate::error::CalibError;

/// The homography mapping board points `(X, Y)` to image points (module doc), `None` with
/// fewer than 4 pairs or a degenerate configuration.
pub fn homography(board: &[[f64; 2]], image: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    let n = board.len();
    if n < 4 || image.len() != n {
        return None;
    }
    let normaliser = |p: &[[f64; 2]]| -> Option<Matrix3<f64>> {
        let cx = p.iter().map(|q| q[0]).sum::<f64>() / n as f64;
        let cy = p.iter().map(|q| q[1]).sum::<f64>() / n as f64;
        let d = p
            .iter()
            .map(|q| ((q[0] - cx).powi(2) + (q[1] - cy).powi(2)).sqrt())
            .sum::<f64>()
            / n as f64;
        if !(d.is_finite() && d > 0.0) {
            return None;
        }
        let s = std::f64::consts::SQRT_2 / d;
        Some(Matrix3::new(
            s,
            0.0,
            -s * cx,
            0.0,
            s,
            -s * cy,
            0.0,
            0.0,
            1.0,
        ))
    };
    let (tb, ti) = (normaliser(board)?, normaliser(image)?);
    let apply = |t: &Matrix3<f64>, p: [f64; 2]| {
        [t[(0, 0)] * p[0] + t[(0, 2)], t[(1, 1)] * p[1] + t[(1, 2)]]
    };
    let mut a = DMatrix::<f64>::zeros(2 * n, 9);
    for k in 0..n {
        let [bx, by] = apply(&tb, board[k]);
        let [ix, iy] = apply(&ti, image[k]);
        let r = 2 * k;
        for (c, v) in [bx, by, 1.0].iter().enumerate() {
            a[(r, c)] = *v;
            a[(r, 6 + c)] = -ix * v;
            a[(r + 1, 3 + c)] = *v;
            a[(r + 1, 6 + c)] = -iy * v;
        }
    }
    let ata = a.transpose() * &a;
    let eigen = SymmetricEigen::try_new(ata, f64::EPSILON, 1000)?;
    let (min, _) = eigen
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    let h = eigen.eigenvectors.column(min);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let full = ti.try_inverse()? * hn * tb;
    let scale = full[(2, 2)];
    (scale.abs() > f64::EPSILON * full.norm()).then(|| full / scale)
}

/// The principal distance from the homographies of several images (module doc), with the
/// principal point `principal` in image coordinates.
pub fn principal_distance_from_homographies(
    homographies: &[Matrix3<f64>],
    principal: [f64; 2],
) -> Result<f64, CalibError> {
    let shift = Matrix3::new(
        1.0,
        0.0,
        -principal[0],
        0.0,
        1.0,
        -principal[1],
        0.0,
        0.0,
        1.0,
    );
    let (mut aa, mut ab) = (0.0, 0.0);
    for h in homographies {
        let h = shift * h;
        let h = h / h.norm();
        let rows = [
            (
                h[(0, 0)] * h[(0, 1)] + h[(1, 0)] * h[(1, 1)],
                h[(2, 0)] * h[(2, 1)],
            ),
            (
                h[(0, 0)].powi(2) + h[(1, 0)].powi(2) - h[(0, 1)].powi(2) - h[(1, 1)].powi(2),
                h[(2, 0)].powi(2) - h[(2, 1)].powi(2),
            ),
        ];
        for (a, b) in rows {
            let norm = (a * a + b * b).sqrt();
            if norm > 0.0 {
                aa += (a / norm).powi(2);
                ab += a * b / (norm * norm);
            }
        }
    }
    let w = -ab / aa;
    if !(w.is_finite() && w > 0.0) {
        return Err(CalibError::InvalidOption {
            name: "homographies",
            value: w,
            message: "the views of the planar target determine no principal distance (all fronto-parallel?)",
        });
    }
    Ok(1.0 / w.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};

    #[test]
    fn principal_distance_of_exact_views() {
        let c = 800.0;
        let pp = [320.0, 240.0];
        let board: Vec<[f64; 2]> = (0..6)
            .flat_map(|r| (0..9).map(move |q| [q as f64, r as f64]))
            .collect();
        let mut hs = Vec::new();
        for (k, (rx, ry)) in [(0.4, 0.1), (-0.3, 0.35), (0.2, -0.45)].iter().enumerate() {
            let rot = Rotation3::from_euler_angles(*rx, *ry, 0.1 * k as f64);
            let t = Vector3::new(-4.0, -2.5, 12.0);
            let image: Vec<[f64; 2]> = board
                .iter()
                .map(|b| {
                    let p = rot * Vector3::new(b[0], b[1], 0.0) + t;
                    [pp[0] + c * p.x / p.z, pp[1] + c * p.y / p.z]
                })
                .collect();
            let h = homography(&board, &image).unwrap();
            let back = h * Vector3::new(board[7][0], board[7][1], 1.0);
            assert!((back.x / back.z - image[7][0]).abs() < 1e-6);
            hs.push(h);
        }
        let f = principal_distance_from_homographies(&hs, pp).unwrap();
        assert!((f - c).abs() < 1e-6 * c, "{f}");
        assert!(homography(&board[..3], &board[..3]).is_none());
    }
}
