//! One agent alone, no payload: the end-effector tracks a path while the base tracks its line.
//! The first runnable scenario (robot 1 of the paper's case study, without the payload).

use super::monitor::{Monitor, Progress, Unmonitored};
use super::{check_state, Outcome};
use crate::config::{TableReader, Value};
use crate::control::{AgentCommand, AgentController, AgentGains, Sensors};
use crate::error::{Error, Result};
use crate::math::{unit, Nu, Vec2, Q};
use crate::model::{
    arm_inverse_kinematics, end_effector, forward_dynamics, lookahead_point, null_space_basis,
    WmmParams,
};
use crate::plant::Rk4;
use crate::record::Record;
use crate::reference::LineSine;
use crate::scenario::{
    arr2, read_agent_gains, read_line_sine, read_params, read_record_limit, vec2,
};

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
    pub dt: f64,
    pub duration: f64,
    pub record_every: usize,
    /// The largest record the run may reserve, bytes (default: [`crate::memory`]).
    pub record_limit: Option<u64>,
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
            dt: 1e-3,
            duration: 20.0,
            record_every: 1,
            record_limit: None,
        }
    }
}

impl SingleScenario {
    /// Reads a single-agent scenario (keys: `params`, `model`, `control`, `ee_reference`,
    /// `base_reference`, `initial_ee_offset`, `initial_base_offset`, `initial_heading`, `elbow`,
    /// `dt`, `duration`, `record_every`, `record_limit`) over the defaults; unknown keys are errors.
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
        s.dt = r.f64_or("dt", s.dt)?;
        s.duration = r.f64_or("duration", s.duration)?;
        s.record_every = r.usize_or("record_every", s.record_every)?;
        s.record_limit = read_record_limit(&mut r, s.record_limit)?;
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
        for (name, v) in [("dt", self.dt), ("duration", self.duration)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "positive and finite",
                });
            }
        }
        if self.record_every == 0 {
            return Err(Error::InvalidParameter {
                name: "record_every".into(),
                value: 0.0,
                requirement: "at least 1",
            });
        }
        if self.duration / self.dt > 1e10 {
            return Err(Error::InvalidParameter {
                name: "duration".into(),
                value: self.duration,
                requirement: "at most 1e10 steps of dt",
            });
        }
        if self.steps() == 0 {
            return Err(Error::Config {
                key: "duration".into(),
                message: format!(
                    "`duration` = {} s is less than half of `dt` = {} s: the run would take 0 steps",
                    self.duration, self.dt
                ),
            });
        }
        Ok(())
    }

    /// Number of simulation steps.
    pub fn steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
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
    s.validate()?;
    let mut ctrl = AgentController::new(s.model, s.gains, s.dt)?;
    let (q0, nu0) = s.initial_state()?;
    let steps = s.steps();
    let mut rec = Record::new(steps / s.record_every + 2);
    let sig_t = rec.add("t", &[]);
    let sig_q = rec.add("q", &[7]);
    let sig_nu = rec.add("nu", &[4]);
    let sig_tau = rec.add("tau", &[4]);
    let sig_ee = rec.add("ee", &[2]);
    let sig_eed = rec.add("ee_desired", &[2]);
    let sig_b = rec.add("base", &[2]);
    let sig_bd = rec.add("base_desired", &[2]);
    let sig_ke = rec.add("kinetic_energy", &[]);
    let sig_ce = rec.add("ee_condition", &[]);
    let sig_cb = rec.add("base_condition", &[]);
    let limit = match s.record_limit {
        Some(l) => l,
        None => crate::memory::default_record_limit()?,
    };
    rec.reserve(limit, crate::sim::collective::RECORD_REMEDY)?;

    let mut x = [0.0; 11];
    x[..7].copy_from_slice(q0.as_slice());
    x[7..].copy_from_slice(nu0.as_slice());
    let mut rk = Rk4::new(11);
    let p = s.params;
    let mut error = None;
    let mut k = 0;
    loop {
        let t = k as f64 * s.dt;
        let q = Q::from_column_slice(&x[..7]);
        let nu = Nu::from_column_slice(&x[7..]);
        let cmd = AgentCommand {
            ee: s.ee_reference.at(t),
            ee_force: Vec2::zeros(),
            base: s.base_reference.at(t),
        };
        let out = match ctrl.control(
            &Sensors {
                q,
                nu,
                wrist_force: Vec2::zeros(),
            },
            &cmd,
        ) {
            Ok(o) => o,
            Err(e) => {
                error = Some(Error::Diverged {
                    time: t,
                    step: k,
                    quantity: e.to_string(),
                    agent: Some(0),
                });
                break;
            }
        };
        if k % s.record_every == 0 || k == steps {
            rec.push1(sig_t, t);
            rec.push(sig_q, q.as_slice());
            rec.push(sig_nu, nu.as_slice());
            rec.push(sig_tau, out.tau.as_slice());
            rec.push(sig_ee, end_effector(&p, &q, &nu).position.as_slice());
            rec.push(sig_eed, cmd.ee.position.as_slice());
            rec.push(sig_b, lookahead_point(&p, &q, &nu).position.as_slice());
            rec.push(sig_bd, cmd.base.position.as_slice());
            rec.push1(sig_ke, crate::model::kinetic_energy(&p, &q, &nu));
            rec.push1(sig_ce, out.ee_condition);
            rec.push1(sig_cb, out.base_condition);
        }
        if k == steps {
            break;
        }
        let tau = out.tau;
        let res = rk.step(&mut x, t, s.dt, |_, st, xd| {
            let q = Q::from_column_slice(&st[..7]);
            let nu = Nu::from_column_slice(&st[7..]);
            let nud = forward_dynamics(&p, &q, &nu, &tau, &Vec2::zeros()).ok_or_else(|| {
                Error::NonFinite {
                    quantity: "agent state".into(),
                }
            })?;
            xd[..7].copy_from_slice((null_space_basis(&p, &q) * nu).as_slice());
            xd[7..].copy_from_slice(nud.as_slice());
            Ok(())
        });
        k += 1;
        if let Err(e) = res {
            error = Some(Error::Diverged {
                time: t,
                step: k - 1,
                quantity: e.to_string(),
                agent: Some(0),
            });
            break;
        }
        if let Some(idx) = check_state(&x, 1e6) {
            let quantity = if idx < 7 {
                format!("q[{idx}]")
            } else {
                format!("nu[{}]", idx - 7)
            };
            error = Some(Error::Diverged {
                time: k as f64 * s.dt,
                step: k,
                quantity,
                agent: Some(0),
            });
            break;
        }
        let progress = Progress {
            step: k,
            steps,
            time: k as f64 * s.dt,
        };
        if k < steps && monitor.poll(progress).is_break() {
            error = Some(Error::Interrupted {
                time: progress.time,
                step: k,
            });
            break;
        }
    }
    Ok(Outcome {
        record: rec,
        error,
        steps: k,
    })
}
