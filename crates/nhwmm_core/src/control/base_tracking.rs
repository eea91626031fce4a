//! Look-ahead point tracking of the base by input-output linearization, eqs. (16)-(19)
//! (Yamamoto & Yun 1994; Sarkar, Yun & Kumar 1994).
//!
//! The output is the look-ahead point P_a, `xdot_a = Phi z_a` with `z_a` the wheel rates. The
//! outer loop, eq. (19), asks for
//!
//! ```text
//! xdd_a* = xdd_a^d + k_av (xd_a^d - xd_a) + k_ap (x_a^d - x_a)
//! ```
//! and eq. (17) turns that into wheel accelerations `zdd_a = Phi^-1 (xdd_a* - Phidot z_a)`.

use crate::math::Vec2;
use crate::signals::PointReference;

/// Gains of eq. (19).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseGains {
    /// k_ap, 1/s^2.
    pub kp: f64,
    /// k_av, 1/s.
    pub kv: f64,
}

/// How the base task enters the end-effector task's null space.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NullSpaceMode {
    /// Strictly prioritized (Sentis & Khatib): the base task acts through the projected Jacobian
    /// `J_a N`, with its own operational-space inertia, given the acceleration the primary
    /// task produces. Both tasks are met exactly wherever `[J; J_a]` has full rank.
    Prioritized,
    /// The paper's form read as `N^T [tau_a; 0; 0]`: wheel torques `tau_a` from the base's inverse
    /// dynamics, eq. (16), projected by `N^T`. The projection removes part of the base command, so
    /// the two tasks couple.
    Paper,
    /// The paper's eq. (14) null-space term read as `N^T M~ v` with `v = [zdd_a; qdd_b]`: the wheel
    /// accelerations of eq. (17) and the arm accelerations the primary task produces, mapped by
    /// the reduced inertia and projected by `N^T`.
    PaperInertial,
}

/// xdd_a* of eq. (19).
#[inline]
pub fn lookahead_acceleration(
    g: &BaseGains,
    reference: &PointReference,
    position: &Vec2,
    velocity: &Vec2,
) -> Vec2 {
    super::impedance::pd_acceleration(g.kp, g.kv, reference, position, velocity)
}
