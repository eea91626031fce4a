//! Scenarios: everything that defines one simulation of the collective, the paper's two case
//! studies and N-agent formations, read from and written to a [`Value`](crate::config::Value)
//! tree (TOML files and Python dicts), and turned into a ready-to-run [`Setup`].
//!
//! The data types are here; `presets.rs` holds the paper's cases and the formations,
//! `validate.rs` the checks, `build.rs` the plant, controllers and initial state, `convert.rs`
//! the Value tree both ways.

mod build;
mod convert;
mod obstacle_keys;
mod passage;
mod presets;
mod reach;
mod reference_keys;
mod validate;

pub use convert::{agent_gains_from_value, MAX_FORMATION_AGENTS};
pub(crate) use convert::{arr2, read_agent_gains, read_line_sine, read_params, vec2};
pub use obstacle_keys::plan_from_value;
pub use presets::{PAPER_PAYLOAD_LENGTH, PRESETS};
pub use reach::{
    ReachReport, ARM_SINE_WARNING, CUSP_MIN_SPEED, REACH_CHECK_MAX_SAMPLES, REACH_CHECK_STEP,
    REACH_MARGIN,
};
pub use reference_keys::MAX_WAYPOINTS;
pub(crate) use validate::prefix;

use crate::control::{
    Adaptation, AgentGains, AvoidanceSettings, CooperativeAgent, PayloadGains, PayloadReference,
    SharedPlan,
};
use crate::formation_shape::FormationScale;
use crate::math::{Vec2, Vec3};
use crate::model::WmmParams;
use crate::obstacles::Obstacle;
use crate::payload::PayloadInertia;
use crate::plant::{Baumgarte, Collective, PlantChoice};
use crate::sim::settings::{MotorSettings, RunSettings, SensorSettings};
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
    /// The desired path of the look-ahead point P_a (`base_path`, `base_offset` or
    /// `base_start`, `base_velocity`).
    pub base_path: BasePathSpec,
    /// Actual minus desired look-ahead point at t = 0, m.
    pub initial_base_offset: Vec2,
    /// Base heading at t = 0, rad (default: the direction the base path starts in,
    /// [`crate::base_path::BasePath::initial_heading`]).
    pub initial_heading: Option<f64>,
    /// Arm branch at t = 0: +1 or -1 (sign of theta_2).
    pub elbow: f64,
}

/// How an agent's base path is given: `agents[i].base_path`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BasePathSpec {
    /// `"derived"` (the default): the payload's carrier with the look-ahead point at `offset`
    /// (`base_offset`: look-ahead point minus payload centre in the payload frame, m); see
    /// [`crate::base_path`].
    Derived { offset: Vec2 },
    /// `"line"`: `start + velocity t` (`base_start`, m; `base_velocity`, m/s).
    Line { start: Vec2, velocity: Vec2 },
}

/// A complete simulation scenario. Defaults: `docs/parameters.md`.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    /// `dt`, `duration`, `record_every`, `divergence_limit`, `closure_limit`, `record_limit`,
    /// `kernel`, `threads`.
    pub run: RunSettings,
    /// The true payload.
    pub payload: PayloadInertia,
    /// What the controllers believe (eq. 8's M_o).
    pub payload_estimate: PayloadInertia,
    /// Initial payload pose minus the reference pose at t = 0, `[m, m, rad]`.
    pub initial_payload_offset: Vec3,
    pub reference: PayloadReference,
    pub payload_gains: PayloadGains,
    /// `control.adaptation`, `control.adaptation_gain`, `payload.mass_bounds`,
    /// `payload.inertia_bounds`: the online estimate of M^_o (off by default).
    pub adaptation: Adaptation,
    pub agent_gains: AgentGains,
    /// F_int^d, one tension per virtual member (2N - 3), N; negative squeezes. Used when
    /// `squeeze` is `None`.
    pub internal_force: Vec<f64>,
    /// `control.squeeze`: the force each agent presses toward the grasp centroid, N (positive
    /// inward), converted to member tensions by [`crate::payload::VirtualLinkage::squeeze_tensions`]. When set,
    /// `internal_force` is not used. Default: `None` for the paper's cases, 5 for formations.
    pub squeeze: Option<f64>,
    pub baumgarte: Baumgarte,
    pub agents: Vec<AgentSpec>,
    /// `[sensors]`: noise, bias and sample period of the agents' sensors (off by default).
    pub sensors: SensorSettings,
    /// `[motors]`: the motors' torque limits (none by default).
    pub motors: MotorSettings,
    /// Which plant runs the scenario (`plant = "analytic" | "rapier"`, the `[rapier]` table).
    /// Default: the analytic closed chain.
    pub plant: PlantChoice,
    /// `obstacles`: circles and convex polygons, fixed or moving (default: none).
    pub obstacles: Vec<Obstacle>,
    /// `control.avoidance` and its settings (default: off).
    pub avoidance: AvoidanceSpec,
    /// `formation_scale`: the formation's shape change along the run (default: none).
    pub formation_scale: Option<FormationScale>,
}

/// Collision avoidance of the bases (`docs/avoidance.md`): the `control` keys `avoidance`,
/// `safety_distance`, `footprint_radius`, `sensing_range`, `avoidance_kp`, `avoidance_kv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvoidanceSpec {
    /// `control.avoidance = "on"`: each base task gets the barrier term. Default off (the run
    /// is then bitwise the run without it; obstacles are still measured and recorded).
    pub enabled: bool,
    pub settings: AvoidanceSettings,
    /// How far beyond its footprint an agent senses obstacles and other bases, m. Default 2.
    pub sensing_range: f64,
}

impl Default for AvoidanceSpec {
    fn default() -> Self {
        AvoidanceSpec {
            enabled: false,
            settings: AvoidanceSettings::default(),
            sensing_range: 2.0,
        }
    }
}

impl Scenario {
    /// Number of simulation steps.
    pub fn steps(&self) -> usize {
        self.run.steps()
    }
}

/// A scenario made ready to run: what [`crate::sim::Simulation::new`] turns into the
/// closed-chain plant and the cooperative controllers.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The physical collective (the plant's description).
    pub collective: Collective,
    /// Each agent's decentralized controller.
    pub agents: Vec<CooperativeAgent>,
    /// What every agent knows before the run.
    pub plan: Arc<SharedPlan>,
    /// Initial state (layout: [`crate::plant::StateLayout`]).
    pub x0: Vec<f64>,
    /// The run settings, validated.
    pub run: RunSettings,
    /// The obstacles and the sensing settings, when the scenario has obstacles or avoidance on
    /// (the run builds its proximity sensors from them, `sim/surroundings.rs`).
    pub surroundings: Option<(Vec<Obstacle>, AvoidanceSpec)>,
    /// The sensors' and motors' settings, validated.
    pub sensors: SensorSettings,
    pub motors: MotorSettings,
}
