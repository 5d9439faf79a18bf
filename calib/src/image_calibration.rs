//! Camera calibration from images of a target range, end to end: detected targets
//! ([`crate::targets`]) → identification → initial orientations → self-calibrating bundle
//! adjustment ([`Network`]) → perspective eccentricity correction → final adjustment.
//!
//! ## Pipeline ([`calibrate_measured`]; [`calibrate_from_detections`] for detected targets,
//! [`calibrate_chessboards`] for chessboard corners and [`calibrate_sheets`] for the
//! PhotoModeler-style sheet's dots, every one identified by the detector)
//!
//! 1. **Coded targets** identify themselves: a detection with code `k` is the range target
//!    with id `k` ([`TargetRangeSpec`]).
//! 2. **Initial interior orientation**: the principal point at the centre of the frame, no
//!    distortion, `c` from [`ImageCalibrationOptions::focal_mm`] or, without it: on a planar
//!    range (a sheet, a chessboard), Zhang's closed form from the homographies of all images
//!    ([`crate::homography`]); on a 3-D range, the `c`
//!    that minimises the resection residual of the image with the most coded targets (a
//!    search over `c ∈ [0.3, 3] · d`, d the sensor diagonal: a wrong `c` cannot fit a 3-D
//!    range).
//! 3. **Resection** of every image from its coded targets ([`crate::resect`], rays
//!    `(x̄ + Δx, ȳ + Δy, −c)` in the cam frame), repeated without the worst point while a
//!    residual exceeds [`RESECTION_OUTLIER_FACTOR`] × the median (a misread code).
//! 4. **Plain targets**: the range is projected into the image with that pose; a detection
//!    is the target whose projection is nearest, when that is within the gate and the
//!    second-nearest projection is at least [`ImageCalibrationOptions::ambiguity_ratio`]
//!    times farther (unambiguous), and no other detection claims the same target.
//! 5. **Network**: the camera (c, xp, yp, K1–K3, P1, P2 free by default — the Table 6 /
//!    DBAT set; B1, B2 optional), images at their resected poses, every target seen twice or
//!    more at its range coordinates; image observations in sensor mm with σ =
//!    [`ImageCalibrationOptions::sigma_px`] · pitch per axis. **Datum**: with
//!    [`Datum::Control`] the targets with a σ are weighted control (σ = 0: fixed), the others
//!    tie points; with [`Datum::Inner`] (or fewer than 3 control targets) a free network by
//!    inner constraints on all points ([`Network::adjust_free_network`]).
//! 6. **First adjustment**, then the plain targets are matched again with the adjusted camera
//!    and poses (gate [`ImageCalibrationOptions::final_gate_px`]: the first gate had to allow
//!    for the uncorrected distortion), observations with a normalised residual above
//!    [`ImageCalibrationOptions::reject_sigma`] · σ0 are dropped, and the network re-adjusted.
//! 7. **Perspective eccentricity** ([`crate::targets::eccentricity_mm`]): with the range's
//!    normals and dot radius, each measured centre is corrected to
//!    `observed − e(IO, pose, target)` and the network adjusted a last time.
//!
//! Frames and units: map coordinates in the range file's units (metres); sensor frame mm from
//! the outer top-left corner, x right, y down; pixels with integers at pixel centres
//! (`x_mm = (x_px + 0.5) · pitch`, [`crate::targets::grey`]).

pub use crate::error::ImageCalibrationError;
pub use crate::target_range::{RangeTarget, TargetRangeSpec};
use std::collections::BTreeMap;

use nalgebra::{Point3, UnitQuaternion, Vector3};
use orient_ba::models::camera::{io, sensor_point_from_ideal, Affinity, InteriorOrientation};
use orient_ba::models::network::{
    AdjustmentResult, Camera, Image, Network, ObjectPoint, Observation, PointKind,
};
use orient_ba::Options;

use crate::error::CalibError;
use crate::homography::{homography, principal_distance_from_homographies};
use crate::resection::{resect, MIN_RESECTION_POINTS};
use crate::targets::{
    eccentricity_mm, pixel_to_sensor_mm, BoardStatus, CentreMethod, Chessboard,
    ChessboardDetection, Detections, RejectReason, SheetDetection, SheetStatus,
};

/// A resection point is an outlier when its residual exceeds this many times the median.
pub const RESECTION_OUTLIER_FACTOR: f64 = 8.0;
/// Coded targets an image needs to be resected (more than the minimum of a resection, so one
/// misread code is found).
pub const MIN_CODED_PER_IMAGE: usize = MIN_RESECTION_POINTS + 2;
/// Steps of the coarse search for the initial principal distance.
const FOCAL_SEARCH_STEPS: usize = 40;

/// How the datum is defined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Datum {
    /// The range's targets with a σ, as weighted control (inner constraints when fewer than
    /// three are observed).
    #[default]
    Control,
    /// Inner constraints on all object points (the range coordinates as approximations).
    Inner,
}

/// Options of [`calibrate_from_detections`].
#[derive(Debug, Clone, PartialEq)]
pub struct ImageCalibrationOptions {
    /// Pixel pitch (mm), square pixels.
    pub pixel_mm: f64,
    /// Initial principal distance (mm); `None`: searched (module doc, step 2).
    pub focal_mm: Option<f64>,
    /// A-priori σ of a measured target centre, per axis (px).
    pub sigma_px: f64,
    /// Which [`io`] parameters are estimated.
    pub estimate: [bool; io::SIZE],
    pub datum: Datum,
    /// Matching gate of the plain targets before (first) and after (final) the first
    /// adjustment (px).
    pub first_gate_px: f64,
    pub final_gate_px: f64,
    /// The second-nearest projection must be this many times farther than the nearest.
    pub ambiguity_ratio: f64,
    /// Observations whose residual exceeds `reject_sigma · σ0 · σ` are dropped after the first
    /// adjustment.
    pub reject_sigma: f64,
    /// Apply the perspective eccentricity correction (needs normals and a radius).
    pub eccentricity: bool,
    pub centre: CentreMethod,
    pub solver: Options,
}

impl Default for ImageCalibrationOptions {
    fn default() -> Self {
        let mut estimate = [false; io::SIZE];
        for k in [
            io::C,
            io::XP,
            io::YP,
            io::K1,
            io::K2,
            io::K3,
            io::P1,
            io::P2,
        ] {
            estimate[k] = true;
        }
        Self {
            pixel_mm: 0.015,
            focal_mm: None,
            sigma_px: 0.02,
            estimate,
            datum: Datum::Control,
            first_gate_px: 40.0,
            final_gate_px: 3.0,
            ambiguity_ratio: 2.5,
            reject_sigma: 5.0,
            eccentricity: true,
            centre: CentreMethod::EllipseFit,
            solver: Options {
                max_num_iterations: 100,
                function_tolerance: 1e-12,
                parameter_tolerance: 1e-12,
                ..Options::default()
            },
        }
    }
}

/// What happened in one image.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageSummary {
    pub name: String,
    /// Targets detected, of them with a valid code, and blobs rejected (partial, merged,
    /// elongated, not elliptic, asymmetric; code-ring segments and noise specks not counted).
    pub detected: usize,
    pub coded: usize,
    pub rejected_blobs: usize,
    /// Coded targets whose code is a range id, and plain targets matched by projection (final
    /// matching).
    pub coded_identified: usize,
    pub plain_identified: usize,
    /// Detections left unidentified: no projection within the gate, or ambiguous.
    pub unmatched: usize,
    pub ambiguous: usize,
    /// Observations of this image in the final adjustment.
    pub observations: usize,
    /// RMS of the initial resection from the coded targets (px, ≈ tangent-plane residual · c /
    /// pitch).
    pub resection_rms_px: f64,
    /// RMS of the final image residuals, per axis (px).
    pub residual_rms_px: f64,
}

/// The result of [`calibrate_from_detections`].
#[derive(Debug, Clone)]
pub struct ImageCalibration {
    /// The adjusted network (camera 0, images in input order, observations corrected for the
    /// eccentricity when it was applied).
    pub network: Network,
    pub result: AdjustmentResult,
    pub images: Vec<ImageSummary>,
    /// RMS reprojection error of the final adjustment (px): `√(Σ |r|² / n)` over the n
    /// observed points, `r` the 2-D image residual (OpenCV's `calibrateCamera` figure).
    pub rms_px: f64,
    /// Images given but left out (the design not found in them).
    pub excluded: Vec<ExcludedImage>,
    /// Image size (px) and the initial principal distance (mm) used.
    pub image_size_px: [usize; 2],
    pub initial_focal_mm: f64,
    /// The datum actually used.
    pub datum: Datum,
    pub control_points: usize,
    /// σ0 of the first and second adjustments (before the eccentricity correction).
    pub sigma0_first: f64,
    pub sigma0_before_eccentricity: f64,
    /// Observations dropped as outliers after the first adjustment.
    pub rejected_observations: usize,
    /// Observations corrected for the eccentricity, and the largest and RMS correction (px);
    /// 0 when the correction was not applied.
    pub eccentricity_corrected: usize,
    pub eccentricity_max_px: f64,
    pub eccentricity_rms_px: f64,
    /// Why the eccentricity was not applied, when it was not.
    pub eccentricity_note: Option<String>,
}

/// One image's detections as measured points.
struct Measured {
    /// (sensor mm, code).
    points: Vec<([f64; 2], Option<u32>)>,
}

/// An image's identification: detection index → range target index.
#[derive(Default)]
struct Identified {
    by_detection: BTreeMap<usize, usize>,
    coded: usize,
    plain: usize,
    unmatched: usize,
    ambiguous: usize,
}

/// One image's measured points, whatever detected them: the input of [`calibrate_measured`].
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredImage {
    pub name: String,
    pub width: usize,
    pub height: usize,
    /// (position px — integers at pixel centres —, code or identity). A point with `Some(k)`
    /// is range target `k`; the others are identified by projection.
    pub points_px: Vec<([f64; 2], Option<u32>)>,
    /// Blobs rejected by the detector (reported only).
    pub rejected_blobs: usize,
}

impl MeasuredImage {
    /// The targets of `d` with their centres by `centre`.
    pub fn from_detections(d: &Detections, centre: CentreMethod) -> Self {
        MeasuredImage {
            name: d.image.clone(),
            width: d.width,
            height: d.height,
            points_px: d
                .targets
                .iter()
                .map(|t| (t.centre(centre), t.code))
                .collect(),
            rejected_blobs: d
                .rejected
                .iter()
                .filter(|r| r.reason != RejectReason::CodeSegment)
                .count(),
        }
    }
}

/// An image left out of a calibration and why (the detector's words).
#[derive(Debug, Clone, PartialEq)]
pub struct ExcludedImage {
    pub name: String,
    pub reason: String,
}

/// Calibrates the camera of `detections` (one per image, in order; all of one camera) on
/// `range` (module doc). `progress` receives one line per stage.
pub fn calibrate_from_detections(
    range: &TargetRangeSpec,
    detections: &[Detections],
    options: &ImageCalibrationOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<ImageCalibration, CalibError> {
    let images: Vec<MeasuredImage> = detections
        .iter()
        .map(|d| MeasuredImage::from_detections(d, options.centre))
        .collect();
    calibrate_measured(range, &images, options, progress)
}

/// Calibrates on a chessboard (`board`, its corners fixed at their board coordinates, the datum
/// of OpenCV's calibration): the images where the board was found
/// ([`BoardStatus::Found`]), every corner identified by its number; the others are listed in
/// [`ImageCalibration::excluded`]. No eccentricity correction (corners are points).
pub fn calibrate_chessboards(
    board: &Chessboard,
    detections: &[ChessboardDetection],
    options: &ImageCalibrationOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<ImageCalibration, CalibError> {
    let range = TargetRangeSpec {
        targets: board
            .board_points()
            .into_iter()
            .enumerate()
            .map(|(k, position)| RangeTarget {
                id: k as u64,
                position,
                sigma: Some(0.0),
                normal: None,
            })
            .collect(),
        radius: None,
    };
    let mut excluded = Vec::new();
    let mut images = Vec::new();
    for d in detections {
        if d.status == BoardStatus::Found {
            images.push(MeasuredImage {
                name: d.image.clone(),
                width: d.width,
                height: d.height,
                points_px: d.corners.iter().map(|c| (c.px, Some(c.id))).collect(),
                rejected_blobs: 0,
            });
        } else {
            excluded.push(ExcludedImage {
                name: d.image.clone(),
                reason: d.status.to_string(),
            });
        }
    }
    calibrate_identified(&range, &images, excluded, options, progress)
}

/// Calibrates on the PhotoModeler-style sheet `range` ([`crate::targets::pm_sheet`]): the
/// images where the sheet was oriented, every identified dot observed with its range id; the
/// others are listed in [`ImageCalibration::excluded`]. The datum is the range's (its targets
/// with a σ — the four marks — are control, the other dots tie points at their sheet
/// coordinates); no eccentricity correction.
pub fn calibrate_sheets(
    range: &TargetRangeSpec,
    detections: &[SheetDetection],
    options: &ImageCalibrationOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<ImageCalibration, CalibError> {
    let mut excluded = Vec::new();
    let mut images = Vec::new();
    for d in detections {
        if d.status == SheetStatus::Oriented {
            images.push(MeasuredImage {
                name: d.image.clone(),
                width: d.width,
                height: d.height,
                points_px: d.points.iter().map(|p| (p.px, Some(p.id))).collect(),
                rejected_blobs: d.rejected_blobs,
            });
        } else {
            excluded.push(ExcludedImage {
                name: d.image.clone(),
                reason: d.status.to_string(),
            });
        }
    }
    calibrate_identified(range, &images, excluded, options, progress)
}

/// [`calibrate_measured`] on images whose points are all identified, without eccentricity
/// correction, recording the images left out.
fn calibrate_identified(
    range: &TargetRangeSpec,
    images: &[MeasuredImage],
    excluded: Vec<ExcludedImage>,
    options: &ImageCalibrationOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<ImageCalibration, CalibError> {
    for e in &excluded {
        progress(&format!("`{}` left out: {}", e.name, e.reason));
    }
    let options = ImageCalibrationOptions {
        eccentricity: false,
        ..options.clone()
    };
    let mut calibration = calibrate_measured(range, images, &options, progress)?;
    calibration.excluded = excluded;
    Ok(calibration)
}

/// Calibrates the camera of `images` (in order; all of one camera) on `range` (module doc).
/// `progress` receives one line per stage.
pub fn calibrate_measured(
    range: &TargetRangeSpec,
    detections: &[MeasuredImage],
    options: &ImageCalibrationOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<ImageCalibration, CalibError> {
    check_options(options)?;
    if detections.len() < 3 {
        return Err(ImageCalibrationError::TooFewImages {
            count: detections.len(),
            required: 3,
        }
        .into());
    }
    if range.targets.len() < MIN_CODED_PER_IMAGE {
        return Err(ImageCalibrationError::RangeTooSmall {
            targets: range.targets.len(),
            required: MIN_CODED_PER_IMAGE,
        }
        .into());
    }
    let first = &detections[0];
    for d in detections {
        if d.width != first.width || d.height != first.height {
            return Err(ImageCalibrationError::ImageSize {
                image: d.name.clone(),
                width: d.width,
                height: d.height,
                first: first.name.clone(),
                first_width: first.width,
                first_height: first.height,
            }
            .into());
        }
    }
    let size = [first.width, first.height];
    let pitch = options.pixel_mm;
    let index_of_id: BTreeMap<u64, usize> = range
        .targets
        .iter()
        .enumerate()
        .map(|(k, t)| (t.id, k))
        .collect();
    let measured: Vec<Measured> = detections
        .iter()
        .map(|d| Measured {
            points: d
                .points_px
                .iter()
                .map(|&(px, code)| (pixel_to_sensor_mm(px, [pitch; 2]), code))
                .collect(),
        })
        .collect();
    let coded_of = |m: &Measured| -> Vec<(usize, usize)> {
        // (detection, range index) of the coded detections whose code is a range id, each
        // code once (a code seen twice in one image is dropped).
        let mut by_code: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        for (k, (_, code)) in m.points.iter().enumerate() {
            if let Some(c) = code {
                by_code.entry(*c).or_default().push(k);
            }
        }
        by_code
            .into_iter()
            .filter(|(_, ks)| ks.len() == 1)
            .filter_map(|(c, ks)| index_of_id.get(&u64::from(c)).map(|&t| (ks[0], t)))
            .collect()
    };
    let coded: Vec<Vec<(usize, usize)>> = measured.iter().map(coded_of).collect();
    for (d, c) in detections.iter().zip(&coded) {
        if c.len() < MIN_CODED_PER_IMAGE {
            return Err(ImageCalibrationError::TooFewCoded {
                image: d.name.clone(),
                coded: c.len(),
                required: MIN_CODED_PER_IMAGE,
            }
            .into());
        }
    }

    // Initial interior orientation.
    let mut iop = InteriorOrientation::default();
    iop[io::XP] = size[0] as f64 * pitch / 2.0;
    iop[io::YP] = size[1] as f64 * pitch / 2.0;
    let initial_focal_mm = match options.focal_mm {
        Some(f) => f,
        None if is_planar(range) => {
            let f = planar_focal(&measured, &coded, range, size, pitch)?;
            progress(&format!(
                "initial principal distance {f:.2} mm (from the homographies of the planar target)"
            ));
            f
        }
        None => {
            let best = (0..detections.len())
                .max_by_key(|&k| (coded[k].len(), usize::MAX - k))
                .unwrap_or(0);
            let f = search_focal(&iop, &measured[best], &coded[best], range, size, pitch);
            progress(&format!(
                "initial principal distance {f:.2} mm (searched on `{}`)",
                detections[best].name
            ));
            f
        }
    };
    iop[io::C] = initial_focal_mm;

    // Resection from the coded targets.
    let mut poses = Vec::with_capacity(detections.len());
    let mut resection_rms_px = Vec::with_capacity(detections.len());
    for (k, d) in detections.iter().enumerate() {
        let pairs: Vec<([f64; 2], usize)> = coded[k]
            .iter()
            .map(|&(det, t)| (measured[k].points[det].0, t))
            .collect();
        let (pose, rms) = robust_resection(&iop, &pairs, range).map_err(|source| {
            ImageCalibrationError::Resection {
                image: d.name.clone(),
                source: Box::new(source),
            }
        })?;
        poses.push(pose);
        resection_rms_px.push(rms * iop[io::C] / pitch);
    }
    progress(&format!(
        "{} images resected from their coded targets (median RMS {:.1} px)",
        poses.len(),
        median(&resection_rms_px)
    ));

    // First identification and network.
    let camera = Camera {
        name: "calibrated camera".into(),
        iop,
        estimate: options.estimate,
        pixel_mm: [pitch; 2],
        affinity: Affinity::Additive,
    };
    let mut net = Network {
        cameras: vec![camera],
        ..Network::default()
    };
    for (d, (rot, centre)) in detections.iter().zip(&poses) {
        net.images.push(Image {
            name: d.name.clone(),
            camera: 0,
            rot_cam_from_map: *rot,
            centre_in_map: *centre,
        });
    }
    let identify_all = |net: &Network, gate: f64| -> Vec<Identified> {
        (0..detections.len())
            .map(|k| identify(net, k, &measured[k], &coded[k], range, size, gate, options))
            .collect()
    };
    let ids = identify_all(&net, options.first_gate_px);
    let (mut net, datum, control_points) = build_network(net, range, &measured, &ids, options);
    progress(&format!(
        "first adjustment: {} observations of {} targets in {} images ({})",
        net.observations.len(),
        net.points.len(),
        net.images.len(),
        datum_name(datum)
    ));
    let first = adjust(&mut net, datum, options, "first")?;
    let sigma0_first = first.sigma0;

    // Final identification with the adjusted camera, outlier rejection, re-adjustment.
    progress(&format!(
        "first adjustment: σ0 {:.3}, c {:.4} mm",
        first.sigma0,
        net.cameras[0].iop[io::C]
    ));

    // Final identification with the adjusted camera, outlier rejection, re-adjustment.
    let ids = identify_all(&net, options.final_gate_px);
    let (mut net2, _, _) = build_network(net.clone(), range, &measured, &ids, options);
    // Carry the adjusted point positions over (build_network starts them at the range).
    let adjusted: BTreeMap<u64, Point3<f64>> =
        net.points.iter().map(|p| (p.id, p.position)).collect();
    for p in &mut net2.points {
        if let Some(x) = adjusted.get(&p.id) {
            p.position = *x;
        }
    }
    let second = adjust(&mut net2, datum, options, "second")?;
    let limit = options.reject_sigma * second.sigma0.max(1.0);
    let before = net2.observations.len();
    let keep: Vec<bool> = net2
        .observations
        .iter()
        .zip(&second.residuals_mm)
        .map(|(o, r)| r[0].abs().max(r[1].abs()) <= limit * o.sigma_mm)
        .collect();
    let mut rejected_observations = 0;
    let mut net = net2;
    let mut result = second;
    if keep.iter().any(|k| !k) {
        let mut k = 0;
        net.observations.retain(|_| {
            k += 1;
            keep[k - 1]
        });
        rejected_observations = before - net.observations.len();
        drop_weak_points(&mut net);
        result = adjust(&mut net, datum, options, "after outlier rejection")?;
    }
    let sigma0_before_eccentricity = result.sigma0;
    progress(&format!(
        "second adjustment: {} observations ({} rejected), σ0 {:.3}",
        net.observations.len(),
        rejected_observations,
        result.sigma0
    ));

    // Perspective eccentricity.
    let mut ecc = (0usize, 0.0f64, 0.0f64);
    let mut eccentricity_note = None;
    if !options.eccentricity {
        eccentricity_note = Some("switched off".to_string());
    } else if let Some(radius) = range.radius {
        let iop = net.cameras[0].iop;
        let normal_of: BTreeMap<u64, Vector3<f64>> = range
            .targets
            .iter()
            .filter_map(|t| t.normal.map(|n| (t.id, n)))
            .collect();
        let mut sum2 = 0.0;
        for o in &mut net.observations {
            let p = &net.points[o.point];
            let Some(n) = normal_of.get(&p.id) else {
                continue;
            };
            let im = &net.images[o.image];
            let Some(e) = eccentricity_mm(
                iop.as_slice(),
                &im.rot_cam_from_map,
                &im.centre_in_map,
                &p.position,
                n,
                radius,
            ) else {
                continue;
            };
            o.sensor_mm = [o.sensor_mm[0] - e[0], o.sensor_mm[1] - e[1]];
            let e_px = (e[0] * e[0] + e[1] * e[1]).sqrt() / pitch;
            ecc.0 += 1;
            ecc.1 = ecc.1.max(e_px);
            sum2 += e_px * e_px;
        }
        ecc.2 = (sum2 / ecc.0.max(1) as f64).sqrt();
        if ecc.0 == 0 {
            eccentricity_note = Some("the range file gives no target normals".to_string());
        } else {
            result = adjust(
                &mut net,
                datum,
                options,
                "after the eccentricity correction",
            )?;
            progress(&format!(
                "eccentricity applied to {} observations (max {:.4} px): σ0 {:.3}",
                ecc.0, ecc.1, result.sigma0
            ));
        }
    } else {
        eccentricity_note = Some("the range file gives no target radius".to_string());
    }

    // Per-image summaries (final identification counts; residuals of the final adjustment).
    let mut sum2 = vec![0.0; net.images.len()];
    let mut count = vec![0usize; net.images.len()];
    for (o, r) in net.observations.iter().zip(&result.residuals_mm) {
        sum2[o.image] += (r[0] / pitch).powi(2) + (r[1] / pitch).powi(2);
        count[o.image] += 1;
    }
    let images = detections
        .iter()
        .enumerate()
        .map(|(k, d)| ImageSummary {
            name: d.name.clone(),
            detected: d.points_px.len(),
            coded: d.points_px.iter().filter(|p| p.1.is_some()).count(),
            rejected_blobs: d.rejected_blobs,
            coded_identified: ids[k].coded,
            plain_identified: ids[k].plain,
            unmatched: ids[k].unmatched,
            ambiguous: ids[k].ambiguous,
            observations: count[k],
            resection_rms_px: resection_rms_px[k],
            residual_rms_px: (sum2[k] / (2 * count[k]).max(1) as f64).sqrt(),
        })
        .collect();
    let rms_px = (sum2.iter().sum::<f64>() / count.iter().sum::<usize>().max(1) as f64).sqrt();
    Ok(ImageCalibration {
        network: net,
        result,
        images,
        rms_px,
        excluded: Vec::new(),
        image_size_px: size,
        initial_focal_mm,
        datum,
        control_points,
        sigma0_first,
        sigma0_before_eccentricity,
        rejected_observations,
        eccentricity_corrected: ecc.0,
        eccentricity_max_px: ecc.1,
        eccentricity_rms_px: ecc.2,
        eccentricity_note,
    })
}

/// Do all range targets lie in one plane `Z = const` (a sheet or a board)?
fn is_planar(range: &TargetRangeSpec) -> bool {
    let z: Vec<f64> = range.targets.iter().map(|t| t.position.z).collect();
    let extent = range
        .targets
        .iter()
        .map(|t| t.position.x.abs().max(t.position.y.abs()))
        .fold(0.0, f64::max);
    let (lo, hi) = z
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    hi - lo <= 1e-9 * extent.max(1.0)
}

/// The initial principal distance (mm) on a planar range: Zhang's closed form from the
/// homographies of every image's coded targets, principal point at the frame centre
/// ([`crate::homography`]).
fn planar_focal(
    measured: &[Measured],
    coded: &[Vec<(usize, usize)>],
    range: &TargetRangeSpec,
    size: [usize; 2],
    pitch: f64,
) -> Result<f64, CalibError> {
    let homographies: Vec<_> = measured
        .iter()
        .zip(coded)
        .filter_map(|(m, c)| {
            let board: Vec<[f64; 2]> = c
                .iter()
                .map(|&(_, t)| [range.targets[t].position.x, range.targets[t].position.y])
                .collect();
            let image: Vec<[f64; 2]> = c.iter().map(|&(d, _)| m.points[d].0).collect();
            homography(&board, &image)
        })
        .collect();
    principal_distance_from_homographies(
        &homographies,
        [size[0] as f64 * pitch / 2.0, size[1] as f64 * pitch / 2.0],
    )
}

fn check_options(o: &ImageCalibrationOptions) -> Result<(), CalibError> {
    let bad = |name: &'static str, value: f64, message: &'static str| {
        Err(CalibError::InvalidOption {
            name,
            value,
            message,
        })
    };
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !positive(o.pixel_mm) {
        return bad("pixel_mm", o.pixel_mm, "must be positive");
    }
    if let Some(f) = o.focal_mm {
        if !positive(f) {
            return bad("focal_mm", f, "must be positive");
        }
    }
    if !positive(o.sigma_px) {
        return bad("sigma_px", o.sigma_px, "must be positive");
    }
    if !positive(o.first_gate_px) || !positive(o.final_gate_px) {
        return bad(
            "gate_px",
            o.first_gate_px.min(o.final_gate_px),
            "must be positive",
        );
    }
    if !(o.ambiguity_ratio.is_finite() && o.ambiguity_ratio >= 1.0) {
        return bad("ambiguity_ratio", o.ambiguity_ratio, "must be ≥ 1");
    }
    if !positive(o.reject_sigma) {
        return bad("reject_sigma", o.reject_sigma, "must be positive");
    }
    if !o.estimate[io::C] {
        return bad("estimate", 0.0, "a calibration estimates at least c");
    }
    Ok(())
}

fn datum_name(d: Datum) -> &'static str {
    match d {
        Datum::Control => "datum: weighted control",
        Datum::Inner => "datum: inner constraints",
    }
}

fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

type Pose = (UnitQuaternion<f64>, Point3<f64>);

/// Resection from `(sensor mm, range index)` pairs, dropping the worst point while it exceeds
/// [`RESECTION_OUTLIER_FACTOR`] × the median residual. Returns the pose and the RMS (≈ rad).
fn robust_resection(
    iop: &InteriorOrientation,
    pairs: &[([f64; 2], usize)],
    range: &TargetRangeSpec,
) -> Result<(Pose, f64), CalibError> {
    let mut used: Vec<([f64; 2], usize)> = pairs.to_vec();
    loop {
        let points: Vec<Point3<f64>> = used.iter().map(|p| range.targets[p.1].position).collect();
        let rays: Vec<Vector3<f64>> = used
            .iter()
            .map(|p| iop.ray_in_cam(p.0, Affinity::Additive))
            .collect();
        let r = resect(&points, &rays)?;
        let med = median(&r.residuals).max(1e-6);
        let (worst, &worst_r) = r
            .residuals
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap_or((0, &0.0));
        if worst_r > RESECTION_OUTLIER_FACTOR * med && used.len() > MIN_CODED_PER_IMAGE {
            used.remove(worst);
            continue;
        }
        let pose = (r.pose.rot_cam_from_map_quaternion(), r.pose.centre_in_map);
        return Ok((pose, r.rms));
    }
}

/// The principal distance minimising the resection RMS of one image: a geometric grid over
/// `[0.3, 3] · d` (d the sensor diagonal), refined by golden-section search.
fn search_focal(
    iop: &InteriorOrientation,
    measured: &Measured,
    coded: &[(usize, usize)],
    range: &TargetRangeSpec,
    size: [usize; 2],
    pitch: f64,
) -> f64 {
    let pairs: Vec<([f64; 2], usize)> = coded
        .iter()
        .map(|&(d, t)| (measured.points[d].0, t))
        .collect();
    let cost = |c: f64| {
        let mut iop = *iop;
        iop[io::C] = c;
        // Tangent-plane RMS · c: an image-plane residual (mm), comparable across c.
        robust_resection(&iop, &pairs, range).map_or(f64::INFINITY, |(_, rms)| rms * c)
    };
    let diag = ((size[0] * size[0] + size[1] * size[1]) as f64).sqrt() * pitch;
    let (lo, hi) = (0.3 * diag, 3.0 * diag);
    let ratio = (hi / lo).powf(1.0 / FOCAL_SEARCH_STEPS as f64);
    let grid: Vec<f64> = (0..=FOCAL_SEARCH_STEPS)
        .map(|k| lo * ratio.powi(k as i32))
        .collect();
    let costs: Vec<f64> = grid.iter().map(|&c| cost(c)).collect();
    let best = (0..grid.len())
        .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
        .unwrap_or(0);
    let (mut a, mut b) = (
        grid[best.saturating_sub(1)],
        grid[(best + 1).min(grid.len() - 1)],
    );
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..30 {
        let (x1, x2) = (b - g * (b - a), a + g * (b - a));
        if cost(x1) < cost(x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    0.5 * (a + b)
}

/// The sensor point (mm) of a map point in image `k` of `net` (camera 0), `None` behind the
/// camera or far outside the frame.
fn project(net: &Network, k: usize, point: &Point3<f64>, size_mm: [f64; 2]) -> Option<[f64; 2]> {
    let im = &net.images[k];
    let iop = &net.cameras[0].iop;
    let p = im.rot_cam_from_map * (point - im.centre_in_map);
    if p.z.is_nan() || p.z >= 0.0 {
        return None;
    }
    let c = iop[io::C];
    let ideal = [-c * p.x / p.z, -c * p.y / p.z];
    if ideal[0].abs() > 0.75 * size_mm[0] || ideal[1].abs() > 0.75 * size_mm[1] {
        return None;
    }
    Some(sensor_point_from_ideal(iop.as_slice(), ideal))
}

/// Identifies the detections of image `k` (module doc, steps 1 and 4) with the network's
/// current camera and pose of the image.
#[allow(clippy::too_many_arguments)]
fn identify(
    net: &Network,
    k: usize,
    measured: &Measured,
    coded: &[(usize, usize)],
    range: &TargetRangeSpec,
    size: [usize; 2],
    gate_px: f64,
    options: &ImageCalibrationOptions,
) -> Identified {
    let pitch = options.pixel_mm;
    let size_mm = [size[0] as f64 * pitch, size[1] as f64 * pitch];
    let mut out = Identified::default();
    let mut taken = vec![false; range.targets.len()];
    for &(det, t) in coded {
        out.by_detection.insert(det, t);
        taken[t] = true;
    }
    out.coded = coded.len();
    // Projections of the targets not identified by code (px).
    let margin = 0.05 * size[0].max(size[1]) as f64;
    let projected: Vec<(usize, [f64; 2])> = range
        .targets
        .iter()
        .enumerate()
        .filter(|(t, _)| !taken[*t])
        .filter_map(|(t, target)| {
            let s = project(net, k, &target.position, size_mm)?;
            let px = [s[0] / pitch, s[1] / pitch];
            let inside = px[0] > -margin
                && px[1] > -margin
                && px[0] < size[0] as f64 + margin
                && px[1] < size[1] as f64 + margin;
            inside.then_some((t, px))
        })
        .collect();
    let mut claims: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for (det, (mm, _)) in measured.points.iter().enumerate() {
        if out.by_detection.contains_key(&det) {
            continue;
        }
        let px = [mm[0] / pitch, mm[1] / pitch];
        let (mut best, mut d1, mut d2) = (usize::MAX, f64::INFINITY, f64::INFINITY);
        for &(t, q) in &projected {
            let d = ((px[0] - q[0]).powi(2) + (px[1] - q[1]).powi(2)).sqrt();
            if d < d1 {
                d2 = d1;
                d1 = d;
                best = t;
            } else if d < d2 {
                d2 = d;
            }
        }
        if d1 > gate_px {
            out.unmatched += 1;
        } else if d2 < options.ambiguity_ratio * d1.max(0.05 * gate_px) {
            out.ambiguous += 1;
        } else {
            claims.entry(best).or_default().push(det);
        }
    }
    for (t, dets) in claims {
        if dets.len() == 1 {
            out.by_detection.insert(dets[0], t);
            out.plain += 1;
        } else {
            out.ambiguous += dets.len();
        }
    }
    out
}

/// The network of the identified observations: camera and images of `net`, the range targets
/// seen in ≥ 2 images (control targets with a σ: in ≥ 1) at their range coordinates.
fn build_network(
    mut net: Network,
    range: &TargetRangeSpec,
    measured: &[Measured],
    ids: &[Identified],
    options: &ImageCalibrationOptions,
) -> (Network, Datum, usize) {
    let sigma_mm = options.sigma_px * options.pixel_mm;
    let mut rays = vec![0usize; range.targets.len()];
    for id in ids {
        for &t in id.by_detection.values() {
            rays[t] += 1;
        }
    }
    let use_control = options.datum == Datum::Control;
    let is_control = |t: &RangeTarget| use_control && t.sigma.is_some();
    let mut point_of = vec![usize::MAX; range.targets.len()];
    net.points.clear();
    net.observations.clear();
    let mut control = 0;
    for (t, target) in range.targets.iter().enumerate() {
        let needed = if is_control(target) { 1 } else { 2 };
        if rays[t] < needed {
            continue;
        }
        point_of[t] = net.points.len();
        let kind = match target.sigma {
            Some(s) if use_control => {
                control += 1;
                if s > 0.0 {
                    PointKind::ControlWeighted { sigma: [s; 3] }
                } else {
                    PointKind::ControlFixed
                }
            }
            _ => PointKind::Tie,
        };
        net.points.push(ObjectPoint {
            id: target.id,
            position: target.position,
            reference: target.position,
            kind,
        });
    }
    let datum = if use_control && control >= 3 {
        Datum::Control
    } else {
        // Too little control: every point a tie point, inner constraints.
        for p in &mut net.points {
            p.kind = PointKind::Tie;
        }
        Datum::Inner
    };
    for (k, id) in ids.iter().enumerate() {
        for (&det, &t) in &id.by_detection {
            if point_of[t] == usize::MAX {
                continue;
            }
            net.observations.push(Observation {
                image: k,
                point: point_of[t],
                sensor_mm: measured[k].points[det].0,
                sigma_mm,
            });
        }
    }
    drop_weak_points(&mut net);
    let control = if datum == Datum::Control { control } else { 0 };
    (net, datum, control)
}

/// Removes tie points with fewer than two observations (and re-indexes the observations).
fn drop_weak_points(net: &mut Network) {
    let mut rays = vec![0usize; net.points.len()];
    for o in &net.observations {
        rays[o.point] += 1;
    }
    let keep: Vec<bool> = net
        .points
        .iter()
        .zip(&rays)
        .map(|(p, &n)| n >= 2 || (n >= 1 && !matches!(p.kind, PointKind::Tie)))
        .collect();
    if keep.iter().all(|&k| k) {
        return;
    }
    let mut new_index = vec![usize::MAX; net.points.len()];
    let mut points = Vec::new();
    for (k, p) in net.points.iter().enumerate() {
        if keep[k] {
            new_index[k] = points.len();
            points.push(p.clone());
        }
    }
    net.points = points;
    net.observations.retain(|o| keep[o.point]);
    for o in &mut net.observations {
        o.point = new_index[o.point];
    }
}

fn adjust(
    net: &mut Network,
    datum: Datum,
    options: &ImageCalibrationOptions,
    stage: &'static str,
) -> Result<AdjustmentResult, ImageCalibrationError> {
    match datum {
        Datum::Control => net.adjust(&options.solver),
        Datum::Inner => net.adjust_free_network(&options.solver),
    }
    .map_err(|source| ImageCalibrationError::Adjustment { stage, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_are_checked() {
        let range = TargetRangeSpec::default();
        let bad = ImageCalibrationOptions {
            pixel_mm: -1.0,
            ..ImageCalibrationOptions::default()
        };
        let e = calibrate_from_detections(&range, &[], &bad, &mut |_| {}).unwrap_err();
        assert!(e.to_string().contains("pixel_mm"), "{e}");
        let e = calibrate_from_detections(
            &range,
            &[],
            &ImageCalibrationOptions::default(),
            &mut |_| {},
        )
        .unwrap_err();
        assert!(matches!(
            e,
            CalibError::ImageCalibration(ImageCalibrationError::TooFewImages { .. })
        ));
    }

    #[test]
    fn median_of_finite_values() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert!(median(&[]).is_nan());
    }
}
