//! GNSS outages imposed on a run, and the errors of a solution at GNSS fixes.
//!
//! An imposed outage withholds every GNSS measurement (position and velocity) in `[start, end)`
//! seconds from the first IMU epoch of the run; the withheld position fixes are kept to
//! measure what the filter and the smoother make of the gap. The error of a solution at a fix is
//! the solution's **antenna** position minus the fix, NED metres at the fix:
//! `p_ant = p + C_b^n l^b` at the fix time, the solution interpolated linearly in time between
//! its two neighbouring epochs (at 200 Hz the interpolation error of a 1 m/s vehicle is
//! below 1 mm).

use nalgebra::Vector3;

use crate::geodesy::Ellipsoid;
use crate::integration::{ned_difference, Measurement};
use crate::sensors::GnssFix;
use crate::smoother::SolutionEpoch;
use crate::time::GpsTime;

/// The measurements outside the `outages` (`[start, end)` s from `start_time`) and the
/// position fixes inside them, both in time order.
pub fn withhold(
    measurements: &[Measurement],
    start_time: GpsTime,
    outages: &[(f64, f64)],
) -> (Vec<Measurement>, Vec<GnssFix>) {
    let inside = |t: GpsTime| {
        let s = t - start_time;
        outages.iter().any(|&(a, b)| s >= a && s < b)
    };
    let mut kept = Vec::with_capacity(measurements.len());
    let mut withheld = Vec::new();
    for m in measurements {
        match m {
            Measurement::Position(f) if inside(f.time) => withheld.push(*f),
            Measurement::Velocity(v) if inside(v.time) => {}
            _ => kept.push(*m),
        }
    }
    (kept, withheld)
}

/// The error of a solution at one fix: solution antenna position − fix (N, E, D m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixError {
    pub time: GpsTime,
    pub error_ned: Vector3<f64>,
}

impl FixError {
    /// `√(N² + E²)` (m).
    pub fn horizontal(&self) -> f64 {
        self.error_ned.x.hypot(self.error_ned.y)
    }
}

/// The antenna error of `epochs` (time order) at each of `fixes` within their span, with the
/// lever arm `lever_arm_in_body` (m, forward-right-down); fixes outside the span are skipped.
pub fn antenna_errors(
    ellipsoid: &Ellipsoid,
    epochs: &[SolutionEpoch],
    lever_arm_in_body: &Vector3<f64>,
    fixes: &[GnssFix],
) -> Vec<FixError> {
    let error_of = |e: &SolutionEpoch, fix: &GnssFix| {
        let lever_ned = e.state.rot_nav_from_body * lever_arm_in_body;
        let antenna = e
            .state
            .position
            .moved(&ellipsoid.geodetic_rate(&e.state.position, &lever_ned), 1.0);
        ned_difference(ellipsoid, &antenna, &fix.position)
    };
    fixes
        .iter()
        .filter_map(|fix| {
            let after = epochs.partition_point(|e| e.state.time < fix.time);
            let (a, b) = match (after.checked_sub(1), epochs.get(after)) {
                (_, Some(b)) if b.state.time == fix.time => (b, b),
                (Some(i), Some(b)) => (&epochs[i], b),
                _ => return None,
            };
            let span = b.state.time - a.state.time;
            let u = if span > 0.0 {
                (fix.time - a.state.time) / span
            } else {
                0.0
            };
            let error_ned = error_of(a, fix) * (1.0 - u) + error_of(b, fix) * u;
            Some(FixError {
                time: fix.time,
                error_ned,
            })
        })
        .collect()
}

/// Horizontal RMS and largest horizontal error of `errors` (m; `None` when empty).
pub fn horizontal_rms_max(errors: &[FixError]) -> Option<(f64, f64)> {
    if errors.is_empty() {
        return None;
    }
    let sum: f64 = errors.iter().map(|e| e.horizontal().powi(2)).sum();
    let max = errors.iter().map(FixError::horizontal).fold(0.0, f64::max);
    Some(((sum / errors.len() as f64).sqrt(), max))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geodesy::Geodetic;
    use crate::mechanization::NavState;
    use nalgebra::UnitQuaternion;

    fn fix(t: f64, position: Geodetic) -> GnssFix {
        GnssFix {
            time: GpsTime(t),
            position,
            sigma_ned: [0.05, 0.05, 0.1],
        }
    }

    #[test]
    fn outages_withhold_fixes_and_errors_interpolate_with_the_lever_arm() {
        let e = Ellipsoid::WGS84;
        let p0 = Geodetic::from_degrees(45.0, -73.0, 20.0);
        let ms: Vec<Measurement> = (0..10)
            .map(|k| Measurement::Position(fix(100.0 + k as f64, p0)))
            .collect();
        let (kept, withheld) = withhold(&ms, GpsTime(100.0), &[(2.0, 5.0)]);
        assert_eq!(kept.len(), 7);
        let times: Vec<f64> = withheld.iter().map(|f| f.time.seconds()).collect();
        assert_eq!(times, vec![102.0, 103.0, 104.0]);

        // Heading east (body x = east), moving 1 m/s east; lever arm 1 m forward.
        let rot = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let east = |m: f64| p0.moved(&e.geodetic_rate(&p0, &Vector3::new(0.0, m, 0.0)), 1.0);
        let epoch = |t: f64| SolutionEpoch {
            state: NavState {
                time: GpsTime(t),
                position: east(t - 100.0),
                vel_in_ned: Vector3::new(0.0, 1.0, 0.0),
                rot_nav_from_body: rot,
            },
            sigma: [0.0; 9],
        };
        let epochs: Vec<_> = [100.0, 101.0, 102.0].map(epoch).to_vec();
        let lever = Vector3::new(1.0, 0.0, 0.0);
        // Fix at 101.5 s at the antenna's true place (IMU at 1.5 m east, antenna at 2.5 m).
        let fixes = [
            fix(99.0, p0),
            fix(101.5, east(2.5)),
            fix(102.0, east(3.0)),
            fix(103.0, p0),
        ];
        let errors = antenna_errors(&e, &epochs, &lever, &fixes);
        assert_eq!(errors.len(), 2, "fixes outside the span skipped");
        for err in &errors {
            assert!(err.error_ned.norm() < 1e-6, "{err:?}");
        }
        let shifted = [fix(101.5, east(2.0))];
        let errors = antenna_errors(&e, &epochs, &lever, &shifted);
        assert!((errors[0].error_ned.y - 0.5).abs() < 1e-6, "{errors:?}");
        let (rms, max) = horizontal_rms_max(&errors).unwrap();
        assert!((rms - 0.5).abs() < 1e-6 && (max - 0.5).abs() < 1e-6);
        assert_eq!(horizontal_rms_max(&[]), None);
    }
}
