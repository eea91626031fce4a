//! Controllers. They read sensors and commands only ([`crate::signals`]), never the plant: nothing
//! here imports `crate::plant`.

/// The largest magnitude a controller gain may have (`AgentGains`, `PayloadGains`: k_p, k_v,
/// k_f, k_ap, k_av, K_op, K_ov), the same bound as the model parameters'
/// ([`crate::model::params::MAX_PARAM_MAGNITUDE`]). The defaults are at most 100; a gain of 1e12
/// times a 1 mm error already commands 1e9 m/s^2, a thousand times the default divergence limit (1e6),
/// so a larger gain can only be a typo or an overflow, refused by name instead of reported as a
/// divergence of the state at t = 0.
pub const MAX_GAIN_MAGNITUDE: f64 = crate::model::params::MAX_PARAM_MAGNITUDE;

pub mod agent;
pub mod avoidance;
pub mod base_tracking;
pub mod cooperative;
pub mod impedance;
pub mod operational_space;
pub mod payload;
pub mod payload_estimation;
pub mod prioritized;
pub mod projected;
pub mod side_by_side;

/// Defined in [`crate::signals`]; re-exported here for compatibility.
pub use crate::signals::{AgentCommand, PointReference, Sensors};
pub use agent::{AgentController, AgentGains, ControlOutput, ForceFeedforward};
pub use avoidance::{AvoidanceReport, AvoidanceSettings};
pub use base_tracking::{BaseGains, NullSpaceMode};
pub use cooperative::{Avoidance, CooperativeAgent, CooperativeOutput, SharedPlan};
pub use impedance::ImpedanceGains;
pub use operational_space::{damped_inverse, OperationalSpace};
pub use payload::{PayloadGains, PayloadReference, PoseReference};
pub use payload_estimation::{Adaptation, AdaptationLaw, PayloadEstimator};
