//! What a run's result says about itself besides its signals: the scenario's name and settings,
//! the steps done, the agents' parameters and, for a collective, the virtual linkage and the
//! resolved scenario. Built here once for every front end (the Python bindings only convert).

use crate::config::Value;
use crate::math::Vec2;
use crate::model::WmmParams;

/// The metadata of a run's result.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultMeta {
    /// The scenario's name ("single" for the single-agent run).
    pub name: String,
    /// Control period, s.
    pub dt: f64,
    /// Steps completed.
    pub steps: usize,
    pub record_every: usize,
    /// The true parameters of each agent.
    pub agent_params: Vec<WmmParams>,
    /// What only a collective has.
    pub collective: Option<CollectiveMeta>,
}

/// The collective's part of [`ResultMeta`].
#[derive(Debug, Clone, PartialEq)]
pub struct CollectiveMeta {
    /// rho_i, payload frame, m.
    pub grasps: Vec<Vec2>,
    /// The virtual linkage's members as agent index pairs (empty if it cannot be built).
    pub members: Vec<(usize, usize)>,
    /// cond(E) of the linkage (`None` if it cannot be built).
    pub linkage_condition: Option<f64>,
    /// The smallest bracing sine of the linkage (`None` if it cannot be built).
    pub linkage_min_bracing_sine: Option<f64>,
    /// What the reach check found along the reference (a finished run's; `None` for a run
    /// stopped early, or if the check failed).
    pub reach: Option<crate::scenario::ReachReport>,
    /// The resolved scenario, as [`crate::scenario::Scenario::from_value`] reads it back.
    pub scenario: Value,
    /// The kernel build the plant ran (`"scalar"`, `"sse2"`, `"avx2"`), `None` for a plant
    /// without the closed chain's kernels (rapier).
    pub kernel: Option<&'static str>,
}
