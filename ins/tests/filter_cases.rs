//! Cases of the GNSS/INS forward filter (`orient_ins::integration`) beyond the headline
//! accuracy of `filter_accuracy.rs`, each on a simulated mission of a few minutes with a
//! measured number and a stated tolerance:
//!
//! 1. GNSS epochs half an IMU interval off the IMU epochs are updated at their own time
//!    (noise-free: innovations at the µm level; noisy: the accuracy of the aligned case);
//! 2. the lever arm: true vs. wrongly zero, and estimated with the FULL state from a wrong start;
//! 3. GNSS velocity updates (antenna velocity with the lever-arm term) help, innovations are
//!    consistent (mean `νᵀS⁻¹ν` ≈ 3);
//! 4. the χ² gate refuses 1 m outliers at exactly their epochs; without it they do harm;
//! 5. ZUPT at a stop of a land vehicle bridges a GNSS outage;
//! 6. bad input gives the right `IntegrationError` and never a panic;
//! 7. two runs are bitwise identical.
//!
//! Two tests record defects found on the way (fixed since): non-finite times and intervals that
//! `run_forward` accepted, and the pitch jump of `Plan` when the speed reaches or leaves 0 on a
//! grade.

mod common;

use common::{error_stats, lever_arm, nav_error, ErrorStats, Mission, RATE};
use nalgebra::{UnitQuaternion, Vector3};
use orient_ins::error_state::{ImuNoise, StateSelection};
use orient_ins::integration::{
    ned_difference, run_forward, ForwardPass, GnssVelocity, InitialState, IntegrationError,
    IntegrationOptions, Measurement, MeasurementKind, SensorEstimate,
};
use orient_ins::mechanization::NavState;
use orient_ins::sensors::{simulate_gnss, GnssFix, GnssSpec, ImuGrade};
use orient_ins::smoother::{forward_solution, smooth};
use orient_ins::trajectory::{simulate_consistent, Plan, Segment};
use orient_ins::InsError;
use orient_ins::ARCSEC;
use orient_ins::{Ellipsoid, Geodetic, GpsTime};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const E: Ellipsoid = Ellipsoid::WGS84;
const SIGMA_GNSS: f64 = 0.02;

/// A minute of straight flight, a banked 180° turn (±3 °/s, ~20° roll), a climb and a straight
/// line: 6 min at 70–75 m/s.
fn flight() -> Plan {
    Plan::airborne_block(Geodetic::from_degrees(40.0, -83.0, 300.0), 0.3, 5.0)
}

/// 3-D position RMS (m).
fn pos_rms(s: &ErrorStats) -> f64 {
    s.pos_rms.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// The truth at `time` between two samples: position by cubic Hermite in (φ, λ, h) with the
/// geodetic rates of the two velocities, velocity linear, attitude `C₀ Exp(τ Log(C₀ᵀC₁))`.
fn truth_between(truth: &[NavState], time: GpsTime) -> NavState {
    let k = ((time - truth[0].time) * RATE).floor() as usize;
    let (a, b) = (&truth[k], &truth[k + 1]);
    let h = b.time - a.time;
    let tau = (time - a.time) / h;
    let (t2, t3) = (tau * tau, tau * tau * tau);
    let w = [
        2.0 * t3 - 3.0 * t2 + 1.0,
        t3 - 2.0 * t2 + tau,
        -2.0 * t3 + 3.0 * t2,
        t3 - t2,
    ];
    let geo = |g: &Geodetic| Vector3::new(g.lat, g.lon, g.height);
    let ra = E.geodetic_rate(&a.position, &a.vel_in_ned) * h;
    let rb = E.geodetic_rate(&b.position, &b.vel_in_ned) * h;
    let p = geo(&a.position) * w[0] + ra * w[1] + geo(&b.position) * w[2] + rb * w[3];
    let delta = (a.rot_nav_from_body.inverse() * b.rot_nav_from_body).scaled_axis();
    NavState {
        time,
        position: Geodetic {
            lat: p.x,
            lon: p.y,
            height: p.z,
        },
        vel_in_ned: a.vel_in_ned * (1.0 - tau) + b.vel_in_ned * tau,
        rot_nav_from_body: a.rot_nav_from_body * UnitQuaternion::from_scaled_axis(delta * tau),
    }
}

/// GNSS antenna fixes (σ `sigma` simulated, `SIGMA_GNSS` declared) at the given states, one
/// noise draw per state in order: the same seed gives the same noise at aligned and shifted
/// epochs.
fn fixes_at(states: &[NavState], sigma: f64, seed: u64) -> Vec<GnssFix> {
    let spec = GnssSpec {
        interval: 1.0,
        sigma_ned: [sigma; 3],
        lever_arm_in_body: lever_arm(),
        outages: Vec::new(),
    };
    let mut fixes = simulate_gnss(&E, states, &spec, seed);
    assert_eq!(fixes.len(), states.len(), "one fix per state");
    for f in &mut fixes {
        f.sigma_ned = [SIGMA_GNSS; 3];
    }
    fixes
}

/// The truth states at whole seconds 1 … end, and the interpolated truth `offset` s later.
fn whole_seconds(truth: &[NavState], offset: f64) -> Vec<NavState> {
    let end = truth.last().unwrap().time;
    (1..)
        .map(|k| GpsTime(k as f64 + offset))
        .take_while(|&t| t < end)
        .map(|t| {
            if offset == 0.0 {
                *truth.iter().find(|s| (s.time - t).abs() < 1e-9).unwrap()
            } else {
                truth_between(truth, t)
            }
        })
        .collect()
}

fn positions(fixes: &[GnssFix]) -> Vec<Measurement> {
    fixes.iter().map(|f| Measurement::Position(*f)).collect()
}

/// The true initial state with the σ `Mission::initial_state` declares.
fn exact_start(truth: &NavState) -> InitialState {
    InitialState {
        state: *truth,
        sigma_pos_ned: Vector3::repeat(0.05),
        sigma_vel_ned: Vector3::repeat(0.01),
        sigma_att_ned: Vector3::new(30.0, 30.0, 90.0) / ARCSEC,
        sensors: SensorEstimate::zero(lever_arm()),
    }
}

fn forward(mission: &Mission, opts: &IntegrationOptions, ms: &[Measurement]) -> ForwardPass {
    run_forward(opts, &mission.initial_state(), &mission.imu, ms).unwrap()
}

/// Forward and smoothed error statistics over `[from, end]`.
fn stats(mission: &Mission, pass: &ForwardPass, from: f64) -> (ErrorStats, ErrorStats) {
    let end = mission.truth.last().unwrap().time.seconds();
    let fwd = error_stats(mission, forward_solution(pass).epochs(pass), from, end);
    let sm = error_stats(mission, smooth(pass).unwrap().epochs(pass), from, end);
    (fwd, sm)
}

fn show(name: &str, s: &ErrorStats) {
    println!(
        "{name:>28}: position RMS {:.4} m (N {:.4} E {:.4} D {:.4}, max {:.4}); roll {:.2}″ pitch {:.2}″ heading {:.2}″",
        pos_rms(s),
        s.pos_rms[0],
        s.pos_rms[1],
        s.pos_rms[2],
        s.pos_max,
        s.att_rms_arcsec[0],
        s.att_rms_arcsec[1],
        s.att_rms_arcsec[2]
    );
}

// ---------------------------------------------------------------------------------------------
// 1. GNSS epochs between IMU samples.

/// Noise-free IMU and GNSS, GNSS 2.5 ms (half an IMU interval) after the IMU epochs: the update
/// must happen at the fix's own epoch, so the innovation is the split-mechanization error only
/// (µm), where using the nearest IMU state would leave `|v| · 2.5 ms` ≈ 18 cm.
#[test]
fn gnss_between_imu_samples_is_updated_at_its_own_epoch() {
    let plan = flight();
    let sim = simulate_consistent(&E, &plan, RATE);
    let half = 0.5 / RATE;
    let opts = IntegrationOptions::new(ImuNoise::from_grade(&ImuGrade::NAVIGATION), lever_arm());
    let init = exact_start(&sim.states[0]);

    // The interpolation itself, against a 400 Hz truth (odd samples are the half-way epochs).
    let fine = simulate_consistent(&E, &plan, 2.0 * RATE);
    let interp_err = fine
        .states
        .iter()
        .skip(1)
        .step_by(2)
        .filter(|s| s.time < sim.states.last().unwrap().time)
        .map(|s| {
            ned_difference(
                &E,
                &truth_between(&sim.states, s.time).position,
                &s.position,
            )
            .norm()
        })
        .fold(0.0f64, f64::max);

    let shifted = fixes_at(&whole_seconds(&sim.states, half), 0.0, 3);
    let aligned = fixes_at(&whole_seconds(&sim.states, 0.0), 0.0, 3);
    let run =
        |fixes: &[GnssFix]| run_forward(&opts, &init, &sim.increments, &positions(fixes)).unwrap();
    let (ps, pa) = (run(&shifted), run(&aligned));
    let max_innovation = |p: &ForwardPass| {
        p.updates
            .iter()
            .map(|u| u.innovation.norm())
            .fold(0.0f64, f64::max)
    };
    // The forward state at each shifted epoch against the interpolated truth.
    let state_err = shifted
        .iter()
        .map(|f| {
            let s = ps
                .states
                .iter()
                .find(|s| s.time == f.time)
                .expect("a state at the fix");
            nav_error(s, &truth_between(&sim.states, f.time))
                .fixed_rows::<3>(0)
                .norm()
        })
        .fold(0.0f64, f64::max);
    let nearest_gap = shifted
        .iter()
        .map(|f| truth_between(&sim.states, f.time).vel_in_ned.norm() * half)
        .fold(f64::INFINITY, f64::min);
    println!(
        "noise-free, {} fixes 2.5 ms off the IMU epochs: max innovation {:.3e} m (aligned {:.3e} m), max position error at the fix epochs {state_err:.3e} m; Hermite truth vs 400 Hz truth {interp_err:.3e} m; the nearest IMU epoch is ≥ {nearest_gap:.3} m away",
        shifted.len(),
        max_innovation(&ps),
        max_innovation(&pa)
    );
    assert!(
        interp_err < 1e-4,
        "interpolated truth off by {interp_err} m"
    );
    assert_eq!(ps.updates.len(), shifted.len());
    assert!(ps.updates.iter().all(|u| u.accepted));
    // Measured 2.5e-8 m and 3.0e-8 m; 10 µm would already be a 0.006 % timing error.
    assert!(
        max_innovation(&ps) < 1e-5,
        "innovation {} m",
        max_innovation(&ps)
    );
    assert!(
        state_err < 1e-5,
        "state at the fix epochs off by {state_err} m"
    );
    assert!(nearest_gap > 0.15);
}

/// IMU with navigation-grade errors, GNSS σ 2 cm with the same noise draws at whole seconds and
/// 2.5 ms later: the same accuracy (position RMS within 2 % or 0.3 mm, attitude within 2 % or
/// 0.1″; measured: equal to 0.1 mm and 0.01″), an update record at every shifted time, and a
/// state of the pass at each.
#[test]
fn gnss_half_an_imu_interval_off_gives_the_aligned_accuracy() {
    let plan = flight();
    let mission = Mission::simulate(&plan, ImuGrade::NAVIGATION, SIGMA_GNSS, 11);
    let half = 0.5 / RATE;
    let shifted = fixes_at(&whole_seconds(&mission.truth, half), SIGMA_GNSS, 12);
    let aligned = fixes_at(&whole_seconds(&mission.truth, 0.0), SIGMA_GNSS, 12);
    let opts = mission.options();
    let ps = forward(&mission, &opts, &positions(&shifted));
    let pa = forward(&mission, &opts, &positions(&aligned));
    let from = 60.0;
    let (fs, ss) = stats(&mission, &ps, from);
    let (fa, sa) = stats(&mission, &pa, from);
    show("aligned forward", &fa);
    show("shifted forward", &fs);
    show("aligned smoothed", &sa);
    show("shifted smoothed", &ss);

    // Every shifted fix has its update record at exactly its time, and a state there.
    assert_eq!(ps.updates.len(), shifted.len());
    for (u, f) in ps.updates.iter().zip(&shifted) {
        assert_eq!(u.time, f.time);
        assert_eq!(u.kind, MeasurementKind::Position);
    }
    for f in &shifted {
        let i = ps.states.partition_point(|s| s.time < f.time);
        assert_eq!(ps.states[i].time, f.time, "a state at t = {}", f.time);
    }
    // One extra state per fix between samples, none for aligned fixes.
    assert_eq!(ps.states.len(), mission.imu.len() + shifted.len());
    assert_eq!(pa.states.len(), mission.imu.len());
    assert!(ps.states.windows(2).all(|w| w[1].time > w[0].time));

    for (name, a, s) in [("forward", fa, fs), ("smoothed", sa, ss)] {
        let (ra, rs) = (pos_rms(&a), pos_rms(&s));
        println!("{name}: position RMS aligned {ra:.4} m, shifted {rs:.4} m");
        assert!(
            (rs - ra).abs() <= (0.02 * ra).max(3e-4),
            "{name}: {rs} vs {ra}"
        );
        for k in 0..3 {
            let (x, y) = (a.att_rms_arcsec[k], s.att_rms_arcsec[k]);
            assert!(
                (y - x).abs() <= (0.02 * x).max(0.1),
                "{name} attitude {k}: {y}″ vs {x}″"
            );
        }
    }
    assert!(pos_rms(&ss) <= 0.02, "shifted smoothed {}", pos_rms(&ss));
}

// ---------------------------------------------------------------------------------------------
// 2. Lever arm.

/// The true lever arm (|l| = 0.38 m) gives centimetre positions; a lever arm wrongly set to zero
/// puts the IMU at the antenna: the position RMS grows to about |l| (with the gate and its
/// re-acquisition, or without the gate); a gate without re-acquisition locks the filter out.
#[test]
fn a_lever_arm_wrongly_set_to_zero_costs_its_magnitude() {
    let mission = Mission::simulate(&flight(), ImuGrade::NAVIGATION, SIGMA_GNSS, 21);
    let ms = mission.measurements(&[]);
    let good = forward(&mission, &mission.options(), &ms);
    let mut opts = mission.options();
    opts.lever_arm_in_body = Vector3::zeros();
    let zero = forward(&mission, &opts, &ms);
    let from = 60.0;
    let (fg, sg) = stats(&mission, &good, from);
    let (fz, sz) = stats(&mission, &zero, from);
    show("true lever, forward", &fg);
    show("true lever, smoothed", &sg);
    show("zero lever, forward", &fz);
    show("zero lever, smoothed", &sz);
    // Without the gate every (lever-biased) fix is used: the IMU sits at the antenna.
    opts.chi2_gate = false;
    let zero_ungated = forward(&mission, &opts, &ms);
    let (fu, su) = stats(&mission, &zero_ungated, from);
    show("zero lever, no gate, fwd", &fu);
    show("zero lever, no gate, smth", &su);
    let l = lever_arm().norm();
    let refused = |p: &ForwardPass| p.updates.iter().filter(|u| !u.accepted).count();
    println!(
        "|l| = {l:.4} m; refused updates: true lever {}, zero lever {} of {}",
        refused(&good),
        refused(&zero),
        zero.updates.len()
    );
    assert!(pos_rms(&sg) <= 0.02, "true lever: {}", pos_rms(&sg));
    assert!(pos_rms(&fg) <= 0.03, "true lever forward: {}", pos_rms(&fg));
    // The 0.999 gate refuses about one good fix in a thousand (here one, a χ² tail draw).
    assert!(refused(&good) <= 2, "{}", refused(&good));
    // With the gate the 0.38 m misfit (≈ 10 σ) is refused, and a second refusal in a row
    // re-acquires (issue 15): the filter follows the fixes, the error is the lever arm as
    // without the gate. Without re-acquisition (the gate before issue 15) it is refused most
    // of the time and the solution drifts free-inertially: far worse than |l|.
    assert!(!zero.reacquisitions.is_empty() && refused(&zero) <= 10);
    for s in [fz, sz] {
        let r = pos_rms(&s);
        assert!(
            (0.8 * l..=1.2 * l).contains(&r),
            "zero lever: {r} vs |l| {l}"
        );
    }
    opts.chi2_gate = true;
    opts.gate.reaction = orient_ins::gate::Reacquire::Off;
    let locked = forward(&mission, &opts, &ms);
    let (fl, sl) = stats(&mission, &locked, from);
    show("zero lever, no re-acq, fwd", &fl);
    println!("no re-acquisition: {} refused", refused(&locked));
    assert!(
        refused(&locked) > locked.updates.len() / 2,
        "{}",
        refused(&locked)
    );
    for s in [fl, sl] {
        assert!(pos_rms(&s) >= l, "zero lever: {} vs |l| {l}", pos_rms(&s));
    }
    // Without the gate the error is the lever arm itself, |C_b^n l| = |l| at every epoch.
    for s in [fu, su] {
        let r = pos_rms(&s);
        assert!(
            (0.8 * l..=1.2 * l).contains(&r),
            "zero lever, no gate: {r} vs |l| {l}"
        );
        assert!(r >= 20.0 * pos_rms(&sg));
    }
}

/// FULL state (27, with the lever arm): starting 10 cm off per axis (σ 0.2 m), the estimate
/// converges to the true lever arm on the banked-turn flight.
#[test]
fn full_state_estimates_the_lever_arm_from_a_wrong_start() {
    let plan = Plan::airborne_block(Geodetic::from_degrees(40.0, -83.0, 300.0), 0.3, 10.0);
    let mission = Mission::simulate(&plan, ImuGrade::NAVIGATION, SIGMA_GNSS, 23);
    let mut opts = mission.options();
    opts.selection = StateSelection::FULL;
    opts.lever_arm_in_body = lever_arm() + Vector3::new(0.1, -0.1, 0.1);
    opts.lever_arm_sigma = 0.2;
    let ms = mission.measurements(&[]);
    let pass = forward(&mission, &opts, &ms);
    let o = pass.layout.lever_arm.expect("FULL has the lever arm");
    let est = pass.final_sensors.lever_arm_in_body;
    let err = est - lever_arm();
    let sigma = Vector3::from_fn(|k, _| pass.final_covariance[(o + k, o + k)].sqrt());
    let (f, s) = stats(&mission, &pass, 120.0);
    show("FULL, forward", &f);
    show("FULL, smoothed", &s);
    println!(
        "{:.0} s: lever arm estimate {:.4} {:.4} {:.4} m, error {:+.4} {:+.4} {:+.4} m, σ {:.4} {:.4} {:.4} m",
        plan.duration(),
        est.x,
        est.y,
        est.z,
        err.x,
        err.y,
        err.z,
        sigma.x,
        sigma.y,
        sigma.z
    );
    for k in 0..3 {
        assert!(
            err[k].abs() <= 0.015,
            "lever arm axis {k} off by {} m",
            err[k]
        );
        assert!(
            err[k].abs() <= 3.0 * sigma[k],
            "axis {k}: {} vs σ {}",
            err[k],
            sigma[k]
        );
    }
    assert!(pos_rms(&s) <= 0.02, "FULL smoothed {}", pos_rms(&s));
}

// ---------------------------------------------------------------------------------------------
// 3. GNSS velocity.

/// `ω_nb^b` of the truth at sample `k` by central differences of the attitude.
fn body_rate(truth: &[NavState], k: usize) -> Vector3<f64> {
    let (a, b) = (&truth[k - 1], &truth[k + 1]);
    (a.rot_nav_from_body.inverse() * b.rot_nav_from_body).scaled_axis() / (b.time - a.time)
}

/// Earth-relative antenna velocities at the whole seconds: `v + C_b^n (ω_eb^b × l)` with
/// `ω_eb^b = ω_nb^b + C_n^b ω_en^n`, which is `v + C_b^n (ω_ib^b × l) − ω_ie^n × (C_b^n l)` (the
/// filter's model), plus white noise σ `sigma`.
fn antenna_velocities(truth: &[NavState], sigma: f64, seed: u64) -> Vec<GnssVelocity> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let step = RATE.round() as usize;
    (1..)
        .map(|s| s * step)
        .take_while(|&k| k + 1 < truth.len())
        .map(|k| {
            let t = &truth[k];
            let e = Ellipsoid::WGS84;
            let w_en = e.transport_rate_in_ned(t.position.lat, t.position.height, &t.vel_in_ned);
            let lever_vel = t.rot_nav_from_body * body_rate(truth, k).cross(&lever_arm())
                + w_en.cross(&(t.rot_nav_from_body * lever_arm()));
            let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
            let noise = Vector3::new(n(), n(), n()) * sigma;
            GnssVelocity {
                time: t.time,
                vel_in_ned: t.vel_in_ned + lever_vel + noise,
                sigma_ned: [sigma; 3],
            }
        })
        .collect()
}

/// Velocity RMS (3-D, m/s) of the forward states at the truth epochs after `from`.
fn vel_rms(mission: &Mission, pass: &ForwardPass, from: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for s in pass.states.iter().filter(|s| s.time.seconds() >= from) {
        if let Some(t) = mission.truth_at(s.time) {
            sum += nav_error(s, t).fixed_rows::<3>(3).norm_squared();
            n += 1;
        }
    }
    (sum / n as f64).sqrt()
}

/// Mean `νᵀS⁻¹ν` and count of the accepted and refused updates of `kind` after `from`.
fn mean_mahalanobis(pass: &ForwardPass, kind: MeasurementKind, from: f64) -> (f64, usize) {
    let v: Vec<f64> = pass
        .updates
        .iter()
        .filter(|u| u.kind == kind && u.time.seconds() >= from)
        .map(|u| u.mahalanobis2)
        .collect();
    (v.iter().sum::<f64>() / v.len() as f64, v.len())
}

/// Tactical-grade IMU, 1 Hz GNSS position (σ 2 cm) with and without 1 Hz antenna velocity
/// (σ 1 cm/s, lever-arm term from the true body rate): velocity updates do not harm position or
/// attitude (≤ +5 % or +1 mm, +0.5″), and improve the velocity by ≥ 10 %; innovations of both
/// kinds have mean `νᵀS⁻¹ν` ≈ 3 (3 ± 0.45: the mean of ~300 χ²(3) values has σ 0.14; over ten
/// seeds the means were 2.82–3.16 for position, 2.83–3.21 for velocity).
#[test]
fn gnss_velocity_updates_help_and_are_consistent() {
    let sigma_v = 0.01;
    let mission = Mission::simulate(&flight(), ImuGrade::TACTICAL, SIGMA_GNSS, 31);
    let mut opts = mission.options();
    // The filter's model is the simulation's (no gravity states: normal gravity is the truth).
    opts.selection = StateSelection::KF_GINS;
    let pos_only = mission.measurements(&[]);
    // Not 32: the mission's GNSS position noise is drawn from seed 31 + 1 with the same generator,
    // and equal draws would correlate the two noises (position innovations then come out at
    // 3.5, velocity at 2.5 — a test-data artefact, not the filter's).
    let vel = antenna_velocities(&mission.truth, sigma_v, 3177);
    let mut both = pos_only.clone();
    both.extend(vel.iter().map(|v| Measurement::Velocity(*v)));
    both.sort_by(|a, b| a.time().total_cmp(&b.time()));
    let p0 = forward(&mission, &opts, &pos_only);
    let p1 = forward(&mission, &opts, &both);
    let from = 60.0;
    let (f0, s0) = stats(&mission, &p0, from);
    let (f1, s1) = stats(&mission, &p1, from);
    show("position only, forward", &f0);
    show("position + velocity, fwd", &f1);
    show("position only, smoothed", &s0);
    show("position + velocity, smth", &s1);
    let (v0, v1) = (vel_rms(&mission, &p0, from), vel_rms(&mission, &p1, from));
    let (m0, n0) = mean_mahalanobis(&p0, MeasurementKind::Position, from);
    let (m1p, n1p) = mean_mahalanobis(&p1, MeasurementKind::Position, from);
    let (m1v, n1v) = mean_mahalanobis(&p1, MeasurementKind::Velocity, from);
    let refused = p1.updates.iter().filter(|u| !u.accepted).count();
    println!(
        "forward velocity RMS {v0:.5} → {v1:.5} m/s; mean νᵀS⁻¹ν: position only {m0:.3} ({n0}), with velocity: position {m1p:.3} ({n1p}), velocity {m1v:.3} ({n1v}); {refused} refused"
    );
    assert_eq!(n1v, vel.iter().filter(|v| v.time.seconds() >= from).count());
    for (a, b) in [(f0, f1), (s0, s1)] {
        assert!(
            pos_rms(&b) <= (1.05 * pos_rms(&a)).max(pos_rms(&a) + 1e-3),
            "{b:?} vs {a:?}"
        );
        for k in 0..3 {
            let (x, y) = (a.att_rms_arcsec[k], b.att_rms_arcsec[k]);
            assert!(y <= 1.05 * x + 0.5, "attitude {k}: {y}″ vs {x}″");
        }
    }
    assert!(v1 <= 0.9 * v0, "velocity RMS {v1} vs {v0}");
    for m in [m0, m1p, m1v] {
        assert!((2.55..=3.45).contains(&m), "mean νᵀS⁻¹ν {m}");
    }
}

// ---------------------------------------------------------------------------------------------
// 4. χ² gate.

/// The fix moved by `d` (NED, m).
fn displaced(fix: &GnssFix, d: Vector3<f64>) -> GnssFix {
    GnssFix {
        position: fix.position.moved(&E.geodetic_rate(&fix.position, &d), 1.0),
        ..*fix
    }
}

/// Four fixes (σ 2 cm) moved by 1 m: the 0.999 χ² gate refuses exactly those (νᵀS⁻¹ν ≫ 16.3)
/// besides the refusals of the clean data, the pass is then bitwise the pass without them, and
/// the accuracy that of the clean data (within 5 % or 1 mm). With the gate off they are taken:
/// the forward error jumps by decimetres, the RMS grows ≥ 1.5×.
#[test]
fn chi2_gate_refuses_injected_outliers() {
    let mission = Mission::simulate(&flight(), ImuGrade::NAVIGATION, SIGMA_GNSS, 41);
    let outliers = [
        (100.0, Vector3::new(1.0, 0.0, 0.0)),
        (160.0, Vector3::new(0.0, -1.0, 0.0)),
        (220.0, Vector3::new(0.6, 0.0, 0.8)),
        (280.0, Vector3::new(0.0, 0.0, -1.0)),
    ];
    let is_outlier = |t: GpsTime| {
        outliers
            .iter()
            .any(|&(o, _)| (t.seconds() - o).abs() < 1e-9)
    };
    let clean = mission.measurements(&[]);
    let dirty: Vec<Measurement> = clean
        .iter()
        .map(|m| match m {
            Measurement::Position(f) => {
                match outliers
                    .iter()
                    .find(|(o, _)| (f.time.seconds() - o).abs() < 1e-9)
                {
                    Some(&(_, d)) => Measurement::Position(displaced(f, d)),
                    None => *m,
                }
            }
            _ => *m,
        })
        .collect();
    let without: Vec<Measurement> = clean
        .iter()
        .filter(|m| !is_outlier(m.time()))
        .copied()
        .collect();
    assert_eq!(without.len() + outliers.len(), clean.len());

    let opts = mission.options();
    let p_clean = forward(&mission, &opts, &clean);
    let p_gated = forward(&mission, &opts, &dirty);
    let p_without = forward(&mission, &opts, &without);
    let mut ungated = opts.clone();
    ungated.chi2_gate = false;
    let p_ungated = forward(&mission, &ungated, &dirty);

    let refused: Vec<f64> = p_gated
        .updates
        .iter()
        .filter(|u| !u.accepted)
        .map(|u| u.time.seconds())
        .collect();
    let outlier_m2: Vec<f64> = p_gated
        .updates
        .iter()
        .filter(|u| is_outlier(u.time))
        .map(|u| u.mahalanobis2)
        .collect();
    // The clean data have their own χ² tail: the gate refuses about one good fix in a thousand
    // (here two, 4.5σ noise draws). The outliers are refused in addition to those, no others.
    let clean_refused: Vec<f64> = p_clean
        .updates
        .iter()
        .filter(|u| !u.accepted)
        .map(|u| u.time.seconds())
        .collect();
    let mut expected: Vec<f64> = clean_refused
        .iter()
        .copied()
        .chain(outliers.map(|o| o.0))
        .collect();
    expected.sort_by(f64::total_cmp);
    println!(
        "refused at {refused:?} (clean data: {clean_refused:?}); νᵀS⁻¹ν of the outliers {outlier_m2:.0?}"
    );
    assert!(clean_refused.len() <= 2, "{clean_refused:?}");
    assert_eq!(refused, expected);
    assert!(outlier_m2.iter().all(|&m| m > 100.0));
    assert!(p_ungated.updates.iter().all(|u| u.accepted));
    // A refused update leaves state and covariance as they were: the pass is that without them.
    assert_eq!(p_gated.states, p_without.states);
    assert_eq!(p_gated.kept, p_without.kept);

    let from = 60.0;
    let (fc, sc) = stats(&mission, &p_clean, from);
    let (fg, sg) = stats(&mission, &p_gated, from);
    let (fu, su) = stats(&mission, &p_ungated, from);
    show("clean, forward", &fc);
    show("outliers gated, forward", &fg);
    show("outliers taken, forward", &fu);
    show("clean, smoothed", &sc);
    show("outliers gated, smoothed", &sg);
    show("outliers taken, smoothed", &su);
    for (c, g) in [(fc, fg), (sc, sg)] {
        assert!(
            pos_rms(&g) <= (1.05 * pos_rms(&c)).max(pos_rms(&c) + 1e-3),
            "{g:?} vs {c:?}"
        );
    }
    assert!(
        fu.pos_max >= 0.2 && fu.pos_max >= 5.0 * fg.pos_max,
        "{} vs {}",
        fu.pos_max,
        fg.pos_max
    );
    assert!(
        pos_rms(&fu) >= 1.5 * pos_rms(&fg),
        "{} vs {}",
        pos_rms(&fu),
        pos_rms(&fg)
    );
    assert!(
        pos_rms(&su) >= 1.5 * pos_rms(&sg),
        "{} vs {}",
        pos_rms(&su),
        pos_rms(&sg)
    );
}

// ---------------------------------------------------------------------------------------------
// 5. ZUPT.

fn segment(duration: f64, speed: f64, heading_rate_deg: f64) -> Segment {
    Segment {
        duration,
        speed,
        heading_rate: heading_rate_deg.to_radians(),
        vertical_speed: 0.0,
    }
}

/// A land vehicle (no roll in turns): 10–15 m/s with two 90° turns, a stop of 90 s from
/// t = 220 s (at rest from 225 s, after the 5 s transition, to 310 s), then driving again.
fn drive_with_stop() -> (Plan, f64, f64) {
    let plan = Plan {
        start: Geodetic::from_degrees(40.0, -83.0, 250.0),
        heading: 1.0,
        segments: vec![
            segment(60.0, 10.0, 0.0),
            segment(30.0, 10.0, 3.0),
            segment(60.0, 15.0, 0.0),
            segment(30.0, 10.0, -3.0),
            segment(40.0, 10.0, 0.0),
            segment(90.0, 0.0, 0.0),
            segment(60.0, 10.0, 0.0),
        ],
        transition: 5.0,
        coordinated_turns: false,
    };
    (plan, 225.0, 310.0)
}

/// Tactical-grade IMU, GNSS (σ 2 cm) lost for 75 s during the stop: without ZUPT the forward
/// position drifts by metres; with 10 Hz zero-velocity updates (σ 1 mm/s) over the time at rest
/// it drifts by less than 5 mm from where the last fix left it — at least 100× less. (The ZUPTs
/// carry no simulated noise, so their mean `νᵀS⁻¹ν` is well below 3.)
#[test]
fn zupt_bridges_a_gnss_outage_at_a_stop() {
    let (plan, rest_from, rest_to) = drive_with_stop();
    let mission = Mission::simulate(&plan, ImuGrade::TACTICAL, SIGMA_GNSS, 51);
    // The plan handles speed 0: at rest the truth does not move, its increments are finite.
    let rest: Vec<&NavState> = mission
        .truth
        .iter()
        .filter(|s| s.time.seconds() >= rest_from && s.time.seconds() <= rest_to)
        .collect();
    let still = rest
        .iter()
        .map(|s| ned_difference(&E, &s.position, &rest[0].position).norm())
        .fold(0.0f64, f64::max);
    let turn = rest
        .iter()
        .map(|s| (s.rot_nav_from_body.inverse() * rest[0].rot_nav_from_body).angle())
        .fold(0.0f64, f64::max);
    assert!(rest.iter().all(|s| s.vel_in_ned == Vector3::zeros()));
    assert!(
        still < 1e-9 && turn < 1e-12,
        "at rest: moved {still} m, turned {turn} rad"
    );
    assert!(mission.imu.iter().all(|i| i
        .dtheta
        .iter()
        .chain(i.dvel.iter())
        .all(|v| v.is_finite())));
    assert!(mission.truth.iter().all(|s| s
        .rot_nav_from_body
        .quaternion()
        .coords
        .iter()
        .all(|v| v.is_finite())));

    let outage = (rest_from + 5.0, rest_to - 5.0);
    let gnss = mission.measurements(&[outage]);
    let zupts: Vec<Measurement> = (0..)
        .map(|k| rest_from + 0.1 * k as f64)
        .take_while(|&t| t <= rest_to + 1e-9)
        .map(|time| Measurement::ZeroVelocity {
            time: GpsTime(time),
            sigma: 0.001,
        })
        .collect();
    let mut with_zupt = gnss.clone();
    with_zupt.extend(zupts.iter().copied());
    with_zupt.sort_by(|a, b| a.time().total_cmp(&b.time()));
    let opts = mission.options();
    let p0 = forward(&mission, &opts, &gnss);
    let p1 = forward(&mission, &opts, &with_zupt);

    // Forward position error over the outage: the largest, and the largest change from the
    // error at the last fix before it (the drift).
    let drift = |p: &ForwardPass| {
        let errs: Vec<Vector3<f64>> = p
            .states
            .iter()
            .filter(|s| s.time.seconds() >= outage.0 - 1.0 && s.time.seconds() < outage.1)
            .filter_map(|s| {
                let t = mission.truth_at(s.time)?;
                Some(nav_error(s, t).fixed_rows::<3>(0).into_owned())
            })
            .collect();
        let max = errs.iter().map(|e| e.norm()).fold(0.0f64, f64::max);
        let drift = errs
            .iter()
            .map(|e| (e - errs[0]).norm())
            .fold(0.0f64, f64::max);
        (max, drift)
    };
    let ((max0, drift0), (max1, drift1)) = (drift(&p0), drift(&p1));
    // The same stop found by the detector (no ZUPT list given).
    let mut auto = opts.clone();
    auto.zupt = Some(orient_ins::zupt::ZuptDetector::default());
    let p2 = forward(&mission, &auto, &gnss);
    let auto_times: Vec<f64> = p2
        .updates
        .iter()
        .filter(|u| u.kind == MeasurementKind::ZeroVelocity)
        .map(|u| u.time.seconds())
        .collect();
    let (max2, drift2) = drift(&p2);
    println!(
        "automatic ZUPT: {} updates in [{:.1}, {:.1}] s (stop [{rest_from:.1}, {rest_to:.1}] s), drift {drift2:.5} m, max {max2:.5} m",
        auto_times.len(),
        auto_times.first().copied().unwrap_or(f64::NAN),
        auto_times.last().copied().unwrap_or(f64::NAN)
    );
    assert!(
        auto_times
            .iter()
            .all(|&t| t > rest_from && t <= rest_to + 1.0),
        "a ZUPT while moving: {auto_times:?}"
    );
    assert!(
        auto_times.len() >= 100,
        "{} automatic ZUPTs",
        auto_times.len()
    );
    assert!(drift2 * 100.0 <= drift0, "{drift2} vs {drift0}");
    let z: Vec<_> = p1
        .updates
        .iter()
        .filter(|u| u.kind == MeasurementKind::ZeroVelocity)
        .collect();
    let z_refused = z.iter().filter(|u| !u.accepted).count();
    let z_mean = z.iter().map(|u| u.mahalanobis2).sum::<f64>() / z.len() as f64;
    let end = plan.duration();
    let (_, s0) = stats(&mission, &p0, 60.0);
    let (_, s1) = stats(&mission, &p1, 60.0);
    println!(
        "{:.0} s outage at rest: forward position error max {max0:.4} m (drift {drift0:.4} m) without ZUPT, {max1:.5} m (drift {drift1:.5} m) with {} ZUPTs ({z_refused} refused, mean νᵀS⁻¹ν {z_mean:.2}); {end:.0} s drive",
        outage.1 - outage.0,
        z.len()
    );
    show("no ZUPT, smoothed", &s0);
    show("ZUPT, smoothed", &s1);
    assert_eq!(z.len(), zupts.len());
    assert!(drift0 >= 1.0, "without ZUPT the drift is only {drift0} m");
    assert!(drift1 <= 0.005, "with ZUPT the drift is {drift1} m");
    assert!(max1 <= 0.03, "with ZUPT the error reaches {max1} m");
    assert!(drift1 * 100.0 <= drift0, "{drift1} vs {drift0}");
    assert!(max1 * 20.0 <= max0, "{max1} vs {max0}");
    assert!(z_refused == 0);
    assert!(pos_rms(&s1) <= pos_rms(&s0));
}

/// Largest body rate |Δθ|/dt (rad/s) of a plan's ideal increments, and its time.
fn largest_rate(plan: &Plan) -> (f64, f64) {
    let sim = simulate_consistent(&E, plan, RATE);
    sim.increments
        .iter()
        .skip(1)
        .map(|i| (i.dtheta.norm() / i.dt, i.time.seconds()))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

/// A stop on a grade — driving off from rest onto a slope (`Plan::land_van`'s first block),
/// or stopping at the end of a climb — must not turn the vehicle abruptly. Today the pitch is
/// `asin(w/V)` while moving and 0 at V = 0, so it jumps at the instant the speed leaves or
/// reaches 0: land_van pitches up 1.146° within one 5 ms increment at t = 30.005 s (4.0 rad/s),
/// a stop after a 1 m/s climb at 10 m/s pitches down 5.74° (20 rad/s). The level stops of
/// `drive_with_stop` are fine (0.05 rad/s, the 3 °/s turns).
#[test]
fn stops_on_a_grade_keep_the_attitude_continuous() {
    let (level, _, _) = drive_with_stop();
    let van = Plan::land_van(Geodetic::from_degrees(30.5, 114.4, 20.0), 1.0, 3.0);
    let climb_then_stop = Plan {
        start: Geodetic::from_degrees(40.0, -83.0, 250.0),
        heading: 1.0,
        segments: vec![
            Segment {
                duration: 20.0,
                speed: 10.0,
                heading_rate: 0.0,
                vertical_speed: 1.0,
            },
            segment(20.0, 0.0, 0.0),
            segment(20.0, 10.0, 0.0),
        ],
        transition: 5.0,
        coordinated_turns: false,
    };
    let rates: Vec<(f64, f64)> = [level, van, climb_then_stop]
        .iter()
        .map(largest_rate)
        .collect();
    println!(
        "largest body rate (rad/s, at t s): level stop {:?}, land_van {:?}, climb then stop {:?}",
        rates[0], rates[1], rates[2]
    );
    // The plans turn at 3 °/s (0.052 rad/s) at most; pitching onto a grade over the 5 s
    // transition needs far less than 1 rad/s.
    for (name, r) in ["level stop", "land_van", "climb then stop"]
        .iter()
        .zip(&rates)
    {
        assert!(r.0 < 1.0, "{name}: {} rad/s at t = {} s", r.0, r.1);
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Bad input.

/// A 20 s banked turn with 1 Hz fixes: input for the bad-input cases.
fn short_mission() -> Mission {
    let plan = Plan {
        start: Geodetic::from_degrees(40.0, -83.0, 300.0),
        heading: 0.3,
        segments: vec![segment(20.0, 50.0, 1.0)],
        transition: 5.0,
        coordinated_turns: true,
    };
    Mission::simulate(&plan, ImuGrade::NAVIGATION, SIGMA_GNSS, 61)
}

/// `run_forward` behind `catch_unwind`: a panic fails the test with the case's name.
fn run_guarded(
    name: &str,
    opts: &IntegrationOptions,
    init: &InitialState,
    imu: &[orient_ins::ImuIncrement],
    ms: &[Measurement],
) -> Result<ForwardPass, IntegrationError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_forward(opts, init, imu, ms)
    }))
    .unwrap_or_else(|_| panic!("{name}: run_forward panicked"))
    .map_err(|e| match e {
        InsError::Integration(e) => e,
        e => panic!("{name}: not an integration error: {e:?}"),
    })
}

fn with_position_sigma(ms: &[Measurement], index: usize, sigma: [f64; 3]) -> Vec<Measurement> {
    let mut ms = ms.to_vec();
    if let Measurement::Position(f) = &mut ms[index] {
        f.sigma_ned = sigma;
    }
    ms
}

/// Each documented error with its fields, and no panic on any of these or on a set of further
/// hostile inputs (non-finite times, intervals, σ, positions, options).
#[test]
fn bad_input_gives_the_right_error_and_never_panics() {
    let mission = short_mission();
    let opts = mission.options();
    let init = mission.initial_state();
    let imu = &mission.imu;
    let ms = mission.measurements(&[]);
    let run = |name: &str, imu: &[orient_ins::ImuIncrement], ms: &[Measurement]| {
        let r = run_guarded(name, &opts, &init, imu, ms);
        println!("{name}: {:?}", r.as_ref().map(|p| p.states.len()));
        r
    };
    assert!(run("valid", imu, &ms).is_ok());

    documented_errors(&run, opts.clone(), init, imu, ms.clone());

    let hostile = hostile_cases(opts.clone(), init, imu, ms.clone());
    for (name, o, i, imu, ms) in &hostile {
        let r = run_guarded(name, o, i, imu, ms);
        println!(
            "{name}: {:?}",
            r.map(|p| (p.states.len(), p.updates.len(), p.outside_imu))
        );
    }
    // Of these, the outside measurements are counted, the in-interval ones each get an epoch.
    let p = run_guarded("outside", &opts, &init, imu, &hostile[12].4).unwrap();
    assert_eq!((p.updates.len(), p.outside_imu), (0, 3));
    let p = run_guarded("in one interval", &opts, &init, imu, &hostile[13].4).unwrap();
    assert_eq!((p.updates.len(), p.states.len()), (4, imu.len() + 4));
}

/// The outcome of one forward pass.
type Pass = Result<ForwardPass, IntegrationError>;

/// A run of the forward filter, named and logged.
type Run<'r> = dyn Fn(&str, &[orient_ins::ImuIncrement], &[Measurement]) -> Pass + 'r;

/// Each documented error of `run_forward` with its fields.
fn documented_errors(
    run: &Run<'_>,
    opts: IntegrationOptions,
    init: InitialState,
    imu: &[orient_ins::ImuIncrement],
    ms: Vec<Measurement>,
) {
    // Too few increments.
    assert_eq!(
        run("no IMU", &imu[..0], &ms).unwrap_err(),
        IntegrationError::TooFewIncrements(0)
    );
    assert_eq!(
        run("one increment", &imu[..1], &ms).unwrap_err(),
        IntegrationError::TooFewIncrements(1)
    );

    // IMU time not increasing: repeated, going back, NaN.
    let mut bad = imu.to_vec();
    bad[5].time = bad[4].time;
    assert_eq!(
        run("repeated IMU time", &bad, &ms).unwrap_err(),
        IntegrationError::ImuTimeNotIncreasing {
            index: 5,
            time: imu[4].time
        }
    );
    let mut bad = imu.to_vec();
    bad[7].time = bad[6].time - 0.001;
    assert_eq!(
        run("IMU time going back", &bad, &ms).unwrap_err(),
        IntegrationError::ImuTimeNotIncreasing {
            index: 7,
            time: imu[6].time - 0.001
        }
    );
    let mut bad = imu.to_vec();
    bad[3].time = GpsTime(f64::NAN);
    assert!(matches!(
        run("NaN IMU time", &bad, &ms).unwrap_err(),
        IntegrationError::ImuTimeNotIncreasing { index: 3, time } if time.is_nan()
    ));

    // Measurements out of order.
    let mut bad = ms.clone();
    bad.swap(2, 3);
    assert_eq!(
        run("swapped measurements", imu, &bad).unwrap_err(),
        IntegrationError::MeasurementsNotSorted {
            index: 3,
            time: ms[2].time()
        }
    );

    // σ ≤ 0, NaN, ∞ for each kind.
    let t5 = ms[5].time();
    for sigma in [0.0, -0.02, f64::INFINITY] {
        let bad = with_position_sigma(&ms, 5, [0.02, sigma, 0.02]);
        assert_eq!(
            run("bad position σ", imu, &bad).unwrap_err(),
            IntegrationError::BadSigma {
                index: 5,
                time: t5,
                sigma
            }
        );
    }
    let bad = with_position_sigma(&ms, 5, [f64::NAN, 0.02, 0.02]);
    assert!(matches!(
        run("NaN position σ", imu, &bad).unwrap_err(),
        IntegrationError::BadSigma { index: 5, time, sigma } if time == t5 && sigma.is_nan()
    ));
    let mut bad = ms.clone();
    bad.insert(
        6,
        Measurement::Velocity(GnssVelocity {
            time: t5,
            vel_in_ned: Vector3::zeros(),
            sigma_ned: [0.01, 0.01, 0.0],
        }),
    );
    assert_eq!(
        run("zero velocity σ", imu, &bad).unwrap_err(),
        IntegrationError::BadSigma {
            index: 6,
            time: t5,
            sigma: 0.0
        }
    );
    for sigma in [0.0, -1.0, f64::NAN] {
        let mut bad = ms.clone();
        bad.insert(
            0,
            Measurement::ZeroVelocity {
                time: GpsTime(0.5),
                sigma,
            },
        );
        let err = run("bad ZUPT σ", imu, &bad).unwrap_err();
        assert!(
            matches!(err, IntegrationError::BadSigma { index: 0, time: GpsTime(0.5), sigma: s } if s.to_bits() == sigma.to_bits()),
            "{err:?}"
        );
    }

    // The initial state at another time than the first increment.
    let mut late = init;
    late.state.time = imu[0].time + 0.01;
    let err = run_guarded("initial time", &opts, &late, imu, &ms).unwrap_err();
    assert_eq!(
        err,
        IntegrationError::InitialTime {
            state: imu[0].time + 0.01,
            imu: imu[0].time
        }
    );

    // Non-finite increments.
    for (k, v) in [
        (10usize, f64::NAN),
        (11, f64::INFINITY),
        (12, f64::NEG_INFINITY),
    ] {
        let mut bad = imu.to_vec();
        if k == 10 {
            bad[k].dtheta.y = v;
        } else {
            bad[k].dvel.z = v;
        }
        match run("non-finite increment", &bad, &ms).unwrap_err() {
            IntegrationError::NotFinite(what) => {
                let what = what.to_string();
                assert!(what.contains(&format!("IMU increment {k} ")), "{what}")
            }
            e => panic!("increment {k}: {e:?}"),
        }
    }
}

type Case<'a> = (
    &'a str,
    IntegrationOptions,
    InitialState,
    Vec<orient_ins::ImuIncrement>,
    Vec<Measurement>,
);

/// Inputs outside the documented checks (non-finite fixes, dt, σ, options; measurements outside
/// the IMU data or several in one interval): whatever comes back, no panic.
fn hostile_cases(
    opts: IntegrationOptions,
    init: InitialState,
    imu: &[orient_ins::ImuIncrement],
    ms: Vec<Measurement>,
) -> Vec<Case<'static>> {
    let nan_fix = {
        let mut m = ms.clone();
        if let Measurement::Position(f) = &mut m[5] {
            f.position.lat = f64::NAN;
        }
        m
    };
    let far_fix = {
        let mut m = ms.clone();
        if let Measurement::Position(f) = &mut m[5] {
            f.position.height = 1e300;
        }
        m
    };
    let mut hostile: Vec<Case> = Vec::new();
    let mut push = |name, o: &IntegrationOptions, i: &InitialState, imu: Vec<_>, ms: Vec<_>| {
        hostile.push((name, o.clone(), *i, imu, ms))
    };
    let edit_imu = |f: &dyn Fn(&mut Vec<orient_ins::ImuIncrement>)| {
        let mut v = imu.to_vec();
        f(&mut v);
        v
    };
    push("NaN fix latitude", &opts, &init, imu.to_vec(), nan_fix);
    push(
        "fix 1e300 m high",
        &opts,
        &init,
        imu.to_vec(),
        far_fix.clone(),
    );
    let mut o = opts.clone();
    o.chi2_gate = false;
    push(
        "fix 1e300 m high, no gate",
        &o,
        &init,
        imu.to_vec(),
        far_fix,
    );
    push(
        "zero dt",
        &opts,
        &init,
        edit_imu(&|v| v[100].dt = 0.0),
        ms.clone(),
    );
    push(
        "negative dt",
        &opts,
        &init,
        edit_imu(&|v| v[100].dt = -0.005),
        ms.clone(),
    );
    push(
        "1e300 Δv",
        &opts,
        &init,
        edit_imu(&|v| v[50].dvel.z = 1e300),
        ms.clone(),
    );
    let mut i = init;
    i.sigma_pos_ned.x = f64::NAN;
    push("NaN initial σ", &opts, &i, imu.to_vec(), ms.clone());
    let mut i = init;
    i.state.position.lat = f64::NAN;
    push("NaN initial latitude", &opts, &i, imu.to_vec(), ms.clone());
    let mut o = opts.clone();
    o.propagation_interval = 0.0;
    push(
        "propagation interval 0",
        &o,
        &init,
        imu.to_vec(),
        ms.clone(),
    );
    let mut o = opts.clone();
    o.propagation_interval = f64::NAN;
    o.smoother_interval = f64::NAN;
    push("NaN intervals", &o, &init, imu.to_vec(), ms.clone());
    let mut o = opts.clone();
    o.imu_noise.correlation_time = 0.0;
    push("correlation time 0", &o, &init, imu.to_vec(), ms.clone());
    let mut o = opts.clone();
    o.selection = StateSelection::FULL;
    o.lever_arm_sigma = f64::NAN;
    push("NaN lever-arm σ", &o, &init, imu.to_vec(), ms.clone());
    push(
        "measurements outside the IMU data",
        &opts,
        &init,
        imu.to_vec(),
        vec![
            Measurement::ZeroVelocity {
                time: GpsTime(-5.0),
                sigma: 0.01,
            },
            Measurement::ZeroVelocity {
                time: GpsTime(0.0),
                sigma: 0.01,
            },
            Measurement::ZeroVelocity {
                time: GpsTime(1e6),
                sigma: 0.01,
            },
        ],
    );
    push(
        "several measurements in one IMU interval",
        &opts,
        &init,
        imu.to_vec(),
        (1..5)
            .map(|k| Measurement::ZeroVelocity {
                time: GpsTime(0.005 + 0.0001 * k as f64),
                sigma: 1.0,
            })
            .collect(),
    );
    hostile
}

/// Non-finite times and intervals that `check_inputs` lets through today (see the report):
/// a NaN initial time or first IMU time passes the `InitialTime` check (NaN compares false),
/// a NaN measurement time stalls the measurement cursor and silently drops every later
/// measurement, a NaN `dt` gives `Ok` with NaN states when there are no measurements, and the
/// first increment (used for coning and sculling) is never checked.
#[test]
fn non_finite_times_and_intervals_are_refused() {
    let mission = short_mission();
    let opts = mission.options();
    let init = mission.initial_state();
    let ms = mission.measurements(&[]);
    let mut failures = Vec::new();
    let mut expect = |name: &str,
                      r: Result<ForwardPass, IntegrationError>,
                      ok: &dyn Fn(&IntegrationError) -> bool| {
        match r {
            Err(e) if ok(&e) => {}
            other => failures.push(format!("{name}: {:?}", other.map(|p| p.states.len()))),
        }
    };
    let mut i = init;
    i.state.time = GpsTime(f64::NAN);
    expect(
        "NaN initial time",
        run_guarded("", &opts, &i, &mission.imu, &ms),
        &|e| matches!(e, IntegrationError::InitialTime { .. }),
    );
    let mut imu = mission.imu.clone();
    imu[0].time = GpsTime(f64::NAN);
    expect(
        "NaN first IMU time",
        run_guarded("", &opts, &init, &imu, &ms),
        &|e| {
            matches!(
                e,
                IntegrationError::ImuTimeNotIncreasing { index: 0, .. }
                    | IntegrationError::InitialTime { .. }
            )
        },
    );
    let mut imu = mission.imu.clone();
    imu[0].dtheta.x = f64::NAN;
    expect(
        "NaN first increment",
        run_guarded("", &opts, &init, &imu, &ms),
        &|e| matches!(e, IntegrationError::NotFinite(_)),
    );
    let mut imu = mission.imu.clone();
    imu[100].dt = f64::NAN;
    expect("NaN dt", run_guarded("", &opts, &init, &imu, &[]), &|e| {
        matches!(e, IntegrationError::NotFinite(_))
    });
    let mut m = ms.clone();
    if let Measurement::Position(f) = &mut m[5] {
        f.time = GpsTime(f64::NAN);
    }
    expect(
        "NaN measurement time",
        run_guarded("", &opts, &init, &mission.imu, &m),
        &|e| {
            matches!(
                e,
                IntegrationError::NotFinite(_) | IntegrationError::MeasurementsNotSorted { .. }
            )
        },
    );
    assert!(failures.is_empty(), "accepted: {failures:#?}");
}

// ---------------------------------------------------------------------------------------------
// 7. Determinism.

fn state_bits(s: &NavState) -> [u64; 11] {
    let q = s.rot_nav_from_body.quaternion().coords;
    [
        s.time.to_bits(),
        s.position.lat.to_bits(),
        s.position.lon.to_bits(),
        s.position.height.to_bits(),
        s.vel_in_ned.x.to_bits(),
        s.vel_in_ned.y.to_bits(),
        s.vel_in_ned.z.to_bits(),
        q.x.to_bits(),
        q.y.to_bits(),
        q.z.to_bits(),
        q.w.to_bits(),
    ]
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// The same inputs twice (FULL state; position fixes between IMU samples, velocity, an outlier
/// the gate refuses): bitwise the same states, kept covariances, updates and smoothed solution.
#[test]
fn two_runs_are_bitwise_identical() {
    let run = || {
        let mission = Mission::simulate(&flight(), ImuGrade::TACTICAL, SIGMA_GNSS, 71);
        let mut fixes = fixes_at(&whole_seconds(&mission.truth, 0.5 / RATE), SIGMA_GNSS, 72);
        fixes[150] = displaced(&fixes[150], Vector3::new(1.0, 0.0, 0.0));
        let mut ms = positions(&fixes);
        ms.extend(
            antenna_velocities(&mission.truth, 0.01, 7177)
                .into_iter()
                .map(Measurement::Velocity),
        );
        ms.sort_by(|a, b| a.time().total_cmp(&b.time()));
        let mut opts = mission.options();
        opts.selection = StateSelection::FULL;
        let pass = forward(&mission, &opts, &ms);
        let smoothed: Vec<[u64; 11]> = smooth(&pass)
            .unwrap()
            .epochs(&pass)
            .map(|e| state_bits(&e.state))
            .collect();
        (mission.imu, pass, smoothed)
    };
    let (imu_a, a, sa) = run();
    let (imu_b, b, sb) = run();
    let imu_bits = |imu: &[orient_ins::ImuIncrement]| -> Vec<u64> {
        imu.iter()
            .flat_map(|i| {
                [
                    i.time.0, i.dt, i.dtheta.x, i.dtheta.y, i.dtheta.z, i.dvel.x, i.dvel.y,
                    i.dvel.z,
                ]
            })
            .map(f64::to_bits)
            .collect()
    };
    assert!(
        imu_bits(&imu_a) == imu_bits(&imu_b),
        "simulated IMU differs"
    );
    let refused = a.updates.iter().filter(|u| !u.accepted).count();
    println!(
        "{} states, {} kept epochs, {} updates ({refused} refused), {} smoothed epochs: compared bit for bit",
        a.states.len(),
        a.kept.len(),
        a.updates.len(),
        sa.len()
    );
    assert!(refused >= 1);
    assert_eq!(a.states.len(), b.states.len());
    assert!(a
        .states
        .iter()
        .zip(&b.states)
        .all(|(x, y)| state_bits(x) == state_bits(y)));
    assert_eq!(a.kept.len(), b.kept.len());
    for (x, y) in a.kept.iter().zip(&b.kept) {
        assert_eq!(
            (x.time.to_bits(), x.state_index),
            (y.time.to_bits(), y.state_index)
        );
        for (p, q) in [
            (&x.predicted, &y.predicted),
            (&x.updated, &y.updated),
            (&x.transition, &y.transition),
        ] {
            assert!(
                bits(p.as_slice()) == bits(q.as_slice()),
                "kept epoch t = {}",
                x.time
            );
        }
        assert_eq!(
            x.correction.as_ref().map(|c| bits(c.as_slice())),
            y.correction.as_ref().map(|c| bits(c.as_slice()))
        );
    }
    assert_eq!(a.updates.len(), b.updates.len());
    for (x, y) in a.updates.iter().zip(&b.updates) {
        assert_eq!(
            (
                x.time.to_bits(),
                x.kind,
                bits(x.innovation.as_slice()),
                x.mahalanobis2.to_bits(),
                x.accepted
            ),
            (
                y.time.to_bits(),
                y.kind,
                bits(y.innovation.as_slice()),
                y.mahalanobis2.to_bits(),
                y.accepted
            )
        );
    }
    assert!(bits(a.final_covariance.as_slice()) == bits(b.final_covariance.as_slice()));
    assert_eq!(a.final_sensors, b.final_sensors);
    assert!(sa == sb, "smoothed solution differs");
}
