//! One agent on its own, no payload: the plant of the single-agent scenario. Its wrist senses no
//! force; RK4 advances `qdot = S(q) nu` and the reduced dynamics of eq. (13) over each period.

use super::interface::{agent_state, AgentTruth, PayloadTruth, Plant, PlantView};
use super::{AgentSensors, Rk4, StateLayout, AGENT_STATE};
use crate::error::{Error, Result};
use crate::math::{Nu, Vec2, Q};
use crate::model::{
    arm_joints, end_effector, forward_dynamics, kinetic_energy, lookahead_point, null_space_basis,
    WmmParams,
};
use crate::signals::Sensors;

/// A free agent: its parameters, its state `[q, nu]` and the integrator's scratch.
#[derive(Debug, Clone)]
pub struct FreeAgent {
    pub params: WmmParams,
    x: [f64; AGENT_STATE],
    rk: Rk4,
    /// No payload, no grasp force.
    no_force: [Vec2; 1],
}

impl FreeAgent {
    /// The agent at `(q, nu)`.
    pub fn new(params: WmmParams, q: Q, nu: Nu) -> Self {
        let mut x = [0.0; AGENT_STATE];
        x[..7].copy_from_slice(q.as_slice());
        x[7..].copy_from_slice(nu.as_slice());
        FreeAgent {
            params,
            x,
            rk: Rk4::new(AGENT_STATE),
            no_force: [Vec2::zeros()],
        }
    }

    fn q_nu(&self) -> (Q, Nu) {
        agent_state(&StateLayout::single(), &self.x, 0)
    }
}

impl PlantView for FreeAgent {
    fn layout(&self) -> StateLayout {
        StateLayout::single()
    }

    fn state(&self) -> &[f64] {
        &self.x
    }

    /// Its own state; zero wrist force; no grasp joint (angle and rate 0).
    fn sensors(&self, _i: usize) -> AgentSensors {
        let (q, nu) = self.q_nu();
        AgentSensors {
            own: Sensors {
                q,
                nu,
                wrist_force: Vec2::zeros(),
            },
            grasp_angle: 0.0,
            grasp_rate: 0.0,
        }
    }

    fn closure_violation(&self, _limit: f64) -> Option<usize> {
        None
    }

    fn truth(&self, _i: usize) -> AgentTruth {
        let (q, nu) = self.q_nu();
        let p = &self.params;
        AgentTruth {
            q,
            nu,
            ee: end_effector(p, &q, &nu).position,
            lookahead: lookahead_point(p, &q, &nu).position,
            closure_residual: 0.0,
            grasp_force: Vec2::zeros(),
            inertia_along_grasp: 0.0,
        }
    }

    fn arm_joints(&self, _i: usize) -> (Vec2, Vec2) {
        arm_joints(&self.params, &self.q_nu().0)
    }

    fn payload(&self) -> Option<PayloadTruth> {
        None
    }

    fn grasp_forces(&self) -> &[Vec2] {
        &self.no_force
    }

    fn kinetic_energy(&self) -> f64 {
        let (q, nu) = self.q_nu();
        kinetic_energy(&self.params, &q, &nu)
    }
}

impl Plant for FreeAgent {
    /// Nothing to evaluate: the truth is computed from the state when asked, and RK4 runs whole
    /// in [`advance`](Plant::advance).
    fn begin(&mut self, _t: f64, _dt: f64, _tau: &[Nu]) -> Result<()> {
        Ok(())
    }

    fn advance(&mut self, t: f64, dt: f64, tau: &[Nu]) -> Result<()> {
        let (p, tau) = (&self.params, tau[0]);
        self.rk.step(&mut self.x, t, dt, |_, st, xd| {
            let q = Q::from_column_slice(&st[..7]);
            let nu = Nu::from_column_slice(&st[7..]);
            let nud = forward_dynamics(p, &q, &nu, &tau, &Vec2::zeros()).ok_or_else(|| {
                Error::NonFinite {
                    quantity: "agent state".into(),
                }
            })?;
            xd[..7].copy_from_slice((null_space_basis(p, &q) * nu).as_slice());
            xd[7..].copy_from_slice(nud.as_slice());
            Ok(())
        })
    }

    /// No force to sample.
    fn sample_sensors(&mut self, _tau: &[Nu]) -> Result<()> {
        Ok(())
    }
}
