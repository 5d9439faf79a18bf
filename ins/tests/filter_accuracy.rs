//! Issue 4 must-show: a simulated LN-100-class IMU with 1 Hz GNSS (σ 2 cm) — smoothed position
//! RMS ≤ 2 cm, roll/pitch ≤ 5″, heading ≤ 10″ (seed §8.2: 1–3 cm, 5–7″, ~10″) with the AIMS
//! state; NEES inside the 95 % χ² band when the filter's model is the simulation's (the
//! simulated gravity is normal gravity, so the AIMS gravity states — σ 5″ deflections — make
//! that filter conservative: its mean NEES is about half the expected value).

mod common;

use common::{error_stats, forward_nees, Mission};
use orient_ins::error_state::StateSelection;
use orient_ins::sensors::ImuGrade;
use orient_ins::smoother::{forward_solution, smooth};
use orient_ins::trajectory::Plan;
use orient_ins::Geodetic;

#[test]
fn ln100_with_2cm_gnss_smoothed_accuracy() {
    let mission = mission();
    let plan = block();
    let opts = mission.options();
    let clock = std::time::Instant::now();
    let pass = orient_ins::integration::run_forward(
        &opts,
        &mission.initial_state(),
        &mission.imu,
        &mission.measurements(&[]),
    )
    .unwrap();
    let forward_time = clock.elapsed();
    let smoothed = smooth(&pass).unwrap();
    let total_time = clock.elapsed();
    let end = plan.duration();
    // The first two minutes are the filter's convergence (initial heading σ 90″).
    let from = 120.0;
    let fwd = error_stats(&mission, forward_solution(&pass).epochs(&pass), from, end);
    let sm = error_stats(&mission, smoothed.epochs(&pass), from, end);
    let sm_all = error_stats(&mission, smoothed.epochs(&pass), 0.0, end);
    let rejected = pass.updates.iter().filter(|u| !u.accepted).count();
    println!(
        "{:.0} s at 200 Hz, {} GNSS updates ({rejected} refused), forward {:.2} s, + smoother {:.2} s",
        end,
        pass.updates.len(),
        forward_time.as_secs_f64(),
        total_time.as_secs_f64()
    );
    for (name, s) in [
        ("forward", fwd),
        ("smoothed", sm),
        ("smoothed, from t=0", sm_all),
    ] {
        println!(
            "{name:>18}: position RMS N {:.4} E {:.4} D {:.4} m (max {:.4}); roll {:.2}″ pitch {:.2}″ heading {:.2}″ over {} epochs",
            s.pos_rms[0], s.pos_rms[1], s.pos_rms[2], s.pos_max,
            s.att_rms_arcsec[0], s.att_rms_arcsec[1], s.att_rms_arcsec[2], s.count
        );
    }
    let pos_rms = (sm.pos_rms.iter().map(|v| v * v).sum::<f64>() / 3.0).sqrt();
    assert!(pos_rms <= 0.02, "smoothed position RMS {pos_rms} m");
    assert!(
        sm.att_rms_arcsec[0] <= 5.0 && sm.att_rms_arcsec[1] <= 5.0,
        "{sm:?}"
    );
    assert!(sm.att_rms_arcsec[2] <= 10.0, "{sm:?}");
    assert!(
        sm.pos_rms.iter().zip(&fwd.pos_rms).all(|(s, f)| s <= f),
        "{sm:?} vs {fwd:?}"
    );
}

fn block() -> Plan {
    Plan::airborne_block(Geodetic::from_degrees(40.0, -83.0, 300.0), 0.3, 20.0)
}

fn mission() -> Mission {
    Mission::simulate(&block(), ImuGrade::NAVIGATION, 0.02, 7)
}

#[test]
fn forward_nees_is_inside_the_95_percent_band_with_the_simulation_model() {
    let mission = mission();
    let mut opts = mission.options();
    opts.selection = StateSelection::KF_GINS;
    let pass = orient_ins::integration::run_forward(
        &opts,
        &mission.initial_state(),
        &mission.imu,
        &mission.measurements(&[]),
    )
    .unwrap();
    let from = 120.0;
    let nees = forward_nees(&mission, &pass, from);
    let mean = nees.iter().sum::<f64>() / nees.len() as f64;
    // Per-epoch two-sided 95 % band of χ²(9).
    let inside = nees
        .iter()
        .filter(|&&v| (2.700..=19.023).contains(&v))
        .count() as f64
        / nees.len() as f64;
    println!(
        "forward NEES (9 navigation states) over {} epochs: mean {mean:.2} (expected 9), {:.1} % inside the per-epoch 95 % band [2.70, 19.02]",
        nees.len(),
        100.0 * inside
    );
    assert!(inside >= 0.95, "NEES inside the band at {inside}");
    // The mean of ~1100 correlated epochs: the 95 % band of the mean of independent χ²(9)
    // samples is 9 ± 0.25; correlation widens it, 9 ± 1.5 is kept.
    assert!((7.5..=10.5).contains(&mean), "mean NEES {mean}");
}
