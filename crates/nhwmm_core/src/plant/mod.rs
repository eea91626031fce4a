//! Plants: the simulated physics. They fill the sensor readings of [`crate::signals`] and never
//! import the controllers (`crate::control`).

pub mod collective;
pub mod integrator;

/// Defined in [`crate::signals`]; re-exported here for compatibility.
pub use crate::signals::AgentSensors;
pub use collective::{Baumgarte, Collective, Workspace, AGENT_STATE, PAYLOAD_STATE};
pub use integrator::Rk4;

#[cfg(test)]
mod tests;
