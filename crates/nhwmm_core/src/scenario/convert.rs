//! Scenarios to and from the [`Value`] tree (TOML files, Python dicts): keys absent keep the
//! preset's values, unknown keys and wrong types are errors naming the key.

use super::{AgentSpec, BasePathSpec, Scenario};
use crate::config::{TableReader, Value};
use crate::control::{
    Adaptation, AdaptationLaw, AgentGains, BaseGains, ForceFeedforward, ImpedanceGains,
    NullSpaceMode,
};
use crate::error::{Error, Result};
use crate::math::{Vec2, Vec3};
use crate::model::{WmmParams, PARAM_NAMES};
use crate::payload::PayloadInertia;
use crate::plant::rapier::settings::{MAX_ITERATIONS, MAX_SUBSTEPS};
use crate::plant::PlantChoice;
use crate::sim::settings::{MotorSettings, RunSettings, SensorSettings, SettingsKeys};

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

/// Agent-controller gains from a table of the agent-level `control` keys (`ee_kp`, `base_kv`, ...:
/// `docs/scenarios.md`) over the defaults; unknown keys are errors.
pub fn agent_gains_from_value(v: &Value) -> Result<AgentGains> {
    let mut t = TableReader::new("control", v)?;
    let g = read_agent_gains(&mut t, AgentGains::default())?;
    t.finish()?;
    g.validate()?;
    Ok(g)
}

pub(crate) use super::reference_keys::read_line_sine;

/// An agent listed beyond its preset's has its base this far outside its grasp point, along the
/// grasp's direction from the payload's centre (behind the centre for a grasp at it), m.
pub const EXTRA_AGENT_REACH: f64 = 0.55;

/// The most agents a scenario may have (`agents = N` or a list).
pub const MAX_FORMATION_AGENTS: usize = 10_000;

/// `n` agents is more than [`MAX_FORMATION_AGENTS`]: `Error::Config` naming `agents`.
pub(crate) fn too_many_agents(n: usize) -> Error {
    Error::Config {
        key: "agents".into(),
        message: format!("{n} agents; at most {MAX_FORMATION_AGENTS}"),
    }
}

/// Reads an agent's `base_path` (`"derived"` with `base_offset`, or `"line"` with
/// `base_start` and `base_velocity`) over `base`. The keys of the other form are refused by
/// name. Switching form, the defaults keep the start: a derived path's offset from a line's
/// start (`R(psi_c(0))^T (start - p_c(0))`), a line from the derived path's start and the
/// carrier's velocity at t = 0.
fn read_base_path(
    t: &mut TableReader<'_>,
    base: &BasePathSpec,
    carrier: &crate::base_path::Carrier,
) -> Result<BasePathSpec> {
    let kind = t.text_or(
        "base_path",
        match base {
            BasePathSpec::Derived { .. } => "derived",
            BasePathSpec::Line { .. } => "line",
        },
    )?;
    let (c0, [psi0, ..]) = carrier.at(0.0);
    let rot0 = crate::math::Rot2::new(psi0);
    let refuse = |t: &TableReader<'_>, keys: &[&str], why: &str| -> Result<()> {
        match keys.iter().find(|k| t.has(k)) {
            Some(k) => Err(Error::Config {
                key: t.path(k),
                message: format!("is read only for base_path = {why}"),
            }),
            None => Ok(()),
        }
    };
    match kind.as_str() {
        "derived" => {
            refuse(
                t,
                &["base_start", "base_velocity"],
                "\"line\" (this agent's base path is derived from the payload's: move it with \
                 base_offset, or set base_path = \"line\")",
            )?;
            let offset = match base {
                BasePathSpec::Derived { offset } => *offset,
                BasePathSpec::Line { start, .. } => rot0.apply_inverse(start - c0.position),
            };
            Ok(BasePathSpec::Derived {
                offset: vec2(t.array_or("base_offset", arr2(&offset), false)?),
            })
        }
        "line" => {
            refuse(
                t,
                &["base_offset"],
                "\"derived\" (this agent's base path is the line base_start + base_velocity t)",
            )?;
            let (start, velocity) = match base {
                BasePathSpec::Line { start, velocity } => (*start, *velocity),
                BasePathSpec::Derived { offset } => {
                    (c0.position + rot0.apply(*offset), c0.velocity)
                }
            };
            Ok(BasePathSpec::Line {
                start: vec2(t.array_or("base_start", arr2(&start), false)?),
                velocity: vec2(t.array_or("base_velocity", arr2(&velocity), false)?),
            })
        }
        other => Err(Error::Config {
            key: t.path("base_path"),
            message: format!("unknown base path `{other}`; known: derived, line"),
        }),
    }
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

// ---- the adaptive payload estimate (control::payload_estimation) ----

/// `control.adaptation` ("off" | "slotine_li" | "desired_compensation") and `control.adaptation_gain` ([mass, inertia]).
fn read_adaptation_law(t: &mut TableReader<'_>, a: &mut Adaptation) -> Result<()> {
    let law = t.text_or("adaptation", a.law.name())?;
    a.law = match law.as_str() {
        "off" => AdaptationLaw::Off,
        "slotine_li" => AdaptationLaw::SlotineLi,
        "desired_compensation" => AdaptationLaw::DesiredCompensation,
        other => {
            return Err(Error::Config {
                key: t.path("adaptation"),
                message: format!(
                    "unknown law `{other}`; known: off, slotine_li, desired_compensation"
                ),
            })
        }
    };
    a.gain = t.array_or("adaptation_gain", a.gain, false)?;
    Ok(())
}

/// `payload.mass_bounds` and `payload.inertia_bounds`: the projection's box, [min, max].
fn read_adaptation_bounds(t: &mut TableReader<'_>, a: &mut Adaptation) -> Result<()> {
    a.mass_bounds = t.array_or("mass_bounds", a.mass_bounds, false)?;
    a.inertia_bounds = t.array_or("inertia_bounds", a.inertia_bounds, false)?;
    Ok(())
}

impl Scenario {
    /// Reads a scenario. Keys absent take the defaults of `base` (the preset named by the root key
    /// `preset`, "case1" when absent); unknown keys and wrong types are errors naming the key.
    pub fn from_value(v: &Value) -> Result<Self> {
        let mut r = TableReader::new("", v)?;
        let preset = r.text_or("preset", "case1")?;
        // `agents = N` (formation only) or a list of tables over the preset's N agents
        let n_given = match v.get("agents") {
            Some(Value::Number(_)) if preset != "formation" => {
                return Err(Error::Config {
                    key: "agents".into(),
                    message: if r.has("preset") {
                        format!(
                            "a number of agents is only for preset = \"formation\" (preset \
                             \"{preset}\" takes a list of agent tables)"
                        )
                    } else {
                        // a resolved scenario (Python's Scenario.to_dict() and replace(), a
                        // result's saved scenario) names no preset: its agents are a list
                        "a number of agents is only for preset = \"formation\", and this \
                         scenario names no preset: a resolved scenario (Scenario.to_dict(), \
                         replace(), a result's saved scenario), even a formation's, lists its \
                         agents as tables, so a number cannot rebuild them; build the formation \
                         anew with preset = \"formation\" and agents = N (Python: \
                         nhwmm.formation(N)), or edit the list of agent tables"
                            .into()
                    },
                });
            }
            Some(Value::Number(_)) => Some(r.usize_or("agents", 0, "an integer of at least 2")?),
            _ => None,
        };
        let n_hint = match (n_given, v.get("agents")) {
            (Some(n), _) => n,
            (None, Some(Value::List(a))) => a.len(),
            _ => 0,
        };
        if n_given.is_some_and(|n| n < 2) {
            return Err(Error::TooFewAgents { got: n_hint });
        }
        // an `agents` list of any preset; `formation(n)` checks its own `n` too
        if n_hint > MAX_FORMATION_AGENTS {
            return Err(too_many_agents(n_hint));
        }
        let mut s = Scenario::preset(&preset, n_hint.max(2))?;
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
            read_adaptation_bounds(&mut t, &mut s.adaptation)?;
            t.finish()?;
        }
        // before the reference: a planned one goes around them
        s.obstacles = super::obstacle_keys::read_obstacles(&mut r, &s.obstacles)?;
        if let Some(knots) = super::obstacle_keys::read_scale(&mut r)? {
            s.formation_scale = Some(knots);
        }
        if let Some(mut t) = r.table("reference")? {
            s.reference =
                super::reference_keys::read_reference(&mut t, &s.reference, &s.obstacles)?;
            t.finish()?;
        }
        let mut internal: Option<Vec<f64>> = None;
        let mut squeeze: Option<f64> = None;
        if let Some(mut t) = r.table("control")? {
            let g = &mut s.payload_gains;
            g.kp = Vec3::from(t.array_or("payload_kp", arr3(&g.kp), true)?);
            g.kv = Vec3::from(t.array_or("payload_kv", arr3(&g.kv), true)?);
            s.agent_gains = read_agent_gains(&mut t, s.agent_gains)?;
            read_adaptation_law(&mut t, &mut s.adaptation)?;
            internal = t.numbers("internal_force")?;
            squeeze = t.opt_f64("squeeze")?;
            s.avoidance = super::obstacle_keys::read_avoidance(&mut t, s.avoidance)?;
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
        // ---- realistic sensors and motors (sim::sensing) ----
        if let Some(mut t) = r.table("sensors")? {
            s.sensors = SensorSettings::read(&mut t, s.sensors)?;
            t.finish()?;
        }
        if let Some(mut t) = r.table("motors")? {
            s.motors = MotorSettings::read(&mut t, s.motors)?;
            t.finish()?;
        }
        if let Some(mut t) = r.table("closure")? {
            s.baumgarte.alpha = t.f64_or("alpha", s.baumgarte.alpha)?;
            s.baumgarte.beta = t.f64_or("beta", s.baumgarte.beta)?;
            t.finish()?;
        }
        let listed = if n_given.is_some() {
            None
        } else {
            r.tables("agents")?
        };
        if let Some(list) = listed {
            let defaults = s.agents.clone();
            let carrier =
                crate::base_path::Carrier::of(&s.reference.position, &s.reference.heading);
            let mut agents = Vec::with_capacity(list.len());
            for (i, mut t) in list.into_iter().enumerate() {
                let d = defaults.get(i).cloned().unwrap_or(AgentSpec {
                    params: WmmParams::default(),
                    model: WmmParams::default(),
                    grasp: Vec2::zeros(),
                    base_path: BasePathSpec::Derived {
                        offset: Vec2::zeros(),
                    },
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
                let grasp = vec2(t.array_or("grasp", arr2(&d.grasp), false)?);
                // an agent beyond the preset's: its base EXTRA_AGENT_REACH m outside its grasp,
                // away from the payload's centre (as in the formations)
                let base_default = if i < defaults.len() {
                    d.base_path
                } else {
                    let n = grasp.norm();
                    BasePathSpec::Derived {
                        offset: if n > 0.0 {
                            grasp * ((n + EXTRA_AGENT_REACH) / n)
                        } else {
                            Vec2::new(-EXTRA_AGENT_REACH, 0.0)
                        },
                    }
                };
                let a = AgentSpec {
                    params,
                    model,
                    grasp,
                    base_path: read_base_path(&mut t, &base_default, &carrier)?,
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
        s.plant = read_plant(&mut r, s.plant)?;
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
                let t = Value::table().with("grasp", arr2(&a.grasp));
                let mut t = match a.base_path {
                    BasePathSpec::Derived { offset } => t
                        .with("base_path", "derived")
                        .with("base_offset", arr2(&offset)),
                    BasePathSpec::Line { start, velocity } => t
                        .with("base_path", "line")
                        .with("base_start", arr2(&start))
                        .with("base_velocity", arr2(&velocity)),
                };
                t = t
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
        let g = &self.agent_gains;
        let set_point: (&str, Value) = match self.squeeze {
            Some(sq) => ("squeeze", sq.into()),
            None => ("internal_force", self.internal_force.clone().into()),
        };
        let root = Value::table().with("name", self.name.as_str());
        let root = if self.obstacles.is_empty() {
            root
        } else {
            root.with(
                "obstacles",
                super::obstacle_keys::write_obstacles(&self.obstacles),
            )
        };
        let root = match &self.formation_scale {
            None => root,
            Some(f) => root.with(
                "formation_scale",
                Value::List(
                    f.knots()
                        .iter()
                        .map(|(t, s)| Value::from([*t, *s]))
                        .collect(),
                ),
            ),
        };
        let v = self
            .run
            .write(root, SettingsKeys::All)
            .with(
                "payload",
                Value::table()
                    .with("mass", self.payload.mass)
                    .with("inertia", self.payload.inertia)
                    .with("estimated_mass", self.payload_estimate.mass)
                    .with("estimated_inertia", self.payload_estimate.inertia)
                    .with("initial_offset", arr3(&self.initial_payload_offset))
                    .with("mass_bounds", self.adaptation.mass_bounds)
                    .with("inertia_bounds", self.adaptation.inertia_bounds),
            )
            .with(
                "reference",
                super::reference_keys::reference_value(&self.reference),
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
                    .with("adaptation", self.adaptation.law.name())
                    .with("adaptation_gain", self.adaptation.gain)
                    .with(set_point.0, set_point.1),
            )
            .with(
                "closure",
                Value::table()
                    .with("alpha", self.baumgarte.alpha)
                    .with("beta", self.baumgarte.beta),
            )
            .with("agents", agents)
            .with("sensors", self.sensors.write())
            .with("motors", self.motors.write())
            .with_plant(&self.plant);
        super::obstacle_keys::append_avoidance(v, &self.avoidance)
    }
}

/// Reads the root key `plant` and the `[rapier]` table over `base`. A `[rapier]` table with
/// `plant = "analytic"` is an error (it would be silently unused).
fn read_plant(r: &mut TableReader<'_>, base: PlantChoice) -> Result<PlantChoice> {
    let name = r.text_or("plant", base.name())?;
    let mut settings = base.rapier_settings();
    let table = r.table("rapier")?;
    let given = table.is_some();
    if let Some(mut t) = table {
        settings.friction = t.f64_or("friction", settings.friction)?;
        settings.substeps = t.usize_or(
            "substeps",
            settings.substeps,
            &format!("an integer from 1 to {MAX_SUBSTEPS}"),
        )?;
        settings.iterations = t.usize_or(
            "iterations",
            settings.iterations,
            &format!("an integer from 1 to {MAX_ITERATIONS}"),
        )?;
        t.finish()?;
    }
    let plant = match name.as_str() {
        "analytic" if given => {
            return Err(Error::Config {
                key: "rapier".into(),
                message: "a [rapier] table needs plant = \"rapier\"".into(),
            })
        }
        "analytic" => PlantChoice::Analytic,
        "rapier" => PlantChoice::Rapier(settings),
        other => {
            return Err(Error::Config {
                key: "plant".into(),
                message: format!("unknown plant `{other}`; known: analytic, rapier"),
            })
        }
    };
    plant.validate()?;
    Ok(plant)
}

/// Writing the plant's keys: `plant`, and the `[rapier]` table for the rapier plant.
trait WithPlant {
    fn with_plant(self, p: &PlantChoice) -> Self;
}

impl WithPlant for Value {
    fn with_plant(self, p: &PlantChoice) -> Value {
        let v = self.with("plant", p.name());
        match p {
            PlantChoice::Analytic => v,
            PlantChoice::Rapier(s) => v.with(
                "rapier",
                Value::table()
                    .with("friction", s.friction)
                    .with("substeps", s.substeps)
                    .with("iterations", s.iterations),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(v: Value) -> Result<Scenario> {
        Scenario::from_value(&v)
    }

    #[test]
    fn formation_takes_a_number_of_agents_and_other_presets_refuse_it() {
        let formation = |n: f64| Value::table().with("preset", "formation").with("agents", n);
        let s = read(formation(5.0)).unwrap();
        assert_eq!(s, Scenario::formation(5).unwrap());
        // a list of tables still edits the preset's agents
        let two = read(Value::table().with("preset", "formation")).unwrap();
        assert_eq!(two, Scenario::formation(2).unwrap());
        assert!(matches!(
            read(formation(1.0)),
            Err(Error::TooFewAgents { got: 1 })
        ));
        for bad in [2.5, -3.0, 20_000.0] {
            match read(formation(bad)) {
                Err(Error::Config { key, .. }) => assert_eq!(key, "agents", "{bad}"),
                other => panic!("{bad}: {other:?}"),
            }
        }
        match read(Value::table().with("preset", "case2").with("agents", 3.0)) {
            Err(Error::Config { key, message }) => {
                assert_eq!(key, "agents");
                assert!(
                    message.contains("(preset \"case2\" takes a list"),
                    "{message}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_number_of_agents_on_a_resolved_formation_says_why_it_cannot_be_and_what_to_do() {
        // a resolved formation names no preset; `agents = 4` over it once said "preset
        // \"case1\" takes a list of agent tables", naming a preset nobody gave
        let resolved = Scenario::formation(3).unwrap().to_value();
        assert!(resolved.get("preset").is_none());
        let Value::Table(mut entries) = resolved else {
            panic!("a scenario is a table")
        };
        for (k, v) in entries.iter_mut() {
            if k == "agents" {
                *v = Value::Number(4.0);
            }
        }
        match read(Value::Table(entries)) {
            Err(Error::Config { key, message }) => {
                assert_eq!(key, "agents");
                assert!(
                    message.contains("names no preset")
                        && message.contains("preset = \"formation\" and agents = N")
                        && message.contains("nhwmm.formation(N)")
                        && !message.contains("case1"),
                    "{message}"
                );
            }
            other => panic!("{other:?}"),
        }
    }
}
