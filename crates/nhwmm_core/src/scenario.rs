//! Scenarios: everything that defines one simulation of the collective, the paper's two case
//! studies and N-agent formations, read from and written to a [`Value`] tree (TOML files and
//! Python dicts), and turned into a ready-to-run [`Setup`].

use crate::config::{TableReader, Value};
use crate::control::{
    AgentController, AgentGains, BaseGains, CooperativeAgent, ForceFeedforward, ImpedanceGains,
    NullSpaceMode, PayloadGains, PayloadReference, SharedPlan,
};
use crate::error::{Error, Result};
use crate::math::{rotate, unit, Vec2, Vec3};
use crate::model::{arm_inverse_kinematics, WmmParams, PARAM_NAMES};
use crate::payload::{PayloadInertia, VirtualLinkage};
use crate::plant::{Baumgarte, Collective, StateLayout};
use crate::reference::LineSine;
use crate::sim::settings::{RunSettings, SettingsKeys};
use std::sync::Arc;

/// One agent of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSpec {
    /// The agent's physical parameters (the plant).
    pub params: WmmParams,
    /// What its controller believes the parameters are (default: the truth).
    pub model: WmmParams,
    /// rho_i: grasp point in the payload frame, m.
    pub grasp: Vec2,
    /// Desired look-ahead point at t = 0, m.
    pub base_start: Vec2,
    /// Desired look-ahead point velocity (a straight line), m/s.
    pub base_velocity: Vec2,
    /// Actual minus desired look-ahead point at t = 0, m.
    pub initial_base_offset: Vec2,
    /// Base heading at t = 0, rad (default: the direction of `base_velocity`).
    pub initial_heading: Option<f64>,
    /// Arm branch at t = 0: +1 or -1 (sign of theta_2).
    pub elbow: f64,
}

/// A complete simulation scenario. Defaults: `docs/parameters.md`.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    /// `dt`, `duration`, `record_every`, `divergence_limit`, `closure_limit`, `record_limit`.
    pub run: RunSettings,
    /// The true payload.
    pub payload: PayloadInertia,
    /// What the controllers believe (eq. 8's M_o).
    pub payload_estimate: PayloadInertia,
    /// Initial payload pose minus the reference pose at t = 0, `[m, m, rad]`.
    pub initial_payload_offset: Vec3,
    pub reference: PayloadReference,
    pub payload_gains: PayloadGains,
    pub agent_gains: AgentGains,
    /// F_int^d, one tension per virtual member (2N - 3), N; negative squeezes. Used when
    /// `squeeze` is `None`.
    pub internal_force: Vec<f64>,
    /// `control.squeeze`: the force each agent presses toward the grasp centroid, N (positive
    /// inward), converted to member tensions by [`VirtualLinkage::squeeze_tensions`]. When set,
    /// `internal_force` is not used. Default: `None` for the paper's cases, 5 for formations.
    pub squeeze: Option<f64>,
    pub baumgarte: Baumgarte,
    pub agents: Vec<AgentSpec>,
}

/// Length of the paper's payload, m (Table 1).
pub const PAPER_PAYLOAD_LENGTH: f64 = 0.4;

impl Scenario {
    /// Case study I of the paper: two agents side by side carrying a 0.4 m, 2 kg bar across the
    /// direction of travel, the reference `[0.5 + 0.1 t, 0.25 sin(0.2 pi t)]`, exact payload model.
    pub fn paper_case1() -> Self {
        let l = PAPER_PAYLOAD_LENGTH;
        let payload = PayloadInertia::bar(2.0, l);
        let reference = PayloadReference::paper();
        let v = reference.position.velocity;
        let agent = |side: f64| AgentSpec {
            params: WmmParams::default(),
            model: WmmParams::default(),
            grasp: Vec2::new(0.0, side * l / 2.0),
            base_start: Vec2::new(0.0, side * (0.3 + l / 2.0)),
            base_velocity: v,
            initial_base_offset: Vec2::new(-0.05, side * 0.02),
            initial_heading: None,
            elbow: -side,
        };
        Scenario {
            name: "case1".into(),
            run: RunSettings::default(),
            payload,
            payload_estimate: payload,
            initial_payload_offset: Vec3::new(-0.05, 0.05, 0.0),
            reference,
            payload_gains: PayloadGains::default(),
            agent_gains: AgentGains::default(),
            internal_force: vec![-5.0],
            squeeze: None,
            baumgarte: Baumgarte::default(),
            agents: vec![agent(1.0), agent(-1.0)],
        }
    }

    /// Case study II: case I with the payload mass underestimated as 1.5 kg (truth: 2 kg); as in
    /// the paper only the mass is wrong, the estimated moment of inertia is the true one.
    pub fn paper_case2() -> Self {
        let mut s = Self::paper_case1();
        s.name = "case2".into();
        s.payload_estimate = PayloadInertia {
            mass: 1.5,
            ..s.payload
        };
        s
    }

    /// `n` agents spread evenly around a disc payload (1 kg per agent), bases `reach` m outside
    /// the grasp circle, all following the paper's reference. The disc grows with `n` so that
    /// neighbouring bases stay at least 0.6 m apart.
    pub fn formation(n: usize) -> Result<Self> {
        if n < 2 {
            return Err(Error::TooFewAgents { got: n });
        }
        let reach = 0.55;
        let spacing = 0.6;
        let radius = (spacing * n as f64 / std::f64::consts::TAU - reach).max(0.3);
        let payload = PayloadInertia::disc(n as f64, radius);
        let reference = PayloadReference::paper();
        let v = reference.position.velocity;
        let center0 = reference.position.origin;
        let agents = (0..n)
            .map(|i| {
                let dir =
                    unit(std::f64::consts::TAU * i as f64 / n as f64 + std::f64::consts::FRAC_PI_2);
                let grasp = dir * radius;
                AgentSpec {
                    params: WmmParams::default(),
                    model: WmmParams::default(),
                    grasp,
                    base_start: center0 + dir * (radius + reach),
                    base_velocity: v,
                    initial_base_offset: Vec2::zeros(),
                    initial_heading: None,
                    elbow: 1.0,
                }
            })
            .collect();
        Ok(Scenario {
            name: format!("formation{n}"),
            payload,
            payload_estimate: payload,
            internal_force: Vec::new(),
            squeeze: Some(5.0),
            agents,
            ..Scenario::paper_case1()
        })
    }

    /// Number of simulation steps.
    pub fn steps(&self) -> usize {
        self.run.steps()
    }

    /// Checks everything that can be checked without building. (Whether the record fits in
    /// memory is checked when the run starts, on the settings it runs with.)
    pub fn validate(&self) -> Result<()> {
        self.run.validate()?;
        if self.agents.len() < 2 {
            return Err(Error::TooFewAgents {
                got: self.agents.len(),
            });
        }
        self.payload.validate("payload")?;
        self.payload_estimate
            .validate("payload")
            .map_err(|e| match e {
                Error::InvalidParameter {
                    name,
                    value,
                    requirement,
                } => Error::InvalidParameter {
                    name: name.replace("payload.", "payload.estimated_"),
                    value,
                    requirement,
                },
                other => other,
            })?;
        self.payload_gains.validate()?;
        self.agent_gains.validate()?;
        self.reference.position.validate("reference")?;
        crate::error::check_finite(
            "reference.heading",
            [self.reference.heading, self.reference.heading_rate].iter(),
        )?;
        crate::error::check_finite("payload.initial_offset", self.initial_payload_offset.iter())?;
        let m = 2 * self.agents.len() - 3;
        if let Some(sq) = self.squeeze {
            crate::error::check_finite("control.squeeze", [sq].iter())?;
        } else if self.internal_force.len() != m {
            return Err(Error::SizeMismatch {
                quantity: "control.internal_force".into(),
                expected: format!("{m} values (2N - 3) or one"),
                got: format!("{}", self.internal_force.len()),
            });
        }
        if self.squeeze.is_none() {
            crate::error::check_finite("control.internal_force", self.internal_force.iter())?;
        }
        for (i, a) in self.agents.iter().enumerate() {
            a.params
                .validate()
                .map_err(|e| prefix(e, &format!("agents[{i}].params")))?;
            a.model
                .validate()
                .map_err(|e| prefix(e, &format!("agents[{i}].model")))?;
            let fields = [
                ("grasp", a.grasp),
                ("base_start", a.base_start),
                ("base_velocity", a.base_velocity),
                ("initial_base_offset", a.initial_base_offset),
            ];
            for (name, v) in fields {
                crate::error::check_finite(&format!("agents[{i}].{name}"), v.iter())?;
            }
            if let Some(h) = a.initial_heading {
                crate::error::check_finite(&format!("agents[{i}].initial_heading"), [h].iter())?;
            }
            if a.elbow != 1.0 && a.elbow != -1.0 {
                return Err(Error::InvalidParameter {
                    name: format!("agents[{i}].elbow"),
                    value: a.elbow,
                    requirement: "+1 or -1",
                });
            }
        }
        Ok(())
    }

    /// Builds the plant, the controllers and the initial state.
    pub fn build(&self) -> Result<Setup> {
        self.validate()?;
        let grasps: Vec<Vec2> = self.agents.iter().map(|a| a.grasp).collect();
        let linkage = VirtualLinkage::new(&grasps)?;
        let collective = Collective {
            agents: self.agents.iter().map(|a| a.params).collect(),
            payload: self.payload,
            grasps: grasps.clone(),
            baumgarte: self.baumgarte,
        };
        collective.validate()?;
        let plan = Arc::new(SharedPlan {
            payload_model: self.payload_estimate,
            gains: self.payload_gains,
            reference: self.reference,
            internal_desired: match self.squeeze {
                Some(sq) => linkage.squeeze_tensions(sq).0,
                None => self.internal_force.clone(),
            },
            linkage,
        });
        // initial state: payload offset from its reference, bases offset from their paths, arms by IK
        let n = self.agents.len();
        let layout = StateLayout::collective(n);
        let mut x0 = vec![0.0; layout.len()];
        let pose0 = self.reference.at(0.0).pose + self.initial_payload_offset;
        x0[0..3].copy_from_slice(pose0.as_slice());
        let mut controllers = Vec::with_capacity(n);
        for (i, a) in self.agents.iter().enumerate() {
            let heading = a.initial_heading.unwrap_or_else(|| {
                if a.base_velocity.norm() > 0.0 {
                    a.base_velocity.y.atan2(a.base_velocity.x)
                } else {
                    0.0
                }
            });
            let pa = a.base_start + a.initial_base_offset;
            let cm = pa - unit(heading) * a.params.lookahead;
            let target = Vec2::new(pose0.x, pose0.y) + rotate(pose0.z, a.grasp);
            let (t1, t2) =
                arm_inverse_kinematics(&a.params, (cm.x, cm.y, heading), target, a.elbow, i)?;
            let o = layout.agent(i);
            x0[o..o + 7].copy_from_slice(&[cm.x, cm.y, heading, 0.0, 0.0, t1, t2]);
            controllers.push(CooperativeAgent {
                index: i,
                plan: plan.clone(),
                low_level: AgentController::new(a.model, self.agent_gains, self.run.dt)?,
                base_reference: LineSine::line(a.base_start, a.base_velocity),
            });
        }
        Ok(Setup {
            collective,
            agents: controllers,
            plan,
            x0,
            run: self.run,
        })
    }
}

pub(crate) fn prefix(e: Error, path: &str) -> Error {
    match e {
        Error::InvalidParameter {
            name,
            value,
            requirement,
        } => Error::InvalidParameter {
            name: format!("{path}.{name}"),
            value,
            requirement,
        },
        other => other,
    }
}

/// A scenario made ready to run.
#[derive(Debug, Clone)]
pub struct Setup {
    pub collective: Collective,
    pub agents: Vec<CooperativeAgent>,
    pub plan: Arc<SharedPlan>,
    /// Initial state (layout: [`crate::plant::collective`]).
    pub x0: Vec<f64>,
    pub run: RunSettings,
}

// ---- reading and writing the Value tree -----------------------------------------------------

pub(crate) fn vec2(a: [f64; 2]) -> Vec2 {
    Vec2::new(a[0], a[1])
}
pub(crate) fn arr2(v: &Vec2) -> [f64; 2] {
    [v.x, v.y]
}
fn arr3(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

pub(crate) fn read_params(base: WmmParams, t: Option<TableReader<'_>>) -> Result<WmmParams> {
    let mut p = base;
    if let Some(mut t) = t {
        for (k, v) in t.remaining() {
            let path = t.path(&k);
            match v {
                Value::Number(x) => p.set(&k, *x).map_err(|_| Error::Config {
                    key: path.clone(),
                    message: format!("unknown WMM parameter; known: {}", PARAM_NAMES.join(", ")),
                })?,
                _ => {
                    return Err(Error::Config {
                        key: path,
                        message: "expected a number".into(),
                    })
                }
            }
        }
        t.finish()?;
    }
    Ok(p)
}

/// Reads the agent-controller keys of a `control` table (`ee_kp`, `ee_kv`, `ee_kf`, `base_kp`,
/// `base_kv`, `force_filter_time`, `singularity_threshold`, `null_space`, `force_feedforward`)
/// over `base`.
pub(crate) fn read_agent_gains(t: &mut TableReader<'_>, base: AgentGains) -> Result<AgentGains> {
    let mut a = base;
    a.ee = ImpedanceGains {
        kp: t.f64_or("ee_kp", a.ee.kp)?,
        kv: t.f64_or("ee_kv", a.ee.kv)?,
        kf: t.f64_or("ee_kf", a.ee.kf)?,
    };
    a.base = BaseGains {
        kp: t.f64_or("base_kp", a.base.kp)?,
        kv: t.f64_or("base_kv", a.base.kv)?,
    };
    a.force_filter_time = t.f64_or("force_filter_time", a.force_filter_time)?;
    a.singularity_threshold = t.f64_or("singularity_threshold", a.singularity_threshold)?;
    let mode = t.text_or("null_space", mode_name(a.null_space))?;
    a.null_space = match mode.as_str() {
        "prioritized" => NullSpaceMode::Prioritized,
        "paper" => NullSpaceMode::Paper,
        "paper_inertial" => NullSpaceMode::PaperInertial,
        other => {
            return Err(Error::Config {
                key: t.path("null_space"),
                message: format!(
                    "unknown mode `{other}`; known: prioritized, paper, paper_inertial"
                ),
            })
        }
    };
    let ff = t.text_or("force_feedforward", feedforward_name(a.force_feedforward))?;
    a.force_feedforward = match ff.as_str() {
        "desired" => ForceFeedforward::Desired,
        "measured" => ForceFeedforward::Measured,
        other => {
            return Err(Error::Config {
                key: t.path("force_feedforward"),
                message: format!("unknown form `{other}`; known: desired, measured"),
            })
        }
    };
    Ok(a)
}

/// Agent-controller gains from a table of the keys of [`read_agent_gains`] over the defaults;
/// unknown keys are errors.
pub fn agent_gains_from_value(v: &Value) -> Result<AgentGains> {
    let mut t = TableReader::new("control", v)?;
    let g = read_agent_gains(&mut t, AgentGains::default())?;
    t.finish()?;
    g.validate()?;
    Ok(g)
}

/// Reads a [`LineSine`] table (`origin`, `velocity`, `amplitude`, `omega`, `phase`) over `base`.
pub(crate) fn read_line_sine(t: &mut TableReader<'_>, base: LineSine) -> Result<LineSine> {
    Ok(LineSine {
        origin: vec2(t.array_or("origin", arr2(&base.origin), false)?),
        velocity: vec2(t.array_or("velocity", arr2(&base.velocity), false)?),
        amplitude: vec2(t.array_or("amplitude", arr2(&base.amplitude), false)?),
        omega: t.f64_or("omega", base.omega)?,
        phase: t.f64_or("phase", base.phase)?,
    })
}

fn params_diff(p: &WmmParams, base: &WmmParams) -> Value {
    let mut t = Value::table();
    for name in PARAM_NAMES {
        let (a, b) = (p.get(name).unwrap_or(0.0), base.get(name).unwrap_or(0.0));
        if a != b {
            t = t.with(name, a);
        }
    }
    t
}

fn mode_name(m: NullSpaceMode) -> &'static str {
    match m {
        NullSpaceMode::Prioritized => "prioritized",
        NullSpaceMode::Paper => "paper",
        NullSpaceMode::PaperInertial => "paper_inertial",
    }
}

fn feedforward_name(f: ForceFeedforward) -> &'static str {
    match f {
        ForceFeedforward::Desired => "desired",
        ForceFeedforward::Measured => "measured",
    }
}

impl Scenario {
    /// Reads a scenario. Keys absent take the defaults of `base` (the preset named by the root key
    /// `preset`, "case1" when absent); unknown keys and wrong types are errors naming the key.
    pub fn from_value(v: &Value) -> Result<Self> {
        let mut r = TableReader::new("", v)?;
        let preset = r.text_or("preset", "case1")?;
        let n_hint = if let Some(Value::List(a)) = v.get("agents") {
            a.len()
        } else {
            0
        };
        let mut s = match preset.as_str() {
            "case1" => Scenario::paper_case1(),
            "case2" => Scenario::paper_case2(),
            "formation" => Scenario::formation(n_hint.max(2))?,
            other => {
                return Err(Error::Config {
                    key: "preset".into(),
                    message: format!("unknown preset `{other}`; known: case1, case2, formation"),
                })
            }
        };
        s.name = r.text_or("name", &s.name)?;
        s.run = RunSettings::read(&mut r, s.run, SettingsKeys::All)?;

        if let Some(mut t) = r.table("payload")? {
            let mass = t.f64_or("mass", s.payload.mass)?;
            let scale_inertia = |i: f64, m0: f64, m: f64| i * m / m0;
            let inertia = t.opt_f64("inertia")?.unwrap_or(scale_inertia(
                s.payload.inertia,
                s.payload.mass,
                mass,
            ));
            let est_mass = t.f64_or(
                "estimated_mass",
                if t.has("mass") && !t.has("estimated_mass") {
                    mass
                } else {
                    s.payload_estimate.mass
                },
            )?;
            // as in the paper's case II, a wrong mass estimate leaves the inertia estimate alone
            let est_inertia = t.opt_f64("estimated_inertia")?.unwrap_or(inertia);
            s.payload = PayloadInertia { mass, inertia };
            s.payload_estimate = PayloadInertia {
                mass: est_mass,
                inertia: est_inertia,
            };
            s.initial_payload_offset =
                Vec3::from(t.array_or("initial_offset", arr3(&s.initial_payload_offset), false)?);
            t.finish()?;
        }
        if let Some(mut t) = r.table("reference")? {
            s.reference.position = read_line_sine(&mut t, s.reference.position)?;
            s.reference.heading = t.f64_or("heading", s.reference.heading)?;
            s.reference.heading_rate = t.f64_or("heading_rate", s.reference.heading_rate)?;
            t.finish()?;
        }
        let mut internal: Option<Vec<f64>> = None;
        let mut squeeze: Option<f64> = None;
        if let Some(mut t) = r.table("control")? {
            let g = &mut s.payload_gains;
            g.kp = Vec3::from(t.array_or("payload_kp", arr3(&g.kp), true)?);
            g.kv = Vec3::from(t.array_or("payload_kv", arr3(&g.kv), true)?);
            s.agent_gains = read_agent_gains(&mut t, s.agent_gains)?;
            internal = t.numbers("internal_force")?;
            squeeze = t.opt_f64("squeeze")?;
            if internal.is_some() && squeeze.is_some() {
                return Err(Error::Config {
                    key: t.path("squeeze"),
                    message: "give either `squeeze` (N per agent, toward the grasp centroid) or \
                              `internal_force` (N per virtual member), not both"
                        .into(),
                });
            }
            t.finish()?;
        }
        if let Some(mut t) = r.table("closure")? {
            s.baumgarte.alpha = t.f64_or("alpha", s.baumgarte.alpha)?;
            s.baumgarte.beta = t.f64_or("beta", s.baumgarte.beta)?;
            t.finish()?;
        }
        if let Some(list) = r.tables("agents")? {
            let defaults = s.agents.clone();
            let v_ref = s.reference.position.velocity;
            let mut agents = Vec::with_capacity(list.len());
            for (i, mut t) in list.into_iter().enumerate() {
                let d = defaults.get(i).cloned().unwrap_or(AgentSpec {
                    params: WmmParams::default(),
                    model: WmmParams::default(),
                    grasp: Vec2::zeros(),
                    base_start: Vec2::zeros(),
                    base_velocity: v_ref,
                    initial_base_offset: Vec2::zeros(),
                    initial_heading: None,
                    elbow: 1.0,
                });
                let params = read_params(d.params, t.table("params")?)?;
                // `model` lists where the controller's belief differs from `params`
                let model = if t.has("params") || t.has("model") {
                    read_params(params, t.table("model")?)?
                } else {
                    d.model
                };
                let a = AgentSpec {
                    params,
                    model,
                    grasp: vec2(t.array_or("grasp", arr2(&d.grasp), false)?),
                    base_start: vec2(t.array_or("base_start", arr2(&d.base_start), false)?),
                    base_velocity: vec2(t.array_or(
                        "base_velocity",
                        arr2(&d.base_velocity),
                        false,
                    )?),
                    initial_base_offset: vec2(t.array_or(
                        "initial_base_offset",
                        arr2(&d.initial_base_offset),
                        false,
                    )?),
                    initial_heading: t.opt_f64("initial_heading")?.or(d.initial_heading),
                    elbow: t.f64_or("elbow", d.elbow)?,
                };
                t.finish()?;
                agents.push(a);
            }
            s.agents = agents;
        }
        let m = (2 * s.agents.len()).saturating_sub(3);
        if squeeze.is_some() {
            s.squeeze = squeeze;
            s.internal_force = Vec::new();
        } else if internal.is_some() {
            s.squeeze = None;
        }
        s.internal_force = match internal {
            _ if s.squeeze.is_some() => s.internal_force,
            Some(v) if v.len() == 1 => vec![v[0]; m],
            Some(v) => v,
            None if s.internal_force.len() == m => s.internal_force,
            None => vec![s.internal_force.first().copied().unwrap_or(0.0); m],
        };
        r.finish()?;
        s.validate()?;
        Ok(s)
    }

    /// The scenario as a Value tree that [`from_value`](Self::from_value) reads back to the same scenario.
    pub fn to_value(&self) -> Value {
        let def = WmmParams::default();
        let agents: Vec<Value> = self
            .agents
            .iter()
            .map(|a| {
                let mut t = Value::table()
                    .with("grasp", arr2(&a.grasp))
                    .with("base_start", arr2(&a.base_start))
                    .with("base_velocity", arr2(&a.base_velocity))
                    .with("initial_base_offset", arr2(&a.initial_base_offset))
                    .with("elbow", a.elbow)
                    .with("params", params_diff(&a.params, &def))
                    .with("model", params_diff(&a.model, &a.params));
                if let Some(h) = a.initial_heading {
                    t = t.with("initial_heading", h);
                }
                t
            })
            .collect();
        let p = &self.reference.position;
        let g = &self.agent_gains;
        let set_point: (&str, Value) = match self.squeeze {
            Some(sq) => ("squeeze", sq.into()),
            None => ("internal_force", self.internal_force.clone().into()),
        };
        let root = Value::table().with("name", self.name.as_str());
        self.run
            .write(root, SettingsKeys::All)
            .with(
                "payload",
                Value::table()
                    .with("mass", self.payload.mass)
                    .with("inertia", self.payload.inertia)
                    .with("estimated_mass", self.payload_estimate.mass)
                    .with("estimated_inertia", self.payload_estimate.inertia)
                    .with("initial_offset", arr3(&self.initial_payload_offset)),
            )
            .with(
                "reference",
                Value::table()
                    .with("origin", arr2(&p.origin))
                    .with("velocity", arr2(&p.velocity))
                    .with("amplitude", arr2(&p.amplitude))
                    .with("omega", p.omega)
                    .with("phase", p.phase)
                    .with("heading", self.reference.heading)
                    .with("heading_rate", self.reference.heading_rate),
            )
            .with(
                "control",
                Value::table()
                    .with("payload_kp", arr3(&self.payload_gains.kp))
                    .with("payload_kv", arr3(&self.payload_gains.kv))
                    .with("ee_kp", g.ee.kp)
                    .with("ee_kv", g.ee.kv)
                    .with("ee_kf", g.ee.kf)
                    .with("base_kp", g.base.kp)
                    .with("base_kv", g.base.kv)
                    .with("null_space", mode_name(g.null_space))
                    .with("force_feedforward", feedforward_name(g.force_feedforward))
                    .with("force_filter_time", g.force_filter_time)
                    .with("singularity_threshold", g.singularity_threshold)
                    .with(set_point.0, set_point.1),
            )
            .with(
                "closure",
                Value::table()
                    .with("alpha", self.baumgarte.alpha)
                    .with("beta", self.baumgarte.beta),
            )
            .with("agents", agents)
    }
}
