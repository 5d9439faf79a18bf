//! The PhotoModeler-style calibration sheet: black dots on white paper, four of them marked by
//! arc segments around the dot — 1, 2, 3 or 4 segments for the control points 1001, 1002,
//! 1003, 1004 — on a range file that gives every dot's sheet coordinates.
//!
//! ## Pipeline ([`detect_pm_sheet`])
//!
//! 1. **Dots** ([`super::detect_targets`] on the inverted image): dark on light, so the
//!    image is inverted (`max − v`) and thresholded adaptively (a pixel is a candidate when it
//!    exceeds the mean of the surrounding block by [`SheetOptions::delta`] DN: uneven light and
//!    the wooden floor around the sheet do not matter); the detector's rejections (partial,
//!    merged, elongated, not elliptic, asymmetric, too small or large) remove the arc segments
//!    and the clutter.
//! 2. **Marks**: around every dot the inverted image is sampled on the dot's ellipse scaled by
//!    `s ∈ ` [`MARK_SCALES`] (the arcs' band); samples above the dot's half level
//!    (`background + peak / 2`) are dark paint. An ordinary dot has no dark run at any scale;
//!    a mark has `k` runs (`k` = 1…4) at most scales (at least 3 of them, more than half as
//!    many as show none). The mark with `k` runs is target `1000 + k`. An image needs at least
//!    one candidate per `k`; every choice of one candidate per `k` is tried (a dot at the
//!    sheet's edge may show one dark run against the floor) and the choice that identifies the
//!    most dots (step 3) is kept, when it identifies at least half of them.
//! 3. **Identification**: the homography sheet → image from the four marks
//!    ([`crate::homography`]) projects every range target; a dot is the target whose
//!    projection is nearest, within 0.3 × the projected distance to that target's nearest
//!    neighbour, unique both ways. The homography is refitted on all identified dots and the
//!    matching repeated with a gate of 0.2 (lens distortion is left for the adjustment).
//!
//! Pixel convention: integers at pixel centres ([`super::grey`]).

use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::detect::{detect_targets, DetectOptions, Threshold};
use super::grey::GreyImage;
use crate::error::CalibError;
use crate::homography::homography;
use crate::target_range::TargetRangeSpec;

/// Scales of the mark ring (× the dot's semi-axes).
pub const MARK_SCALES: [f64; 12] = [1.8, 2.0, 2.2, 2.4, 2.6, 2.8, 3.0, 3.3, 3.6, 3.9, 4.2, 4.5];
/// Samples per ring.
const RING_SAMPLES: usize = 120;
/// Id of the mark with `k` arc segments: `MARK_ID_BASE + k`.
pub const MARK_ID_BASE: u32 = 1000;

/// Options of [`detect_pm_sheet`].
#[derive(Debug, Clone, PartialEq)]
pub struct SheetOptions {
    /// The dot detector's options (threshold replaced by the adaptive one below).
    pub detect: DetectOptions,
    /// Adaptive threshold: block radius (px) and the excess over the block mean (8-bit DN).
    pub block_radius: u32,
    pub delta: i32,
}

impl Default for SheetOptions {
    fn default() -> Self {
        Self {
            detect: DetectOptions {
                decode: false,
                max_fit_rms_px: 0.5,
                min_area_px: 20,
                ..DetectOptions::default()
            },
            block_radius: 40,
            delta: 40,
        }
    }
}

/// One identified dot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SheetPoint {
    pub id: u32,
    /// Ellipse-fit centre (px, integers at pixel centres).
    pub px: [f64; 2],
    pub sigma_px: f64,
    /// Semi-axes (px) and edge-fit RMS (px) of the dot.
    pub semi_axes_px: [f64; 2],
    pub fit_rms_px: f64,
    /// The dot's darkness below the paper (DN: the peak of the inverted image above its
    /// background).
    pub contrast: f64,
}

/// Whether the sheet was oriented.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SheetStatus {
    Oriented,
    /// The detector found no dot at all (its threshold met nothing): `candidates` blobs, all
    /// rejected or too small.
    NoDots {
        candidates: usize,
    },
    /// The marks found, by number of arcs (index k − 1: how many dots had k arcs).
    MarksNotFound {
        found: [usize; 4],
    },
}

impl std::fmt::Display for SheetStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SheetStatus::Oriented => write!(f, "oriented"),
            SheetStatus::NoDots { candidates } => write!(
                f,
                "no dots found ({candidates} blob(s) above the adaptive threshold, none a dot)"
            ),
            SheetStatus::MarksNotFound { found } => write!(
                f,
                "the four reference marks were not found once each (marks with 1–4 arcs: {:?})",
                found
            ),
        }
    }
}

/// The result of [`detect_pm_sheet`] on one image.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetDetection {
    pub image: String,
    pub width: usize,
    pub height: usize,
    /// Dots accepted by the detector, and blobs it rejected (arc segments among them).
    pub dots: usize,
    pub rejected_blobs: usize,
    pub status: SheetStatus,
    /// Identified dots (empty unless oriented), marks included.
    pub points: Vec<SheetPoint>,
    /// Dots not identified (no projection within the gate, or ambiguous).
    pub unidentified: usize,
}

/// The inverted image (`max − v`).
fn inverted(image: &GreyImage) -> GreyImage {
    match image {
        GreyImage::Eight(i) => {
            let mut j = i.clone();
            j.iter_mut().for_each(|v| *v = 255 - *v);
            GreyImage::Eight(j)
        }
        GreyImage::Sixteen(i) => {
            let mut j = i.clone();
            j.iter_mut().for_each(|v| *v = 65535 - *v);
            GreyImage::Sixteen(j)
        }
    }
}

/// Dark runs on the ring of scale `scale` around a dot (module doc, step 2).
fn arc_runs(
    image: &GreyImage,
    ellipse: &super::ellipse::Ellipse,
    scale: f64,
    level: f64,
) -> Option<usize> {
    let mut dark = [false; RING_SAMPLES];
    for (k, d) in dark.iter_mut().enumerate() {
        let t = 2.0 * std::f64::consts::PI * k as f64 / RING_SAMPLES as f64;
        let p = ellipse.point(t, scale);
        if !(p[0] >= 0.0 && p[1] >= 0.0) {
            return None;
        }
        *d = image.get(p[0].round() as usize, p[1].round() as usize)? > level;
    }
    if dark.iter().all(|&d| d) {
        return Some(0);
    }
    // Runs of dark samples at least 3 samples long (circular).
    let start = (0..RING_SAMPLES).find(|&k| !dark[k])?;
    let (mut runs, mut len) = (0, 0);
    for i in 1..=RING_SAMPLES {
        if dark[(start + i) % RING_SAMPLES] {
            len += 1;
        } else {
            if len >= 3 {
                runs += 1;
            }
            len = 0;
        }
    }
    Some(runs)
}

/// Combinations of mark candidates tried at most.
const MAX_MARK_CHOICES: usize = 256;

/// Dots identified: detection → range index, and the dots left unidentified.
struct Identification {
    assigned: BTreeMap<usize, usize>,
    unidentified: usize,
}

/// Identifies the dots at `centres` (module doc, step 3): the homography from the pairs of
/// `pairs` (detection → range index), the marks `fixed` kept, every other dot matched to the
/// nearest projection within `gate` × that target's nearest projected neighbour distance.
fn identify(
    range: &TargetRangeSpec,
    centres: &[[f64; 2]],
    fixed: &BTreeMap<usize, usize>,
    pairs: &BTreeMap<usize, usize>,
    gate: f64,
) -> Option<Identification> {
    let (s, p): (Vec<[f64; 2]>, Vec<[f64; 2]>) = pairs
        .iter()
        .map(|(&d, &t)| {
            let q = range.targets[t].position;
            ([q.x, q.y], centres[d])
        })
        .unzip();
    let h = homography(&s, &p)?;
    let projected: Vec<Option<[f64; 2]>> = range
        .targets
        .iter()
        .map(|t| {
            // Ids are numbered as u32 in the observations; a larger one cannot be a dot.
            u32::try_from(t.id).ok()?;
            let v = h * Vector3::new(t.position.x, t.position.y, 1.0);
            (v.z.abs() > f64::EPSILON).then(|| [v.x / v.z, v.y / v.z])
        })
        .collect();
    let dist = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let radius: Vec<f64> = projected
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let Some(p) = p else {
                return 0.0;
            };
            projected
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .filter_map(|(_, q)| q.map(|q| dist(*p, q)))
                .fold(f64::INFINITY, f64::min)
                * gate
        })
        .collect();
    let is_mark: Vec<bool> = (0..range.targets.len())
        .map(|t| fixed.values().any(|&m| m == t))
        .collect();
    let mut claims: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    let mut unidentified = 0;
    for (d, &c) in centres.iter().enumerate() {
        if fixed.contains_key(&d) {
            continue;
        }
        let best = projected
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.map(|p| (i, dist(c, p))))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((i, r)) if r < radius[i] && !is_mark[i] => claims.entry(i).or_default().push(d),
            _ => unidentified += 1,
        }
    }
    let mut assigned = fixed.clone();
    for (t, ds) in claims {
        if ds.len() == 1 {
            assigned.insert(ds[0], t);
        } else {
            unidentified += ds.len();
        }
    }
    Some(Identification {
        assigned,
        unidentified,
    })
}

/// Detects and identifies the sheet `range` in `image` (module doc).
pub fn detect_pm_sheet(
    image: &GreyImage,
    name: &str,
    range: &TargetRangeSpec,
    options: &SheetOptions,
) -> Result<SheetDetection, CalibError> {
    let inv = inverted(image);
    let detect = DetectOptions {
        // imageproc 0.27 marks a pixel when `v ≥ mean − delta`: "exceeds by δ" is `−δ`.
        threshold: Threshold::Adaptive {
            block_radius: options.block_radius,
            delta: -options.delta,
        },
        ..options.detect
    };
    let found = match detect_targets(&inv, name, &detect) {
        Ok(found) => found,
        // An image without the sheet is reported and left out, not the end of a calibration.
        Err(CalibError::NoTargets { candidates, .. }) => {
            return Ok(SheetDetection {
                image: name.to_string(),
                width: image.width(),
                height: image.height(),
                dots: 0,
                rejected_blobs: 0,
                status: SheetStatus::NoDots { candidates },
                points: Vec::new(),
                unidentified: 0,
            })
        }
        Err(e) => return Err(e),
    };
    let mut result = SheetDetection {
        image: name.to_string(),
        width: found.width,
        height: found.height,
        dots: found.targets.len(),
        rejected_blobs: found.rejected.len(),
        status: SheetStatus::MarksNotFound { found: [0; 4] },
        points: Vec::new(),
        unidentified: 0,
    };
    // Marks.
    let mut marks: [Vec<usize>; 4] = Default::default();
    for (k, t) in found.targets.iter().enumerate() {
        let Some(e) = &t.ellipse else {
            continue;
        };
        let level = t.background + 0.5 * t.peak;
        let mut votes = [0usize; 5];
        for &s in &MARK_SCALES {
            if let Some(r) = arc_runs(&inv, e, s, level) {
                votes[r.min(4)] += 1;
            }
        }
        let (best, &n) = votes[1..]
            .iter()
            .enumerate()
            .max_by_key(|(i, &v)| (v, usize::MAX - i))
            .unwrap_or((0, &0));
        if n >= 3 && n > votes[0] / 2 {
            marks[best].push(k);
        }
    }
    let counts = [
        marks[0].len(),
        marks[1].len(),
        marks[2].len(),
        marks[3].len(),
    ];
    let index_of_id: BTreeMap<u64, usize> = range
        .targets
        .iter()
        .enumerate()
        .map(|(k, t)| (t.id, k))
        .collect();
    let mark_targets: Option<Vec<usize>> = (1..=4u64)
        .map(|k| index_of_id.get(&(u64::from(MARK_ID_BASE) + k)).copied())
        .collect();
    let (Some(mark_targets), true) = (mark_targets, counts.iter().all(|&n| n >= 1)) else {
        result.status = SheetStatus::MarksNotFound { found: counts };
        return Ok(result);
    };
    let centres: Vec<[f64; 2]> = found.targets.iter().map(|t| t.centre_px()).collect();
    // Every choice of one dot per arc count (a dot at the sheet's edge may show one dark run
    // against the floor): the one that identifies the most dots is the sheet's.
    let mut best: Option<Identification> = None;
    let mut choices = 0;
    for &a in &marks[0] {
        for &b in &marks[1] {
            for &c in &marks[2] {
                for &d in &marks[3] {
                    choices += 1;
                    if choices > MAX_MARK_CHOICES {
                        break;
                    }
                    let fixed: BTreeMap<usize, usize> = [a, b, c, d]
                        .into_iter()
                        .zip(mark_targets.iter().copied())
                        .collect();
                    if fixed.len() < 4 {
                        continue;
                    }
                    let Some(mut id) = identify(range, &centres, &fixed, &fixed, 0.3) else {
                        continue;
                    };
                    if let Some(refined) = identify(range, &centres, &fixed, &id.assigned, 0.2) {
                        id = refined;
                    }
                    if best
                        .as_ref()
                        .is_none_or(|b| id.assigned.len() > b.assigned.len())
                    {
                        best = Some(id);
                    }
                }
            }
        }
    }
    // At least half of the dots must be identified for the sheet to count as oriented.
    let Some(best) = best.filter(|b| 2 * b.assigned.len() >= centres.len()) else {
        result.status = SheetStatus::MarksNotFound { found: counts };
        return Ok(result);
    };
    let assigned = best.assigned;
    result.unidentified = best.unidentified;
    result.status = SheetStatus::Oriented;
    result.points = assigned
        .iter()
        .map(|(&d, &t)| {
            let target = &found.targets[d];
            let axes = target
                .ellipse
                .map_or([0.0; 2], |e| [e.semi_major, e.semi_minor]);
            SheetPoint {
                id: u32::try_from(range.targets[t].id).unwrap_or(u32::MAX),
                px: target.centre_px(),
                sigma_px: target.ellipse_sigma_px,
                semi_axes_px: axes,
                fit_rms_px: target.fit_rms_px,
                contrast: target.peak,
            }
        })
        .collect();
    Ok(result)
}
