//! The text report of an adjustment (`orient adjust`, `report.txt` of `--out`), rendered from
//! its [`AdjustmentDocument`] so that the report and the JSON cannot disagree: σ0 and
//! redundancy, interior orientation with σ and correlations (warning above
//! [`orient_calib::report::HIGH_CORRELATION`]), image residuals in px and µm, exterior
//! orientations, the largest residuals, object point precision, check points, the system
//! calibration and the points in the user CRS.

use std::fmt::Write as _;

use orient_ba::models::camera::io;
use orient_ba::summary::sci;
use orient_calib::report::HIGH_CORRELATION;

use crate::adjustment_document::{AdjustmentDocument, SystemCalibrationDocument, DG_STAGES};

impl AdjustmentDocument {
    /// The report as text (module doc).
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "orient adjustment report: {}", self.title);
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Network: {} camera(s), {} images, {} object points ({} control), {} image observations",
            self.num_cameras,
            self.num_images,
            self.num_points,
            self.num_control_points,
            self.num_image_observations
        );
        let _ = writeln!(
            s,
            "Observations {}  unknowns {}  redundancy {}",
            self.num_observations, self.num_unknowns, self.redundancy
        );
        let _ = writeln!(
            s,
            "Solver: {} iterations, {} ({:.3} s end to end)",
            self.iterations, self.termination_message, self.seconds
        );
        let _ = writeln!(s);
        let _ = writeln!(s, "Sigma0                {:.5}", self.sigma0);
        let _ = writeln!(s, "  image points        {:.5}", self.sigma0_image);
        if let Some(c) = self.sigma0_control {
            let _ = writeln!(s, "  control points      {c:.5}");
        }
        let [rx, ry] = self.image_rms_px;
        let _ = writeln!(
            s,
            "Image residual RMS    x {rx:.4} px  y {ry:.4} px  ({:.3} µm per coordinate)",
            self.image_rms_um
        );
        self.cameras_text(&mut s);
        self.orientations_text(&mut s);
        self.residuals_text(&mut s);
        self.reliability_text(&mut s);
        self.robust_text(&mut s);
        self.variance_components_text(&mut s);
        self.snooping_text(&mut s);
        if let Some(rms) = self.point_sigma_rms_m {
            let _ = writeln!(s);
            let _ = writeln!(
                s,
                "Object points: {} estimated, RMS σ  X {:.5}  Y {:.5}  Z {:.5} (map units)",
                self.num_points_with_sigma, rms[0], rms[1], rms[2]
            );
        }
        self.check_points_text(&mut s);
        if let Some(system) = &self.system {
            s.push_str(&system.text());
        }
        if let Some(points) = &self.points_in_crs {
            s.push_str(&points.text());
        }
        s
    }

    fn cameras_text(&self, s: &mut String) {
        for cam in &self.cameras {
            let _ = writeln!(s);
            let _ = writeln!(
                s,
                "Camera `{}` (pixel {:.6} × {:.6} mm)",
                cam.name, cam.pixel_mm[0], cam.pixel_mm[1]
            );
            for i in 0..io::SIZE {
                let value = cam.io.0[i];
                let (name, unit) = (io::NAMES[i], io::UNITS[i]);
                let _ = match cam.sigma.0[i] {
                    Some(sig) => writeln!(
                        s,
                        "  {name:<3} {:>14} ± {:<10} {unit}",
                        sci(value, 6),
                        sci(sig, 2)
                    ),
                    None if value != 0.0 => {
                        writeln!(s, "  {name:<3} {:>14}   (fixed)    {unit}", sci(value, 6))
                    }
                    None => Ok(()),
                };
            }
            if !cam.estimated.is_empty() {
                let _ = writeln!(s, "  correlations (%):");
                let _ = write!(s, "      ");
                for name in &cam.estimated {
                    let _ = write!(s, "{name:>6}");
                }
                let _ = writeln!(s);
                for (a, name) in cam.estimated.iter().enumerate() {
                    let _ = write!(s, "  {name:<4}");
                    for r in cam.correlation[a].iter().take(a + 1) {
                        let _ = write!(s, "{:>6.1}", 100.0 * r);
                    }
                    let _ = writeln!(s);
                }
                for c in &cam.high_correlations {
                    let _ = writeln!(
                        s,
                        "  WARNING: {}–{} correlation {:.1} % (above {:.0} %)",
                        c.a,
                        c.b,
                        100.0 * c.correlation,
                        100.0 * HIGH_CORRELATION
                    );
                }
            }
        }
    }

    fn orientations_text(&self, s: &mut String) {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Exterior orientation (projection centre ± σ, map units; ω φ κ in deg; rotation σ in mdeg)"
        );
        for o in &self.orientations {
            let (c, cs, a, rs) = (
                o.centre_m,
                o.centre_sigma_m,
                o.omega_phi_kappa_deg,
                o.rotation_sigma_mdeg,
            );
            let _ = writeln!(
                s,
                "  {:<16} X0 {:>12.4} ± {:.4}  Y0 {:>12.4} ± {:.4}  Z0 {:>12.4} ± {:.4}  \
                 ω φ κ {:>9.4} {:>9.4} {:>9.4}  rot ± {:.2} {:.2} {:.2}",
                o.image,
                c[0],
                cs[0],
                c[1],
                cs[1],
                c[2],
                cs[2],
                a[0],
                a[1],
                a[2],
                rs[0],
                rs[1],
                rs[2]
            );
        }
    }

    fn residuals_text(&self, s: &mut String) {
        if self.largest_residuals.is_empty() {
            return;
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Largest image residuals (|v|/σ; v in px, image x right / y up; w: Baarda's \
             normalised residuals of x and y)"
        );
        let w = |w: Option<f64>| w.map_or_else(|| "   –".to_string(), |w| format!("{w:>6.2}"));
        for r in &self.largest_residuals {
            let _ = writeln!(
                s,
                "  {:<16} point {:>8}  vx {:>8.3}  vy {:>8.3}  |v|/σ {:>6.2}  w {} {}",
                r.image,
                r.point,
                r.vx_px,
                r.vy_px,
                r.normalised,
                w(r.w[0]),
                w(r.w[1])
            );
        }
    }

    fn reliability_text(&self, s: &mut String) {
        let Some(r) = &self.reliability else {
            return;
        };
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Reliability (w-test α {} %, power {} %: critical |w| {:.2}, δ0 {:.2})",
            100.0 * r.alpha,
            100.0 * r.power,
            r.critical_w,
            r.delta0
        );
        let _ = writeln!(
            s,
            "  Σ redundancy numbers {:.3}, smallest of an image coordinate {}, {} component(s) \
             not testable",
            r.redundancy_sum,
            r.min_image_redundancy
                .map_or_else(|| "–".to_string(), |v| format!("{v:.3}")),
            r.num_not_testable
        );
        if let (Some(w), Some(what)) = (r.largest_w, &r.largest_w_observation) {
            let _ = writeln!(
                s,
                "  {} component(s) with |w| > {:.2} (σ0 = 1), {} with τ = |w|/σ0 > {:.2}; \
                 largest |w| {w:.2}: {what}",
                r.num_failing, r.critical_w, r.num_failing_tau, r.critical_tau
            );
        }
        if let Some(mdb) = r.max_image_mdb_px {
            let _ = writeln!(s, "  largest MDB of an image coordinate {mdb:.2} px");
        }
    }

    fn robust_text(&self, s: &mut String) {
        let Some(r) = &self.robust else {
            return;
        };
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Robust loss {} (scale {} σ) on the image points: smallest weight {:.3}, {} \
             observation(s) weighted below 0.5 (σ0 and the figures above are of the weighted \
             problem)",
            r.loss, r.scale, r.min_weight, r.num_below_half
        );
    }

    fn variance_components_text(&self, s: &mut String) {
        let Some(v) = &self.variance_components else {
            return;
        };
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Variance components (Förstner, {} adjustments{}): estimated σ / given σ",
            v.iterations,
            if v.converged { "" } else { ", not converged" }
        );
        for g in &v.groups {
            let _ = match g.estimated {
                true => writeln!(
                    s,
                    "  {:<16} {:>8.4} ± {:.4}  ({} components, Σr {:.1})",
                    g.group, g.sigma_factor, g.sigma_factor_sigma, g.components, g.redundancy
                ),
                false => writeln!(
                    s,
                    "  {:<16} not estimated (Σr {:.2})",
                    g.group, g.redundancy
                ),
            };
        }
    }

    fn snooping_text(&self, s: &mut String) {
        let Some(d) = &self.snooping else {
            return;
        };
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Data snooping ({}, α {} %; MDB at power {} %): {} observation(s) rejected{}",
            if d.test == "tau" {
                "Pope's τ-test with the a-posteriori σ0"
            } else {
                "Baarda's w-test with σ0 = 1"
            },
            100.0 * d.alpha,
            100.0 * d.power,
            d.rejected.len(),
            if d.stopped_at_limit {
                format!(
                    ", stopped at the limit of {} with |w| still above",
                    d.max_rejections
                )
            } else {
                String::new()
            }
        );
        for r in &d.rejected {
            let mut what = r.kind.clone();
            if let Some(p) = r.point {
                what += &format!(" {p}");
            }
            if let Some(im) = &r.image {
                what += &format!(" in `{im}`");
            }
            let _ = writeln!(
                s,
                "  round {:>3}  {what:<40} {:<5} w {:>8.2}  {} {:>8.2} > {:.2}  r {:.3}  MDB {:.3} {}{}",
                r.round,
                r.component,
                r.w,
                if d.test == "tau" { "τ" } else { "w" },
                r.statistic.abs(),
                r.critical,
                r.redundancy,
                r.mdb,
                r.mdb_unit,
                r.last_ray_image
                    .as_ref()
                    .map_or_else(String::new, |im| format!("  (with its last ray, in `{im}`)"))
            );
        }
        for p in d.rejected_by_point.iter().filter(|p| p.rejected_rays > 1) {
            let _ = writeln!(
                s,
                "  point {}: {} of {} rays rejected{}",
                p.point,
                p.rejected_rays,
                p.rays,
                if p.suspect_control {
                    " — a control point: its coordinates are probably wrong"
                } else {
                    ""
                }
            );
        }
        if let (Some(v), Some(c), Some(what)) = (
            d.largest_remaining,
            d.largest_remaining_critical,
            &d.largest_remaining_observation,
        ) {
            let _ = writeln!(
                s,
                "  largest statistic left {v:.2} (critical {c:.2}): {what}"
            );
        }
    }

    fn check_points_text(&self, s: &mut String) {
        let Some(rms) = self.check_point_rms_m else {
            return;
        };
        let _ = writeln!(s);
        let _ = writeln!(s, "Check points (estimated − reference, map units)");
        for c in &self.check_points {
            let _ = writeln!(
                s,
                "  {:>8}  dx {:>9.4}  dy {:>9.4}  dz {:>9.4}",
                c.id, c.dx_m, c.dy_m, c.dz_m
            );
        }
        let _ = writeln!(
            s,
            "  RMS       dx {:>9.4}  dy {:>9.4}  dz {:>9.4}",
            rms[0], rms[1], rms[2]
        );
    }
}

/// A value with its σ for reports; `None`: fixed.
fn pm(value: f64, sigma: Option<f64>, scale: f64, digits: usize) -> String {
    match sigma {
        Some(s) => format!("{:+.d$} ± {:.d$}", value * scale, s * scale, d = digits),
        None => format!("{:+.d$} (fixed)", value * scale, d = digits),
    }
}

/// Three report rows `name value ± σ` of a 3-vector (σ `None`: fixed).
fn axis_rows(
    s: &mut String,
    names: [&str; 3],
    value: [f64; 3],
    sigma: Option<[f64; 3]>,
    digits: usize,
) {
    for (a, name) in names.iter().enumerate() {
        let _ = writeln!(
            s,
            "    {name:<12} {}",
            pm(value[a], sigma.map(|v| v[a]), 1.0, digits)
        );
    }
}

impl SystemCalibrationDocument {
    /// The system-calibration section: boresight angles about the camera axes relative to the
    /// mounting (″), the offset of the projection centre from the IMU in the body frame (m),
    /// the time offset (ms), each with σ; the correlations, the IO–boresight correlations, the
    /// determinability warnings, and the DG check points.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "System calibration (GPS/INS: {}; mounting {} ({}), map origin {})",
            self.gnss_ins_input,
            self.mounting.as_deref().unwrap_or("?"),
            self.mounting_source,
            self.map_origin_deg_m.map_or_else(
                || "not needed".to_string(),
                |o| format!("{:.9}° {:.9}° {:.3} m", o[0], o[1], o[2])
            )
        );
        let _ = writeln!(
            s,
            "  boresight angles about the camera axes, relative to the mounting (″):"
        );
        axis_rows(
            &mut s,
            ["δ (cam x)", "δ (cam y)", "δ (cam z)"],
            self.boresight_arcsec,
            self.boresight_arcsec_sigma,
            2,
        );
        let _ = writeln!(
            s,
            "  offset (lever arm) of the projection centre from the IMU, body axes (m):"
        );
        axis_rows(
            &mut s,
            ["x forward", "y right", "z down"],
            self.lever_arm_m,
            self.lever_arm_m_sigma,
            4,
        );
        let _ = writeln!(
            s,
            "  time offset (t_ins = t_camera + dt, ms): {}",
            pm(self.time_offset_s, self.time_offset_s_sigma, 1e3, 3)
        );
        let corr = &self.boresight_correlation;
        if !corr.names.is_empty() {
            let _ = writeln!(s, "  correlations (%):");
            for (i, name) in corr.names.iter().enumerate() {
                let _ = write!(s, "    {name:<28}");
                for r in corr.matrix[i].iter().take(i + 1) {
                    let _ = write!(s, "{:>7.1}", 100.0 * r);
                }
                let _ = writeln!(s);
            }
        }
        for c in &self.io_boresight_correlations {
            let _ = writeln!(
                s,
                "  IO–boresight correlation {} – {}: {:+.1} %",
                c.a,
                c.b,
                100.0 * c.correlation
            );
        }
        for w in &self.boresight_warnings {
            let _ = writeln!(s, "  WARNING: {w}");
        }
        if !self.dg_check_points.is_empty() {
            let _ = writeln!(
                s,
                "  direct georeferencing, check points intersected (RMS m)      E       N       H     |d|"
            );
            for stage in DG_STAGES {
                if let Some(c) = self.dg_check_points.get(stage) {
                    let _ = writeln!(
                        s,
                        "    {:<56} {:7.3} {:7.3} {:7.3} {:7.3}",
                        c.label, c.rms_m[0], c.rms_m[1], c.rms_m[2], c.rms_length_m
                    );
                }
            }
        }
        s
    }
}
