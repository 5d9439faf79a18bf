//! The two angle sequences of the seed, for the edges of the program (file formats, reports);
//! inside, orient works with rotation matrices and quaternions.
//!
//! * **Roll-pitch-heading** (seed eq. 3): `C_b^n = rot_nav_from_body = R_z(κ) R_y(φ) R_x(ω)`
//!   with roll ω, pitch φ, heading κ — the navigation (aerospace z-y-x) sequence, body x
//!   forward, y right, z down, nav = NED.
//! * **Omega-phi-kappa** (seed eq. 12): `R_ωφκ = R_x(ω) R_y(φ) R_z(κ)`, the photogrammetric
//!   sequence, so that `r13 = sin φ`, `ω = atan2(−r23, r33)`, `κ = atan2(−r12, r11)`.
//!
//! `R_x, R_y, R_z` are the active rotations about the axes by the angle (right-handed).

use nalgebra::Matrix3;

fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Seed eq. 3: `rot_nav_from_body` from roll ω, pitch φ, heading κ (rad).
pub fn rot_nav_from_body_from_roll_pitch_heading(
    roll: f64,
    pitch: f64,
    heading: f64,
) -> Matrix3<f64> {
    rot_z(heading) * rot_y(pitch) * rot_x(roll)
}

/// The inverse of [`rot_nav_from_body_from_roll_pitch_heading`]: `(roll, pitch, heading)` with
/// pitch in [−π/2, π/2] and heading in (−π, π]. At pitch ±90° the roll is set to 0.
pub fn roll_pitch_heading_from_rot_nav_from_body(r: &Matrix3<f64>) -> (f64, f64, f64) {
    let pitch = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    if r[(2, 0)].abs() > 1.0 - 1e-12 {
        // Gimbal lock: only heading − roll (or heading + roll) is defined.
        let heading = (-r[(0, 1)]).atan2(r[(1, 1)]);
        return (0.0, pitch, heading);
    }
    let roll = r[(2, 1)].atan2(r[(2, 2)]);
    let heading = r[(1, 0)].atan2(r[(0, 0)]);
    (roll, pitch, heading)
}

/// Seed eq. 12: `R_ωφκ = R_x(ω) R_y(φ) R_z(κ)` (rad).
pub fn rot_from_omega_phi_kappa(omega: f64, phi: f64, kappa: f64) -> Matrix3<f64> {
    rot_x(omega) * rot_y(phi) * rot_z(kappa)
}

/// The inverse of [`rot_from_omega_phi_kappa`] by seed eq. 12 (with atan2): `(ω, φ, κ)`, φ in
/// [−π/2, π/2]. At φ = ±90° ω is set to 0.
pub fn omega_phi_kappa_from_rot(r: &Matrix3<f64>) -> (f64, f64, f64) {
    let phi = r[(0, 2)].clamp(-1.0, 1.0).asin();
    if r[(0, 2)].abs() > 1.0 - 1e-12 {
        let kappa = r[(1, 0)].atan2(r[(1, 1)]);
        return (0.0, phi, kappa);
    }
    let omega = (-r[(1, 2)]).atan2(r[(2, 2)]);
    let kappa = (-r[(0, 1)]).atan2(r[(0, 0)]);
    (omega, phi, kappa)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roll_pitch_heading_is_seed_equation_3() {
        let (w, p, k) = (0.1, -0.2, 2.5);
        let r = rot_nav_from_body_from_roll_pitch_heading(w, p, k);
        let (sw, cw) = w.sin_cos();
        let (sp, cp) = p.sin_cos();
        let (sk, ck) = k.sin_cos();
        let seed = Matrix3::new(
            cp * ck,
            sw * sp * ck - cw * sk,
            cw * sp * ck + sw * sk,
            cp * sk,
            sw * sp * sk + cw * ck,
            cw * sp * sk - sw * ck,
            -sp,
            sw * cp,
            cw * cp,
        );
        assert!((r - seed).norm() < 1e-15);
        let (w2, p2, k2) = roll_pitch_heading_from_rot_nav_from_body(&r);
        assert!((w2 - w).abs() < 1e-14 && (p2 - p).abs() < 1e-14 && (k2 - k).abs() < 1e-14);
    }

    #[test]
    fn omega_phi_kappa_is_seed_equation_12() {
        let (w, p, k) = (-0.3, 0.4, -1.9);
        let r = rot_from_omega_phi_kappa(w, p, k);
        assert!((r[(0, 2)] - p.sin()).abs() < 1e-15);
        assert!(((-r[(1, 2)] / r[(2, 2)]).atan() - w).abs() < 1e-14);
        let (w2, p2, k2) = omega_phi_kappa_from_rot(&r);
        assert!((w2 - w).abs() < 1e-14 && (p2 - p).abs() < 1e-14 && (k2 - k).abs() < 1e-14);
        // Gimbal lock keeps the rotation.
        let lock = rot_from_omega_phi_kappa(0.0, std::f64::consts::FRAC_PI_2, 0.7);
        let (a, b, c) = omega_phi_kappa_from_rot(&lock);
        assert!((rot_from_omega_phi_kappa(a, b, c) - lock).norm() < 1e-12);
    }
}
