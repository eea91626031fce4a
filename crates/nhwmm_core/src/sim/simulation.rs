//! The one simulation loop, generic over the plant and the controllers (static dispatch). One
//! control period `[t_k, t_k + dt]`:
//!
//! ```text
//! sense        s_i = plant.sensors(i)                 each agent's own reading
//! control      out_i = controllers.control(i, t_k, s_i)   payload law + agent law -> tau_i
//! evaluate     plant.begin(t_k, dt, tau)              truth at x_k (RK4's first stage)
//! check        plant.closure_violation(closure_limit)
//! record       every record_every-th period and the last: truth + outputs -> Record
//! advance      plant.advance(t_k, dt, tau)            x_{k+1}, torques held
//! check        the state's entries against divergence_limit
//! sample       plant.sample_sensors(tau)              wrist forces at t_{k+1}
//! monitor      monitor.poll(progress)                 Ctrl-C, stop flags
//! ```
//! After setup a period allocates nothing.

use super::controllers::{AgentOutput, Controllers};
use super::monitor::{Monitor, Progress, Unmonitored};
use super::recording::Signals;
use super::settings::RunSettings;
use super::{check_state, Outcome};
use crate::error::{Error, Result};
use crate::math::{Nu, Vec2};
use crate::plant::{ClosedChain, Plant};
use crate::record::Record;

/// A running simulation: the plant, the controllers, the settings and every buffer, allocated
/// once. The collective's is the default (`Simulation::new` builds it from a
/// [`crate::scenario::Setup`]); the single agent's is `Simulation<FreeAgent, FixedReferences>`.
pub struct Simulation<P: Plant = ClosedChain, C: Controllers = super::Cooperative> {
    pub plant: P,
    pub controllers: C,
    pub settings: RunSettings,
    /// Current time, s.
    pub t: f64,
    /// Steps done.
    pub step: usize,
    tau: Vec<Nu>,
    outputs: Vec<C::Output>,
    /// Scratch of the recorded internal forces (one per virtual member).
    internal: Vec<f64>,
}

/// What to do about a record that does not fit.
pub const RECORD_REMEDY: &str =
    "raise `record_every`, shorten `duration`, or raise `record_limit` (bytes; env NHWMM_RECORD_LIMIT)";

impl<P: Plant, C: Controllers> Simulation<P, C> {
    /// A run of `plant` under `controllers` (one per agent) with `settings` (validated here).
    pub fn from_parts(plant: P, controllers: C, settings: RunSettings) -> Result<Self> {
        settings.validate()?;
        let n = plant.layout().agents;
        if controllers.len() != n {
            return Err(Error::SizeMismatch {
                quantity: "controllers".into(),
                expected: format!("{n} (one per agent of the plant)"),
                got: format!("{}", controllers.len()),
            });
        }
        let m = controllers.plan().map_or(0, |p| p.linkage.n_internal());
        Ok(Simulation {
            plant,
            controllers,
            settings,
            t: 0.0,
            step: 0,
            tau: vec![Nu::zeros(); n],
            outputs: Vec::with_capacity(n),
            internal: vec![0.0; m],
        })
    }

    /// Errors of the plant name no agent, unless it has only one.
    fn plant_agent(&self) -> Option<usize> {
        (self.plant.layout().agents == 1).then_some(0)
    }

    /// Sense and control: every agent computes its torques from its own sensors.
    fn control(&mut self) -> Result<()> {
        let (t, step) = (self.t, self.step);
        self.outputs.clear();
        for i in 0..self.tau.len() {
            let s = self.plant.sensors(i);
            let out = self
                .controllers
                .control(i, t, &s)
                .map_err(|e| diverged(t, step, e, Some(i)))?;
            self.tau[i] = out.control().tau;
            self.outputs.push(out);
        }
        Ok(())
    }

    /// One control period (see the module's table); records if `record` is given; the last
    /// period (`integrate` false) stops after recording.
    fn period(&mut self, record: Option<(&mut Record, &Signals)>, integrate: bool) -> Result<()> {
        self.control()?;
        let (dt, t, step) = (self.settings.dt, self.t, self.step);
        let agent = self.plant_agent();
        self.plant
            .begin(t, dt, &self.tau)
            .map_err(|e| diverged(t, step, e, agent))?;
        // a state whose loop no longer closes is not physical: stop before recording it
        if let Some(i) = self.plant.closure_violation(self.settings.closure_limit) {
            return Err(Error::Diverged {
                time: t,
                step,
                quantity: "closure_residual".into(),
                agent: Some(i),
            });
        }
        if let Some((rec, sig)) = record {
            sig.sample(
                rec,
                t,
                &self.plant,
                &self.outputs,
                self.controllers.plan(),
                &mut self.internal,
            );
        }
        if !integrate {
            return Ok(());
        }
        self.plant
            .advance(t, dt, &self.tau)
            .map_err(|e| diverged(t, step, e, agent))?;
        self.step += 1;
        self.t = self.step as f64 * dt;
        if let Some(idx) = check_state(self.plant.state(), self.settings.divergence_limit) {
            let (quantity, agent) = self.plant.layout().name(idx);
            return Err(Error::Diverged {
                time: self.t,
                step: self.step,
                quantity,
                agent,
            });
        }
        // the wrist sensors sample F(x_{k+1}, tau_k) at t_{k+1}, before the next torques
        let (t1, step1) = (self.t, self.step);
        self.plant
            .sample_sensors(&self.tau)
            .map_err(|e| diverged(t1, step1, e, agent))
    }

    /// One control period without recording.
    pub fn step(&mut self) -> Result<()> {
        self.period(None, true)
    }

    /// The grasp forces of the plant's last evaluation (world frame).
    pub fn grasp_forces(&self) -> &[Vec2] {
        self.plant.grasp_forces()
    }

    /// The torques of the last control period.
    pub fn torques(&self) -> &[Nu] {
        &self.tau
    }

    /// What each agent computed in the last control period.
    pub fn outputs(&self) -> &[C::Output] {
        &self.outputs
    }

    /// The record a run fills, declared but not yet reserved.
    fn declare_record(&self) -> (Record, Signals) {
        let mut rec = Record::new(self.settings.record_capacity());
        let sig = Signals::declare_for(&mut rec, &self.plant, &self.controllers);
        (rec, sig)
    }

    /// Bytes of the record a run reserves.
    pub fn record_bytes(&self) -> u64 {
        self.declare_record().0.bytes()
    }

    /// Runs all steps, recording every `record_every`-th step and the final state.
    pub fn run(self) -> Result<Outcome> {
        self.run_monitored(&mut Unmonitored)
    }

    /// [`run`](Self::run), polling `monitor` after every step; a `Break` ends the run with
    /// [`Error::Interrupted`] and the record so far. The record is reserved first, within the
    /// settings' record limit (an error, before any step, if it does not fit).
    pub fn run_monitored(mut self, monitor: &mut impl Monitor) -> Result<Outcome> {
        let steps = self.settings.steps();
        let every = self.settings.record_every;
        let (mut rec, sig) = self.declare_record();
        rec.reserve(self.settings.record_limit_or_default()?, RECORD_REMEDY)?;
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

/// A plant's or controller's error as a divergence at `time`, `step` (a divergence passes as is).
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
