//! Initial alignment: stationary coarse alignment (levelling + gyrocompassing) from averaged
//! IMU increments, and in-motion heading from the GNSS velocity.
//!
//! A body at rest measures `f^b = C_n^b (−g^n)` and `ω_ib^b = C_n^b ω_ie^n`. Levelling gives roll
//! and pitch from `f^b`; gyrocompassing gives the heading from the horizontal part of `ω_ib^b`
//! in the levelled frame. Both are combined by the TRIAD construction on the pairs
//! (`−g^n` ↔ `f^b`, `ω_ie^n` ↔ `ω_ib^b`), which is exact for noise-free data and degrades
//! gracefully: the gravity direction is matched exactly, the Earth-rate direction as far as it
//! is perpendicular to it (gyrocompassing fails at the poles, where `ω_ie^n` is vertical).

pub use crate::error::AlignmentError;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::error::InsError;
use crate::geodesy::{Ellipsoid, Geodetic};
use crate::mechanization::ImuIncrement;

/// Orthonormal triad `[a, b, a × b]` with `b` made perpendicular to `a`.
pub(crate) fn triad(a: &Vector3<f64>, b: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let t1 = a.try_normalize(1e-300)?;
    let t2 = t1.cross(b).try_normalize(1e-300)?;
    let t3 = t1.cross(&t2);
    Some(Matrix3::from_columns(&[t1, t2, t3]))
}

/// Coarse alignment from increments recorded at rest at `position`: `C_b^n`.
pub fn coarse_alignment(
    ellipsoid: &Ellipsoid,
    position: &Geodetic,
    increments: &[ImuIncrement],
) -> Result<UnitQuaternion<f64>, InsError> {
    let duration: f64 = increments.iter().map(|i| i.dt).sum();
    if increments.is_empty() || duration <= 0.0 {
        return Err(AlignmentError::NoData.into());
    }
    let f_b = increments.iter().fold(Vector3::zeros(), |s, i| s + i.dvel) / duration;
    let w_b = increments
        .iter()
        .fold(Vector3::zeros(), |s, i| s + i.dtheta)
        / duration;
    let g = ellipsoid.normal_gravity(position.lat, position.height);
    if (f_b.norm() - g).abs() > 0.05 * g {
        return Err(AlignmentError::NotStationary(f_b.norm()).into());
    }
    if position.lat.abs() > 89f64.to_radians() {
        return Err(AlignmentError::NearPole(position.lat.to_degrees()).into());
    }
    let up_n = Vector3::new(0.0, 0.0, -g);
    let wie_n = ellipsoid.earth_rate_in_ned(position.lat);
    let nav = triad(&up_n, &wie_n).ok_or(AlignmentError::NearPole(position.lat.to_degrees()))?;
    let body = triad(&f_b, &w_b).ok_or(AlignmentError::NotStationary(f_b.norm()))?;
    // nav = C_b^n body  →  C_b^n = nav bodyᵀ.
    let c = nav * body.transpose();
    Ok(UnitQuaternion::from_matrix(&c))
}

/// Heading (rad, from north, clockwise) of a velocity over ground of at least `min_speed`.
pub fn heading_from_velocity(vel_in_ned: &Vector3<f64>, min_speed: f64) -> Result<f64, InsError> {
    let speed = vel_in_ned.x.hypot(vel_in_ned.y);
    if speed < min_speed {
        return Err(AlignmentError::TooSlow {
            speed,
            min: min_speed,
        }
        .into());
    }
    Ok(vel_in_ned.y.atan2(vel_in_ned.x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::euler::{
        roll_pitch_heading_from_rot_nav_from_body, rot_nav_from_body_from_roll_pitch_heading,
    };
    use crate::GpsTime;

    #[test]
    fn noise_free_stationary_data_give_the_attitude() {
        let e = Ellipsoid::WGS84;
        let pos = Geodetic::from_degrees(30.5, 114.3, 25.0);
        for &(r, p, h) in &[(0.01, -0.02, 1.2), (-0.3, 0.2, -2.8), (0.0, 0.0, 0.0)] {
            let q =
                UnitQuaternion::from_matrix(&rot_nav_from_body_from_roll_pitch_heading(r, p, h));
            let dt = 0.005;
            let g = Vector3::new(0.0, 0.0, e.normal_gravity(pos.lat, pos.height));
            let inc = ImuIncrement {
                time: GpsTime(0.0),
                dt,
                dtheta: q.inverse() * e.earth_rate_in_ned(pos.lat) * dt,
                dvel: -(q.inverse() * g) * dt,
            };
            let got = coarse_alignment(&e, &pos, &vec![inc; 200]).unwrap();
            let (r2, p2, h2) =
                roll_pitch_heading_from_rot_nav_from_body(got.to_rotation_matrix().matrix());
            assert!(
                (r2 - r).abs() < 1e-9 && (p2 - p).abs() < 1e-9,
                "level {r2} {p2}"
            );
            let dh = (h2 - h + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            assert!(dh.abs() < 1e-9, "heading {h2} vs {h}");
        }
    }

    #[test]
    fn errors_and_heading_from_velocity() {
        let e = Ellipsoid::WGS84;
        let pos = Geodetic::from_degrees(30.0, 0.0, 0.0);
        assert_eq!(
            coarse_alignment(&e, &pos, &[]),
            Err(AlignmentError::NoData.into())
        );
        let moving = ImuIncrement {
            time: GpsTime(0.0),
            dt: 1.0,
            dtheta: Vector3::zeros(),
            dvel: Vector3::new(0.0, 0.0, -5.0),
        };
        assert!(matches!(
            coarse_alignment(&e, &pos, &[moving]),
            Err(InsError::Alignment(AlignmentError::NotStationary(_)))
        ));
        let h = heading_from_velocity(&Vector3::new(-10.0, -10.0, 1.0), 1.0).unwrap();
        assert!((h.to_degrees() + 135.0).abs() < 1e-12);
        assert!(matches!(
            heading_from_velocity(&Vector3::new(0.1, 0.0, 0.0), 1.0),
            Err(InsError::Alignment(AlignmentError::TooSlow { .. }))
        ));
    }
}
