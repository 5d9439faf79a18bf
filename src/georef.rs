//! `orient georef`: direct georeferencing (seed eq. 7) of the image points of a project from
//! GPS/INS exterior orientations and a system calibration, without tie or control points, with
//! propagated σ.
//!
//! ## Inputs
//!
//! * The project (DBAT script): the camera, the images and every measured image point (tie,
//!   control and check points; the control and check coordinates are only used to report the
//!   errors).
//! * The orientations: `--sbet` + `--exposures` (+ `--smrmsg`) or `--eop` + `--angles`, read
//!   exactly as `orient adjust` reads them (`orient_io::ins_poses`), in the project's local ENU map
//!   frame (`--origin` or `<meta><map_origin>`).
//! * The system calibration: `--calibration FILE`, the `adjustment.json` of `orient adjust
//!   --out DIR` (or its `--save-json` file, the same document: `rot_body_from_cam`,
//!   `lever_arm_m`, `time_offset_s` with their σ and the adjusted camera `cameras[0]` with σ of
//!   c, xp, yp); without it the nominal mounting (`--mounting`, else the project's
//!   `<meta><mounting>`, else `nadir-x-forward`), a zero
//!   offset and time offset with σ 0, and the project's camera. The calibration file's
//!   `mounting` replaces `--mounting` (the boresight is relative to it).
//!
//! ## Method
//!
//! Each observation's ray: the corrected image point (`orient_ba::models::camera`), the pose
//! `pos_ins(t + dt) + R_mb(t + dt)·(s·R_bc·p_cam + o)` with `p(t + dt) = p + v·dt`,
//! `R_mb(t + dt) = R_mb·Exp(ω·dt)` (the model the adjustment estimated dt with;
//! `orient_calib::georef::GeorefPose::at_exposure`). A point seen in
//! ≥ 2 images is intersected (`orient_calib::intersect`); a point seen once — or every
//! observation with `--monoplot` — is monoplotted onto `--height H` (map z) or the DEM of
//! `--dem FILE` (ESRI ASCII grid read by `orient_io::dem` into an
//! `orient_calib::georef::HeightGrid`), one result per observation.
//!
//! ## σ
//!
//! The covariance of each ground point is the sum of independent parts, each propagated
//! through the georeferencing function (`orient_calib::georef::intersect_with_covariance`,
//! `monoplot_with_covariance`; analytic for the pose and surface σ of a monoplot, central
//! differences otherwise, see there): per image, the GPS/INS position
//! and attitude σ (the InsPose covariance's diagonal) and the boresight angle and offset σ;
//! the image σ of every ray and the σ of c, xp, yp of the calibration. Not included: the σ of the time offset, correlations between
//! images (a point's σ is right, differences between points are not), the correlations between
//! the calibration parameters (the adjustment's boresight, offset, time offset and IO are often
//! strongly correlated — xp with dt, yp with ω on a one-speed block — so the σ of the point is
//! then pessimistic), and the GNSS errors the smoother's σ does not know (a per-strip shift).
//! Monoplotting adds the surface's σ (`--surface-sigma`, default 0) through the ray.
//!
//! ## Output
//!
//! With `--out DIR` (written atomically when everything succeeded): `ground_points.csv`, a
//! table per point,
//! `id,kind,method,rays,image,x,y,z,sx,sy,sz,dx,dy,dz` (map m; `dx…` = estimate − reference for
//! control and check points, empty otherwise; `image` for a monoplotted observation), and a
//! summary of the errors against σ for the check and control points (text, or `--json`; both
//! also `georef.json` and `report.txt` in the folder).

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use orient_calib::georef::points::{
    error_summaries, georef_targets, georeference_points, GeorefOptions, PointSelection,
};
use orient_calib::georef::{GeorefCamera, HeightGrid, Surface};
use orient_calib::CalibError;
use orient_io::adjustment_json::{read_system_calibration, SystemCalibrationFile};
use orient_io::georef_table::{georef_csv, write_georef_outputs, GeorefDocument, GeorefInputs};

use crate::gnss_ins_args::InsSourceArgs;

/// The options of `orient georef` (see `orient georef --help`).
#[derive(Args, Debug)]
pub struct GeorefArgs {
    /// The project: DBAT script `.xml` (camera, images, image points, reference points).
    project: PathBuf,
    #[command(flatten)]
    ins: InsSourceArgs,
    /// System calibration: `adjustment.json` of `orient adjust --out DIR` (= `--save-json`)
    /// with GNSS/INS (boresight, offset, time offset with σ, adjusted camera); default: the
    /// nominal mounting, zero offset and time offset, the project's camera (keys:
    /// docs/conventions.md §Calibration).
    #[arg(long, value_name = "FILE")]
    calibration: Option<PathBuf>,
    /// Monoplot onto the plane z = H (map frame, m; docs/conventions.md §Frames).
    #[arg(
        long,
        value_name = "H",
        allow_hyphen_values = true,
        conflicts_with = "dem"
    )]
    height: Option<f64>,
    /// Monoplot onto this DEM (ESRI ASCII grid `.asc` in map x, y, z; docs/conventions.md
    /// §Frames).
    #[arg(long, value_name = "FILE")]
    dem: Option<PathBuf>,
    /// Monoplot every observation, also of points seen in several images.
    #[arg(long)]
    monoplot: bool,
    /// σ of the height / DEM surface (m), propagated through the monoplotted rays.
    #[arg(long, default_value_t = 0.0, value_name = "M")]
    surface_sigma: f64,
    /// Which points: `all`, `check`, `control` or `tie`.
    #[arg(long, default_value = "all")]
    points: PointsArg,
    /// Write the results into this folder (created): ground_points.csv (id, kind, method,
    /// rays, image, x, y, z, sx, sy, sz, dx, dy, dz; map m), georef.json, report.txt.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print one JSON object instead of the text summary.
    #[arg(long)]
    json: bool,
}

/// `--points`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum PointsArg {
    All,
    Check,
    Control,
    Tie,
}

/// The surface of monoplotting as given.
enum SurfaceInput {
    Height(f64),
    Dem(HeightGrid, PathBuf),
}

impl SurfaceInput {
    fn surface(&self) -> Surface<'_> {
        match self {
            SurfaceInput::Height(h) => Surface::Height(*h),
            SurfaceInput::Dem(g, _) => Surface::Dem(g),
        }
    }

    fn describe(&self) -> String {
        match self {
            SurfaceInput::Height(h) => format!("the plane z = {h} m"),
            SurfaceInput::Dem(g, p) => format!(
                "the DEM {} ({} × {} cells of {} m)",
                p.display(),
                g.ncols,
                g.nrows,
                g.cellsize
            ),
        }
    }
}

impl GeorefArgs {
    fn options(&self) -> GeorefOptions {
        GeorefOptions {
            points: match self.points {
                PointsArg::All => PointSelection::All,
                PointsArg::Check => PointSelection::Check,
                PointsArg::Control => PointSelection::Control,
                PointsArg::Tie => PointSelection::Tie,
            },
            monoplot: self.monoplot,
            surface_sigma: self.surface_sigma,
        }
    }

    fn surface(&self) -> Result<Option<SurfaceInput>> {
        if !(self.surface_sigma >= 0.0 && self.surface_sigma.is_finite()) {
            bail!("--surface-sigma must be ≥ 0 m, got {}", self.surface_sigma);
        }
        let surface = match (self.height, &self.dem) {
            (Some(h), None) if h.is_finite() => Some(SurfaceInput::Height(h)),
            (Some(h), None) => bail!("--height must be a finite number, got {h}"),
            (None, Some(p)) => Some(SurfaceInput::Dem(
                orient_io::dem::read_esri_grid(p)?,
                p.clone(),
            )),
            (None, None) => None,
            (Some(_), Some(_)) => bail!("give --height or --dem, not both"),
        };
        if self.monoplot && surface.is_none() {
            bail!("--monoplot needs the surface: --height H or --dem FILE");
        }
        Ok(surface)
    }
}

pub fn run(req: &GeorefArgs) -> Result<()> {
    let project = &req.project;
    let Some(source) = req.ins.source()? else {
        bail!("orient georef needs the orientations: --sbet FILE --exposures FILE, or --eop FILE --angles NAME");
    };
    let surface = req.surface()?;
    let script = orient_io::dbat::read_dbat_script(project)?;
    script.validate()?;
    let dbat = script.to_network()?;
    let net = &dbat.network;
    let (mounting, _) =
        orient_io::ins_poses::resolve_mounting(req.ins.mounting, &script.meta.entries, project)?;
    let cal = match &req.calibration {
        Some(path) => read_system_calibration(path, mounting)?,
        None => SystemCalibrationFile::nominal(mounting),
    };
    let (camera, sigma_c_xp_yp) = cal.camera(&net.cameras[0]);
    let names: Vec<String> = net.images.iter().map(|im| im.name.clone()).collect();
    let ins = InsSourceArgs {
        mounting: Some(cal.mounting),
        ..req.ins.clone()
    };
    let poses = ins.read_poses(&source, &names, &script.meta.entries, project)?;
    let georef = cal.exposure_poses(&poses.samples);
    let options = req.options();
    let targets = georef_targets(
        net,
        &dbat.check_point_list(),
        &dbat.check_observations,
        options.points,
    );
    let georef_camera = GeorefCamera {
        camera: &camera,
        sigma_c_xp_yp,
    };
    let plane = surface.as_ref().map(SurfaceInput::surface);
    let points = georeference_points(&targets, &georef_camera, &georef, plane.as_ref(), &options)
        .map_err(|e| point_error(e, surface.as_ref(), project))?;
    if points.rows.is_empty() {
        bail!(
            "{}: no point to georeference ({} points selected by --points {}, {} seen in one image only: give --height or --dem)",
            project.display(), points.num_targets, options.points.name(), points.skipped_single_ray
        );
    }
    let summaries = error_summaries(&points.rows);
    let surface_text = surface
        .as_ref()
        .map_or_else(|| "none".to_string(), SurfaceInput::describe);
    let project_name = project.display().to_string();
    let inputs = GeorefInputs {
        project: &project_name,
        orientations: &poses.description,
        calibration: &cal.description,
        surface: &surface_text,
    };
    let document = GeorefDocument::new(&inputs, &points, &summaries, &names);
    let json = serde_json::to_string(&document)?;
    let mut report = document.text();
    if let Some(out) = &req.out {
        let _ = writeln!(report, "results written to {}", out.display());
    }
    if let Some(dir) = &req.out {
        let table = georef_csv(&points.rows, &names);
        write_georef_outputs(dir, &table, &json, &report)?;
    }
    if req.json {
        println!("{json}");
    } else {
        print!("{report}");
    }
    Ok(())
}

/// A point that could not be georeferenced, named with the project (and the DEM's file).
fn point_error(
    e: CalibError,
    surface: Option<&SurfaceInput>,
    project: &std::path::Path,
) -> anyhow::Error {
    let CalibError::GeorefPoint { kind, id, source } = &e else {
        return anyhow::anyhow!("{}: {e}", project.display());
    };
    let why = match (surface, source.as_ref()) {
        (Some(SurfaceInput::Dem(_, path)), CalibError::OutsideDem { x, y }) => format!(
            "the ray meets the surface outside the DEM {} (no height at x {x:.3}, y {y:.3})",
            path.display()
        ),
        _ => source.to_string(),
    };
    anyhow::anyhow!("{}: {kind} point {id}: {why}", project.display())
}
