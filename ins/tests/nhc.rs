//! Issue 15 item 2: non-holonomic constraints on a simulated MEMS land vehicle (`Plan::land_van`:
//! straights at 10–15 m/s, 90° curves, stops; no roll, pitch along the path, so the body
//! velocity has no lateral or vertical part). A 30 s GNSS outage while the van drives through a
//! curve: with the constraints the position error in the outage is a fraction of the
//! free-inertial one and the heading is at least as good over the run; without them the run is
//! the filter of before.

mod common;

use common::{euler_error, nav_error, Mission};
use orient_ins::integration::{ForwardPass, MeasurementKind};
use orient_ins::nhc::NonHolonomic;
use orient_ins::sensors::ImuGrade;
use orient_ins::trajectory::Plan;
use orient_ins::Geodetic;

/// In the first block: the 60 s straight at 15 m/s ends at 90 s, the curve runs 90–120 s.
const OUTAGE: (f64, f64) = (80.0, 110.0);

/// Horizontal position RMS (m) in the outage and heading RMS (deg) from 40 s on.
fn errors(mission: &Mission, pass: &ForwardPass) -> (f64, f64) {
    let (mut pos, mut np, mut head, mut nh) = (0.0, 0usize, 0.0, 0usize);
    for s in &pass.states {
        let Some(truth) = mission.truth_at(s.time) else {
            continue;
        };
        let t = s.time.seconds();
        if (OUTAGE.0..OUTAGE.1).contains(&t) {
            let x = nav_error(s, truth);
            pos += x[0] * x[0] + x[1] * x[1];
            np += 1;
        }
        if t >= 40.0 {
            head += euler_error(s, truth)[2].powi(2);
            nh += 1;
        }
    }
    (
        (pos / np as f64).sqrt(),
        (head / nh as f64).sqrt().to_degrees(),
    )
}

#[test]
fn constraints_bound_a_mems_van_in_an_outage() {
    let plan = Plan::land_van(Geodetic::from_degrees(30.5, 114.4, 20.0), 0.7, 4.0);
    let mission = Mission::simulate(&plan, ImuGrade::MEMS, 0.05, 21);
    let free = mission.run(&mission.options(), &[OUTAGE]);
    let mut opts = mission.options();
    opts.nhc = Some(NonHolonomic {
        sigma_lateral: 0.05,
        sigma_vertical: 0.05,
        ..NonHolonomic::default()
    });
    let constrained = mission.run(&opts, &[OUTAGE]);
    let ((pos_free, head_free), (pos_nhc, head_nhc)) =
        (errors(&mission, &free), errors(&mission, &constrained));
    let nhc: Vec<_> = constrained
        .updates
        .iter()
        .filter(|u| u.kind == MeasurementKind::NonHolonomic)
        .collect();
    let mean_nis = nhc.iter().map(|u| u.mahalanobis2).sum::<f64>() / nhc.len() as f64;
    println!(
        "MEMS van, outage {OUTAGE:?} s: horizontal RMS in it {pos_free:.2} m free, {pos_nhc:.2} m \
         with NHC; heading RMS {head_free:.3}° / {head_nhc:.3}°; {} constraint updates, mean NIS \
         {mean_nis:.2}",
        nhc.len()
    );
    assert!(free
        .updates
        .iter()
        .all(|u| u.kind != MeasurementKind::NonHolonomic));
    assert!(nhc.len() > 1000 && nhc.iter().all(|u| u.accepted));
    assert!(pos_nhc < 0.5 * pos_free, "{pos_nhc} vs {pos_free} m");
    assert!(head_nhc <= head_free, "{head_nhc} vs {head_free}°");
    // A truly non-holonomic vehicle: the constraint's NIS (2 informative rows) is honest.
    assert!(mean_nis < 4.0, "mean NIS {mean_nis}");
}
