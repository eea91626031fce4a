//! Look-ahead point tracking of the base by input-output linearization, eqs. (16)-(19)
//! (Yamamoto & Yun 1994; Sarkar, Yun & Kumar 1994).
//!
//! The output is the look-ahead point P_a, `xdot_a = Phi z_a` with `z_a` the wheel rates. The
//! outer loop, eq. (19), asks for
//!
//! ```text
//! xdd_a* = xdd_a^d + k_av (xd_a^d - xd_a) + k_ap (x_a^d - x_a)
//! ```
//! and eq. (17) turns that into wheel accelerations `zdd_a = Phi^-1 (xdd_a* - Phidot z_a)`
//! ([`wheel_accelerations`]). Eq. (16), the base's inverse dynamics, gives the wheel torques
//! `tau_a` that produce them ([`base_torques`]). How that command enters the end-effector task's
//! null space is [`NullSpaceMode`]: strictly prioritized (`control/prioritized.rs`) or the paper's
//! projected forms (`control/projected.rs`).

use crate::error::{Error, Result};
use crate::math::{Mat2, Nu, Vec2};
use crate::model::{PointKinematics, ReducedTerms};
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

/// zdd_a of eq. (17): the wheel accelerations `Phi^-1 (xdd_a* - Phidot z_a)` that give the
/// look-ahead point the acceleration `xdd_a* = ua`. `lookahead` is P_a's kinematics, whose
/// Jacobian is `[Phi 0]` and whose bias is `Phidot z_a`. Errors if Phi is singular
/// (`det Phi = -r^2 (L + d) / (2 b)`: only for `L + d = 0`).
#[inline]
pub fn wheel_accelerations(lookahead: &PointKinematics, ua: &Vec2) -> Result<Vec2> {
    let phi: Mat2 = lookahead.jacobian.fixed_view::<2, 2>(0, 0).into_owned();
    let phi_inv = phi.try_inverse().ok_or_else(|| Error::Singular {
        what: "Phi of eq. (17)".into(),
    })?;
    Ok(phi_inv * (ua - lookahead.bias))
}

/// tau_a of eq. (16): the wheel rows of the reduced inverse dynamics
/// `M~ v + h~ + J^T F_E` for the accelerations `v` and the end-effector's contact force `F_E`.
#[inline]
pub fn base_torques(t: &ReducedTerms, v: &Nu, contact_force: &Vec2) -> Vec2 {
    let rows = t.mass * v + t.bias + t.ee.jacobian.transpose() * contact_force;
    Vec2::new(rows[0], rows[1])
}
