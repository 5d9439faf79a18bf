//! A photogrammetric project adjusted end to end: initial values (resection and intersection
//! from the control, or direct georeferencing from GPS/INS orientations), the self-calibrating
//! bundle adjustment with its datum, and the check points — the workflow behind
//! `orient adjust`, with its options and defaults here (as Ceres's `Solver::Options`).
//!
//! ## Check points
//!
//! * [`CheckPointMode::Intersected`] (default): check points stay out of the adjustment and are
//!   intersected afterwards from the adjusted orientations ([`evaluate_check_points`]) with the
//!   adjustment's σ0, then compared: estimated − reference.
//! * [`CheckPointMode::InAdjustment`]: DBAT's treatment — check points seen in ≥ 2 images enter
//!   the adjustment as tie points ([`with_check_points`]) and their estimates are compared.
//!
//! With GNSS/INS input the check points are also georeferenced directly with the initial and
//! the adjusted system calibration ([`crate::sensor_orientation::system_calibration`]).

use nalgebra::Point3;
use orient_ba::models::camera::NOT_IN_FRONT;
use orient_ba::models::network::{AdjustmentResult, Network, ObjectPoint, Observation, PointKind};
use orient_ba::{BaError, IterationSummary, Options};

use crate::check_points::{evaluate_check_points, CheckPoint, CheckPointOptions};
use crate::range::bootstrap;
use crate::report::CheckPointLine;
use crate::sensor_orientation::{
    attach, system_calibration, InsPoses, MountingSource, SensorOrientationOptions,
    SystemCalibration,
};
use crate::snooping::{SnoopOptions, SnoopReport};
use crate::variance_components::{VceOptions, VceReport};
use crate::{CalibError, NetworkOptions};

/// A project as read: its network (cameras, images, control and tie points, observations) and
/// the check points kept aside with their observations (`Observation::point` indexes
/// `check_points`).
#[derive(Debug, Clone, Default)]
pub struct Project {
    pub network: Network,
    pub check_points: Vec<CheckPoint>,
    pub check_observations: Vec<Observation>,
}

/// The datum of the adjustment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Datum {
    /// The control points define it.
    #[default]
    Control,
    /// Inner constraints on the object points (control coordinates as approximations only).
    Free,
}

/// How check points are evaluated (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CheckPointMode {
    #[default]
    Intersected,
    InAdjustment,
}

/// Options of [`adjust_project`].
#[derive(Debug, Clone)]
pub struct ProjectOptions {
    /// The solver: by default 100 iterations, function and parameter tolerance 1e-12.
    pub solver: Options,
    pub datum: Datum,
    pub check_points: CheckPointMode,
    /// Initial values without GNSS/INS input.
    pub bootstrap: NetworkOptions,
    /// Data snooping after the adjustment ([`crate::snooping`]); `None`: off.
    pub snoop: Option<SnoopOptions>,
    /// Variance-component estimation before snooping ([`crate::variance_components`]);
    /// `None`: the σ as given.
    pub vce: Option<VceOptions>,
}

impl Default for ProjectOptions {
    fn default() -> Self {
        Self {
            solver: Options {
                max_num_iterations: 100,
                function_tolerance: 1e-12,
                parameter_tolerance: 1e-12,
                ..Options::default()
            },
            datum: Datum::default(),
            check_points: CheckPointMode::default(),
            bootstrap: NetworkOptions::default(),
            snoop: None,
            vce: None,
        }
    }
}

/// Where the adjustment's initial values come from.
#[derive(Debug, Clone)]
pub enum InitialValues {
    /// Resection and intersection from the control points and the nominal IO
    /// ([`bootstrap`] with [`ProjectOptions::bootstrap`]).
    Bootstrap,
    /// The project's own orientations and points (e.g. a PhotoModeler export's solution).
    AsGiven,
    /// Direct georeferencing from the GPS/INS orientations of the images, which also enter the
    /// adjustment with the system calibration to estimate (integrated sensor orientation).
    GnssIns {
        poses: InsPoses,
        options: SensorOrientationOptions,
    },
}

/// An adjusted project.
#[derive(Debug, Clone)]
pub struct ProjectAdjustment {
    /// The adjusted network (with the check points as tie points in
    /// [`CheckPointMode::InAdjustment`]).
    pub network: Network,
    pub result: AdjustmentResult,
    /// Estimated − reference of every check point (map units).
    pub check_points: Vec<CheckPointLine>,
    /// The control and check points as adjusted or intersected: `(id, "control" | "check",
    /// position in map)`, for reports in the user's coordinate system.
    pub points: Vec<(u64, &'static str, Point3<f64>)>,
    /// With GNSS/INS input: the estimated system calibration.
    pub system: Option<SystemCalibration>,
    /// What data snooping rejected, when it was asked for (the network and result are those
    /// after the rejections).
    pub snooping: Option<SnoopReport>,
    /// The estimated variance components, when asked for (the network holds the scaled σ).
    pub variance_components: Option<VceReport>,
}

/// `network` with the check points seen in ≥ 2 images added as tie points (reference = the
/// check coordinates) with their observations, and per check point its index in the returned
/// network (`None`: fewer than 2 rays, left out).
pub fn with_check_points(
    network: &Network,
    check_points: &[CheckPoint],
    observations: &[Observation],
) -> (Network, Vec<Option<usize>>) {
    let mut network = network.clone();
    let mut rays = vec![0usize; check_points.len()];
    for o in observations {
        if let Some(n) = rays.get_mut(o.point) {
            *n += 1;
        }
    }
    let index: Vec<Option<usize>> = check_points
        .iter()
        .zip(&rays)
        .map(|(cp, &n)| {
            (n >= 2).then(|| {
                network.points.push(ObjectPoint {
                    id: cp.id,
                    position: Point3::origin(),
                    reference: cp.reference,
                    kind: PointKind::Tie,
                });
                network.points.len() - 1
            })
        })
        .collect();
    for o in observations {
        if let Some(&Some(point)) = index.get(o.point) {
            network.observations.push(Observation { point, ..*o });
        }
    }
    (network, index)
}

/// Whether `e` is a depth failure: a point behind a camera when the tie points are intersected
/// from the GPS/INS orientations, or at the start of the adjustment.
fn is_depth_failure(e: &CalibError) -> bool {
    match e {
        CalibError::Adjustment(BaError::InitialEvaluation { source, .. }) => {
            source.0.starts_with(NOT_IN_FRONT)
        }
        CalibError::TiePointsFromGnssIns(inner) => {
            matches!(**inner, CalibError::BehindRays { .. }) || is_depth_failure(inner)
        }
        _ => false,
    }
}

/// `e`, or with an assumed mounting and a depth failure [`CalibError::MountingAssumed`]
/// around it.
fn hint_mounting(e: CalibError, assumed: Option<&'static str>) -> CalibError {
    match assumed {
        Some(assumed) if is_depth_failure(&e) => CalibError::MountingAssumed {
            assumed,
            source: Box::new(e),
        },
        _ => e,
    }
}

/// Initial values, adjustment and check points of `project` (see the module doc).
///
/// # Errors
/// [`CalibError::FreeDatumWithGnssIns`]; the stage that failed: [`CalibError::InitialValues`],
/// the errors of [`attach`], [`CalibError::Adjustment`] (a depth failure of either wrapped in
/// [`CalibError::MountingAssumed`] when the mounting was assumed), [`CalibError::CheckPoints`],
/// [`CalibError::CheckPointNotAdjusted`], [`CalibError::DgCheckPoints`].
pub fn adjust_project(
    project: &Project,
    initial: InitialValues,
    options: &ProjectOptions,
) -> Result<ProjectAdjustment, CalibError> {
    adjust_project_with_progress(project, initial, options, &mut |_| {})
}

/// [`adjust_project`], calling `iteration` after every iteration of the adjustment's solver
/// (`orient_ba::solve_with_callback`; it only observes).
pub fn adjust_project_with_progress(
    project: &Project,
    initial: InitialValues,
    options: &ProjectOptions,
    iteration: &mut (dyn FnMut(&IterationSummary) + Send),
) -> Result<ProjectAdjustment, CalibError> {
    let in_adjustment = options.check_points == CheckPointMode::InAdjustment;
    let (mut net, index) = if in_adjustment {
        let (net, index) = with_check_points(
            &project.network,
            &project.check_points,
            &project.check_observations,
        );
        (net, Some(index))
    } else {
        (project.network.clone(), None)
    };
    let mut assumed_mounting = None;
    let attached = match initial {
        InitialValues::GnssIns { poses, options: o } => {
            if options.datum == Datum::Free {
                return Err(CalibError::FreeDatumWithGnssIns);
            }
            if o.mounting_source == MountingSource::Assumed {
                assumed_mounting = Some(o.mounting.name());
            }
            Some(attach(&mut net, poses, &o).map_err(|e| hint_mounting(e, assumed_mounting))?)
        }
        InitialValues::Bootstrap => {
            bootstrap(&mut net, &options.bootstrap)
                .map_err(|e| CalibError::InitialValues(Box::new(e)))?;
            None
        }
        InitialValues::AsGiven => None,
    };
    let mut snooping = options.snoop.map(SnoopReport::new);
    let mut variance_components = options.vce.map(VceReport::new);
    let mut estimating = variance_components.is_some();
    let mut round = 0;
    let result = loop {
        let result = match options.datum {
            Datum::Control => net.adjust_with_callback(&options.solver, iteration),
            Datum::Free => net.adjust_free_network_with_callback(&options.solver, iteration),
        }
        .map_err(|e| hint_mounting(CalibError::Adjustment(e), assumed_mounting))?;
        if let (true, Some(report)) = (estimating, variance_components.as_mut()) {
            estimating =
                result.summary.termination.is_converged() && report.step(&mut net, &result);
            if estimating || report.components.iter().any(|c| c.estimated) {
                // Adjust once more with the last factors applied (or go on estimating).
                continue;
            }
        }
        round += 1;
        match snooping.as_mut() {
            Some(report) if result.summary.termination.is_converged() => {
                if !report.step(&mut net, &result, round) {
                    break result;
                }
            }
            _ => break result,
        }
    };
    let mut points: Vec<(u64, &'static str, Point3<f64>)> = net
        .points
        .iter()
        .filter(|p| p.kind.is_control())
        .map(|p| (p.id, "control", p.position))
        .collect();
    let mut check_points = Vec::new();
    match &index {
        None if !project.check_points.is_empty() => {
            let check_options = CheckPointOptions {
                sigma0: result.sigma0,
                ..CheckPointOptions::default()
            };
            let summary = evaluate_check_points(
                &net,
                &project.check_points,
                &project.check_observations,
                &check_options,
            )
            .map_err(|e| CalibError::CheckPoints(Box::new(e)))?;
            points.extend(summary.points.iter().map(|p| (p.id, "check", p.estimated)));
            check_points = summary
                .points
                .iter()
                .map(|p| CheckPointLine {
                    id: p.id,
                    delta: p.delta.into(),
                })
                .collect();
        }
        None => {}
        Some(index) => {
            for (cp, k) in project.check_points.iter().zip(index) {
                let Some(k) = *k else {
                    return Err(CalibError::CheckPointNotAdjusted { id: cp.id });
                };
                let p = net.points[k].position;
                points.push((cp.id, "check", p));
                check_points.push(CheckPointLine {
                    id: cp.id,
                    delta: (p - cp.reference).into(),
                });
            }
        }
    }
    let system = match (attached, &result.boresight) {
        (Some(att), Some(est)) => {
            let check = (!project.check_points.is_empty())
                .then_some((&project.check_points[..], &project.check_observations[..]));
            Some(system_calibration(&net, att, est.clone(), check)?)
        }
        _ => None,
    };
    Ok(ProjectAdjustment {
        network: net,
        result,
        check_points,
        points,
        system,
        snooping,
        variance_components,
    })
}
