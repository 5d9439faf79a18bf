//! Issue 4 must-show: a simulated LN-100-class IMU with 1 Hz GNSS (σ 2 cm) — smoothed position
//! RMS ≤ 2 cm, roll/pitch ≤ 5″, heading ≤ 10″ (seed §8.2: 1–3 cm, 5–7″, ~10″) with the AIMS
//! state; NEES inside the 95 % χ² band. The simulation carries the gravity disturbance the AIMS
//! gravity states describe (5″ deflections, 10 mGal, correlated over 20 km), so the AIMS filter
//! is the matched one; the same data through the KF-GINS state (no gravity states) is printed.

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
    let pass = mission.run(&opts, &[]);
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

/// Four flights (seeds 1–4; one flight holds only ~4 correlation times of the gravity field, so
/// a single run's mean NEES scatters by ±30 %): the per-epoch NEES inside the 95 % band of
/// χ²(9) at ≥ 90 % of the epochs (measured 92 %: the epochs of one flight are strongly
/// correlated) and the mean NEES within 9 ± 1.5.
#[test]
fn forward_nees_is_inside_the_95_percent_band() {
    let from = 120.0;
    let (mut all, mut all_other) = (Vec::new(), Vec::new());
    for seed in 1..=4 {
        let mission = Mission::simulate(&block(), ImuGrade::NAVIGATION, 0.02, seed);
        let run = |selection| {
            let mut opts = mission.options();
            opts.selection = selection;
            forward_nees(&mission, &mission.run(&opts, &[]), from)
        };
        let nees = run(StateSelection::AIMS);
        let other = run(StateSelection::KF_GINS);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        println!(
            "seed {seed}: mean NEES {:.2} over {} epochs (KF-GINS state, no gravity states: {:.1})",
            mean(&nees),
            nees.len(),
            mean(&other)
        );
        all.extend(nees);
        all_other.extend(other);
    }
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    let inside = all
        .iter()
        .filter(|&&v| (2.700..=19.023).contains(&v))
        .count() as f64
        / all.len() as f64;
    let mean_other = all_other.iter().sum::<f64>() / all_other.len() as f64;
    println!(
        "forward NEES (9 navigation states), 4 flights, {} epochs: mean {mean:.2} (expected 9), \
         {:.1} % inside the per-epoch 95 % band [2.70, 19.02]; without gravity states {mean_other:.1}",
        all.len(),
        100.0 * inside
    );
    assert!(inside >= 0.90, "NEES inside the band at {inside}");
    assert!((7.5..=10.5).contains(&mean), "mean NEES {mean}");
    assert!(
        mean_other > 2.0 * mean,
        "unmodelled gravity shows: {mean_other}"
    );
}
