//! The tables of an adjusted network that `orient adjust --out` and `orient calibrate --out`
//! write (`orient_io::output_dir`): per image the adjusted exterior orientation with angles,
//! per object point the adjusted position with σ, per observation the image residual.
//!
//! Conventions (the files' headers repeat them):
//!
//! * Positions in the map frame of the adjustment (metres; a local ENU tangent plane for a
//!   GNSS/INS project).
//! * ω φ κ: `rot_map_from_cam = R_x(ω) R_y(φ) R_z(κ)` (seed eq. 12,
//!   [`orient_ins::rot_from_omega_phi_kappa`]); the camera frame is x right, y up in the image, z
//!   towards the viewer (the camera looks along −z). The same angles `orient adjust --eop FILE
//!   --angles omega-phi-kappa` reads.
//! * σ of the rotation: the σ of the small rotation `δ` of `rot_cam_from_map · Exp(δ)`, i.e.
//!   about the map axes x, y, z (rad) — for a near-nadir image about the axes of ω, φ, κ.
//! * Roll, pitch, heading (only with GNSS/INS and a geodetic map origin): the IMU body attitude
//!   `C_b^n` (seed eq. 3, [`orient_ins::roll_pitch_heading_from_rot_nav_from_body`]) implied by
//!   the adjusted camera orientation and the adjusted boresight:
//!   `C_b^n = R_ned_from_enu(x) · rot_map_from_cam · rot_body_from_camᵀ`, with the convergence of
//!   the verticals at the projection centre `x` (NED of the centre, not of the map origin).
//! * Residuals: the backward image residual of [`orient_ba::models::camera::ImagePoint`]
//!   (corrected measured point − projected point, image frame x right, y up), mm and px (mm /
//!   the pixel pitch), and `|v| / σ` with the observation's a-priori σ.

use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector6};
use orient_ba::models::gnss_ins::InsPose;
use orient_ba::models::network::{AdjustmentResult, Network, Observed, PointKind};
use orient_ba::models::sensor_orientation::BoresightEstimate;
use orient_ba::Residual;
use orient_ins::{
    omega_phi_kappa_from_rot, roll_pitch_heading_from_rot_nav_from_body, Ellipsoid, LocalFrame,
};

use crate::sensor_orientation::SystemCalibration;

/// The adjusted exterior orientation of one image.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageOrientation {
    pub image: String,
    /// Projection centre in the map frame (m) and its σ per axis (m).
    pub centre_in_map: Point3<f64>,
    pub sigma_centre_m: [f64; 3],
    /// `rot_map_from_cam` and its ω, φ, κ (rad; module doc).
    pub rot_map_from_cam: Matrix3<f64>,
    pub omega_phi_kappa: [f64; 3],
    /// σ of the rotation about the map axes (rad; module doc).
    pub sigma_rotation: [f64; 3],
    /// The IMU body's roll, pitch, heading (rad; module doc); `None` without GNSS/INS or
    /// without a geodetic map origin.
    pub roll_pitch_heading: Option<[f64; 3]>,
}

/// One adjusted object point.
#[derive(Debug, Clone, PartialEq)]
pub struct AdjustedPoint {
    pub id: u64,
    /// `tie`, `control` or `check`.
    pub kind: &'static str,
    /// Map frame (m).
    pub position: Point3<f64>,
    /// σ per map axis (m); `None` for a fixed point, or a check point intersected after the
    /// adjustment.
    pub sigma: Option<[f64; 3]>,
}

/// The residual of one image observation (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct ImageResidual {
    pub image: String,
    pub point: u64,
    /// `[vx, vy]` (mm, image frame x right, y up).
    pub v_mm: [f64; 2],
    /// `[vx, vy]` (px: mm divided by the camera's pixel pitch).
    pub v_px: [f64; 2],
    /// `|v| / σ` (σ the observation's a-priori σ).
    pub normalised: f64,
    /// Baarda's normalised residual `w` of x and y (`v / (σ √r)`, standard normal for a good
    /// observation; [`orient_ba::reliability`]); `None` where not testable or not computed.
    pub w: [Option<f64>; 2],
    /// Redundancy numbers `r` of x and y (0: not controlled by other observations, 1: fully).
    pub redundancy: [Option<f64>; 2],
    /// Minimal detectable bias of x and y (px; α 0.1 %, β 80 %).
    pub mdb_px: [Option<f64>; 2],
    /// The weight of the robust loss at the solution (1 without one).
    pub weight: f64,
}

/// The orientation of every image of the adjusted `net` (module doc); `system` gives the
/// boresight and the map origin for roll, pitch, heading.
pub fn image_orientations(
    net: &Network,
    result: &AdjustmentResult,
    system: Option<&SystemCalibration>,
) -> Vec<ImageOrientation> {
    let body = system.and_then(|s| {
        let origin = s.attached.poses.origin?;
        let frame = LocalFrame::new(Ellipsoid::WGS84, origin);
        let rot_cam_from_body = s
            .estimate
            .boresight
            .rot_body_from_cam
            .to_rotation_matrix()
            .into_inner()
            .transpose();
        Some((frame, rot_cam_from_body))
    });
    net.images
        .iter()
        .enumerate()
        .map(|(k, im)| {
            let rot_map_from_cam = im
                .rot_cam_from_map
                .to_rotation_matrix()
                .into_inner()
                .transpose();
            let (omega, phi, kappa) = omega_phi_kappa_from_rot(&rot_map_from_cam);
            let (sigma_rotation, sigma_centre_m) = result.image_sigma[k];
            let roll_pitch_heading = body.as_ref().map(|(frame, rot_cam_from_body)| {
                let g = frame.enu_to_geodetic(&im.centre_in_map);
                let rot_nav_from_body = frame.rot_enu_from_ned_at(&g).transpose()
                    * rot_map_from_cam
                    * rot_cam_from_body;
                let (r, p, h) = roll_pitch_heading_from_rot_nav_from_body(&rot_nav_from_body);
                [r, p, h]
            });
            ImageOrientation {
                image: im.name.clone(),
                centre_in_map: im.centre_in_map,
                sigma_centre_m,
                rot_map_from_cam,
                omega_phi_kappa: [omega, phi, kappa],
                sigma_rotation,
                roll_pitch_heading,
            }
        })
        .collect()
}

/// The object points of the adjusted `net` with σ, then the check points of `labelled` (the
/// `(id, "control" | "check", map position)` of [`crate::project::ProjectAdjustment::points`])
/// that are not in `net` (intersected after the adjustment, without σ). A point of `net`
/// labelled `check` in `labelled` (adjusted as a tie point) is written as `check`.
pub fn adjusted_points(
    net: &Network,
    result: &AdjustmentResult,
    labelled: &[(u64, &'static str, Point3<f64>)],
) -> Vec<AdjustedPoint> {
    let is_check = |id: u64| labelled.iter().any(|&(i, k, _)| i == id && k == "check");
    let mut out: Vec<AdjustedPoint> = net
        .points
        .iter()
        .zip(&result.point_sigma)
        .map(|(p, sigma)| AdjustedPoint {
            id: p.id,
            kind: match p.kind {
                _ if is_check(p.id) => "check",
                PointKind::ControlFixed | PointKind::ControlWeighted { .. } => "control",
                PointKind::Tie | PointKind::Datum { .. } => "tie",
            },
            position: p.position,
            sigma: *sigma,
        })
        .collect();
    for &(id, kind, position) in labelled {
        if kind == "check" && !net.points.iter().any(|p| p.id == id) {
            out.push(AdjustedPoint {
                id,
                kind,
                position,
                sigma: None,
            });
        }
    }
    out
}

/// The residual of every image observation of the adjusted `net` (module doc).
pub fn image_residuals(net: &Network, result: &AdjustmentResult) -> Vec<ImageResidual> {
    let mut tests = vec![[None; 2]; net.observations.len()];
    for r in &result.reliability {
        if let (Observed::ImagePoint(k), c @ 0..=1) = (r.observed, r.figures.component) {
            if let Some(t) = tests.get_mut(k) {
                t[c] = Some(r.figures);
            }
        }
    }
    net.observations
        .iter()
        .zip(&result.residuals_mm)
        .zip(&tests)
        .enumerate()
        .map(|(k, ((o, v), t))| {
            let image = &net.images[o.image];
            let pitch = net.cameras[image.camera].pixel_mm;
            let testable = |c: usize| t[c].filter(|f| f.w.is_finite());
            ImageResidual {
                image: image.name.clone(),
                point: net.points[o.point].id,
                v_mm: *v,
                v_px: [v[0] / pitch[0], v[1] / pitch[1]],
                normalised: v[0].hypot(v[1]) / o.sigma_mm,
                w: [0, 1].map(|c| testable(c).map(|f| f.w)),
                redundancy: [0, 1].map(|c| t[c].map(|f| f.redundancy)),
                mdb_px: [0, 1].map(|c| testable(c).map(|f| f.mdb / pitch[c])),
                weight: result.image_weights.get(k).copied().unwrap_or(1.0),
            }
        })
        .collect()
}

/// The residual of one GPS/INS exterior-orientation observation at the adjusted values.
#[derive(Debug, Clone, PartialEq)]
pub struct InsResidual {
    pub image: String,
    /// The observation's strip ([`orient_ba::models::sensor_orientation::InsObservation::strip`]).
    pub strip: Option<usize>,
    /// `r_pos = X0 − (p(dt) + s + R_mb(dt)·o)` (m, map axes; [`InsPose`]).
    pub position_m: [f64; 3],
    /// `r_att = Log(R_mb(dt)ᵀ R_mc R_bcᵀ)` (rad, about the body axes; [`InsPose`]).
    pub attitude_rad: [f64; 3],
    /// `|W r|` with `W` the observation's square-root information (unitless).
    pub normalised: f64,
}

/// The residual of every GPS/INS observation of the adjusted `net` with the adjusted
/// boresight, offset, time offset and strip shifts of `estimate` ([`InsPose`]'s formula,
/// evaluated by the residual itself). An observation that cannot be evaluated (an image index
/// out of range, a non-finite value) is left out.
pub fn ins_residuals(net: &Network, estimate: &BoresightEstimate) -> Vec<InsResidual> {
    let b = &estimate.boresight;
    let quat = |q: &UnitQuaternion<f64>| [q.w, q.i, q.j, q.k];
    let bore = quat(&b.rot_body_from_cam);
    let offset: [f64; 3] = b.offset_in_body.into();
    net.ins_observations
        .iter()
        .filter_map(|o| {
            let image = net.images.get(o.image)?;
            let shift = o
                .strip
                .and_then(|s| estimate.strip_shifts.iter().find(|e| e.strip == s))
                .map_or([0.0; 3], |e| e.shift);
            let rot = quat(&image.rot_cam_from_map);
            let centre: [f64; 3] = image.centre_in_map.coords.into();
            let params: [&[f64]; 6] = [&rot, &centre, &bore, &offset, &[b.time_offset], &shift];
            let mut r = [0.0; 6];
            o.pose.evaluate(&params, &mut r, None).ok()?;
            let w = InsPose::sqrt_information(&o.covariance).ok()?;
            Some(InsResidual {
                image: image.name.clone(),
                strip: o.strip,
                position_m: [r[0], r[1], r[2]],
                attitude_rad: [r[3], r[4], r[5]],
                normalised: (w * Vector6::from(r)).norm(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix6, Vector3};
    use orient_ba::models::network::Image;
    use orient_ba::models::sensor_orientation::{Boresight, InsObservation, StripShiftEstimate};

    /// A GPS/INS pose made from the image pose, the boresight, the offset and the strip shift
    /// has a zero residual; moving the image centre by 0.1 m in X gives r_pos = (0.1, 0, 0) and
    /// `|W r|` = 0.1 m / σ.
    #[test]
    fn ins_residuals_are_the_pose_residual_at_the_adjusted_values() {
        let rot_cam_from_map = UnitQuaternion::from_euler_angles(3.1, 0.02, 0.7);
        let rot_body_from_cam = UnitQuaternion::from_euler_angles(0.01, -0.02, 1.5);
        let offset = Vector3::new(0.1, 0.2, 0.3);
        let shift = [0.05, -0.02, 0.1];
        let centre = Point3::new(10.0, 20.0, 300.0);
        let rot_map_from_body = rot_cam_from_map.inverse() * rot_body_from_cam.inverse();
        let pos = centre.coords - Vector3::from(shift) - rot_map_from_body * offset;
        let sigma_m = 0.02;
        let mut covariance = Matrix6::from_diagonal_element(1e-8);
        for k in 0..3 {
            covariance[(k, k)] = sigma_m * sigma_m;
        }
        let mut net = Network {
            images: vec![Image {
                name: "im0".into(),
                camera: 0,
                rot_cam_from_map,
                centre_in_map: centre,
            }],
            ins_observations: vec![InsObservation {
                image: 0,
                strip: Some(1),
                pose: InsPose {
                    pos_ins_in_map: pos,
                    rot_map_from_body,
                    vel_in_map: Vector3::new(70.0, 0.0, 0.0),
                    rate_in_body: Vector3::zeros(),
                },
                covariance,
            }],
            ..Network::default()
        };
        let estimate = BoresightEstimate {
            boresight: Boresight {
                rot_body_from_cam,
                offset_in_body: offset,
                time_offset: 0.0,
                estimate_rotation: true,
                estimate_offset: false,
                estimate_time_offset: false,
                rotation_prior: None,
                offset_prior: None,
                time_offset_prior: None,
                estimate_strip_shifts: true,
                strip_shift_prior_sigma: None,
            },
            sigma_rotation: None,
            sigma_rotation_total: None,
            sigma_offset: None,
            sigma_time_offset: None,
            correlation: nalgebra::DMatrix::zeros(0, 0),
            names: Vec::new(),
            warnings: Vec::new(),
            io_correlation: Vec::new(),
            strip_shifts: vec![StripShiftEstimate {
                strip: 1,
                shift,
                sigma: None,
            }],
        };
        let r = ins_residuals(&net, &estimate);
        assert_eq!(r.len(), 1);
        assert_eq!((r[0].image.as_str(), r[0].strip), ("im0", Some(1)));
        for v in r[0].position_m.iter().chain(&r[0].attitude_rad) {
            assert!(v.abs() < 1e-9, "{r:?}");
        }
        net.images[0].centre_in_map.x += 0.1;
        let r = ins_residuals(&net, &estimate);
        assert!((r[0].position_m[0] - 0.1).abs() < 1e-9);
        assert!(r[0].position_m[1].abs() < 1e-9 && r[0].attitude_rad[2].abs() < 1e-9);
        assert!((r[0].normalised - 0.1 / sigma_m).abs() < 1e-6);
    }
}
