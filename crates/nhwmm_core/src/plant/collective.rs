//! The closed-chain plant: N agents and one payload, each end-effector pinned to its grasp point.
//!
//! State (flat, length `6 + 11 N`, [`super::layout`]): payload pose `[x_o, y_o, psi]` and twist,
//! then per agent `q` (7) and `nu` (4). The equations, for agent i with grasp force `F_i` (the force its
//! end-effector applies to the payload, world frame):
//!
//! ```text
//! M~_i nudot_i + h~_i = tau_i - J_i^T F_i                    (eq. 13, reduced)
//! M_o xdd_o           = sum_i W_i F_i                         (eq. 2-3, planar)
//! J_i nudot_i + Jdot_i nu_i = W_i^T xdd_o - psidot^2 r_i - 2 alpha phidot_i - beta^2 phi_i
//! ```
//! The last line is the loop closure `ee_i = x_o + R(psi) rho_i` differentiated twice, with
//! Baumgarte stabilization of the residual `phi_i`. Eliminating each agent's accelerations,
//! `F_i = Lambda_i (b_i - W_i^T xdd_o)`, leaves one 3 x 3 system for the payload,
//! `(M_o + sum W_i Lambda_i W_i^T) xdd_o = sum W_i Lambda_i b_i`: the solve is O(N), exact, and
//! yields the grasp forces (what the wrist force sensors read).

use crate::error::{Error, Result};
use crate::math::{
    inverse2, perp, rotate, wrap_angle, Chol4, Ldl, Mat2, Mat3, Mat4x2, Nu, Rot2, Vec2, Vec3, Q,
};
use crate::model::{link2_heading, link2_yaw_rate, reduced_terms, WmmParams};
use crate::payload::{grasp_map, PayloadInertia};
use crate::signals::{AgentSensors, Sensors};

use super::layout::StateLayout;

/// Baumgarte stabilization of the loop closure: `phidd + 2 alpha phid + beta^2 phi = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Baumgarte {
    /// alpha, 1/s. Default 10.
    pub alpha: f64,
    /// beta, 1/s. Default 10 (critically damped with alpha = beta).
    pub beta: f64,
}

impl Default for Baumgarte {
    fn default() -> Self {
        Baumgarte {
            alpha: 10.0,
            beta: 10.0,
        }
    }
}

/// The physical collective: agents, payload, grasp points, closure stabilization.
#[derive(Debug, Clone)]
pub struct Collective {
    pub agents: Vec<WmmParams>,
    pub payload: PayloadInertia,
    /// rho_i, payload frame, m.
    pub grasps: Vec<Vec2>,
    pub baumgarte: Baumgarte,
}

/// Per-agent scratch of the forward dynamics, kept between its two passes.
#[derive(Debug, Clone, Copy, Default)]
struct AgentScratch {
    /// The factorization `M~ = L D L^T`.
    chol: Chol4,
    /// `L^-1 (tau - h~)` and `L^-1 J^T`: forward halves of the solves, finished in the second pass.
    y_free: Nu,
    y_jt: Mat4x2,
    lambda: Mat2,
    b: Vec2,
    r: Vec2,
}

/// Workspace of the forward dynamics, sized once for N agents.
#[derive(Debug, Clone)]
pub struct Workspace {
    scratch: Vec<AgentScratch>,
    /// F_i of the last evaluation, world frame (what each end-effector applies to the payload).
    pub grasp_forces: Vec<Vec2>,
    /// Payload acceleration of the last evaluation.
    pub payload_acceleration: Vec3,
    /// Per agent, at the state of the last evaluation: what recording needs, so it is not
    /// computed twice.
    pub agents: Vec<AgentEvaluation>,
}

/// Quantities of one agent at the state of the last forward-dynamics evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AgentEvaluation {
    /// End-effector position, world frame.
    pub ee: Vec2,
    /// Look-ahead point P_a, world frame.
    pub lookahead: Vec2,
    /// Loop-closure residual `ee - (x_o + R rho)`.
    pub closure: Vec2,
    /// `M~ nu`: the agent's generalized momentum (its kinetic energy is `1/2 nu . M~ nu`).
    pub momentum: Nu,
    /// `d^T Lambda d`, kg: the end-effector's operational-space inertia `Lambda = (J M~^-1 J^T)^-1`
    /// along the unit vector `d` from the payload's reference point to the grasp point (along
    /// the bar for two agents; 0 for a grasp at the reference point): the `lambda` of the force
    /// loop (`docs/control.md`).
    pub inertia_along_grasp: f64,
}

impl Workspace {
    pub fn new(n: usize) -> Self {
        Workspace {
            scratch: vec![AgentScratch::default(); n],
            grasp_forces: vec![Vec2::zeros(); n],
            payload_acceleration: Vec3::zeros(),
            agents: vec![AgentEvaluation::default(); n],
        }
    }
}

/// The layout of a collective state (the views below do not depend on N).
const LAYOUT: StateLayout = StateLayout::collective(0);

/// Views of a flat collective state.
#[inline]
pub fn payload_pose(x: &[f64]) -> Vec3 {
    LAYOUT.payload_pose(x)
}
#[inline]
pub fn payload_twist(x: &[f64]) -> Vec3 {
    LAYOUT.payload_twist(x)
}
#[inline]
pub fn agent_q(x: &[f64], i: usize) -> Q {
    LAYOUT.q(x, i)
}
#[inline]
pub fn agent_nu(x: &[f64], i: usize) -> Nu {
    LAYOUT.nu(x, i)
}

/// Loop-closure residual of agent i: `ee_i - (x_o + R(psi) rho_i)` and its rate.
pub struct Closure {
    pub residual: Vec2,
    pub rate: Vec2,
}

impl Collective {
    /// Number of agents N.
    pub fn len(&self) -> usize {
        self.agents.len()
    }

    /// No agents?
    pub fn is_empty(&self) -> bool {
        self.agents.is_empty()
    }

    /// State length `6 + 11 N`.
    pub fn state_len(&self) -> usize {
        StateLayout::collective(self.len()).len()
    }

    /// Checks agents, payload and grasps are physical and N >= 2.
    pub fn validate(&self) -> Result<()> {
        if self.agents.len() < 2 {
            return Err(Error::TooFewAgents {
                got: self.agents.len(),
            });
        }
        if self.grasps.len() != self.agents.len() {
            return Err(Error::SizeMismatch {
                quantity: "grasps".into(),
                expected: format!("{} grasp points (one per agent)", self.agents.len()),
                got: format!("{}", self.grasps.len()),
            });
        }
        for p in &self.agents {
            p.validate()?;
        }
        self.payload.validate("payload")?;
        for (n, v) in [
            ("closure.alpha", self.baumgarte.alpha),
            ("closure.beta", self.baumgarte.beta),
        ] {
            if !(v.is_finite() && (0.0..=crate::model::params::MAX_PARAM_MAGNITUDE).contains(&v)) {
                return Err(Error::InvalidParameter {
                    name: n.into(),
                    value: v,
                    requirement: "finite, non-negative and at most 1e12 (1/s)",
                });
            }
        }
        Ok(())
    }

    /// The closure residual of agent i at state `x`.
    pub fn closure(&self, x: &[f64], i: usize) -> Closure {
        let (pose, twist) = (payload_pose(x), payload_twist(x));
        let (q, nu) = (agent_q(x, i), agent_nu(x, i));
        let ee = crate::model::end_effector(&self.agents[i], &q, &nu);
        let r = rotate(pose.z, self.grasps[i]);
        Closure {
            residual: ee.position - (Vec2::new(pose.x, pose.y) + r),
            rate: ee.jacobian * nu - (Vec2::new(twist.x, twist.y) + perp(r) * twist.z),
        }
    }

    /// Kinetic energy of the whole collective, J.
    pub fn kinetic_energy(&self, x: &[f64]) -> f64 {
        let tw = payload_twist(x);
        let mut e = 0.5 * self.payload.mass * (tw.x * tw.x + tw.y * tw.y)
            + 0.5 * self.payload.inertia * tw.z * tw.z;
        for (i, p) in self.agents.iter().enumerate() {
            e += crate::model::kinetic_energy(p, &agent_q(x, i), &agent_nu(x, i));
        }
        e
    }

    /// Forward dynamics: `xdot` for motor torques `tau` (one per agent). Fills `ws.grasp_forces`
    /// and `ws.payload_acceleration`. O(N), allocation-free.
    pub fn forward_dynamics(
        &self,
        x: &[f64],
        tau: &[Nu],
        ws: &mut Workspace,
        xdot: &mut [f64],
    ) -> Result<()> {
        let (pose, twist) = (payload_pose(x), payload_twist(x));
        let p_o = Vec2::new(pose.x, pose.y);
        let v_o = Vec2::new(twist.x, twist.y);
        let psid = twist.z;
        let (alpha, beta) = (self.baumgarte.alpha, self.baumgarte.beta);
        let rot = Rot2::new(pose.z);
        let mut k = self.payload.mass_matrix();
        let mut rhs = Vec3::zeros();
        for (i, p) in self.agents.iter().enumerate() {
            let (q, nu) = (agent_q(x, i), agent_nu(x, i));
            let t = reduced_terms(p, &q, &nu);
            let chol = Chol4::new(&t.mass).ok_or_else(|| Error::NonFinite {
                quantity: format!("state of agent {i}"),
            })?;
            let j = &t.ee.jacobian;
            // M~^-1 = L^-T D^-1 L^-1: J M~^-1 J^T and J M~^-1 (tau - h~) need only the forward halves
            let y_free = chol.forward(&(tau[i] - t.bias));
            let (y0, y1) = (
                chol.forward(&j.row(0).transpose()),
                chol.forward(&j.row(1).transpose()),
            );
            let c01 = chol.inner(&y0, &y1);
            let compliance = Mat2::new(chol.inner(&y0, &y0), c01, c01, chol.inner(&y1, &y1));
            let lambda = inverse2(&compliance).ok_or_else(|| Error::Singular {
                what: format!("J M~^-1 J^T of agent {i}"),
            })?;
            let j_nudot_free = Vec2::new(chol.inner(&y0, &y_free), chol.inner(&y1, &y_free));
            let r = rot.apply(self.grasps[i]);
            let phi = t.ee.position - (p_o + r);
            let phid = j * nu - (v_o + perp(r) * psid);
            let b = j_nudot_free
                + t.ee.bias
                + r * (psid * psid)
                + phid * (2.0 * alpha)
                + phi * (beta * beta);
            let w = grasp_map(r);
            let wl = w * lambda;
            k += wl * w.transpose();
            rhs += wl * b;
            ws.agents[i] = AgentEvaluation {
                ee: t.ee.position,
                lookahead: t.lookahead.position,
                closure: phi,
                momentum: t.mass * nu,
                // a grasp at the reference point itself has no direction: 0 then
                inertia_along_grasp: match r.try_normalize(0.0) {
                    Some(d) => d.dot(&(lambda * d)),
                    None => 0.0,
                },
            };
            ws.scratch[i] = AgentScratch {
                chol,
                y_free,
                y_jt: Mat4x2::from_columns(&[y0, y1]),
                lambda,
                b,
                r,
            };
            let o = LAYOUT.agent(i);
            xdot[o..o + 7].copy_from_slice(t.qdot.as_slice());
        }
        let acc = solve3(&k, &rhs).ok_or_else(|| Error::Singular {
            what: "payload system M_o + sum W Lambda W^T".into(),
        })?;
        ws.payload_acceleration = acc;
        xdot[0..3].copy_from_slice(twist.as_slice());
        xdot[3..6].copy_from_slice(acc.as_slice());
        for (i, s) in ws.scratch.iter().enumerate() {
            let f = s.lambda * (s.b - grasp_map(s.r).transpose() * acc);
            ws.grasp_forces[i] = f;
            let nudot = s.chol.back(&(s.y_free - s.y_jt * f));
            let o = LAYOUT.agent(i) + 7;
            xdot[o..o + 4].copy_from_slice(nudot.as_slice());
        }
        Ok(())
    }

    /// What agent i's sensors read at state `x`, with its wrist force reading `wrist_force`.
    pub fn sensors(&self, x: &[f64], i: usize, wrist_force: Vec2) -> AgentSensors {
        let (q, nu) = (agent_q(x, i), agent_nu(x, i));
        let pose = payload_pose(x);
        let twist = payload_twist(x);
        // passive grasp joint: payload heading relative to link 2
        let link2_angle = link2_heading(&q);
        let link2_rate = link2_yaw_rate(&self.agents[i], &nu);
        AgentSensors {
            own: Sensors { q, nu, wrist_force },
            grasp_angle: wrap_angle(pose.z - link2_angle),
            grasp_rate: twist.z - link2_rate,
        }
    }
}

/// Solves a symmetric positive definite 3 x 3 system by Cholesky.
#[inline]
fn solve3(a: &Mat3, b: &Vec3) -> Option<Vec3> {
    Ldl::<3>::new(a).map(|c| c.solve(b))
}
