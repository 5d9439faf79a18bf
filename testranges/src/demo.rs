//! The main job of `orient demo` on simulated data, end to end (the CLI prints what
//! [`run_demo`] returns):
//!
//! 1. **Boresight calibration flight** ([`AimsSpec::calibration_flight`]: 300 / 600 m, 55 / 85
//!    m/s, opposite directions, two cross strips; LN-100-class IMU + 1 Hz GNSS through the
//!    GNSS/INS filter and RTS smoother): integrated sensor orientation with ≤ 10 tie points
//!    per image and 2 GCPs; boresight rotation, offset, time offset and c, xp, yp estimated.
//!    Truth beside estimate with σ ([`CalibrationRow`]), and the separability warnings.
//! 2. **Survey block** ([`AimsSpec::default`], the seed's AIMS block, another seed): check points
//!    by direct georeferencing (eq. 7) with the nominal calibration (mounting without
//!    misalignment, zero offset and time offset, nominal IO) and with the recalibrated one,
//!    beside the seed's Table 9 ([`SEED_TABLE9_RMS`]); then ISO of the survey block itself
//!    (≤ 10 tie points per image, 2 GCPs) and the classical AT of the same block with all tie
//!    points and 8 GCPs.

use orient_ba::models::camera::io;
use orient_ba::models::network::Camera;
use orient_ba::models::sensor_orientation::BoresightEstimate;
use orient_ba::{BaError, Options, TerminationReason};
use orient_calib::{CalibError, CheckPointSummary};
use orient_ins::progress::{ignore_progress, ProgressFn, StepCounter};
use orient_ins::ARCSEC;

use crate::aims::{simulate, AimsMission, AimsSpec};
use crate::aims_network::{
    boresight_error, check_points, classical_at_network, dg_check_points, iso_network, IsoSetup,
};

/// The seed's Table 9: RMS of the check points on directly oriented images, airborne (m, X Y Z).
pub const SEED_TABLE9_RMS: [f64; 3] = [0.187, 0.195, 0.317];

/// Options of [`run_demo`].
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// The adjustments' solver: 100 iterations, function and parameter tolerance 1e-10.
    pub solver: Options,
    /// Seeds of the calibration flight (31) and of the survey block (20 010 461).
    pub calibration_seed: u64,
    pub survey_seed: u64,
}

impl Default for DemoOptions {
    fn default() -> Self {
        Self {
            solver: Options {
                max_num_iterations: 100,
                function_tolerance: 1e-10,
                parameter_tolerance: 1e-10,
                ..Options::default()
            },
            calibration_seed: 31,
            survey_seed: 20_010_461,
        }
    }
}

/// Why the demo failed: the stage and its cause.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemoError {
    #[error("{stage}")]
    Adjustment {
        stage: &'static str,
        #[source]
        source: BaError,
    },
    #[error("{stage}")]
    CheckPoints {
        stage: &'static str,
        #[source]
        source: CalibError,
    },
    #[error("the ISO of the calibration flight did not converge: {0:?}")]
    NotConverged(TerminationReason),
    #[error("the calibration flight has no boresight estimate")]
    NoBoresight,
}

/// Truth, estimate and σ of one calibrated quantity (in `unit`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationRow {
    pub name: &'static str,
    pub unit: &'static str,
    pub truth: f64,
    pub estimate: f64,
    pub sigma: Option<f64>,
}

/// The calibration flight as simulated and adjusted.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightSummary {
    pub seed: u64,
    pub images: usize,
    pub strips: usize,
    pub duration_s: f64,
    pub strip_shift_sigma_m: f64,
    pub gnss_updates: usize,
    pub gnss_rejected: usize,
    /// Fewest and most tie points per image.
    pub ties_per_image: (usize, usize),
    pub gcps: usize,
    pub sigma0: f64,
    pub iterations: usize,
}

/// What the demo found.
#[derive(Debug, Clone)]
pub struct Demo {
    pub flight: FlightSummary,
    pub calibration: Vec<CalibrationRow>,
    pub warnings: Vec<String>,
    pub survey_seed: u64,
    pub survey_images: usize,
    pub survey_check_points: usize,
    /// Check points of the survey block: DG with the nominal and the recalibrated system, ISO,
    /// classical AT.
    pub dg_nominal: CheckPointSummary,
    pub dg_recalibrated: CheckPointSummary,
    pub iso: CheckPointSummary,
    pub classical_at: CheckPointSummary,
    pub survey_ties_per_image: (usize, usize),
    pub iso_sigma0: f64,
}

/// Runs the demo (see the module doc).
pub fn run_demo(options: &DemoOptions) -> Result<Demo, DemoError> {
    run_demo_with_progress(options, &mut ignore_progress)
}

/// [`run_demo`], reporting the task `"running"` to `progress`: 0 to 6 stages done (calibration
/// flight simulated, its ISO, survey block simulated, DG check points, ISO, classical AT).
pub fn run_demo_with_progress(
    options: &DemoOptions,
    progress: &mut ProgressFn<'_>,
) -> Result<Demo, DemoError> {
    let mut stage = StepCounter::new("running", 6, "stages", progress);
    stage.step();
    let adjustment = |stage| move |source| DemoError::Adjustment { stage, source };
    let checks = |stage| move |source| DemoError::CheckPoints { stage, source };
    // 1. Calibration flight.
    let spec = AimsSpec::calibration_flight();
    let cal = simulate(&spec, options.calibration_seed);
    stage.step();
    let setup = IsoSetup::default();
    let (mut net, book) = iso_network(&cal, &setup);
    let r = net
        .adjust(&options.solver)
        .map_err(adjustment("ISO of the calibration flight"))?;
    stage.step();
    if !r.summary.termination.is_converged() {
        return Err(DemoError::NotConverged(r.summary.termination));
    }
    let est = r.boresight.clone().ok_or(DemoError::NoBoresight)?;
    let flight = FlightSummary {
        seed: options.calibration_seed,
        images: cal.images.len(),
        strips: cal.strips.len(),
        duration_s: cal.truth.last().map_or(0.0, |s| s.time.seconds()),
        strip_shift_sigma_m: spec.strip_shift_sigma,
        gnss_updates: cal.gnss_updates,
        gnss_rejected: cal.gnss_rejected,
        ties_per_image: book.tie_points_per_image_range(),
        gcps: book.gcps.len(),
        sigma0: r.sigma0,
        iterations: r.summary.iterations.len(),
    };
    let calibration = calibration_table(&cal, &net.cameras[0], &r.camera_sigma[0], &est);

    // 2. Survey block: DG before / after, ISO, classical AT.
    let survey = simulate(&AimsSpec::default(), options.survey_seed);
    stage.step();
    let (mut iso, survey_book) = iso_network(&survey, &setup);
    let nominal_camera = setup.initial_camera(&survey);
    let recalibrated_camera = Camera {
        iop: net.cameras[0].iop,
        ..nominal_camera.clone()
    };
    let dg_nominal = dg_check_points(
        &survey,
        &survey_book,
        &nominal_camera,
        &setup.initial_boresight(),
    )
    .map_err(checks("DG check points, nominal calibration"))?;
    let dg_recalibrated =
        dg_check_points(&survey, &survey_book, &recalibrated_camera, &est.boresight)
            .map_err(checks("DG check points, recalibrated"))?;
    stage.step();
    let ri = iso
        .adjust(&options.solver)
        .map_err(adjustment("ISO of the survey block"))?;
    let iso_cp = check_points(&iso, &survey_book).map_err(checks("ISO check points"))?;
    stage.step();
    let (mut at, at_book) = classical_at_network(&survey, 8, &setup);
    at.adjust(&options.solver)
        .map_err(adjustment("classical AT of the survey block"))?;
    let at_cp = check_points(&at, &at_book).map_err(checks("AT check points"))?;
    stage.step();
    Ok(Demo {
        flight,
        calibration,
        warnings: est.warnings,
        survey_seed: options.survey_seed,
        survey_images: survey.images.len(),
        survey_check_points: survey_book.check_points.len(),
        dg_nominal,
        dg_recalibrated,
        iso: iso_cp,
        classical_at: at_cp,
        survey_ties_per_image: survey_book.tie_points_per_image_range(),
        iso_sigma0: ri.sigma0,
    })
}

/// Truth, estimate and σ of every calibrated quantity.
fn calibration_table(
    mission: &AimsMission,
    camera: &Camera,
    camera_sigma: &[Option<f64>; io::SIZE],
    est: &BoresightEstimate,
) -> Vec<CalibrationRow> {
    let mut rows = Vec::new();
    let mut row = |name, unit, truth, estimate, sigma| {
        rows.push(CalibrationRow {
            name,
            unit,
            truth,
            estimate,
            sigma,
        });
    };
    for (k, name) in [(io::C, "c"), (io::XP, "xp"), (io::YP, "yp")] {
        row(name, "mm", mission.iop[k], camera.iop[k], camera_sigma[k]);
    }
    // Angles: the misalignment δ about the cam axes from the nominal mounting (a rotation
    // vector, not ω φ κ).
    let e = boresight_error(mission, &est.boresight);
    let truth_angles = mission.spec.boresight_misalignment;
    let sr = est.sigma_rotation_total;
    for (k, name) in ["boresight δx", "boresight δy", "boresight δz"]
        .into_iter()
        .enumerate()
    {
        row(
            name,
            "″",
            truth_angles[k] * ARCSEC,
            (truth_angles[k] + e.rotation[k]) * ARCSEC,
            sr.map(|s| s[k] * ARCSEC),
        );
    }
    let so = est.sigma_offset;
    for (k, name) in ["offset x", "offset y", "offset z"].into_iter().enumerate() {
        row(
            name,
            "m",
            mission.boresight_offset_in_body[k],
            est.boresight.offset_in_body[k],
            so.map(|s| s[k]),
        );
    }
    row(
        "time offset",
        "ms",
        mission.time_offset * 1e3,
        est.boresight.time_offset * 1e3,
        est.sigma_time_offset.map(|s| s * 1e3),
    );
    rows
}
