//! Variance-component estimation (`orient_calib::variance_components`, `orient adjust --vce`)
//! on the simulated AIMS block (ISO with every tie point, image points and GPS/INS poses
//! weighted, time offset held): with the GPS/INS σ given 5× too small and the image σ 2× too
//! large, the estimated σ come back to those estimated from the right σ within 10 % over 5
//! seeds (measured: 0.02 %), and the boresight is then as good as with the right σ.
//!
//! "The right σ" for the GPS/INS poses is the estimate from the σ the simulation gives them
//! (the smoother's covariance): VCE finds the pose errors 4.5–7.8× larger than that covariance
//! says — it does not know the GNSS errors common to a strip.

use orient_ba::models::network::Network;
use orient_calib::project::{adjust_project, InitialValues, Project, ProjectOptions};
use orient_calib::variance_components::{VceGroup, VceOptions};
use orient_testranges::aims::{simulate, AimsSpec};
use orient_testranges::aims_network::{boresight_error, iso_network, IsoSetup};

const SEEDS: [u64; 5] = [20_010_461, 20_010_462, 20_010_463, 20_010_464, 20_010_465];

fn adjust(net: Network, vce: bool) -> orient_calib::project::ProjectAdjustment {
    let project = Project {
        network: net,
        ..Project::default()
    };
    let options = ProjectOptions {
        vce: vce.then(VceOptions::default),
        ..ProjectOptions::default()
    };
    let a = adjust_project(&project, InitialValues::AsGiven, &options).expect("ISO");
    assert!(a.result.summary.termination.is_converged());
    a
}

#[test]
fn vce_recovers_mis_scaled_sigma_in_the_aims_block() {
    println!("seed       image σ factor (want 0.5)  GPS/INS σ factor (want 5)  iterations  boresight err ″ right σ / VCE");
    let mut worst = 0.0f64;
    for seed in SEEDS {
        let mission = simulate(&AimsSpec::default(), seed);
        // One height and one speed: the offset x and the time offset are nearly one direction
        // (relative eigenvalue ~1e-13 once the σ are rescaled); the time offset is held.
        let setup = IsoSetup {
            estimate_time_offset: false,
            all_tie_points: true,
            ..IsoSetup::default()
        };
        let (net, _) = iso_network(&mission, &setup);
        let right = adjust(net.clone(), true);
        let mut wrong = net.clone();
        for o in &mut wrong.observations {
            o.sigma_mm *= 2.0;
        }
        for o in &mut wrong.ins_observations {
            o.covariance /= 25.0;
        }
        let fixed = adjust(wrong.clone(), false);
        let estimated = adjust(wrong, true);
        let report = estimated.variance_components.as_ref().unwrap();
        let right_report = right.variance_components.as_ref().unwrap();
        let factor = |r: &orient_calib::variance_components::VceReport, g: VceGroup| {
            r.components
                .iter()
                .find(|c| c.group == g)
                .unwrap()
                .sigma_factor
        };
        // The estimate relative to the one with the right σ given (the simulation's σ are
        // not exactly those of the GPS/INS errors: the smoother's σ).
        let image =
            factor(report, VceGroup::ImagePoints) / factor(right_report, VceGroup::ImagePoints);
        let ins = factor(report, VceGroup::GnssIns) / factor(right_report, VceGroup::GnssIns);
        let err = |a: &orient_calib::project::ProjectAdjustment| {
            let b = &a.result.boresight.as_ref().unwrap().boresight;
            let e = boresight_error(&mission, b);
            e.rotation.iter().map(|v| v.abs()).fold(0.0, f64::max) * orient_ins::ARCSEC
        };
        println!(
            "{seed}  {image:.4} (right σ: {:.4})  {ins:.4} (right σ: {:.4})  {}  {:.2} / {:.2} (σ as given: {:.2})",
            factor(right_report, VceGroup::ImagePoints),
            factor(right_report, VceGroup::GnssIns),
            report.iterations,
            err(&right),
            err(&estimated),
            err(&fixed),
        );
        worst = worst
            .max((image / 0.5 - 1.0).abs())
            .max((ins / 5.0 - 1.0).abs());
        assert!(
            err(&estimated) <= 1.05 * err(&right) + 0.1,
            "{seed}: boresight {:.2}″ with VCE, {:.2}″ with the right σ",
            err(&estimated),
            err(&right)
        );
    }
    assert!(worst < 0.10, "an estimated σ is {:.1} % off", 100.0 * worst);
}
