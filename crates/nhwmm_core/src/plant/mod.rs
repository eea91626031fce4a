//! Plants: the simulated physics, behind one interface ([`Plant`]) that the simulation loop
//! drives. `collective.rs` holds the closed chain's equations, `closed_chain.rs` makes them a
//! plant, `free.rs` is one agent without payload, `layout.rs` the flat state of both.

pub mod closed_chain;
pub mod collective;
pub mod free;
pub mod integrator;
pub mod interface;
pub mod layout;

pub use closed_chain::ClosedChain;
pub use collective::{AgentSensors, Baumgarte, Collective, Workspace};
pub use free::FreeAgent;
pub use integrator::Rk4;
pub use interface::{AgentTruth, PayloadTruth, Plant};
pub use layout::{StateLayout, AGENT_STATE, PAYLOAD_STATE};

#[cfg(test)]
mod tests;
