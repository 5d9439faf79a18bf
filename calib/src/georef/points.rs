//! Direct georeferencing of a project's points (`orient georef`): every selected control,
//! check and tie point with its rays, intersected when seen in ≥ 2 images, otherwise (or, with
//! [`GeorefOptions::monoplot`], for every observation) monoplotted onto a surface; each result
//! with its propagated σ and, for control and check points, its error against the reference.

use nalgebra::{Matrix3, Point3, Vector3};
use orient_ba::models::network::{Network, Observation, PointKind};

use super::{
    intersect_with_covariance, monoplot_with_covariance, GeorefCamera, GeorefObservation,
    GeorefPose, GeorefSigma, Surface,
};
use crate::{CalibError, CheckPoint};

/// Which points to georeference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PointSelection {
    #[default]
    All,
    Check,
    Control,
    Tie,
}

impl PointSelection {
    /// `all`, `check`, `control` or `tie`.
    pub fn name(self) -> &'static str {
        match self {
            Self::All => "all",
            Self::Check => "check",
            Self::Control => "control",
            Self::Tie => "tie",
        }
    }

    fn wants(self, kind: &str) -> bool {
        self == Self::All || self.name() == kind
    }
}

/// Options of [`georeference_points`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GeorefOptions {
    pub points: PointSelection,
    /// Monoplot every observation, also of points seen in several images.
    pub monoplot: bool,
    /// σ of the surface height (m), propagated through the monoplotted rays.
    pub surface_sigma: f64,
}

/// A point to georeference.
#[derive(Debug, Clone)]
pub struct GeorefTarget {
    pub id: u64,
    /// `control`, `check` or `tie`.
    pub kind: &'static str,
    pub reference: Option<Point3<f64>>,
    pub rays: Vec<GeorefObservation>,
}

/// One result: a point intersected, or one observation monoplotted.
#[derive(Debug, Clone, PartialEq)]
pub struct GeorefRow {
    pub id: u64,
    pub kind: &'static str,
    /// `intersection` or `monoplot`.
    pub method: &'static str,
    /// Rays of the point.
    pub rays: usize,
    /// The image of a monoplotted observation (index into the poses).
    pub image: Option<usize>,
    pub point: Point3<f64>,
    /// σ per map axis (m).
    pub sigma: [f64; 3],
    /// Estimate − reference (control and check points).
    pub delta: Option<Vector3<f64>>,
}

/// The georeferenced points.
#[derive(Debug, Clone, Default)]
pub struct GeorefPoints {
    pub rows: Vec<GeorefRow>,
    /// Points seen in one image only, skipped for want of a surface.
    pub skipped_single_ray: usize,
    /// Points selected.
    pub num_targets: usize,
}

/// The points of `net` (control and tie) and `check_points` (with `check_observations`)
/// selected by `selection`, with their rays; `Observation::image` indexes the poses.
pub fn georef_targets(
    net: &Network,
    check_points: &[CheckPoint],
    check_observations: &[Observation],
    selection: PointSelection,
) -> Vec<GeorefTarget> {
    let ray = |o: &Observation| GeorefObservation {
        pose: o.image,
        sensor_mm: o.sensor_mm,
        sigma_mm: o.sigma_mm,
    };
    let mut targets: Vec<GeorefTarget> = Vec::new();
    let mut index = vec![None; net.points.len()];
    for (k, p) in net.points.iter().enumerate() {
        let (kind, reference) = match p.kind {
            PointKind::ControlFixed | PointKind::ControlWeighted { .. } => {
                ("control", Some(p.reference))
            }
            _ => ("tie", None),
        };
        if selection.wants(kind) {
            index[k] = Some(targets.len());
            targets.push(GeorefTarget {
                id: p.id,
                kind,
                reference,
                rays: Vec::new(),
            });
        }
    }
    for o in &net.observations {
        if let Some(Some(t)) = index.get(o.point) {
            targets[*t].rays.push(ray(o));
        }
    }
    if selection.wants("check") {
        let first = targets.len();
        targets.extend(check_points.iter().map(|cp| GeorefTarget {
            id: cp.id,
            kind: "check",
            reference: Some(cp.reference),
            rays: Vec::new(),
        }));
        for o in check_observations {
            if let Some(t) = targets.get_mut(first + o.point) {
                t.rays.push(ray(o));
            }
        }
    }
    targets
}

fn sigma_of(cov: &Matrix3<f64>) -> [f64; 3] {
    [0, 1, 2].map(|a| cov[(a, a)].max(0.0).sqrt())
}

/// Georeferences `targets` with `camera` and the per-image `poses` (see the module doc).
///
/// # Errors
/// [`CalibError::GeorefPoint`] naming the point whose intersection or monoplot failed.
pub fn georeference_points(
    targets: &[GeorefTarget],
    camera: &GeorefCamera<'_>,
    poses: &[(GeorefPose, GeorefSigma)],
    surface: Option<&Surface<'_>>,
    options: &GeorefOptions,
) -> Result<GeorefPoints, CalibError> {
    let mut out = GeorefPoints {
        num_targets: targets.len(),
        ..GeorefPoints::default()
    };
    for t in targets {
        let failed = |e: CalibError| CalibError::GeorefPoint {
            kind: t.kind,
            id: t.id,
            source: Box::new(e),
        };
        let delta = |p: &Point3<f64>| t.reference.map(|r| p - r);
        if t.rays.len() >= 2 && !options.monoplot {
            let (point, cov) = intersect_with_covariance(camera, poses, &t.rays).map_err(failed)?;
            out.rows.push(GeorefRow {
                id: t.id,
                kind: t.kind,
                method: "intersection",
                rays: t.rays.len(),
                image: None,
                point,
                sigma: sigma_of(&cov),
                delta: delta(&point),
            });
            continue;
        }
        let Some(surface) = surface else {
            out.skipped_single_ray += 1;
            continue;
        };
        for o in &t.rays {
            let pose = poses.get(o.pose).ok_or_else(|| {
                failed(CalibError::UnknownImage {
                    image: o.pose,
                    point: 0,
                })
            })?;
            let (point, cov) =
                monoplot_with_covariance(camera, pose, o, surface, options.surface_sigma)
                    .map_err(failed)?;
            out.rows.push(GeorefRow {
                id: t.id,
                kind: t.kind,
                method: "monoplot",
                rays: t.rays.len(),
                image: Some(o.pose),
                point,
                sigma: sigma_of(&cov),
                delta: delta(&point),
            });
        }
    }
    Ok(out)
}

/// Errors against σ of the rows of one kind that have a reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeorefErrorSummary {
    pub n: usize,
    pub rms_error: [f64; 3],
    pub rms_sigma: [f64; 3],
    /// RMS of error/σ per axis.
    pub rms_normalised: [f64; 3],
}

/// The [`error_summary`] of the check points and of the control points, where there are any.
pub fn error_summaries(rows: &[GeorefRow]) -> Vec<(&'static str, GeorefErrorSummary)> {
    ["check", "control"]
        .into_iter()
        .filter_map(|k| error_summary(rows, k).map(|s| (k, s)))
        .collect()
}

/// [`GeorefErrorSummary`] of the rows of `kind`; `None` when none has a reference.
pub fn error_summary(rows: &[GeorefRow], kind: &str) -> Option<GeorefErrorSummary> {
    let with: Vec<(&GeorefRow, Vector3<f64>)> = rows
        .iter()
        .filter(|r| r.kind == kind)
        .filter_map(|r| r.delta.map(|d| (r, d)))
        .collect();
    if with.is_empty() {
        return None;
    }
    let n = with.len() as f64;
    let rms = |f: &dyn Fn(&GeorefRow, &Vector3<f64>) -> f64| {
        (with.iter().map(|(r, d)| f(r, d).powi(2)).sum::<f64>() / n).sqrt()
    };
    Some(GeorefErrorSummary {
        n: with.len(),
        rms_error: [0, 1, 2].map(|a| rms(&|_, d| d[a])),
        rms_sigma: [0, 1, 2].map(|a| rms(&|r, _| r.sigma[a])),
        rms_normalised: [0, 1, 2].map(|a| {
            rms(&|r, d| {
                if r.sigma[a] > 0.0 {
                    d[a] / r.sigma[a]
                } else {
                    f64::INFINITY
                }
            })
        }),
    })
}

/// The pose of every exposure at `t + dt` with the calibration `rot_body_from_cam`,
/// `offset_in_body` (m), `time_offset` (s), and its σ: the GPS/INS position and attitude σ of
/// each sample (the diagonal of its `InsPose` covariance), the boresight-angle σ (rad, cam axes)
/// and offset σ (m, body) of the calibration.
pub fn exposure_poses(
    samples: &[orient_ins::sampling::LocalNavSample],
    rot_body_from_cam: &Matrix3<f64>,
    offset_in_body: &Vector3<f64>,
    time_offset: f64,
    sigma_boresight: &Vector3<f64>,
    sigma_offset: &Vector3<f64>,
) -> Vec<(GeorefPose, GeorefSigma)> {
    samples
        .iter()
        .map(|s| {
            let cov = s.covariance.unwrap_or_default();
            let d = |k: usize| cov[(k, k)].max(0.0).sqrt();
            (
                GeorefPose::at_exposure_with(s, rot_body_from_cam, offset_in_body, time_offset),
                GeorefSigma {
                    position: Vector3::new(d(0), d(1), d(2)),
                    attitude: Vector3::new(d(3), d(4), d(5)),
                    boresight: *sigma_boresight,
                    offset: *sigma_offset,
                },
            )
        })
        .collect()
}
