//! `orient ins`: KF-GINS configuration + IMU + GNSS files → forward filter (→ RTS smoother) →
//! KF-GINS navigation result, SBET and SMRMSG, a summary and optionally the HTML report. The
//! files are `orient_io::ins_processing` and `orient_io::html_report`, the run
//! `orient_ins::processing`.

use std::path::Path;

use anyhow::{Context, Result};
use clap::ValueEnum;
use orient_ins::error_state::StateSelection;
use orient_ins::processing::{process, ProcessingOptions};
use orient_io::html_report::ins::ins_page;
use orient_io::html_report::write_page;
use orient_io::ins_processing::{read_input, write_solution, InsPaths, InsSummary};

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

/// Reads, processes and writes one run (and the HTML report to `html`, rendered before the
/// first file is written) and prints its summary (`json`: as one JSON object).
pub fn run(
    paths: &InsPaths,
    options: &ProcessingOptions,
    week: u32,
    json: bool,
    html: Option<&Path>,
) -> Result<()> {
    let input = read_input(paths)?;
    let processed = process(
        &input.integration,
        &input.initial,
        &input.imu,
        &input.measurements,
        options,
    )
    .with_context(|| format!("processing {}", input.imu_path.display()))?;
    let page = match html {
        Some(path) => {
            let title = format!("orient ins: {}", paths.config.display());
            Some((path, ins_page(&title, &input, &processed)?))
        }
        None => None,
    };
    let files = write_solution(&input, &processed, week)?;
    if let Some((path, page)) = page {
        write_page(path, &page)?;
        eprintln!("wrote {}", path.display());
    }
    let summary = InsSummary {
        input: &input,
        processed: &processed,
        files: &files,
        selection: options.selection,
        zupt: options.zupt,
        output_interval_s: options.output_interval_s,
    };
    if json {
        println!("{}", serde_json::to_value(summary.json())?);
    } else {
        print!("{}", summary.text());
    }
    Ok(())
}
