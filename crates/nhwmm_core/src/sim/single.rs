//! One agent alone, no payload: the end-effector tracks a path while the base tracks its line.
//! The first runnable scenario (robot 1 of the paper's case study, without the payload): the
//! [`FreeAgent`] plant under [`FixedReferences`], driven by the one loop ([`Simulation`]).

use super::controllers::FixedReferences;
use super::meta::ResultMeta;
use super::monitor::{Monitor, Unmonitored};
use super::settings::{RunSettings, SettingsKeys};
use super::simulation::Simulation;
use super::Outcome;
use crate::config::{TableReader, Value};
use crate::control::{AgentController, AgentGains};
use crate::error::{Error, Result};
use crate::math::{unit, Nu, Vec2, Q};
use crate::model::{arm_inverse_kinematics, WmmParams};
use crate::plant::FreeAgent;
use crate::reference::LineSine;
use crate::scenario::{arr2, read_agent_gains, read_line_sine, read_params, vec2};

/// A single-agent scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct SingleScenario {
    /// The agent (plant).
    pub params: WmmParams,
    /// The controller's belief about the agent.
    pub model: WmmParams,
    pub gains: AgentGains,
    /// Desired end-effector path. Default: robot 1 of the paper, `[0.5 + 0.1 t, 0.25 sin(0.2 pi t) + l/2]`.
    pub ee_reference: LineSine,
    /// Desired look-ahead point path. Default: `[0.1 t, 0.3 + l/2]`.
    pub base_reference: LineSine,
    /// Actual minus desired end-effector position at t = 0, m. Default (-0.05, 0.05).
    pub initial_ee_offset: Vec2,
    /// Actual minus desired look-ahead point at t = 0, m. Default (-0.05, 0.02).
    pub initial_base_offset: Vec2,
    /// Base heading at t = 0, rad. Default 0.
    pub initial_heading: f64,
    /// Arm branch, +1 or -1. Default -1 (elbow away from the payload side).
    pub elbow: f64,
    /// `dt`, `duration`, `record_every`, `divergence_limit`, `record_limit`, `kernel`, `threads`
    /// (no `closure_limit`: nothing closes).
    pub run: RunSettings,
}

impl Default for SingleScenario {
    fn default() -> Self {
        let l = crate::scenario::PAPER_PAYLOAD_LENGTH;
        SingleScenario {
            params: WmmParams::default(),
            model: WmmParams::default(),
            gains: AgentGains::default(),
            ee_reference: LineSine::paper().shifted(Vec2::new(0.0, l / 2.0)),
            base_reference: LineSine::line(Vec2::new(0.0, 0.3 + l / 2.0), Vec2::new(0.1, 0.0)),
            initial_ee_offset: Vec2::new(-0.05, 0.05),
            initial_base_offset: Vec2::new(-0.05, 0.02),
            initial_heading: 0.0,
            elbow: -1.0,
            run: RunSettings::default(),
        }
    }
}

impl SingleScenario {
    /// Reads a single-agent scenario (keys: `params`, `model`, `control`, `ee_reference`,
    /// `base_reference`, `initial_ee_offset`, `initial_base_offset`, `initial_heading`, `elbow`,
    /// `dt`, `duration`, `record_every`, `divergence_limit`, `record_limit`, `kernel`, `threads`)
    /// over the defaults;
    /// unknown keys are errors.
    pub fn from_value(v: &Value) -> Result<Self> {
        let mut r = TableReader::new("", v)?;
        let mut s = SingleScenario::default();
        s.params = read_params(s.params, r.table("params")?)?;
        s.model = if r.has("model") {
            read_params(s.params, r.table("model")?)?
        } else {
            s.params
        };
        if let Some(mut t) = r.table("control")? {
            s.gains = read_agent_gains(&mut t, s.gains)?;
            t.finish()?;
        }
        if let Some(mut t) = r.table("ee_reference")? {
            s.ee_reference = read_line_sine(&mut t, s.ee_reference)?;
            t.finish()?;
        }
        if let Some(mut t) = r.table("base_reference")? {
            s.base_reference = read_line_sine(&mut t, s.base_reference)?;
            t.finish()?;
        }
        s.initial_ee_offset =
            vec2(r.array_or("initial_ee_offset", arr2(&s.initial_ee_offset), false)?);
        s.initial_base_offset =
            vec2(r.array_or("initial_base_offset", arr2(&s.initial_base_offset), false)?);
        s.initial_heading = r.f64_or("initial_heading", s.initial_heading)?;
        s.elbow = r.f64_or("elbow", s.elbow)?;
        s.run = RunSettings::read(&mut r, s.run, SettingsKeys::NoClosure)?;
        r.finish()?;
        s.validate()?;
        Ok(s)
    }

    /// Checks every setting, naming the key that is wrong.
    pub fn validate(&self) -> Result<()> {
        self.params
            .validate()
            .map_err(|e| crate::scenario::prefix(e, "params"))?;
        self.model
            .validate()
            .map_err(|e| crate::scenario::prefix(e, "model"))?;
        self.gains.validate()?;
        self.ee_reference.validate("ee_reference")?;
        self.base_reference.validate("base_reference")?;
        crate::error::check_finite("initial_ee_offset", self.initial_ee_offset.iter())?;
        crate::error::check_finite("initial_base_offset", self.initial_base_offset.iter())?;
        crate::error::check_finite("initial_heading", [self.initial_heading].iter())?;
        if self.elbow != 1.0 && self.elbow != -1.0 {
            return Err(Error::InvalidParameter {
                name: "elbow".into(),
                value: self.elbow,
                requirement: "+1 or -1",
            });
        }
        self.run.validate()
    }

    /// Number of simulation steps.
    pub fn steps(&self) -> usize {
        self.run.steps()
    }

    /// The initial state `(q, nu)`: base offset from its path, arm by inverse kinematics, at rest.
    pub fn initial_state(&self) -> Result<(Q, Nu)> {
        let h = unit(self.initial_heading);
        let pa = self.base_reference.at(0.0).position + self.initial_base_offset;
        let cm = pa - h * self.params.lookahead;
        let target = self.ee_reference.at(0.0).position + self.initial_ee_offset;
        let (t1, t2) = arm_inverse_kinematics(
            &self.params,
            (cm.x, cm.y, self.initial_heading),
            target,
            self.elbow,
            0,
        )?;
        Ok((
            Q::from_column_slice(&[cm.x, cm.y, self.initial_heading, 0.0, 0.0, t1, t2]),
            Nu::zeros(),
        ))
    }

    /// The metadata of a result of this scenario after `steps` steps.
    pub fn result_meta(&self, steps: usize) -> ResultMeta {
        ResultMeta {
            name: "single".into(),
            dt: self.run.dt,
            steps,
            record_every: self.run.record_every,
            agent_params: vec![self.params],
            collective: None,
        }
    }

    /// The plant, the controller and the settings of the run.
    pub fn build(&self) -> Result<Simulation<FreeAgent, FixedReferences>> {
        self.validate()?;
        let (q0, nu0) = self.initial_state()?;
        let controllers = FixedReferences {
            controller: AgentController::new(self.model, self.gains, self.run.dt)?,
            ee_reference: self.ee_reference,
            base_reference: self.base_reference,
        };
        Simulation::from_parts(FreeAgent::new(self.params, q0, nu0), controllers, self.run)
    }
}

/// Runs a single-agent scenario. Signals: `t`, `q` (7), `nu` (4), `tau` (4), `ee`, `ee_desired`,
/// `base`, `base_desired` (2 each), `kinetic_energy`, `ee_condition`, `base_condition`.
pub fn simulate_single(s: &SingleScenario) -> Result<Outcome> {
    simulate_single_monitored(s, &mut Unmonitored)
}

/// [`simulate_single`], polling `monitor` after every step; a `Break` ends the run with
/// [`Error::Interrupted`] and the record so far.
pub fn simulate_single_monitored(
    s: &SingleScenario,
    monitor: &mut impl Monitor,
) -> Result<Outcome> {
    s.build()?.run_monitored(monitor)
}
