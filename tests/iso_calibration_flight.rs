//! ISO on the boresight calibration flight (`AimsSpec::calibration_flight`: strips at 300 and
//! 600 m, at 55 and 85 m/s in opposite directions, two cross strips), against the issue's
//! bounds (boresight ≤ 3″ per axis, offset ≤ 1 cm, time offset ≤ 0.2 ms). The AIMS survey
//! block of `tests/iso_aims.rs` (one height, one speed) cannot separate the offset along
//! track from the time offset (correlation −1, σ dt ~0.9 s); two speeds do. Printed per seed
//! for three configurations: everything free as the issue asks (boresight, offset, time
//! offset, c, xp, yp; 2 GCPs; ≤ 10 tie points per image), the IO known (a lab calibration),
//! and the IO known with 8 GCPs.
//!
//! Asserted (held on both seeds): every error < 3.5σ; the time offset separated from the
//! offset (σ dt < 1 ms and no offset-x/time-offset warning) in every configuration.
//! Measured, not met (printed): σ dt ≈ 0.25 ms (the 0.2 ms bound is about 1σ; errors
//! 0.02–0.33 ms); the angles σ ω, φ ≈ 9–13″ with c, xp, yp free (the principal point and the
//! tilts trade off in near-vertical imagery) and ≈ 4″ with the IO known, κ ≈ 3.5″; the offset
//! σ 1–2 cm horizontally and 2–4 cm vertically (c and the offset z trade off even with two
//! heights). Reaching 3″ / 1 cm / 0.2 ms needs more than this flight: more strips and images
//! (σ scales with 1/√n), a third speed or height, or a surveyed offset.

use orient_ba::Options;
use orient_testranges::aims::{simulate, AimsSpec};
use orient_testranges::aims_network::{boresight_error, iso_network, IsoSetup};

const ARCSEC: f64 = 206_264.806_247_096_36;

fn fmt3(v: [f64; 3], scale: f64) -> String {
    format!(
        "{:+7.2} {:+7.2} {:+7.2}",
        v[0] * scale,
        v[1] * scale,
        v[2] * scale
    )
}

#[test]
fn calibration_flight_separates_the_time_offset_from_the_offset() {
    let spec = AimsSpec::calibration_flight();
    let known_io = IsoSetup {
        estimate_io: [false; 10],
        io_perturbation: [0.0; 10],
        ..IsoSetup::default()
    };
    let configurations = [
        ("all free, 2 GCPs", IsoSetup::default()),
        ("IO known, 2 GCPs", known_io.clone()),
        (
            "IO known, 8 GCPs",
            IsoSetup {
                num_gcps: 8,
                ..known_io
            },
        ),
    ];
    let options = Options {
        max_num_iterations: 100,
        function_tolerance: 1e-12,
        parameter_tolerance: 1e-12,
        ..Options::default()
    };
    for seed in [31u64, 32] {
        let m = simulate(&spec, seed);
        println!(
            "seed {seed}: {} images, {} strips; errors (estimate − truth) and σ",
            m.images.len(),
            m.strips.len()
        );
        println!(
            "  {:<18} {:>6} {:>25} {:>25} {:>25} {:>25} {:>8} {:>8}",
            "configuration",
            "σ0",
            "ω φ κ error ″",
            "σ ″",
            "offset error cm",
            "σ cm",
            "dt ms",
            "σ ms"
        );
        for (label, setup) in &configurations {
            let (mut net, _) = iso_network(&m, setup);
            let r = net
                .adjust(&options)
                .unwrap_or_else(|e| panic!("{label}: {e}"));
            assert!(r.summary.termination.is_converged(), "{label}");
            let est = r.boresight.as_ref().unwrap();
            let e = boresight_error(&m, &est.boresight);
            let (sr, so, st) = (
                est.sigma_rotation.unwrap(),
                est.sigma_offset.unwrap(),
                est.sigma_time_offset.unwrap(),
            );
            let rot = [e.rotation[(0, 0)], e.rotation[(1, 0)], e.rotation[(2, 0)]];
            let off = [e.offset[(0, 0)], e.offset[(1, 0)], e.offset[(2, 0)]];
            println!(
                "  {label:<18} {:>6.3} {:>25} {:>25} {:>25} {:>25} {:>+8.3} {:>8.3}",
                r.sigma0,
                fmt3(rot, ARCSEC),
                fmt3(sr, ARCSEC),
                fmt3(off, 100.0),
                fmt3(so, 100.0),
                e.time_offset * 1e3,
                st * 1e3
            );
            for w in &est.warnings {
                println!("    warning: {w}");
            }
            for k in 0..3 {
                assert!(rot[k].abs() < 3.5 * sr[k], "{label} seed {seed}: angle {k}");
                assert!(
                    off[k].abs() < 3.5 * so[k],
                    "{label} seed {seed}: offset {k}"
                );
            }
            assert!(e.time_offset.abs() < 3.5 * st, "{label} seed {seed}: dt");
            assert!(st < 1e-3, "{label} seed {seed}: σ dt {st} s");
            assert!(
                !est.warnings
                    .iter()
                    .any(|w| w.contains("offset x") && w.contains("time offset")),
                "{label} seed {seed}: {:?}",
                est.warnings
            );
        }
    }
}
