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
//!
//! # Check points
//!
//! Check points (`<check_pts>`) are not in [`DbatNetwork::network`]: their image observations
//! are returned apart in [`DbatNetwork::check_observations`], whose `point` is the index of the
//! check point in [`DbatNetwork::check_point_ids`] (ascending id, the order of
//! [`DbatNetwork::check_points`]). After an adjustment `orient_calib::evaluate_check_points`
//! intersects them from the adjusted orientations.
//!
//! DBAT itself does not leave them out: it adjusts them as free tie points (no prior) and
//! compares their estimates with the reference afterwards. In `script/sxb/result/report.txt`
//! the 2392 image observations are all 1196 image points of both files, including the seven
//! of the check points 351 and 410, and the 1143 object-point unknowns are 381 points =
//! 14 control + 2 check + 365 tie points. [`DbatNetwork::network_with_check_points`] builds
//! that network (redundancy 1261 in sxb instead of 1253 without the check points).

use std::collections::BTreeMap;

use nalgebra::{Point3, UnitQuaternion};
use orient_ba::models::camera::{io, Affinity, InteriorOrientation};
use orient_ba::models::network::{
    Camera, CentrePrior, Image, Network, ObjectPoint, Observation, PointKind,
};

use crate::dbat::{
    AutoOr, CameraConstant, DbatScript, OperationKind, ParamSetting, PrincipalPoint,
};
use crate::error::IoError;

/// The network of a script and the check points (id → coordinates) left out of it.
pub struct DbatNetwork {
    pub network: Network,
    /// The camera's image size (columns, rows; px).
    pub image_size_px: [u32; 2],
    pub check_points: BTreeMap<u64, [f64; 3]>,
    /// The image observations of the check points, not in `network.observations`: `image` is
    /// an index in `network.images`, `point` an index in [`DbatNetwork::check_point_ids`]
    /// (not in `network.points`); sensor mm and σ as for the network's observations.
    pub check_observations: Vec<Observation>,
    /// Image id → index in `network.images`.
    pub image_index: BTreeMap<u64, usize>,
}

impl DbatNetwork {
    /// The check point ids in index order (ascending, as `check_points`): the `point` of a
    /// check observation `o` is the check point `check_point_ids()[o.point]`.
    pub fn check_point_ids(&self) -> Vec<u64> {
        self.check_points.keys().copied().collect()
    }

    /// The check points in index order, for `orient_calib::evaluate_check_points`.
    pub fn check_point_list(&self) -> Vec<orient_calib::CheckPoint> {
        self.check_points
            .iter()
            .map(|(&id, &pos)| orient_calib::CheckPoint {
                id,
                reference: Point3::from(pos),
            })
            .collect()
    }

    /// The network as DBAT adjusts it: every check point with ≥ 2 observations added as a
    /// free tie point (position at the origin until initialised, `reference` = its check
    /// coordinates, which the adjustment does not use) with its observations. Returns the
    /// network and, per check point (index order), its index in `network.points` (`None`
    /// for a check point seen by fewer than 2 images: a tie point with one ray is not
    /// determined; `orient_calib::evaluate_check_points` names it).
    /// ([`orient_calib::project::with_check_points`]).
    pub fn network_with_check_points(&self) -> (Network, Vec<Option<usize>>) {
        orient_calib::project::with_check_points(
            &self.network,
            &self.check_point_list(),
            &self.check_observations,
        )
    }
}

fn invalid(script: &DbatScript, field: &str, message: String) -> IoError {
    IoError::Invalid {
        file: script.path.display().to_string(),
        field: field.to_string(),
        message,
    }
}

/// The geometry of a DBAT `<camera>` of `file`: the pixel pitch (mm, x and y, from the sensor
/// and image size, `auto` width by the aspect), the IO ([`io`] order, mm; `cc` = `focal` unless
/// given, `pp` the sensor centre unless given, K1–K3 and P1, P2 as written, B1 = B2 = 0), the
/// affinity form (model 3: [`Affinity::ScaleBeforeDistortion`]) and the image size (px).
/// Errors name `file` and the field `camera/…`.
pub fn camera_geometry(cam: &crate::dbat::Camera, file: &str) -> Result<CameraGeometry, IoError> {
    let [width_px, height_px] = cam
        .image_size_px
        .ok_or_else(|| invalid_in(file, "camera/image", "the image size is missing".into()))?;
    let sensor = cam
        .sensor
        .ok_or_else(|| invalid_in(file, "camera/sensor", "the sensor size is missing".into()))?;
    if sensor.height.is_nan() || sensor.height <= 0.0 || width_px == 0 || height_px == 0 {
        return Err(invalid_in(
            file,
            "camera/sensor",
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
        return Err(invalid_in(
            file,
            "camera/focal",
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
    let mut iop = InteriorOrientation::from([0.0; io::SIZE]);
    iop[io::C] = c;
    iop[io::XP] = xp;
    iop[io::YP] = yp;
    for (k, v) in cam.k.iter().flatten().take(3).enumerate() {
        iop[io::K1 + k] = *v;
    }
    for (k, v) in cam.p.iter().flatten().take(2).enumerate() {
        iop[io::P1 + k] = *v;
    }
    Ok(CameraGeometry {
        pixel_mm: [pitch_x, pitch_y],
        iop,
        affinity: if cam.model.unwrap_or(3) == 3 {
            Affinity::ScaleBeforeDistortion
        } else {
            Affinity::Additive
        },
        image_size_px: [width_px, height_px],
    })
}

/// What [`camera_geometry`] reads from a DBAT camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraGeometry {
    pub pixel_mm: [f64; 2],
    pub iop: InteriorOrientation,
    pub affinity: Affinity,
    pub image_size_px: [u32; 2],
}

fn invalid_in(file: &str, field: &str, message: String) -> IoError {
    IoError::Invalid {
        file: file.to_string(),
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

/// How far outside the camera's frame an image point may lie, as a fraction of the frame's
/// side (a measurement there is a wrong number, not a point).
pub const FRAME_MARGIN: f64 = 0.05;

impl DbatScript {
    /// The file a table record came from (`source` of the record), for errors: the table's
    /// file, or the script when the record is inline.
    pub(crate) fn source_file(&self, source: usize) -> String {
        self.sources.get(source).map_or_else(
            || self.path.display().to_string(),
            |s| s.path.display().to_string(),
        )
    }

    /// The script as a [`Network`] (see the module doc). Errors name the XML and the field; an
    /// image point outside the camera's frame (beyond [`FRAME_MARGIN`]) is an error naming its
    /// file, line and coordinate.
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
        let geometry =
            camera_geometry(cam, &self.path.display().to_string()).map_err(|e| match e {
                IoError::Invalid { field, message, .. } => {
                    invalid(self, &format!("input/cameras/{field}"), message)
                }
                e => e,
            })?;
        let [pitch_x, pitch_y] = geometry.pixel_mm;
        let iop = geometry.iop;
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
                affinity: geometry.affinity,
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
        let check_index: BTreeMap<u64, usize> = check_points
            .keys()
            .enumerate()
            .map(|(k, &id)| (id, k))
            .collect();
        let mut check_observations = Vec::new();
        for ip in &self.image_points {
            let Some(&image) = image_index.get(&ip.image_id) else {
                return Err(IoError::Parse {
                    file: self.source_file(ip.source),
                    line: ip.line,
                    field: "im".into(),
                    message: format!("image id {} is not in the images table", ip.image_id),
                });
            };
            let sigma_px = ip.sigma_px[0]
                .or(ip.sigma_px[1])
                .ok_or_else(|| IoError::Parse {
                    file: self.source_file(ip.source),
                    line: ip.line,
                    field: "sxy".into(),
                    message: "no σ for this image point (no sxy column or attribute)".into(),
                })?;
            for (axis, (value, size)) in [
                (ip.x_px, geometry.image_size_px[0]),
                (ip.y_px, geometry.image_size_px[1]),
            ]
            .into_iter()
            .enumerate()
            {
                let margin = FRAME_MARGIN * f64::from(size);
                if !(-margin..=f64::from(size) + margin).contains(&value) {
                    return Err(IoError::Parse {
                        file: self.source_file(ip.source),
                        line: ip.line,
                        field: ["x", "y"][axis].into(),
                        message: format!(
                            "{value} px is outside the {} × {} px frame of the camera (a margin of \
                             {:.0} % allowed)",
                            geometry.image_size_px[0],
                            geometry.image_size_px[1],
                            100.0 * FRAME_MARGIN
                        ),
                    });
                }
            }
            let sensor_mm = [ip.x_px * pitch_x, ip.y_px * pitch_y];
            let sigma_mm = sigma_px * pitch_y;
            if let (Some(&point), false) = (
                check_index.get(&ip.point_id),
                point_index.contains_key(&ip.point_id),
            ) {
                // Check points are intersected after the adjustment.
                check_observations.push(Observation {
                    image,
                    point,
                    sensor_mm,
                    sigma_mm,
                });
                continue;
            }
            let point = *point_index.entry(ip.point_id).or_insert_with(|| {
                network.points.push(ObjectPoint {
                    id: ip.point_id,
                    position: Point3::origin(),
                    reference: Point3::origin(),
                    kind: PointKind::Tie,
                });
                network.points.len() - 1
            });
            network.observations.push(Observation {
                image,
                point,
                sensor_mm,
                sigma_mm,
            });
        }
        // Prior exterior orientation: camera positions with σ (by image id, or by label).
        for pe in &self.prior_eo {
            let file = self.source_file(pe.source);
            let parse_error = |field: &str, message: String| IoError::Parse {
                file: file.clone(),
                line: pe.line,
                field: field.into(),
                message,
            };
            let image = match (pe.id, &pe.label) {
                (Some(id), _) => image_index.get(&id).copied(),
                (None, Some(label)) => network.images.iter().position(|im| &im.name == label),
                (None, None) => None,
            }
            .ok_or_else(|| {
                parse_error("id", "the prior names no image of the images table".into())
            })?;
            if pe.angles_omega_phi_kappa.is_some() {
                return Err(parse_error(
                    "omega",
                    "priors on the EO angles are not supported yet; give positions only".into(),
                ));
            }
            let Some(centre) = pe.position else { continue };
            let sigma = match pe.sigma_position {
                [Some(x), Some(y), Some(z)] => [x, y, z],
                _ => {
                    return Err(parse_error(
                        "sxyz",
                        "a position prior needs a σ per axis".into(),
                    ))
                }
            };
            network.centre_priors.push(CentrePrior {
                image,
                centre,
                sigma,
            });
        }
        Ok(DbatNetwork {
            image_size_px: geometry.image_size_px,
            network,
            check_points,
            check_observations,
            image_index,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::dbat::read_dbat_script;
    use crate::test_support::shared_file;
    use orient_ba::models::network::PointKind;

    #[test]
    fn sxb_check_observations_are_kept_apart() {
        let Some(path) = shared_file("dbat/script/sxb/sxb.xml") else {
            return;
        };
        let dn = read_dbat_script(&path).unwrap().to_network().unwrap();
        assert_eq!(dn.check_point_ids(), [351, 410]);
        let list = dn.check_point_list();
        assert_eq!(list[1].id, 410);
        assert_eq!(
            list[1].reference.coords.as_slice(),
            [999974.432, 112476.893, 139.72]
        );
        // 351 in images 2–5, 410 in images 1, 4, 5 (markpts.txt, σ 0.5 px = 0.003 mm).
        let rays = |k: usize| {
            dn.check_observations
                .iter()
                .filter(|o| o.point == k)
                .map(|o| o.image)
                .collect::<Vec<_>>()
        };
        assert_eq!(rays(0), [1, 2, 3, 4]);
        assert_eq!(rays(1), [0, 3, 4]);
        assert!(dn
            .check_observations
            .iter()
            .all(|o| (o.sigma_mm - 0.003).abs() < 1e-12));
        let net = &dn.network;
        assert_eq!(net.observations.len(), 1196 - 7);
        assert_eq!(net.points.len(), 14 + 365);
        assert!(!net.points.iter().any(|p| p.id == 351 || p.id == 410));

        let (with, index) = dn.network_with_check_points();
        assert_eq!(with.observations.len(), 1196);
        assert_eq!(with.points.len(), 14 + 365 + 2);
        for (k, id) in [(0, 351), (1, 410)] {
            let p = &with.points[index[k].unwrap()];
            assert_eq!((p.id, p.kind), (id, PointKind::Tie));
            assert_eq!(p.reference, list[k].reference);
        }
        let moved: Vec<_> = with.observations[1196 - 7..]
            .iter()
            .map(|o| o.point)
            .collect();
        assert_eq!(moved.len(), 7);
        assert!(moved
            .iter()
            .all(|&p| p == index[0].unwrap() || p == index[1].unwrap()));
    }
}
