//! One GNSS/INS processing run, as `orient ins` does it: the closed-loop forward filter
//! ([`crate::integration::run_forward`]) → optionally the RTS smoother ([`crate::smoother`]) →
//! the epochs to write (every epoch, or one per output interval), and the numbers a summary
//! reports: the body-frame kinematics of each written epoch (for SBET records), the update
//! statistics per measurement kind and the final sensor-error estimates with σ.
//!
//! Everything is SI (s, m, m/s, m/s², rad, rad/s); the file side (KF-GINS configuration and
//! text files, SBET/SMRMSG, display units) is `orient_io::ins_processing`.

use std::time::Instant;

use nalgebra::Vector3;

use crate::error_state::StateSelection;
use crate::integration::{
    run_forward_with_progress, ForwardPass, InitialState, IntegrationOptions, Measurement,
    MeasurementKind,
};
use crate::nhc::NonHolonomic;
use crate::progress::{ignore_progress, ProgressFn};
use crate::sensors::GnssFix;
use crate::smoother::{forward_solution, smooth_with_progress, SolutionEpoch};
use crate::time::GpsTime;
use crate::withheld::{antenna_errors, withhold, FixError};
use crate::zupt::ZuptDetector;
use crate::ImuIncrement;
use crate::InsError;

/// What a processing run does beyond the filter's own settings (which come with the data, e.g.
/// from a KF-GINS configuration). The defaults are those of `orient ins`.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessingOptions {
    /// The error-state blocks (default [`StateSelection::AIMS`], the seed's 21 states).
    pub selection: StateSelection,
    /// Run the RTS smoother after the forward filter (default: forward filter only).
    pub smooth: bool,
    /// Automatic zero-velocity updates with [`ZuptDetector::default`] (default off).
    pub zupt: bool,
    /// Non-holonomic constraints: with the filter settings' own when they have them, else
    /// [`NonHolonomic::default`] (default off: the filter settings decide).
    pub nhc: bool,
    /// Keep one epoch per this interval (s): the first at or after each multiple of it; 0 (the
    /// default) keeps every epoch.
    pub output_interval_s: f64,
    /// GNSS outages imposed on the run, `[start, end)` s from the first IMU epoch: the GNSS
    /// measurements in them are withheld from the filter and the solution is compared with the
    /// withheld fixes ([`crate::withheld`]). Default none.
    pub gnss_outages: Vec<(f64, f64)>,
}

impl Default for ProcessingOptions {
    fn default() -> Self {
        Self {
            selection: StateSelection::AIMS,
            smooth: false,
            zupt: false,
            nhc: false,
            output_interval_s: 0.0,
            gnss_outages: Vec::new(),
        }
    }
}

impl ProcessingOptions {
    /// The filter settings `integration` with this run's state selection, smoother storage and
    /// ZUPT detector.
    pub fn filter_options(&self, integration: &IntegrationOptions) -> IntegrationOptions {
        let mut options = integration.clone();
        options.selection = self.selection;
        options.keep_for_smoother = self.smooth;
        if self.zupt {
            options.zupt = Some(ZuptDetector::default());
        }
        if self.nhc && options.nhc.is_none() {
            options.nhc = Some(NonHolonomic::default());
        }
        options
    }
}

/// The result of [`process`].
#[derive(Debug, Clone)]
pub struct Processed {
    /// The forward pass (layout, updates, final sensor estimates and covariance).
    pub pass: ForwardPass,
    /// The written epochs: smoothed or forward, decimated to the output interval.
    pub epochs: Vec<SolutionEpoch>,
    /// Whether `epochs` are RTS smoothed.
    pub smoothed: bool,
    /// The position fixes withheld by [`ProcessingOptions::gnss_outages`].
    pub withheld: Vec<GnssFix>,
    /// The forward solution's antenna error at each withheld fix.
    pub withheld_forward: Vec<FixError>,
    /// The smoothed solution's antenna error at each withheld fix (with the smoother).
    pub withheld_smoothed: Option<Vec<FixError>>,
    /// Wall-clock time of the forward filter (s).
    pub forward_seconds: f64,
    /// Wall-clock time of the smoother (or of the forward solution) and the decimation (s).
    pub smooth_seconds: f64,
}

/// Runs the forward filter from `initial` over `imu` with `measurements` less those in
/// `options.gnss_outages` (and the smoother when `options.smooth`), compares the solutions with
/// the withheld fixes, and keeps the epochs of `options.output_interval_s`.
pub fn process(
    integration: &IntegrationOptions,
    initial: &InitialState,
    imu: &[ImuIncrement],
    measurements: &[Measurement],
    options: &ProcessingOptions,
) -> Result<Processed, InsError> {
    process_with_progress(
        integration,
        initial,
        imu,
        measurements,
        options,
        &mut ignore_progress,
    )
}

/// [`process`], reporting to `progress` the tasks `"forward filter"` (seconds of data,
/// [`run_forward_with_progress`]) and, with `options.smooth`, `"smoother"` (kept epochs,
/// [`smooth_with_progress`]).
pub fn process_with_progress(
    integration: &IntegrationOptions,
    initial: &InitialState,
    imu: &[ImuIncrement],
    measurements: &[Measurement],
    options: &ProcessingOptions,
    progress: &mut ProgressFn<'_>,
) -> Result<Processed, InsError> {
    let filter_options = options.filter_options(integration);
    let (used, withheld) = withhold(measurements, initial.state.time, &options.gnss_outages);
    let filter_clock = Instant::now();
    let pass = run_forward_with_progress(&filter_options, initial, imu, &used, progress)?;
    let forward_seconds = filter_clock.elapsed().as_secs_f64();
    let smooth_clock = Instant::now();
    let lever = pass.final_sensors.lever_arm_in_body;
    let errors_at_withheld =
        |epochs: &[SolutionEpoch]| antenna_errors(&pass.ellipsoid, epochs, &lever, &withheld);
    let forward = forward_solution(&pass);
    let mut withheld_forward = Vec::new();
    if !withheld.is_empty() {
        withheld_forward = errors_at_withheld(&forward.epochs(&pass).collect::<Vec<_>>());
    }
    let (epochs, withheld_smoothed) = if options.smooth {
        let all: Vec<SolutionEpoch> = smooth_with_progress(&pass, progress)?
            .epochs(&pass)
            .collect();
        let at_withheld = errors_at_withheld(&all);
        (
            decimate(all.into_iter(), options.output_interval_s),
            Some(at_withheld),
        )
    } else {
        (
            decimate(forward.epochs(&pass), options.output_interval_s),
            None,
        )
    };
    let smooth_seconds = smooth_clock.elapsed().as_secs_f64();
    Ok(Processed {
        pass,
        epochs,
        smoothed: options.smooth,
        withheld,
        withheld_forward,
        withheld_smoothed,
        forward_seconds,
        smooth_seconds,
    })
}

/// Every epoch (`interval` ≤ 0) or the first epoch at or after each multiple of `interval` (s).
pub fn decimate(epochs: impl Iterator<Item = SolutionEpoch>, interval: f64) -> Vec<SolutionEpoch> {
    if interval <= 0.0 {
        return epochs.collect();
    }
    let mut next = f64::NEG_INFINITY;
    epochs
        .filter(|e| {
            let t = e.state.time.seconds();
            if t + 1e-9 >= next {
                next = ((t + 1e-9) / interval).floor() * interval + interval;
                true
            } else {
                false
            }
        })
        .collect()
}

/// The body-frame kinematics of one epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyKinematics {
    /// The compensated angular rate `ω_ib^b` (rad/s).
    pub rate_in_body: Vector3<f64>,
    /// The compensated specific force plus normal gravity, `a^b = f^b + C_n^b g^n` (m/s²).
    pub accel_in_body: Vector3<f64>,
}

/// The body-frame rate and acceleration at each epoch, from the IMU interval that ends at or
/// after the epoch, compensated with the pass's final sensor estimates; normal gravity
/// `g^n = (0, 0, γ(φ, h))` of the pass's ellipsoid. An interval of zero length (or no IMU
/// data) gives zeros.
pub fn body_kinematics(
    epochs: &[SolutionEpoch],
    imu: &[ImuIncrement],
    pass: &ForwardPass,
) -> Vec<BodyKinematics> {
    let e = &pass.ellipsoid;
    let sensors = &pass.final_sensors;
    let mut k = 1;
    epochs
        .iter()
        .map(|ep| {
            let s = &ep.state;
            while k + 1 < imu.len() && imu[k].time < s.time - 1e-9 {
                k += 1;
            }
            let (rate, force) = match imu.get(k) {
                Some(raw) => {
                    let inc = sensors.compensate(raw);
                    if inc.dt > 0.0 {
                        (inc.dtheta / inc.dt, inc.dvel / inc.dt)
                    } else {
                        (Vector3::zeros(), Vector3::zeros())
                    }
                }
                None => (Vector3::zeros(), Vector3::zeros()),
            };
            let g = Vector3::new(
                0.0,
                0.0,
                e.normal_gravity(s.position.lat, s.position.height),
            );
            BodyKinematics {
                rate_in_body: rate,
                accel_in_body: force + s.rot_nav_from_body.inverse() * g,
            }
        })
        .collect()
}

/// Counts, innovation RMS and NIS of the updates of one measurement kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateStats {
    /// Accepted, re-acquisitions included.
    pub accepted: usize,
    /// Refused by the χ² gate.
    pub refused: usize,
    /// Accepted by a re-acquisition although over the gate ([`crate::gate`]).
    pub reacquired: usize,
    /// RMS of the accepted innovations, N, E, D (m or m/s).
    pub innovation_rms_ned: [f64; 3],
    /// Mean NIS `νᵀS⁻¹ν` over all updates of the kind (3 for a consistent filter; NaN for none).
    pub mean_nis: f64,
    /// Updates whose NIS is over the gate (the refused and the re-acquisitions).
    pub over_gate: usize,
    /// Mean NIS of the updates within the gate (accepted, not re-acquired): the consistency of
    /// the filter's σ on the measurements it believes, without the outliers and steps it
    /// refused (a little below the dimension for a consistent filter, the χ² tail above the
    /// gate being cut off; NaN for none).
    pub mean_nis_within_gate: f64,
}

/// The [`UpdateStats`] of the measurements of `kind` in `pass`.
pub fn update_stats(pass: &ForwardPass, kind: MeasurementKind) -> UpdateStats {
    let (mut accepted, mut refused, mut sum) = (0, 0, [0.0; 3]);
    let (mut reacquired, mut nis, mut count) = (0, 0.0, 0usize);
    let (mut nis_within, mut within) = (0.0, 0usize);
    for u in pass.updates.iter().filter(|u| u.kind == kind) {
        nis += u.mahalanobis2;
        count += 1;
        if u.accepted && !u.reacquired {
            nis_within += u.mahalanobis2;
            within += 1;
        }
        reacquired += usize::from(u.reacquired);
        if u.accepted {
            accepted += 1;
            for (s, v) in sum.iter_mut().zip(u.innovation.iter()) {
                *s += v * v;
            }
        } else {
            refused += 1;
        }
    }
    UpdateStats {
        accepted,
        refused,
        reacquired,
        innovation_rms_ned: sum.map(|s| (s / accepted.max(1) as f64).sqrt()),
        mean_nis: if count > 0 {
            nis / count as f64
        } else {
            f64::NAN
        },
        over_gate: refused + reacquired,
        mean_nis_within_gate: if within > 0 {
            nis_within / within as f64
        } else {
            f64::NAN
        },
    }
}

/// A sensor-error block of the state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorBlock {
    /// rad/s.
    GyroBias,
    /// m/s².
    AccelBias,
    /// Dimensionless.
    GyroScale,
    /// Dimensionless.
    AccelScale,
    /// m/s² (N, E, D).
    GravityDisturbance,
    /// m (body frame).
    LeverArm,
}

impl SensorBlock {
    /// The name of the block (`gyro_bias`, …, `lever_arm`).
    pub fn name(self) -> &'static str {
        match self {
            SensorBlock::GyroBias => "gyro_bias",
            SensorBlock::AccelBias => "accel_bias",
            SensorBlock::GyroScale => "gyro_scale",
            SensorBlock::AccelScale => "accel_scale",
            SensorBlock::GravityDisturbance => "gravity_disturbance",
            SensorBlock::LeverArm => "lever_arm",
        }
    }
}

/// The final estimate of one sensor block and its σ (the square root of the final covariance's
/// diagonal), SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorBlockEstimate {
    pub block: SensorBlock,
    pub value: Vector3<f64>,
    pub sigma: Vector3<f64>,
}

/// The final estimates of the sensor blocks the state carries, in the order gyro bias,
/// accelerometer bias, gyro scale, accelerometer scale, gravity disturbance, lever arm.
pub fn sensor_estimates(pass: &ForwardPass) -> Vec<SensorBlockEstimate> {
    let (l, s, p) = (&pass.layout, &pass.final_sensors, &pass.final_covariance);
    [
        (SensorBlock::GyroBias, Some(l.gyro_bias), s.gyro_bias),
        (SensorBlock::AccelBias, Some(l.accel_bias), s.accel_bias),
        (SensorBlock::GyroScale, l.gyro_scale, s.gyro_scale),
        (SensorBlock::AccelScale, l.accel_scale, s.accel_scale),
        (
            SensorBlock::GravityDisturbance,
            l.gravity,
            s.gravity_disturbance,
        ),
        (SensorBlock::LeverArm, l.lever_arm, s.lever_arm_in_body),
    ]
    .into_iter()
    .filter_map(|(block, offset, value)| {
        let o = offset?;
        let sigma = Vector3::from_fn(|k, _| {
            p.get((o + k, o + k))
                .map_or(f64::NAN, |v| v.max(0.0).sqrt())
        });
        Some(SensorBlockEstimate {
            block,
            value,
            sigma,
        })
    })
    .collect()
}

/// The GNSS outages of a pass: [`outages`] of its GNSS position measurements (accepted or
/// refused) over its first to last state. A pass without any position measurement is one
/// outage over all its states.
pub fn gnss_outages(pass: &ForwardPass, min_gap_s: f64) -> Vec<(GpsTime, GpsTime)> {
    let (Some(first), Some(last)) = (pass.states.first(), pass.states.last()) else {
        return Vec::new();
    };
    let times: Vec<GpsTime> = pass
        .updates
        .iter()
        .filter(|u| u.kind == MeasurementKind::Position)
        .map(|u| u.time)
        .collect();
    outages(&times, first.time, last.time, min_gap_s)
}

/// The intervals longer than `min_gap_s` between `start`, the measurement `times` (in time
/// order) and `end`: `(start, end)` of each, in time order.
pub fn outages(
    times: &[GpsTime],
    start: GpsTime,
    end: GpsTime,
    min_gap_s: f64,
) -> Vec<(GpsTime, GpsTime)> {
    let mut edges = Vec::with_capacity(times.len() + 2);
    edges.push(start);
    edges.extend_from_slice(times);
    edges.push(end);
    edges
        .windows(2)
        .filter(|w| w[1] - w[0] > min_gap_s)
        .map(|w| (w[0], w[1]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gaps inside, at the start and at the end are found; shorter ones are not.
    #[test]
    fn outages_are_the_long_gaps_including_the_ends() {
        let t = GpsTime;
        let times: Vec<GpsTime> = [5.0, 6.0, 7.0, 20.0, 21.0].map(t).to_vec();
        let found = outages(&times, t(0.0), t(30.0), 2.0);
        assert_eq!(
            found,
            vec![(t(0.0), t(5.0)), (t(7.0), t(20.0)), (t(21.0), t(30.0))]
        );
        assert_eq!(outages(&[], t(0.0), t(1.0), 2.0), vec![]);
        assert_eq!(outages(&[], t(0.0), t(3.0), 2.0), vec![(t(0.0), t(3.0))]);
    }
}
