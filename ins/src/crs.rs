//! User coordinate reference systems and the map frame (seed eq. 6–7): the adjustment's object
//! space is a local tangent plane ([`LocalFrame`], ENU at an explicit origin); control and
//! check points may come in geodetic, ECEF or UTM coordinates, and results go back to them.
//!
//! | [`Crs`] | coordinates `(c1, c2, c3)` | σ `(s1, s2, s3)` (metres) |
//! |---|---|---|
//! | `Enu` | map x east, y north, z up (m) | along x, y, z |
//! | `Geodetic` | latitude φ (deg), longitude λ (deg), ellipsoidal height h (m) | north, east, up at the point |
//! | `Ecef` | X, Y, Z (m) | along X, Y, Z |
//! | `Utm { zone, north }` | easting E, northing N (m, grid), ellipsoidal height h (m) | along grid E, grid N (grid metres), up |
//!
//! To the map: geodetic → ECEF (`Ellipsoid::geodetic_to_ecef`) → ENU of the frame
//! (`LocalFrame::ecef_to_enu`); UTM first to geodetic by the inverse transverse Mercator
//! ([`TransverseMercator::utm`]). Every CRS but `Enu` goes through ECEF, so the **Earth
//! curvature** is exact: a point on the ellipsoid `d` away from the origin has map
//! `z ≈ −d²/(2R)` (−0.31 m at 2 km), and the map axes at a point differ from its local ENU by
//! the convergence of the verticals. The **grid convergence** γ of UTM (the angle from true
//! north to grid north, clockwise; Karney's convention of [`crate::tmerc`]) and the point scale
//! `k` enter the σ: grid north points at true azimuth γ, and a grid length is `k` times the
//! ground length.
//!
//! σ: the covariance in the map frame is `J diag(s²) Jᵀ` with `J` the Jacobian of the map
//! coordinates with respect to the metric axes of the table:
//!
//! ```text
//! Enu:       J = I
//! Ecef:      J = R_me = R_ecef_from_enu(origin)ᵀ
//! Geodetic:  J = R_me · R_ecef_from_enu(φ, λ) · P,   P = [e_N e_E e_U] (columns: north, east, up in ENU)
//! Utm:       J = R_me · R_ecef_from_enu(φ, λ) · [ (cos γ, −sin γ, 0)/k, (sin γ, cos γ, 0)/k, (0, 0, 1) ]
//! ```
//!
//! Heights are ellipsoidal (no geoid): a user with orthometric heights adds the geoid
//! undulation first.

pub use crate::error::CrsError;
use nalgebra::{Matrix3, Point3, Vector3};

use crate::error::InsError;
use crate::geodesy::{rot_ecef_from_enu, Geodetic, LocalFrame};
use crate::tmerc::TransverseMercator;

/// Largest distance of a UTM point from its central meridian (m of grid easting from 500 km)
/// that is converted: the transverse Mercator series holds to 1 mm within 3 900 km; beyond
/// ~1 000 km a point is not in the zone in any practical sense.
pub const UTM_MAX_OFFSET_M: f64 = 3_900_000.0;

/// A coordinate reference system of user coordinates (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crs {
    /// The map frame itself: local ENU at the frame's origin.
    Enu,
    /// Latitude (deg), longitude (deg), ellipsoidal height (m) on the frame's ellipsoid.
    Geodetic,
    /// Earth-centred, Earth-fixed X, Y, Z (m) of the frame's ellipsoid.
    Ecef,
    /// UTM grid easting, northing (m) of `zone` (1–60) in the northern or southern
    /// hemisphere, ellipsoidal height (m).
    Utm { zone: u8, north: bool },
}

impl std::str::FromStr for Crs {
    type Err = InsError;

    /// `enu` (also `map`), `geodetic` (also `llh`), `ecef`, `utm:ZONE[N|S]` (zone 1–60,
    /// hemisphere N by default; `utm17n` and `utm:17 N` are accepted too). Case-insensitive.
    fn from_str(text: &str) -> Result<Self, InsError> {
        let name = text.trim().to_ascii_lowercase();
        match name.as_str() {
            "enu" | "map" => return Ok(Crs::Enu),
            "geodetic" | "llh" => return Ok(Crs::Geodetic),
            "ecef" => return Ok(Crs::Ecef),
            _ => {}
        }
        let Some(rest) = name.strip_prefix("utm") else {
            return Err(CrsError::UnknownName {
                name: text.to_string(),
            }
            .into());
        };
        let zone_text = rest.trim_start_matches(':').trim();
        let bad = || CrsError::BadZone {
            name: text.to_string(),
            zone: zone_text.to_string(),
        };
        let (digits, north) = match zone_text.chars().last() {
            Some('n') => (&zone_text[..zone_text.len() - 1], true),
            Some('s') => (&zone_text[..zone_text.len() - 1], false),
            Some(_) => (zone_text, true),
            None => return Err(bad().into()),
        };
        let digits = digits.trim();
        if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
            return Err(bad().into());
        }
        match digits.parse::<u8>() {
            Ok(zone) if (1..=60).contains(&zone) => Ok(Crs::Utm { zone, north }),
            _ => Err(bad().into()),
        }
    }
}

impl std::fmt::Display for Crs {
    /// The name [`Crs::from_str`](std::str::FromStr) reads: `enu`, `geodetic`, `ecef`,
    /// `utm:17N`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Crs::Enu => write!(f, "enu"),
            Crs::Geodetic => write!(f, "geodetic"),
            Crs::Ecef => write!(f, "ecef"),
            Crs::Utm { zone, north } => write!(f, "utm:{zone}{}", if *north { 'N' } else { 'S' }),
        }
    }
}

/// Zone and hemisphere of a UTM CRS (zone 0 for the others, never asked for).
fn utm_of(crs: &Crs) -> (u8, bool) {
    match *crs {
        Crs::Utm { zone, north } => (zone, north),
        _ => (0, true),
    }
}

impl Crs {
    /// The names of the three coordinates (for messages and reports).
    pub fn axis_names(&self) -> [&'static str; 3] {
        match self {
            Crs::Enu => ["x (east)", "y (north)", "z (up)"],
            Crs::Geodetic => ["latitude", "longitude", "height"],
            Crs::Ecef => ["X", "Y", "Z"],
            Crs::Utm { .. } => ["easting", "northing", "height"],
        }
    }

    /// The geodetic position of user coordinates of a geographic or projected CRS (checked).
    fn geodetic_of(&self, frame: &LocalFrame, c: [f64; 3]) -> Result<Option<Geodetic>, CrsError> {
        for (index, value) in c.iter().enumerate() {
            if !value.is_finite() {
                return Err(CrsError::NotFinite {
                    index,
                    what: self.axis_names()[index],
                    value: *value,
                });
            }
        }
        match self {
            Crs::Geodetic => {
                if !(-90.0..=90.0).contains(&c[0]) {
                    return Err(CrsError::LatitudeOutOfRange { lat_deg: c[0] });
                }
                if !(-180.0..=360.0).contains(&c[1]) {
                    return Err(CrsError::LongitudeOutOfRange { lon_deg: c[1] });
                }
                Ok(Some(Geodetic::from_degrees(c[0], c[1], c[2])))
            }
            Crs::Utm { .. } => {
                if (c[0] - 500_000.0).abs() > UTM_MAX_OFFSET_M {
                    return Err(CrsError::EastingOutOfRange {
                        easting: c[0],
                        max: UTM_MAX_OFFSET_M,
                    });
                }
                let (zone, north) = utm_of(self);
                let tm = TransverseMercator::utm(frame.ellipsoid, zone, north);
                let (lat, lon) = tm.inverse(c[0], c[1]);
                if !(lat.is_finite() && lon.is_finite()) {
                    return Err(CrsError::NotFinite {
                        index: 1,
                        what: "northing",
                        value: c[1],
                    });
                }
                Ok(Some(Geodetic {
                    lat,
                    lon,
                    height: c[2],
                }))
            }
            Crs::Enu | Crs::Ecef => Ok(None),
        }
    }

    /// User coordinates → map frame `frame` (see the module doc).
    pub fn to_map(&self, frame: &LocalFrame, c: [f64; 3]) -> Result<Point3<f64>, InsError> {
        let g = self.geodetic_of(frame, c)?;
        Ok(match (self, g) {
            (Crs::Enu, _) => Point3::from(c),
            (Crs::Ecef, _) => frame.ecef_to_enu(&Point3::from(c)),
            (_, Some(g)) => frame.geodetic_to_enu(&g),
            (_, None) => Point3::from(c),
        })
    }

    /// Map frame → user coordinates (the inverse of [`Self::to_map`]; longitudes in
    /// (−180°, 180°]).
    pub fn from_map(&self, frame: &LocalFrame, p: &Point3<f64>) -> [f64; 3] {
        match self {
            Crs::Enu => [p.x, p.y, p.z],
            Crs::Ecef => {
                let e = frame.enu_to_ecef(p);
                [e.x, e.y, e.z]
            }
            Crs::Geodetic => {
                let g = frame.enu_to_geodetic(p);
                [g.lat.to_degrees(), g.lon.to_degrees(), g.height]
            }
            Crs::Utm { .. } => {
                let g = frame.enu_to_geodetic(p);
                let (zone, north) = utm_of(self);
                let grid =
                    TransverseMercator::utm(frame.ellipsoid, zone, north).forward(g.lat, g.lon);
                [grid.easting, grid.northing, g.height]
            }
        }
    }

    /// `J = ∂ map / ∂ (metric user axes)` at user coordinates `c` (see the module doc): the
    /// columns are the map directions of the three σ axes, scaled by 1/k for UTM grid axes.
    pub fn jacobian_map_from_user(
        &self,
        frame: &LocalFrame,
        c: [f64; 3],
    ) -> Result<Matrix3<f64>, InsError> {
        let r_me = frame.rot_ecef_from_enu().transpose();
        let g = self.geodetic_of(frame, c)?;
        let local = |g: &Geodetic| r_me * rot_ecef_from_enu(g.lat, g.lon);
        Ok(match (self, g) {
            (Crs::Enu, _) => Matrix3::identity(),
            (Crs::Ecef, _) => r_me,
            (Crs::Geodetic, Some(g)) => {
                // Columns north, east, up of the point's ENU.
                let p = Matrix3::from_columns(&[Vector3::y(), Vector3::x(), Vector3::z()]);
                local(&g) * p
            }
            (Crs::Utm { .. }, Some(g)) => {
                let (zone, north) = utm_of(self);
                let tm = TransverseMercator::utm(frame.ellipsoid, zone, north);
                let grid = tm.forward(g.lat, g.lon);
                let (s, co) = grid.convergence.sin_cos();
                let k = grid.scale;
                // k is the scale on the ellipsoid; at height h a length along the parallel
                // and the meridian grows by (N + h)/N and (M + h)/M.
                let e = &frame.ellipsoid;
                let (m, n) = (e.meridian_radius(g.lat), e.prime_vertical_radius(g.lat));
                let height = Matrix3::from_diagonal(&Vector3::new(
                    (n + g.height) / n,
                    (m + g.height) / m,
                    1.0,
                ));
                let axes = Matrix3::from_columns(&[
                    Vector3::new(co, -s, 0.0) / k,
                    Vector3::new(s, co, 0.0) / k,
                    Vector3::z(),
                ]);
                local(&g) * height * axes
            }
            (_, None) => Matrix3::identity(),
        })
    }

    /// The covariance in the map frame (m²) of user coordinates `c` with per-axis σ `sigma`
    /// (metres along the axes of the module doc's table): `J diag(σ²) Jᵀ`.
    pub fn covariance_in_map(
        &self,
        frame: &LocalFrame,
        c: [f64; 3],
        sigma: [f64; 3],
    ) -> Result<Matrix3<f64>, InsError> {
        let j = self.jacobian_map_from_user(frame, c)?;
        let d = Matrix3::from_diagonal(&Vector3::from(sigma).map(|s| s * s));
        Ok(j * d * j.transpose())
    }

    /// The per-axis σ in the user CRS of a map covariance (m²): the square roots of the
    /// diagonal of `J⁻¹ Σ J⁻ᵀ` at map point `p`.
    pub fn sigma_from_map(
        &self,
        frame: &LocalFrame,
        p: &Point3<f64>,
        cov_in_map: &Matrix3<f64>,
    ) -> Result<[f64; 3], InsError> {
        let c = self.from_map(frame, p);
        let j = self.jacobian_map_from_user(frame, c)?;
        let inv = j.try_inverse().unwrap_or_else(Matrix3::identity);
        let u = inv * cov_in_map * inv.transpose();
        Ok([0, 1, 2].map(|a| u[(a, a)].max(0.0).sqrt()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geodesy::Ellipsoid;

    fn frame() -> LocalFrame {
        LocalFrame::new(Ellipsoid::WGS84, Geodetic::from_degrees(40.0, -83.0, 250.0))
    }

    #[test]
    fn names_parse_and_print() {
        assert_eq!("ENU".parse::<Crs>(), Ok(Crs::Enu));
        assert_eq!("geodetic".parse::<Crs>(), Ok(Crs::Geodetic));
        assert_eq!("ecef".parse::<Crs>(), Ok(Crs::Ecef));
        let utm = Crs::Utm {
            zone: 17,
            north: true,
        };
        for t in ["utm:17N", "utm:17n", "utm:17", "UTM17N", "utm: 17 N"] {
            assert_eq!(t.parse::<Crs>(), Ok(utm), "{t}");
        }
        assert_eq!(
            "utm:33S".parse::<Crs>(),
            Ok(Crs::Utm {
                zone: 33,
                north: false
            })
        );
        assert_eq!(utm.to_string(), "utm:17N");
        for bad in [
            "utm:0N", "utm:61N", "utm:", "utm:17X", "utm:-3N", "utm:1.5N",
        ] {
            let e = bad.parse::<Crs>().unwrap_err();
            assert!(
                matches!(e, InsError::Crs(CrsError::BadZone { .. })),
                "{bad}: {e}"
            );
            assert!(e.to_string().contains("1–60"), "{e}");
        }
        let e = "wgs84".parse::<Crs>().unwrap_err().to_string();
        assert!(
            e.contains("unknown coordinate system `wgs84`") && e.contains("utm:ZONE"),
            "{e}"
        );
    }

    #[test]
    fn round_trips_through_every_crs() {
        let f = frame();
        let p = Point3::new(1234.5, -2345.25, 17.125);
        for crs in [
            Crs::Enu,
            Crs::Geodetic,
            Crs::Ecef,
            Crs::Utm {
                zone: 17,
                north: true,
            },
            Crs::Utm {
                zone: 16,
                north: true,
            },
        ] {
            let c = crs.from_map(&f, &p);
            let back = crs.to_map(&f, c).unwrap();
            assert!((back - p).norm() < 1e-6, "{crs}: {back} vs {p}");
        }
        // Errors.
        let g = Crs::Geodetic;
        assert!(matches!(
            g.to_map(&f, [91.0, 0.0, 0.0]),
            Err(InsError::Crs(CrsError::LatitudeOutOfRange { .. }))
        ));
        assert!(matches!(
            g.to_map(&f, [f64::NAN, 0.0, 0.0]),
            Err(InsError::Crs(CrsError::NotFinite { index: 0, .. }))
        ));
        let utm = Crs::Utm {
            zone: 17,
            north: true,
        };
        assert!(matches!(
            utm.to_map(&f, [9.0e6, 4.4e6, 0.0]),
            Err(InsError::Crs(CrsError::EastingOutOfRange { .. }))
        ));
    }

    /// Grid convergence at lon −83°, lat 40° in zone 17 (central meridian −81°):
    /// γ ≈ Δλ·sin φ = −2°·0.643 ≈ −1.29°; a grid-north step in the map frame (ENU at that
    /// point) points at azimuth γ. Curvature: a point on the ellipsoid 2 km north of an origin
    /// on the ellipsoid has map z ≈ −d²/(2R) ≈ −0.31 m.
    #[test]
    fn grid_convergence_and_earth_curvature_are_handled() {
        let f = LocalFrame::new(Ellipsoid::WGS84, Geodetic::from_degrees(40.0, -83.0, 0.0));
        let utm = Crs::Utm {
            zone: 17,
            north: true,
        };
        let c = utm.from_map(&f, &Point3::origin());
        let gamma = TransverseMercator::utm(Ellipsoid::WGS84, 17, true)
            .forward(40f64.to_radians(), (-83f64).to_radians())
            .convergence;
        let expected = (-2f64).to_radians() * 40f64.to_radians().sin();
        assert!(
            (gamma - expected).abs() < 0.02f64.to_radians(),
            "γ {}° vs ≈ {}°",
            gamma.to_degrees(),
            expected.to_degrees()
        );
        assert!(
            (gamma.to_degrees() + 1.29).abs() < 0.01,
            "{}",
            gamma.to_degrees()
        );
        let north = utm.to_map(&f, [c[0], c[1] + 100.0, c[2]]).unwrap();
        let azimuth = north.x.atan2(north.y);
        assert!(
            (azimuth - gamma).abs() < 1e-6,
            "grid north at azimuth {}° vs γ {}°",
            azimuth.to_degrees(),
            gamma.to_degrees()
        );
        // The grid step is 100 m of grid, 100/k m on the ground.
        let k = TransverseMercator::utm(Ellipsoid::WGS84, 17, true)
            .forward(40f64.to_radians(), (-83f64).to_radians())
            .scale;
        assert!(
            (north.coords.norm() - 100.0 / k).abs() < 1e-5,
            "{}",
            north.coords.norm()
        );
        // The Jacobian's grid-north column is the same direction and length (but for the
        // 0.8 mm drop of the curvature over 100 m).
        let j = utm.jacobian_map_from_user(&f, c).unwrap();
        assert!((j.column(1) * 100.0 - north.coords).norm() < 1e-3, "{j}");
        // Curvature: 2 km north on the ellipsoid.
        let lat2 =
            40.0 + (2000.0 / Ellipsoid::WGS84.meridian_radius(40f64.to_radians())).to_degrees();
        let p = Crs::Geodetic.to_map(&f, [lat2, -83.0, 0.0]).unwrap();
        let r = (Ellipsoid::WGS84.meridian_radius(40f64.to_radians())
            * Ellipsoid::WGS84.prime_vertical_radius(40f64.to_radians()))
        .sqrt();
        assert!((p.y - 2000.0).abs() < 0.01, "{p}");
        assert!((p.z + 2000.0f64.powi(2) / (2.0 * r)).abs() < 0.01, "{p}");
        assert!((p.z + 0.31).abs() < 0.01, "map z {} m", p.z);
        // The same point given in UTM lands at the same map point.
        let grid = TransverseMercator::utm(Ellipsoid::WGS84, 17, true)
            .forward(lat2.to_radians(), (-83f64).to_radians());
        let q = utm.to_map(&f, [grid.easting, grid.northing, 0.0]).unwrap();
        assert!((q - p).norm() < 1e-6, "{q} vs {p}");
    }

    #[test]
    fn jacobians_match_central_differences() {
        let f = frame();
        let p = Point3::new(-1500.0, 2200.0, 40.0);
        for crs in [
            Crs::Enu,
            Crs::Geodetic,
            Crs::Ecef,
            Crs::Utm {
                zone: 17,
                north: true,
            },
        ] {
            let c = crs.from_map(&f, &p);
            let j = crs.jacobian_map_from_user(&f, c).unwrap();
            // Metric steps: σ axes of the table; geodetic steps in degrees from metres.
            let g = f.enu_to_geodetic(&p);
            let e = Ellipsoid::WGS84;
            let per_metre = match crs {
                Crs::Geodetic => [
                    (1.0 / (e.meridian_radius(g.lat) + g.height)).to_degrees(),
                    (1.0 / ((e.prime_vertical_radius(g.lat) + g.height) * g.lat.cos()))
                        .to_degrees(),
                    1.0,
                ],
                _ => [1.0; 3],
            };
            for a in 0..3 {
                let h = 0.5;
                let (mut plus, mut minus) = (c, c);
                plus[a] += h * per_metre[a];
                minus[a] -= h * per_metre[a];
                let d =
                    (crs.to_map(&f, plus).unwrap() - crs.to_map(&f, minus).unwrap()) / (2.0 * h);
                assert!(
                    (d - j.column(a)).norm() < 1e-6,
                    "{crs} axis {a}: {d} vs {}",
                    j.column(a)
                );
            }
            // σ round trip.
            let cov = crs.covariance_in_map(&f, c, [0.01, 0.02, 0.03]).unwrap();
            let back = crs.sigma_from_map(&f, &p, &cov).unwrap();
            for (b, s) in back.iter().zip([0.01, 0.02, 0.03]) {
                assert!((b - s).abs() < 1e-9, "{crs}: {back:?}");
            }
        }
    }
}
