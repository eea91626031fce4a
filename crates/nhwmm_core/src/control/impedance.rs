//! End-effector hybrid impedance control, eq. (15):
//!
//! ```text
//! u = xdd_d + k_v (xd_d - xd) + k_p (x_d - x) + k_f (F_d - F_E)
//! ```
//! `u` is the commanded end-effector acceleration; `F_d` the desired force the end-effector
//! applies to the environment (the payload) and `F_E` the measured one.

use crate::math::Vec2;
use crate::signals::PointReference;

/// Gains of eq. (15).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceGains {
    /// k_p, 1/s^2.
    pub kp: f64,
    /// k_v, 1/s.
    pub kv: f64,
    /// k_f, 1/kg (m/s^2 per N of force error).
    pub kf: f64,
}

/// The tracking acceleration `xdd_d + k_v (xd_d - xd) + k_p (x_d - x)`, shared by eqs. (15) and (19).
#[inline]
pub fn pd_acceleration(
    kp: f64,
    kv: f64,
    reference: &PointReference,
    position: &Vec2,
    velocity: &Vec2,
) -> Vec2 {
    reference.acceleration
        + (reference.velocity - velocity) * kv
        + (reference.position - position) * kp
}

/// u of eq. (15).
#[inline]
pub fn hybrid_impedance(
    g: &ImpedanceGains,
    reference: &PointReference,
    force_desired: &Vec2,
    position: &Vec2,
    velocity: &Vec2,
    force_measured: &Vec2,
) -> Vec2 {
    pd_acceleration(g.kp, g.kv, reference, position, velocity)
        + (force_desired - force_measured) * g.kf
}
