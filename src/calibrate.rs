//! `orient calibrate [--target DESIGN] [--range RANGE] IMAGES...`: camera calibration from
//! images of a target range — read the range file (`orient_io::target_range_file`), read every
//! image and detect its targets (`orient_calib::targets`, images in parallel, one progress line
//! per image on stderr), identify, orient, self-calibrate and correct the eccentricity
//! (`orient_calib::image_calibration`); or, with `--target chessboard:COLSxROWS:SQUARE` /
//! `--target pm-sheet`, find the board / the sheet in every image and calibrate on its
//! identified corners / dots (images without it are named and left out), then print the
//! report (or JSON) and optionally write
//! the report and an OpenCV YAML calibration (a refit on a dense grid,
//! `orient_calib::model_conversion`, whose RMS and maximum residual are printed).
//!
//! Nothing is written unless every step succeeded.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use orient_ba::models::camera::io;
use orient_calib::calibration_output::{frame_camera, opencv_export};
use orient_calib::image_calibration::{
    calibrate_chessboards, calibrate_from_detections, calibrate_sheets, Datum,
    ImageCalibrationOptions, TargetRangeSpec,
};
use orient_calib::model_conversion::{OpenCvCamera, Refit};
use orient_calib::targets::{
    detect_chessboard, detect_pm_sheet, detect_targets, Chessboard, ChessboardDetection,
    ChessboardOptions, DetectOptions, Detections, GreyImage, RejectReason, SheetDetection,
    SheetOptions, TargetDesign,
};
use orient_io::calibration_json::CalibrationJson;
use orient_io::output_dir::AdjustmentOutputs;
use rayon::prelude::*;

use crate::output_args::OutputArgs;

/// `--datum`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DatumArg {
    Control,
    Free,
}

/// The command line of `orient calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The target design: `ring-coded` (needs `--range`), `pm-sheet` (the PhotoModeler-style
    /// sheet of black dots with four arc-marked dots 1001–1004; `--range` gives every dot's
    /// sheet coordinates, the marks with a σ as control) or `chessboard:COLSxROWS[:SQUARE]`
    /// (inner corners per row × per column as OpenCV counts them, the square's side in the
    /// units wanted for the poses; 1 when not given).
    #[arg(long, value_name = "DESIGN", default_value = "ring-coded")]
    pub target: TargetDesign,
    /// The target range of `ring-coded`: `id x y z [σ [nx ny nz]]` per line, metres (coded
    /// targets have the ids of their codes; targets with a σ are weighted control), `radius R`
    /// for the dots.
    #[arg(long, value_name = "RANGE_FILE")]
    pub range: Option<PathBuf>,
    /// The images (8- or 16-bit PNG, TIFF, JPEG), all of one camera (pixel centres at integer
    /// coordinates: docs/conventions.md §Pixels).
    #[arg(required = true, value_name = "IMAGES")]
    pub images: Vec<PathBuf>,
    /// Pixel pitch (mm). Without it every length labelled mm is in pixels (sensor frame from
    /// the outer top-left corner, `x_mm = (x_px + 0.5)·pitch`: docs/conventions.md §Pixels).
    #[arg(long, value_name = "P")]
    pub pixel_mm: Option<f64>,
    /// Initial principal distance (mm); without it, searched by resection
    /// (docs/conventions.md §Camera).
    #[arg(long, value_name = "F")]
    pub focal_mm: Option<f64>,
    /// A-priori σ of a measured target centre, per axis (px); default 0.02 for ring-coded
    /// targets, 0.1 for chessboard corners and sheet dots.
    #[arg(long, value_name = "PX")]
    pub sigma_px: Option<f64>,
    /// Also estimate the affinity B1, B2 (docs/conventions.md §Camera).
    #[arg(long)]
    pub affinity: bool,
    /// `control`: the range's targets with a σ are weighted control; `free`: inner constraints.
    #[arg(long, value_enum, default_value_t = DatumArg::Control)]
    pub datum: DatumArg,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// Also write the text report to this file.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Write the calibration as OpenCV YAML (refit to k1 k2 p1 p2 k3; RMS and max printed;
    /// OpenCV's pixel origin: docs/conventions.md §Pixels).
    #[arg(long, value_name = "FILE")]
    pub opencv_yaml: Option<PathBuf>,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Sigma of a chessboard corner or a sheet's dot (px) when `--sigma-px` is not given.
const CORNER_OR_DOT_SIGMA_PX: f64 = 0.1;

/// Reads one image and finds the chessboard in it; errors name the file.
pub fn detect_board_file(path: &Path, board: &Chessboard) -> Result<ChessboardDetection> {
    let name = path.display().to_string();
    let image = GreyImage::open(path)?;
    Ok(detect_chessboard(
        &image,
        &name,
        board,
        &ChessboardOptions::default(),
    )?)
}

/// Reads one image and finds the PhotoModeler-style sheet of `range` in it; errors name the
/// file.
pub fn detect_sheet_file(path: &Path, range: &TargetRangeSpec) -> Result<SheetDetection> {
    let name = path.display().to_string();
    let image = GreyImage::open(path)?;
    let d = detect_pm_sheet(&image, &name, range, &SheetOptions::default())?;
    tracing::info!(
        "{name}: {} dots, {} identified ({})",
        d.dots,
        d.points.len(),
        d.status
    );
    Ok(d)
}

/// Reads one image and detects its targets; errors name the file.
pub fn detect_file(path: &Path, options: &DetectOptions) -> Result<Detections> {
    let name = path.display().to_string();
    let image = GreyImage::open(path)?;
    Ok(detect_targets(&image, &name, options)?)
}

/// Detects the targets of all images (in parallel, results in input order), printing one line
/// per image on stderr unless `quiet`.
pub fn detect_all(paths: &[PathBuf], quiet: bool) -> Result<Vec<Detections>> {
    let options = DetectOptions::default();
    let n = paths.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Result<Detections>> = paths
        .par_iter()
        .map(|path| {
            let t = Instant::now();
            let r = detect_file(path, &options);
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if !quiet {
                match &r {
                    Ok(d) => tracing::info!(
                        "[{k}/{n}] {}: {} targets ({} coded), {} blobs rejected, {:.2} s",
                        path.display(),
                        d.targets.len(),
                        d.coded().count(),
                        d.rejected
                            .iter()
                            .filter(|r| r.reason != RejectReason::CodeSegment)
                            .count(),
                        t.elapsed().as_secs_f64()
                    ),
                    Err(_) => tracing::info!("[{k}/{n}] {}: failed", path.display()),
                }
            }
            r
        })
        .collect();
    results.into_iter().collect()
}

/// The calibration options of the command line (defaults: `ImageCalibrationOptions::default`).
fn options(args: &CalibrateArgs) -> ImageCalibrationOptions {
    let mut options = ImageCalibrationOptions {
        pixel_mm: args.pixel_mm.unwrap_or(1.0),
        focal_mm: args.focal_mm,
        sigma_px: args.sigma_px.unwrap_or(match args.target {
            TargetDesign::RingCoded => ImageCalibrationOptions::default().sigma_px,
            TargetDesign::Chessboard(_) | TargetDesign::PmSheet => CORNER_OR_DOT_SIGMA_PX,
        }),
        datum: match args.datum {
            DatumArg::Control => Datum::Control,
            DatumArg::Free => Datum::Inner,
        },
        ..ImageCalibrationOptions::default()
    };
    options.solver.num_threads = args.threads;
    if args.affinity {
        options.estimate[io::B1] = true;
        options.estimate[io::B2] = true;
    }
    options
}

/// Runs `orient calibrate`: detect, calibrate, then report; files only after every step
/// succeeded.
pub fn run_args(args: &CalibrateArgs, start: Instant) -> Result<()> {
    if args.images.is_empty() {
        bail!("no images given");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .context("worker threads")?;
    let mut log = |line: &str| tracing::info!("{line}");
    let (calibration, range_name) = match (&args.target, &args.range) {
        (TargetDesign::RingCoded, None) => bail!("--target ring-coded needs --range RANGE_FILE"),
        (TargetDesign::RingCoded, Some(path)) => {
            let range = orient_io::target_range_file::read_target_range(path)?;
            let detections = pool.install(|| detect_all(&args.images, false))?;
            let calibration = pool
                .install(|| {
                    calibrate_from_detections(&range, &detections, &options(args), &mut log)
                })
                .with_context(|| format!("calibration on `{}`", path.display()))?;
            (calibration, path.display().to_string())
        }
        (TargetDesign::PmSheet, None) => {
            bail!("--target pm-sheet needs --range RANGE_FILE (the sheet's dots)")
        }
        (TargetDesign::PmSheet, Some(path)) => {
            let range = orient_io::target_range_file::read_target_range(path)?;
            let detections: Vec<SheetDetection> = pool.install(|| {
                args.images
                    .par_iter()
                    .map(|p| detect_sheet_file(p, &range))
                    .collect::<Result<_>>()
            })?;
            let calibration = pool
                .install(|| calibrate_sheets(&range, &detections, &options(args), &mut log))
                .with_context(|| format!("calibration on `{}`", path.display()))?;
            (calibration, path.display().to_string())
        }
        (TargetDesign::Chessboard(board), range) => {
            if range.is_some() {
                bail!(
                    "--range is for ring-coded targets; a chessboard's corners come from --target"
                );
            }
            let detections: Vec<ChessboardDetection> = pool.install(|| {
                args.images
                    .par_iter()
                    .map(|path| detect_board_file(path, board))
                    .collect::<Result<_>>()
            })?;
            let name = format!("chessboard {}x{}", board.cols, board.rows);
            let calibration = pool
                .install(|| calibrate_chessboards(board, &detections, &options(args), &mut log))
                .with_context(|| format!("calibration on the {name}"))?;
            (calibration, name)
        }
    };
    let export = match args.opencv_yaml {
        Some(_) => Some(opencv_export(&calibration).context("conversion to the OpenCV model")?),
        None => None,
    };
    if let Some(note) = export.as_ref().and_then(|e| e.note.as_ref()) {
        tracing::info!("{note}");
    }
    let refit = export.as_ref().map(|e| &e.refit);
    let seconds = start.elapsed().as_secs_f64();
    let document = CalibrationJson::new(
        &calibration,
        &range_name,
        args.pixel_mm.is_some(),
        refit,
        seconds,
    );
    let text = document.text();
    let value = serde_json::to_value(&document)?;
    let unusable = crate::outcome::unusable(
        &calibration.result.summary.termination,
        args.output.write_anyway,
    );
    if unusable.is_none() || args.output.write_anyway {
        let outputs = AdjustmentOutputs {
            network: &calibration.network,
            result: &calibration.result,
            labelled: &[],
            system: None,
            crs: None,
            image_size_px: Some(frame_camera(&calibration)?.image_size_px),
            formats: args.output.formats(),
            document: &document.adjustment,
            json: &value,
            report: &text,
        };
        write_results(args, &range_name, &outputs, refit)?;
    }
    crate::outcome::print_and_finish(args.json, &value, &text, unusable)
}

/// Writes `--out`, `--html`, `--report` and `--opencv-yaml`: only after every step succeeded
/// (or with `--write-anyway`). The folder first: it renders every file before writing one, so a
/// format that cannot be written leaves nothing behind.
fn write_results(
    args: &CalibrateArgs,
    range_name: &str,
    outputs: &AdjustmentOutputs<'_>,
    refit: Option<&Refit<OpenCvCamera>>,
) -> Result<()> {
    args.output
        .write(&format!("orient calibrate: {range_name}"), outputs)?;
    if let Some(path) = &args.report {
        orient_io::write_atomically(path, outputs.report.as_bytes())?;
    }
    if let (Some(path), Some(r)) = (&args.opencv_yaml, refit) {
        orient_io::interchange::opencv_yaml::write_opencv_yaml(path, &r.camera)?;
        tracing::info!(
            "wrote {} (refit RMS {:.2e} px, max {:.2e} px)",
            path.display(),
            r.residual.rms_px,
            r.residual.max_px
        );
    }
    Ok(())
}
