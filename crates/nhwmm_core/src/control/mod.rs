//! Controllers. They read sensors and commands only ([`crate::signals`]), never the plant: nothing
//! here imports `crate::plant`.

pub mod agent;
pub mod base_tracking;
pub mod cooperative;
pub mod impedance;
pub mod operational_space;
pub mod payload;
pub mod prioritized;
pub mod projected;

/// Defined in [`crate::signals`]; re-exported here for compatibility.
pub use crate::signals::{AgentCommand, PointReference, Sensors};
pub use agent::{AgentController, AgentGains, ControlOutput, ForceFeedforward};
pub use base_tracking::{BaseGains, NullSpaceMode};
pub use cooperative::{CooperativeAgent, CooperativeOutput, SharedPlan};
pub use impedance::ImpedanceGains;
pub use operational_space::{damped_inverse, OperationalSpace};
pub use payload::{PayloadGains, PayloadReference, PoseReference};
