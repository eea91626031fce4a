//! The paper's forms of the agent's law ([`NullSpaceMode::Paper`],
//! [`NullSpaceMode::PaperInertial`]): eq. (14) with the dynamically consistent inverse and the
//! explicit null-space projector,
//!
//! ```text
//! F_1 = Lambda (u - Jdot nu) + Jbar^T h~ + F_ff,   tau_1 = J^T F_1           (eq. 14, F_ff: F_d or F_E)
//! v   = [zdd_a; qdd_b]                 (eq. 17's wheels, the arm as the primary task moves it)
//! tau = tau_1 + N^T tau_0,   tau_0 = [tau_a; 0; 0] (eq. 16, Paper)  or  M~ v (PaperInertial)
//! ```
//! The projection removes part of the base command, so the two tasks couple.
//!
//! [`NullSpaceMode::Paper`]: super::NullSpaceMode::Paper
//! [`NullSpaceMode::PaperInertial`]: super::NullSpaceMode::PaperInertial

use super::base_tracking::{base_torques, wheel_accelerations, NullSpaceMode};
use super::operational_space::{damped_inverse, OperationalSpace};
use crate::error::Result;
use crate::math::{Chol4, Nu, Vec2};
use crate::model::ReducedTerms;

/// The torques of the paper's form `mode` (`Paper` or `PaperInertial`) for the end-effector
/// command `u` (eq. 15), the look-ahead command `ua` (eq. 19), the fed-forward force `F_ff` and
/// the (filtered) wrist reading `F_E`; with the condition numbers of `J M~^-1 J^T` and
/// `J_a M~^-1 J_a^T`. Errors if Phi of eq. (17) is singular.
#[allow(clippy::too_many_arguments)]
pub fn projected_torques(
    chol: &Chol4,
    t: &ReducedTerms,
    mode: NullSpaceMode,
    u: &Vec2,
    ua: &Vec2,
    force_feedforward: &Vec2,
    force_measured: &Vec2,
    threshold: f64,
) -> Result<(Nu, f64, f64)> {
    let (j, ja) = (&t.ee.jacobian, &t.lookahead.jacobian);
    let os = OperationalSpace::new(chol, j, threshold);
    let f1 = os.lambda * (u - t.ee.bias) + os.jbar.transpose() * t.bias + force_feedforward;
    let tau1 = j.transpose() * f1;
    let nudot1 = chol.solve(&(tau1 - t.bias - j.transpose() * force_measured));
    let zdd = wheel_accelerations(&t.lookahead, ua)?;
    // v = [zdd_a; qdd_b]
    let acc = Nu::new(zdd[0], zdd[1], nudot1[2], nudot1[3]);
    let tau0 = if mode == NullSpaceMode::Paper {
        let tau_a = base_torques(t, &acc, force_measured);
        Nu::new(tau_a[0], tau_a[1], 0.0, 0.0)
    } else {
        t.mass * acc // M~ v
    };
    let cond_a = damped_inverse(&(ja * chol.solve_mat(&ja.transpose())), threshold).1;
    Ok((
        tau1 + os.null_space_projector(j).transpose() * tau0,
        os.condition,
        cond_a,
    ))
}
