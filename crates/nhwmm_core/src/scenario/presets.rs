//! The preset scenarios: the paper's two case studies and N-agent formations, and the dispatch
//! by name that scenario files (`preset = "..."`) and the Python bindings share.

use super::{AgentSpec, BasePathSpec, Scenario, MAX_FORMATION_AGENTS};
use crate::control::{Adaptation, AdaptationLaw, AgentGains, PayloadGains, PayloadReference};
use crate::error::{Error, Result};
use crate::math::{unit, Vec2, Vec3};
use crate::model::WmmParams;
use crate::payload::PayloadInertia;
use crate::plant::Baumgarte;
use crate::reference::LineSine;
use crate::sim::settings::{MotorSettings, RunSettings, SensorSettings};

/// Length of the paper's payload, m (Table 1).
pub const PAPER_PAYLOAD_LENGTH: f64 = 0.4;

/// The names [`Scenario::preset`] knows.
pub const PRESETS: [&str; 4] = ["case1", "case2", "case2_adaptive", "formation"];

impl Scenario {
    /// The preset `name`: "case1", "case2", "case2_adaptive" or "formation" (of `n_agents` agents; the cases ignore
    /// it). An unknown name is a [`Error::Config`] on the key `preset`.
    pub fn preset(name: &str, n_agents: usize) -> Result<Self> {
        match name {
            "case1" => Ok(Scenario::paper_case1()),
            "case2" => Ok(Scenario::paper_case2()),
            "case2_adaptive" => Ok(Scenario::paper_case2_adaptive()),
            "formation" => Scenario::formation(n_agents),
            other => Err(Error::Config {
                key: "preset".into(),
                message: format!("unknown preset `{other}`; known: {}", PRESETS.join(", ")),
            }),
        }
    }

    /// Case study I of the paper: two agents side by side carrying a 0.4 m, 2 kg bar across the
    /// direction of travel, the reference `[0.5 + 0.1 t, 0.25 sin(0.2 pi t)]`, exact payload model.
    pub fn paper_case1() -> Self {
        let l = PAPER_PAYLOAD_LENGTH;
        let payload = PayloadInertia::bar(2.0, l);
        let reference = PayloadReference::paper();
        let origin = LineSine::paper().origin;
        // the paper's r_base = [0.1 t, +-(0.3 + l/2)], derived from the reference's line
        let agent = |side: f64| AgentSpec {
            params: WmmParams::default(),
            model: WmmParams::default(),
            grasp: Vec2::new(0.0, side * l / 2.0),
            base_path: BasePathSpec::Derived {
                offset: Vec2::new(0.0, side * (0.3 + l / 2.0)) - origin,
            },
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
            adaptation: Adaptation::default(),
            agent_gains: AgentGains::default(),
            internal_force: vec![-5.0],
            squeeze: None,
            baumgarte: Baumgarte::default(),
            agents: vec![agent(1.0), agent(-1.0)],
            obstacles: Vec::new(),
            avoidance: super::AvoidanceSpec::default(),
            formation_scale: None,
            sensors: SensorSettings::default(),
            motors: MotorSettings::default(),
            plant: crate::plant::PlantChoice::Analytic,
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

    /// Case study II with adaptation on (`control.adaptation = "desired_compensation"`):
    /// each agent starts from the wrong 1.5 kg and estimates the mass and the yaw inertia online
    /// from its own payload estimate (default gains and bounds of [`Adaptation`]).
    pub fn paper_case2_adaptive() -> Self {
        let mut s = Self::paper_case2();
        s.name = "case2_adaptive".into();
        s.adaptation.law = AdaptationLaw::DesiredCompensation;
        s
    }

    /// `n` agents spread evenly around a disc payload (1 kg per agent), bases `reach` m outside
    /// the grasp circle, all following the paper's reference. The disc grows with `n` so that
    /// neighbouring bases are at least 0.6 m apart along their circle (radius
    /// `max(0.6 n / 2 pi, 0.85)` m); the straight distance between neighbours is at least
    /// 0.588 m (at n = 9). `n` is 2 ([`Error::TooFewAgents`]) to
    /// [`MAX_FORMATION_AGENTS`] ([`Error::Config`] naming `agents`, before anything is built).
    pub fn formation(n: usize) -> Result<Self> {
        if n < 2 {
            return Err(Error::TooFewAgents { got: n });
        }
        // before anything of size n is built (2^31 agents would ask for 800 GB)
        if n > MAX_FORMATION_AGENTS {
            return Err(super::convert::too_many_agents(n));
        }
        let reach = 0.55;
        let spacing = 0.6;
        let radius = (spacing * n as f64 / std::f64::consts::TAU - reach).max(0.3);
        let payload = PayloadInertia::disc(n as f64, radius);
        let agents = (0..n)
            .map(|i| {
                let dir =
                    unit(std::f64::consts::TAU * i as f64 / n as f64 + std::f64::consts::FRAC_PI_2);
                let grasp = dir * radius;
                AgentSpec {
                    params: WmmParams::default(),
                    model: WmmParams::default(),
                    grasp,
                    base_path: BasePathSpec::Derived {
                        offset: dir * (radius + reach),
                    },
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
}
