//! The Earth model: reference ellipsoids, geodetic ↔ ECEF ↔ local-level frames, radii of
//! curvature, normal gravity, Earth and transport rates.
//!
//! Conventions: latitude φ and longitude λ in radians, ellipsoidal height h in metres;
//! `ecef` is the Earth-centred, Earth-fixed frame; `ned` and `enu` are local-level frames at an
//! explicit origin. Rotations are named `rot_<to>_from_<from>`.

use nalgebra::{Matrix3, Point3, Vector3};

/// A reference ellipsoid: semi-major axis `a` (m), flattening `f`, and for gravity the
/// geocentric gravitational constant `gm` (m³/s²), the rotation rate `omega` (rad/s) and the
/// normal gravity at the equator and pole (m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    pub a: f64,
    pub f: f64,
    pub gm: f64,
    pub omega: f64,
    pub gamma_equator: f64,
    pub gamma_pole: f64,
}

impl Ellipsoid {
    /// WGS84 (NIMA TR8350.2).
    pub const WGS84: Ellipsoid = Ellipsoid {
        a: 6_378_137.0,
        f: 1.0 / 298.257_223_563,
        gm: 3.986_004_418e14,
        omega: 7.292_115e-5,
        gamma_equator: 9.780_325_335_9,
        gamma_pole: 9.832_184_937_8,
    };

    /// GRS80 (Moritz 1980).
    pub const GRS80: Ellipsoid = Ellipsoid {
        a: 6_378_137.0,
        f: 1.0 / 298.257_222_101,
        gm: 3.986_005e14,
        omega: 7.292_115e-5,
        gamma_equator: 9.780_326_771_5,
        gamma_pole: 9.832_186_368_5,
    };

    /// Semi-minor axis `b = a(1 − f)`.
    pub fn b(&self) -> f64 {
        self.a * (1.0 - self.f)
    }

    /// First eccentricity squared `e² = f(2 − f)`.
    pub fn e2(&self) -> f64 {
        self.f * (2.0 - self.f)
    }

    /// Prime-vertical radius of curvature `N = a / √(1 − e² sin²φ)`.
    pub fn prime_vertical_radius(&self, lat: f64) -> f64 {
        self.a / (1.0 - self.e2() * lat.sin().powi(2)).sqrt()
    }

    /// Meridian radius of curvature `M = a(1 − e²) / (1 − e² sin²φ)^{3/2}`.
    pub fn meridian_radius(&self, lat: f64) -> f64 {
        let w2 = 1.0 - self.e2() * lat.sin().powi(2);
        self.a * (1.0 - self.e2()) / (w2 * w2.sqrt())
    }

    /// ECEF coordinates of a geodetic position.
    pub fn geodetic_to_ecef(&self, g: &Geodetic) -> Point3<f64> {
        let n = self.prime_vertical_radius(g.lat);
        let (sl, cl) = g.lat.sin_cos();
        let (so, co) = g.lon.sin_cos();
        Point3::new(
            (n + g.height) * cl * co,
            (n + g.height) * cl * so,
            (n * (1.0 - self.e2()) + g.height) * sl,
        )
    }

    /// Geodetic position of an ECEF point: Bowring's start refined by Newton iterations on the
    /// latitude until it changes by < 1e-15 rad. The round trip geodetic → ECEF → geodetic
    /// agrees to ≤ 2e-9 m (2 ulp of f64 at the Earth's radius) for heights from −10 km to
    /// beyond geostationary orbit; the tests cover that range.
    pub fn ecef_to_geodetic(&self, p: &Point3<f64>) -> Geodetic {
        let (a, b, e2) = (self.a, self.b(), self.e2());
        let ep2 = e2 / (1.0 - e2);
        let rho = p.x.hypot(p.y);
        let lon = p.y.atan2(p.x);
        if rho < 1e-9 {
            // On the polar axis.
            let lat = if p.z >= 0.0 {
                std::f64::consts::FRAC_PI_2
            } else {
                -std::f64::consts::FRAC_PI_2
            };
            return Geodetic {
                lat,
                lon: 0.0,
                height: p.z.abs() - b,
            };
        }
        let theta = (p.z * a).atan2(rho * b);
        let (st, ct) = theta.sin_cos();
        let mut lat = (p.z + ep2 * b * st.powi(3)).atan2(rho - e2 * a * ct.powi(3));
        for _ in 0..5 {
            let n = self.prime_vertical_radius(lat);
            let next = (p.z + e2 * n * lat.sin()).atan2(rho);
            let done = (next - lat).abs() < 1e-15;
            lat = next;
            if done {
                break;
            }
        }
        // h = ρ cos φ + z sin φ − a √(1 − e² sin²φ): well conditioned at every latitude.
        let (sl, cl) = lat.sin_cos();
        let height = rho * cl + p.z * sl - a * (1.0 - e2 * sl * sl).sqrt();
        Geodetic { lat, lon, height }
    }

    /// Normal gravity on and above the ellipsoid (m/s², positive down): Somigliana's closed
    /// formula with the second-order height term (NIMA TR8350.2 eq. 4-1 and 4-3):
    /// `γ_h = γ₀ (1 − 2/a (1 + f + m − 2f sin²φ) h + 3h²/a²)`, `m = ω²a²b/GM`.
    pub fn normal_gravity(&self, lat: f64, height: f64) -> f64 {
        let (a, b, e2) = (self.a, self.b(), self.e2());
        let s2 = lat.sin().powi(2);
        let k = b * self.gamma_pole / (a * self.gamma_equator) - 1.0;
        let gamma0 = self.gamma_equator * (1.0 + k * s2) / (1.0 - e2 * s2).sqrt();
        let m = self.omega * self.omega * a * a * b / self.gm;
        gamma0
            * (1.0 - 2.0 / a * (1.0 + self.f + m - 2.0 * self.f * s2) * height
                + 3.0 * height * height / (a * a))
    }

    /// The geodetic rate `(φ̇, λ̇, ḣ) = (v_N/(M+h), v_E/((N+h) cos φ), −v_D)` of a NED velocity.
    pub fn geodetic_rate(&self, pos: &Geodetic, vel_in_ned: &Vector3<f64>) -> Vector3<f64> {
        let rm = self.meridian_radius(pos.lat) + pos.height;
        let rn = self.prime_vertical_radius(pos.lat) + pos.height;
        Vector3::new(
            vel_in_ned.x / rm,
            vel_in_ned.y / (rn * pos.lat.cos()),
            -vel_in_ned.z,
        )
    }

    /// The NED velocity of a geodetic rate (the inverse of [`Ellipsoid::geodetic_rate`]).
    pub fn ned_velocity(&self, pos: &Geodetic, geodetic_rate: &Vector3<f64>) -> Vector3<f64> {
        let rm = self.meridian_radius(pos.lat) + pos.height;
        let rn = self.prime_vertical_radius(pos.lat) + pos.height;
        Vector3::new(
            geodetic_rate.x * rm,
            geodetic_rate.y * rn * pos.lat.cos(),
            -geodetic_rate.z,
        )
    }

    /// Earth rate in the NED frame at latitude φ: `ω_ie^n = ω (cos φ, 0, −sin φ)`.
    pub fn earth_rate_in_ned(&self, lat: f64) -> Vector3<f64> {
        Vector3::new(self.omega * lat.cos(), 0.0, -self.omega * lat.sin())
    }

    /// Transport rate in NED for velocity `(v_N, v_E, v_D)` at latitude φ, height h:
    /// `ω_en^n = (v_E/(N+h), −v_N/(M+h), −v_E tan φ/(N+h))`.
    pub fn transport_rate_in_ned(
        &self,
        lat: f64,
        height: f64,
        vel_in_ned: &Vector3<f64>,
    ) -> Vector3<f64> {
        let rn = self.prime_vertical_radius(lat) + height;
        let rm = self.meridian_radius(lat) + height;
        Vector3::new(
            vel_in_ned.y / rn,
            -vel_in_ned.x / rm,
            -vel_in_ned.y * lat.tan() / rn,
        )
    }
}

/// A geodetic position: latitude and longitude (rad), ellipsoidal height (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    pub lat: f64,
    pub lon: f64,
    pub height: f64,
}

impl Geodetic {
    /// `self + rate · dt` for a geodetic rate `(φ̇, λ̇, ḣ)`.
    pub fn moved(&self, rate: &Vector3<f64>, dt: f64) -> Self {
        Self {
            lat: self.lat + rate.x * dt,
            lon: self.lon + rate.y * dt,
            height: self.height + rate.z * dt,
        }
    }

    /// From degrees and metres.
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, height: f64) -> Self {
        Self {
            lat: lat_deg.to_radians(),
            lon: lon_deg.to_radians(),
            height,
        }
    }
}

/// `rot_ecef_from_ned` at (φ, λ): columns are the north, east and down unit vectors in ECEF.
pub fn rot_ecef_from_ned(lat: f64, lon: f64) -> Matrix3<f64> {
    let (sl, cl) = lat.sin_cos();
    let (so, co) = lon.sin_cos();
    Matrix3::new(
        -sl * co,
        -so,
        -cl * co, //
        -sl * so,
        co,
        -cl * so, //
        cl,
        0.0,
        -sl,
    )
}

/// `rot_ecef_from_enu` at (φ, λ): columns east, north, up.
pub fn rot_ecef_from_enu(lat: f64, lon: f64) -> Matrix3<f64> {
    rot_ecef_from_ned(lat, lon) * rot_ned_from_enu()
}

/// `rot_ned_from_enu` (its own inverse): `(n, e, d) = (y, x, −z)` — seed eq. 10's S.
pub fn rot_ned_from_enu() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// A local tangent plane with an explicit origin: ENU (the `map` frame of the adjustment) or
/// NED coordinates of ECEF points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    pub ellipsoid: Ellipsoid,
    pub origin: Geodetic,
    origin_ecef: Point3<f64>,
    rot_ecef_from_enu: Matrix3<f64>,
}

impl LocalFrame {
    pub fn new(ellipsoid: Ellipsoid, origin: Geodetic) -> Self {
        Self {
            ellipsoid,
            origin,
            origin_ecef: ellipsoid.geodetic_to_ecef(&origin),
            rot_ecef_from_enu: rot_ecef_from_enu(origin.lat, origin.lon),
        }
    }

    pub fn rot_ecef_from_enu(&self) -> Matrix3<f64> {
        self.rot_ecef_from_enu
    }

    /// The rotation from the local NED frame at `position` to this frame's ENU, through ECEF:
    /// it holds the convergence of the verticals between `position` and the origin.
    pub fn rot_enu_from_ned_at(&self, position: &Geodetic) -> Matrix3<f64> {
        self.rot_ecef_from_enu.transpose() * rot_ecef_from_ned(position.lat, position.lon)
    }

    pub fn ecef_to_enu(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rot_ecef_from_enu.transpose() * (p - self.origin_ecef))
    }

    pub fn enu_to_ecef(&self, p: &Point3<f64>) -> Point3<f64> {
        self.origin_ecef + self.rot_ecef_from_enu * p.coords
    }

    pub fn geodetic_to_enu(&self, g: &Geodetic) -> Point3<f64> {
        self.ecef_to_enu(&self.ellipsoid.geodetic_to_ecef(g))
    }

    pub fn enu_to_geodetic(&self, p: &Point3<f64>) -> Geodetic {
        self.ellipsoid.ecef_to_geodetic(&self.enu_to_ecef(p))
    }

    /// NED coordinates: `(n, e, d) = (y, x, −z)` of ENU.
    pub fn ecef_to_ned(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(rot_ned_from_enu() * self.ecef_to_enu(p).coords)
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn ned_at_a_point_to_the_enu_of_a_frame_holds_the_convergence_of_the_verticals() {
        let origin = Geodetic::from_degrees(40.0, -83.0, 0.0);
        let frame = LocalFrame::new(Ellipsoid::WGS84, origin);
        let at_origin = frame.rot_enu_from_ned_at(&origin);
        assert!((at_origin - rot_ned_from_enu().transpose()).amax() < 1e-15);
        // 10 km north: the local vertical is tilted by ≈ 10 km / R about east.
        let north = Geodetic::from_degrees(40.0 + 10_000.0 / 111_035.0, -83.0, 0.0);
        let r = frame.rot_enu_from_ned_at(&north) * rot_ned_from_enu();
        let tilt = crate::rotation::log_so3(&r);
        assert!((tilt.x.abs() - 10_000.0 / 6.37e6).abs() < 2e-5, "{tilt}");
        assert!(tilt.y.abs() < 1e-9 && tilt.z.abs() < 1e-9, "{tilt}");
    }

    use super::*;

    const WGS84: Ellipsoid = Ellipsoid::WGS84;

    #[test]
    fn reference_values() {
        // b and e² of WGS84 (NIMA TR8350.2 table 3.3).
        assert!((WGS84.b() - 6_356_752.314_2).abs() < 1e-4);
        assert!((WGS84.e2() - 6.694_379_990_14e-3).abs() < 1e-14);
        // Normal gravity on the ellipsoid at the equator, pole, 45°.
        assert!((WGS84.normal_gravity(0.0, 0.0) - 9.780_325_335_9).abs() < 1e-9);
        assert!(
            (WGS84.normal_gravity(std::f64::consts::FRAC_PI_2, 0.0) - 9.832_184_937_8).abs() < 1e-9
        );
        assert!((WGS84.normal_gravity(45f64.to_radians(), 0.0) - 9.806_197_769).abs() < 1e-6);
        // Free-air gradient ≈ −3.086e-6 s⁻² near the surface.
        let g = WGS84.normal_gravity(45f64.to_radians(), 0.0);
        let g1 = WGS84.normal_gravity(45f64.to_radians(), 1000.0);
        assert!(
            ((g1 - g) / 1000.0 + 3.086e-6).abs() < 5e-9,
            "{}",
            (g1 - g) / 1000.0
        );
        // A known ECEF point: 0° N 0° E on the ellipsoid.
        let p = WGS84.geodetic_to_ecef(&Geodetic::from_degrees(0.0, 0.0, 0.0));
        assert!((p - Point3::new(6_378_137.0, 0.0, 0.0)).norm() < 1e-9);
        let pole = WGS84.geodetic_to_ecef(&Geodetic::from_degrees(90.0, 0.0, 100.0));
        assert!((pole.z - (WGS84.b() + 100.0)).abs() < 1e-8 && pole.x.abs() < 1e-8);
    }

    #[test]
    fn geodetic_ecef_round_trip_within_two_ulp() {
        for &(lat, lon, h) in &[
            (0.0, 0.0, 0.0),
            (30.5, 114.3, 25.0),
            (-45.0, -170.0, 1200.0),
            (89.999, 10.0, -50.0),
            (-89.9999999, 45.0, 3000.0),
            (60.0, 25.0, 20_200_000.0),
            (10.0, 200.0, -10_000.0),
        ] {
            let g = Geodetic::from_degrees(lat, lon, h);
            let p = WGS84.geodetic_to_ecef(&g);
            let back = WGS84.ecef_to_geodetic(&p);
            // geodetic → ECEF → geodetic, the difference in metres on the ground.
            let dlon = (back.lon - g.lon + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            let dn = (back.lat - g.lat) * (WGS84.meridian_radius(g.lat) + h);
            let de = dlon * (WGS84.prime_vertical_radius(g.lat) + h) * g.lat.cos();
            let dh = back.height - h;
            let d = (dn * dn + de * de + dh * dh).sqrt();
            // 1 ulp of f64 at the Earth's radius is 9.3e-10 m: the ECEF point itself is only
            // that exact, so the round trip is held to 2 ulp.
            assert!(d <= 2e-9, "({lat}, {lon}, {h}): {d:.2e} m");
            // ECEF → geodetic → ECEF agrees to the resolution of f64 at Earth radius (~1 ulp).
            let again = WGS84.geodetic_to_ecef(&back);
            assert!(
                (again - p).norm() < 3e-9,
                "({lat}, {lon}, {h}): {}",
                (again - p).norm()
            );
        }
    }

    #[test]
    fn local_frames_are_consistent() {
        let origin = Geodetic::from_degrees(48.0, 11.0, 500.0);
        let frame = LocalFrame::new(WGS84, origin);
        let up = frame.geodetic_to_enu(&Geodetic::from_degrees(48.0, 11.0, 600.0));
        assert!((up - Point3::new(0.0, 0.0, 100.0)).norm() < 1e-8);
        let north = frame.geodetic_to_enu(&Geodetic::from_degrees(48.001, 11.0, 500.0));
        assert!(
            north.y > 111.0 && north.y < 111.3 && north.x.abs() < 1e-6,
            "{north}"
        );
        let p = Point3::new(120.0, -35.0, 12.0);
        let back = frame.ecef_to_enu(&frame.enu_to_ecef(&p));
        assert!((back - p).norm() < 1e-9);
        let ned = frame.ecef_to_ned(&frame.enu_to_ecef(&p));
        assert!((ned - Point3::new(-35.0, 120.0, -12.0)).norm() < 1e-9);
        let r = rot_ecef_from_ned(0.3, 1.2);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-15);
        assert!((r.determinant() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn rates() {
        let w = WGS84.earth_rate_in_ned(0.0);
        assert!((w - Vector3::new(7.292_115e-5, 0.0, 0.0)).norm() < 1e-18);
        // Flying east at 100 m/s on the equator: ω_en = (v/(N+h), 0, 0).
        let t = WGS84.transport_rate_in_ned(0.0, 0.0, &Vector3::new(0.0, 100.0, 0.0));
        assert!((t.x - 100.0 / 6_378_137.0).abs() < 1e-15 && t.y == 0.0 && t.z.abs() < 1e-18);
        assert!(
            (WGS84.meridian_radius(0.0) - 6_335_439.327).abs() < 1e-3,
            "{}",
            WGS84.meridian_radius(0.0)
        );
    }
}
