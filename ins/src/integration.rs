//! The loosely coupled GNSS/INS filter: strapdown mechanization of the compensated IMU
//! increments, an error-state Kalman filter ([`crate::error_state`]) with closed-loop feedback,
//! GNSS position and velocity updates with the lever arm, zero-velocity updates, non-holonomic
//! constraints ([`crate::nhc`]), χ² gating with
//! re-acquisition after a run of refusals ([`crate::gate`]).
//!
//! The covariance is propagated in steps of at most [`IntegrationOptions::propagation_interval`]
//! (default 0.1 s) with `F` averaged over the IMU samples of the step — the structure that keeps
//! a 21-state filter at 200 Hz cheap: the IMU rate drives only the mechanization and a few 3×3
//! sums, not the 21×21 covariance. A measurement between two IMU samples splits the increment
//! in proportion to time, so the update happens at the measurement's own epoch.
//!
//! The pass keeps, at every update and at least every [`IntegrationOptions::smoother_interval`]
//! seconds, the predicted and updated covariance (the σ of the forward solution at that epoch)
//! and the correction fed back; for the smoother ([`IntegrationOptions::keep_for_smoother`]) the
//! full `n × n` covariances and the transition since the previous kept epoch (see
//! [`crate::smoother`]), otherwise only their 9 × 9 navigation block. Memory: one [`NavState`]
//! (88 bytes) per IMU epoch plus `3·n²·8` bytes per kept epoch (10.6 kB for n = 21; 1.3 kB
//! without the smoother).

pub use crate::error::{IntegrationError, NotFiniteValue};
use nalgebra::{DMatrix, DVector, Matrix3, UnitQuaternion, Vector3};

use crate::error::InsError;
use crate::error_state::{
    discretize, dynamics, DynamicsInputs, GravityNoise, ImuNoise, StateLayout, StateSelection,
    Transition,
};
use crate::gate::{GateOptions, Reacquire};
use crate::geodesy::{Ellipsoid, Geodetic};
use crate::kalman::KalmanFilter;
use crate::mechanization::{mechanize, ImuIncrement, NavState};
use crate::nhc::NonHolonomic;
use crate::progress::{ignore_progress, Progress, ProgressFn};
use crate::rotation::skew;
use crate::sensors::GnssFix;
use crate::time::GpsTime;
use crate::zupt::{StillnessWindow, ZuptDetector};

/// A GNSS velocity of the antenna (NED, m/s) with its σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnssVelocity {
    pub time: GpsTime,
    pub vel_in_ned: Vector3<f64>,
    pub sigma_ned: [f64; 3],
}

/// One aiding measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measurement {
    /// Antenna position.
    Position(GnssFix),
    /// Antenna velocity.
    Velocity(GnssVelocity),
    /// The IMU is at rest: `v = 0` with σ (m/s) per axis.
    ZeroVelocity { time: GpsTime, sigma: f64 },
    /// No lateral or vertical velocity in the body frame ([`crate::nhc`]), σ (m/s) of body y
    /// and z.
    NonHolonomic {
        time: GpsTime,
        sigma_lateral: f64,
        sigma_vertical: f64,
    },
}

impl Measurement {
    pub fn time(&self) -> GpsTime {
        match self {
            Measurement::Position(f) => f.time,
            Measurement::Velocity(v) => v.time,
            Measurement::ZeroVelocity { time, .. } => *time,
            Measurement::NonHolonomic { time, .. } => *time,
        }
    }

    pub fn kind(&self) -> MeasurementKind {
        match self {
            Measurement::Position(_) => MeasurementKind::Position,
            Measurement::Velocity(_) => MeasurementKind::Velocity,
            Measurement::ZeroVelocity { .. } => MeasurementKind::ZeroVelocity,
            Measurement::NonHolonomic { .. } => MeasurementKind::NonHolonomic,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeasurementKind {
    Position,
    Velocity,
    ZeroVelocity,
    NonHolonomic,
}

/// The filter's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct IntegrationOptions {
    pub ellipsoid: Ellipsoid,
    pub selection: StateSelection,
    pub imu_noise: ImuNoise,
    pub gravity_noise: GravityNoise,
    /// Nominal antenna position in the body frame (m, forward-right-down).
    pub lever_arm_in_body: Vector3<f64>,
    /// σ of the lever arm when it is estimated (m).
    pub lever_arm_sigma: f64,
    /// Longest covariance propagation step (s).
    pub propagation_interval: f64,
    /// Longest interval between kept epochs (s): the σ of the forward solution is interpolated
    /// linearly between them, the smoother's correction likewise.
    pub smoother_interval: f64,
    /// Gate on `νᵀS⁻¹ν` with [`IntegrationOptions::gate`] when true; no gate when false.
    pub chi2_gate: bool,
    /// The gate's probability and its re-acquisition after a run of refusals.
    pub gate: GateOptions,
    /// Keep what the smoother needs at each kept epoch (full covariances and transitions);
    /// false keeps only the navigation block of the covariances (the forward σ).
    pub keep_for_smoother: bool,
    /// Initial σ of the sensor-error states when they differ from the noise model's
    /// stationary σ (KF-GINS `initbgstd` …).
    pub initial_sensor_sigma: Option<SensorSigma>,
    /// Automatic zero-velocity updates at the end of each propagation step in which the IMU
    /// stands still ([`crate::zupt`]); `None`: only the given measurements.
    pub zupt: Option<ZuptDetector>,
    /// Non-holonomic constraints at the end of each propagation step while moving
    /// ([`crate::nhc`]); `None`: off.
    pub nhc: Option<NonHolonomic>,
}

/// σ of the IMU error states: gyro bias (rad/s), accelerometer bias (m/s²), scale factors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSigma {
    pub gyro_bias: Vector3<f64>,
    pub accel_bias: Vector3<f64>,
    pub gyro_scale: Vector3<f64>,
    pub accel_scale: Vector3<f64>,
}

impl SensorSigma {
    /// The initial σ for a simulated grade: turn-on and in-run bias combined, scale factors.
    pub fn from_grade(grade: &crate::sensors::ImuGrade) -> Self {
        Self {
            gyro_bias: Vector3::repeat(grade.gyro_bias.hypot(grade.gyro_bias_instability)),
            accel_bias: Vector3::repeat(grade.accel_bias.hypot(grade.accel_bias_instability)),
            gyro_scale: Vector3::repeat(grade.gyro_scale),
            accel_scale: Vector3::repeat(grade.accel_scale),
        }
    }
}

impl IntegrationOptions {
    /// [`IntegrationOptions::new`] with the noise model and initial σ of a simulated grade.
    pub fn for_grade(grade: &crate::sensors::ImuGrade, lever_arm_in_body: Vector3<f64>) -> Self {
        Self {
            initial_sensor_sigma: Some(SensorSigma::from_grade(grade)),
            ..Self::new(ImuNoise::from_grade(grade), lever_arm_in_body)
        }
    }

    /// AIMS state, 0.1 s propagation, 1 s smoother epochs, gate on, lever arm not estimated.
    pub fn new(imu_noise: ImuNoise, lever_arm_in_body: Vector3<f64>) -> Self {
        Self {
            ellipsoid: Ellipsoid::WGS84,
            selection: StateSelection::AIMS,
            imu_noise,
            gravity_noise: GravityNoise::NORMAL_GRAVITY,
            lever_arm_in_body,
            lever_arm_sigma: 0.05,
            propagation_interval: 0.1,
            smoother_interval: 1.0,
            chi2_gate: true,
            gate: GateOptions::default(),
            keep_for_smoother: true,
            initial_sensor_sigma: None,
            zupt: None,
            nhc: None,
        }
    }
}

/// The initial navigation state and its σ: position NED (m), velocity NED (m/s), attitude
/// error about N, E, D (rad). Sensor-error σ come from the noise model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialState {
    pub state: NavState,
    pub sigma_pos_ned: Vector3<f64>,
    pub sigma_vel_ned: Vector3<f64>,
    pub sigma_att_ned: Vector3<f64>,
    /// Initial sensor-error estimates (zero if unknown).
    pub sensors: SensorEstimate,
}

/// The filter's current estimate of the sensor errors and the other non-navigation states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorEstimate {
    /// rad/s.
    pub gyro_bias: Vector3<f64>,
    /// m/s².
    pub accel_bias: Vector3<f64>,
    pub gyro_scale: Vector3<f64>,
    pub accel_scale: Vector3<f64>,
    /// Gravity disturbance added to normal gravity (NED, m/s²).
    pub gravity_disturbance: Vector3<f64>,
    pub lever_arm_in_body: Vector3<f64>,
}

impl SensorEstimate {
    pub fn zero(lever_arm_in_body: Vector3<f64>) -> Self {
        Self {
            gyro_bias: Vector3::zeros(),
            accel_bias: Vector3::zeros(),
            gyro_scale: Vector3::zeros(),
            accel_scale: Vector3::zeros(),
            gravity_disturbance: Vector3::zeros(),
            lever_arm_in_body,
        }
    }

    /// `Δθ̂ = (Δθ − b̂_g dt) ⊘ (1 + ŝ_g)`, `Δv̂ = (Δv − b̂_a dt) ⊘ (1 + ŝ_a)`.
    pub fn compensate(&self, raw: &ImuIncrement) -> ImuIncrement {
        let one = Vector3::repeat(1.0);
        ImuIncrement {
            dtheta: (raw.dtheta - self.gyro_bias * raw.dt).component_div(&(one + self.gyro_scale)),
            dvel: (raw.dvel - self.accel_bias * raw.dt).component_div(&(one + self.accel_scale)),
            ..*raw
        }
    }
}

/// The navigation part of an error state applied to a state: `r ← r − δr`, `v ← v − δv`,
/// `C_b^n ← Exp(φ) C_b^n`.
pub fn correct_navigation(ellipsoid: &Ellipsoid, state: &NavState, dx: &[f64]) -> NavState {
    let dr = Vector3::new(dx[0], dx[1], dx[2]);
    let dv = Vector3::new(dx[3], dx[4], dx[5]);
    let phi = Vector3::new(dx[6], dx[7], dx[8]);
    NavState {
        time: state.time,
        position: state
            .position
            .moved(&ellipsoid.geodetic_rate(&state.position, &-dr), 1.0),
        vel_in_ned: state.vel_in_ned - dv,
        rot_nav_from_body: UnitQuaternion::from_scaled_axis(phi) * state.rot_nav_from_body,
    }
}

/// `a − b` in metres north, east, down at `b`.
pub fn ned_difference(ellipsoid: &Ellipsoid, a: &Geodetic, b: &Geodetic) -> Vector3<f64> {
    let d = Vector3::new(a.lat - b.lat, a.lon - b.lon, a.height - b.height);
    ellipsoid.ned_velocity(b, &d)
}

/// One kept epoch: the forward σ there and what the smoother needs.
#[derive(Debug, Clone, PartialEq)]
pub struct KeptEpoch {
    pub time: GpsTime,
    /// Index of the epoch's (corrected) state in [`ForwardPass::states`].
    pub state_index: usize,
    /// `P⁻`: before the updates of this epoch (`n × n` when kept for the smoother, else its
    /// 9 × 9 navigation block).
    pub predicted: DMatrix<f64>,
    /// `P⁺`: after them (the same size as `predicted`).
    pub updated: DMatrix<f64>,
    /// `Φ` from the previous kept epoch (`n × n`; 0 × 0 when not kept for the smoother).
    pub transition: DMatrix<f64>,
    /// The error estimate fed back at this epoch (`None`: no update).
    pub correction: Option<DVector<f64>>,
}

/// What one update did.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateRecord {
    pub time: GpsTime,
    pub kind: MeasurementKind,
    /// `z` (the innovation: predicted − measured, NED).
    pub innovation: Vector3<f64>,
    /// The NIS `νᵀS⁻¹ν` (before any re-acquisition).
    pub mahalanobis2: f64,
    pub accepted: bool,
    /// Accepted by a re-acquisition ([`crate::gate`]) although over the gate.
    pub reacquired: bool,
}

/// One re-acquisition: the measurement that re-opened the filter to its kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reacquisition {
    pub time: GpsTime,
    pub kind: MeasurementKind,
    /// Consecutive refusals of the kind before it.
    pub refused: usize,
    /// Seconds from the first of them.
    pub refused_s: f64,
    /// The measurement's NIS before the covariance was opened.
    pub mahalanobis2: f64,
}

/// The result of the forward pass.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardPass {
    pub layout: StateLayout,
    pub ellipsoid: Ellipsoid,
    /// The corrected nominal state at every IMU epoch and at every measurement epoch between
    /// IMU samples, in time order.
    pub states: Vec<NavState>,
    pub kept: Vec<KeptEpoch>,
    pub updates: Vec<UpdateRecord>,
    /// The re-acquisitions, in time order.
    pub reacquisitions: Vec<Reacquisition>,
    /// Measurements not used because they fall outside the IMU data.
    pub outside_imu: usize,
    pub final_sensors: SensorEstimate,
    pub final_covariance: DMatrix<f64>,
}

/// The error of a Kalman step inside the filter (`filter: <the step's message>`); any other
/// error passes through.
fn in_filter(e: InsError) -> InsError {
    match e {
        InsError::Kalman(k) => IntegrationError::Kalman(k).into(),
        other => other,
    }
}

/// Sums of the quantities `F` depends on over one propagation step.
#[derive(Debug, Clone, Copy)]
struct StepSums {
    duration: f64,
    rot: Matrix3<f64>,
    force_ned: Vector3<f64>,
    rot_diag_force: Matrix3<f64>,
    rot_diag_rate: Matrix3<f64>,
}

impl StepSums {
    fn zero() -> Self {
        Self {
            duration: 0.0,
            rot: Matrix3::zeros(),
            force_ned: Vector3::zeros(),
            rot_diag_force: Matrix3::zeros(),
            rot_diag_rate: Matrix3::zeros(),
        }
    }

    /// Adds one compensated increment taken with attitude `rot` (`C_b^n` at its start).
    fn add(&mut self, rot: &Matrix3<f64>, inc: &ImuIncrement) {
        self.duration += inc.dt;
        self.rot += rot * inc.dt;
        self.force_ned += rot * inc.dvel;
        // C diag(v): the columns of C scaled (no 3 × 3 product in the 200 Hz loop).
        for k in 0..3 {
            let column = rot.column(k);
            self.rot_diag_force
                .column_mut(k)
                .axpy(inc.dvel[k], &column, 1.0);
            self.rot_diag_rate
                .column_mut(k)
                .axpy(inc.dtheta[k], &column, 1.0);
        }
    }
}

/// The running filter (the forward pass is [`run_forward`]).
struct Filter<'a> {
    opts: &'a IntegrationOptions,
    layout: StateLayout,
    kf: KalmanFilter,
    state: NavState,
    sensors: SensorEstimate,
    sums: StepSums,
    /// Φ accumulated since the last kept epoch, and that epoch's time.
    phi_since_kept: Transition,
    last_kept_time: GpsTime,
    /// The latest compensated body rate (rad/s), for the velocity lever-arm term.
    rate_in_body: Vector3<f64>,
    /// Per gated kind (position, velocity): the current run of refusals (count, first time)
    /// and the time of the last accepted update.
    refusals: [(usize, GpsTime); 2],
    last_accepted: [GpsTime; 2],
    /// What re-acquisitions at the current epoch added to the covariance: part of the epoch's
    /// `P⁻` for the smoother (process noise at the epoch, not information).
    opened: Option<DMatrix<f64>>,
    /// The gate on the NIS of a 3-component update (∞ without the gate).
    threshold: f64,
    pass: ForwardPass,
}

/// The index of a kind the re-acquisition watches (position 0, velocity 1).
fn gated_kind(kind: MeasurementKind) -> Option<usize> {
    match kind {
        MeasurementKind::Position => Some(0),
        MeasurementKind::Velocity => Some(1),
        MeasurementKind::ZeroVelocity | MeasurementKind::NonHolonomic => None,
    }
}

impl<'a> Filter<'a> {
    fn new(opts: &'a IntegrationOptions, init: &InitialState) -> Self {
        let layout = StateLayout::new(opts.selection);
        let n = layout.dim;
        let mut p0 = DMatrix::zeros(n, n);
        let g = opts
            .ellipsoid
            .normal_gravity(init.state.position.lat, init.state.position.height);
        let imu = &opts.imu_noise;
        let mut set = |offset: Option<usize>, sigma: Vector3<f64>| {
            if let Some(o) = offset {
                for k in 0..3 {
                    p0[(o + k, o + k)] = sigma[k] * sigma[k];
                }
            }
        };
        set(Some(layout.pos), init.sigma_pos_ned);
        set(Some(layout.vel), init.sigma_vel_ned);
        set(Some(layout.att), init.sigma_att_ned);
        let sensor = opts.initial_sensor_sigma.unwrap_or(SensorSigma {
            gyro_bias: imu.gyro_bias,
            accel_bias: imu.accel_bias,
            gyro_scale: imu.gyro_scale,
            accel_scale: imu.accel_scale,
        });
        set(Some(layout.gyro_bias), sensor.gyro_bias);
        set(Some(layout.accel_bias), sensor.accel_bias);
        set(layout.accel_scale, sensor.accel_scale);
        set(layout.gyro_scale, sensor.gyro_scale);
        set(layout.gravity, opts.gravity_noise.sigma(g));
        set(layout.lever_arm, Vector3::repeat(opts.lever_arm_sigma));
        let mut sensors = init.sensors;
        sensors.lever_arm_in_body = opts.lever_arm_in_body;
        Self {
            opts,
            layout,
            kf: KalmanFilter {
                x: DVector::zeros(n),
                p: p0.clone(),
            },
            state: init.state,
            sensors,
            sums: StepSums::zero(),
            phi_since_kept: Transition::identity(n),
            last_kept_time: init.state.time,
            rate_in_body: Vector3::zeros(),
            refusals: [(0, init.state.time); 2],
            last_accepted: [init.state.time; 2],
            opened: None,
            threshold: if opts.chi2_gate {
                opts.gate.threshold(3)
            } else {
                f64::INFINITY
            },
            pass: ForwardPass {
                layout,
                ellipsoid: opts.ellipsoid,
                states: vec![init.state],
                kept: vec![KeptEpoch {
                    time: init.state.time,
                    state_index: 0,
                    predicted: kept_block(opts, &p0),
                    updated: kept_block(opts, &p0),
                    transition: if opts.keep_for_smoother {
                        DMatrix::identity(n, n)
                    } else {
                        DMatrix::zeros(0, 0)
                    },
                    correction: None,
                }],
                updates: Vec::new(),
                reacquisitions: Vec::new(),
                outside_imu: 0,
                final_sensors: sensors,
                final_covariance: p0,
            },
        }
    }

    /// Mechanizes one raw increment (compensated here) and adds it to the step sums.
    fn advance(&mut self, prev: &ImuIncrement, raw: &ImuIncrement) -> ImuIncrement {
        let cur = self.sensors.compensate(raw);
        let rot = self
            .state
            .rot_nav_from_body
            .to_rotation_matrix()
            .into_inner();
        self.sums.add(&rot, &cur);
        let mut next = mechanize(&self.opts.ellipsoid, &self.state, prev, &cur);
        next.vel_in_ned += self.sensors.gravity_disturbance * cur.dt;
        self.state = next;
        if cur.dt > 0.0 {
            self.rate_in_body = cur.dtheta / cur.dt;
        }
        cur
    }

    /// Propagates the covariance over the summed step (no-op for an empty step) and decays the
    /// Gauss–Markov estimates.
    fn propagate(&mut self) {
        let t = self.sums.duration;
        if t <= 0.0 {
            return;
        }
        let s = &self.sums;
        let inputs = DynamicsInputs {
            position: self.state.position,
            vel_in_ned: self.state.vel_in_ned,
            rot_nav_from_body: s.rot / t,
            force_in_ned: s.force_ned / t,
            rot_diag_force: s.rot_diag_force / t,
            rot_diag_rate: s.rot_diag_rate / t,
        };
        let o = self.opts;
        let (f, q) = dynamics(
            &o.ellipsoid,
            &self.layout,
            &o.imu_noise,
            &o.gravity_noise,
            &inputs,
        );
        let (phi, qd) = discretize(&self.layout, &f, &q, &inputs.rot_nav_from_body, t);
        self.kf.p = phi.sandwich(&self.kf.p) + qd;
        if o.keep_for_smoother {
            self.phi_since_kept = phi.after(&self.phi_since_kept);
        }
        let decay_imu = (-t / o.imu_noise.correlation_time).exp();
        self.sensors.gyro_bias *= decay_imu;
        self.sensors.accel_bias *= decay_imu;
        self.sensors.gyro_scale *= decay_imu;
        self.sensors.accel_scale *= decay_imu;
        if let Some(g) = self.layout.gravity {
            self.sensors.gravity_disturbance *= (f[(g, g)] * t).exp();
        }
        self.sums = StepSums::zero();
    }

    /// The measurement model `(z, H, R)` of one measurement at the current state.
    fn model(&self, m: &Measurement) -> (Vector3<f64>, DMatrix<f64>, Vector3<f64>) {
        let (e, l) = (&self.opts.ellipsoid, &self.layout);
        let mut h = DMatrix::zeros(3, l.dim);
        let rot = self
            .state
            .rot_nav_from_body
            .to_rotation_matrix()
            .into_inner();
        let lever = self.sensors.lever_arm_in_body;
        let lever_ned = rot * lever;
        match m {
            Measurement::Position(fix) => {
                let antenna = self
                    .state
                    .position
                    .moved(&e.geodetic_rate(&self.state.position, &lever_ned), 1.0);
                let z = ned_difference(e, &antenna, &fix.position);
                h.fixed_view_mut::<3, 3>(0, l.pos)
                    .copy_from(&Matrix3::identity());
                h.fixed_view_mut::<3, 3>(0, l.att)
                    .copy_from(&skew(&lever_ned));
                if let Some(o) = l.lever_arm {
                    h.fixed_view_mut::<3, 3>(0, o).copy_from(&rot);
                }
                (z, h, Vector3::from(fix.sigma_ned).map(|s| s * s))
            }
            Measurement::Velocity(gv) => {
                // Earth-relative antenna velocity (Groves eq. 14.134):
                // v_ant = v + C_b^n (ω_ib^b × l) − ω_ie^n × (C_b^n l).
                let w_ie = e.earth_rate_in_ned(self.state.position.lat);
                let omega = self.rate_in_body;
                let lever_vel = rot * omega.cross(&lever) - w_ie.cross(&lever_ned);
                let z = self.state.vel_in_ned + lever_vel - gv.vel_in_ned;
                h.fixed_view_mut::<3, 3>(0, l.vel)
                    .copy_from(&Matrix3::identity());
                h.fixed_view_mut::<3, 3>(0, l.att)
                    .copy_from(&skew(&(rot * omega.cross(&lever))));
                let c_lx = -rot * skew(&lever);
                h.fixed_view_mut::<3, 3>(0, l.gyro_bias).copy_from(&c_lx);
                if let Some(o) = l.gyro_scale {
                    h.fixed_view_mut::<3, 3>(0, o)
                        .copy_from(&(c_lx * Matrix3::from_diagonal(&omega)));
                }
                if let Some(o) = l.lever_arm {
                    h.fixed_view_mut::<3, 3>(0, o)
                        .copy_from(&(rot * skew(&omega) - skew(&w_ie) * rot));
                }
                (z, h, Vector3::from(gv.sigma_ned).map(|s| s * s))
            }
            Measurement::ZeroVelocity { sigma, .. } => {
                h.fixed_view_mut::<3, 3>(0, l.vel)
                    .copy_from(&Matrix3::identity());
                (self.state.vel_in_ned, h, Vector3::repeat(sigma * sigma))
            }
            Measurement::NonHolonomic {
                sigma_lateral,
                sigma_vertical,
                ..
            } => {
                // Rows y, z of z = C_n^b v^n (crate::nhc); row x carries no information (zero
                // innovation and H, unit variance).
                let c_nb = rot.transpose();
                let v = self.state.vel_in_ned;
                let mut z = c_nb * v;
                z.x = 0.0;
                let h_att = -c_nb * skew(&v);
                for row in 1..3 {
                    for k in 0..3 {
                        h[(row, l.vel + k)] = c_nb[(row, k)];
                        h[(row, l.att + k)] = h_att[(row, k)];
                    }
                }
                let r = Vector3::new(1.0, sigma_lateral.powi(2), sigma_vertical.powi(2));
                (z, h, r)
            }
        }
    }

    /// One update at the current epoch, fed back into the nominal state; a refused position or
    /// velocity that ends a run of refusals re-acquires ([`crate::gate`]).
    fn update(&mut self, m: &Measurement) -> Result<Option<DVector<f64>>, InsError> {
        let (z, h, r) = self.model(m);
        let (gate, threshold) = (&self.opts.gate, self.threshold);
        let zv = DVector::from_column_slice(z.as_slice());
        let rm = DMatrix::from_diagonal(&DVector::from_column_slice(r.as_slice()));
        self.kf.x.fill(0.0);
        let out = self.kf.update(&zv, &h, &rm, threshold).map_err(in_filter)?;
        let (time, kind) = (m.time(), m.kind());
        let mut reacquired = false;
        if let Some(k) = gated_kind(kind) {
            if out.accepted {
                self.refusals[k].0 = 0;
                self.last_accepted[k] = time;
            } else {
                let run = &mut self.refusals[k];
                if run.0 == 0 {
                    run.1 = time;
                }
                let (refused, refused_s) = (run.0, time - run.1);
                let due = refused >= gate.max_refusals || refused_s >= gate.max_refused_s;
                if gate.reaction != Reacquire::Off && due {
                    self.open_covariance(kind, &z, time - self.last_accepted[k]);
                    self.kf
                        .update(&zv, &h, &rm, f64::INFINITY)
                        .map_err(in_filter)?;
                    self.pass.reacquisitions.push(Reacquisition {
                        time,
                        kind,
                        refused,
                        refused_s,
                        mahalanobis2: out.mahalanobis2,
                    });
                    self.refusals[k].0 = 0;
                    self.last_accepted[k] = time;
                    reacquired = true;
                } else {
                    run.0 += 1;
                }
            }
        }
        let accepted = out.accepted || reacquired;
        self.pass.updates.push(UpdateRecord {
            time,
            kind,
            innovation: z,
            mahalanobis2: out.mahalanobis2,
            accepted,
            reacquired,
        });
        if !accepted {
            return Ok(None);
        }
        let dx = std::mem::replace(&mut self.kf.x, DVector::zeros(self.layout.dim));
        if dx.iter().any(|v| !v.is_finite()) {
            return Err(
                IntegrationError::NotFinite(NotFiniteValue::Correction { time: m.time() }).into(),
            );
        }
        self.feed_back(&dx);
        Ok(Some(dx))
    }

    /// Opens the covariance to innovation `z` of a measurement of `kind` ([`Reacquire`]):
    /// `τ` (s) since the last accepted update of the kind, at least 1 s.
    fn open_covariance(&mut self, kind: MeasurementKind, z: &Vector3<f64>, tau: f64) {
        let before = self.kf.p.clone();
        let (l, p) = (&self.layout, &mut self.kf.p);
        if self.opts.gate.reaction == Reacquire::Reset {
            let keep: Vec<f64> = (0..6).map(|i| p[(l.pos + i, l.pos + i)]).collect();
            for i in (l.pos..l.pos + 3).chain(l.vel..l.vel + 3) {
                p.row_mut(i).fill(0.0);
                p.column_mut(i).fill(0.0);
            }
            for (i, v) in keep.iter().enumerate() {
                p[(l.pos + i, l.pos + i)] = *v;
            }
        }
        let tau = tau.max(1.0);
        for i in 0..3 {
            let zi = z[i] * z[i];
            match kind {
                MeasurementKind::Position => {
                    p[(l.pos + i, l.pos + i)] += zi;
                    p[(l.vel + i, l.vel + i)] += zi / (tau * tau);
                }
                _ => p[(l.vel + i, l.vel + i)] += zi,
            }
        }
        let change = &*p - before;
        self.opened = Some(match self.opened.take() {
            Some(o) => o + change,
            None => change,
        });
    }

    /// Moves an error estimate into the nominal state and sensor estimates.
    fn feed_back(&mut self, dx: &DVector<f64>) {
        let l = self.layout;
        self.state = correct_navigation(&self.opts.ellipsoid, &self.state, dx.as_slice());
        let block = |o: usize| Vector3::new(dx[o], dx[o + 1], dx[o + 2]);
        self.sensors.gyro_bias += block(l.gyro_bias);
        self.sensors.accel_bias += block(l.accel_bias);
        if let Some(o) = l.gyro_scale {
            self.sensors.gyro_scale += block(o);
        }
        if let Some(o) = l.accel_scale {
            self.sensors.accel_scale += block(o);
        }
        if let Some(o) = l.gravity {
            self.sensors.gravity_disturbance -= block(o);
        }
        if let Some(o) = l.lever_arm {
            self.sensors.lever_arm_in_body -= block(o);
        }
    }

    /// Propagates to the current time, applies all measurements `ms` (at this epoch) and keeps
    /// the epoch for the smoother.
    fn epoch_with_updates(&mut self, ms: &[Measurement]) -> Result<(), InsError> {
        self.propagate();
        let predicted = self.kf.p.clone();
        let mut total: Option<DVector<f64>> = None;
        for m in ms {
            if let Some(dx) = self.update(m)? {
                total = Some(match total {
                    Some(t) => t + dx,
                    None => dx,
                });
            }
        }
        self.pass.states.push(self.state);
        let predicted = match self.opened.take() {
            Some(opened) => predicted + opened,
            None => predicted,
        };
        self.keep(predicted, total);
        Ok(())
    }

    fn keep(&mut self, predicted: DMatrix<f64>, correction: Option<DVector<f64>>) {
        let n = self.layout.dim;
        let (predicted, transition) = if self.opts.keep_for_smoother {
            let phi = std::mem::replace(&mut self.phi_since_kept, Transition::identity(n));
            (predicted, phi.to_dense())
        } else {
            (kept_block(self.opts, &predicted), DMatrix::zeros(0, 0))
        };
        self.pass.kept.push(KeptEpoch {
            time: self.state.time,
            state_index: self.pass.states.len() - 1,
            predicted,
            updated: kept_block(self.opts, &self.kf.p),
            transition,
            correction,
        });
        self.last_kept_time = self.state.time;
    }
}

/// The covariance a kept epoch stores: all of `p` for the smoother, else its navigation block
/// (δr, δv, φ: the first 9 rows and columns).
fn kept_block(opts: &IntegrationOptions, p: &DMatrix<f64>) -> DMatrix<f64> {
    if opts.keep_for_smoother {
        p.clone()
    } else {
        p.view((0, 0), (9, 9)).into_owned()
    }
}

/// Time tolerance for a measurement to count as "at" an IMU epoch (s).
const EPOCH_TOLERANCE: f64 = 1e-6;

fn check_inputs(
    imu: &[ImuIncrement],
    measurements: &[Measurement],
) -> Result<(), IntegrationError> {
    if imu.len() < 2 {
        return Err(IntegrationError::TooFewIncrements(imu.len()));
    }
    // `dt` and the increments, of the first increment too (its increments are the previous
    // interval of the first step's coning and sculling terms).
    let finite = |i: &ImuIncrement| {
        i.dt.is_finite() && i.dtheta.iter().chain(i.dvel.iter()).all(|v| v.is_finite())
    };
    let not_finite = |index: usize, time: GpsTime| {
        IntegrationError::NotFinite(NotFiniteValue::ImuIncrement { index, time })
    };
    if !imu[0].time.is_finite() {
        return Err(IntegrationError::ImuTimeNotIncreasing {
            index: 0,
            time: imu[0].time,
        });
    }
    if !finite(&imu[0]) {
        return Err(not_finite(0, imu[0].time));
    }
    for (index, w) in imu.windows(2).enumerate() {
        // An interval must advance time (dt > 0); NaN fails both.
        let advances = w[1].time.is_finite() && w[1].time > w[0].time;
        if !advances {
            return Err(IntegrationError::ImuTimeNotIncreasing {
                index: index + 1,
                time: w[1].time,
            });
        }
        if !finite(&w[1]) {
            return Err(not_finite(index + 1, w[1].time));
        }
        if w[1].dt.is_nan() || w[1].dt <= 0.0 {
            return Err(IntegrationError::ImuTimeNotIncreasing {
                index: index + 1,
                time: w[1].time,
            });
        }
    }
    for (index, m) in measurements.iter().enumerate() {
        let time = m.time();
        // A NaN time passes the order check below and stalls the measurement cursor.
        if !time.is_finite() {
            return Err(IntegrationError::NotFinite(
                NotFiniteValue::MeasurementTime { index },
            ));
        }
        if index > 0 && time < measurements[index - 1].time() {
            return Err(IntegrationError::MeasurementsNotSorted { index, time });
        }
        let sigmas: Vec<f64> = match m {
            Measurement::Position(f) => f.sigma_ned.to_vec(),
            Measurement::Velocity(v) => v.sigma_ned.to_vec(),
            Measurement::ZeroVelocity { sigma, .. } => vec![*sigma],
            Measurement::NonHolonomic {
                sigma_lateral,
                sigma_vertical,
                ..
            } => vec![*sigma_lateral, *sigma_vertical],
        };
        if let Some(&sigma) = sigmas.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(IntegrationError::BadSigma { index, time, sigma });
        }
    }
    Ok(())
}

/// The forward pass over `imu` (raw increments; `imu[0]` only marks the start time, its
/// increments are the "previous interval" of the first step) with time-sorted `measurements`.
/// `init.state.time` must equal `imu[0].time`.
pub fn run_forward(
    opts: &IntegrationOptions,
    init: &InitialState,
    imu: &[ImuIncrement],
    measurements: &[Measurement],
) -> Result<ForwardPass, InsError> {
    run_forward_with_progress(opts, init, imu, measurements, &mut ignore_progress)
}

/// The number of IMU increments between two progress reports of the forward pass.
const PROGRESS_INCREMENTS: usize = 4096;

/// [`run_forward`], reporting the task `"forward filter"` to `progress` every
/// [`PROGRESS_INCREMENTS`] increments and at the end: seconds of data from `imu[0]`.
pub fn run_forward_with_progress(
    opts: &IntegrationOptions,
    init: &InitialState,
    imu: &[ImuIncrement],
    measurements: &[Measurement],
    progress: &mut ProgressFn<'_>,
) -> Result<ForwardPass, InsError> {
    check_inputs(imu, measurements)?;
    let offset = (init.state.time - imu[0].time).abs();
    if offset.is_nan() || offset > EPOCH_TOLERANCE {
        return Err(IntegrationError::InitialTime {
            state: init.state.time,
            imu: imu[0].time,
        }
        .into());
    }
    let mut filter = Filter::new(opts, init);
    let end = imu[imu.len() - 1].time;
    let mut next_m = measurements
        .iter()
        .position(|m| m.time() > imu[0].time + EPOCH_TOLERANCE)
        .unwrap_or(measurements.len());
    filter.pass.outside_imu = next_m
        + measurements
            .iter()
            .filter(|m| m.time() > end + EPOCH_TOLERANCE)
            .count();
    let mut prev = filter.sensors.compensate(&imu[0]);
    let mut stillness = StillnessWindow::default();
    let report = |progress: &mut ProgressFn<'_>, t: GpsTime| {
        progress(Progress {
            task: "forward filter",
            done: t - imu[0].time,
            total: end - imu[0].time,
            unit: "s",
        })
    };
    for (k, raw) in imu[1..].iter().enumerate() {
        if k % PROGRESS_INCREMENTS == 0 {
            report(progress, raw.time - raw.dt);
        }
        let mut raw = *raw;
        // Measurements strictly inside the interval: split the increment at each.
        while next_m < measurements.len()
            && measurements[next_m].time() < raw.time - EPOCH_TOLERANCE
        {
            let tm = measurements[next_m].time();
            let start = raw.time - raw.dt;
            let fraction = ((tm - start) / raw.dt).clamp(0.0, 1.0);
            let first = ImuIncrement {
                time: tm,
                dt: tm - start,
                dtheta: raw.dtheta * fraction,
                dvel: raw.dvel * fraction,
            };
            raw = ImuIncrement {
                time: raw.time,
                dt: raw.time - tm,
                dtheta: raw.dtheta * (1.0 - fraction),
                dvel: raw.dvel * (1.0 - fraction),
            };
            prev = filter.advance(&prev, &first);
            let count = same_epoch(measurements, next_m, tm);
            filter.epoch_with_updates(&measurements[next_m..next_m + count])?;
            next_m += count;
        }
        let attitude = filter.state.rot_nav_from_body;
        prev = filter.advance(&prev, &raw);
        let t = filter.state.time;
        if let Some(d) = &opts.zupt {
            stillness.push(&prev, &attitude, d.window);
        }
        if next_m < measurements.len() && (measurements[next_m].time() - t).abs() <= EPOCH_TOLERANCE
        {
            let count = same_epoch(measurements, next_m, measurements[next_m].time());
            filter.epoch_with_updates(&measurements[next_m..next_m + count])?;
            next_m += count;
            continue;
        }
        if filter.sums.duration >= opts.propagation_interval - EPOCH_TOLERANCE {
            if let Some(d) = &opts.zupt {
                if filter.state.vel_in_ned.norm() < d.max_speed && stillness.is_still(d) {
                    let zupt = Measurement::ZeroVelocity {
                        time: t,
                        sigma: d.sigma,
                    };
                    filter.epoch_with_updates(&[zupt])?;
                    continue;
                }
            }
            if let Some(c) = &opts.nhc {
                if filter.state.vel_in_ned.xy().norm() >= c.min_speed {
                    let nhc = Measurement::NonHolonomic {
                        time: t,
                        sigma_lateral: c.sigma_lateral,
                        sigma_vertical: c.sigma_vertical,
                    };
                    filter.epoch_with_updates(&[nhc])?;
                    continue;
                }
            }
            filter.propagate();
            if t - filter.last_kept_time >= opts.smoother_interval - EPOCH_TOLERANCE {
                let p = filter.kf.p.clone();
                filter.pass.states.push(filter.state);
                filter.keep(p, None);
                continue;
            }
        }
        filter.pass.states.push(filter.state);
    }
    // Close the last step so the final covariance belongs to the final state.
    if filter.sums.duration > 0.0 {
        filter.propagate();
        let p = filter.kf.p.clone();
        filter.keep(p, None);
    }
    filter.pass.final_sensors = filter.sensors;
    filter.pass.final_covariance = filter.kf.p.clone();
    report(progress, end);
    Ok(filter.pass)
}

/// The number of measurements from `start` on that share the epoch `time`.
fn same_epoch(measurements: &[Measurement], start: usize, time: GpsTime) -> usize {
    measurements[start..]
        .iter()
        .take_while(|m| (m.time() - time).abs() <= EPOCH_TOLERANCE)
        .count()
}
