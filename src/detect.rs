//! `orient detect --target DESIGN IMAGES... --out DIR [--overlay]`: the detections of every
//! image (`orient_calib::targets::detect_design`, images in parallel) written to DIR as
//! `<image stem>.csv` (`orient_io::detections_csv`: id, centre px — integers at pixel
//! centres —, σ, shape figures) and with `--overlay` `<image stem>.png`
//! (`orient_io::detection_overlay`). The folder is staged and moved in whole
//! (`orient_io::output_folder`): nothing is written unless every image was read.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use orient_calib::targets::{detect_design, DetectedImage, GreyImage, TargetDesign};
use orient_io::output_folder::OutputFolder;
use rayon::prelude::*;

/// The command line of `orient detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// The target design: `ring-coded`, `pm-sheet` (needs `--range`) or
    /// `chessboard:COLSxROWS[:SQUARE]` (as for `orient calibrate`).
    #[arg(long, value_name = "DESIGN")]
    pub target: TargetDesign,
    /// The range file of `pm-sheet` (the sheet's dots) or `ring-coded`.
    #[arg(long, value_name = "RANGE_FILE")]
    pub range: Option<PathBuf>,
    /// The images (8- or 16-bit PNG, TIFF, JPEG).
    #[arg(required = true, value_name = "IMAGES")]
    pub images: Vec<PathBuf>,
    /// The output folder (one CSV per image, named by the image's file stem).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also write a PNG per image with the detections drawn.
    #[arg(long)]
    pub overlay: bool,
    /// Replace the files of a non-empty output folder.
    #[arg(long)]
    pub overwrite: bool,
}

/// Runs `orient detect`.
pub fn run(args: &DetectArgs) -> Result<()> {
    let range = match (&args.target, &args.range) {
        (TargetDesign::PmSheet, None) => bail!("--target pm-sheet needs --range RANGE_FILE"),
        (_, Some(path)) => Some(orient_io::target_range_file::read_target_range(path)?),
        (_, None) => None,
    };
    let folder = OutputFolder::create(&args.out, args.overwrite)?;
    let results: Vec<(PathBuf, GreyImage, DetectedImage)> = args
        .images
        .par_iter()
        .map(|path| {
            let name = path.display().to_string();
            let image = GreyImage::open(path)?;
            let d = detect_design(&image, &name, &args.target, range.as_ref())
                .with_context(|| format!("detection in `{name}`"))?;
            Ok((path.clone(), image, d))
        })
        .collect::<Result<_>>()?;
    for (path, image, d) in &results {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "image".to_string());
        let csv = folder.path().join(format!("{stem}.csv"));
        let text = orient_io::detections_csv::detections_csv(d, &csv.display().to_string())?;
        orient_io::write_atomically(&csv, &text)?;
        if args.overlay {
            let png = folder.path().join(format!("{stem}.png"));
            orient_io::detection_overlay::write_overlay(&png, image, d)?;
        }
        tracing::info!("{}: {} points ({})", d.image, d.points.len(), d.status);
    }
    folder.commit()?;
    Ok(())
}
