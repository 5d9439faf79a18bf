//! `orient ins`: KF-GINS configuration + IMU + GNSS files → forward filter (→ RTS smoother) →
//! KF-GINS navigation result, SBET and SMRMSG, a summary and optionally the HTML report. The
//! files are `orient_io::ins_processing` and `orient_io::html_report`, the run
//! `orient_ins::processing`.

use std::path::Path;

use anyhow::{Context, Result};
use clap::ValueEnum;
use orient_ins::error_state::StateSelection;
use orient_ins::motion_alignment::MotionAlignment;
use orient_ins::processing::{process_with_progress, ProcessingOptions};
use orient_ins::Progress;
use orient_io::ins_processing::{
    align_input_in_motion, read_input, read_input_with_progress, write_solution_with_progress,
    InsPaths, InsSummary,
};

use orient_io::html_report::ins::ins_page;
use orient_io::html_report::write_page;
use orient_io::ins_diagnosis::diagnose_input;

use crate::progress::Reporter;

/// `--states`: the error-state blocks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum States {
    Aims,
    KfGins,
    Full,
}

impl From<States> for StateSelection {
    fn from(s: States) -> Self {
        match s {
            States::Aims => StateSelection::AIMS,
            States::KfGins => StateSelection::KF_GINS,
            States::Full => StateSelection::FULL,
        }
    }
}

/// `--output-interval`: a finite number of seconds ≥ 0.
pub fn output_interval(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v >= 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("must be ≥ 0 s, got {text}")),
    }
}

/// `--gate`: a probability in (0, 1).
pub fn gate_probability(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v > 0.0 && v < 1.0 => Ok(v),
        _ => Err(format!("must be a probability in (0, 1), got {text}")),
    }
}

/// Reads, processes and writes one run (and the HTML report to `html`, rendered before the
/// first file is written) and prints its summary (`json`: as one JSON object); `gate`: the χ²
/// gate probability instead of the configuration's.
pub fn run(
    paths: &InsPaths,
    options: &ProcessingOptions,
    week: u32,
    gate: Option<f64>,
    align_in_motion: bool,
    json: bool,
    html: Option<&Path>,
) -> Result<()> {
    let mut reporter = Reporter::new("ins");
    let mut progress = |p: Progress<'_>| reporter.task(p);
    let mut input = read_input_with_progress(paths, &mut progress)?;
    if let Some(p) = gate {
        input.integration.gate.probability = p;
    }
    if align_in_motion {
        align_input_in_motion(&mut input, &MotionAlignment::default())?;
    }
    let processed = process_with_progress(
        &input.integration,
        &input.initial,
        &input.imu,
        &input.measurements,
        options,
        &mut progress,
    )
    .with_context(|| format!("processing {}", input.imu_path.display()))?;
    let page = match html {
        Some(path) => {
            let title = format!("orient ins: {}", paths.config.display());
            Some((path, ins_page(&title, &input, &processed)?))
        }
        None => None,
    };
    let files = write_solution_with_progress(&input, &processed, week, &mut progress)?;
    drop(reporter);
    if let Some((path, page)) = page {
        write_page(path, &page)?;
        tracing::info!("wrote {}", path.display());
    }
    let summary = InsSummary {
        input: &input,
        processed: &processed,
        files: &files,
        selection: options.selection,
        zupt: options.zupt,
        nhc: options.nhc || input.integration.nhc.is_some(),
        output_interval_s: options.output_interval_s,
        gnss_outages: &options.gnss_outages,
    };
    let document = summary.json();
    if json {
        println!("{}", serde_json::to_string(&document)?);
    } else {
        print!("{}", document.text());
    }
    Ok(())
}

/// `--diagnose`: reads the run's files and prints the time offset and mounting yaw
/// (`json`: as one JSON object); no filter, nothing written.
pub fn diagnose(paths: &InsPaths, json: bool) -> Result<()> {
    let input = read_input(paths)?;
    let document = diagnose_input(&input);
    if json {
        println!("{}", serde_json::to_string(&document)?);
    } else {
        print!("{}", document.text());
    }
    Ok(())
}
