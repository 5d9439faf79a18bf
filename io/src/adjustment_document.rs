//! The result document of an adjustment: what `orient adjust --json` prints, `adjustment.json`
//! of `--out` holds, the text report is rendered from ([`crate::adjustment_report`]) and
//! `orient georef --calibration` reads back ([`crate::adjustment_json`]). Every key, with unit
//! and frame, is in `docs/json-schema.md`; units are in the key names (`_mm`, `_px`, `_m`,
//! `_deg`, `_arcsec`, `_s`; σ under `sigma` or `*_sigma`, `null` for a fixed parameter).
//!
//! Frames: positions in the map frame of the adjustment (a local ENU tangent plane for GNSS/INS
//! projects); ω φ κ with `rot_map_from_cam = R_x(ω) R_y(φ) R_z(κ)`; image residuals in the
//! image frame (x right, y up); the boresight a rotation vector δ about the camera axes
//! relative to the mounting (`rot_body_from_cam = M · Exp(δ)`), the offset in the IMU body
//! frame (x forward, y right, z down), `t_ins = t_camera + dt`.

use std::collections::BTreeMap;

use orient_ba::models::camera::io;
use orient_ba::models::network::{
    AdjustmentResult, Network, ObservationReliability, Observed, RELIABILITY_DELTA0,
};
use orient_ba::reliability::{critical_tau, critical_w, non_centrality};
use orient_ba::RobustLoss;
use orient_calib::adjustment_tables::{image_orientations, image_residuals};
use orient_calib::high_io_correlations;
use orient_calib::project::ProjectAdjustment;
use orient_calib::report::CheckPointLine;
use orient_calib::sensor_orientation::SystemCalibration;
use orient_calib::snooping::SnoopReport;
use orient_ins::ARCSEC;
use serde::{Deserialize, Serialize};

use crate::io_values::IoValues;
use crate::user_crs::PointsInCrsDocument;

/// Image residuals listed under `largest_residuals`.
pub const LARGEST_RESIDUALS: usize = 10;

/// The document of one adjustment (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdjustmentDocument {
    /// [`crate::JSON_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The project's name (DBAT `<meta><name>`, else the file).
    pub title: String,
    pub num_cameras: usize,
    pub num_images: usize,
    pub num_points: usize,
    pub num_control_points: usize,
    pub num_image_observations: usize,
    /// A-posteriori σ0 (unitless), of all observations, of the image and of the control ones.
    pub sigma0: f64,
    pub sigma0_image: f64,
    pub sigma0_control: Option<f64>,
    pub redundancy: usize,
    pub num_observations: usize,
    pub num_unknowns: usize,
    pub iterations: usize,
    /// The solver's termination as an identifier and as a sentence.
    pub termination: String,
    pub termination_message: String,
    pub converged: bool,
    /// RMS of the image residuals per coordinate (mm, µm) and per axis (px).
    pub image_rms_mm: f64,
    pub image_rms_um: f64,
    pub image_rms_px: [f64; 2],
    pub cameras: Vec<CameraDocument>,
    pub orientations: Vec<OrientationDocument>,
    /// The [`LARGEST_RESIDUALS`] largest image residuals by `|v| / σ`.
    pub largest_residuals: Vec<ResidualDocument>,
    /// Estimated object points (with σ) and the RMS of their σ per map axis (m).
    pub num_points_with_sigma: usize,
    pub point_sigma_rms_m: Option<[f64; 3]>,
    pub check_points: Vec<CheckPointDocument>,
    pub check_point_rms_m: Option<[f64; 3]>,
    pub check_point_rms_length_m: Option<f64>,
    pub num_ins_observations: usize,
    /// Wall-clock time, end to end (s).
    pub seconds: f64,
    /// With GNSS/INS input.
    #[serde(flatten, skip_serializing_if = "Option::is_none", default)]
    pub system: Option<SystemCalibrationDocument>,
    /// With `--control-crs`.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub points_in_crs: Option<PointsInCrsDocument>,
    /// Baarda's reliability figures of the adjustment (absent when not computed).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reliability: Option<ReliabilityDocument>,
    /// With `--robust`: the loss and the final weights of the image observations.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub robust: Option<RobustDocument>,
    /// With `--vce`: the estimated variance components.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub variance_components: Option<VceDocument>,
    /// With `--snoop`: what data snooping rejected.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub snooping: Option<SnoopingDocument>,
}

/// Internal reliability of the adjustment ([`orient_ba::reliability`]), for the w-test at
/// α 0.1 % with power 80 % ([`RELIABILITY_DELTA0`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReliabilityDocument {
    pub alpha: f64,
    pub power: f64,
    /// Critical |w| of the two-sided w-test and the non-centrality δ0 of the MDBs.
    pub critical_w: f64,
    pub delta0: f64,
    /// Σ r over all observation components (equals `redundancy`).
    pub redundancy_sum: f64,
    /// Smallest redundancy number of an image coordinate.
    pub min_image_redundancy: Option<f64>,
    /// Components whose redundancy number is ≈ 0 (not controlled, not testable).
    pub num_not_testable: usize,
    /// Components with |w| above `critical_w`.
    pub num_failing: usize,
    /// Pope's τ-test with the a-posteriori σ0 (`τ = w / σ0`): its critical value and the
    /// components above it.
    pub critical_tau: f64,
    pub num_failing_tau: usize,
    /// The largest |w| and its observation.
    pub largest_w: Option<f64>,
    pub largest_w_observation: Option<String>,
    /// Largest MDB of an image coordinate (px).
    pub max_image_mdb_px: Option<f64>,
}

/// The robust loss of the image observations and its weights at the solution
/// (`ρ′(|v/σ|²)`, 1: a full least-squares weight).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustDocument {
    /// `huber` or `cauchy`.
    pub loss: String,
    /// The scale, in σ units of |v/σ|.
    pub scale: f64,
    pub min_weight: f64,
    /// Image observations with a weight below 0.5.
    pub num_below_half: usize,
}

/// Variance-component estimation ([`orient_calib::variance_components`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VceDocument {
    pub iterations: usize,
    pub converged: bool,
    pub groups: Vec<VceGroupDocument>,
}

/// One group's estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VceGroupDocument {
    /// `image points`, `control points`, `distances`, `GPS/INS`.
    pub group: String,
    pub components: usize,
    /// The group's share of the redundancy (Σ r).
    pub redundancy: f64,
    /// Estimated σ over the given σ, and its standard deviation.
    pub sigma_factor: f64,
    pub sigma_factor_sigma: f64,
    pub estimated: bool,
}

/// Data snooping ([`orient_calib::snooping`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SnoopingDocument {
    /// `tau` (Pope, a-posteriori σ0) or `w` (Baarda, a priori σ0 = 1).
    pub test: String,
    pub alpha: f64,
    pub power: f64,
    pub critical_w: f64,
    pub delta0: f64,
    pub max_rejections: usize,
    /// Whether the limit stopped the rejections while an observation still failed.
    pub stopped_at_limit: bool,
    pub rejected: Vec<RejectionDocument>,
    /// Rejected image points per object point, most first.
    pub rejected_by_point: Vec<PointRejectionsDocument>,
    /// The largest test statistic left after the last round, its critical value and its
    /// observation.
    pub largest_remaining: Option<f64>,
    pub largest_remaining_critical: Option<f64>,
    pub largest_remaining_observation: Option<String>,
}

/// One rejected observation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RejectionDocument {
    pub round: usize,
    /// `image point`, `control point`, `distance`, `centre prior`, `GPS/INS pose`.
    pub kind: String,
    pub image: Option<String>,
    pub point: Option<u64>,
    /// The component with the largest |w| (`x`, `y`, `X`, …, `roll`, …).
    pub component: String,
    pub w: f64,
    /// The test statistic (`w` or `τ = w / σ̂0`) and its critical value in that round.
    pub statistic: f64,
    pub critical: f64,
    pub redundancy: f64,
    /// MDB of that component, in `mdb_unit`.
    pub mdb: f64,
    /// `px` (image points), `m` (positions, distances), `deg` (GPS/INS attitude).
    pub mdb_unit: String,
    pub bnr: f64,
    /// The image of the tie point's last ray, rejected with it.
    pub last_ray_image: Option<String>,
}

/// The rejected image points of one object point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointRejectionsDocument {
    pub point: u64,
    pub rejected_rays: usize,
    /// Its rays before the rejections.
    pub rays: usize,
    pub control: bool,
    /// A control point with at least 3 and at least half of its rays rejected: its coordinates
    /// are probably wrong.
    pub suspect_control: bool,
}

/// One camera: the IO (keys of [`io::KEYS`]) with σ and the correlations of the estimated ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraDocument {
    pub name: String,
    /// Pixel pitch x, y (mm).
    pub pixel_mm: [f64; 2],
    #[serde(flatten)]
    pub io: IoValues<f64>,
    pub sigma: IoValues<Option<f64>>,
    /// The estimated IO parameters ([`io::NAMES`]), in the order of `correlation`.
    pub estimated: Vec<String>,
    /// Their correlation matrix, rows.
    pub correlation: Vec<Vec<f64>>,
    /// Pairs with |ρ| above [`orient_calib::report::HIGH_CORRELATION`].
    pub high_correlations: Vec<Correlation>,
}

/// A correlation between two named parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Correlation {
    pub a: String,
    pub b: String,
    pub correlation: f64,
}

/// The adjusted exterior orientation of one image
/// ([`orient_calib::adjustment_tables::ImageOrientation`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrientationDocument {
    pub image: String,
    /// Projection centre (map, m) and its σ.
    pub centre_m: [f64; 3],
    pub centre_sigma_m: [f64; 3],
    pub omega_phi_kappa_deg: [f64; 3],
    /// σ of the rotation about the map axes (mdeg).
    pub rotation_sigma_mdeg: [f64; 3],
    /// The IMU body's roll, pitch, heading (deg; GNSS/INS with a geodetic map origin).
    pub roll_pitch_heading_deg: Option<[f64; 3]>,
}

/// One image residual (image frame x right, y up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualDocument {
    pub image: String,
    pub point: u64,
    pub vx_px: f64,
    pub vy_px: f64,
    /// `|v| / σ` with the observation's a-priori σ.
    pub normalised: f64,
    /// Baarda's normalised residuals of x and y (`null`: not testable).
    pub w: [Option<f64>; 2],
    /// Redundancy numbers of x and y.
    pub redundancy: [Option<f64>; 2],
}

/// Estimated − reference of one check point (map, m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckPointDocument {
    pub id: u64,
    pub dx_m: f64,
    pub dy_m: f64,
    pub dz_m: f64,
}

/// The system calibration of an adjustment with GNSS/INS (module doc). Every key but
/// `boresight_arcsec` and `lever_arm_m` may be absent when read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SystemCalibrationDocument {
    /// The nominal camera mounting ([`orient_ba::models::sensor_orientation::Mounting`] name).
    #[serde(default)]
    pub mounting: Option<String>,
    /// Where the mounting came from.
    #[serde(default)]
    pub mounting_source: String,
    pub boresight_arcsec: [f64; 3],
    #[serde(default)]
    pub boresight_arcsec_sigma: Option<[f64; 3]>,
    pub lever_arm_m: [f64; 3],
    #[serde(default)]
    pub lever_arm_m_sigma: Option<[f64; 3]>,
    #[serde(default)]
    pub time_offset_s: f64,
    #[serde(default)]
    pub time_offset_s_sigma: Option<f64>,
    /// `M · Exp(δ)`, rows; when read, it takes precedence over `boresight_arcsec`.
    #[serde(default)]
    pub rot_body_from_cam: Option<[[f64; 3]; 3]>,
    #[serde(default)]
    pub boresight_correlation: CorrelationMatrix,
    #[serde(default)]
    pub boresight_warnings: Vec<String>,
    /// IO–boresight pairs with |ρ| > 0.5.
    #[serde(default)]
    pub io_boresight_correlations: Vec<Correlation>,
    /// What was read (text).
    #[serde(default)]
    pub gnss_ins_input: String,
    /// Geodetic origin of the map frame: lat, lon (deg), h (m).
    #[serde(default)]
    pub map_origin_deg_m: Option<[f64; 3]>,
    /// Check points by direct georeferencing: `nominal` (the initial calibration and IO) and
    /// `adjusted`.
    #[serde(default)]
    pub dg_check_points: BTreeMap<String, DgCheckPoints>,
}

/// Named parameters and their correlation matrix (rows).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CorrelationMatrix {
    pub names: Vec<String>,
    pub matrix: Vec<Vec<f64>>,
}

/// The check points of one direct georeferencing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DgCheckPoints {
    /// What was georeferenced with what (text).
    #[serde(default)]
    pub label: String,
    /// RMS per map axis and of the 3-D error (m).
    pub rms_m: [f64; 3],
    pub rms_length_m: f64,
}

/// The DG stages, in the order of [`SystemCalibration::dg`].
pub const DG_STAGES: [&str; 2] = ["nominal", "adjusted"];

impl AdjustmentDocument {
    /// The document of a project adjustment titled `title`, with the points in the user CRS
    /// when given; `seconds` is the wall-clock time.
    pub fn new(
        title: &str,
        adjustment: &ProjectAdjustment,
        points_in_crs: Option<PointsInCrsDocument>,
        seconds: f64,
    ) -> Self {
        let mut doc = Self::of_network(
            title,
            &adjustment.network,
            &adjustment.result,
            &adjustment.check_points,
            adjustment.system.as_ref(),
            seconds,
        );
        doc.points_in_crs = points_in_crs;
        doc.variance_components = adjustment
            .variance_components
            .as_ref()
            .map(|r| VceDocument {
                iterations: r.iterations,
                converged: r.converged,
                groups: r
                    .components
                    .iter()
                    .filter(|c| c.components > 0)
                    .map(|c| VceGroupDocument {
                        group: c.group.name().to_string(),
                        components: c.components,
                        redundancy: c.redundancy,
                        sigma_factor: c.sigma_factor,
                        sigma_factor_sigma: c.sigma_factor_sigma,
                        estimated: c.estimated,
                    })
                    .collect(),
            });
        doc.snooping = adjustment
            .snooping
            .as_ref()
            .map(|r| SnoopingDocument::new(r, &adjustment.network));
        doc
    }

    /// The document of the adjusted `net` (the `system` calibration for roll, pitch, heading
    /// and its own keys).
    pub fn of_network(
        title: &str,
        net: &Network,
        result: &AdjustmentResult,
        check_points: &[CheckPointLine],
        system: Option<&SystemCalibration>,
        seconds: f64,
    ) -> Self {
        let (rms_px, rms_um) = residual_rms(net, result);
        let sig: Vec<[f64; 3]> = result.point_sigma.iter().flatten().copied().collect();
        let (check_rms, check_rms_length) = match check_points.len() {
            0 => (None, None),
            _ => {
                let rms = rms3(check_points.iter().map(|c| c.delta));
                (
                    Some(rms),
                    Some(rms.iter().map(|r| r * r).sum::<f64>().sqrt()),
                )
            }
        };
        AdjustmentDocument {
            schema_version: crate::JSON_SCHEMA_VERSION,
            title: title.to_string(),
            num_cameras: net.cameras.len(),
            num_images: net.images.len(),
            num_points: net.points.len(),
            num_control_points: net.points.iter().filter(|p| p.kind.is_control()).count(),
            num_image_observations: net.observations.len(),
            sigma0: result.sigma0,
            sigma0_image: result.sigma0_image,
            sigma0_control: result.sigma0_control,
            redundancy: result.redundancy,
            num_observations: result.num_observations,
            num_unknowns: result.num_unknowns,
            iterations: result.summary.num_iterations(),
            termination: result.summary.termination.name().to_string(),
            termination_message: result.summary.termination.to_string(),
            converged: result.summary.termination.is_converged(),
            image_rms_mm: result.image_rms_mm,
            image_rms_um: rms_um,
            image_rms_px: rms_px,
            cameras: (0..net.cameras.len())
                .map(|k| CameraDocument::new(net, result, k))
                .collect(),
            orientations: image_orientations(net, result, system)
                .into_iter()
                .map(|o| OrientationDocument {
                    image: o.image,
                    centre_m: o.centre_in_map.coords.into(),
                    centre_sigma_m: o.sigma_centre_m,
                    omega_phi_kappa_deg: o.omega_phi_kappa.map(f64::to_degrees),
                    rotation_sigma_mdeg: o.sigma_rotation.map(|s| s.to_degrees() * 1e3),
                    roll_pitch_heading_deg: o.roll_pitch_heading.map(|a| a.map(f64::to_degrees)),
                })
                .collect(),
            largest_residuals: largest_residuals(net, result),
            num_points_with_sigma: sig.len(),
            point_sigma_rms_m: (!sig.is_empty()).then(|| rms3(sig.iter().copied())),
            check_points: check_points
                .iter()
                .map(|c| CheckPointDocument {
                    id: c.id,
                    dx_m: c.delta[0],
                    dy_m: c.delta[1],
                    dz_m: c.delta[2],
                })
                .collect(),
            check_point_rms_m: check_rms,
            check_point_rms_length_m: check_rms_length,
            num_ins_observations: net.ins_observations.len(),
            seconds,
            system: system.map(SystemCalibrationDocument::new),
            points_in_crs: None,
            reliability: reliability_document(net, result),
            robust: robust_document(net, result),
            variance_components: None,
            snooping: None,
        }
    }
}

impl CameraDocument {
    /// Camera `k` of the adjusted `net`.
    fn new(net: &Network, result: &AdjustmentResult, k: usize) -> Self {
        let cam = &net.cameras[k];
        let free = &result.estimated_io[k];
        let corr = &result.camera_correlation[k];
        CameraDocument {
            name: cam.name.clone(),
            pixel_mm: cam.pixel_mm,
            io: IoValues::from(&cam.iop),
            sigma: IoValues(result.camera_sigma[k]),
            estimated: free.iter().map(|&i| io::NAMES[i].to_string()).collect(),
            correlation: (0..free.len())
                .map(|a| (0..free.len()).map(|b| corr[(a, b)]).collect())
                .collect(),
            high_correlations: high_io_correlations(result, k)
                .into_iter()
                .map(|(a, b, correlation)| Correlation {
                    a: a.to_string(),
                    b: b.to_string(),
                    correlation,
                })
                .collect(),
        }
    }
}

impl SystemCalibrationDocument {
    /// The document of an estimated system calibration.
    pub fn new(system: &SystemCalibration) -> Self {
        let (att, est) = (&system.attached, &system.estimate);
        let b = &est.boresight;
        let r = b.rot_body_from_cam.to_rotation_matrix().into_inner();
        let delta = system.angles();
        let n = est.names.len();
        SystemCalibrationDocument {
            mounting: Some(att.mounting.name().to_string()),
            mounting_source: att.mounting_source.to_string(),
            boresight_arcsec: [delta.x, delta.y, delta.z].map(|a| a * ARCSEC),
            boresight_arcsec_sigma: est.sigma_rotation.map(|s| s.map(|a| a * ARCSEC)),
            lever_arm_m: b.offset_in_body.into(),
            lever_arm_m_sigma: est.sigma_offset,
            time_offset_s: b.time_offset,
            time_offset_s_sigma: est.sigma_time_offset,
            rot_body_from_cam: Some(std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)]))),
            boresight_correlation: CorrelationMatrix {
                names: est.names.iter().map(|s| s.to_string()).collect(),
                matrix: (0..n)
                    .map(|i| (0..n).map(|j| est.correlation[(i, j)]).collect())
                    .collect(),
            },
            boresight_warnings: est.warnings.clone(),
            io_boresight_correlations: est
                .io_correlation
                .iter()
                .map(|(a, b, r)| Correlation {
                    a: a.clone(),
                    b: b.clone(),
                    correlation: *r,
                })
                .collect(),
            gnss_ins_input: att.poses.description.clone(),
            map_origin_deg_m: att
                .poses
                .origin
                .map(|o| [o.lat.to_degrees(), o.lon.to_degrees(), o.height]),
            dg_check_points: system
                .dg
                .iter()
                .zip(DG_STAGES)
                .map(|((label, c), stage)| {
                    (
                        stage.to_string(),
                        DgCheckPoints {
                            label: label.to_string(),
                            rms_m: c.rms,
                            rms_length_m: c.rms_length,
                        },
                    )
                })
                .collect(),
        }
    }
}

/// RMS per axis of 3-vectors (`sqrt(Σ v_a² / n)`).
fn rms3(values: impl Iterator<Item = [f64; 3]>) -> [f64; 3] {
    let (mut sum, mut n) = ([0.0; 3], 0usize);
    for v in values {
        for a in 0..3 {
            sum[a] += v[a] * v[a];
        }
        n += 1;
    }
    sum.map(|s| (s / n.max(1) as f64).sqrt())
}

/// RMS of the finite image residuals: per axis in px, and per coordinate in µm.
fn residual_rms(net: &Network, result: &AdjustmentResult) -> ([f64; 2], f64) {
    let (mut sx, mut sy, mut s_um, mut n) = (0.0, 0.0, 0.0, 0usize);
    for (o, r) in net.observations.iter().zip(&result.residuals_mm) {
        if !(r[0].is_finite() && r[1].is_finite()) {
            continue;
        }
        let pitch = net.cameras[net.images[o.image].camera].pixel_mm;
        sx += (r[0] / pitch[0]).powi(2);
        sy += (r[1] / pitch[1]).powi(2);
        s_um += (r[0] * 1e3).powi(2) + (r[1] * 1e3).powi(2);
        n += 1;
    }
    let n = n.max(1) as f64;
    (
        [(sx / n).sqrt(), (sy / n).sqrt()],
        (s_um / (2.0 * n)).sqrt(),
    )
}

/// The largest image residuals by `|v| / σ` (ties by observation order), as DBAT's top list.
fn largest_residuals(net: &Network, result: &AdjustmentResult) -> Vec<ResidualDocument> {
    let mut all: Vec<_> = image_residuals(net, result)
        .into_iter()
        .enumerate()
        .filter(|(_, r)| r.normalised.is_finite())
        .collect();
    all.sort_by(|(i, a), (j, b)| b.normalised.total_cmp(&a.normalised).then(i.cmp(j)));
    all.into_iter()
        .take(LARGEST_RESIDUALS)
        .map(|(_, r)| ResidualDocument {
            image: r.image,
            point: r.point,
            vx_px: r.v_px[0],
            vy_px: r.v_px[1],
            normalised: r.normalised,
            w: r.w,
            redundancy: r.redundancy,
        })
        .collect()
}

/// The robust loss and its weights, when the network has one.
fn robust_document(net: &Network, result: &AdjustmentResult) -> Option<RobustDocument> {
    let (loss, scale) = match net.image_loss {
        RobustLoss::Trivial => return None,
        RobustLoss::Huber(a) => ("huber", a),
        RobustLoss::Cauchy(a) => ("cauchy", a),
    };
    Some(RobustDocument {
        loss: loss.to_string(),
        scale,
        min_weight: result.image_weights.iter().copied().fold(1.0, f64::min),
        num_below_half: result.image_weights.iter().filter(|&&w| w < 0.5).count(),
    })
}

/// The reliability summary of `result` (None when it has no figures).
fn reliability_document(net: &Network, result: &AdjustmentResult) -> Option<ReliabilityDocument> {
    if result.reliability.is_empty() {
        return None;
    }
    let (alpha, power) = RELIABILITY_DELTA0;
    let critical = critical_w(alpha);
    let tau = critical_tau(alpha, result.redundancy);
    let figures = || result.reliability.iter().map(|r| &r.figures);
    let image = || {
        result
            .reliability
            .iter()
            .filter(|r| matches!(r.observed, Observed::ImagePoint(_)))
    };
    let worst = orient_calib::snooping::worst(&result.reliability);
    let pitch = |r: &ObservationReliability| match r.observed {
        Observed::ImagePoint(k) => {
            let cam = net.images[net.observations[k].image].camera;
            net.cameras[cam].pixel_mm[r.figures.component.min(1)]
        }
        _ => 1.0,
    };
    Some(ReliabilityDocument {
        alpha,
        power,
        critical_w: critical,
        delta0: non_centrality(alpha, power),
        redundancy_sum: figures().map(|f| f.redundancy).sum(),
        min_image_redundancy: image().map(|r| r.figures.redundancy).reduce(f64::min),
        num_not_testable: figures().filter(|f| !f.w.is_finite()).count(),
        num_failing: figures().filter(|f| f.w.abs() > critical).count(),
        critical_tau: tau,
        num_failing_tau: figures()
            .filter(|f| f.w.abs() / result.sigma0 > tau)
            .count(),
        largest_w: worst.map(|r| r.figures.w.abs()),
        largest_w_observation: worst.map(|r| orient_calib::snooping::label(net, r)),
        max_image_mdb_px: image()
            .filter(|r| r.figures.mdb.is_finite())
            .map(|r| r.figures.mdb / pitch(r))
            .reduce(f64::max),
    })
}

impl SnoopingDocument {
    /// The document of `report` on the adjusted `net`.
    pub fn new(report: &SnoopReport, net: &Network) -> Self {
        SnoopingDocument {
            test: report.options.test.name().to_string(),
            alpha: report.options.alpha,
            power: report.options.power,
            critical_w: report.critical_w,
            delta0: report.delta0,
            max_rejections: report.max_rejections,
            stopped_at_limit: report.stopped_at_limit,
            rejected: report
                .rejected
                .iter()
                .map(|r| RejectionDocument {
                    round: r.round,
                    kind: r.kind.to_string(),
                    image: r.image.clone(),
                    point: r.point,
                    component: r.component.to_string(),
                    w: r.w,
                    statistic: r.statistic,
                    critical: r.critical,
                    redundancy: r.redundancy,
                    mdb: r.mdb,
                    mdb_unit: r.mdb_unit.to_string(),
                    bnr: r.bnr,
                    last_ray_image: r.last_ray_image.clone(),
                })
                .collect(),
            rejected_by_point: report
                .by_point(net)
                .into_iter()
                .map(
                    |(point, rejected_rays, rays, control)| PointRejectionsDocument {
                        point,
                        rejected_rays,
                        rays,
                        control,
                        suspect_control: control
                            && SnoopReport::suspect_control(rejected_rays, rays),
                    },
                )
                .collect(),
            largest_remaining: report.largest_remaining.as_ref().map(|w| w.0),
            largest_remaining_critical: report.largest_remaining.as_ref().map(|w| w.1),
            largest_remaining_observation: report.largest_remaining.as_ref().map(|w| w.2.clone()),
        }
    }
}
