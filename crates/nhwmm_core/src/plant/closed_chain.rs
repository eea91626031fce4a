//! The analytic closed chain as a [`Plant`]: the [`Collective`]'s exact O(N) forward dynamics,
//! RK4 over each control period with the torques held. The evaluation at the period's start is
//! RK4's first stage and what the record reads; one more evaluation at the new state, with the
//! torques just held, gives the grasp forces the wrist sensors sample.
//!
//! That last evaluation and the next period's first stage are at the same state: the
//! torque-free half ([`Collective::prepare`]: reduced terms, factorizations, the payload system)
//! is computed once for both, and only the torque half ([`Collective::finish`]) twice. Four
//! preparations per step instead of five; the results are bitwise those of five full
//! evaluations. Each preparation runs fused with its torque half's first part
//! ([`Collective::evaluate`]), so a stage passes over the agents twice, not three times.

use super::collective::{Collective, Workspace};
use super::interface::{agent_state, AgentTruth, PayloadTruth, Plant, PlantView};
use super::{AgentSensors, Rk4, StateLayout};
use crate::error::{Error, Result};
use crate::lanes::Kernel;
use crate::math::{Nu, Vec2};

/// The closed-chain plant: the physical collective, its state and every buffer, allocated once.
#[derive(Debug, Clone)]
pub struct ClosedChain {
    pub collective: Collective,
    x: Vec<f64>,
    ws: Workspace,
    rk: Rk4,
    /// The wrist force each agent's sensor reads next.
    sensed: Vec<Vec2>,
    /// `ws` holds the torque-free half at the current state `x`.
    prepared: bool,
}

impl ClosedChain {
    /// The plant at state `x0` on the scalar kernel; the first wrist reading is the grasp force
    /// at zero torques.
    pub fn new(collective: Collective, x0: Vec<f64>) -> Result<Self> {
        Self::with_kernel(collective, x0, Kernel::Scalar)
    }

    /// [`new`](Self::new) on the kernel build `kernel`.
    pub fn with_kernel(collective: Collective, x0: Vec<f64>, kernel: Kernel) -> Result<Self> {
        let n = collective.len();
        let len = collective.state_len();
        if x0.len() != len {
            return Err(Error::SizeMismatch {
                quantity: "initial state".into(),
                expected: format!("{len} entries (6 + 11 N)"),
                got: format!("{}", x0.len()),
            });
        }
        let mut ws = Workspace::for_kernel(&collective, kernel);
        collective.evaluate(&x0, &vec![Nu::zeros(); n], &mut ws, None)?;
        Ok(ClosedChain {
            sensed: ws.grasp_forces.clone(),
            rk: Rk4::new(len),
            ws,
            prepared: true,
            x: x0,
            collective,
        })
    }

    /// Splits the agents over `workers`' threads within each step (`None`: the calling thread
    /// only); the results do not depend on it.
    pub fn set_workers(&mut self, workers: Option<std::sync::Arc<crate::parallel::Workers>>) {
        self.ws.set_workers(workers);
    }

    /// The forward dynamics' workspace of the last evaluation.
    pub fn workspace(&self) -> &Workspace {
        &self.ws
    }

    /// What a batch ([`super::Batch`]) writes into this plant for the run it steps: the state,
    /// the last evaluation's records and grasp forces (in the workspace), and the wrist samples.
    pub(super) fn seat_mut(&mut self) -> (&mut [f64], &mut Workspace, &mut [Vec2]) {
        (&mut self.x, &mut self.ws, &mut self.sensed)
    }
}

impl PlantView for ClosedChain {
    fn kernel(&self) -> Option<Kernel> {
        Some(self.ws.kernel())
    }

    fn layout(&self) -> StateLayout {
        StateLayout::collective(self.collective.len())
    }

    fn state(&self) -> &[f64] {
        &self.x
    }

    fn sensors(&self, i: usize) -> AgentSensors {
        self.collective.sensors(&self.x, i, self.sensed[i])
    }

    fn closure_violation(&self, limit: f64) -> Option<usize> {
        self.ws
            .agents
            .iter()
            .position(|ev| !(ev.closure.norm() <= limit))
    }

    /// From the evaluation of [`begin`](Plant::begin) (the plant's own model; the controllers'
    /// may differ).
    fn truth(&self, i: usize) -> AgentTruth {
        let (q, nu) = agent_state(&self.layout(), &self.x, i);
        let ev = &self.ws.agents[i];
        AgentTruth {
            q,
            nu,
            ee: ev.ee,
            lookahead: ev.lookahead,
            closure_residual: ev.closure.norm(),
            grasp_force: self.ws.grasp_forces[i],
            inertia_along_grasp: ev.inertia_along_grasp,
        }
    }

    /// Read off the last evaluation (the arithmetic of [`crate::model::arm_joints`]).
    fn arm_joints(&self, i: usize) -> (Vec2, Vec2) {
        let ev = &self.ws.agents[i];
        (ev.shoulder, ev.elbow)
    }

    fn payload(&self) -> Option<PayloadTruth> {
        let l = self.layout();
        Some(PayloadTruth {
            pose: l.payload_pose(&self.x),
            twist: l.payload_twist(&self.x),
        })
    }

    fn grasp_forces(&self) -> &[Vec2] {
        &self.ws.grasp_forces
    }

    /// `1/2 m v^2 + 1/2 I psidot^2 + sum_i 1/2 nu_i . M~_i nu_i`, the momenta of the last evaluation.
    fn kinetic_energy(&self) -> f64 {
        let c = &self.collective;
        let l = self.layout();
        let twist = l.payload_twist(&self.x);
        let mut energy = 0.5 * c.payload.mass * (twist.x * twist.x + twist.y * twist.y)
            + 0.5 * c.payload.inertia * twist.z * twist.z;
        for (i, ev) in self.ws.agents.iter().enumerate() {
            energy += 0.5 * l.nu(&self.x, i).dot(&ev.momentum);
        }
        energy
    }
}

impl Plant for ClosedChain {
    fn begin(&mut self, t: f64, dt: f64, tau: &[Nu]) -> Result<()> {
        let (c, ws, prepared) = (&self.collective, &mut self.ws, self.prepared);
        self.rk.begin(&self.x, t, dt, |_, x, xd| {
            if prepared {
                c.finish(x, tau, ws, Some(xd))
            } else {
                c.forward_dynamics(x, tau, ws, xd)
            }
        })?;
        self.prepared = true;
        Ok(())
    }

    fn advance(&mut self, t: f64, dt: f64, tau: &[Nu]) -> Result<()> {
        // the stages overwrite the workspace, and the state moves
        self.prepared = false;
        let (c, ws) = (&self.collective, &mut self.ws);
        // the inner stages' records are overwritten by `sample_sensors` before anyone reads them
        self.rk
            .finish(&mut self.x, t, dt, |_, x, xd| c.derivative(x, tau, ws, xd))
    }

    fn sample_sensors(&mut self, tau: &[Nu]) -> Result<()> {
        // a preparation that fails part-way leaves the workspace holding no state's
        self.prepared = false;
        self.collective.evaluate(&self.x, tau, &mut self.ws, None)?;
        self.prepared = true;
        self.sensed.copy_from_slice(&self.ws.grasp_forces);
        Ok(())
    }
}
