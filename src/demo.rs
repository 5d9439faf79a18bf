//! `orient demo`: the main job on embedded simulated data (`orient_testranges::demo`: a
//! boresight calibration flight through the navigation core and ISO, then the seed's AIMS survey
//! block by DG before and after, ISO and classical AT), printed as a report or one JSON object.

use std::time::Instant;

use anyhow::Result;
use orient_calib::CheckPointSummary;
use orient_testranges::demo::{
    run_demo_with_progress, CalibrationRow, Demo, DemoOptions, SEED_TABLE9_RMS,
};
use serde_json::{json, Value};

use crate::progress::Reporter;

/// Runs the demo with `threads` workers and prints the report (or JSON with `json_out`).
pub fn run(threads: usize, json_out: bool) -> Result<()> {
    let start = Instant::now();
    let mut options = DemoOptions::default();
    options.solver.num_threads = threads;
    let mut reporter = Reporter::new("demo");
    let demo = run_demo_with_progress(&options, &mut |p| reporter.task(p))?;
    drop(reporter);
    let seconds = start.elapsed().as_secs_f64();
    if json_out {
        let rms = |s: &CheckPointSummary| json!(s.rms);
        let calibration: Vec<Value> = demo
            .calibration
            .iter()
            .map(|r| json!({"name": r.name, "unit": r.unit, "truth": r.truth, "estimate": r.estimate, "sigma": r.sigma}))
            .collect();
        let out = json!({
            "schema_version": orient_io::JSON_SCHEMA_VERSION,
            "calibration": calibration,
            "warnings": demo.warnings,
            "check_point_rms_m": {
                "dg_nominal": rms(&demo.dg_nominal),
                "dg_recalibrated": rms(&demo.dg_recalibrated),
                "iso": rms(&demo.iso),
                "classical_at": rms(&demo.classical_at),
                "seed_table9": SEED_TABLE9_RMS,
            },
            "iso_sigma0": demo.iso_sigma0,
            "seconds": seconds,
        });
        println!("{out}");
    } else {
        print!("{}", text(&demo, seconds));
    }
    Ok(())
}

/// The report.
fn text(demo: &Demo, seconds: f64) -> String {
    let f = &demo.flight;
    let (lo, hi) = f.ties_per_image;
    let mut lines = vec![
        format!(
            "orient demo — simulated with orient-testranges, every generator seeded\n\n\
             1. Boresight calibration flight (seed {}): {} images in {} strips at \
             300 / 600 m and 55 / 85 m/s, {:.0} s of 200 Hz LN-100-class IMU and 1 Hz GNSS \
             (σ 2 cm, per-strip shifts σ {:.0} cm) through the GNSS/INS filter and RTS smoother \
             ({} GNSS updates, {} refused by the χ² gate)",
            f.seed,
            f.images,
            f.strips,
            f.duration_s,
            100.0 * f.strip_shift_sigma_m,
            f.gnss_updates,
            f.gnss_rejected
        ),
        format!(
            "   ISO: {lo}–{hi} tie points per image, {} GCPs (σ 2 cm), σ0 {:.3}, {} iterations\n",
            f.gcps, f.sigma0, f.iterations
        ),
    ];
    lines.extend(calibration_lines(&demo.calibration));
    lines.extend(demo.warnings.iter().map(|w| format!("   warning: {w}")));
    lines.push(format!(
        "\n2. Survey block (the seed's AIMS block, seed {}): {} images, {} check \
         points seen in ≥ 2 images; check-point RMS E / N / H (m)",
        demo.survey_seed, demo.survey_images, demo.survey_check_points
    ));
    let rows: [(&str, &CheckPointSummary); 4] = [
        ("DG, nominal calibration", &demo.dg_nominal),
        ("DG, recalibrated (step 1)", &demo.dg_recalibrated),
        ("ISO, ≤ 10 ties/image, 2 GCPs", &demo.iso),
        ("classical AT, all ties, 8 GCPs", &demo.classical_at),
    ];
    for (label, s) in rows {
        lines.push(format!(
            "   {label:<32} {:7.3} {:7.3} {:7.3}",
            s.rms[0], s.rms[1], s.rms[2]
        ));
    }
    let t = SEED_TABLE9_RMS;
    lines.push(format!(
        "   {:<32} {:7.3} {:7.3} {:7.3}   (X, Y, Z; seed's airborne DG)",
        "seed Table 9", t[0], t[1], t[2]
    ));
    let (slo, shi) = demo.survey_ties_per_image;
    lines.push(format!(
        "   (ISO: {slo}–{shi} tie points per image, σ0 {:.3})\n\n{seconds:.1} s",
        demo.iso_sigma0
    ));
    lines.iter().map(|l| format!("{l}\n")).collect()
}

fn calibration_lines(rows: &[CalibrationRow]) -> Vec<String> {
    let mut lines = vec![format!(
        "   {:<13} {:>4} {:>11} {:>11} {:>9} {:>8}",
        "", "unit", "truth", "estimate", "σ", "error/σ"
    )];
    for r in rows {
        let s = r.sigma.unwrap_or(f64::NAN);
        lines.push(format!(
            "   {:<13} {:>4} {:>11.4} {:>11.4} {:>9.4} {:>+8.2}",
            r.name,
            r.unit,
            r.truth,
            r.estimate,
            s,
            (r.estimate - r.truth) / s
        ));
    }
    lines
}
