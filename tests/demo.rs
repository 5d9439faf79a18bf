//! `orient demo` (the main job on embedded simulated data) and `orient demo-bal` (the engine
//! on an embedded BAL-style scene) run anywhere.

mod common;

use std::process::Command;

#[test]
fn demo_bal_converges_to_the_noise_level() {
    let out = Command::new(env!("CARGO_BIN_EXE_orient"))
        .args(["demo-bal", "--json"])
        .output()
        .expect("run orient demo");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(common::undocumented_keys(&v, "bal"), Vec::<String>::new());
    assert_eq!(v["schema_version"], orient_io::JSON_SCHEMA_VERSION);
    assert_eq!(v["converged"], true, "{v}");
    // σ0 of the image residuals against the simulated noise σ = 0.5 px.
    let n = v["num_residuals"].as_f64().unwrap();
    let u = v["num_parameters"].as_f64().unwrap();
    let sigma0 = (2.0 * v["final_cost"].as_f64().unwrap() / (n - u)).sqrt();
    assert!((sigma0 - 0.5).abs() < 0.02, "σ0 = {sigma0}");
}

/// The main job: the calibration flight's estimates against the truth, and direct
/// georeferencing with the recalibrated system at least as good as the seed's Table 9 (and
/// better than with the nominal calibration).
#[test]
fn demo_recalibrates_and_georeferences() {
    let out = Command::new(env!("CARGO_BIN_EXE_orient"))
        .args(["demo", "--json"])
        .env_remove("ORIENT_PROGRESS")
        .output()
        .expect("run orient demo");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // Progress on stderr (not a terminal: one line per stage), the JSON alone on stdout.
    for k in 1..=6 {
        assert!(
            stderr.contains(&format!("({k} of 6 stages)")),
            "stage {k}: {stderr}"
        );
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(common::undocumented_keys(&v, "demo"), Vec::<String>::new());
    assert_eq!(v["schema_version"], orient_io::JSON_SCHEMA_VERSION);
    for row in v["calibration"].as_array().expect("calibration rows") {
        let f = |k: &str| row[k].as_f64().unwrap();
        let ratio = (f("estimate") - f("truth")) / f("sigma");
        println!("{:<12} error/σ {ratio:+.2}", row["name"].as_str().unwrap());
        assert!(ratio.abs() < 3.5, "{row}");
    }
    let rms = &v["check_point_rms_m"];
    let axis = |k: &str, a: usize| rms[k][a].as_f64().unwrap();
    for a in 0..3 {
        println!(
            "axis {a}: DG nominal {:.3} recalibrated {:.3} (Table 9 {:.3}), ISO {:.3}, AT {:.3}",
            axis("dg_nominal", a),
            axis("dg_recalibrated", a),
            axis("seed_table9", a),
            axis("iso", a),
            axis("classical_at", a)
        );
        assert!(axis("dg_recalibrated", a) <= axis("seed_table9", a));
        assert!(axis("dg_recalibrated", a) < axis("dg_nominal", a));
    }
}
