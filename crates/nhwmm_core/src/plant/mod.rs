//! Plants: the simulated physics.

pub mod collective;
pub mod integrator;

pub use collective::{AgentSensors, Baumgarte, Collective, Workspace, AGENT_STATE, PAYLOAD_STATE};
pub use integrator::Rk4;

#[cfg(test)]
mod tests;
