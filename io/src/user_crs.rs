//! The control and check points of a DBAT project in the user's coordinate system
//! (`orient adjust --control-crs enu|geodetic|ecef|utm:ZONE[N|S]`), converted into the adjustment's map frame
//! (the local ENU tangent plane of `--origin` / `<meta><map_origin>`, seed eq. 6–7) before the
//! adjustment, and the adjusted coordinates written back in that system in the report and the
//! JSON (`points_in_crs`). The conversions are `orient_ins::crs::Crs` (geodetic → ECEF → ENU,
//! UTM by the inverse transverse Mercator; grid convergence, point scale and Earth curvature
//! included).
//!
//! Coordinates (the `x, y, z` columns of the control/check tables) and σ (`sx, sy, sz`, metres):
//! * `enu`: map x east, y north, z up (the default; nothing is converted);
//! * `geodetic`: latitude (deg), longitude (deg), ellipsoidal height (m) of WGS84; σ north,
//!   east, up;
//! * `ecef`: X, Y, Z (m, WGS84); σ along X, Y, Z;
//! * `utm:ZONE[N|S]`: easting, northing (m), ellipsoidal height (m); σ along grid east, north
//!   (grid metres), up.
//!
//! The σ are rotated into the map frame (`J diag(σ²) Jᵀ`); the adjustment weights each map axis
//! with the square root of that covariance's diagonal (its small off-diagonal terms, from the
//! tilt of the vertical and the grid convergence when σ east ≠ σ north, are dropped). A
//! point's σ are all given or all absent (a fixed point). The map origin: the one given
//! (`--origin LAT,LON[,H]`, or the project's `<meta><map_origin>`), or else the mean of the
//! control points (ellipsoid height of that mean; stated in the report).

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Point3;
use orient_ins::crs::Crs;
use orient_ins::{Ellipsoid, Geodetic, LocalFrame};
use serde::{Deserialize, Serialize};

use crate::dbat::{DbatScript, ObjectPoint};
use crate::IoError;

/// The user CRS of an adjustment and its map frame.
#[derive(Debug, Clone)]
pub struct UserCrs {
    pub crs: Crs,
    pub frame: LocalFrame,
    /// How the origin was found (for the report).
    pub origin_source: String,
    /// The given coordinates of the control and check points (id → user coordinates).
    pub given: Vec<(u64, &'static str, [f64; 3])>,
}

/// An error at point `p` (of `kind`) of `script`: its file and line, the point named.
fn at_point(script: &DbatScript, p: &ObjectPoint, kind: &str, message: String) -> IoError {
    let file = script.source_file(p.source);
    IoError::Inconsistent {
        file: format!("{file}:{}", p.line),
        message: format!("{kind} point {}: {message}", p.id),
    }
}

/// Converts the control and check points of `script` from `crs` into the map frame, in place
/// (positions and σ), and returns the frame. `origin`: the map origin given and where it came
/// from (for the report), else the mean of the control points.
pub fn convert(
    script: &mut DbatScript,
    crs: Crs,
    origin: Option<(Geodetic, String)>,
    project: &Path,
) -> Result<UserCrs, IoError> {
    let (origin, origin_source) = match origin {
        Some(o) => o,
        None => {
            let o = mean_origin(script, crs, project)?;
            (o, "the mean of the control points".to_string())
        }
    };
    let frame = LocalFrame::new(Ellipsoid::WGS84, origin);
    let mut given = Vec::new();
    let script_view = script.clone();
    for (kind, points) in [
        ("control", &mut script.control_points),
        ("check", &mut script.check_points),
    ] {
        for p in points.iter_mut() {
            let at = |message: String| at_point(&script_view, p, kind, message);
            let map = crs
                .to_map(&frame, p.pos)
                .map_err(|e| at(format!("fields `x, y, z` in --control-crs {crs}: {e}")))?;
            let sigma = match p.sigma {
                [None, None, None] => None,
                [Some(a), Some(b), Some(c)] => Some([a, b, c]),
                _ => return Err(at(format!(
                    "with --control-crs {crs} a point has σ on all three coordinates or on none (its axes are mixed by the conversion)"
                ))),
            };
            if let Some(s) = sigma {
                let cov = crs
                    .covariance_in_map(&frame, p.pos, s)
                    .map_err(|e| at(format!("σ in --control-crs {crs}: {e}")))?;
                p.sigma = [0, 1, 2].map(|a| Some(cov[(a, a)].max(0.0).sqrt()));
            }
            given.push((p.id, kind, p.pos));
            p.pos = [map.x, map.y, map.z];
        }
    }
    Ok(UserCrs {
        crs,
        frame,
        origin_source,
        given,
    })
}

/// The origin at the mean of the control points (or of the check points without control).
fn mean_origin(script: &DbatScript, crs: Crs, project: &Path) -> Result<Geodetic, IoError> {
    let points: Vec<&ObjectPoint> = if script.control_points.is_empty() {
        script.check_points.iter().collect()
    } else {
        script.control_points.iter().collect()
    };
    if points.is_empty() {
        return Err(IoError::Inconsistent {
            file: project.display().to_string(),
            message: format!(
                "--control-crs {crs} needs a map origin: --origin LAT,LON[,H], <meta><map_origin>, or control points"
            ),
        });
    }
    // Any frame will do to go through ECEF: the mean is taken in ECEF.
    let earth = LocalFrame::new(Ellipsoid::WGS84, Geodetic::from_degrees(0.0, 0.0, 0.0));
    let mut sum = nalgebra::Vector3::zeros();
    for p in &points {
        let enu = crs.to_map(&earth, p.pos).map_err(|e| {
            at_point(
                script,
                p,
                "control",
                format!("fields `x, y, z` in --control-crs {crs}: {e}"),
            )
        })?;
        sum += earth.enu_to_ecef(&enu).coords;
    }
    let mean = Point3::from(sum / points.len() as f64);
    Ok(Ellipsoid::WGS84.ecef_to_geodetic(&mean))
}

impl UserCrs {
    /// The points of the report: `(id, kind, adjusted map point)` → rows in the user CRS.
    fn rows(&self, points: &[(u64, &'static str, Point3<f64>)]) -> Vec<Row> {
        points
            .iter()
            .map(|&(id, kind, p)| Row {
                id,
                kind,
                adjusted: self.crs.from_map(&self.frame, &p),
                given: self
                    .given
                    .iter()
                    .find(|(g, k, _)| *g == id && *k == kind)
                    .map(|g| g.2),
                map: p,
            })
            .collect()
    }

    /// The `points_in_crs` of the adjustment document: `(id, kind, adjusted map point)` in the
    /// user CRS.
    pub fn document(&self, points: &[(u64, &'static str, Point3<f64>)]) -> PointsInCrsDocument {
        let o = &self.frame.origin;
        PointsInCrsDocument {
            crs: self.crs.to_string(),
            axes: self.crs.axis_names().map(str::to_string),
            map_origin_deg_m: [o.lat.to_degrees(), o.lon.to_degrees(), o.height],
            map_origin_from: self.origin_source.clone(),
            points: self
                .rows(points)
                .into_iter()
                .map(|r| PointInCrs {
                    id: r.id,
                    kind: r.kind.to_string(),
                    coordinates: r.adjusted,
                    given: r.given,
                    map_m: r.map.coords.into(),
                })
                .collect(),
        }
    }
}

/// The control and check points in the user CRS (the adjustment document's `points_in_crs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointsInCrsDocument {
    /// `geodetic`, `ecef` or `utm:33N`.
    pub crs: String,
    /// The names (with units) of its three coordinates.
    pub axes: [String; 3],
    pub map_origin_deg_m: [f64; 3],
    /// Where the map origin came from (text).
    pub map_origin_from: String,
    pub points: Vec<PointInCrs>,
}

/// One point in the user CRS: adjusted and given coordinates (units of `axes`), map (m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointInCrs {
    pub id: u64,
    /// `control` or `check`.
    pub kind: String,
    pub coordinates: [f64; 3],
    pub given: Option<[f64; 3]>,
    pub map_m: [f64; 3],
}

impl PointsInCrsDocument {
    /// The report section.
    pub fn text(&self) -> String {
        let (o, axes) = (self.map_origin_deg_m, &self.axes);
        let mut t = String::new();
        let _ = writeln!(
            t,
            "\nControl and check points in {} ({}, {}, {}); map frame ENU at {:.9}°, {:.9}°, {:.3} m ({})",
            self.crs, axes[0], axes[1], axes[2], o[0], o[1], o[2], self.map_origin_from
        );
        let angular = self.crs == Crs::Geodetic.to_string();
        for r in &self.points {
            let c = r.coordinates;
            let _ = if angular {
                writeln!(
                    t,
                    "  {:>8} {:<7} {:15.10} {:15.10} {:12.4}",
                    r.id, r.kind, c[0], c[1], c[2]
                )
            } else {
                writeln!(
                    t,
                    "  {:>8} {:<7} {:15.4} {:15.4} {:12.4}",
                    r.id, r.kind, c[0], c[1], c[2]
                )
            };
        }
        t
    }
}

struct Row {
    id: u64,
    kind: &'static str,
    adjusted: [f64; 3],
    given: Option<[f64; 3]>,
    map: Point3<f64>,
}
