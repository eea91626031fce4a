//! The one simulation loop, generic over the plant and the controllers (static dispatch). One
//! control period `[t_k, t_k + dt]`:
//!
//! ```text
//! sense        s_i = sensing.read(plant.sensors(i))   each agent's own reading (noise, hold)
//! control      controllers.control_all(t_k, s, out)   each agent: payload law + agent law -> tau_i
//! motors       tau_i = sensing.saturate(tau_i)        torque limits
//! evaluate     plant.begin(t_k, dt, tau)              truth at x_k (RK4's first stage)
//! check        plant.closure_violation(closure_limit)
//! record       every record_every-th period and the last: truth + outputs -> Record
//! advance      plant.advance(t_k, dt, tau)            x_{k+1}, torques held
//! check        the state's entries against divergence_limit
//! sample       plant.sample_sensors(tau)              wrist forces at t_{k+1}
//! monitor      monitor.poll(progress)                 Ctrl-C, stop flags
//! ```
//! After setup a period allocates nothing.
//!
//! A run is [`Simulation::run_to`] called once to the last step ([`Simulation::run`]) or several
//! times with increasing steps (a run stepped from Python): the same periods in the same order,
//! into one [`Recording`] kept between the calls, so a run split anywhere records bitwise what
//! one call records.

use super::controllers::{AgentOutput, Controllers};
use super::monitor::{Monitor, Progress, Unmonitored};
use super::recording::{Signals, Torques};
use super::sensing::Sensing;
use super::settings::{MotorSettings, RunSettings, SensorSettings};
use super::surroundings::Surroundings;
use super::{check_state, Outcome};
use crate::error::{Error, Result};
use crate::math::{Nu, Vec2};
use crate::plant::{AgentSensors, ClosedChain, Plant, PlantView};
use crate::record::Record;
use crate::signals::Proximity;

/// A running simulation: the plant, the controllers, the settings and every buffer, allocated
/// once. The collective's is the default (`Simulation::new` builds it from a
/// [`crate::scenario::Setup`]); the single agent's is `Simulation<FreeAgent, FixedReferences>`.
pub struct Simulation<P: PlantView = ClosedChain, C: Controllers = super::Cooperative> {
    pub plant: P,
    pub controllers: C,
    pub settings: RunSettings,
    /// Current time, s.
    pub t: f64,
    /// Steps done.
    pub step: usize,
    /// The torques the motors apply (the commands, saturated at the motors' limits).
    tau: Vec<Nu>,
    /// The controllers' commanded torques and, per motor, 1 where the motor saturated them.
    commanded: Vec<Nu>,
    saturated: Vec<Nu>,
    /// Sensors (noise, bias, sample-and-hold) and motors (torque limits); off by default.
    sensing: Sensing,
    outputs: Vec<C::Output>,
    /// Each agent's sensor reading of the current period.
    readings: Vec<AgentSensors>,
    /// Scratch of the recorded internal forces (one per virtual member).
    internal: Vec<f64>,
    /// The last period (recorded, not integrated) is done: the run is over.
    finished: bool,
    /// The divergence that ended the run, if one did (the state is then not to be stepped on).
    diverged: Option<Error>,
    /// Obstacles and proximity sensing (`None`: a run without either).
    surroundings: Option<Surroundings>,
    /// Scratch of one agent's proximity reading.
    proximity: Proximity,
}

/// The record of a run, declared and reserved once, filled by [`Simulation::run_to`] and kept
/// between its calls.
pub struct Recording {
    /// Faults in the record's pages on a second thread while the run fills them. Declared
    /// first so that it is dropped (the thread joined) before the record's buffers are freed.
    _prefault: crate::memory::Prefault,
    record: Record,
    signals: Signals,
}

impl Recording {
    /// Everything recorded so far.
    pub fn record(&self) -> &Record {
        &self.record
    }

    /// The record, its reserve kept.
    pub fn into_record(self) -> Record {
        self.record
    }

    /// Where a period samples into if it is recorded (`record`, see
    /// [`Simulation::period_kind`]).
    pub(crate) fn target(&mut self, record: bool) -> Option<(&mut Record, &Signals)> {
        record.then_some((&mut self.record, &self.signals))
    }
}

/// What to do about a record that does not fit.
pub const RECORD_REMEDY: &str =
    "raise `record_every`, shorten `duration`, or raise `record_limit` (bytes; env NHWMM_RECORD_LIMIT)";

impl<P: PlantView, C: Controllers> Simulation<P, C> {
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
            commanded: vec![Nu::zeros(); n],
            saturated: vec![Nu::zeros(); n],
            sensing: Sensing::off(n),
            outputs: Vec::with_capacity(n),
            readings: vec![AgentSensors::default(); n],
            internal: vec![0.0; m],
            finished: false,
            diverged: None,
            surroundings: None,
            proximity: Proximity::default(),
        })
    }

    /// The run with obstacles and proximity sensing: every period each agent's controller gets
    /// its reading before it computes its torques, and the clearances are recorded. Set before
    /// [`recording`](Self::recording).
    pub fn with_surroundings(mut self, surroundings: Surroundings) -> Result<Self> {
        let n = self.tau.len();
        if surroundings.len() != n {
            return Err(Error::SizeMismatch {
                quantity: "surroundings".into(),
                expected: format!("{n} agents"),
                got: format!("{}", surroundings.len()),
            });
        }
        self.surroundings = Some(surroundings);
        Ok(self)
    }

    /// The obstacles and sensor model of the run, if any.
    pub fn surroundings(&self) -> Option<&Surroundings> {
        self.surroundings.as_ref()
    }

    /// This run with realistic sensors and motors ([`Sensing`]; validated here).
    pub fn with_sensing(mut self, sensors: SensorSettings, motors: MotorSettings) -> Result<Self> {
        sensors.validate(self.settings.dt)?;
        motors.validate()?;
        self.sensing = Sensing::new(sensors, motors, self.settings.dt, self.tau.len());
        Ok(self)
    }

    /// Errors of the plant name no agent, unless it has only one.
    fn plant_agent(&self) -> Option<usize> {
        (self.plant.layout().agents == 1).then_some(0)
    }

    /// Sense and control: every agent computes its torques from its own sensors.
    pub(crate) fn control(&mut self) -> Result<()> {
        let (t, step) = (self.t, self.step);
        if let Some(env) = &mut self.surroundings {
            env.observe(&self.plant);
        }
        // sense: each agent's own reading (and proximity reading) first, then control them all
        for (i, reading) in self.readings.iter_mut().enumerate() {
            if let Some(env) = &self.surroundings {
                env.reading(i, t, &mut self.proximity);
                self.controllers.sense(i, &self.proximity);
            }
            *reading = self.sensing.read(i, step, self.plant.sensors(i));
        }
        self.controllers
            .control_all(t, &self.readings, &mut self.outputs)
            .map_err(|(i, e)| diverged(t, step, e, Some(i)))?;
        for (i, out) in self.outputs.iter().enumerate() {
            let tau = out.control().tau;
            self.commanded[i] = tau;
            self.tau[i] = self.sensing.saturate(tau, &mut self.saturated[i]);
        }
        Ok(())
    }

    /// The part of a period after the plant's evaluation at `x_k`: the closure check, then the
    /// record if `record` is given.
    pub(crate) fn after_begin(&mut self, record: Option<(&mut Record, &Signals)>) -> Result<()> {
        let (t, step) = (self.t, self.step);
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
            let torques = Torques {
                outputs: &self.outputs,
                applied: &self.tau,
                commanded: &self.commanded,
                saturated: &self.saturated,
            };
            let plan = self.controllers.plan();
            let desired = self.controllers.plan_reference(t).map(|r| r.pose);
            sig.sample(
                rec,
                t,
                &self.plant,
                &torques,
                plan.zip(desired),
                &mut self.internal,
            );
            if let Some(env) = &self.surroundings {
                sig.sample_avoidance(rec, t, env, &self.outputs);
            }
        }
        Ok(())
    }

    /// The part of a period after the plant has advanced to `x_{k+1}`: the clock, then the
    /// state's entries against `divergence_limit`.
    pub(crate) fn after_advance(&mut self) -> Result<()> {
        self.step += 1;
        self.t = self.step as f64 * self.settings.dt;
        if let Some(idx) = check_state(self.plant.state(), self.settings.divergence_limit) {
            let (quantity, agent) = self.plant.layout().name(idx);
            return Err(Error::Diverged {
                time: self.t,
                step: self.step,
                quantity,
                agent,
            });
        }
        Ok(())
    }

    /// A plant's error in this period as the run's divergence (at the clock's time and step).
    pub(crate) fn plant_error(&self, e: Error) -> Error {
        diverged(self.t, self.step, e, self.plant_agent())
    }

    /// What the period at the current step is: the last (recorded, not integrated), and
    /// whether it is recorded (every `record_every`-th and the last).
    pub(crate) fn period_kind(&self) -> (bool, bool) {
        let last = self.step == self.settings.steps();
        (
            last,
            last || self.step.is_multiple_of(self.settings.record_every),
        )
    }

    /// Ends the run with `e` (a divergence; later calls return it again).
    pub(crate) fn end_with(&mut self, e: Error) -> Error {
        self.diverged = Some(e.clone());
        e
    }

    /// Marks the run's last period done (its last period run by a batch).
    pub(crate) fn set_finished(&mut self) {
        self.finished = true;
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
        let mut sig = Signals::declare_for(
            &mut rec,
            &self.plant,
            &self.controllers,
            self.sensing.motors_active(),
        );
        if let Some(env) = &self.surroundings {
            sig.declare_avoidance(&mut rec, env.len());
        }
        (rec, sig)
    }

    /// Bytes of the record a run reserves.
    pub fn record_bytes(&self) -> u64 {
        self.declare_record().0.bytes()
    }

    /// The record of a run, reserved within the settings' record limit (an error if it does not
    /// fit): every `record_every`-th step and the last, as [`run_to`](Self::run_to) fills it.
    pub fn recording(&self) -> Result<Recording> {
        let (mut record, signals) = self.declare_record();
        record.reserve(self.settings.record_limit_or_default()?, RECORD_REMEDY)?;
        Ok(Recording {
            _prefault: record.prefault(),
            record,
            signals,
        })
    }

    /// Has the run recorded its last step (nothing more to run)?
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// The divergence that ended the run, if one did.
    pub fn divergence(&self) -> Option<&Error> {
        self.diverged.as_ref()
    }
}

impl<P: Plant, C: Controllers> Simulation<P, C> {
    /// One control period (see the module's table); records if `record` is given; the last
    /// period (`integrate` false) stops after recording.
    fn period(&mut self, record: Option<(&mut Record, &Signals)>, integrate: bool) -> Result<()> {
        self.control()?;
        let (dt, t) = (self.settings.dt, self.t);
        if let Err(e) = self.plant.begin(t, dt, &self.tau) {
            return Err(self.plant_error(e));
        }
        self.after_begin(record)?;
        if !integrate {
            return Ok(());
        }
        if let Err(e) = self.plant.advance(t, dt, &self.tau) {
            return Err(self.plant_error(e));
        }
        self.after_advance()?;
        // the wrist sensors sample F(x_{k+1}, tau_k) at t_{k+1}, before the next torques
        match self.plant.sample_sensors(&self.tau) {
            Ok(()) => Ok(()),
            Err(e) => Err(self.plant_error(e)),
        }
    }

    /// One control period without recording.
    pub fn step(&mut self) -> Result<()> {
        self.period(None, true)
    }

    /// Runs the periods from the current step until `until` steps are done (at most the
    /// settings' `steps()`), recording every `record_every`-th period start into `rec`; on
    /// reaching the last step it records the final state too and the run is
    /// [`finished`](Self::finished). Polls `monitor` after every step before the last; a `Break`
    /// returns [`Error::Interrupted`] with the simulation at the step reached, ready to go on. A
    /// divergence returns [`Error::Diverged`] and ends the run (later calls return it again).
    /// `rec` must come from [`recording`](Self::recording) of this simulation and be given to
    /// every call; the periods and what is recorded do not depend on how a run is split.
    pub fn run_to(
        &mut self,
        rec: &mut Recording,
        until: usize,
        monitor: &mut impl Monitor,
    ) -> Result<()> {
        if let Some(e) = &self.diverged {
            return Err(e.clone());
        }
        let steps = self.settings.steps();
        let until = until.min(steps);
        while !self.finished && self.step <= until {
            let (last, record) = self.period_kind();
            if !last && self.step == until {
                break;
            }
            if let Err(e) = self.period(rec.target(record), !last) {
                return Err(self.end_with(e));
            }
            if last {
                self.finished = true;
                break;
            }
            let progress = Progress {
                step: self.step,
                steps,
                time: self.t,
            };
            if self.step < steps && monitor.poll(progress).is_break() {
                return Err(Error::Interrupted {
                    time: self.t,
                    step: self.step,
                });
            }
        }
        Ok(())
    }

    /// Runs all steps, recording every `record_every`-th step and the final state.
    pub fn run(self) -> Result<Outcome> {
        self.run_monitored(&mut Unmonitored)
    }

    /// [`run`](Self::run), polling `monitor` after every step; a `Break` ends the run with
    /// [`Error::Interrupted`] and the record so far. The record is reserved first, within the
    /// settings' record limit (an error, before any step, if it does not fit).
    pub fn run_monitored(mut self, monitor: &mut impl Monitor) -> Result<Outcome> {
        let mut rec = self.recording()?;
        let error = self.run_to(&mut rec, self.settings.steps(), monitor).err();
        Ok(Outcome {
            record: rec.into_record(),
            error,
            steps: self.step,
            kernel: self.plant.kernel(),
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
