//! The boresight calibration network of one camera of the stereo pair on the range
//! (integrated sensor orientation, seed §6.1, §8.2) and the weighting of its GPS/INS
//! observations.

use nalgebra::{Point3, UnitQuaternion};
use orient_ba::models::camera::{io, Affinity};
use orient_ba::models::network::{
    Camera, Image, Network, ObjectPoint, Observation, PointKind as NetPointKind,
};
use orient_ba::models::sensor_orientation::InsObservation;
use orient_calib::georef::{image_ray, GeorefPose};
use orient_calib::intersect;

use super::{georef_pose, MobileMappingMission, PointKind};

/// The network [`Image`] of a [`GeorefPose`].
fn image_of(name: String, pose: &GeorefPose) -> Image {
    Image {
        name,
        camera: 0,
        rot_cam_from_map: UnitQuaternion::from_matrix(&pose.rot_map_from_cam().transpose()),
        centre_in_map: pose.projection_centre(),
    }
}

/// What the range calibration network of one camera contains.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeSetup {
    /// Scale of the GPS/INS covariance of every image; `None` (default):
    /// [`ins_correlation_scale`]. The smoother's errors are correlated over tens of seconds
    /// while the adjustment takes the images as independent; a scale `k` counts `k`
    /// consecutive exposures as one independent observation of the trajectory. `Some(1.0)`:
    /// the smoother's covariance as it is.
    pub ins_covariance_scale: Option<f64>,
    /// Which boresight parameters are estimated.
    pub estimate_rotation: bool,
    pub estimate_offset: bool,
    pub estimate_time_offset: bool,
}

impl Default for RangeSetup {
    fn default() -> Self {
        Self {
            ins_covariance_scale: None,
            estimate_rotation: true,
            estimate_offset: true,
            estimate_time_offset: true,
        }
    }
}

/// The number of consecutive range exposures that share one smoother error: `max(1, W/Δt)`
/// with the exposure interval `Δt` ([`RangeSpec::exposure_interval`]) and the smoother's
/// averaging window `W = Δt_GNSS · mean(σ_GNSS² / σ_nav²)` — the GNSS white noise (σ per
/// axis, one fix every `Δt_GNSS`) averaged over `W` seconds gives the smoothed position σ,
/// `σ_nav² = σ_GNSS² Δt_GNSS / W`; the mean runs over the three position axes (map E, N, U
/// against GNSS E, N, D) and the range's exposures. With the default mission: `W` ≈ 40 s,
/// the scale ≈ 20.
///
/// [`RangeSpec::exposure_interval`]: super::RangeSpec::exposure_interval
pub fn ins_correlation_scale(m: &MobileMappingMission) -> f64 {
    let g = m.spec.gnss_sigma_ned;
    let gnss_map = [g[1], g[0], g[2]];
    let (mut sum, mut n) = (0.0, 0usize);
    for p in m.passes[0].pairs.clone() {
        if let Some(c) = m.pairs[p].nav_in_map.covariance {
            for (a, sg) in gnss_map.iter().enumerate() {
                if c[(a, a)] > 0.0 {
                    sum += sg * sg / c[(a, a)];
                    n += 1;
                }
            }
        }
    }
    if n == 0 {
        return 1.0;
    }
    let window = m.spec.gnss_interval * sum / n as f64;
    (window / m.spec.range.exposure_interval).max(1.0)
}

/// How a range network relates to its mission.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeBook {
    /// The camera calibrated.
    pub camera: usize,
    /// Per network image, its pair in [`MobileMappingMission::pairs`].
    pub pair_of_image: Vec<usize>,
    /// Per network point, its index in [`MobileMappingMission::points`].
    pub mission_point: Vec<usize>,
    pub num_control: usize,
    pub num_tie: usize,
    /// Tie points dropped because their rays from the initial orientations did not intersect
    /// (parallel rays, e.g. seen only while standing still).
    pub dropped_tie: usize,
}

/// The boresight calibration network of camera `camera` on the range (integrated sensor
/// orientation, seed §6.1, §8.2): the camera's range images with the EOs by direct
/// georeferencing with its [`MobileMappingMission::nominal_boresight`] as initial values; the
/// true IO held (a laboratory calibration); every control target it sees (weighted with
/// [`RangeSpec::control_sigma_m`], at its surveyed coordinates); the road tie points it sees
/// in ≥ 2 images, initialised by intersection (dropped when the rays do not intersect well,
/// e.g. seen only while standing still); a GPS/INS observation per image from the smoothed
/// NavSample (covariance × [`RangeSetup::ins_covariance_scale`], by default
/// [`ins_correlation_scale`]); the boresight rotation, offset and time offset free as `setup`
/// says. The left and right camera are calibrated in separate networks, since a network
/// carries one boresight.
///
/// # Panics
/// When a range NavSample has no covariance (the mission's always have one).
///
/// [`RangeSpec::control_sigma_m`]: super::RangeSpec::control_sigma_m
pub fn range_calibration_network(
    m: &MobileMappingMission,
    camera: usize,
    setup: &RangeSetup,
) -> (Network, RangeBook) {
    let range = &m.passes[0];
    let scale = setup
        .ins_covariance_scale
        .unwrap_or_else(|| ins_correlation_scale(m));
    let mut boresight = m.nominal_boresight(camera);
    boresight.estimate_rotation = setup.estimate_rotation;
    boresight.estimate_offset = setup.estimate_offset;
    boresight.estimate_time_offset = setup.estimate_time_offset;
    let pair_of_image: Vec<usize> = range.pairs.clone().collect();
    let mut image_of_pair = vec![None; m.pairs.len()];
    for (i, &p) in pair_of_image.iter().enumerate() {
        image_of_pair[p] = Some(i);
    }
    let images: Vec<Image> = pair_of_image
        .iter()
        .map(|&p| {
            image_of(
                format!("{}{:04}", m.spec.cameras[camera].name, p),
                &georef_pose(&m.pairs[p].nav_in_map, &boresight),
            )
        })
        .collect();
    let iop = m.iop[camera];
    let sigma_mm = m.spec.image_sigma_mm();
    let mut per_point: Vec<Vec<(usize, [f64; 2])>> = vec![Vec::new(); m.points.len()];
    for o in &m.observations {
        if o.camera != camera {
            continue;
        }
        if let Some(i) = image_of_pair[o.pair] {
            per_point[o.point].push((i, o.sensor_mm));
        }
    }
    let mut net = Network {
        cameras: vec![Camera {
            name: m.spec.cameras[camera].name.clone(),
            iop,
            estimate: [false; io::SIZE],
            pixel_mm: [m.spec.pixel_pitch_mm; 2],
            affinity: Affinity::Additive,
        }],
        images,
        ..Network::default()
    };
    let mut mission_point = Vec::new();
    let (mut num_control, mut num_tie, mut dropped_tie) = (0, 0, 0);
    for (p, mp) in m.points.iter().enumerate() {
        let rays = &per_point[p];
        let (kind, position) = match mp.kind {
            PointKind::Control if !rays.is_empty() => {
                num_control += 1;
                let s = m.spec.range.control_sigma_m;
                (
                    NetPointKind::ControlWeighted { sigma: [s; 3] },
                    Point3::from(mp.surveyed_in_map),
                )
            }
            PointKind::Tie if rays.len() >= 2 => {
                let r: Vec<_> = rays
                    .iter()
                    .map(|&(i, s)| image_ray(&net.cameras[0], &net.images[i], s))
                    .collect();
                match intersect(&r) {
                    Ok(x) if !x.weak && x.behind.is_empty() => {
                        num_tie += 1;
                        (NetPointKind::Tie, x.point_in_map)
                    }
                    _ => {
                        dropped_tie += 1;
                        continue;
                    }
                }
            }
            _ => continue,
        };
        let q = net.points.len();
        for &(i, s) in rays {
            net.observations.push(Observation {
                image: i,
                point: q,
                sensor_mm: s,
                sigma_mm,
            });
        }
        mission_point.push(p);
        net.points.push(ObjectPoint {
            id: u64::from(mp.id),
            position,
            reference: Point3::from(mp.surveyed_in_map),
            kind,
        });
    }
    net.observations.sort_by_key(|o| (o.image, o.point));
    net.ins_observations = pair_of_image
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let nav = &m.pairs[p].nav_in_map;
            let covariance = nav
                .covariance
                .unwrap_or_else(|| panic!("the smoothed NavSample of pair {p} has no covariance"))
                * scale;
            InsObservation::from_sample(i, Some(0), nav, covariance)
        })
        .collect();
    net.boresight = Some(boresight);
    (
        net,
        RangeBook {
            camera,
            pair_of_image,
            mission_point,
            num_control,
            num_tie,
            dropped_tie,
        },
    )
}
