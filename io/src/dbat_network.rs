//! A DBAT script project as an `orient_ba` [`Network`]: cameras with the parameters the
//! script estimates, images, object points (control fixed or weighted, check points kept
//! apart), image observations in the sensor frame.
//!
//! Conventions (see `orient_ba::models::camera`): DBAT's image points are pixels from the
//! top-left corner, y down; the sensor frame is those pixels times the pixel pitch
//! (`pitch_y = sensor height / image height`, `pitch_x` from the sensor width, or equal to
//! `pitch_y` when the width is `auto`). σ in pixels becomes σ in mm with `pitch_y`. The
//! principal point starts at the given `pp` or the sensor centre; c at `cc` or the focal
//! length.
//!
//! Which IO parameters are estimated follows `set_bundle_estimate_params` (`io`: `all` plus
//! per-parameter overrides `cc`, `pp`, `K`, `P`, `aspect`, `skew`) and the camera's `nK`, `nP`
//! and `model`: the x-aspect (our B1) exists in DBAT model 3 only; skew (B2) when asked.

use std::collections::BTreeMap;

use nalgebra::{Point3, UnitQuaternion};
use orient_ba::models::camera::{io, Affinity};
use orient_ba::models::network::{Camera, Image, Network, ObjectPoint, Observation, PointKind};

use crate::dbat::{
    AutoOr, CameraConstant, DbatScript, OperationKind, ParamSetting, PrincipalPoint,
};
use crate::error::IoError;

/// The network of a script and the check points (id → coordinates) left out of it.
pub struct DbatNetwork {
    pub network: Network,
    pub check_points: BTreeMap<u64, [f64; 3]>,
    /// Image id → index in `network.images`.
    pub image_index: BTreeMap<u64, usize>,
}

fn invalid(script: &DbatScript, field: &str, message: String) -> IoError {
    IoError::Invalid {
        file: script.path.display().to_string(),
        field: field.to_string(),
        message,
    }
}

fn truthy(v: &str) -> Option<bool> {
    match v.trim() {
        "true" | "yes" | "1" | "on" => Some(true),
        "false" | "no" | "0" | "off" => Some(false),
        _ => None,
    }
}

impl DbatScript {
    /// The script as a [`Network`] (see the module doc). Errors name the XML and the field.
    pub fn to_network(&self) -> Result<DbatNetwork, IoError> {
        if self.cameras.len() != 1 {
            return Err(invalid(
                self,
                "input/cameras",
                format!(
                    "{} cameras; one camera per project is supported",
                    self.cameras.len()
                ),
            ));
        }
        let cam = &self.cameras[0];
        let [width_px, height_px] = cam.image_size_px.ok_or_else(|| {
            invalid(
                self,
                "input/cameras/camera/image",
                "the image size is missing".into(),
            )
        })?;
        let sensor = cam.sensor.ok_or_else(|| {
            invalid(
                self,
                "input/cameras/camera/sensor",
                "the sensor size is missing".into(),
            )
        })?;
        if sensor.height.is_nan() || sensor.height <= 0.0 || width_px == 0 || height_px == 0 {
            return Err(invalid(
                self,
                "input/cameras/camera/sensor",
                format!(
                    "sensor height {} mm and image {width_px}×{height_px} px must be > 0",
                    sensor.height
                ),
            ));
        }
        let pitch_y = sensor.height / f64::from(height_px);
        let pitch_x = match sensor.width {
            AutoOr::Auto => match cam.aspect {
                Some(AutoOr::Value(a)) => pitch_y * a,
                _ => pitch_y,
            },
            AutoOr::Value(w) => w / f64::from(width_px),
        };
        let focal = cam.focal.unwrap_or(f64::NAN);
        let c = match cam.cc {
            Some(CameraConstant::Value(v)) => v,
            _ => focal,
        };
        if c.is_nan() || c <= 0.0 {
            return Err(invalid(
                self,
                "input/cameras/camera/focal",
                "no focal length or camera constant".into(),
            ));
        }
        let (xp, yp) = match cam.pp {
            Some(PrincipalPoint::Value([x, y])) => (x, y),
            _ => (
                f64::from(width_px) * pitch_x / 2.0,
                f64::from(height_px) * pitch_y / 2.0,
            ),
        };
        let mut iop = [0.0; io::SIZE];
        iop[io::C] = c;
        iop[io::XP] = xp;
        iop[io::YP] = yp;
        for (k, v) in cam.k.iter().flatten().take(3).enumerate() {
            iop[io::K1 + k] = *v;
        }
        for (k, v) in cam.p.iter().flatten().take(2).enumerate() {
            iop[io::P1 + k] = *v;
        }

        // Estimated parameters.
        let mut estimate = [false; io::SIZE];
        let n_k = cam.n_k.unwrap_or(3).min(3) as usize;
        let n_p = cam.n_p.unwrap_or(2).min(2) as usize;
        let model = cam.model.unwrap_or(3);
        let settings = self.operations.iter().rev().find_map(|op| match &op.kind {
            OperationKind::SetBundleEstimateParams(groups) => groups.io.clone(),
            _ => None,
        });
        let all = match &settings {
            Some(ParamSetting::Value(v)) => truthy(v).unwrap_or(false),
            Some(s @ ParamSetting::Map(_)) => s.get("all").and_then(truthy).unwrap_or(false),
            None => false,
        };
        let flag = |key: &str, default: bool| {
            settings
                .as_ref()
                .and_then(|s| s.get(key))
                .and_then(truthy)
                .unwrap_or(default)
        };
        estimate[io::C] = flag("cc", all);
        estimate[io::XP] = flag("pp", all);
        estimate[io::YP] = flag("pp", all);
        let k_on = flag("K", all);
        for k in 0..n_k {
            estimate[io::K1 + k] = k_on;
        }
        let p_on = flag("P", all);
        for k in 0..n_p {
            estimate[io::P1 + k] = p_on;
        }
        estimate[io::B1] = model == 3 && flag("aspect", all);
        estimate[io::B2] = flag("skew", false);

        let mut network = Network {
            cameras: vec![Camera {
                name: cam.name.clone().unwrap_or_else(|| "camera".into()),
                iop,
                estimate,
                pixel_mm: [pitch_x, pitch_y],
                affinity: if model == 3 {
                    Affinity::ScaleBeforeDistortion
                } else {
                    Affinity::Additive
                },
            }],
            ..Network::default()
        };
        let mut image_index = BTreeMap::new();
        for im in &self.images {
            if image_index.insert(im.id, network.images.len()).is_some() {
                return Err(invalid(
                    self,
                    "images",
                    format!("image id {} appears twice", im.id),
                ));
            }
            network.images.push(Image {
                name: im.label.clone(),
                camera: 0,
                rot_cam_from_map: UnitQuaternion::identity(),
                centre_in_map: Point3::origin(),
            });
        }
        let check_points: BTreeMap<u64, [f64; 3]> =
            self.check_points.iter().map(|p| (p.id, p.pos)).collect();
        let mut point_index: BTreeMap<u64, usize> = BTreeMap::new();
        for p in &self.control_points {
            let kind = match p.sigma {
                [None, None, None] => PointKind::ControlFixed,
                [Some(x), Some(y), Some(z)] => PointKind::ControlWeighted { sigma: [x, y, z] },
                _ => {
                    return Err(invalid(
                        self,
                        "ctrl_pts",
                        format!("control point {}: σ given for some coordinates only", p.id),
                    ))
                }
            };
            let position = Point3::from(p.pos);
            point_index.insert(p.id, network.points.len());
            network.points.push(ObjectPoint {
                id: p.id,
                position,
                reference: position,
                kind,
            });
        }
        for ip in &self.image_points {
            if check_points.contains_key(&ip.point_id) && !point_index.contains_key(&ip.point_id) {
                continue; // check points are intersected after the adjustment
            }
            let Some(&image) = image_index.get(&ip.image_id) else {
                return Err(IoError::Parse {
                    file: self.sources.get(ip.source).map_or_else(
                        || self.path.display().to_string(),
                        |s| s.path.display().to_string(),
                    ),
                    line: ip.line,
                    field: "im".into(),
                    message: format!("image id {} is not in the images table", ip.image_id),
                });
            };
            let point = *point_index.entry(ip.point_id).or_insert_with(|| {
                network.points.push(ObjectPoint {
                    id: ip.point_id,
                    position: Point3::origin(),
                    reference: Point3::origin(),
                    kind: PointKind::Tie,
                });
                network.points.len() - 1
            });
            let sigma_px = ip.sigma_px[0]
                .or(ip.sigma_px[1])
                .ok_or_else(|| IoError::Parse {
                    file: self.sources.get(ip.source).map_or_else(
                        || self.path.display().to_string(),
                        |s| s.path.display().to_string(),
                    ),
                    line: ip.line,
                    field: "sxy".into(),
                    message: "no σ for this image point (no sxy column or attribute)".into(),
                })?;
            network.observations.push(Observation {
                image,
                point,
                sensor_mm: [ip.x_px * pitch_x, ip.y_px * pitch_y],
                sigma_mm: sigma_px * pitch_y,
            });
        }
        Ok(DbatNetwork {
            network,
            check_points,
            image_index,
        })
    }
}
