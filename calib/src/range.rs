//! Range calibration: initial exterior orientations and object points for a
//! [`Network`] from its cameras' nominal interior orientation and its control points, then
//! the self-calibrating bundle adjustment.
//!
//! The image rays are formed with each camera's current interior orientation (so a nominal
//! focal length with the principal point at the image centre and no distortion works):
//! `d = (x̄ + Δx, ȳ + Δy, −c)` in the cam frame: the corrected image point of the measured
//! sensor point (`orient_ba::models::network::Camera::ray_in_cam`).

use std::collections::BTreeMap;

use nalgebra::{Point3, UnitQuaternion};
use orient_ba::models::network::{Network, PointKind};

use crate::error::CalibError;
use crate::init::{initial_network, InitialNetwork, NetworkOptions, Observations};

/// What [`bootstrap`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Bootstrap {
    /// Images oriented and points intersected (control points not counted).
    pub images_oriented: usize,
    pub points_intersected: usize,
    pub rounds: usize,
    /// RMS of the resection residuals over all images (≈ rad).
    pub resection_rms: f64,
}

/// Sets every image's orientation and every tie point's position by resection and
/// intersection from the control points (fixed or weighted). Fails naming the first image or
/// point that could not be initialised.
pub fn bootstrap(network: &mut Network, options: &NetworkOptions) -> Result<Bootstrap, CalibError> {
    let mut rays: BTreeMap<usize, Observations<usize>> = BTreeMap::new();
    for o in &network.observations {
        let Some(image) = network.images.get(o.image) else {
            return Err(CalibError::UnknownImage {
                image: o.image,
                point: o.point,
            });
        };
        let camera = &network.cameras[image.camera];
        rays.entry(o.image)
            .or_default()
            .insert(o.point, camera.ray_in_cam(o.sensor_mm));
    }
    let control: BTreeMap<usize, Point3<f64>> = network
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.kind.is_control())
        .map(|(k, p)| (k, p.reference))
        .collect();
    let init: InitialNetwork<usize, usize> = initial_network(&rays, &control, options)?;
    if let Some((&k, why)) = init.failed_images.iter().next() {
        return Err(CalibError::ImageNotOriented {
            image: network.images[k].name.clone(),
            reason: Box::new(why.clone()),
        });
    }
    if let Some((&k, why)) = init.failed_points.iter().next() {
        return Err(CalibError::PointNotIntersected {
            point: network.points[k].id.to_string(),
            reason: Box::new(why.clone()),
        });
    }
    let mut sum2 = 0.0;
    let mut count = 0;
    for (&k, oriented) in &init.images {
        let image = &mut network.images[k];
        image.rot_cam_from_map = UnitQuaternion::from_matrix(&oriented.pose.rot_cam_from_map);
        image.centre_in_map = oriented.pose.centre_in_map;
        for r in oriented.residuals.values() {
            sum2 += r * r;
            count += 1;
        }
    }
    let mut intersected = 0;
    for (&k, p) in &init.points {
        if matches!(
            network.points[k].kind,
            PointKind::Tie | PointKind::Datum { .. }
        ) {
            network.points[k].position = p.point_in_map;
            intersected += 1;
        }
    }
    Ok(Bootstrap {
        images_oriented: init.images.len(),
        points_intersected: intersected,
        rounds: init.rounds,
        resection_rms: (sum2 / count.max(1) as f64).sqrt(),
    })
}
