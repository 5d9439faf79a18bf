//! `orient adjust PROJECT`: read (a DBAT script or a PhotoModeler export, `orient_io`) → one
//! library call (`orient_calib::project::adjust_project`: initial values, adjustment, check
//! points, with GNSS/INS input the integrated sensor orientation) → the result document
//! (`orient_io::adjustment_document`: the JSON, and the text report rendered from it), written
//! only when everything succeeded.
//! With `--control-crs` the control and check points come in geodetic, ECEF or UTM
//! coordinates (`orient_io::user_crs`) and the adjusted ones go back to them.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use orient_ba::RobustLoss;
use orient_calib::project::{
    adjust_project_with_progress, CheckPointMode, Datum, InitialValues, Project, ProjectOptions,
};
use orient_calib::snooping::{SnoopOptions, SnoopTest};
use orient_calib::variance_components::VceOptions;
use orient_ins::crs::Crs;
use orient_io::adjustment_document::AdjustmentDocument;
use orient_io::ins_poses::resolve_mounting;
use orient_io::output_dir::AdjustmentOutputs;
use orient_io::user_crs::{self, UserCrs};

use crate::gnss_ins_args::{CalibrationArgs, InsSourceArgs};
use crate::output_args::OutputArgs;
use crate::progress::Reporter;

/// The options of `orient adjust` (see `orient adjust --help`).
#[derive(Args, Debug)]
pub struct AdjustArgs {
    /// The project file: DBAT script `.xml`, or PhotoModeler export `.txt` (pixel origin,
    /// IO, ω φ κ: docs/conventions.md §Pixels, §Camera, §Angles).
    project: PathBuf,
    /// Control points for a PhotoModeler export (`id, x, y, z [, σ]`; they define the map
    /// frame, docs/conventions.md §Frames).
    #[arg(long, value_name = "FILE")]
    control: Option<PathBuf>,
    /// Adjust check points as tie points and compare their estimates (DBAT's treatment);
    /// by default they stay out of the adjustment and are intersected afterwards.
    #[arg(long)]
    check_points_in_adjustment: bool,
    /// `control`: the control points define the datum; `free`: free network by inner
    /// constraints on all object points (control coordinates as approximations only).
    #[arg(long, default_value = "control")]
    datum: DatumArg,
    /// Data snooping (Baarda): reject the observation with the largest normalised residual
    /// |w| while it fails the w-test, one per round, and adjust again; the rejected ones are
    /// listed with w, redundancy number and MDB (docs/reliability.md).
    #[arg(long)]
    snoop: bool,
    /// The test of --snoop: `tau` (Pope: the a-posteriori σ0, for σ right up to a common
    /// factor) or `w` (Baarda: the observations' σ as given).
    #[arg(long, value_enum, default_value_t = SnoopTestArg::Tau, requires = "snoop")]
    snoop_test: SnoopTestArg,
    /// Significance of the test of --snoop (two-sided; 0.001: critical |w| 3.29).
    #[arg(long, value_name = "A", default_value_t = SnoopOptions::default().alpha,
          value_parser = probability, requires = "snoop")]
    alpha: f64,
    /// Most observations --snoop may reject (default: 10 % of the testable ones).
    #[arg(long, value_name = "N", requires = "snoop")]
    max_rejections: Option<usize>,
    /// Robust loss of the image observations: `huber:S` or `cauchy:S`, S in σ units of the
    /// normalised residual |v/σ| (e.g. `huber:2`); the final weights are reported
    /// (docs/reliability.md).
    #[arg(long, value_name = "LOSS:SCALE", value_parser = robust_loss)]
    robust: Option<RobustLoss>,
    /// Variance-component estimation (Förstner): scale the σ of the image points, weighted
    /// control, distances and GPS/INS poses until each group's a-posteriori variance factor is
    /// 1 (before --snoop); the estimated σ factors are reported (docs/reliability.md).
    #[arg(long)]
    vce: bool,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    json: bool,
    /// Also write the text report to this file.
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Also write the JSON object to this file (e.g. for `orient georef --calibration`).
    #[arg(long, value_name = "FILE")]
    save_json: Option<PathBuf>,
    /// Coordinate system of the project's control and check points: `enu` (the map frame:
    /// local ENU at --origin / <meta><map_origin>), `geodetic` (lat°, lon°, ellipsoidal h m;
    /// σ north, east, up in m), `ecef` (WGS84 X, Y, Z m) or `utm:ZONE[N|S]` (easting,
    /// northing, ellipsoidal h m). Converted into the map frame; the adjusted points are
    /// written back in it (docs/conventions.md §Frames).
    #[arg(long, value_name = "CRS", default_value = "enu", value_parser = control_crs)]
    control_crs: Crs,
    /// GNSS/INS input: integrated sensor orientation with the boresight calibration.
    #[command(flatten)]
    ins: InsSourceArgs,
    #[command(flatten)]
    calibration: CalibrationArgs,
    #[command(flatten)]
    output: OutputArgs,
}

/// `--snoop-test`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum SnoopTestArg {
    Tau,
    W,
}

/// `--datum`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum DatumArg {
    Control,
    Free,
}

impl AdjustArgs {
    /// The workflow's options: the library's defaults with the datum, check-point mode and
    /// thread count asked for.
    fn options(&self) -> ProjectOptions {
        let mut options = ProjectOptions {
            datum: match self.datum {
                DatumArg::Control => Datum::Control,
                DatumArg::Free => Datum::Free,
            },
            check_points: if self.check_points_in_adjustment {
                CheckPointMode::InAdjustment
            } else {
                CheckPointMode::Intersected
            },
            snoop: self.snoop.then_some(SnoopOptions {
                test: match self.snoop_test {
                    SnoopTestArg::Tau => SnoopTest::Tau,
                    SnoopTestArg::W => SnoopTest::W,
                },
                alpha: self.alpha,
                max_rejections: self.max_rejections,
                ..SnoopOptions::default()
            }),
            vce: self.vce.then(VceOptions::default),
            ..ProjectOptions::default()
        };
        options.solver.num_threads = self.threads;
        options
    }
}

/// A project as read, with its title, GNSS/INS input and user CRS.
struct Loaded {
    title: String,
    project: Project,
    initial: InitialValues,
    crs: Option<UserCrs>,
    /// The camera's image size (px), when the project gives it.
    image_size_px: Option<[u32; 2]>,
}

pub fn run(req: &AdjustArgs, start: Instant) -> Result<()> {
    let path = &req.project;
    let mut loaded = load(req)?;
    if let Some(loss) = req.robust {
        loaded.project.network.image_loss = loss;
    }
    let mut reporter = Reporter::new("adjust");
    let adjusted =
        adjust_project_with_progress(&loaded.project, loaded.initial, &req.options(), &mut |it| {
            reporter.iteration(it)
        })
        .with_context(|| path.display().to_string())?;
    drop(reporter);
    let seconds = start.elapsed().as_secs_f64();
    let result = &adjusted.result;
    let points_in_crs = loaded.crs.as_ref().map(|u| u.document(&adjusted.points));
    let document = AdjustmentDocument::new(&loaded.title, &adjusted, points_in_crs, seconds);
    let text = document.text();
    let value = serde_json::to_value(&document)?;
    let unusable = crate::outcome::unusable(&result.summary.termination, req.output.write_anyway);
    if unusable.is_none() || req.output.write_anyway {
        let outputs = AdjustmentOutputs {
            network: &adjusted.network,
            result,
            labelled: &adjusted.points,
            system: adjusted.system.as_ref(),
            crs: loaded.crs.as_ref(),
            image_size_px: loaded.image_size_px,
            formats: req.output.formats(),
            document: &document,
            json: &value,
            report: &text,
        };
        write_results(req, &loaded.title, &outputs)?;
    }
    crate::outcome::print_and_finish(req.json, &value, &text, unusable)
}

/// Writes `--report`, `--save-json`, `--out` and `--html`: only after everything succeeded
/// (or with `--write-anyway`).
fn write_results(req: &AdjustArgs, title: &str, outputs: &AdjustmentOutputs<'_>) -> Result<()> {
    if let Some(p) = &req.report {
        orient_io::write_atomically(p, outputs.report.as_bytes())?;
    }
    if let Some(p) = &req.save_json {
        orient_io::write_atomically(p, format!("{}\n", outputs.json).as_bytes())?;
    }
    req.output.write(title, outputs)
}

/// Reads the project: a DBAT script (`.xml`, with GNSS/INS input and user CRS) or a
/// PhotoModeler export with `--control`.
fn load(req: &AdjustArgs) -> Result<Loaded> {
    let path = &req.project;
    let source = req.ins.source()?;
    let sensor = req.calibration.options(source.as_ref())?;
    let is_xml = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"));
    let crs = (req.control_crs != Crs::Enu).then_some(req.control_crs);
    if !is_xml {
        if crs.is_some() {
            bail!("{}: --control-crs needs a DBAT script project (`.xml`); a PhotoModeler export's --control is in the project's frame", path.display());
        }
        if source.is_some() {
            bail!(
                "{}: GNSS/INS input (--sbet, --eop) needs a DBAT script project (`.xml`)",
                path.display()
            );
        }
        let Some(control) = &req.control else {
            bail!(
                "{}: not a DBAT script (`.xml`); a PhotoModeler export needs --control FILE",
                path.display()
            );
        };
        let options = orient_io::pm_network::PmNetworkOptions::default();
        let pm = orient_io::pm_network::read_pm_network(path, control, &options)?;
        let project = Project {
            network: pm.network,
            ..Project::default()
        };
        return Ok(Loaded {
            title: path.display().to_string(),
            project,
            initial: InitialValues::AsGiven,
            crs: None,
            image_size_px: None,
        });
    }
    if source.is_some() && req.datum == DatumArg::Free {
        bail!("--datum free cannot be combined with GNSS/INS input");
    }
    let mut script = orient_io::dbat::read_dbat_script(path)?;
    script.validate()?;
    let user_crs = match crs {
        Some(crs) => {
            let origin = match req.ins.origin {
                Some(o) => Some((o, "--origin".to_string())),
                None => orient_io::ins_poses::map_origin_of_meta(&script.meta.entries, path)?
                    .map(|o| (o, "the project's <meta><map_origin>".to_string())),
            };
            Some(user_crs::convert(&mut script, crs, origin, path)?)
        }
        None => None,
    };
    let title = script
        .meta
        .name
        .clone()
        .unwrap_or_else(|| path.display().to_string());
    let dbat = script.to_network()?;
    let image_size_px = Some(dbat.image_size_px);
    let project = Project {
        check_points: dbat.check_point_list(),
        check_observations: dbat.check_observations.clone(),
        network: dbat.network,
    };
    let initial = match (source, sensor) {
        (Some(source), Some(mut options)) => {
            (options.mounting, options.mounting_source) =
                resolve_mounting(req.ins.mounting, &script.meta.entries, path)?;
            let names: Vec<String> = project
                .network
                .images
                .iter()
                .map(|im| im.name.clone())
                .collect();
            let poses = req
                .ins
                .read_poses(&source, &names, &script.meta.entries, path)?;
            InitialValues::GnssIns { poses, options }
        }
        _ => InitialValues::Bootstrap,
    };
    Ok(Loaded {
        title,
        project,
        initial,
        crs: user_crs,
        image_size_px,
    })
}

/// `--control-crs`: `enu`, `geodetic`, `ecef` or `utm:ZONE[N|S]`.
fn control_crs(text: &str) -> Result<Crs, String> {
    text.parse::<Crs>().map_err(|e| e.to_string())
}

/// `--alpha`: a probability in (0, 0.5).
fn probability(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(p) if p > 0.0 && p < 0.5 => Ok(p),
        Ok(p) => Err(format!("must be in (0, 0.5), got {p}")),
        Err(e) => Err(e.to_string()),
    }
}

/// `--robust`: `huber:S` or `cauchy:S` with S > 0.
fn robust_loss(text: &str) -> Result<RobustLoss, String> {
    let (name, scale) = text
        .split_once(':')
        .ok_or_else(|| format!("expected LOSS:SCALE (e.g. huber:2), got `{text}`"))?;
    let scale: f64 = scale.parse().map_err(|e| format!("scale `{scale}`: {e}"))?;
    let loss = match name.to_ascii_lowercase().as_str() {
        "huber" => RobustLoss::Huber(scale),
        "cauchy" => RobustLoss::Cauchy(scale),
        other => return Err(format!("unknown loss `{other}`: huber or cauchy")),
    };
    if !loss.is_valid() || scale <= 0.0 {
        return Err(format!(
            "the scale must be a finite number > 0, got {scale}"
        ));
    }
    Ok(loss)
}
