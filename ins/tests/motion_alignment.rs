//! Issue 15 item 2: in-motion alignment of a simulated MEMS land vehicle (`Plan::land_van`: a
//! 30 s stop, then straights and 90° curves) whose configured initial heading is wrong by 150°.
//! The filter started from it does not recover (its linear error state cannot absorb 150°); the
//! coarse in-motion alignment (GNSS course + levelling, `ins::motion_alignment`) followed by the
//! filter with non-holonomic constraints (the fine stage) finds the heading to a fraction of a
//! degree and follows the truth.

mod common;

use common::{euler_error, nav_error, Mission};
use nalgebra::{UnitQuaternion, Vector3};
use orient_ins::integration::{run_forward, ForwardPass, SensorEstimate};
use orient_ins::motion_alignment::{align_in_motion, MotionAlignment};
use orient_ins::nhc::NonHolonomic;
use orient_ins::sensors::ImuGrade;
use orient_ins::trajectory::Plan;
use orient_ins::{Ellipsoid, Geodetic};

/// Heading RMS (deg) and horizontal position RMS (m) from `from` s on.
fn errors(mission: &Mission, pass: &ForwardPass, from: f64) -> (f64, f64) {
    let (mut h, mut p, mut n) = (0.0, 0.0, 0usize);
    for s in pass.states.iter().filter(|s| s.time.seconds() >= from) {
        let Some(truth) = mission.truth_at(s.time) else {
            continue;
        };
        h += euler_error(s, truth)[2].powi(2);
        let x = nav_error(s, truth);
        p += x[0] * x[0] + x[1] * x[1];
        n += 1;
    }
    let n = n.max(1) as f64;
    ((h / n).sqrt().to_degrees(), (p / n).sqrt())
}

#[test]
fn a_150_degree_heading_error_survives_the_in_motion_alignment() {
    let e = Ellipsoid::WGS84;
    let plan = Plan::land_van(Geodetic::from_degrees(30.5, 114.4, 20.0), 0.7, 4.0);
    let mission = Mission::simulate(&plan, ImuGrade::MEMS, 0.05, 33);
    let mut opts = mission.options();
    opts.nhc = Some(NonHolonomic {
        sigma_lateral: 0.05,
        sigma_vertical: 0.05,
        ..NonHolonomic::default()
    });
    let ms = mission.measurements(&[]);

    // The configured start: heading 150° off, σ 10° (what a user might give).
    let mut wrong = mission.initial_state();
    wrong.state.rot_nav_from_body =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 150f64.to_radians())
            * wrong.state.rot_nav_from_body;
    wrong.sigma_att_ned.z = 10f64.to_radians();
    let unaligned = run_forward(&opts, &wrong, &mission.imu, &ms).expect("runs");

    let aligned = align_in_motion(
        &e,
        &mission.imu,
        &mission.gnss,
        &common::lever_arm(),
        SensorEstimate::zero(common::lever_arm()),
        &MotionAlignment::default(),
    )
    .expect("the van moves");
    let truth = mission.truth_at(aligned.initial.state.time).expect("truth");
    let coarse = euler_error(&aligned.initial.state, truth).map(f64::to_degrees);
    let pass = run_forward(
        &opts,
        &aligned.initial,
        &mission.imu[aligned.start_index..],
        &ms,
    )
    .expect("runs");
    let t0 = aligned.initial.state.time.seconds();
    let (heading, pos) = errors(&mission, &pass, t0 + 60.0);
    let (heading_unaligned, pos_unaligned) = errors(&mission, &unaligned, t0 + 60.0);
    println!(
        "MEMS van, heading 150° off: aligned in motion at {t0:.1} s ({:.2} m/s), coarse roll/pitch/heading \
         error {coarse:.2?}°; from 60 s later heading RMS {heading:.3}°, horizontal {pos:.3} m \
         (unaligned: {heading_unaligned:.1}°, {pos_unaligned:.1} m)",
        aligned.speed
    );
    assert!(t0 > 30.0 && t0 < 40.0, "aligned once moving, at {t0} s");
    assert!(coarse[2].abs() < 5.0, "coarse heading error {}°", coarse[2]);
    assert!(coarse[0].abs() < 3.0 && coarse[1].abs() < 3.0, "{coarse:?}");
    assert!(heading < 0.5, "heading RMS {heading}°");
    assert!(pos < 0.5, "horizontal RMS {pos} m");
    assert!(
        heading_unaligned > 10.0 * heading,
        "{heading_unaligned}° unaligned"
    );
}
