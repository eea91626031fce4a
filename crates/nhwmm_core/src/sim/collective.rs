//! The closed-loop simulation of the collective: decentralized controllers on the exact
//! closed-chain plant, RK4 with zero-order-hold torques over each control period.
//!
//! Sensing: each agent reads its own `q`, `nu`, passive grasp angle and rate, and its wrist
//! force sampled at the period's start `t_k` before the new torques act, `F(x_k, tau_{k-1})` (the
//! plant evaluated once more at the end of each step), through the sensor's low-pass filter.
//! After setup, a step allocates nothing.

use super::monitor::{Monitor, Progress, StopFlag, Unmonitored};
use super::{check_state, Outcome};
use crate::control::CooperativeOutput;
use crate::error::{Error, Result};
use crate::math::{Nu, Vec2};
use crate::plant::collective::{agent_nu, agent_q, payload_pose, payload_twist};
use crate::plant::{Rk4, Workspace, AGENT_STATE, PAYLOAD_STATE};
use crate::record::{Record, SignalId};
use crate::scenario::{Scenario, Setup};
use rayon::prelude::*;
use std::sync::atomic::AtomicBool;

/// Signal ids of a collective run.
struct Signals {
    t: SignalId,
    payload_pose: SignalId,
    payload_pose_desired: SignalId,
    payload_twist: SignalId,
    payload_pose_estimate: SignalId,
    q: SignalId,
    nu: SignalId,
    tau: SignalId,
    ee: SignalId,
    ee_desired: SignalId,
    shoulder: SignalId,
    elbow: SignalId,
    base: SignalId,
    base_desired: SignalId,
    grasp_force: SignalId,
    grasp_force_desired: SignalId,
    wrist_force: SignalId,
    wrist_force_raw: SignalId,
    grasp_angle: SignalId,
    grasp_rate: SignalId,
    ee_inertia_along_grasp: SignalId,
    internal_force: SignalId,
    internal_force_desired: SignalId,
    closure_residual: SignalId,
    kinetic_energy: SignalId,
    ee_condition: SignalId,
    base_condition: SignalId,
}

impl Signals {
    fn declare(rec: &mut Record, n: usize, m: usize) -> Self {
        Signals {
            t: rec.add("t", &[]),
            payload_pose: rec.add("payload_pose", &[3]),
            payload_pose_desired: rec.add("payload_pose_desired", &[3]),
            payload_twist: rec.add("payload_twist", &[3]),
            payload_pose_estimate: rec.add("payload_pose_estimate", &[n, 3]),
            q: rec.add("q", &[n, 7]),
            nu: rec.add("nu", &[n, 4]),
            tau: rec.add("tau", &[n, 4]),
            ee: rec.add("ee", &[n, 2]),
            ee_desired: rec.add("ee_desired", &[n, 2]),
            shoulder: rec.add("shoulder", &[n, 2]),
            elbow: rec.add("elbow", &[n, 2]),
            base: rec.add("base", &[n, 2]),
            base_desired: rec.add("base_desired", &[n, 2]),
            grasp_force: rec.add("grasp_force", &[n, 2]),
            grasp_force_desired: rec.add("grasp_force_desired", &[n, 2]),
            wrist_force: rec.add("wrist_force", &[n, 2]),
            wrist_force_raw: rec.add("wrist_force_raw", &[n, 2]),
            grasp_angle: rec.add("grasp_angle", &[n]),
            grasp_rate: rec.add("grasp_rate", &[n]),
            ee_inertia_along_grasp: rec.add("ee_inertia_along_grasp", &[n]),
            internal_force: rec.add("internal_force", &[m]),
            internal_force_desired: rec.add("internal_force_desired", &[m]),
            closure_residual: rec.add("closure_residual", &[n]),
            kinetic_energy: rec.add("kinetic_energy", &[]),
            ee_condition: rec.add("ee_condition", &[n]),
            base_condition: rec.add("base_condition", &[n]),
        }
    }
}

/// A running simulation: the setup, its state and every buffer, allocated once.
pub struct Simulation {
    pub setup: Setup,
    /// The state (layout: [`crate::plant::collective`]).
    pub x: Vec<f64>,
    /// Current time, s.
    pub t: f64,
    /// Steps done.
    pub step: usize,
    rk: Rk4,
    ws: Workspace,
    tau: Vec<Nu>,
    /// The wrist force each agent's sensor will read next.
    sensed: Vec<Vec2>,
    /// Scratch derivative of the sensor's evaluation at the end of each step.
    xdot: Vec<f64>,
    outputs: Vec<CooperativeOutput>,
    internal: Vec<f64>,
}

impl Simulation {
    /// Prepares a run of `setup`; the first wrist force reading is the grasp force at rest torques.
    pub fn new(setup: Setup) -> Result<Self> {
        let n = setup.collective.len();
        let len = setup.collective.state_len();
        let x = setup.x0.clone();
        let mut ws = Workspace::new(n);
        let tau = vec![Nu::zeros(); n];
        let mut xdot = vec![0.0; len];
        setup
            .collective
            .forward_dynamics(&x, &tau, &mut ws, &mut xdot)?;
        let sensed = ws.grasp_forces.clone();
        let m = setup.plan.linkage.n_internal();
        Ok(Simulation {
            rk: Rk4::new(len),
            ws,
            tau,
            sensed,
            xdot,
            outputs: Vec::with_capacity(n),
            internal: vec![0.0; m],
            x,
            t: 0.0,
            step: 0,
            setup,
        })
    }

    /// Sense and control: every agent computes its torques from its own sensors.
    fn control(&mut self) -> Result<()> {
        let (c, t, x) = (&self.setup.collective, self.t, &self.x);
        self.outputs.clear();
        for (i, agent) in self.setup.agents.iter_mut().enumerate() {
            let s = c.sensors(x, i, self.sensed[i]);
            let out = agent
                .control(t, &s)
                .map_err(|e| diverged(t, self.step, e, Some(i)))?;
            self.tau[i] = out.control.tau;
            self.outputs.push(out);
        }
        Ok(())
    }

    /// One control period: sense and control, evaluate the plant at the period's start, record
    /// if asked, and, if `integrate`, advance RK4 over `dt` with the torques held and evaluate the
    /// plant at the new state with the same torques: the grasp forces the sensors read next.
    fn period(&mut self, record: Option<(&mut Record, &Signals)>, integrate: bool) -> Result<()> {
        self.control()?;
        let (dt, t, step) = (self.setup.dt, self.t, self.step);
        {
            let c = &self.setup.collective;
            let (tau, ws) = (&self.tau, &mut self.ws);
            self.rk
                .begin(&self.x, t, dt, |_, x, xd| {
                    c.forward_dynamics(x, tau, ws, xd)
                })
                .map_err(|e| diverged(t, step, e, None))?;
        }
        // a state whose loop no longer closes is not physical: stop before recording it
        let limit = self.setup.closure_limit;
        if let Some(i) = self
            .ws
            .agents
            .iter()
            .position(|ev| !(ev.closure.norm() <= limit))
        {
            return Err(Error::Diverged {
                time: t,
                step,
                quantity: "closure_residual".into(),
                agent: Some(i),
            });
        }
        if let Some((rec, sig)) = record {
            self.record_sample(rec, sig);
        }
        if !integrate {
            return Ok(());
        }
        {
            let c = &self.setup.collective;
            let (tau, ws) = (&self.tau, &mut self.ws);
            self.rk
                .finish(&mut self.x, t, dt, |_, x, xd| {
                    c.forward_dynamics(x, tau, ws, xd)
                })
                .map_err(|e| diverged(t, step, e, None))?;
        }
        self.step += 1;
        self.t = self.step as f64 * dt;
        if let Some(idx) = check_state(&self.x, self.setup.divergence_limit) {
            return Err(state_diverged(self.t, self.step, idx));
        }
        // the wrist sensors sample F(x_k, tau_{k-1}) at t_k, before the next torques
        let (t1, step1) = (self.t, self.step);
        self.setup
            .collective
            .forward_dynamics(&self.x, &self.tau, &mut self.ws, &mut self.xdot)
            .map_err(|e| diverged(t1, step1, e, None))?;
        self.sensed.copy_from_slice(&self.ws.grasp_forces);
        Ok(())
    }

    /// One control period without recording.
    pub fn step(&mut self) -> Result<()> {
        self.period(None, true)
    }

    /// The grasp forces of the last plant evaluation (world frame).
    pub fn grasp_forces(&self) -> &[Vec2] {
        &self.ws.grasp_forces
    }

    /// The torques of the last control period.
    pub fn torques(&self) -> &[Nu] {
        &self.tau
    }

    /// What each agent computed in the last control period.
    pub fn outputs(&self) -> &[CooperativeOutput] {
        &self.outputs
    }

    fn record_sample(&mut self, rec: &mut Record, sig: &Signals) {
        let c = &self.setup.collective;
        let x = &self.x;
        let n = c.len();
        rec.push1(sig.t, self.t);
        let pose = payload_pose(x);
        rec.push(sig.payload_pose, pose.as_slice());
        rec.push(sig.payload_twist, payload_twist(x).as_slice());
        rec.push(
            sig.payload_pose_desired,
            self.setup.plan.reference.at(self.t).pose.as_slice(),
        );
        let twist = payload_twist(x);
        let mut energy = 0.5 * c.payload.mass * (twist.x * twist.x + twist.y * twist.y)
            + 0.5 * c.payload.inertia * twist.z * twist.z;
        for i in 0..n {
            let o = &self.outputs[i];
            let (q, nu) = (agent_q(x, i), agent_nu(x, i));
            let p = &c.agents[i];
            // the plant's own evaluation at this state (the controller's model may differ)
            let ev = &self.ws.agents[i];
            energy += 0.5 * nu.dot(&ev.momentum);
            rec.push(sig.payload_pose_estimate, o.payload_pose.as_slice());
            rec.push(sig.q, q.as_slice());
            rec.push(sig.nu, nu.as_slice());
            rec.push(sig.tau, o.control.tau.as_slice());
            rec.push(sig.ee, ev.ee.as_slice());
            rec.push(sig.ee_desired, o.command.ee.position.as_slice());
            let (shoulder, elbow) = crate::model::arm_joints(p, &q);
            rec.push(sig.shoulder, shoulder.as_slice());
            rec.push(sig.elbow, elbow.as_slice());
            rec.push(sig.base, ev.lookahead.as_slice());
            rec.push(sig.base_desired, o.command.base.position.as_slice());
            rec.push(sig.grasp_force, self.ws.grasp_forces[i].as_slice());
            rec.push(sig.grasp_force_desired, o.command.ee_force.as_slice());
            rec.push(sig.wrist_force, o.control.wrist_force_filtered.as_slice());
            rec.push(sig.wrist_force_raw, o.sensors.own.wrist_force.as_slice());
            rec.push1(sig.grasp_angle, o.sensors.grasp_angle);
            rec.push1(sig.grasp_rate, o.sensors.grasp_rate);
            rec.push1(sig.ee_inertia_along_grasp, ev.inertia_along_grasp);
            rec.push1(sig.closure_residual, ev.closure.norm());
            rec.push1(sig.ee_condition, o.control.ee_condition);
            rec.push1(sig.base_condition, o.control.base_condition);
        }
        let linkage = &self.setup.plan.linkage;
        linkage.internal_forces(pose.z, &self.ws.grasp_forces, &mut self.internal);
        rec.push(sig.internal_force, &self.internal);
        rec.push(
            sig.internal_force_desired,
            &self.setup.plan.internal_desired,
        );
        rec.push1(sig.kinetic_energy, energy);
    }

    /// The record a run of this setup fills, declared but not yet reserved.
    fn declare_record(&self) -> (Record, Signals) {
        let samples = self.setup.steps / self.setup.record_every + 2;
        let mut rec = Record::new(samples);
        let sig = Signals::declare(
            &mut rec,
            self.setup.collective.len(),
            self.setup.plan.linkage.n_internal(),
        );
        (rec, sig)
    }

    /// Bytes of the record a run of this setup reserves.
    pub fn record_bytes(&self) -> u64 {
        self.declare_record().0.bytes()
    }

    /// Runs all steps of the setup, recording every `record_every`-th step and the final state.
    pub fn run(self) -> Result<Outcome> {
        self.run_monitored(&mut Unmonitored)
    }

    /// [`run`](Self::run), polling `monitor` after every step; a `Break` ends the run with
    /// [`Error::Interrupted`] and the record so far. The record is reserved first, within the
    /// setup's record limit (an error, before any step, if it does not fit).
    pub fn run_monitored(mut self, monitor: &mut impl Monitor) -> Result<Outcome> {
        let steps = self.setup.steps;
        let every = self.setup.record_every;
        let (mut rec, sig) = self.declare_record();
        let limit = match self.setup.record_limit {
            Some(l) => l,
            None => crate::memory::default_record_limit()?,
        };
        rec.reserve(limit, RECORD_REMEDY)?;
        let mut error = None;
        while self.step <= steps {
            let last = self.step == steps;
            let record = last || self.step.is_multiple_of(every);
            if let Err(e) = self.period(record.then_some((&mut rec, &sig)), !last) {
                error = Some(e);
                break;
            }
            if last {
                break;
            }
            let progress = Progress {
                step: self.step,
                steps,
                time: self.t,
            };
            if self.step < steps && monitor.poll(progress).is_break() {
                error = Some(Error::Interrupted {
                    time: self.t,
                    step: self.step,
                });
                break;
            }
        }
        Ok(Outcome {
            record: rec,
            error,
            steps: self.step,
        })
    }
}

/// What to do about a record that does not fit.
pub const RECORD_REMEDY: &str =
    "raise `record_every`, shorten `duration`, or raise `record_limit` (bytes; env NHWMM_RECORD_LIMIT)";

fn diverged(time: f64, step: usize, e: Error, agent: Option<usize>) -> Error {
    match e {
        Error::Diverged { .. } => e,
        other => Error::Diverged {
            time,
            step,
            quantity: other.to_string(),
            agent,
        },
    }
}

fn state_diverged(time: f64, step: usize, idx: usize) -> Error {
    let (quantity, agent) = if idx < 3 {
        (format!("payload pose[{idx}]"), None)
    } else if idx < PAYLOAD_STATE {
        (format!("payload twist[{}]", idx - 3), None)
    } else {
        let i = (idx - PAYLOAD_STATE) / AGENT_STATE;
        let j = (idx - PAYLOAD_STATE) % AGENT_STATE;
        if j < 7 {
            (format!("q[{j}]"), Some(i))
        } else {
            (format!("nu[{}]", j - 7), Some(i))
        }
    };
    Error::Diverged {
        time,
        step,
        quantity,
        agent,
    }
}

/// Runs a scenario to its end (or to its divergence).
pub fn simulate(s: &Scenario) -> Result<Outcome> {
    simulate_monitored(s, &mut Unmonitored)
}

/// [`simulate`], polling `monitor` after every step (see [`Simulation::run_monitored`]).
pub fn simulate_monitored(s: &Scenario, monitor: &mut impl Monitor) -> Result<Outcome> {
    Simulation::new(s.build()?)?.run_monitored(monitor)
}

/// Runs scenarios in parallel (rayon); each result is bitwise what [`simulate`] gives alone.
pub fn simulate_many(scenarios: &[Scenario]) -> Result<Vec<Result<Outcome>>> {
    simulate_many_until(scenarios, &AtomicBool::new(false))
}

/// [`simulate_many`], stopping every run (each with [`Error::Interrupted`] and its record so far)
/// once `stop` is set. The records of all runs together must fit in the record limit (the
/// smallest of the scenarios' `record_limit`s, or the default): checked before any run starts.
pub fn simulate_many_until(
    scenarios: &[Scenario],
    stop: &AtomicBool,
) -> Result<Vec<Result<Outcome>>> {
    let mut total: u64 = 0;
    let mut limit: Option<u64> = None;
    for s in scenarios {
        total = total.saturating_add(record_bytes(s));
        if let Some(l) = s.record_limit {
            limit = Some(limit.map_or(l, |m: u64| m.min(l)));
        }
    }
    let limit = match limit {
        Some(l) => l,
        None => crate::memory::default_record_limit()?,
    };
    crate::memory::check(
        &format!("the records of {} runs together", scenarios.len()),
        total,
        limit,
        RECORD_REMEDY,
    )?;
    Ok(scenarios
        .par_iter()
        .map(|s| {
            let mut m = StopFlag(stop);
            simulate_monitored(s, &mut m)
        })
        .collect())
}

/// Bytes of the record a run of `s` reserves (without building the plant: the signal layout
/// depends only on N).
pub fn record_bytes(s: &Scenario) -> u64 {
    let n = s.agents.len();
    let mut rec = Record::new(s.steps() / s.record_every.max(1) + 2);
    Signals::declare(&mut rec, n, (2 * n).saturating_sub(3));
    rec.bytes()
}
