//! Simulated GNSS/INS missions and their error statistics against truth, shared by the filter
//! tests.
#![allow(dead_code)]

use nalgebra::{SMatrix, Vector3};
use orient_ins::error_state::GravityNoise;
use orient_ins::integration::{
    ned_difference, ForwardPass, InitialState, IntegrationOptions, Measurement, SensorEstimate,
};
use orient_ins::mechanization::{ImuIncrement, NavState};
use orient_ins::sensors::{
    add_gravity_disturbance, corrupt_imu, simulate_gnss, simulate_gravity_disturbance, GnssFix,
    GnssSpec, ImuErrorTruth, ImuGrade,
};
use orient_ins::smoother::SolutionEpoch;
use orient_ins::trajectory::{simulate_consistent, Plan};
use orient_ins::ARCSEC;
use orient_ins::{roll_pitch_heading_from_rot_nav_from_body, Ellipsoid, GpsTime};

pub const RATE: f64 = 200.0;

pub fn lever_arm() -> Vector3<f64> {
    Vector3::new(0.136, -0.301, -0.184)
}

/// A simulated mission: truth, raw IMU increments with the grade's errors, GNSS fixes.
pub struct Mission {
    pub truth: Vec<NavState>,
    pub imu: Vec<ImuIncrement>,
    pub imu_errors: ImuErrorTruth,
    pub gnss: Vec<GnssFix>,
    pub grade: ImuGrade,
}

impl Mission {
    /// With the gravity disturbance the AIMS gravity states describe (5″ deflections, 10 mGal,
    /// correlated over 20 km).
    pub fn simulate(plan: &Plan, grade: ImuGrade, sigma_gnss: f64, seed: u64) -> Mission {
        Self::simulate_with(
            plan,
            grade,
            sigma_gnss,
            seed,
            Some(GravityNoise::NORMAL_GRAVITY),
        )
    }

    /// `gravity`: the disturbance model of the true gravity (`None`: normal gravity).
    pub fn simulate_with(
        plan: &Plan,
        grade: ImuGrade,
        sigma_gnss: f64,
        seed: u64,
        gravity: Option<GravityNoise>,
    ) -> Mission {
        let e = Ellipsoid::WGS84;
        let mut sim = simulate_consistent(&e, plan, RATE);
        if let Some(model) = gravity {
            let dg = simulate_gravity_disturbance(&e, &sim.states, &model, seed.wrapping_add(2));
            add_gravity_disturbance(&mut sim.increments, &sim.states, &dg);
        }
        let (imu, imu_errors) = corrupt_imu(&sim.increments, &grade, seed);
        let spec = GnssSpec {
            interval: 1.0,
            sigma_ned: [sigma_gnss; 3],
            lever_arm_in_body: lever_arm(),
            outages: Vec::new(),
        };
        let gnss = simulate_gnss(&e, &sim.states, &spec, seed.wrapping_add(1));
        Mission {
            truth: sim.states,
            imu,
            imu_errors,
            gnss,
            grade,
        }
    }

    /// Position measurements outside the `outages` windows `[start, end)`.
    pub fn measurements(&self, outages: &[(f64, f64)]) -> Vec<Measurement> {
        self.gnss
            .iter()
            .filter(|f| {
                !outages
                    .iter()
                    .any(|&(a, b)| f.time.seconds() >= a && f.time.seconds() < b)
            })
            .map(|f| Measurement::Position(*f))
            .collect()
    }

    /// The forward pass with `opts`, GNSS removed in the `outages` windows.
    pub fn run(&self, opts: &IntegrationOptions, outages: &[(f64, f64)]) -> ForwardPass {
        self.run_with(opts, &self.measurements(outages))
    }

    /// The forward pass with `opts` and the measurements `ms`.
    pub fn run_with(&self, opts: &IntegrationOptions, ms: &[Measurement]) -> ForwardPass {
        orient_ins::integration::run_forward(opts, &self.initial_state(), &self.imu, ms)
            .expect("the simulated mission runs")
    }

    pub fn options(&self) -> IntegrationOptions {
        IntegrationOptions::for_grade(&self.grade, lever_arm())
    }

    /// The true initial state displaced by about one σ: 3 cm, 5 mm/s, 20″ level, 60″ heading.
    pub fn initial_state(&self) -> InitialState {
        let e = Ellipsoid::WGS84;
        let t = self.truth[0];
        let dr = Vector3::new(0.03, -0.02, 0.03);
        let phi = Vector3::new(20.0, -20.0, 60.0) / ARCSEC;
        InitialState {
            state: NavState {
                position: t.position.moved(&e.geodetic_rate(&t.position, &dr), 1.0),
                vel_in_ned: t.vel_in_ned + Vector3::new(0.005, -0.004, 0.003),
                rot_nav_from_body: nalgebra::UnitQuaternion::from_scaled_axis(-phi)
                    * t.rot_nav_from_body,
                ..t
            },
            sigma_pos_ned: Vector3::repeat(0.05),
            sigma_vel_ned: Vector3::repeat(0.01),
            sigma_att_ned: Vector3::new(30.0, 30.0, 90.0) / ARCSEC,
            sensors: SensorEstimate::zero(lever_arm()),
        }
    }

    pub fn truth_at(&self, time: GpsTime) -> Option<&NavState> {
        let k = ((time - self.truth[0].time) * RATE).round();
        if k < 0.0 {
            return None;
        }
        self.truth
            .get(k as usize)
            .filter(|s| (s.time - time).abs() < 1e-6)
    }
}

/// Navigation error (δr NED m, δv NED m/s, φ NED rad) of `state` against `truth`.
pub fn nav_error(state: &NavState, truth: &NavState) -> SMatrix<f64, 9, 1> {
    let e = Ellipsoid::WGS84;
    let dr = ned_difference(&e, &state.position, &truth.position);
    let dv = state.vel_in_ned - truth.vel_in_ned;
    let c = (state.rot_nav_from_body * truth.rot_nav_from_body.inverse()).scaled_axis();
    let mut x = SMatrix::<f64, 9, 1>::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(&dr);
    x.fixed_rows_mut::<3>(3).copy_from(&dv);
    x.fixed_rows_mut::<3>(6).copy_from(&-c);
    x
}

/// Roll, pitch, heading differences (rad, heading wrapped to ±π).
pub fn euler_error(state: &NavState, truth: &NavState) -> [f64; 3] {
    let a = roll_pitch_heading_from_rot_nav_from_body(
        state.rot_nav_from_body.to_rotation_matrix().matrix(),
    );
    let b = roll_pitch_heading_from_rot_nav_from_body(
        truth.rot_nav_from_body.to_rotation_matrix().matrix(),
    );
    let wrap = |x: f64| {
        (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
    };
    [wrap(a.0 - b.0), wrap(a.1 - b.1), wrap(a.2 - b.2)]
}

/// RMS of position (N, E, D, m) and roll, pitch, heading (″) over the epochs in `[from, to]`.
#[derive(Debug, Clone, Copy)]
pub struct ErrorStats {
    pub count: usize,
    pub pos_rms: [f64; 3],
    pub att_rms_arcsec: [f64; 3],
    pub pos_max: f64,
}

pub fn error_stats(
    mission: &Mission,
    epochs: impl Iterator<Item = SolutionEpoch>,
    from: f64,
    to: f64,
) -> ErrorStats {
    let (mut n, mut p, mut a, mut pmax) = (0usize, [0.0; 3], [0.0; 3], 0.0f64);
    for ep in epochs {
        let t = ep.state.time;
        if t.seconds() < from || t.seconds() > to {
            continue;
        }
        let Some(truth) = mission.truth_at(t) else {
            continue;
        };
        let x = nav_error(&ep.state, truth);
        let eul = euler_error(&ep.state, truth);
        for k in 0..3 {
            p[k] += x[k] * x[k];
            a[k] += eul[k] * eul[k];
        }
        pmax = pmax.max(x.fixed_rows::<3>(0).norm());
        n += 1;
    }
    let rms = |s: [f64; 3], f: f64| s.map(|v| (v / n.max(1) as f64).sqrt() * f);
    ErrorStats {
        count: n,
        pos_rms: rms(p, 1.0),
        att_rms_arcsec: rms(a, ARCSEC),
        pos_max: pmax,
    }
}

/// NEES of the 9 navigation errors at the forward pass's kept epochs in `[from, to]`, with the
/// covariance the pass kept (`P⁺`).
pub fn forward_nees(mission: &Mission, pass: &ForwardPass, from: f64) -> Vec<f64> {
    pass.kept
        .iter()
        .filter(|k| k.time.seconds() >= from)
        .filter_map(|k| {
            let truth = mission.truth_at(k.time)?;
            let x = nav_error(&pass.states[k.state_index], truth);
            let p: SMatrix<f64, 9, 9> = k.updated.fixed_view::<9, 9>(0, 0).into_owned();
            let inv = p.cholesky()?.inverse();
            Some((x.transpose() * inv * x)[(0, 0)])
        })
        .collect()
}
