//! `orient demo` runs anywhere (embedded synthetic data) and converges to the noise level.

use std::process::Command;

#[test]
fn demo_converges_to_the_noise_level() {
    let out = Command::new(env!("CARGO_BIN_EXE_orient"))
        .args(["demo", "--json"])
        .output()
        .expect("run orient demo");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["converged"], true, "{v}");
    // σ0 of the image residuals against the simulated noise σ = 0.5 px.
    let n = v["num_residuals"].as_f64().unwrap();
    let u = v["num_parameters"].as_f64().unwrap();
    let sigma0 = (2.0 * v["final_cost"].as_f64().unwrap() / (n - u)).sqrt();
    assert!((sigma0 - 0.5).abs() < 0.02, "σ0 = {sigma0}");
}
