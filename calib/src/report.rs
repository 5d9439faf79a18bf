//! The human-readable report of an adjustment: σ0 and redundancy, interior orientation with σ
//! and correlations (warning above 0.95), image residuals in px and µm, exterior orientations,
//! object point precision, check points.

pub mod system_calibration;

use std::fmt::Write;

use orient_ba::models::camera::io;
use orient_ba::models::network::{AdjustmentResult, Network};
use orient_ba::summary::sci;

/// Image residuals listed in the report.
const TOP_RESIDUALS: usize = 10;

/// Correlations of interior-orientation parameters above this magnitude are flagged.
pub const HIGH_CORRELATION: f64 = 0.95;

/// One check point: reference and estimate (map units).
#[derive(Debug, Clone, PartialEq)]
pub struct CheckPointLine {
    pub id: u64,
    /// Estimated − reference, per axis.
    pub delta: [f64; 3],
}

/// Pairs of estimated IO parameters of camera `k` whose correlation exceeds
/// [`HIGH_CORRELATION`]: `(name, name, correlation)`.
pub fn high_io_correlations(
    result: &AdjustmentResult,
    k: usize,
) -> Vec<(&'static str, &'static str, f64)> {
    let free = &result.estimated_io[k];
    let corr = &result.camera_correlation[k];
    let mut out = Vec::new();
    for a in 0..free.len() {
        for b in a + 1..free.len() {
            let r = corr[(a, b)];
            if r.abs() > HIGH_CORRELATION {
                out.push((io::NAMES[free[a]], io::NAMES[free[b]], r));
            }
        }
    }
    out
}

/// Image residual RMS of camera-independent observations: `(rms_x, rms_y)` in px.
fn residual_rms_px(net: &Network, result: &AdjustmentResult) -> (f64, f64, f64) {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    let mut s_um = 0.0;
    for (o, r) in net.observations.iter().zip(&result.residuals_mm) {
        if !(r[0].is_finite() && r[1].is_finite()) {
            continue;
        }
        let pitch = net.cameras[net.images[o.image].camera].pixel_mm;
        sx += (r[0] / pitch[0]).powi(2);
        sy += (r[1] / pitch[1]).powi(2);
        s_um += (r[0] * 1e3).powi(2) + (r[1] * 1e3).powi(2);
        n += 1;
    }
    let n = n.max(1) as f64;
    ((sx / n).sqrt(), (sy / n).sqrt(), (s_um / (2.0 * n)).sqrt())
}

/// The report as text. `title` names the project; `seconds` is the end-to-end time.
#[allow(clippy::needless_range_loop)] // parallel per-parameter arrays read clearer by index
pub fn text_report(
    title: &str,
    net: &Network,
    result: &AdjustmentResult,
    check_points: &[CheckPointLine],
    seconds: f64,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "orient adjustment report: {title}");
    let _ = writeln!(s);
    let control = net.points.iter().filter(|p| p.kind.is_control()).count();
    let _ = writeln!(
        s,
        "Network: {} camera(s), {} images, {} object points ({} control), {} image observations",
        net.cameras.len(),
        net.images.len(),
        net.points.len(),
        control,
        net.observations.len()
    );
    let _ = writeln!(
        s,
        "Observations {}  unknowns {}  redundancy {}",
        result.num_observations, result.num_unknowns, result.redundancy
    );
    let _ = writeln!(
        s,
        "Solver: {} iterations, {} ({:.3} s end to end)",
        result.summary.num_iterations(),
        result.summary.termination,
        seconds
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "Sigma0                {:.5}", result.sigma0);
    let _ = writeln!(s, "  image points        {:.5}", result.sigma0_image);
    if let Some(c) = result.sigma0_control {
        let _ = writeln!(s, "  control points      {c:.5}");
    }
    let (rx, ry, um) = residual_rms_px(net, result);
    let _ = writeln!(
        s,
        "Image residual RMS    x {rx:.4} px  y {ry:.4} px  ({um:.3} µm per coordinate)"
    );

    for (k, cam) in net.cameras.iter().enumerate() {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Camera `{}` (pixel {:.6} × {:.6} mm)",
            cam.name, cam.pixel_mm[0], cam.pixel_mm[1]
        );
        for i in 0..io::SIZE {
            let value = cam.iop[i];
            match result.camera_sigma[k][i] {
                Some(sig) => {
                    let _ = writeln!(
                        s,
                        "  {:<3} {:>14} ± {:<10} {}",
                        io::NAMES[i],
                        sci(value, 6),
                        sci(sig, 2),
                        io::UNITS[i]
                    );
                }
                None if value != 0.0 => {
                    let _ = writeln!(
                        s,
                        "  {:<3} {:>14}   (fixed)    {}",
                        io::NAMES[i],
                        sci(value, 6),
                        io::UNITS[i]
                    );
                }
                None => {}
            }
        }
        let free = &result.estimated_io[k];
        if !free.is_empty() {
            let _ = writeln!(s, "  correlations (%):");
            let _ = write!(s, "      ");
            for &i in free {
                let _ = write!(s, "{:>6}", io::NAMES[i]);
            }
            let _ = writeln!(s);
            let corr = &result.camera_correlation[k];
            for (a, &i) in free.iter().enumerate() {
                let _ = write!(s, "  {:<4}", io::NAMES[i]);
                for b in 0..=a {
                    let _ = write!(s, "{:>6.1}", 100.0 * corr[(a, b)]);
                }
                let _ = writeln!(s);
            }
            for (a, b, r) in high_io_correlations(result, k) {
                let _ = writeln!(
                    s,
                    "  WARNING: {a}–{b} correlation {:.1} % (above {:.0} %)",
                    100.0 * r,
                    100.0 * HIGH_CORRELATION
                );
            }
        }
    }

    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Exterior orientation (projection centre ± σ, map units; rotation σ in mdeg)"
    );
    for (k, im) in net.images.iter().enumerate() {
        let (rs, cs) = result.image_sigma[k];
        let c = im.centre_in_map;
        let _ = writeln!(
            s,
            "  {:<16} X0 {:>12.4} ± {:.4}  Y0 {:>12.4} ± {:.4}  Z0 {:>12.4} ± {:.4}  rot ± {:.2} {:.2} {:.2}",
            im.name,
            c.x,
            cs[0],
            c.y,
            cs[1],
            c.z,
            cs[2],
            rs[0].to_degrees() * 1e3,
            rs[1].to_degrees() * 1e3,
            rs[2].to_degrees() * 1e3
        );
    }

    // The largest image residuals (normalised by their σ), as DBAT's top residuals.
    let mut worst: Vec<(f64, usize)> = result
        .residuals_mm
        .iter()
        .zip(&net.observations)
        .enumerate()
        .map(|(k, (r, o))| (r[0].hypot(r[1]) / o.sigma_mm, k))
        .filter(|(v, _)| v.is_finite())
        .collect();
    worst.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    if !worst.is_empty() {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Largest image residuals (|v|/σ; v in px, image x right / y up)"
        );
        for &(norm, k) in worst.iter().take(TOP_RESIDUALS) {
            let o = &net.observations[k];
            let pitch = net.cameras[net.images[o.image].camera].pixel_mm;
            let r = result.residuals_mm[k];
            let _ = writeln!(
                s,
                "  {:<16} point {:>8}  vx {:>8.3}  vy {:>8.3}  |v|/σ {:>6.2}",
                net.images[o.image].name,
                net.points[o.point].id,
                r[0] / pitch[0],
                r[1] / pitch[1],
                norm
            );
        }
    }

    let sig: Vec<[f64; 3]> = result.point_sigma.iter().flatten().copied().collect();
    if !sig.is_empty() {
        let n = sig.len() as f64;
        let rms = |a: usize| (sig.iter().map(|v| v[a] * v[a]).sum::<f64>() / n).sqrt();
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Object points: {} estimated, RMS σ  X {:.5}  Y {:.5}  Z {:.5} (map units)",
            sig.len(),
            rms(0),
            rms(1),
            rms(2)
        );
    }

    if !check_points.is_empty() {
        let _ = writeln!(s);
        let _ = writeln!(s, "Check points (estimated − reference, map units)");
        let mut sum = [0.0; 3];
        for c in check_points {
            let _ = writeln!(
                s,
                "  {:>8}  dx {:>9.4}  dy {:>9.4}  dz {:>9.4}",
                c.id, c.delta[0], c.delta[1], c.delta[2]
            );
            for a in 0..3 {
                sum[a] += c.delta[a] * c.delta[a];
            }
        }
        let n = check_points.len() as f64;
        let _ = writeln!(
            s,
            "  RMS       dx {:>9.4}  dy {:>9.4}  dz {:>9.4}",
            (sum[0] / n).sqrt(),
            (sum[1] / n).sqrt(),
            (sum[2] / n).sqrt()
        );
    }
    s
}
