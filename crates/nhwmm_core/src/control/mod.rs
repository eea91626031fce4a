//! Controllers. They read sensors and commands only, never the plant.

pub mod agent;
pub mod base_tracking;
pub mod cooperative;
pub mod impedance;
pub mod operational_space;
pub mod payload;

pub use agent::{
    AgentCommand, AgentController, AgentGains, ControlOutput, ForceFeedforward, Sensors,
};
pub use base_tracking::{BaseGains, NullSpaceMode};
pub use cooperative::{CooperativeAgent, CooperativeOutput, SharedPlan};
pub use impedance::{ImpedanceGains, PointReference};
pub use operational_space::{damped_inverse, OperationalSpace};
pub use payload::{PayloadGains, PayloadReference, PoseReference};
