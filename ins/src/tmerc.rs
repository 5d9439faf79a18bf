//! Transverse Mercator and UTM by Krüger's series to sixth order in the third flattening `n`
//! (Karney 2011, "Transverse Mercator with an accuracy of a few nanometers", J. Geodesy 85,
//! eq. 7–21): better than 1 mm within 3 900 km of the central meridian.
//!
//! Grid coordinates are easting `x` and northing `y` in metres (false origin included); the
//! meridian convergence γ is the angle from true north to grid north, positive clockwise
//! (Karney's convention: γ > 0 east of the central meridian in the northern hemisphere, where
//! true north points west of grid north); `k` is the point scale.

use crate::geodesy::Ellipsoid;

/// A transverse Mercator projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransverseMercator {
    pub ellipsoid: Ellipsoid,
    /// Central meridian (rad).
    pub lon0: f64,
    /// Scale on the central meridian.
    pub k0: f64,
    pub false_easting: f64,
    pub false_northing: f64,
    /// Rectifying radius `A`.
    rectifying_radius: f64,
    alpha: [f64; 6],
    beta: [f64; 6],
}

/// Grid position of a point with its convergence and scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPoint {
    pub easting: f64,
    pub northing: f64,
    /// Meridian convergence γ (rad), true north to grid north, clockwise.
    pub convergence: f64,
    /// Point scale factor k.
    pub scale: f64,
}

impl TransverseMercator {
    pub fn new(
        ellipsoid: Ellipsoid,
        lon0: f64,
        k0: f64,
        false_easting: f64,
        false_northing: f64,
    ) -> Self {
        let n = ellipsoid.f / (2.0 - ellipsoid.f);
        let (n2, n3) = (n * n, n * n * n);
        let (n4, n5, n6) = (n2 * n2, n2 * n3, n3 * n3);
        let rectifying_radius = ellipsoid.a / (1.0 + n) * (1.0 + n2 / 4.0 + n4 / 64.0 + n6 / 256.0);
        let alpha = [
            n / 2.0 - 2.0 * n2 / 3.0 + 5.0 * n3 / 16.0 + 41.0 * n4 / 180.0 - 127.0 * n5 / 288.0
                + 7891.0 * n6 / 37800.0,
            13.0 * n2 / 48.0 - 3.0 * n3 / 5.0 + 557.0 * n4 / 1440.0 + 281.0 * n5 / 630.0
                - 1983433.0 * n6 / 1935360.0,
            61.0 * n3 / 240.0 - 103.0 * n4 / 140.0
                + 15061.0 * n5 / 26880.0
                + 167603.0 * n6 / 181440.0,
            49561.0 * n4 / 161280.0 - 179.0 * n5 / 168.0 + 6601661.0 * n6 / 7257600.0,
            34729.0 * n5 / 80640.0 - 3418889.0 * n6 / 1995840.0,
            212378941.0 * n6 / 319334400.0,
        ];
        let beta = [
            n / 2.0 - 2.0 * n2 / 3.0 + 37.0 * n3 / 96.0 - n4 / 360.0 - 81.0 * n5 / 512.0
                + 96199.0 * n6 / 604800.0,
            n2 / 48.0 + n3 / 15.0 - 437.0 * n4 / 1440.0 + 46.0 * n5 / 105.0
                - 1118711.0 * n6 / 3870720.0,
            17.0 * n3 / 480.0 - 37.0 * n4 / 840.0 - 209.0 * n5 / 4480.0 + 5569.0 * n6 / 90720.0,
            4397.0 * n4 / 161280.0 - 11.0 * n5 / 504.0 - 830251.0 * n6 / 7257600.0,
            4583.0 * n5 / 161280.0 - 108847.0 * n6 / 3991680.0,
            20648693.0 * n6 / 638668800.0,
        ];
        Self {
            ellipsoid,
            lon0,
            k0,
            false_easting,
            false_northing,
            rectifying_radius,
            alpha,
            beta,
        }
    }

    /// UTM zone 1–60, northern or southern hemisphere, on `ellipsoid`.
    pub fn utm(ellipsoid: Ellipsoid, zone: u8, north: bool) -> Self {
        let lon0 = (f64::from(zone) * 6.0 - 183.0).to_radians();
        Self::new(
            ellipsoid,
            lon0,
            0.9996,
            500_000.0,
            if north { 0.0 } else { 10_000_000.0 },
        )
    }

    /// The standard UTM zone (1–60) of a longitude (rad), without the Norway/Svalbard
    /// exceptions.
    pub fn utm_zone(lon: f64) -> u8 {
        let deg = (lon.to_degrees() + 180.0).rem_euclid(360.0);
        ((deg / 6.0).floor() as u8).min(59) + 1
    }

    fn e(&self) -> f64 {
        self.ellipsoid.e2().sqrt()
    }

    /// `τ' = tan` of the conformal latitude for `τ = tan φ` (Karney eq. 7–9).
    fn conformal_tan(&self, tau: f64) -> f64 {
        let e = self.e();
        let sigma = (e * (e * tau / tau.hypot(1.0)).atanh()).sinh();
        tau * sigma.hypot(1.0) - sigma * tau.hypot(1.0)
    }

    /// Geodetic (rad) to grid.
    pub fn forward(&self, lat: f64, lon: f64) -> GridPoint {
        let dlon = (lon - self.lon0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let tau = lat.tan();
        let taup = self.conformal_tan(tau);
        let (sl, cl) = dlon.sin_cos();
        let xip = taup.atan2(cl);
        let etap = (sl / taup.hypot(cl)).asinh();
        let (mut xi, mut eta) = (xip, etap);
        let (mut p, mut q) = (1.0, 0.0);
        for (j, a) in self.alpha.iter().enumerate() {
            let k = 2.0 * (j + 1) as f64;
            let (s, c) = (k * xip).sin_cos();
            let (sh, ch) = ((k * etap).sinh(), (k * etap).cosh());
            xi += a * s * ch;
            eta += a * c * sh;
            p += k * a * c * ch;
            q += k * a * s * sh;
        }
        // Convergence and scale (Karney eq. 13–14, 15–16).
        let gamma_p = (taup * dlon.tan() / taup.hypot(1.0)).atan();
        let gamma_p = if cl < 0.0 {
            // Beyond 90° from the central meridian the tangent's branch flips.
            gamma_p + std::f64::consts::PI.copysign(sl * taup)
        } else {
            gamma_p
        };
        let e2 = self.ellipsoid.e2();
        let kp = (1.0 - e2 * lat.sin().powi(2)).sqrt() * tau.hypot(1.0) / taup.hypot(cl);
        let a = self.rectifying_radius;
        GridPoint {
            easting: self.false_easting + self.k0 * a * eta,
            northing: self.false_northing + self.k0 * a * xi,
            convergence: gamma_p + q.atan2(p),
            scale: self.k0 * a / self.ellipsoid.a * p.hypot(q) * kp,
        }
    }

    /// Grid to geodetic `(lat, lon)` (rad).
    pub fn inverse(&self, easting: f64, northing: f64) -> (f64, f64) {
        let a = self.rectifying_radius;
        let xi = (northing - self.false_northing) / (self.k0 * a);
        let eta = (easting - self.false_easting) / (self.k0 * a);
        let (mut xip, mut etap) = (xi, eta);
        for (j, b) in self.beta.iter().enumerate() {
            let k = 2.0 * (j + 1) as f64;
            xip -= b * (k * xi).sin() * (k * eta).cosh();
            etap -= b * (k * xi).cos() * (k * eta).sinh();
        }
        let (sx, cx) = xip.sin_cos();
        let sh = etap.sinh();
        let taup = sx / sh.hypot(cx);
        let lon = self.lon0 + sh.atan2(cx);
        // Newton for τ from τ' (Karney eq. 19–21).
        let e2 = self.ellipsoid.e2();
        let mut tau = taup;
        for _ in 0..8 {
            let taupi = self.conformal_tan(tau);
            let dtau = (taup - taupi) / taupi.hypot(1.0) * (1.0 + (1.0 - e2) * tau * tau)
                / ((1.0 - e2) * tau.hypot(1.0));
            tau += dtau;
            if dtau.abs() < 1e-15 * tau.abs().max(1.0) {
                break;
            }
        }
        (tau.atan(), lon)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn utm33() -> TransverseMercator {
        TransverseMercator::utm(Ellipsoid::WGS84, 33, true)
    }

    #[test]
    fn quarter_meridian_and_false_origin() {
        let tm = utm33();
        let origin = tm.forward(0.0, tm.lon0);
        assert!((origin.easting - 500_000.0).abs() < 1e-9 && origin.northing.abs() < 1e-9);
        assert!((origin.scale - 0.9996).abs() < 1e-15 && origin.convergence.abs() < 1e-15);
        // WGS84 quarter meridian 10 001 965.7293 m (Karney 2011, table 1).
        let pole = tm.forward(std::f64::consts::FRAC_PI_2 - 1e-12, tm.lon0);
        assert!(
            (pole.northing / 0.9996 - 10_001_965.729_3).abs() < 1e-3,
            "{}",
            pole.northing
        );
    }

    #[test]
    fn round_trip_to_a_few_ulp_and_scale_and_convergence_match_derivatives() {
        let tm = utm33();
        for &(lat, dlon) in &[
            (48.2, 1.3),
            (-33.9, -2.9),
            (61.0, 3.0),
            (0.5, 0.1),
            (79.0, -4.0),
        ] {
            let (lat, lon) = (f64::to_radians(lat), tm.lon0 + f64::to_radians(dlon));
            let g = tm.forward(lat, lon);
            let (lat2, lon2) = tm.inverse(g.easting, g.northing);
            let back = tm.forward(lat2, lon2);
            let d = (back.easting - g.easting).hypot(back.northing - g.northing);
            assert!(d < 5e-9, "round trip {d:.2e} m"); // a few ulp of f64 at 1e7 m
            assert!((lat2 - lat).abs() < 1e-14 && (lon2 - lon).abs() < 1e-14);
            // Scale: grid distance over ellipsoidal distance along a short meridian step.
            let h = 1e-6;
            let up = tm.forward(lat + h, lon);
            let grid = (up.easting - g.easting).hypot(up.northing - g.northing);
            let ground = tm.ellipsoid.meridian_radius(lat + h / 2.0) * h;
            assert!(
                (grid / ground - g.scale).abs() < 1e-8,
                "k {} vs {}",
                grid / ground,
                g.scale
            );
            // Convergence: direction of the meridian on the grid, from grid north.
            let gamma = (up.easting - g.easting).atan2(up.northing - g.northing);
            assert!(
                (-gamma - g.convergence).abs() < 1e-7,
                "γ {} vs {}",
                -gamma,
                g.convergence
            );
            assert!(g.convergence * dlon * lat.signum() >= 0.0, "sign of γ");
        }
        assert_eq!(TransverseMercator::utm_zone(f64::to_radians(15.0)), 33);
        assert_eq!(TransverseMercator::utm_zone(f64::to_radians(-180.0)), 1);
        assert_eq!(TransverseMercator::utm_zone(f64::to_radians(179.9)), 60);
    }
}
