//! Kinematics of one NH-WMM: points on its bodies, their Jacobians in the reduced velocities
//! `nu`, and the acceleration terms `Jdot nu`.
//!
//! Every point of the mechanism moves with the base (axle speed `v`, yaw rate `omega`) and the
//! arm joints. With `nu = [thetadot_R, thetadot_L, thetadot_1, thetadot_2]`:
//!
//! ```text
//! v     = r (thetadot_R + thetadot_L) / 2        (axle-centre speed)
//! omega = r (thetadot_R - thetadot_L) / (2 b)    (yaw rate, phidot)
//! pdot  = R(phi) [ v (1, 0) + omega g_omega + thetadot_1 g_1 + thetadot_2 g_2 ]
//! ```
//! (`v` and `omega`: [`UnicycleMap`]), with the columns `g` in the
//! base frame, where they depend on `theta_1` and `theta_1 + theta_2` only. The 2 x 4 Jacobian's columns are `R ((r/2)(1, 0) +- (r/2b) g_omega)`, `R g_1`, `R g_2`,
//! and the acceleration with `nudot = 0` is the bias term `Jdot nu`. [`reduced_terms`] builds the
//! reduced dynamics from the same points.
//!
//! [`reduced_terms`]: crate::model::reduced_terms

use crate::error::{Error, Result};
use crate::lanes::Real;
use crate::math::{perp, unit, wrap_angle, Jac2x4, M2x4, Mat2, Nu, Rot2, Vec2, Q, V2, V4, V7};
use crate::model::constraints::UnicycleMap;
use crate::model::WmmParams;

/// A point of the mechanism: position, Jacobian in `nu` (`pdot = J nu`) and `Jdot nu`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointKinematics<T = f64> {
    /// World position, m.
    pub position: V2<T>,
    /// `d position / dt = jacobian * nu`.
    pub jacobian: M2x4<T>,
    /// `Jdot nu`: the point's acceleration when `nudot = 0`.
    pub bias: V2<T>,
}

/// The kinematic state of one agent in its base frame (x ahead, y to the left, origin at the
/// base CM) and in the unicycle velocities `u = (v, omega, thetadot_1, thetadot_2)`: what every
/// point of the mechanism is computed from. Only `theta_1` and `theta_1 + theta_2` enter; the
/// heading is applied last, by [`point_in_world`](Self::point_in_world).
#[derive(Debug, Clone, Copy)]
pub(crate) struct BaseFrameKinematics<T = f64> {
    /// Heading rotation and the base CM, world frame.
    pub rot: Rot2<T>,
    pub base: V2<T>,
    /// r / 2 and r / (2 b): `v = (r/2)(thetadot_R + thetadot_L)`, `omega = (r/2b)(thetadot_R - thetadot_L)`.
    pub hr: T,
    pub k: T,
    pub v: T,
    pub w: T,
    /// `omega + thetadot_1`, `omega + thetadot_1 + thetadot_2`: the links' absolute yaw rates.
    pub w1: T,
    pub w12: T,
    /// Link directions in the base frame and their normals.
    pub e1: V2<T>,
    pub e12: V2<T>,
    pub n1: V2<T>,
    pub n12: V2<T>,
    /// d (cm_offset), a (mount_offset), l_1.
    pub d: T,
    pub a: T,
    pub l1: T,
}

/// A body point in the base frame: position, its velocity's columns along `omega`,
/// `thetadot_1`, `thetadot_2` (the `v` column is `(1, 0)` for every point), and its
/// acceleration at `nudot = 0`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BasePoint<T = f64> {
    pub position: V2<T>,
    pub g_omega: V2<T>,
    pub g1: V2<T>,
    pub g2: V2<T>,
    pub bias: V2<T>,
}

impl<T: Real> BaseFrameKinematics<T> {
    #[inline(always)]
    pub fn new(p: &WmmParams<T>, q: &V7<T>, nu: &V4<T>) -> Self {
        let (s1, c1) = q[5].sin_cos();
        let (s12, c12) = (q[5] + q[6]).sin_cos();
        let map = UnicycleMap::<T>::new(p);
        let (hr, k) = (map.half_radius, map.yaw_gain);
        let w = map.yaw_rate(nu);
        let (e1, e12) = (V2::new(c1, s1), V2::new(c12, s12));
        Self {
            rot: Rot2::<T>::new(q[2]),
            base: V2::new(q[0], q[1]),
            hr,
            k,
            v: map.forward_speed(nu),
            w,
            w1: w + nu[2],
            w12: w + nu[2] + nu[3],
            e1,
            e12,
            n1: perp(e1),
            n12: perp(e12),
            d: p.cm_offset,
            a: p.mount_offset,
            l1: p.link1_length,
        }
    }

    /// A point fixed on the base at `(px, py)` from the CM: velocity `v h + omega ((d + px) n - py h)`.
    #[inline(always)]
    pub fn base_point(&self, px: T, py: T) -> BasePoint<T> {
        let (v, w, d) = (self.v, self.w, self.d);
        BasePoint::<T> {
            position: V2::new(px, py),
            g_omega: V2::new(-py, d + px),
            g1: V2::zeros(),
            g2: V2::zeros(),
            bias: V2::new(-w * w * (d + px), v * w - w * w * py),
        }
    }

    /// A point on link 1 at distance `s` from the shoulder.
    #[inline(always)]
    pub fn link1_point(&self, s: T) -> BasePoint<T> {
        let sh = self.base_point(self.a, T::zero());
        BasePoint::<T> {
            position: sh.position + self.e1 * s,
            g_omega: sh.g_omega + self.n1 * s,
            g1: self.n1 * s,
            g2: V2::zeros(),
            bias: sh.bias - self.e1 * (s * self.w1 * self.w1),
        }
    }

    /// A point on link 2 at distance `s` from the elbow.
    #[inline(always)]
    pub fn link2_point(&self, s: T) -> BasePoint<T> {
        let sh = self.base_point(self.a, T::zero());
        let g1 = self.n1 * self.l1 + self.n12 * s;
        BasePoint::<T> {
            position: sh.position + self.e1 * self.l1 + self.e12 * s,
            g_omega: sh.g_omega + g1,
            g1,
            g2: self.n12 * s,
            bias: sh.bias
                - self.e1 * (self.l1 * self.w1 * self.w1)
                - self.e12 * (s * self.w12 * self.w12),
        }
    }

    /// World positions of the shoulder (joint 1) and the elbow (joint 2): the base CM plus the
    /// heading rotation of `(a, 0)` and of `(a, 0) + l_1 e_1`.
    #[inline(always)]
    pub fn arm_joints(&self) -> (V2<T>, V2<T>) {
        let shoulder = V2::new(self.a, T::zero());
        (
            self.base + self.rot.apply(shoulder),
            self.base + self.rot.apply(shoulder + self.e1 * self.l1),
        )
    }

    /// The point in the world frame, with its Jacobian in `nu`: columns
    /// `R ((r/2) (1, 0) +- (r/2b) g_omega)`, `R g_1`, `R g_2`.
    #[inline(always)]
    pub fn point_in_world(&self, pt: &BasePoint<T>) -> PointKinematics<T> {
        let rot = &self.rot;
        let a = rot.apply(V2::new(self.hr, T::zero()));
        let gw = rot.apply(pt.g_omega) * self.k;
        PointKinematics::<T> {
            position: self.base + rot.apply(pt.position),
            jacobian: M2x4::from_columns(&[a + gw, a - gw, rot.apply(pt.g1), rot.apply(pt.g2)]),
            bias: rot.apply(pt.bias),
        }
    }
}

/// The end-effector (end of link 2): position, J (2 x 4) and `Jdot nu`.
pub fn end_effector(p: &WmmParams, q: &Q, nu: &Nu) -> PointKinematics {
    let k = BaseFrameKinematics::new(p, q, nu);
    k.point_in_world(&k.link2_point(p.link2_length))
}

/// J (2 x 4) of the end-effector in the reduced velocities `nu` (`xdot_E = J nu`; it does not
/// depend on `nu`). The 7-coordinate form would be `J S^+`.
pub fn ee_jacobian(p: &WmmParams, q: &Q) -> Jac2x4 {
    end_effector(p, q, &Nu::zeros()).jacobian
}

/// The look-ahead point P_a (`lookahead` ahead of the base CM): position, `[Phi, 0]` and `Phidot z_a`.
pub fn lookahead_point(p: &WmmParams, q: &Q, nu: &Nu) -> PointKinematics {
    let k = BaseFrameKinematics::new(p, q, nu);
    k.point_in_world(&k.base_point(p.lookahead, 0.0))
}

/// The absolute heading of link 2, the end-effector's link: `phi + theta_1 + theta_2`, rad. The
/// passive grasp joint's angle is the payload heading `psi` relative to it.
#[inline(always)]
pub fn link2_heading<T: Real>(q: &V7<T>) -> T {
    q[2] + q[5] + q[6]
}

/// The yaw rate of link 2, `omega + thetadot_1 + thetadot_2`, rad/s (`omega` by [`UnicycleMap`]).
#[inline(always)]
pub fn link2_yaw_rate<T: Real>(p: &WmmParams<T>, nu: &V4<T>) -> T {
    UnicycleMap::<T>::new(p).yaw_rate(nu) + nu[2] + nu[3]
}

/// World positions of the shoulder (joint 1) and the elbow (joint 2), for drawing: the same
/// arithmetic as the plant's evaluation, which records them (`shoulder`, `elbow`).
pub fn arm_joints(p: &WmmParams, q: &Q) -> (Vec2, Vec2) {
    BaseFrameKinematics::new(p, q, &Nu::zeros()).arm_joints()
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
    if elbow != 1.0 && elbow != -1.0 {
        return Err(Error::InvalidParameter {
            name: "elbow".into(),
            value: elbow,
            requirement: "+1 or -1",
        });
    }
    crate::error::check_finite("base", [base.0, base.1, base.2].iter())?;
    crate::error::check_finite("target", target.iter())?;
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
