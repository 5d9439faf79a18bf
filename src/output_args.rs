//! `--out DIR`, `--calibration-format` and `--html FILE`, shared by `orient adjust` and
//! `orient calibrate`: the folder of result files (`orient_io::output_dir`) and the HTML report
//! (`orient_io::html_report`).

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::{Args, ValueEnum};
use orient_io::html_report::adjustment::network_page;
use orient_io::html_report::write_page;
use orient_io::output_dir::{write_outputs, AdjustmentOutputs, CalibrationFormat, FormatChoice};

/// The output-folder options.
#[derive(Args, Debug, Clone)]
pub struct OutputArgs {
    /// Write every result into this folder (created): adjustment.json (the --json document;
    /// with GNSS/INS the system calibration `orient georef --calibration` reads), report.txt,
    /// orientations.csv (centre, ω φ κ with R_map_from_cam = R_x(ω) R_y(φ) R_z(κ), σ, IMU
    /// roll/pitch/heading), points.csv and points.ply (σ), residuals.csv, and the camera in
    /// the formats of --calibration-format. See docs/outputs.md.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Calibration files written into --out (comma-separated): `opencv` (camera_opencv.yaml),
    /// `colmap` (cameras.txt), `metashape` (camera_metashape.xml) — refits of our model on a
    /// dense grid, residual printed; they need the image size — and `dbat` (camera_dbat.xml,
    /// our model). Default: each of the four the camera can be written in (the others are
    /// named on stderr); a format named here that cannot be written is an error.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub calibration_format: Option<Vec<FormatArg>>,
    /// Write a self-contained HTML report (inline SVG figures: residuals over the frame,
    /// distortion with σ band, IO correlations, coverage, plan view with σ ellipses, residuals
    /// per image and group, GPS/INS residuals per strip). Written after --out, so it may go
    /// into that folder. See docs/outputs.md.
    #[arg(long, value_name = "FILE")]
    pub html: Option<PathBuf>,
    /// Write the result files (--out, --html, --report, --save-json, --opencv-yaml) even when
    /// the adjustment ends in NO_CONVERGENCE or FAILURE; the exit code is still 3 or 4
    /// (docs/exit-codes.md).
    #[arg(long)]
    pub write_anyway: bool,
}

/// `--calibration-format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    Opencv,
    Colmap,
    Metashape,
    Dbat,
}

impl OutputArgs {
    /// The formats asked for (all four by default) and whether the user named them.
    pub fn formats(&self) -> FormatChoice {
        let Some(named) = &self.calibration_format else {
            return FormatChoice::default();
        };
        let formats = named
            .iter()
            .map(|f| match f {
                FormatArg::Opencv => CalibrationFormat::OpenCv,
                FormatArg::Colmap => CalibrationFormat::Colmap,
                FormatArg::Metashape => CalibrationFormat::Metashape,
                FormatArg::Dbat => CalibrationFormat::Dbat,
            })
            .collect();
        FormatChoice {
            formats,
            given: true,
        }
    }

    /// Writes the folder when `--out` was given, one message per file (stderr, `tracing`), then the HTML
    /// report (titled `title`) when `--html` was given; the page is rendered before anything
    /// is written.
    pub fn write(&self, title: &str, outputs: &AdjustmentOutputs<'_>) -> Result<()> {
        let page = match &self.html {
            Some(path) => Some((path, network_page(title, outputs)?)),
            None => None,
        };
        if let Some(dir) = &self.out {
            self.write_folder(dir, outputs)?;
        }
        if let Some((path, page)) = page {
            write_page(path, &page)?;
            tracing::info!("wrote {}", path.display());
        }
        Ok(())
    }

    fn write_folder(&self, dir: &Path, outputs: &AdjustmentOutputs<'_>) -> Result<()> {
        let report = write_outputs(dir, outputs)?;
        for f in &report.written {
            match f.note.as_str() {
                "" => tracing::info!("wrote {}", f.path.display()),
                note => tracing::info!("wrote {} ({note})", f.path.display()),
            }
        }
        for why in &report.skipped {
            tracing::info!("skipped {why}");
        }
        Ok(())
    }
}
