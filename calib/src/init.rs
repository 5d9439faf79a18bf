//! Bootstrapping a photogrammetric network from control points alone.
//!
//! The loop a range calibration needs when the user has no initial exterior orientations:
//!
//! 1. resect every image that observes ≥ `min_resection_points` known points (control points
//!    and points intersected so far) — already oriented images are resected again with the
//!    grown set, which improves poses that came from the control points only;
//! 2. intersect every non-control point observed by ≥ 2 oriented images (all of them), keeping
//!    it when the intersection angle is at least `min_intersection_angle` and the point lies
//!    in front of every ray;
//! 3. repeat until a round orients no new image and adds no new point.
//!
//! Everything is iterated in id order (`BTreeMap`), so the result is deterministic.
//! Observations are directions in the cam frame, as for [`crate::resect`]: the camera model
//! (principal distance, principal point, distortion) is applied by the caller.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Debug;

use nalgebra::{Point3, Vector3};

use crate::{
    intersect, resect_with, CalibError, CameraPose, ResectionOptions, MIN_INTERSECTION_ANGLE,
    MIN_RESECTION_POINTS,
};

/// The observations of one image: point id → direction in the cam frame.
pub type Observations<P> = BTreeMap<P, Vector3<f64>>;

/// Options of [`initial_network`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetworkOptions {
    /// Known points an image must observe to be resected (≥ 4).
    pub min_resection_points: usize,
    /// The largest acceptable RMS residual of a resection (tangent-plane units, ≈ rad). The
    /// default, 0.05 (≈ 3°), only rejects gross failures: uncorrected lens distortion of a
    /// wide-angle camera easily gives 0.01.
    pub max_resection_rms: f64,
    /// The smallest acceptable intersection angle (rad).
    pub min_intersection_angle: f64,
    /// A safety limit on the rounds of resection and intersection.
    pub max_rounds: usize,
    pub resection: ResectionOptions,
}

impl Default for NetworkOptions {
    fn default() -> Self {
        Self {
            min_resection_points: MIN_RESECTION_POINTS,
            max_resection_rms: 0.05,
            min_intersection_angle: MIN_INTERSECTION_ANGLE,
            max_rounds: 100,
            resection: ResectionOptions::default(),
        }
    }
}

/// An oriented image.
#[derive(Debug, Clone, PartialEq)]
pub struct OrientedImage<P> {
    pub pose: CameraPose,
    /// RMS residual of its last resection (tangent-plane units, ≈ rad).
    pub rms: f64,
    /// `tan θ` per point used in that resection.
    pub residuals: BTreeMap<P, f64>,
    /// The round (from 1) in which the image was first oriented.
    pub round: usize,
}

/// Where a point of the network comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointSource {
    /// A given control point.
    Control,
    /// A forward intersection (its last one).
    Intersected {
        /// Rays used.
        rays: usize,
        /// The largest intersection angle (rad).
        max_angle: f64,
        /// RMS perpendicular distance from the rays (map units).
        rms_distance: f64,
        /// The round (from 1) in which the point was first intersected.
        round: usize,
    },
}

/// A point of the network.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetworkPoint {
    pub point_in_map: Point3<f64>,
    pub source: PointSource,
}

/// The result of [`initial_network`].
#[derive(Debug, Clone, PartialEq)]
pub struct InitialNetwork<I, P> {
    /// The oriented images.
    pub images: BTreeMap<I, OrientedImage<P>>,
    /// The images that could not be oriented, with the last reason.
    pub failed_images: BTreeMap<I, CalibError>,
    /// Control points and intersected points.
    pub points: BTreeMap<P, NetworkPoint>,
    /// Observed points that could not be intersected, with the last reason.
    pub failed_points: BTreeMap<P, CalibError>,
    /// Rounds run (the last one changed nothing, unless `max_rounds` stopped the loop).
    pub rounds: usize,
}

/// Orients `images` and intersects their points, starting from the `control` points only.
///
/// Errors only for invalid input: options out of range, a non-finite control point, a zero or
/// non-finite observed direction (identified by image and point id). Images and points that
/// cannot be determined are listed in the result with their reason.
pub fn initial_network<I, P>(
    images: &BTreeMap<I, Observations<P>>,
    control: &BTreeMap<P, Point3<f64>>,
    options: &NetworkOptions,
) -> Result<InitialNetwork<I, P>, CalibError>
where
    I: Ord + Clone + Debug,
    P: Ord + Clone + Debug,
{
    validate(images, control, options)?;
    let mut points: BTreeMap<P, NetworkPoint> = control
        .iter()
        .map(|(id, x)| {
            let point = NetworkPoint {
                point_in_map: *x,
                source: PointSource::Control,
            };
            (id.clone(), point)
        })
        .collect();
    let observed: BTreeSet<&P> = images
        .values()
        .flat_map(|obs| obs.keys())
        .filter(|id| !control.contains_key(*id))
        .collect();
    let mut oriented: BTreeMap<I, OrientedImage<P>> = BTreeMap::new();
    let mut failed_images: BTreeMap<I, CalibError> = BTreeMap::new();
    let mut failed_points: BTreeMap<P, CalibError> = BTreeMap::new();
    let mut rounds = 0;
    while rounds < options.max_rounds {
        rounds += 1;
        let mut changed = false;

        // 1. Resection of every image with enough known points.
        for (image, obs) in images {
            let mut ids: Vec<&P> = Vec::new();
            let mut xs: Vec<Point3<f64>> = Vec::new();
            let mut ds: Vec<Vector3<f64>> = Vec::new();
            for (id, d) in obs {
                if let Some(p) = points.get(id) {
                    ids.push(id);
                    xs.push(p.point_in_map);
                    ds.push(*d);
                }
            }
            let outcome = if ids.len() < options.min_resection_points {
                Err(CalibError::TooFewKnownPoints {
                    known: ids.len(),
                    required: options.min_resection_points,
                })
            } else {
                resect_with(&xs, &ds, &options.resection).and_then(|r| {
                    if r.rms <= options.max_resection_rms {
                        Ok(r)
                    } else {
                        Err(CalibError::ResectionRmsTooLarge {
                            rms: r.rms,
                            limit: options.max_resection_rms,
                        })
                    }
                })
            };
            match outcome {
                Ok(r) => {
                    let round = oriented.get(image).map_or(rounds, |o| o.round);
                    changed |= round == rounds;
                    let residuals = ids.into_iter().cloned().zip(r.residuals).collect();
                    let entry = OrientedImage {
                        pose: r.pose,
                        rms: r.rms,
                        residuals,
                        round,
                    };
                    oriented.insert(image.clone(), entry);
                    failed_images.remove(image);
                }
                // An oriented image keeps its pose when a later resection fails.
                Err(e) if !oriented.contains_key(image) => {
                    failed_images.insert(image.clone(), e);
                }
                Err(_) => {}
            }
        }

        // 2. Intersection of every observed non-control point from all oriented images.
        for &id in &observed {
            let rays: Vec<(Point3<f64>, Vector3<f64>)> = oriented
                .iter()
                .filter_map(|(image, o)| {
                    images[image]
                        .get(id)
                        .map(|d| (o.pose.centre_in_map, o.pose.direction_in_map(d)))
                })
                .collect();
            let outcome = intersect(&rays).and_then(|x| {
                if x.max_angle < options.min_intersection_angle {
                    Err(CalibError::WeakIntersection {
                        max_angle_deg: x.max_angle.to_degrees(),
                        min_angle_deg: options.min_intersection_angle.to_degrees(),
                    })
                } else if !x.behind.is_empty() {
                    Err(CalibError::BehindRays {
                        count: x.behind.len(),
                        total: rays.len(),
                    })
                } else {
                    Ok(x)
                }
            });
            match outcome {
                Ok(x) => {
                    let round = match points.get(id).map(|p| p.source) {
                        Some(PointSource::Intersected { round, .. }) => round,
                        _ => rounds,
                    };
                    changed |= round == rounds;
                    let point = NetworkPoint {
                        point_in_map: x.point_in_map,
                        source: PointSource::Intersected {
                            rays: rays.len(),
                            max_angle: x.max_angle,
                            rms_distance: x.rms_distance,
                            round,
                        },
                    };
                    points.insert(id.clone(), point);
                    failed_points.remove(id);
                }
                Err(e) if !points.contains_key(id) => {
                    failed_points.insert(id.clone(), e);
                }
                Err(_) => {}
            }
        }

        if !changed {
            break;
        }
    }
    Ok(InitialNetwork {
        images: oriented,
        failed_images,
        points,
        failed_points,
        rounds,
    })
}

fn validate<I: Debug, P: Debug>(
    images: &BTreeMap<I, Observations<P>>,
    control: &BTreeMap<P, Point3<f64>>,
    options: &NetworkOptions,
) -> Result<(), CalibError> {
    if options.min_resection_points < MIN_RESECTION_POINTS {
        return Err(CalibError::InvalidOption {
            name: "min_resection_points",
            value: options.min_resection_points as f64,
            message: "a resection needs at least 4 points",
        });
    }
    let positive = options.max_resection_rms > 0.0;
    if !positive {
        return Err(CalibError::InvalidOption {
            name: "max_resection_rms",
            value: options.max_resection_rms,
            message: "must be positive",
        });
    }
    let angle = options.min_intersection_angle;
    if !(0.0..=std::f64::consts::FRAC_PI_2).contains(&angle) {
        return Err(CalibError::InvalidOption {
            name: "min_intersection_angle",
            value: angle,
            message: "must lie in [0, π/2] rad",
        });
    }
    if let Some(id) = control
        .iter()
        .find(|(_, x)| !x.coords.iter().all(|c| c.is_finite()))
        .map(|(id, _)| id)
    {
        return Err(CalibError::InvalidControlPoint {
            id: format!("{id:?}"),
        });
    }
    for (image, obs) in images {
        for (point, d) in obs {
            let norm = d.norm();
            if !(norm.is_finite() && norm > 0.0) {
                return Err(CalibError::InvalidObservation {
                    image: format!("{image:?}"),
                    point: format!("{point:?}"),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{directions, look_at, rotation_error, Rng};

    type Images = BTreeMap<u64, Observations<u64>>;

    /// 100 points on a 1 m × 1 m sheet (ids 1–100), 20 cameras around it at 1.5–2.5 m
    /// looking at it from 10°–50° off the normal, every camera seeing every point.
    fn sheet_network() -> (BTreeMap<u64, Point3<f64>>, BTreeMap<u64, CameraPose>) {
        let points = (0..100)
            .map(|k| {
                let (i, j) = (k % 10, k / 10);
                (
                    k as u64 + 1,
                    Point3::new(i as f64 / 9.0, j as f64 / 9.0, 0.0),
                )
            })
            .collect();
        let centre = Point3::new(0.5, 0.5, 0.0);
        let poses = (0..20)
            .map(|k| {
                let kf = k as f64;
                let tilt = (10.0 + 40.0 * ((kf * 0.7).sin() * 0.5 + 0.5)).to_radians();
                let azimuth = kf * 0.9;
                let distance = 1.5 + (kf * 0.37).cos().abs();
                let offset = Vector3::new(
                    tilt.sin() * azimuth.cos(),
                    tilt.sin() * azimuth.sin(),
                    tilt.cos(),
                );
                let roll = (k % 4) as f64 * std::f64::consts::FRAC_PI_2 + 0.1 * kf.sin();
                (
                    k as u64 + 1,
                    look_at(centre + offset * distance, centre, roll),
                )
            })
            .collect();
        (points, poses)
    }

    fn observe(
        points: &BTreeMap<u64, Point3<f64>>,
        poses: &BTreeMap<u64, CameraPose>,
        max_field_angle: f64,
        noise: Option<(&mut Rng, f64)>,
    ) -> Images {
        let mut noise = noise;
        poses
            .iter()
            .map(|(&image, pose)| {
                let obs = points
                    .iter()
                    .filter_map(|(&id, x)| {
                        let p = pose.point_in_cam(x);
                        let angle = p.xy().norm().atan2(-p.z);
                        (p.z < 0.0 && angle < max_field_angle).then(|| {
                            let d = directions(pose, &[*x])[0];
                            let d = match noise.as_mut() {
                                Some((rng, sigma)) => rng.perturb(&d, *sigma),
                                None => d,
                            };
                            (id, d)
                        })
                    })
                    .collect();
                (image, obs)
            })
            .collect()
    }

    fn control_of(points: &BTreeMap<u64, Point3<f64>>, ids: &[u64]) -> BTreeMap<u64, Point3<f64>> {
        ids.iter().map(|id| (*id, points[id])).collect()
    }

    /// Worst pose errors (rad, m) and point error (m) of a network against the truth.
    fn errors(
        net: &InitialNetwork<u64, u64>,
        points: &BTreeMap<u64, Point3<f64>>,
        poses: &BTreeMap<u64, CameraPose>,
    ) -> (f64, f64, f64) {
        let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
        for (id, o) in &net.images {
            let truth = &poses[id];
            worst.0 = worst.0.max(rotation_error(
                &o.pose.rot_cam_from_map,
                &truth.rot_cam_from_map,
            ));
            worst.1 = worst
                .1
                .max((o.pose.centre_in_map - truth.centre_in_map).norm());
        }
        for (id, p) in &net.points {
            worst.2 = worst.2.max((p.point_in_map - points[id]).norm());
        }
        worst
    }

    #[test]
    fn sheet_of_100_points_from_4_control_points() {
        let (points, poses) = sheet_network();
        let control = control_of(&points, &[1, 10, 91, 100]);
        let images = observe(&points, &poses, 1.2, None);
        assert!(images.values().all(|obs| obs.len() == 100));
        let net = initial_network(&images, &control, &NetworkOptions::default()).unwrap();
        assert_eq!(net.images.len(), 20, "{:?}", net.failed_images);
        assert_eq!(net.points.len(), 100, "{:?}", net.failed_points);
        assert!(net.failed_images.is_empty() && net.failed_points.is_empty());
        // Round 1 resects from the control points, round 2 re-resects with all points and
        // finds nothing new.
        assert_eq!(net.rounds, 2);
        let (rot, centre, point) = errors(&net, &points, &poses);
        eprintln!("sheet, noise-free: worst {rot:.1e} rad, {centre:.1e} m, points {point:.1e} m");
        assert!(rot < 1e-9 && centre < 1e-9 && point < 1e-9);
        for (id, p) in &net.points {
            let control_id = control.contains_key(id);
            assert_eq!(matches!(p.source, PointSource::Control), control_id);
        }

        // Noise of 1e-4 per ray component.
        let sigma = 1e-4;
        let mut rng = Rng::new(21);
        let images = observe(&points, &poses, 1.2, Some((&mut rng, sigma)));
        let net = initial_network(&images, &control, &NetworkOptions::default()).unwrap();
        assert_eq!((net.images.len(), net.points.len()), (20, 100));
        let (rot, centre, point) = errors(&net, &points, &poses);
        let rms = (net.images.values().map(|o| o.rms * o.rms).sum::<f64>() / 20.0).sqrt();
        eprintln!(
            "sheet, noise 1e-4: worst {rot:.1e} rad, {centre:.1e} m, points {point:.1e} m; \
             resection RMS {rms:.2e}"
        );
        assert!(rot < 2e-3 && centre < 5e-3 && point < 2e-3);
        assert!(rms < 2.0 * sigma);
    }

    /// A 5 m strip of 104 points seen by 20 cameras that each see ~1.6 m of it: the 4 control
    /// points at one end reach only the first cameras, the rest is oriented round by round.
    #[test]
    fn strip_is_oriented_round_by_round() {
        let points: BTreeMap<u64, Point3<f64>> = (0..104)
            .map(|k| {
                let (i, j) = (k / 4, k % 4);
                (k as u64, Point3::new(0.2 * i as f64, 0.25 * j as f64, 0.0))
            })
            .collect();
        let poses: BTreeMap<u64, CameraPose> = (0..20)
            .map(|k| {
                let x = 0.2 + 0.25 * k as f64;
                let side = if k % 2 == 0 { 0.6 } else { -0.6 };
                let centre = Point3::new(x, 0.375 + side, 1.5);
                let target = Point3::new(x + 0.1, 0.375, 0.0);
                (100 + k as u64, look_at(centre, target, 0.3 * k as f64))
            })
            .collect();
        let control = control_of(&points, &[0, 3, 8, 11]);
        let mut images = observe(&points, &poses, 30f64.to_radians(), None);
        // An image with 3 points only and a point seen by one image.
        let three: Observations<u64> = images[&110].iter().take(3).map(|(k, v)| (*k, *v)).collect();
        images.insert(999, three);
        let lonely = poses[&119].point_in_cam(&Point3::new(4.9, 0.3, 0.05));
        images.get_mut(&119).unwrap().insert(5000, lonely);

        let net = initial_network(&images, &control, &NetworkOptions::default()).unwrap();
        assert_eq!(net.images.len(), 20, "{:?}", net.failed_images);
        assert_eq!(
            net.failed_images.get(&999),
            Some(&CalibError::TooFewKnownPoints {
                known: 3,
                required: 4
            })
        );
        assert_eq!(net.points.len(), 104, "{:?}", net.failed_points);
        assert_eq!(
            net.failed_points.get(&5000),
            Some(&CalibError::TooFewRays { count: 1 })
        );
        let last_image_round = net.images.values().map(|o| o.round).max().unwrap();
        assert!(last_image_round >= 4, "round {last_image_round}");
        assert_eq!(net.rounds, last_image_round + 1);
        let (rot, centre, point) = errors(&net, &points, &poses);
        eprintln!(
            "strip, noise-free: {} rounds, worst {rot:.1e} rad, {centre:.1e} m, points {point:.1e} m",
            net.rounds
        );
        assert!(rot < 1e-9 && centre < 1e-9 && point < 1e-9);

        // Deterministic: the same input gives the same output.
        let again = initial_network(&images, &control, &NetworkOptions::default()).unwrap();
        assert_eq!(net, again);
    }

    #[test]
    fn invalid_input_is_an_error() {
        let (points, poses) = sheet_network();
        let control = control_of(&points, &[1, 10, 91, 100]);
        let mut images = observe(&points, &poses, 1.2, None);
        let bad = NetworkOptions {
            min_resection_points: 3,
            ..NetworkOptions::default()
        };
        assert!(matches!(
            initial_network(&images, &control, &bad),
            Err(CalibError::InvalidOption {
                name: "min_resection_points",
                ..
            })
        ));
        let bad = NetworkOptions {
            max_resection_rms: f64::NAN,
            ..NetworkOptions::default()
        };
        assert!(matches!(
            initial_network(&images, &control, &bad),
            Err(CalibError::InvalidOption {
                name: "max_resection_rms",
                ..
            })
        ));
        let mut bad_control = control.clone();
        bad_control.insert(7, Point3::new(0.0, f64::NAN, 0.0));
        assert_eq!(
            initial_network(&images, &bad_control, &NetworkOptions::default()),
            Err(CalibError::InvalidControlPoint { id: "7".into() })
        );
        images.get_mut(&3).unwrap().insert(42, Vector3::zeros());
        let e = initial_network(&images, &control, &NetworkOptions::default()).unwrap_err();
        assert_eq!(
            e,
            CalibError::InvalidObservation {
                image: "3".into(),
                point: "42".into()
            }
        );
        assert_eq!(
            e.to_string(),
            "image 3, point 42: the direction is zero or not finite"
        );
    }
}

/// The DBAT camcal network (DESIGN.md §5, `shared/data/dbat/script/camcaldemo`): 21 images of
/// a PhotoModeler calibration sheet, 4 control points, bootstrapped from the nominal focal
/// length alone, without distortion.
#[cfg(test)]
mod camcal {
    use super::*;
    use orient_ba::models::camera::{ray_from_image_point, ray_in_cam, Affinity};
    use std::path::PathBuf;

    const WIDTH_PX: f64 = 2272.0;
    const HEIGHT_PX: f64 = 1704.0;
    const SENSOR_HEIGHT_MM: f64 = 5.43764;
    const FOCAL_MM: f64 = 7.5;

    fn data_dir() -> Option<PathBuf> {
        let root = std::env::var_os("ORIENT_SHARED_DATA")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
        let dir = root.join("dbat/script/camcaldemo");
        if dir.join("measurements/markpts.txt").is_file() {
            return Some(dir);
        }
        if std::env::var("ORIENT_REQUIRE_SHARED_DATA").as_deref() == Ok("1") {
            panic!("{} not found (ORIENT_REQUIRE_SHARED_DATA=1)", dir.display());
        }
        eprintln!("skipped: {} not found", dir.display());
        None
    }

    /// The comma-separated fields of the non-comment lines.
    fn records(path: &std::path::Path) -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(path).unwrap();
        text.lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(|l| l.split(',').map(|f| f.trim().to_string()).collect())
            .collect()
    }

    /// `markpts.txt` (`im, id, x, y, sxy`, pixels) as cam-frame directions `(x̄, ȳ, −c)` with
    /// the principal point at the image centre; `y_down` says whether the pixel rows grow
    /// downwards.
    fn observations(dir: &std::path::Path, y_down: bool) -> BTreeMap<u64, Observations<u64>> {
        let pitch = SENSOR_HEIGHT_MM / HEIGHT_PX;
        let mut images: BTreeMap<u64, Observations<u64>> = BTreeMap::new();
        for r in records(&dir.join("measurements/markpts.txt")) {
            let (im, id): (u64, u64) = (r[0].parse().unwrap(), r[1].parse().unwrap());
            let (x, y): (f64, f64) = (r[2].parse().unwrap(), r[3].parse().unwrap());
            let x_mm = (x - WIDTH_PX / 2.0) * pitch;
            let y_mm = (y - HEIGHT_PX / 2.0) * pitch * if y_down { -1.0 } else { 1.0 };
            images
                .entry(im)
                .or_default()
                .insert(id, ray_from_image_point([x_mm, y_mm], FOCAL_MM));
        }
        images
    }

    fn control(dir: &std::path::Path) -> BTreeMap<u64, Point3<f64>> {
        records(&dir.join("reference/camcal-fixed.txt"))
            .iter()
            .map(|r| {
                let c: Vec<f64> = r[2..5].iter().map(|f| f.parse().unwrap()).collect();
                (r[0].parse().unwrap(), Point3::new(c[0], c[1], c[2]))
            })
            .collect()
    }

    /// DBAT's adjusted projection centres (`result/camera_stations.txt`).
    fn dbat_centres(dir: &std::path::Path) -> BTreeMap<u64, Point3<f64>> {
        records(&dir.join("result/camera_stations.txt"))
            .iter()
            .map(|r| {
                let c: Vec<f64> = r[2..5].iter().map(|f| f.parse().unwrap()).collect();
                (r[1].parse().unwrap(), Point3::new(c[0], c[1], c[2]))
            })
            .collect()
    }

    /// PhotoModeler's adjusted object points of the same network
    /// (`prague2016/cam/pmexports/fixed-with-orient-3dpts.txt`; quoted fields hold commas).
    fn photomodeler_points(dir: &std::path::Path) -> Option<BTreeMap<u64, Point3<f64>>> {
        let path = dir.join("../../prague2016/cam/pmexports/fixed-with-orient-3dpts.txt");
        let text = std::fs::read_to_string(path).ok()?;
        let mut points = BTreeMap::new();
        for line in text.lines() {
            let mut fields = Vec::new();
            let (mut field, mut quoted) = (String::new(), false);
            for ch in line.chars() {
                match ch {
                    '"' => quoted = !quoted,
                    ',' if !quoted => fields.push(std::mem::take(&mut field)),
                    _ => field.push(ch),
                }
            }
            fields.push(field);
            let parsed: Option<(u64, Vec<f64>)> = (|| {
                let id = fields.first()?.trim().parse().ok()?;
                let xyz: Option<Vec<f64>> = fields
                    .get(3..6)?
                    .iter()
                    .map(|f| f.trim().parse().ok())
                    .collect();
                Some((id, xyz?))
            })();
            if let Some((id, c)) = parsed {
                points.insert(id, Point3::new(c[0], c[1], c[2]));
            }
        }
        Some(points)
    }

    #[test]
    fn camcal_bootstrap_from_nominal_focal_length() {
        let Some(dir) = data_dir() else {
            return;
        };
        let control = control(&dir);
        let dbat = dbat_centres(&dir);
        let pitch_mm = SENSOR_HEIGHT_MM / HEIGHT_PX;

        // DBAT's pixel rows grow downwards: flipped to y up (DESIGN.md §3), the cameras come
        // out above the sheet, within centimetres of DBAT's adjusted stations.
        let images = observations(&dir, true);
        assert_eq!(images.len(), 21);
        let net = initial_network(&images, &control, &NetworkOptions::default()).unwrap();
        assert!(net.failed_images.is_empty(), "{:?}", net.failed_images);
        assert!(net.failed_points.is_empty(), "{:?}", net.failed_points);
        assert_eq!(net.images.len(), 21);
        assert_eq!(net.points.len(), 100);
        let intersected = net
            .points
            .values()
            .filter(|p| matches!(p.source, PointSource::Intersected { .. }))
            .count();
        assert_eq!(intersected, 96);
        eprintln!(
            "camcal: {} images oriented, {intersected} points intersected + 4 control, {} rounds",
            net.images.len(),
            net.rounds
        );
        eprintln!("image  points  RMS (rad)  RMS×c (mm)  RMS (px)  |X0 − X0_DBAT| (m)");
        let mut worst_centre: f64 = 0.0;
        let mut rms_sq = 0.0;
        for (id, o) in &net.images {
            let offset = (o.pose.centre_in_map - dbat[id]).norm();
            worst_centre = worst_centre.max(offset);
            rms_sq += o.rms * o.rms;
            eprintln!(
                "{id:5}  {:6}  {:9.2e}  {:10.4}  {:8.2}  {offset:.3}",
                o.residuals.len(),
                o.rms,
                o.rms * FOCAL_MM,
                o.rms * FOCAL_MM / pitch_mm
            );
            assert!(o.pose.centre_in_map.z > 1.0);
            assert!(o.rms < 3e-3, "image {id}: RMS {:e}", o.rms);
            assert!(offset < 0.2, "image {id}: {offset} m from DBAT's station");
        }
        let rms = (rms_sq / 21.0).sqrt();
        eprintln!(
            "overall resection RMS {rms:.2e} rad = {:.4} mm = {:.2} px; worst |X0 − X0_DBAT| {worst_centre:.3} m",
            rms * FOCAL_MM,
            rms * FOCAL_MM / pitch_mm
        );
        if let Some(pm) = photomodeler_points(&dir) {
            let diffs: Vec<f64> = net
                .points
                .iter()
                .filter_map(|(id, p)| pm.get(id).map(|q| (p.point_in_map - q).norm()))
                .collect();
            assert_eq!(diffs.len(), 100);
            let rms = (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64).sqrt();
            let max = diffs.iter().copied().fold(0.0, f64::max);
            eprintln!(
                "points against PhotoModeler's adjusted points: RMS {rms:.4} m, max {max:.4} m"
            );
            assert!(max < 0.05);
        }

        // Kept y down, the image is mirrored: for a plane target that is exactly the view
        // from the mirror position below the sheet, with the same residuals.
        let mirrored = observations(&dir, false);
        let mirror = initial_network(&mirrored, &control, &NetworkOptions::default()).unwrap();
        assert_eq!(mirror.images.len(), 21);
        for (id, o) in &mirror.images {
            let up = &net.images[id];
            assert!(o.pose.centre_in_map.z < -1.0);
            assert!((o.pose.centre_in_map.z + up.pose.centre_in_map.z).abs() < 1e-6);
            assert!((o.rms - up.rms).abs() < 1e-9);
        }
        eprintln!("y down kept: all 21 cameras mirrored below the sheet (z < 0), same RMS");
    }

    /// The text between `<tag>` and `</tag>` as comma-separated numbers.
    fn xml_numbers(xml: &str, tag: &str) -> Vec<f64> {
        let open = format!("<{tag}>");
        let start = xml.find(&open).unwrap() + open.len();
        let end = start + xml[start..].find('<').unwrap();
        xml[start..end]
            .split(',')
            .map(|f| f.trim().parse().unwrap())
            .collect()
    }

    /// With DBAT's own calibration (`result/c4040z.xml`: c, principal point, K1–K3, P1–P2,
    /// sensor width for the x pixel pitch) applied to the marks, the bootstrap lands on DBAT's
    /// adjusted stations: this pins down the image conventions.
    #[test]
    fn camcal_with_dbat_calibration_reproduces_dbat_stations() {
        let Some(dir) = data_dir() else {
            return;
        };
        let xml = std::fs::read_to_string(dir.join("result/c4040z.xml")).unwrap();
        let sensor = xml_numbers(&xml, "sensor");
        let c = xml_numbers(&xml, "cc")[0];
        let pp = xml_numbers(&xml, "pp");
        let k = xml_numbers(&xml, "K");
        let p = xml_numbers(&xml, "P");
        let (pitch_x, pitch_y) = (sensor[0] / WIDTH_PX, sensor[1] / HEIGHT_PX);
        let iop = [c, pp[0], pp[1], k[0], k[1], k[2], p[0], p[1], 0.0, 0.0];
        let mut images: BTreeMap<u64, Observations<u64>> = BTreeMap::new();
        for r in records(&dir.join("measurements/markpts.txt")) {
            let (im, id): (u64, u64) = (r[0].parse().unwrap(), r[1].parse().unwrap());
            let (x_px, y_px): (f64, f64) = (r[2].parse().unwrap(), r[3].parse().unwrap());
            // DBAT: pixels from the top-left corner, rows down; the principal point is given
            // in mm from the same corner, also downwards: the sensor frame of the camera model,
            // whose backward model (DESIGN.md §3) gives the ray (x̄ + Δx, ȳ + Δy, −c).
            let sensor_mm = [x_px * pitch_x, y_px * pitch_y];
            images
                .entry(im)
                .or_default()
                .insert(id, ray_in_cam(&iop, sensor_mm, Affinity::Additive));
        }
        let control = control(&dir);
        let dbat = dbat_centres(&dir);
        let net = initial_network(&images, &control, &NetworkOptions::default()).unwrap();
        assert_eq!((net.images.len(), net.points.len()), (21, 100));
        let worst = net
            .images
            .iter()
            .map(|(id, o)| (o.pose.centre_in_map - dbat[id]).norm())
            .fold(0.0, f64::max);
        let rms = (net.images.values().map(|o| o.rms * o.rms).sum::<f64>() / 21.0).sqrt();
        let rms_px = rms * c / pitch_y;
        eprintln!(
            "camcal with DBAT's calibration: resection RMS {rms:.2e} rad = {rms_px:.3} px, \
             worst |X0 − X0_DBAT| {worst:.4} m"
        );
        assert!(worst < 5e-3, "{worst} m");
        assert!(rms_px < 0.5, "{rms_px} px");
    }
}
