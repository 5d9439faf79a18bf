//! The distortion curves of a calibrated camera with their σ, for plots (the HTML report of
//! `orient_io::html_report`).
//!
//! With `r` the radial distance from the principal point (mm) and the parameters of
//! [`orient_ba::models::camera::io`] (K1 mm⁻², K2 mm⁻⁴, K3 mm⁻⁶, P1, P2 mm⁻¹):
//!
//! * radial distortion `Δr(r) = K1 r³ + K2 r⁵ + K3 r⁷` (mm, along the radius);
//! * decentring distortion profile `P(r) = r² √(P1² + P2²)` (mm; Brown's profile function, the
//!   largest decentring displacement at radius `r` over all directions).
//!
//! σ is propagated from the IO covariance `C = diag(σ) R diag(σ)` (σ and correlation `R` of the
//! estimated parameters, [`AdjustmentResult::camera_sigma`],
//! [`AdjustmentResult::camera_correlation`]): `σ² = J C Jᵀ` with
//! `J_Δr = [r³, r⁵, r⁷]` on (K1, K2, K3) and `J_P = r² [P1, P2] / √(P1² + P2²)` on (P1, P2)
//! (at P1 = P2 = 0, where `P` is not differentiable, `σ_P = r² √(λ_max)` of the 2 × 2 block:
//! the largest σ over all directions). Parameters held fixed have σ 0.

use nalgebra::DMatrix;
use orient_ba::models::camera::{io, InteriorOrientation};
use orient_ba::models::network::{AdjustmentResult, Network};

/// The curves of one camera sampled over `r ∈ [0, r_max]` (mm).
#[derive(Debug, Clone, PartialEq)]
pub struct DistortionCurves {
    pub r_mm: Vec<f64>,
    /// `Δr(r)` and its σ (mm).
    pub radial_mm: Vec<f64>,
    pub radial_sigma_mm: Vec<f64>,
    /// `P(r)` and its σ (mm).
    pub decentring_mm: Vec<f64>,
    pub decentring_sigma_mm: Vec<f64>,
}

/// The σ and correlations of one camera's estimated IO, as an adjustment reports them.
#[derive(Debug, Clone, Copy)]
pub struct IoPrecision<'a> {
    /// σ per [`io`] parameter (`None`: fixed).
    pub sigma: &'a [Option<f64>; io::SIZE],
    /// The estimated parameters, in the order of `correlation`.
    pub estimated: &'a [usize],
    pub correlation: &'a DMatrix<f64>,
}

impl<'a> IoPrecision<'a> {
    /// Camera `camera` of `result`; `None` when the result has no such camera.
    pub fn of(result: &'a AdjustmentResult, camera: usize) -> Option<Self> {
        Some(Self {
            sigma: result.camera_sigma.get(camera)?,
            estimated: result.estimated_io.get(camera)?,
            correlation: result.camera_correlation.get(camera)?,
        })
    }

    /// The covariance of the parameters `params` (σ of a fixed one 0).
    pub fn covariance<const N: usize>(&self, params: [usize; N]) -> [[f64; N]; N] {
        let sigma = |p: usize| self.sigma[p].unwrap_or(0.0);
        let position = |p: usize| self.estimated.iter().position(|&q| q == p);
        let mut c = [[0.0; N]; N];
        for (i, &a) in params.iter().enumerate() {
            for (j, &b) in params.iter().enumerate() {
                let rho = match (position(a), position(b)) {
                    _ if a == b => 1.0,
                    (Some(pa), Some(pb)) => self.correlation.get((pa, pb)).copied().unwrap_or(0.0),
                    _ => 0.0,
                };
                c[i][j] = sigma(a) * sigma(b) * rho;
            }
        }
        c
    }
}

/// `J C Jᵀ` for a row `j`.
fn quadratic<const N: usize>(j: &[f64; N], c: &[[f64; N]; N]) -> f64 {
    let mut s = 0.0;
    for (a, ja) in j.iter().enumerate() {
        for (b, jb) in j.iter().enumerate() {
            s += ja * c[a][b] * jb;
        }
    }
    s
}

/// The curves of camera `camera` of the adjusted `net` (module doc); `None` without that
/// camera.
pub fn camera_distortion_curves(
    net: &Network,
    result: &AdjustmentResult,
    camera: usize,
    r_max_mm: f64,
    samples: usize,
) -> Option<DistortionCurves> {
    let iop = &net.cameras.get(camera)?.iop;
    let precision = IoPrecision::of(result, camera)?;
    Some(distortion_curves(iop, &precision, r_max_mm, samples))
}

/// The curves of `iop` with `precision` at `samples` (≥ 2) radii from 0 to `r_max_mm`
/// (module doc).
pub fn distortion_curves(
    iop: &InteriorOrientation,
    precision: &IoPrecision<'_>,
    r_max_mm: f64,
    samples: usize,
) -> DistortionCurves {
    let value = |p: usize| iop[p];
    let (k1, k2, k3, p1, p2) = (
        value(io::K1),
        value(io::K2),
        value(io::K3),
        value(io::P1),
        value(io::P2),
    );
    let radial_cov = precision.covariance([io::K1, io::K2, io::K3]);
    let decentring_cov = precision.covariance([io::P1, io::P2]);
    let p_norm = p1.hypot(p2);
    // Largest eigenvalue of the symmetric 2 × 2 block.
    let [[a, b], [_, d]] = decentring_cov;
    let lambda_max = 0.5 * (a + d) + (0.25 * (a - d).powi(2) + b * b).sqrt();
    let n = samples.max(2);
    let mut curves = DistortionCurves {
        r_mm: Vec::with_capacity(n),
        radial_mm: Vec::with_capacity(n),
        radial_sigma_mm: Vec::with_capacity(n),
        decentring_mm: Vec::with_capacity(n),
        decentring_sigma_mm: Vec::with_capacity(n),
    };
    for k in 0..n {
        let r = r_max_mm * k as f64 / (n - 1) as f64;
        let (r2, r3) = (r * r, r * r * r);
        let j_radial = [r3, r3 * r2, r3 * r2 * r2];
        let radial = k1 * j_radial[0] + k2 * j_radial[1] + k3 * j_radial[2];
        let decentring_var = if p_norm > 0.0 {
            quadratic(&[r2 * p1 / p_norm, r2 * p2 / p_norm], &decentring_cov)
        } else {
            r2 * r2 * lambda_max
        };
        curves.r_mm.push(r);
        curves.radial_mm.push(radial);
        curves
            .radial_sigma_mm
            .push(quadratic(&j_radial, &radial_cov).max(0.0).sqrt());
        curves.decentring_mm.push(r2 * p_norm);
        curves
            .decentring_sigma_mm
            .push(decentring_var.max(0.0).sqrt());
    }
    curves
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An IO with K1, K2 and P1, P2 estimated, their σ and correlations.
    fn camera() -> (InteriorOrientation, [Option<f64>; io::SIZE], DMatrix<f64>) {
        let mut iop = [0.0; io::SIZE];
        iop[io::C] = 10.0;
        iop[io::K1] = -2.0e-4;
        iop[io::K2] = 3.0e-7;
        iop[io::P1] = 1.0e-5;
        iop[io::P2] = -2.0e-5;
        let mut sigma = [None; io::SIZE];
        sigma[io::K1] = Some(1.0e-6);
        sigma[io::K2] = Some(2.0e-9);
        sigma[io::P1] = Some(3.0e-7);
        sigma[io::P2] = Some(4.0e-7);
        let mut r = DMatrix::identity(4, 4);
        r[(0, 1)] = -0.9;
        r[(1, 0)] = -0.9;
        r[(2, 3)] = 0.3;
        r[(3, 2)] = 0.3;
        (InteriorOrientation::from(iop), sigma, r)
    }

    const ESTIMATED: [usize; 4] = [io::K1, io::K2, io::P1, io::P2];

    /// The curves and their σ against central-difference Jacobians of Δr and P times the
    /// covariance, computed here apart from the module's closed-form Jacobians.
    #[test]
    fn sigma_bands_are_the_propagated_io_covariance() {
        let (iop, sigma, correlation) = camera();
        let precision = IoPrecision {
            sigma: &sigma,
            estimated: &ESTIMATED,
            correlation: &correlation,
        };
        let curves = distortion_curves(&iop, &precision, 5.0, 11);
        assert_eq!(curves.r_mm.len(), 11);
        assert_eq!(curves.radial_sigma_mm[0], 0.0);
        let k = 8;
        let r = curves.r_mm[k];
        let f = |v: &InteriorOrientation| {
            (
                v[io::K1] * r.powi(3) + v[io::K2] * r.powi(5) + v[io::K3] * r.powi(7),
                r * r * v[io::P1].hypot(v[io::P2]),
            )
        };
        let mut jr = [0.0; 4];
        let mut jp = [0.0; 4];
        for (i, &p) in ESTIMATED.iter().enumerate() {
            let h = 1e-3 * iop[p].abs();
            let (mut a, mut b) = (iop, iop);
            a[p] += h;
            b[p] -= h;
            jr[i] = (f(&a).0 - f(&b).0) / (2.0 * h);
            jp[i] = (f(&a).1 - f(&b).1) / (2.0 * h);
        }
        let s = [1.0e-6, 2.0e-9, 3.0e-7, 4.0e-7];
        let var = |j: &[f64; 4]| {
            let mut v = 0.0;
            for a in 0..4 {
                for b in 0..4 {
                    v += j[a] * s[a] * correlation[(a, b)] * s[b] * j[b];
                }
            }
            v.sqrt()
        };
        let (radial, decentring) = f(&iop);
        assert!((curves.radial_mm[k] - radial).abs() < 1e-15);
        assert!((curves.decentring_mm[k] - decentring).abs() < 1e-15);
        assert!((curves.radial_sigma_mm[k] / var(&jr) - 1.0).abs() < 1e-6);
        assert!((curves.decentring_sigma_mm[k] / var(&jp) - 1.0).abs() < 1e-6);
    }

    /// Without decentring parameters the band is the largest σ over all directions; a fixed
    /// parameter (K3) contributes nothing.
    #[test]
    fn zero_decentring_uses_the_largest_sigma() {
        let (mut iop, sigma, correlation) = camera();
        iop[io::P1] = 0.0;
        iop[io::P2] = 0.0;
        let precision = IoPrecision {
            sigma: &sigma,
            estimated: &ESTIMATED,
            correlation: &correlation,
        };
        let curves = distortion_curves(&iop, &precision, 2.0, 2);
        let (a, d, b): (f64, f64, f64) = (9.0e-14, 16.0e-14, 0.3 * 3.0e-7 * 4.0e-7);
        let lambda = 0.5 * (a + d) + (0.25 * (a - d) * (a - d) + b * b).sqrt();
        assert_eq!(curves.decentring_mm[1], 0.0);
        assert!((curves.decentring_sigma_mm[1] / (4.0 * lambda.sqrt()) - 1.0).abs() < 1e-9);
        assert_eq!(precision.covariance([io::K3])[0][0], 0.0);
    }
}
