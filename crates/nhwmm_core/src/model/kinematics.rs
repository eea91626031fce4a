//! Kinematics of one NH-WMM: points on its bodies, their Jacobians in the reduced velocities
//! `nu`, and the acceleration terms `Jdot nu`.
//!
//! Every point of the mechanism moves with the base (speed `v`, yaw rate `omega`) and the arm
//! joints. With `nu = [thetadot_R, thetadot_L, thetadot_1, thetadot_2]`:
//!
//! ```text
//! v     = r (thetadot_R + thetadot_L) / 2        (axle-centre speed)
//! omega = r (thetadot_R - thetadot_L) / (2 b)    (yaw rate, phidot)
//! pdot  = v h + omega g_omega + thetadot_1 g_1 + thetadot_2 g_2
//! ```
//! with `h = (cos phi, sin phi)`, `n = (-sin phi, cos phi)`. The columns of the 2 x 4 Jacobian
//! are then `(r/2) h +- (r/2b) g_omega`, `g_1`, `g_2`, and the acceleration with `nudot = 0` is the
//! bias term `Jdot nu`.

use crate::error::{Error, Result};
use crate::math::{perp, unit, Jac2x4, Mat2, Nu, Vec2, Q};
use crate::model::WmmParams;

/// A point of the mechanism: position, Jacobian in `nu` (`pdot = J nu`) and `Jdot nu`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointKinematics {
    /// World position, m.
    pub position: Vec2,
    /// `d position / dt = jacobian * nu`.
    pub jacobian: Jac2x4,
    /// `Jdot nu`: the point's acceleration when `nudot = 0`.
    pub bias: Vec2,
}

/// Base velocity terms shared by every point: heading frame, `v`, `omega`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BaseFrame {
    pub p: Vec2,
    pub h: Vec2,
    pub n: Vec2,
    pub v: f64,
    pub omega: f64,
    /// r / 2
    pub half_r: f64,
    /// r / (2 b)
    pub k: f64,
}

impl BaseFrame {
    #[inline]
    pub fn new(p: &WmmParams, q: &Q, nu: &Nu) -> Self {
        let h = unit(q[2]);
        let half_r = 0.5 * p.wheel_radius;
        let k = half_r / p.half_track;
        BaseFrame {
            p: Vec2::new(q[0], q[1]),
            h,
            n: perp(h),
            v: half_r * (nu[0] + nu[1]),
            omega: k * (nu[0] - nu[1]),
            half_r,
            k,
        }
    }

    /// The Jacobian of a velocity `v h + omega g_omega + thetadot_1 g_1 + thetadot_2 g_2`.
    #[inline]
    fn jacobian(&self, g_omega: Vec2, g1: Vec2, g2: Vec2) -> Jac2x4 {
        let a = self.h * self.half_r;
        let w = g_omega * self.k;
        Jac2x4::from_columns(&[a + w, a - w, g1, g2])
    }

    /// The Jacobian of a velocity increment `omega g_omega + thetadot_1 g_1 + thetadot_2 g_2`
    /// (a point on the arm relative to the shoulder).
    #[inline]
    fn rate_jacobian(&self, g_omega: Vec2, g1: Vec2, g2: Vec2) -> Jac2x4 {
        let w = g_omega * self.k;
        Jac2x4::from_columns(&[w, -w, g1, g2])
    }

    /// A point fixed on the base at base-frame coordinates `(px, py)` from the CM; `d` = cm_offset.
    #[inline]
    pub fn base_point(&self, d: f64, px: f64, py: f64) -> PointKinematics {
        let g_omega = self.n * (d + px) - self.h * py;
        PointKinematics {
            position: self.p + self.h * px + self.n * py,
            jacobian: self.jacobian(g_omega, Vec2::zeros(), Vec2::zeros()),
            bias: self.n * (self.v * self.omega)
                - (self.h * (d + px) + self.n * py) * (self.omega * self.omega),
        }
    }
}

/// Arm terms: link directions and absolute rates.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ArmFrame {
    pub e1: Vec2,
    pub e12: Vec2,
    /// phidot + thetadot_1
    pub w1: f64,
    /// phidot + thetadot_1 + thetadot_2
    pub w12: f64,
}

impl ArmFrame {
    #[inline]
    pub fn new(q: &Q, nu: &Nu, omega: f64) -> Self {
        ArmFrame {
            e1: unit(q[2] + q[5]),
            e12: unit(q[2] + q[5] + q[6]),
            w1: omega + nu[2],
            w12: omega + nu[2] + nu[3],
        }
    }
}

/// The shoulder's kinematics (arm joint 1, on the base).
#[inline]
pub(crate) fn shoulder(p: &WmmParams, b: &BaseFrame) -> PointKinematics {
    b.base_point(p.cm_offset, p.mount_offset, 0.0)
}

/// A point on link 2 at distance `s` from joint 2.
#[inline]
pub(crate) fn link2_point(
    p: &WmmParams,
    b: &BaseFrame,
    a: &ArmFrame,
    sh: &PointKinematics,
    s: f64,
) -> PointKinematics {
    let l1 = p.link1_length;
    let g1 = perp(a.e1) * l1 + perp(a.e12) * s;
    let g2 = perp(a.e12) * s;
    PointKinematics {
        position: sh.position + a.e1 * l1 + a.e12 * s,
        jacobian: sh.jacobian + b.rate_jacobian(g1, g1, g2),
        bias: sh.bias - a.e1 * (l1 * a.w1 * a.w1) - a.e12 * (s * a.w12 * a.w12),
    }
}

/// The end-effector (end of link 2): position, J (2 x 4) and `Jdot nu`.
pub fn end_effector(p: &WmmParams, q: &Q, nu: &Nu) -> PointKinematics {
    let b = BaseFrame::new(p, q, nu);
    let a = ArmFrame::new(q, nu, b.omega);
    let sh = shoulder(p, &b);
    link2_point(p, &b, &a, &sh, p.link2_length)
}

/// World positions of the shoulder (joint 1) and the elbow (joint 2), for drawing.
pub fn arm_joints(p: &WmmParams, q: &Q) -> (Vec2, Vec2) {
    let shoulder = Vec2::new(q[0], q[1]) + unit(q[2]) * p.mount_offset;
    (shoulder, shoulder + unit(q[2] + q[5]) * p.link1_length)
}

/// The look-ahead point P_a (`lookahead` ahead of the base CM): position, `[Phi, 0]` and `Phidot z_a`.
pub fn lookahead_point(p: &WmmParams, q: &Q, nu: &Nu) -> PointKinematics {
    let b = BaseFrame::new(p, q, nu);
    b.base_point(p.cm_offset, p.lookahead, 0.0)
}

/// Phi of eq. (17): the 2 x 2 map from the wheel rates `[thetadot_R, thetadot_L]` to the velocity
/// of P_a. `det Phi = -r^2 (L + d) / (2 b)`.
pub fn lookahead_jacobian(p: &WmmParams, q: &Q) -> Mat2 {
    let j = lookahead_point(p, q, &Nu::zeros()).jacobian;
    j.fixed_view::<2, 2>(0, 0).into_owned()
}

/// Arm inverse kinematics relative to the base: joint angles `(theta_1, theta_2)` that put the
/// end-effector at `target` for a base at `(x, y, phi)`. `elbow` = +1 or -1 picks the branch
/// (sign of `theta_2`).
pub fn arm_inverse_kinematics(
    p: &WmmParams,
    base: (f64, f64, f64),
    target: Vec2,
    elbow: f64,
    agent: usize,
) -> Result<(f64, f64)> {
    let (x, y, phi) = base;
    let h = unit(phi);
    let shoulder = Vec2::new(x, y) + h * p.mount_offset;
    let rel = target - shoulder;
    let dist = rel.norm();
    let (l1, l2) = (p.link1_length, p.link2_length);
    let (min, max) = ((l1 - l2).abs(), l1 + l2);
    if !(dist > min && dist < max) {
        return Err(Error::Unreachable {
            agent,
            distance: dist,
            min,
            max,
        });
    }
    let c2 = ((dist * dist - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
    let theta2 = elbow.signum() * c2.acos();
    let alpha = rel.y.atan2(rel.x);
    let beta = (l2 * theta2.sin()).atan2(l1 + l2 * theta2.cos());
    Ok((wrap_angle(alpha - beta - phi), theta2))
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a - tau * (a / tau).round();
    if w <= -std::f64::consts::PI {
        w + tau
    } else {
        w
    }
}
