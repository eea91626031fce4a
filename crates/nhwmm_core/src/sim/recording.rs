//! The one recording path of every run: what the plant's truth and the controllers' outputs give
//! at each recorded period start, into a columnar [`Record`].
//!
//! Every run records `t`, `q` (7), `nu` (4), `tau` (4), `ee`, `ee_desired`, `base`,
//! `base_desired` (2 each), `kinetic_energy`, `ee_condition`, `base_condition`. A run whose
//! agents carry a payload gives the per-agent signals an agent axis (`q`: (N, 7)) and records
//! the payload and force signals too (`payload_pose`, `grasp_force`, `internal_force`, ...:
//! `docs/scenarios.md`); a single agent's signals have no agent axis.
//!
//! A recorded period writes one compact sample ([`RunSample`], one [`AgentSample`] per agent,
//! the internal forces) into a preallocated [`Block`]: plain stores into fixed fields. Full
//! blocks move into the record's columns ([`Block::flush`], each signal's values by the
//! [`Field`] table): inline, or, for a record of [`RECORDER_MIN_BYTES`] or more on a machine with
//! a second core, on a recorder thread fed through a ring of [`RECORDER_BLOCKS`] blocks
//! ([`Stage`], [`Sink`]). Either way the record holds the same values in the same order.

use super::controllers::{AgentOutput, Controllers};
use super::surroundings::Surroundings;
use crate::control::SharedPlan;
use crate::math::Vec2;
use crate::payload::VirtualLinkage;
use crate::plant::Plant;
use crate::record::Record;
use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};

/// What the controllers and motors gave in a period: each agent's output, the torques applied
/// (after the motors' limits), commanded, and the saturation flags (1 where a motor clipped).
pub(crate) struct Torques<'a, O> {
    pub outputs: &'a [O],
    pub applied: &'a [crate::math::Nu],
    pub commanded: &'a [crate::math::Nu],
    pub saturated: &'a [crate::math::Nu],
}

/// The signals a run records (declared into its [`Record`], in this order):
///
/// - every run: `t`, `q` (7), `nu` (4), `tau` (4), `ee`, `ee_desired`, `base`, `base_desired`
///   (2 each), `kinetic_energy`, `ee_condition`, `base_condition`;
/// - with a payload, besides: `payload_pose`, `payload_pose_desired`, `payload_twist`,
///   `payload_pose_estimate` (3 each), `shoulder`, `elbow`, `grasp_force`,
///   `grasp_force_desired`, `wrist_force`, `wrist_force_raw` (2 each), `grasp_angle`,
///   `grasp_rate`, `ee_inertia_along_grasp`, `closure_residual`, `internal_force` and
///   `internal_force_desired` (M each), and the payload-inertia estimates each agent's payload
///   law used (control::payload_estimation) `payload_mass_estimate`,
///   `payload_inertia_estimate` (constant when the adaptation is off);
/// - when the motors have torque limits (sim::sensing): `tau_commanded` (the controller's
///   torques; `tau` is then what the motors applied) and `saturated` (1 where a motor clipped
///   its command, else 0), 4 each;
/// - for a plant that models wheel contacts ([`Plant::reports_wheel_contacts`]): `wheel_slip`
///   (2, 2), m/s, per wheel (right, left) its rolling and lateral slip velocity, and
///   `wheel_normal_force` (2), N;
/// - with obstacles or collision avoidance: `clearance_obstacle`, `clearance_agents`,
///   `avoidance_active`, `avoidance_infeasible` (`docs/results.md`).
///
/// Per-agent signals have an agent axis (N, ...) in a run with a payload, none for one agent.
pub(crate) struct Signals {
    payload: bool,
    wheels: bool,
}

/// Declares the wheel-contact signals of `n` agents.
pub(crate) fn declare_wheels(rec: &mut Record, n: usize) {
    rec.add("wheel_slip", &[n, 2, 2]);
    rec.add("wheel_normal_force", &[n, 2]);
}

impl Signals {
    /// Declares the signals of a run of `n` agents; `internal` is `Some(M)` (the number of
    /// virtual members) when they carry a payload; `motors` when the motors have torque limits.
    pub(crate) fn declare(
        rec: &mut Record,
        n: usize,
        internal: Option<usize>,
        motors: bool,
    ) -> Self {
        // the agent axis: (N, ...) for a collective, none for one agent alone
        let axis: &[usize] = if internal.is_some() { &[n] } else { &[] };
        let sh = |tail: &[usize]| [axis, tail].concat();
        rec.add("t", &[]);
        if internal.is_some() {
            rec.add("payload_pose", &[3]);
            rec.add("payload_pose_desired", &[3]);
            rec.add("payload_twist", &[3]);
            rec.add("payload_pose_estimate", &sh(&[3]));
        }
        for name in ["q", "nu", "tau"] {
            rec.add(name, &sh(&[if name == "q" { 7 } else { 4 }]));
        }
        rec.add("ee", &sh(&[2]));
        rec.add("ee_desired", &sh(&[2]));
        if internal.is_some() {
            rec.add("shoulder", &sh(&[2]));
            rec.add("elbow", &sh(&[2]));
        }
        rec.add("base", &sh(&[2]));
        rec.add("base_desired", &sh(&[2]));
        if let Some(m) = internal {
            for name in [
                "grasp_force",
                "grasp_force_desired",
                "wrist_force",
                "wrist_force_raw",
            ] {
                rec.add(name, &sh(&[2]));
            }
            rec.add("grasp_angle", axis);
            rec.add("grasp_rate", axis);
            rec.add("ee_inertia_along_grasp", axis);
            rec.add("internal_force", &[m]);
            rec.add("internal_force_desired", &[m]);
            rec.add("closure_residual", axis);
        }
        rec.add("kinetic_energy", &[]);
        rec.add("ee_condition", axis);
        rec.add("base_condition", axis);
        if internal.is_some() {
            rec.add("payload_mass_estimate", &[n]);
            rec.add("payload_inertia_estimate", &[n]);
        }
        if motors {
            rec.add("tau_commanded", &sh(&[4]));
            rec.add("saturated", &sh(&[4]));
        }
        Signals {
            payload: internal.is_some(),
            wheels: false,
        }
    }

    /// Declares the clearance and avoidance signals of a run of `n` agents with surroundings.
    pub(crate) fn declare_avoidance(&mut self, rec: &mut Record, n: usize) {
        rec.add("clearance_obstacle", &[n]);
        rec.add("clearance_agents", &[n]);
        rec.add("avoidance_active", &[n]);
        rec.add("avoidance_infeasible", &[n]);
    }

    /// Records the clearances of the footprints at `t` (after the surroundings observed the
    /// plant at `t`) and what each agent's avoidance term did (1 or 0).
    pub(crate) fn sample_avoidance<O: AgentOutput>(
        &self,
        row: &mut RowMut<'_>,
        t: f64,
        env: &Surroundings,
        outputs: &[O],
    ) {
        for ((i, o), a) in outputs.iter().enumerate().zip(row.agents.iter_mut()) {
            let c = env.clearance(i, t);
            let rep = o.avoidance().copied().unwrap_or_default();
            a[at::CLEARANCE_OBSTACLE] = c.obstacle;
            a[at::CLEARANCE_AGENTS] = c.agents;
            a[at::AVOIDANCE_ACTIVE] = f64::from(u8::from(rep.active));
            a[at::AVOIDANCE_INFEASIBLE] = f64::from(u8::from(rep.infeasible));
        }
    }

    /// Declares the signals of a run of this plant and these controllers.
    pub(crate) fn declare_for<P: Plant, C: Controllers>(
        rec: &mut Record,
        plant: &P,
        controllers: &C,
        motors: bool,
    ) -> Self {
        let internal = controllers.plan().map(|p| p.linkage.n_internal());
        let n = plant.layout().agents;
        let mut signals = Signals::declare(rec, n, internal, motors);
        if plant.reports_wheel_contacts() {
            declare_wheels(rec, n);
            signals.wheels = true;
        }
        signals
    }

    /// Records the period start `t` into `row`: the plant's truth (after its `begin`), what
    /// each agent computed, and, with a payload, the plan's set points.
    /// Not inlined: the step's code stays as the plant's kernels want it.
    #[inline(never)]
    pub(crate) fn sample<P: Plant, O: AgentOutput>(
        &self,
        row: &mut RowMut<'_>,
        t: f64,
        plant: &P,
        torques: &Torques<'_, O>,
        plan: Option<&SharedPlan>,
    ) {
        let payload = match (self.payload, plant.payload(), plan) {
            (true, Some(truth), Some(plan)) => Some((truth, plan)),
            _ => None,
        };
        let run = &mut *row.run;
        run[at::T] = t;
        if let Some((truth, plan)) = payload {
            put(run, at::PAYLOAD_POSE, truth.pose.into());
            put(run, at::PAYLOAD_TWIST, truth.twist.into());
            put(
                run,
                at::PAYLOAD_POSE_DESIRED,
                plan.reference.at(t).pose.into(),
            );
        }
        let wheels = self.wheels;
        for ((i, o), a) in torques
            .outputs
            .iter()
            .enumerate()
            .zip(row.agents.iter_mut())
        {
            let truth = plant.truth(i);
            let (control, command) = (o.control(), o.command());
            if let (Some(_), Some(c)) = (payload, o.cooperative()) {
                put(a, at::PAYLOAD_POSE_ESTIMATE, c.payload_pose.into());
                let (shoulder, elbow) = plant.arm_joints(i);
                put(a, at::SHOULDER, shoulder.into());
                put(a, at::ELBOW, elbow.into());
                put(a, at::GRASP_FORCE, truth.grasp_force.into());
                put(a, at::GRASP_FORCE_DESIRED, command.ee_force.into());
                put(a, at::WRIST_FORCE, control.wrist_force_filtered.into());
                put(a, at::WRIST_FORCE_RAW, c.sensors.own.wrist_force.into());
                a[at::GRASP_ANGLE] = c.sensors.grasp_angle;
                a[at::GRASP_RATE] = c.sensors.grasp_rate;
                a[at::EE_INERTIA_ALONG_GRASP] = truth.inertia_along_grasp;
                a[at::CLOSURE_RESIDUAL] = truth.closure_residual;
                a[at::PAYLOAD_MASS_ESTIMATE] = c.payload_estimate.mass;
                a[at::PAYLOAD_INERTIA_ESTIMATE] = c.payload_estimate.inertia;
            }
            put(a, at::Q, truth.q.into());
            put(a, at::NU, truth.nu.into());
            // the applied torque: the controller's command unless a motor saturated it
            put(a, at::TAU, torques.applied[i].into());
            put(a, at::TAU_COMMANDED, torques.commanded[i].into());
            put(a, at::SATURATED, torques.saturated[i].into());
            put(a, at::EE, truth.ee.into());
            put(a, at::EE_DESIRED, command.ee.position.into());
            put(a, at::BASE, truth.lookahead.into());
            put(a, at::BASE_DESIRED, command.base.position.into());
            a[at::EE_CONDITION] = control.ee_condition;
            a[at::BASE_CONDITION] = control.base_condition;
            if wheels {
                let c = plant.wheel_contacts(i).unwrap_or_default();
                put(
                    a,
                    at::WHEEL_SLIP,
                    [c.slip[0][0], c.slip[0][1], c.slip[1][0], c.slip[1][1]],
                );
                put(a, at::WHEEL_NORMAL_FORCE, c.normal_force);
            }
        }
        // the internal forces follow from the recorded grasp forces and payload heading: the
        // copy into the columns computes them (Block::flush)
        if let Some((_, plan)) = payload {
            row.internal_desired.copy_from_slice(&plan.internal_desired);
        }
        run[at::KINETIC_ENERGY] = plant.kinetic_energy();
    }
}

/// Where each value of a sample is: `at::X` is the first of signal `x`'s values in a
/// [`RunSample`] (run-wide signals) or an [`AgentSample`] (one agent's part of a per-agent
/// signal). Every signal a run may record has its place; those a run does not declare are not
/// written and not recorded.
mod at {
    pub const T: usize = 0;
    pub const KINETIC_ENERGY: usize = 1;
    pub const PAYLOAD_POSE: usize = 2;
    pub const PAYLOAD_POSE_DESIRED: usize = 5;
    pub const PAYLOAD_TWIST: usize = 8;
    /// Values of a [`super::RunSample`].
    pub const RUN_WIDTH: usize = 11;

    pub const Q: usize = 0;
    pub const NU: usize = 7;
    pub const TAU: usize = 11;
    pub const TAU_COMMANDED: usize = 15;
    pub const SATURATED: usize = 19;
    pub const EE: usize = 23;
    pub const EE_DESIRED: usize = 25;
    pub const BASE: usize = 27;
    pub const BASE_DESIRED: usize = 29;
    pub const EE_CONDITION: usize = 31;
    pub const BASE_CONDITION: usize = 32;
    pub const PAYLOAD_POSE_ESTIMATE: usize = 33;
    pub const SHOULDER: usize = 36;
    pub const ELBOW: usize = 38;
    pub const GRASP_FORCE: usize = 40;
    pub const GRASP_FORCE_DESIRED: usize = 42;
    pub const WRIST_FORCE: usize = 44;
    pub const WRIST_FORCE_RAW: usize = 46;
    pub const GRASP_ANGLE: usize = 48;
    pub const GRASP_RATE: usize = 49;
    pub const EE_INERTIA_ALONG_GRASP: usize = 50;
    pub const CLOSURE_RESIDUAL: usize = 51;
    pub const PAYLOAD_MASS_ESTIMATE: usize = 52;
    pub const PAYLOAD_INERTIA_ESTIMATE: usize = 53;
    pub const WHEEL_SLIP: usize = 54;
    pub const WHEEL_NORMAL_FORCE: usize = 58;
    pub const CLEARANCE_OBSTACLE: usize = 60;
    pub const CLEARANCE_AGENTS: usize = 61;
    pub const AVOIDANCE_ACTIVE: usize = 62;
    pub const AVOIDANCE_INFEASIBLE: usize = 63;
    /// Values of an [`super::AgentSample`].
    pub const AGENT_WIDTH: usize = 64;
}

/// The run-wide values of one recorded sample (places: [`at`]).
pub(crate) type RunSample = [f64; at::RUN_WIDTH];

/// One agent's values of one recorded sample (places: [`at`]).
pub(crate) type AgentSample = [f64; at::AGENT_WIDTH];

/// Writes `values` at `offset` (a constant of [`at`]: the bounds are checked at compile time).
#[inline(always)]
fn put<const W: usize>(sample: &mut [f64], offset: usize, values: [f64; W]) {
    sample[offset..offset + W].copy_from_slice(&values);
}

/// Where a recorded signal's values are in a sample: run-wide or per agent (`offset`, `width`
/// in a [`RunSample`] or [`AgentSample`], the agents' values one after the other), or the
/// internal forces (M per sample).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Field {
    Run(usize, usize),
    Agent(usize, usize),
    Internal,
    InternalDesired,
}

impl Field {
    /// The field of the signal `name` (every signal [`Signals`] declares has one).
    fn of(name: &str) -> Option<Field> {
        use Field::{Agent, Run};
        Some(match name {
            "t" => Run(at::T, 1),
            "kinetic_energy" => Run(at::KINETIC_ENERGY, 1),
            "payload_pose" => Run(at::PAYLOAD_POSE, 3),
            "payload_pose_desired" => Run(at::PAYLOAD_POSE_DESIRED, 3),
            "payload_twist" => Run(at::PAYLOAD_TWIST, 3),
            "internal_force" => Field::Internal,
            "internal_force_desired" => Field::InternalDesired,
            "q" => Agent(at::Q, 7),
            "nu" => Agent(at::NU, 4),
            "tau" => Agent(at::TAU, 4),
            "tau_commanded" => Agent(at::TAU_COMMANDED, 4),
            "saturated" => Agent(at::SATURATED, 4),
            "ee" => Agent(at::EE, 2),
            "ee_desired" => Agent(at::EE_DESIRED, 2),
            "base" => Agent(at::BASE, 2),
            "base_desired" => Agent(at::BASE_DESIRED, 2),
            "ee_condition" => Agent(at::EE_CONDITION, 1),
            "base_condition" => Agent(at::BASE_CONDITION, 1),
            "payload_pose_estimate" => Agent(at::PAYLOAD_POSE_ESTIMATE, 3),
            "shoulder" => Agent(at::SHOULDER, 2),
            "elbow" => Agent(at::ELBOW, 2),
            "grasp_force" => Agent(at::GRASP_FORCE, 2),
            "grasp_force_desired" => Agent(at::GRASP_FORCE_DESIRED, 2),
            "wrist_force" => Agent(at::WRIST_FORCE, 2),
            "wrist_force_raw" => Agent(at::WRIST_FORCE_RAW, 2),
            "grasp_angle" => Agent(at::GRASP_ANGLE, 1),
            "grasp_rate" => Agent(at::GRASP_RATE, 1),
            "ee_inertia_along_grasp" => Agent(at::EE_INERTIA_ALONG_GRASP, 1),
            "closure_residual" => Agent(at::CLOSURE_RESIDUAL, 1),
            "payload_mass_estimate" => Agent(at::PAYLOAD_MASS_ESTIMATE, 1),
            "payload_inertia_estimate" => Agent(at::PAYLOAD_INERTIA_ESTIMATE, 1),
            "wheel_slip" => Agent(at::WHEEL_SLIP, 4),
            "wheel_normal_force" => Agent(at::WHEEL_NORMAL_FORCE, 2),
            "clearance_obstacle" => Agent(at::CLEARANCE_OBSTACLE, 1),
            "clearance_agents" => Agent(at::CLEARANCE_AGENTS, 1),
            "avoidance_active" => Agent(at::AVOIDANCE_ACTIVE, 1),
            "avoidance_infeasible" => Agent(at::AVOIDANCE_INFEASIBLE, 1),
            _ => return None,
        })
    }
}

/// Appends to `column` the `width` values at `offset` of each of `samples`.
fn gather<const N: usize>(
    column: &mut Vec<f64>,
    samples: &[[f64; N]],
    offset: usize,
    width: usize,
) {
    /// The copy with the signal's width known at compile time.
    fn copy<const N: usize, const W: usize>(dst: &mut [f64], samples: &[[f64; N]], offset: usize) {
        for (d, s) in dst.chunks_exact_mut(W).zip(samples) {
            let src: &[f64; W] = s[offset..offset + W].try_into().expect("W values");
            d.copy_from_slice(src);
        }
    }
    let start = column.len();
    // within the record's reserve the resize allocates nothing; its zeros (in the cache) are
    // overwritten right away
    column.resize(start + samples.len() * width, 0.0);
    let dst = &mut column[start..];
    match width {
        1 => copy::<N, 1>(dst, samples, offset),
        2 => copy::<N, 2>(dst, samples, offset),
        3 => copy::<N, 3>(dst, samples, offset),
        4 => copy::<N, 4>(dst, samples, offset),
        7 => copy::<N, 7>(dst, samples, offset),
        _ => {
            for (d, s) in dst.chunks_exact_mut(width.max(1)).zip(samples) {
                d.copy_from_slice(&s[offset..offset + width]);
            }
        }
    }
}

/// The sample being written: the run-wide values, each agent's, and the M desired internal
/// forces.
pub(crate) struct RowMut<'a> {
    run: &'a mut RunSample,
    agents: &'a mut [AgentSample],
    internal_desired: &'a mut [f64],
}

/// Bytes of samples a [`Block`] holds (at least one sample): small enough to stay in the cache.
const BLOCK_BYTES: usize = 64 * 1024;

/// Blocks in the ring between the stepping thread and the recorder thread.
pub(crate) const RECORDER_BLOCKS: usize = 4;

/// Bytes a call records at which the recorder thread takes the copies into the columns (a
/// thread costs tens of microseconds; 1 MB of samples takes about a millisecond to copy).
pub(crate) const RECORDER_MIN_BYTES: u64 = 1 << 20;

/// Samples of a run, staged as written (allocated once, at setup).
pub(crate) struct Block {
    run: Vec<RunSample>,
    agents: Vec<AgentSample>,
    internal_desired: Vec<f64>,
    /// Agents N, internal forces M.
    n: usize,
    m: usize,
    /// Scratch of one sample's grasp forces (N).
    forces: Vec<Vec2>,
    /// Complete samples.
    filled: usize,
}

impl Block {
    fn new(rows: usize, n: usize, m: usize) -> Self {
        Block {
            run: vec![[0.0; at::RUN_WIDTH]; rows],
            agents: vec![[0.0; at::AGENT_WIDTH]; rows * n],
            internal_desired: vec![0.0; rows * m],
            n,
            m,
            forces: vec![Vec2::zeros(); n],
            filled: 0,
        }
    }

    fn rows(&self) -> usize {
        self.run.len()
    }

    fn is_full(&self) -> bool {
        self.filled == self.rows()
    }

    /// Appends the complete samples to `rec`'s columns (`fields[k]` is where signal k's values
    /// are; the internal forces by `linkage`) and empties the block. Within the record's reserve
    /// nothing is allocated.
    fn flush(&mut self, rec: &mut Record, columns: &Columns) {
        let (fields, linkage) = (&columns.fields[..], columns.linkage.as_ref());
        let rows = self.filled;
        self.filled = 0;
        if rows == 0 {
            return;
        }
        let (n, m) = (self.n, self.m);
        for (s, field) in rec.signals.iter_mut().zip(fields) {
            let col = &mut s.data;
            match *field {
                Field::Run(offset, width) => gather(col, &self.run[..rows], offset, width),
                Field::Agent(offset, width) => {
                    gather(col, &self.agents[..rows * n], offset, width);
                }
                Field::Internal => {
                    let linkage = linkage.expect("a run recording internal forces has a linkage");
                    let start = col.len();
                    col.resize(start + rows * m, 0.0);
                    let out = col[start..].chunks_exact_mut(m.max(1));
                    let samples = self.run.iter().zip(self.agents.chunks_exact(n.max(1)));
                    for (out, (run, agents)) in out.zip(samples) {
                        // the same F_i and psi the plant gave (recorded as grasp_force and
                        // payload_pose): F_int of eq. (7), bitwise as on the stepping thread
                        for (f, a) in self.forces.iter_mut().zip(agents) {
                            *f = Vec2::new(a[at::GRASP_FORCE], a[at::GRASP_FORCE + 1]);
                        }
                        linkage.internal_forces(run[at::PAYLOAD_POSE + 2], &self.forces, out);
                    }
                }
                Field::InternalDesired => {
                    col.extend_from_slice(&self.internal_desired[..rows * m]);
                }
            }
        }
    }
}

/// Where full blocks go: into the record on this thread, or to the recorder thread (which sends
/// each back emptied).
pub(crate) enum Sink<'a> {
    Inline(&'a mut Record, &'a Columns),
    Thread(&'a Ring),
}

/// A queue of blocks between two threads, its storage reserved once (no allocation after
/// setup, whatever the threads' timing).
pub(crate) struct Queue {
    /// The blocks, and whether the sending side is done.
    state: Mutex<(VecDeque<Block>, bool)>,
    ready: Condvar,
}

impl Queue {
    fn new() -> Self {
        Queue {
            state: Mutex::new((VecDeque::with_capacity(RECORDER_BLOCKS + 1), false)),
            ready: Condvar::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, (VecDeque<Block>, bool)> {
        // a panic elsewhere leaves the queue consistent (pushes and pops are single calls)
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn push(&self, b: Block) {
        self.lock().0.push_back(b);
        self.ready.notify_one();
    }

    /// The next block; `None` once the queue is empty and closed.
    fn pop(&self) -> Option<Block> {
        let mut q = self.lock();
        loop {
            if let Some(b) = q.0.pop_front() {
                return Some(b);
            }
            if q.1 {
                return None;
            }
            q = self.ready.wait(q).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// Opens (`false`) or closes (`true`) the queue for a call.
    fn set_closed(&self, closed: bool) {
        self.lock().1 = closed;
        self.ready.notify_all();
    }

    /// Takes every block left.
    fn drain_into(&self, out: &mut Vec<Block>) {
        out.extend(self.lock().0.drain(..));
    }
}

/// Closes a queue when dropped.
struct CloseOnDrop<'a>(&'a Queue);

impl Drop for CloseOnDrop<'_> {
    fn drop(&mut self) {
        self.0.set_closed(true);
    }
}

/// The ring between the stepping thread and the recorder thread: full blocks one way, emptied
/// ones back.
pub(crate) struct Ring {
    full: Queue,
    free: Queue,
}

/// The block being written and the spare blocks of the ring.
pub(crate) struct Blocks {
    block: Block,
    spare: Vec<Block>,
}

impl Blocks {
    /// The sample to write next.
    pub(crate) fn row(&mut self) -> RowMut<'_> {
        let b = &mut self.block;
        let (k, n, m) = (b.filled, b.n, b.m);
        RowMut {
            run: &mut b.run[k],
            agents: &mut b.agents[k * n..(k + 1) * n],
            internal_desired: &mut b.internal_desired[k * m..(k + 1) * m],
        }
    }

    /// The sample is complete; a full block goes to `sink`.
    pub(crate) fn end_row(&mut self, sink: &mut Sink<'_>) {
        self.block.filled += 1;
        if self.block.is_full() {
            self.hand_over(sink);
        }
    }

    /// Gives the samples written so far to `sink` (once per block: kept out of the step).
    #[inline(never)]
    fn hand_over(&mut self, sink: &mut Sink<'_>) {
        if self.block.filled == 0 {
            return;
        }
        match sink {
            Sink::Inline(rec, columns) => self.block.flush(rec, columns),
            Sink::Thread(ring) => {
                // the recorder sends back every block it gets (the free queue is never closed
                // while a call runs)
                let next = ring
                    .free
                    .pop()
                    .expect("the recorder thread returns the blocks");
                ring.full.push(std::mem::replace(&mut self.block, next));
            }
        }
    }
}

/// How samples become columns: each signal's [`Field`], and the virtual linkage whose internal
/// forces (eq. 7) the copy computes.
pub(crate) struct Columns {
    fields: Vec<Field>,
    linkage: Option<VirtualLinkage>,
}

/// The staging of a run's samples: the blocks, each signal's [`Field`], and whether a call
/// gives the copies into the columns to a recorder thread.
pub(crate) struct Stage {
    blocks: Blocks,
    columns: Columns,
    ring: Ring,
    /// Bytes per sample of the record.
    sample_bytes: u64,
}

impl Stage {
    /// The staging of `rec` (declared by [`Signals`]) for `n` agents carrying a payload with
    /// `linkage` (a clone is kept), its blocks allocated here (the ring's only on a machine
    /// with a second core, for a record of [`RECORDER_MIN_BYTES`] or more).
    pub(crate) fn new(rec: &Record, n: usize, linkage: Option<&VirtualLinkage>) -> Self {
        let m = linkage.map_or(0, |l| l.n_internal());
        let fields: Vec<Field> = rec
            .signals
            .iter()
            .map(|s| Field::of(&s.name).expect("every declared signal has a field"))
            .collect();
        for (s, f) in rec.signals.iter().zip(&fields) {
            let width = match *f {
                Field::Run(_, w) => w,
                Field::Agent(_, w) => n * w,
                Field::Internal | Field::InternalDesired => m,
            };
            assert_eq!(width, s.width(), "the sample holds signal {}", s.name);
        }
        let sample_bytes = (rec.signals.iter().map(|s| s.width()).sum::<usize>() * 8) as u64;
        let per_sample = 8 * (at::RUN_WIDTH + n * at::AGENT_WIDTH + 2 * m);
        let rows = (BLOCK_BYTES / per_sample.max(1)).clamp(1, rec.capacity().max(1));
        let second_core = std::thread::available_parallelism().is_ok_and(|c| c.get() > 1);
        let big = (rec.capacity() as u64).saturating_mul(sample_bytes) >= RECORDER_MIN_BYTES;
        let spares = if second_core && big {
            RECORDER_BLOCKS
        } else {
            0
        };
        Stage {
            blocks: Blocks {
                block: Block::new(rows, n, m),
                spare: (0..spares).map(|_| Block::new(rows, n, m)).collect(),
            },
            columns: Columns {
                fields,
                linkage: linkage.cloned(),
            },
            ring: Ring {
                full: Queue::new(),
                free: Queue::new(),
            },
            sample_bytes,
        }
    }

    /// Runs `f` (which writes samples into the blocks, handing full ones to the sink) with a
    /// sink into `rec`: the recorder thread if the call records `samples` samples of
    /// [`RECORDER_MIN_BYTES`] or more, the machine has a second core and the thread starts,
    /// else this thread. Every sample `f` wrote is in the record when this returns, whatever
    /// `f` returns.
    pub(crate) fn with_sink<R>(
        &mut self,
        rec: &mut Record,
        samples: usize,
        f: impl FnOnce(&mut Blocks, &mut Sink<'_>) -> R,
    ) -> R {
        let (blocks, columns) = (&mut self.blocks, &self.columns);
        let big = (samples as u64).saturating_mul(self.sample_bytes) >= RECORDER_MIN_BYTES;
        if !big || blocks.spare.len() < RECORDER_BLOCKS {
            let mut sink = Sink::Inline(rec, columns);
            let out = f(blocks, &mut sink);
            blocks.hand_over(&mut sink);
            return out;
        }
        let ring = &self.ring;
        ring.full.set_closed(false);
        for b in blocks.spare.drain(..) {
            ring.free.push(b);
        }
        // the record goes to the recorder thread, or stays here if the thread cannot start
        let slot = Mutex::new(Some(rec));
        let take = || slot.lock().ok().and_then(|mut s| s.take());
        std::thread::scope(|scope| {
            let recorder = std::thread::Builder::new()
                .name("nhwmm-recorder".into())
                .spawn_scoped(scope, || {
                    let Some(rec) = take() else { return };
                    while let Some(mut b) = ring.full.pop() {
                        b.flush(rec, columns);
                        ring.free.push(b);
                    }
                });
            let Ok(recorder) = recorder else {
                ring.free.drain_into(&mut blocks.spare);
                let rec = take().expect("the record stays here without a recorder");
                let mut sink = Sink::Inline(rec, columns);
                let out = f(blocks, &mut sink);
                blocks.hand_over(&mut sink);
                return out;
            };
            // the recorder copies what is left, returns the blocks and ends when the queue
            // closes: at the end of the call, or as a panic here unwinds
            let close = CloseOnDrop(&ring.full);
            let mut sink = Sink::Thread(ring);
            let out = f(blocks, &mut sink);
            blocks.hand_over(&mut sink);
            drop(close);
            if let Err(panic) = recorder.join() {
                std::panic::resume_unwind(panic);
            }
            ring.free.drain_into(&mut blocks.spare);
            out
        })
    }
}
