//! The high-level payload controller, eq. (8), and the distribution of its wrench to the agents
//! by the inverse grasp description matrix, eq. (6) (`VirtualLinkage::agent_share`).
//!
//! ```text
//! F_o = C_o + M^_o (xdd_o^d + K_ov (xd_o^d - xd_o) + K_op (x_o^d - x_o))      (eq. 8)
//! [F_1; ...; F_N] = G^-1 [F_o; F_int^d]                                      (eq. 6)
//! ```
//! `M^_o` is the ESTIMATED payload inertia (case II of the paper underestimates the mass);
//! `C_o = 0` in the plane.

use crate::error::{Error, Result};
use crate::math::{perp, wrap_angle, Rot2, Vec2, Vec3};
use crate::payload::PayloadInertia;
use crate::reference::LineSine;
use crate::signals::PointReference;
use crate::trajectory::{Heading, Path};

/// Gains of eq. (8), per axis `[x, y, psi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadGains {
    /// K_op, 1/s^2. Default 25 (omega_n = 5 rad/s).
    pub kp: Vec3,
    /// K_ov, 1/s. Default 10 (critically damped).
    pub kv: Vec3,
}

impl Default for PayloadGains {
    fn default() -> Self {
        PayloadGains {
            kp: Vec3::repeat(25.0),
            kv: Vec3::repeat(10.0),
        }
    }
}

impl PayloadGains {
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("payload_kp", &self.kp), ("payload_kv", &self.kv)] {
            if let Some(x) = v.iter().copied().find(|x| !(x.is_finite() && *x >= 0.0)) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: x,
                    requirement: "finite and non-negative",
                });
            }
            if let Some(x) = v.iter().copied().find(|x| *x > super::MAX_GAIN_MAGNITUDE) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: x,
                    requirement: super::agent::GAIN_BOUND_TEXT,
                });
            }
        }
        Ok(())
    }
}

/// A desired payload motion `x_o^d(t)` of eq. (8): the position along a [`Path`] (the paper's
/// [`LineSine`] or another kind of `crate::trajectory`), the heading a [`Heading`].
#[derive(Debug, Clone, PartialEq)]
pub struct PayloadReference {
    pub position: Path,
    pub heading: Heading,
}

/// Pose, twist and acceleration of the payload reference at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseReference {
    pub pose: Vec3,
    pub twist: Vec3,
    pub acceleration: Vec3,
}

impl PayloadReference {
    /// The paper's reference: `r_d = [0.5 + 0.1 t, 0.25 sin(0.2 pi t)]`, heading 0.
    pub fn paper() -> Self {
        PayloadReference {
            position: Path::LineSine(LineSine::paper()),
            heading: Heading::Rate {
                heading: 0.0,
                rate: 0.0,
            },
        }
    }

    /// Pose, twist and acceleration at `t` (no allocation).
    #[inline]
    pub fn at(&self, t: f64) -> PoseReference {
        let p = self.position.at(t);
        let [psi, psi_d, psi_dd] = self.heading.at(&self.position, t);
        PoseReference {
            pose: Vec3::new(p.position.x, p.position.y, psi),
            twist: Vec3::new(p.velocity.x, p.velocity.y, psi_d),
            acceleration: Vec3::new(p.acceleration.x, p.acceleration.y, psi_dd),
        }
    }
}

impl PoseReference {
    /// The path of the body point `rho` (body frame): the grasp point's desired path.
    pub fn point(&self, rho: Vec2) -> PointReference {
        self.point_rotated(rho, &Rot2::new(self.pose.z))
    }

    /// [`point`](Self::point) with the rotation of the reference heading given.
    #[inline]
    pub fn point_rotated(&self, rho: Vec2, rot: &Rot2) -> PointReference {
        let r = rot.apply(rho);
        let w = self.twist.z;
        PointReference {
            position: Vec2::new(self.pose.x, self.pose.y) + r,
            velocity: Vec2::new(self.twist.x, self.twist.y) + perp(r) * w,
            acceleration: Vec2::new(self.acceleration.x, self.acceleration.y)
                + perp(r) * self.acceleration.z
                - r * (w * w),
        }
    }
}

impl PoseReference {
    /// The tracking errors `(e, e_dot)` of a payload at `pose`, `twist`: `e = x_d - x` with the
    /// heading error wrapped to (-pi, pi], `e_dot = xdot_d - xdot`.
    #[inline]
    pub fn errors(&self, pose: &Vec3, twist: &Vec3) -> (Vec3, Vec3) {
        let mut e = self.pose - pose;
        e.z = wrap_angle(e.z);
        (e, self.twist - twist)
    }
}

/// F_o of eq. (8), world frame, from the estimated inertia `model` and the (estimated) payload
/// pose and twist. The heading error is wrapped to (-pi, pi].
pub fn resultant_wrench(
    model: &PayloadInertia,
    gains: &PayloadGains,
    reference: &PoseReference,
    pose: &Vec3,
    twist: &Vec3,
) -> Vec3 {
    let (e, ed) = reference.errors(pose, twist);
    let a = reference.acceleration + gains.kv.component_mul(&ed) + gains.kp.component_mul(&e);
    model.mass_matrix() * a
}
