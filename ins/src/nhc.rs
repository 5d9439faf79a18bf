//! Non-holonomic constraints of a wheeled vehicle: it does not move sideways or vertically in
//! its own frame.
//!
//! With the body frame forward-right-down aligned with the vehicle, the IMU's velocity in the
//! body frame `v^b = C_n^b v^n` has `v^b_y = v^b_z = 0` up to the side slip, bounce and the
//! lever arm between the IMU and the rear axle (taken into the σ). In the error state
//! (`v̂ = v + δv`, `Ĉ_b^n = (I − [φ×]) C_b^n`): `v̂^b = v^b + C_n^b δv − C_n^b [v^n×] φ`, so the
//! measurement rows y and z of `z = v̂^b`, `H_δv = C_n^b`, `H_φ = −C_n^b [v^n×]`. The constraint
//! makes the heading observable from the GNSS velocity at any speed (the vehicle points where
//! it moves) and bounds the velocity error in a GNSS outage.
//!
//! Applied at the end of every covariance propagation step (at most 0.1 s) while the filter's
//! horizontal speed is at least `min_speed` (below it, at rest or turning on the spot, the
//! constraint carries little and a skid-steered vehicle violates it most). Each is an update, so
//! a kept epoch (the smoother's storage: about 10.6 kB per epoch for 21 states, i.e. about
//! 380 MB per hour of driving at 0.1 s steps instead of 38 MB at the 1 s default).

/// The constraint's σ and when it applies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonHolonomic {
    /// σ of the lateral (body y) velocity (m/s).
    pub sigma_lateral: f64,
    /// σ of the vertical (body z) velocity (m/s).
    pub sigma_vertical: f64,
    /// Smallest horizontal speed at which it applies (m/s).
    pub min_speed: f64,
}

impl Default for NonHolonomic {
    /// σ 0.1 m/s lateral and vertical (rough terrain, skid steering; a car on a road is nearer
    /// 0.02–0.05), from 0.1 m/s on.
    fn default() -> Self {
        Self {
            sigma_lateral: 0.1,
            sigma_vertical: 0.1,
            min_speed: 0.1,
        }
    }
}
