//! In-motion alignment of a land vehicle from GNSS fixes and the IMU, coarse to fine: the
//! coarse stage here gives the whole initial state without any prior attitude (so an initial
//! heading that is wrong by any amount, even 180°, does not reach the filter); the fine stage is
//! the filter itself (GNSS and, for a wheeled vehicle, [`crate::nhc`]), whose linear error state
//! then only has to absorb the coarse stage's few-degree errors.
//!
//! Coarse stage, at the first fix `j` with a fix at least `baseline_s` before it showing a
//! horizontal speed ≥ `min_speed`, and a speed at `j` itself ≥ `min_speed`:
//! * velocity and acceleration at `j` from the fixes `j−2, j−1, j` (NED, antenna; the lever-arm
//!   rate neglected): `v₁ = Δp(j−1, j)/Δt₁`, `v₂ = Δp(j−2, j−1)/Δt₂`,
//!   `a = (v₁ − v₂) / ((Δt₁ + Δt₂)/2)`, `v = v₁ + a Δt₁/2`;
//! * heading `ψ = atan2(v_E, v_N)` (the GNSS course: the vehicle points where it moves),
//!   σ `max(heading_sigma_floor, σ_v / |v_NE|)`;
//! * roll and pitch by levelling the mean specific force `f̄^b` between the midpoints of the two
//!   fix intervals (where `a` is the mean acceleration) against the specific force the GNSS acceleration predicts, `f^n = a − g^n` (TRIAD with
//!   the pairs `f^n ↔ f̄^b` and course `(cos ψ, sin ψ, 0) ↔ x^b`): an acceleration of the
//!   vehicle does not tilt the alignment (3 m/s² would be 17° by plain levelling); σ
//!   `level_sigma`; an epoch where `|f̄^b|` and `|f^n|` differ by more than `max_force_mismatch`
//!   is skipped (a jump of the fixes, not a motion the IMU felt);
//! * position: the fix minus `C_b^n l^b`, moved by `v · (t₀ − t_j)` to the first IMU epoch `t₀` at
//!   or after the fix, where the filter starts; σ `σ_fix + |v| · 0.1 s`.

use nalgebra::{UnitQuaternion, Vector3};

use crate::alignment::triad;
use crate::error::{AlignmentError, InsError};
use crate::euler::roll_pitch_heading_from_rot_nav_from_body;
use crate::geodesy::Ellipsoid;
use crate::integration::{ned_difference, InitialState, SensorEstimate};
use crate::mechanization::{ImuIncrement, NavState};
use crate::sensors::GnssFix;

/// Settings of the coarse stage (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionAlignment {
    /// Smallest horizontal speed between the two fixes (m/s).
    pub min_speed: f64,
    /// Shortest time between the two fixes (s).
    pub baseline_s: f64,
    /// Smallest heading σ (rad): the side slip and the course's own noise.
    pub heading_sigma_floor: f64,
    /// σ of roll and pitch (rad).
    pub level_sigma: f64,
    /// Largest difference between `|f̄^b|` (IMU) and `|a − g^n|` (GNSS) (m/s²): a jump of the
    /// fixes shows as an acceleration the IMU did not feel, and that epoch is skipped.
    pub max_force_mismatch: f64,
}

impl Default for MotionAlignment {
    /// 0.2 m/s over at least 2 s, heading σ ≥ 5°, roll/pitch σ 3°, force mismatch ≤ 0.3 m/s².
    fn default() -> Self {
        Self {
            min_speed: 0.2,
            baseline_s: 2.0,
            heading_sigma_floor: 5f64.to_radians(),
            level_sigma: 3f64.to_radians(),
            max_force_mismatch: 0.3,
        }
    }
}

/// The coarse alignment: the index of the first IMU record used (the filter's start) and the
/// initial state there (`sensors`: the initial sensor estimates, kept).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aligned {
    pub start_index: usize,
    pub initial: InitialState,
    /// Course heading, roll, pitch (rad) and the speed (m/s) it was taken at.
    pub heading: f64,
    pub roll: f64,
    pub pitch: f64,
    pub speed: f64,
}

/// The coarse stage over `imu` (time order) and `fixes` (time order) with the antenna lever arm
/// `lever_arm_in_body` (m, forward-right-down).
pub fn align_in_motion(
    ellipsoid: &Ellipsoid,
    imu: &[ImuIncrement],
    fixes: &[GnssFix],
    lever_arm_in_body: &Vector3<f64>,
    sensors: SensorEstimate,
    opts: &MotionAlignment,
) -> Result<Aligned, InsError> {
    let no_motion = AlignmentError::NoMotion {
        baseline: opts.baseline_s,
        min: opts.min_speed,
    };
    let (Some(first), Some(last)) = (imu.first(), imu.last()) else {
        return Err(AlignmentError::NoData.into());
    };
    let mut i = 0;
    for j in 2..fixes.len() {
        let fj = &fixes[j];
        if fj.time <= first.time {
            continue;
        }
        if fj.time >= last.time {
            break;
        }
        while i + 1 < j && fj.time - fixes[i + 1].time >= opts.baseline_s {
            i += 1;
        }
        let fi = &fixes[i];
        let dt = fj.time - fi.time;
        if dt < opts.baseline_s {
            continue;
        }
        let d = ned_difference(ellipsoid, &fj.position, &fi.position);
        if d.x.hypot(d.y) / dt < opts.min_speed {
            continue;
        }
        // Velocity and acceleration at fix j from the fixes j-2, j-1, j.
        let (f1, f2) = (&fixes[j - 1], &fixes[j - 2]);
        let (dt1, dt2) = (fj.time - f1.time, f1.time - f2.time);
        if dt1 <= 0.0 || dt2 <= 0.0 {
            continue;
        }
        let v_last = ned_difference(ellipsoid, &fj.position, &f1.position) / dt1;
        let v_prev = ned_difference(ellipsoid, &f1.position, &f2.position) / dt2;
        let accel = (v_last - v_prev) / (0.5 * (dt1 + dt2));
        let vel = v_last + accel * (0.5 * dt1);
        let speed = vel.x.hypot(vel.y);
        if speed < opts.min_speed {
            continue;
        }
        let heading = vel.y.atan2(vel.x);
        let start_index = imu.partition_point(|r| r.time < fj.time);
        // The IMU over the interval whose mean acceleration `a` is: between the midpoints.
        let (from, to) = (f2.time + 0.5 * dt2, fj.time - 0.5 * dt1);
        let window: Vec<&ImuIncrement> = imu
            .iter()
            .filter(|r| r.time > from && r.time <= to)
            .collect();
        let duration: f64 = window.iter().map(|r| r.dt).sum();
        if duration <= 0.0 {
            continue;
        }
        let f_body = window
            .iter()
            .fold(Vector3::zeros(), |s, r| s + sensors.compensate(r).dvel)
            / duration;
        // Levelling against the specific force the GNSS acceleration predicts,
        // f^n = a^n − g^n, with the body x axis along the course (TRIAD: the force exact, the
        // heading as far as it is perpendicular to it).
        let g = ellipsoid.normal_gravity(fj.position.lat, fj.position.height);
        let f_nav = accel - Vector3::new(0.0, 0.0, g);
        if (f_body.norm() - f_nav.norm()).abs() > opts.max_force_mismatch {
            continue;
        }
        let forward = Vector3::new(heading.cos(), heading.sin(), 0.0);
        let (Some(nav), Some(body)) = (
            triad(&f_nav, &forward),
            triad(&f_body, &Vector3::new(1.0, 0.0, 0.0)),
        ) else {
            continue;
        };
        let rot = nav * body.transpose();
        let (roll, pitch, heading) = roll_pitch_heading_from_rot_nav_from_body(&rot);
        let start = &imu[start_index];
        let antenna_to_imu = -(rot * lever_arm_in_body) + vel * (start.time - fj.time);
        let position = fj
            .position
            .moved(&ellipsoid.geodetic_rate(&fj.position, &antenna_to_imu), 1.0);
        let sigma_fix = Vector3::from(fj.sigma_ned);
        let sigma_vel = sigma_fix.map(|s| 2.0 * s / dt1) + Vector3::repeat(0.05 * speed);
        let sigma_heading = (sigma_vel.x.hypot(sigma_vel.y) / speed).max(opts.heading_sigma_floor);
        return Ok(Aligned {
            start_index,
            initial: InitialState {
                state: NavState {
                    time: start.time,
                    position,
                    vel_in_ned: vel,
                    rot_nav_from_body: UnitQuaternion::from_matrix(&rot),
                },
                sigma_pos_ned: sigma_fix.add_scalar(0.1 * speed),
                sigma_vel_ned: sigma_vel,
                sigma_att_ned: Vector3::new(opts.level_sigma, opts.level_sigma, sigma_heading),
                sensors,
            },
            heading,
            roll,
            pitch,
            speed,
        });
    }
    Err(no_motion.into())
}
