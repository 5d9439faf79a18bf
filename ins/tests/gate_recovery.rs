//! Issue 15 item 1 must-show: a gate that cannot lock the filter out. A MEMS van whose GNSS
//! fixes step by 1 m (east) 2 s into the run and stay there — the RTK jumps of the real rover
//! data. The filter is settled at a few cm, so the χ² gate refuses the step; with the default
//! re-acquisition (a second refusal in a row, covariance inflated) it takes the new level within a few
//! seconds, reports when, and follows the fixes for the rest of the run; without it
//! ([`Reacquire::Off`], the behaviour before) it stays locked out or is dragged off by a late
//! acceptance.

mod common;

use common::{nav_error, Mission};
use nalgebra::Vector3;
use orient_ins::gate::Reacquire;
use orient_ins::integration::{ForwardPass, Measurement, MeasurementKind};
use orient_ins::sensors::{GnssFix, ImuGrade};
use orient_ins::trajectory::Plan;
use orient_ins::{Ellipsoid, Geodetic};

const STEP_AT: f64 = 2.0;

fn step_east() -> Vector3<f64> {
    Vector3::new(0.0, 1.0, 0.0)
}

/// The fixes from `STEP_AT` on moved by `step_east`.
fn stepped(mission: &Mission) -> Vec<Measurement> {
    let e = Ellipsoid::WGS84;
    mission
        .gnss
        .iter()
        .map(|f| {
            let mut f: GnssFix = *f;
            if f.time.seconds() >= STEP_AT {
                f.position = f
                    .position
                    .moved(&e.geodetic_rate(&f.position, &step_east()), 1.0);
            }
            Measurement::Position(f)
        })
        .collect()
}

struct Outcome {
    /// Horizontal RMS (m) against the stepped truth from 10 s on, and its largest value.
    rms: f64,
    max: f64,
    refused: usize,
    reacquired_at: Vec<f64>,
    mean_nis: f64,
}

fn outcome(mission: &Mission, pass: &ForwardPass) -> Outcome {
    let (mut sum, mut n, mut max) = (0.0, 0usize, 0.0f64);
    for state in pass.states.iter().filter(|s| s.time.seconds() >= 10.0) {
        let Some(truth) = mission.truth_at(state.time) else {
            continue;
        };
        let mut x = nav_error(state, truth);
        x[1] -= step_east()[1];
        let h = x[0].hypot(x[1]);
        sum += h * h;
        max = max.max(h);
        n += 1;
    }
    let positions: Vec<_> = pass
        .updates
        .iter()
        .filter(|u| u.kind == MeasurementKind::Position)
        .collect();
    Outcome {
        rms: (sum / n as f64).sqrt(),
        max,
        refused: positions.iter().filter(|u| !u.accepted).count(),
        reacquired_at: pass
            .reacquisitions
            .iter()
            .map(|r| r.time.seconds())
            .collect(),
        mean_nis: positions.iter().map(|u| u.mahalanobis2).sum::<f64>() / positions.len() as f64,
    }
}

#[test]
fn a_1_m_step_in_the_fixes_is_reacquired_within_seconds() {
    let plan = Plan::land_van(Geodetic::from_degrees(30.5, 114.4, 20.0), 1.0, 3.0);
    let mission = Mission::simulate(&plan, ImuGrade::MEMS, 0.05, 15);
    let ms = stepped(&mission);
    let run = |reaction: Reacquire| {
        let mut opts = mission.options();
        opts.gate.reaction = reaction;
        outcome(&mission, &mission.run_with(&opts, &ms))
    };
    // The smoother over a pass with a re-acquisition: the opened covariance is part of that
    // epoch's P⁻ (process noise, not information), so the step is not smoothed backwards
    // into the epochs before it as an error.
    let pass = mission.run_with(&mission.options(), &ms);
    let smoothed = orient_ins::smoother::smooth(&pass).expect("smooths");
    let (mut sum, mut n) = (0.0, 0usize);
    for ep in smoothed
        .epochs(&pass)
        .filter(|e| e.state.time.seconds() >= 10.0)
    {
        if let Some(truth) = mission.truth_at(ep.state.time) {
            let mut x = nav_error(&ep.state, truth);
            x[1] -= step_east()[1];
            sum += x[0] * x[0] + x[1] * x[1];
            n += 1;
        }
    }
    let smoothed_rms = (sum / n as f64).sqrt();
    let (off, inflate, reset) = (
        run(Reacquire::Off),
        run(Reacquire::Inflate),
        run(Reacquire::Reset),
    );
    for (name, o) in [("off", &off), ("inflate", &inflate), ("reset", &reset)] {
        println!(
            "{name:>8}: horizontal RMS {:.3} m (max {:.3} m) from 10 s; {} of {} fixes refused; re-acquired at {:?} s; mean NIS {:.1}",
            o.rms,
            o.max,
            o.refused,
            ms.len(),
            o.reacquired_at,
            o.mean_nis
        );
    }
    for o in [&inflate, &reset] {
        assert_eq!(o.reacquired_at.len(), 1, "one re-acquisition");
        let t = o.reacquired_at[0];
        assert!(t > STEP_AT && t <= STEP_AT + 3.0, "re-acquired at {t} s");
        assert!(o.rms < 0.1 && o.max < 0.3, "{} {}", o.rms, o.max);
        assert!(o.refused <= 3, "{} refused", o.refused);
    }
    println!("smoothed (inflate): horizontal RMS {smoothed_rms:.3} m from 10 s");
    assert!(
        smoothed_rms <= inflate.rms,
        "{smoothed_rms} vs {}",
        inflate.rms
    );
    assert!(off.reacquired_at.is_empty());
    assert!(
        off.rms > 10.0 * inflate.rms,
        "without re-acquisition: {} m",
        off.rms
    );
}
