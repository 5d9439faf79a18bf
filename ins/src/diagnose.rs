//! Diagnostics of a land-vehicle data set before filtering: the time offset between the IMU
//! and GNSS clocks and the yaw of the IMU axes against the vehicle's (a gross mounting error),
//! each with its σ, from the data alone (no attitude reference, no filter).
//!
//! **Time offset** `L` (s; GNSS time stamps late by `L`: an event the IMU records at `t` has the
//! GNSS stamp `t + L`). Over windows of fixes `k … k+m` (`window_s` long, at least
//! `min_distance` of travel), the GNSS course `ψ_k = atan2(ΔE, ΔN)` stands for the heading at the
//! window's middle `t̄_k`; the course change between two adjacent windows is compared with the
//! integral of the IMU's z rate (body down ≈ heading rate; independent of a yaw mounting):
//! `r_k(L) = wrap(ψ_{k+1} − ψ_k) − ∫_{t̄_k − L}^{t̄_{k+1} − L} ω_z dt`. `L` minimises `Σ r_k²` over a
//! grid of `lag_step` on `[−max_lag, max_lag]`, refined by a parabola through the three best
//! grid points; residuals over 3 RMS (the jumps of the fixes) are dropped once. σ from the cost's
//! curvature: `σ_L² = 2 s² / c''`, `s² = Σ r² / (N − 1)`.
//!
//! **Mounting yaw** `m` (rad, about body down; the IMU x axis points at `m` from the vehicle's
//! forward, e.g. +90°: to its right). A vehicle climbing at pitch `θ` (from the GNSS,
//! `sin θ = −Δh_D / |Δp|` over a window) tilts gravity along its forward axis: the mean
//! "down" direction `u = −f̄/|f̄|` in IMU axes over the window (at `t − L`) has horizontal part
//! `u_xy = R(−m) (−sin θ, sin φ cos θ)`, the roll part uncorrelated with `θ`. The regression
//! `w = Σ u_xy (−sin θ) / Σ sin² θ ≈ (cos m, −sin m)` gives `m = atan2(−w_y, w_x)`, σ from the
//! residuals: `σ_m = σ_u / (|w| √Σ sin² θ)`.

use nalgebra::Vector3;

use crate::geodesy::Ellipsoid;
use crate::integration::ned_difference;
use crate::mechanization::ImuIncrement;
use crate::sensors::GnssFix;
use crate::time::GpsTime;

/// Settings of [`diagnose`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagnoseOptions {
    /// Length of a window of fixes (s).
    pub window_s: f64,
    /// Shortest travel over a window (m).
    pub min_distance: f64,
    /// Largest time offset searched (s).
    pub max_lag: f64,
    /// Grid step of the search (s).
    pub lag_step: f64,
}

impl Default for DiagnoseOptions {
    /// 2 s windows, ≥ 0.5 m of travel, offsets within ±10 s on a 0.02 s grid.
    fn default() -> Self {
        Self {
            window_s: 2.0,
            min_distance: 0.5,
            max_lag: 10.0,
            lag_step: 0.02,
        }
    }
}

/// An estimate with its σ and the number of windows behind it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub sigma: f64,
    pub windows: usize,
}

/// What [`diagnose`] found (`None`: too little motion for that estimate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diagnosis {
    /// GNSS time stamps late against the IMU by this (s).
    pub gnss_late_s: Option<Estimate>,
    /// Yaw of the IMU axes from the vehicle's (rad).
    pub mounting_yaw: Option<Estimate>,
}

/// One window of fixes: middle time, course (rad), horizontal travel (m), sin of the climb.
struct Window {
    start: GpsTime,
    end: GpsTime,
    course: f64,
    sin_climb: f64,
}

fn windows(e: &Ellipsoid, fixes: &[GnssFix], opts: &DiagnoseOptions) -> Vec<Window> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < fixes.len() {
        let Some(j) =
            (k + 1..fixes.len()).find(|&j| fixes[j].time - fixes[k].time >= opts.window_s)
        else {
            break;
        };
        let d = ned_difference(e, &fixes[j].position, &fixes[k].position);
        let horizontal = d.x.hypot(d.y);
        if horizontal >= opts.min_distance {
            out.push(Window {
                start: fixes[k].time,
                end: fixes[j].time,
                course: d.y.atan2(d.x),
                sin_climb: -d.z / d.norm(),
            });
        } else {
            out.push(Window {
                start: fixes[k].time,
                end: fixes[j].time,
                course: f64::NAN,
                sin_climb: f64::NAN,
            });
        }
        k = j;
    }
    out
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// Cumulative `∫ ω_z dt` and `Σ f dt` of the IMU at its record times, for interval sums.
struct Cumulative {
    time: Vec<f64>,
    yaw: Vec<f64>,
    force: Vec<Vector3<f64>>,
    dt: Vec<f64>,
}

impl Cumulative {
    fn new(imu: &[ImuIncrement]) -> Self {
        let mut c = Cumulative {
            time: vec![imu[0].time.seconds()],
            yaw: vec![0.0],
            force: vec![Vector3::zeros()],
            dt: vec![0.0],
        };
        for r in &imu[1..] {
            let k = c.time.len() - 1;
            c.time.push(r.time.seconds());
            c.yaw.push(c.yaw[k] + r.dtheta.z);
            c.force.push(c.force[k] + r.dvel);
            c.dt.push(c.dt[k] + r.dt);
        }
        c
    }

    /// Linear interpolation of the cumulative sums at `t` (`None` outside the data).
    fn at(&self, t: f64) -> Option<(f64, Vector3<f64>, f64)> {
        let (first, last) = (self.time[0], self.time[self.time.len() - 1]);
        if !(first..=last).contains(&t) {
            return None;
        }
        let k = self.time.partition_point(|&x| x < t).max(1);
        let u = (t - self.time[k - 1]) / (self.time[k] - self.time[k - 1]);
        let lerp = |a: f64, b: f64| a + u * (b - a);
        Some((
            lerp(self.yaw[k - 1], self.yaw[k]),
            self.force[k - 1] + (self.force[k] - self.force[k - 1]) * u,
            lerp(self.dt[k - 1], self.dt[k]),
        ))
    }
}

/// Residuals `r_k(L)` of the course changes (see the module documentation).
fn course_residuals(c: &Cumulative, w: &[Window], lag: f64) -> Vec<f64> {
    w.windows(2)
        .filter(|p| p[0].course.is_finite() && p[1].course.is_finite())
        .filter_map(|p| {
            let mid = |x: &Window| 0.5 * (x.start.seconds() + x.end.seconds()) - lag;
            let (a, b) = (c.at(mid(&p[0]))?, c.at(mid(&p[1]))?);
            Some(wrap(p[1].course - p[0].course) - (b.0 - a.0))
        })
        .collect()
}

fn time_offset(c: &Cumulative, w: &[Window], opts: &DiagnoseOptions) -> Option<Estimate> {
    let steps = (opts.max_lag / opts.lag_step).round() as i64;
    let lags: Vec<f64> = (-steps..=steps).map(|k| k as f64 * opts.lag_step).collect();
    let mut keep: Option<f64> = None;
    let mut best = None;
    for _round in 0..2 {
        let cost = |lag: f64| -> (f64, usize) {
            let r = course_residuals(c, w, lag);
            let kept: Vec<f64> = match keep {
                Some(limit) => r.into_iter().filter(|x| x.abs() <= limit).collect(),
                None => r,
            };
            (kept.iter().map(|x| x * x).sum::<f64>(), kept.len())
        };
        let costs: Vec<(f64, usize)> = lags.iter().map(|&l| cost(l)).collect();
        // Compare mean squares: the number of windows inside the data varies with the lag.
        let ms = |k: usize| costs[k].0 / costs[k].1.max(1) as f64;
        let k = (1..lags.len() - 1).min_by(|&a, &b| ms(a).total_cmp(&ms(b)))?;
        let (y0, y1, y2) = (ms(k - 1), ms(k), ms(k + 1));
        let curvature = (y0 - 2.0 * y1 + y2) / (opts.lag_step * opts.lag_step);
        if curvature <= 0.0 {
            return None;
        }
        let lag = lags[k] + 0.5 * opts.lag_step * (y0 - y2) / (y0 - 2.0 * y1 + y2);
        let n = costs[k].1;
        if n < 10 {
            return None;
        }
        // Σr² = n·ms: c'' = n·ms''; s² = n·ms / (n − 1).
        let s2 = n as f64 * y1 / (n as f64 - 1.0);
        let sigma = (2.0 * s2 / (n as f64 * curvature)).sqrt();
        keep = Some(3.0 * y1.sqrt());
        best = Some(Estimate {
            value: lag,
            sigma,
            windows: n,
        });
    }
    best
}

fn mounting_yaw(c: &Cumulative, w: &[Window], lag: f64) -> Option<Estimate> {
    let samples: Vec<(f64, [f64; 2])> = w
        .iter()
        .filter(|x| x.sin_climb.is_finite())
        .filter_map(|x| {
            let (a, b) = (c.at(x.start.seconds() - lag)?, c.at(x.end.seconds() - lag)?);
            let (force, dt) = (b.1 - a.1, b.2 - a.2);
            if dt <= 0.0 {
                return None;
            }
            let down = -(force / dt).normalize();
            Some((-x.sin_climb, [down.x, down.y]))
        })
        .collect();
    let n = samples.len();
    if n < 10 {
        return None;
    }
    let ss: f64 = samples.iter().map(|(s, _)| s * s).sum();
    if ss <= 0.0 {
        return None;
    }
    let wv = samples
        .iter()
        .fold([0.0, 0.0], |acc, (s, u)| {
            [acc[0] + s * u[0], acc[1] + s * u[1]]
        })
        .map(|v| v / ss);
    let norm = wv[0].hypot(wv[1]);
    // Residual scatter of u perpendicular to w (the part that turns m).
    let (px, py) = (-wv[1] / norm, wv[0] / norm);
    let res2: f64 = samples
        .iter()
        .map(|(s, u)| {
            let (rx, ry) = (u[0] - s * wv[0], u[1] - s * wv[1]);
            (rx * px + ry * py).powi(2)
        })
        .sum();
    let sigma_u = (res2 / (n as f64 - 1.0)).sqrt();
    Some(Estimate {
        value: (-wv[1]).atan2(wv[0]),
        sigma: sigma_u / (norm * ss.sqrt()),
        windows: n,
    })
}

/// The time offset and the mounting yaw of `imu` (raw increments in the IMU's axes, time order)
/// and `fixes` (time order).
pub fn diagnose(
    ellipsoid: &Ellipsoid,
    imu: &[ImuIncrement],
    fixes: &[GnssFix],
    opts: &DiagnoseOptions,
) -> Diagnosis {
    if imu.len() < 2 || fixes.len() < 3 {
        return Diagnosis {
            gnss_late_s: None,
            mounting_yaw: None,
        };
    }
    let c = Cumulative::new(imu);
    let w = windows(ellipsoid, fixes, opts);
    let gnss_late_s = time_offset(&c, &w, opts);
    let mounting_yaw = mounting_yaw(&c, &w, gnss_late_s.map_or(0.0, |l| l.value));
    Diagnosis {
        gnss_late_s,
        mounting_yaw,
    }
}
