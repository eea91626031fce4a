//! The controller side of the loop: one controller per agent, each reading only its own sensors.
//! [`Cooperative`] is the collective's (each agent runs the payload law of eq. (8) on its own
//! estimate, keeps its share of eq. (6) and passes it to its low-level law, eqs. (14)-(19));
//! [`FixedReferences`] is the single agent's (fixed end-effector and base paths, no force).

use crate::control::side_by_side::{control_group, GROUP};
use crate::control::{
    AgentCommand, AgentController, AvoidanceReport, ControlOutput, CooperativeAgent,
    CooperativeOutput, PoseReference, SharedPlan,
};
use crate::error::{Error, Result};
use crate::lanes::isa::{Avx2, Baseline, Isa};
use crate::lanes::Kernel;
use crate::parallel::{for_each_chunk_mut, Workers};
use crate::plant::AgentSensors;
use crate::reference::LineSine;
use crate::signals::Proximity;
use std::sync::{Arc, Mutex};

/// What one agent's controller gave in one period, as the record reads it.
pub trait AgentOutput: Copy {
    /// The low-level law's output (torques, filtered wrist force, conditions).
    fn control(&self) -> &ControlOutput;
    /// The command it tracked (desired end-effector path and force, desired base path).
    fn command(&self) -> &AgentCommand;
    /// The cooperative part (payload estimate, what was sensed), if the agent carries a payload.
    fn cooperative(&self) -> Option<&CooperativeOutput>;
    /// What the avoidance term did, if the agent has one.
    fn avoidance(&self) -> Option<&AvoidanceReport> {
        None
    }
}

impl AgentOutput for CooperativeOutput {
    fn control(&self) -> &ControlOutput {
        &self.control
    }
    fn command(&self) -> &AgentCommand {
        &self.command
    }
    fn cooperative(&self) -> Option<&CooperativeOutput> {
        Some(self)
    }
    fn avoidance(&self) -> Option<&AvoidanceReport> {
        Some(&self.avoidance)
    }
}

/// The single agent's output: its law's output and the command of that period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleOutput {
    pub control: ControlOutput,
    pub command: AgentCommand,
}

impl AgentOutput for SingleOutput {
    fn control(&self) -> &ControlOutput {
        &self.control
    }
    fn command(&self) -> &AgentCommand {
        &self.command
    }
    fn cooperative(&self) -> Option<&CooperativeOutput> {
        None
    }
}

/// Every agent's output one after another into `out` (emptied first): the first error with its
/// agent's index. The one sequential pass of [`Controllers::control_all`].
fn control_each<O>(
    out: &mut Vec<O>,
    sensors: &[AgentSensors],
    mut control: impl FnMut(usize, &AgentSensors) -> Result<O>,
) -> std::result::Result<(), (usize, Error)> {
    out.clear();
    for (i, s) in sensors.iter().enumerate() {
        out.push(control(i, s).map_err(|e| (i, e))?);
    }
    Ok(())
}

/// The controllers of all agents of a run.
pub trait Controllers {
    type Output: AgentOutput;

    /// Number of agents N.
    fn len(&self) -> usize;

    /// No agents?
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Agent i's output at time `t` from its own sensor reading (and its own filter state).
    fn control(&mut self, i: usize, t: f64, sensors: &AgentSensors) -> Result<Self::Output>;

    /// Every agent's [`control`](Self::control) at time `t`, agent i from `sensors[i]`, into
    /// `out` (emptied first, then N outputs in agent order); on failure the first failing
    /// agent's index and error. Agents are independent, so this default, one after another, is
    /// what a parallel implementation must equal bitwise when every agent succeeds; after an
    /// error, which other agents have run (and so advanced their filters and estimators) and
    /// what `out` holds are unspecified (the run stops there).
    fn control_all(
        &mut self,
        t: f64,
        sensors: &[AgentSensors],
        out: &mut Vec<Self::Output>,
    ) -> std::result::Result<(), (usize, Error)> {
        control_each(out, sensors, |i, s| self.control(i, t, s))
    }

    /// Agent i's proximity reading for its next [`control`](Self::control) (obstacles and other
    /// bases within its sensing range, `sim/surroundings.rs`); controllers without avoidance
    /// ignore it.
    fn sense(&mut self, _i: usize, _reading: &Proximity) {}

    /// The plan the agents share when they carry a payload (its reference and internal-force set
    /// points are recorded next to the truth); `None` otherwise.
    fn plan(&self) -> Option<&SharedPlan>;

    /// The plan's reference at `t` (recorded as `payload_pose_desired`): by default evaluated
    /// here; controllers that evaluated it in this period's [`control_all`](Self::control_all)
    /// give that value (the same function of the same `t`: bitwise the same).
    fn plan_reference(&self, t: f64) -> Option<PoseReference> {
        self.plan().map(|p| p.reference.at(t))
    }
}

/// The decentralized controllers of the collective.
#[derive(Debug, Clone)]
pub struct Cooperative {
    pub agents: Vec<CooperativeAgent>,
    pub plan: Arc<SharedPlan>,
    /// Threads the agents' controllers are split over within each period (`None`: the
    /// calling thread). Each agent computes from its own reading and state alone, so the
    /// outputs do not depend on it.
    pub workers: Option<Arc<Workers>>,
    /// The kernel build of the agents' model terms and prioritized torques: agent by agent
    /// (`Kernel::Scalar`), or four agents side by side in SIMD lanes
    /// (`control/side_by_side.rs`). An agent's output does not depend on which agents share
    /// its group.
    pub kernel: Kernel,
    /// The plan's reference at the time of the last [`control_all`](Controllers::control_all)
    /// that evaluated it once for all agents (every agent on the collective's plan).
    set_point: Option<(f64, PoseReference)>,
}

impl Cooperative {
    /// The controllers of `agents` sharing `plan`, on the calling thread and the scalar path
    /// (set [`workers`](Self::workers) and [`kernel`](Self::kernel) for others).
    pub fn new(agents: Vec<CooperativeAgent>, plan: Arc<SharedPlan>) -> Self {
        Cooperative {
            agents,
            plan,
            workers: None,
            kernel: Kernel::Scalar,
            set_point: None,
        }
    }
}

impl Controllers for Cooperative {
    type Output = CooperativeOutput;

    fn len(&self) -> usize {
        self.agents.len()
    }

    /// Agent i alone, on the run's kernel build (on the SIMD builds in a group of one: bitwise
    /// what [`control_all`](Controllers::control_all) gives it, its lanes being independent).
    fn control(&mut self, i: usize, t: f64, sensors: &AgentSensors) -> Result<CooperativeOutput> {
        let mut output = None;
        let agents = &mut self.agents[i..i + 1];
        control_range(
            self.kernel,
            agents,
            i,
            t,
            None,
            std::slice::from_ref(sensors),
            |_, o| output = Some(o),
        )
        .map_err(|(_, e)| e)?;
        Ok(output.expect("one agent, one output"))
    }

    fn control_all(
        &mut self,
        t: f64,
        sensors: &[AgentSensors],
        out: &mut Vec<CooperativeOutput>,
    ) -> std::result::Result<(), (usize, Error)> {
        let n = self.agents.len();
        let kernel = self.kernel;
        // the plan's reference is a function of time alone: evaluated once for all its agents
        let plan = &self.plan;
        let shared = self
            .agents
            .iter()
            .all(|a| Arc::ptr_eq(&a.plan, plan))
            .then(|| plan.reference.at(t));
        self.set_point = shared.map(|r| (t, r));
        let shared = shared.as_ref();
        let w = match self.workers.as_deref() {
            // the first period fills `out`; the parallel pass writes into its slots
            Some(w) if w.threads() > 1 && out.len() == n && sensors.len() == n => w,
            _ => {
                out.clear();
                let sensors = &sensors[..n.min(sensors.len())];
                let agents = &mut self.agents[..sensors.len()];
                return control_range(kernel, agents, 0, t, shared, sensors, |_, o| out.push(o));
            }
        };
        let first_error: Mutex<Option<(usize, Error)>> = Mutex::new(None);
        // blocks of whole groups on the SIMD builds (an agent's output does not depend on its
        // group, so this is for speed only: one partial group, the last)
        let chunk = match kernel {
            Kernel::Scalar => n.div_ceil(w.threads()),
            _ => n.div_ceil(w.threads()).next_multiple_of(GROUP),
        };
        for_each_chunk_mut(
            w,
            (&mut self.agents[..], &mut out[..]),
            chunk,
            |c, (agents, outs)| {
                let first = c * chunk;
                let readings = &sensors[first..first + agents.len()];
                let done = control_range(kernel, agents, first, t, shared, readings, |i, o| {
                    outs[i - first] = o
                });
                if let Err((i, e)) = done {
                    let mut slot = first_error.lock().unwrap_or_else(|p| p.into_inner());
                    if slot.as_ref().is_none_or(|(j, _)| i < *j) {
                        *slot = Some((i, e));
                    }
                }
            },
        );
        match first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn sense(&mut self, i: usize, reading: &Proximity) {
        self.agents[i].sense(reading);
    }

    fn plan(&self) -> Option<&SharedPlan> {
        Some(&self.plan)
    }

    fn plan_reference(&self, t: f64) -> Option<PoseReference> {
        match self.set_point {
            Some((at, r)) if at == t => Some(r),
            _ => Some(self.plan.reference.at(t)),
        }
    }
}

/// One period of agents `first..first + agents.len()` (all of them, one thread's share, or
/// one), `agents[k]` reading `sensors[k]`; each output goes to `emit(first + k, output)` in
/// agent order. `shared`: the plan's reference at `t` when every agent has the collective's
/// plan (else each evaluates its own).
fn control_range(
    kernel: Kernel,
    agents: &mut [CooperativeAgent],
    first: usize,
    t: f64,
    shared: Option<&PoseReference>,
    sensors: &[AgentSensors],
    mut emit: impl FnMut(usize, CooperativeOutput),
) -> std::result::Result<(), (usize, Error)> {
    debug_assert_eq!(agents.len(), sensors.len());
    let reference =
        |a: &CooperativeAgent| shared.copied().unwrap_or_else(|| a.plan.reference.at(t));
    fn grouped<I: Isa>(
        isa: I,
        agents: &mut [CooperativeAgent],
        first: usize,
        t: f64,
        reference: impl Fn(&CooperativeAgent) -> PoseReference + Copy,
        sensors: &[AgentSensors],
        emit: &mut impl FnMut(usize, CooperativeOutput),
    ) -> std::result::Result<(), (usize, Error)> {
        for (g, (group, readings)) in agents
            .chunks_mut(GROUP)
            .zip(sensors.chunks(GROUP))
            .enumerate()
        {
            let i0 = first + g * GROUP;
            control_group(isa, group, t, reference, readings, |k, o| emit(i0 + k, o))
                .map_err(|(k, e)| (i0 + k, e))?;
        }
        Ok(())
    }
    match kernel {
        Kernel::Scalar => {
            for (k, (a, s)) in agents.iter_mut().zip(sensors).enumerate() {
                let i = first + k;
                let output = a.control_at(t, &reference(a), s).map_err(|e| (i, e))?;
                emit(i, output);
            }
            Ok(())
        }
        Kernel::Lanes => grouped(Baseline, agents, first, t, reference, sensors, &mut emit),
        Kernel::LanesAvx2 => match Avx2::detect() {
            Some(avx2) => grouped(avx2, agents, first, t, reference, sensors, &mut emit),
            None => grouped(Baseline, agents, first, t, reference, sensors, &mut emit),
        },
    }
}

/// One agent tracking fixed paths with zero force command.
#[derive(Debug, Clone)]
pub struct FixedReferences {
    pub controller: AgentController,
    /// Desired end-effector path.
    pub ee_reference: LineSine,
    /// Desired look-ahead point path.
    pub base_reference: LineSine,
}

impl Controllers for FixedReferences {
    type Output = SingleOutput;

    fn len(&self) -> usize {
        1
    }

    fn control(&mut self, _i: usize, t: f64, sensors: &AgentSensors) -> Result<SingleOutput> {
        let command = AgentCommand {
            ee: self.ee_reference.at(t),
            ee_force: crate::math::Vec2::zeros(),
            base: self.base_reference.at(t),
        };
        let control = self.controller.control(&sensors.own, &command)?;
        Ok(SingleOutput { control, command })
    }

    fn plan(&self) -> Option<&SharedPlan> {
        None
    }
}
