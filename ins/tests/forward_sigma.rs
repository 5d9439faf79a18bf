//! Issue 15 item 4: a forward-only run (`ProcessingOptions::smooth` off, so the pass keeps no
//! smoother matrices) reports the filter's own σ at every epoch — the same σ as a pass kept for
//! the smoother, growing through a GNSS outage — not the initial σ repeated.

mod common;

use common::Mission;
use orient_ins::processing::{process, ProcessingOptions};
use orient_ins::sensors::ImuGrade;
use orient_ins::smoother::SolutionEpoch;
use orient_ins::trajectory::Plan;
use orient_ins::Geodetic;

/// Horizontal position σ (m).
fn horizontal(e: &SolutionEpoch) -> f64 {
    e.sigma[0].hypot(e.sigma[1])
}

/// The epoch at or just before `t` (s).
fn at(epochs: &[SolutionEpoch], t: f64) -> &SolutionEpoch {
    epochs
        .iter()
        .rev()
        .find(|e| e.state.time.seconds() <= t)
        .expect("an epoch before t")
}

#[test]
fn forward_only_sigma_is_the_filters_at_every_epoch() {
    let plan = Plan::land_van(Geodetic::from_degrees(30.5, 114.4, 20.0), 1.0, 2.0);
    let mission = Mission::simulate(&plan, ImuGrade::TACTICAL, 0.02, 15);
    let outage = (100.0, 130.0);
    let ms = mission.measurements(&[outage]);
    let opts = mission.options();
    let run = |smooth: bool| {
        let o = ProcessingOptions {
            smooth,
            ..ProcessingOptions::default()
        };
        process(&opts, &mission.initial_state(), &mission.imu, &ms, &o).expect("runs")
    };
    let forward = run(false);
    // The forward solution of a pass kept for the smoother: the reference σ.
    let reference = forward_reference(&mission, &ms);
    let kept: Vec<SolutionEpoch> = orient_ins::smoother::forward_solution(&reference)
        .epochs(&reference)
        .collect();
    let epochs = &forward.epochs;
    assert_eq!(epochs.len(), kept.len());
    for (a, b) in epochs.iter().zip(&kept) {
        assert_eq!(a.state, b.state);
        assert_eq!(a.sigma, b.sigma, "t = {}", a.state.time);
    }
    let first = &epochs[0];
    let before = at(epochs, outage.0 - 0.01);
    let end = at(epochs, outage.1 - 0.01);
    let last = epochs.last().unwrap();
    println!(
        "horizontal σ: initial {:.4} m, before the outage {:.4} m, at its end {:.4} m, last {:.4} m",
        horizontal(first),
        horizontal(before),
        horizontal(end),
        horizontal(last)
    );
    assert!(
        horizontal(end) > 3.0 * horizontal(before),
        "σ grows through the 30 s outage"
    );
    assert_ne!(
        last.sigma, first.sigma,
        "σ at the last epoch is not the initial σ"
    );
    assert!(horizontal(last) < horizontal(end));
    // The smoother still runs on a pass kept for it, and refuses one that is not.
    assert!(run(true).smoothed);
    assert!(orient_ins::smoother::smooth(&forward.pass).is_err());
}

/// The same forward pass with the smoother's matrices kept.
fn forward_reference(
    mission: &Mission,
    ms: &[orient_ins::integration::Measurement],
) -> orient_ins::integration::ForwardPass {
    let mut opts = mission.options();
    opts.keep_for_smoother = true;
    orient_ins::integration::run_forward(&opts, &mission.initial_state(), &mission.imu, ms)
        .expect("runs")
}
