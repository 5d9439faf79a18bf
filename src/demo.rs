//! `orient demo`: the main job on embedded simulated data (`orient_testranges::demo`: a
//! boresight calibration flight through the navigation core and ISO, then the seed's AIMS survey
//! block by DG before and after, ISO and classical AT), printed as a report or one JSON object.

use std::time::Instant;

use anyhow::Result;
use orient_calib::CheckPointSummary;
use orient_testranges::demo::{
    run_demo_with_progress, CalibrationRow, Demo, DemoOptions, SEED_TABLE9_RMS,
};
use serde::Serialize;

use crate::progress::Reporter;

/// Runs the demo with `threads` workers and prints the report (or JSON with `json_out`), both
/// rendered from one [`DemoDocument`].
pub fn run(threads: usize, json_out: bool) -> Result<()> {
    let start = Instant::now();
    let mut options = DemoOptions::default();
    options.solver.num_threads = threads;
    let mut reporter = Reporter::new("demo");
    let demo = run_demo_with_progress(&options, &mut |p| reporter.task(p))?;
    drop(reporter);
    let document = DemoDocument::new(&demo, start.elapsed().as_secs_f64());
    if json_out {
        println!("{}", serde_json::to_string(&document)?);
    } else {
        print!("{}", document.text());
    }
    Ok(())
}

/// The result document of `orient demo` (keys in docs/json-schema.md).
#[derive(Debug, Serialize)]
struct DemoDocument<'a> {
    schema_version: u32,
    flight: FlightDocument,
    /// Truth, estimate and σ of the calibration parameters, each row in its `unit`.
    calibration: Vec<CalibrationRowDocument<'a>>,
    warnings: &'a [String],
    survey: SurveyDocument,
    check_point_rms_m: CheckPointRms,
    iso_sigma0: f64,
    seconds: f64,
}

/// The calibration flight.
#[derive(Debug, Serialize)]
struct FlightDocument {
    seed: u64,
    num_images: usize,
    num_strips: usize,
    duration_s: f64,
    strip_shift_sigma_m: f64,
    gnss_updates: usize,
    gnss_refused: usize,
    ties_per_image_min_max: [usize; 2],
    num_gcps: usize,
    sigma0: f64,
    iterations: usize,
}

/// One calibration parameter (values in `unit`).
#[derive(Debug, Serialize)]
struct CalibrationRowDocument<'a> {
    name: &'a str,
    unit: &'a str,
    truth: f64,
    estimate: f64,
    sigma: Option<f64>,
}

/// The survey block.
#[derive(Debug, Serialize)]
struct SurveyDocument {
    seed: u64,
    num_images: usize,
    num_check_points: usize,
    ties_per_image_min_max: [usize; 2],
}

/// Check-point RMS per map axis E, N, H (m).
#[derive(Debug, Serialize)]
struct CheckPointRms {
    dg_nominal: [f64; 3],
    dg_recalibrated: [f64; 3],
    iso: [f64; 3],
    classical_at: [f64; 3],
    seed_table9: [f64; 3],
}

impl<'a> DemoDocument<'a> {
    fn new(demo: &'a Demo, seconds: f64) -> Self {
        let f = &demo.flight;
        let rms = |s: &CheckPointSummary| s.rms;
        DemoDocument {
            schema_version: orient_io::JSON_SCHEMA_VERSION,
            flight: FlightDocument {
                seed: f.seed,
                num_images: f.images,
                num_strips: f.strips,
                duration_s: f.duration_s,
                strip_shift_sigma_m: f.strip_shift_sigma_m,
                gnss_updates: f.gnss_updates,
                gnss_refused: f.gnss_rejected,
                ties_per_image_min_max: [f.ties_per_image.0, f.ties_per_image.1],
                num_gcps: f.gcps,
                sigma0: f.sigma0,
                iterations: f.iterations,
            },
            calibration: demo
                .calibration
                .iter()
                .map(|r: &CalibrationRow| CalibrationRowDocument {
                    name: r.name,
                    unit: r.unit,
                    truth: r.truth,
                    estimate: r.estimate,
                    sigma: r.sigma,
                })
                .collect(),
            warnings: &demo.warnings,
            survey: SurveyDocument {
                seed: demo.survey_seed,
                num_images: demo.survey_images,
                num_check_points: demo.survey_check_points,
                ties_per_image_min_max: [
                    demo.survey_ties_per_image.0,
                    demo.survey_ties_per_image.1,
                ],
            },
            check_point_rms_m: CheckPointRms {
                dg_nominal: rms(&demo.dg_nominal),
                dg_recalibrated: rms(&demo.dg_recalibrated),
                iso: rms(&demo.iso),
                classical_at: rms(&demo.classical_at),
                seed_table9: SEED_TABLE9_RMS,
            },
            iso_sigma0: demo.iso_sigma0,
            seconds,
        }
    }

    /// The report.
    fn text(&self) -> String {
        let f = &self.flight;
        let [lo, hi] = f.ties_per_image_min_max;
        let mut lines = vec![
            format!(
                "orient demo — simulated with orient-testranges, every generator seeded\n\n\
                 1. Boresight calibration flight (seed {}): {} images in {} strips at \
                 300 / 600 m and 55 / 85 m/s, {:.0} s of 200 Hz LN-100-class IMU and 1 Hz GNSS \
                 (σ 2 cm, per-strip shifts σ {:.0} cm) through the GNSS/INS filter and RTS smoother \
                 ({} GNSS updates, {} refused by the χ² gate)",
                f.seed,
                f.num_images,
                f.num_strips,
                f.duration_s,
                100.0 * f.strip_shift_sigma_m,
                f.gnss_updates,
                f.gnss_refused
            ),
            format!(
                "   ISO: {lo}–{hi} tie points per image, {} GCPs (σ 2 cm), σ0 {:.3}, {} iterations\n",
                f.num_gcps, f.sigma0, f.iterations
            ),
        ];
        lines.extend(calibration_lines(&self.calibration));
        lines.extend(self.warnings.iter().map(|w| format!("   warning: {w}")));
        let survey = &self.survey;
        lines.push(format!(
            "\n2. Survey block (the seed's AIMS block, seed {}): {} images, {} check \
             points seen in ≥ 2 images; check-point RMS E / N / H (m)",
            survey.seed, survey.num_images, survey.num_check_points
        ));
        let c = &self.check_point_rms_m;
        let rows: [(&str, [f64; 3]); 4] = [
            ("DG, nominal calibration", c.dg_nominal),
            ("DG, recalibrated (step 1)", c.dg_recalibrated),
            ("ISO, ≤ 10 ties/image, 2 GCPs", c.iso),
            ("classical AT, all ties, 8 GCPs", c.classical_at),
        ];
        for (label, r) in rows {
            lines.push(format!(
                "   {label:<32} {:7.3} {:7.3} {:7.3}",
                r[0], r[1], r[2]
            ));
        }
        let t = c.seed_table9;
        lines.push(format!(
            "   {:<32} {:7.3} {:7.3} {:7.3}   (X, Y, Z; seed's airborne DG)",
            "seed Table 9", t[0], t[1], t[2]
        ));
        let [slo, shi] = survey.ties_per_image_min_max;
        lines.push(format!(
            "   (ISO: {slo}–{shi} tie points per image, σ0 {:.3})\n\n{:.1} s",
            self.iso_sigma0, self.seconds
        ));
        lines.iter().map(|l| format!("{l}\n")).collect()
    }
}

fn calibration_lines(rows: &[CalibrationRowDocument]) -> Vec<String> {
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
