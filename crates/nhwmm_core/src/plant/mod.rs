//! Plants: the simulated physics, behind one interface ([`Plant`]) that the simulation loop
//! drives. `collective.rs` holds the closed chain's equations, `closed_chain.rs` makes them a
//! plant, `free.rs` is one agent without payload, `layout.rs` the flat state of both, `rapier/` the second plant (a multibody contact model on
//! the rapier engine, behind the `rapier` cargo feature). They fill
//! the sensor readings of [`crate::signals`] and never import the controllers (`crate::control`).

pub mod batch;
pub mod closed_chain;
pub mod collective;
pub mod free;
pub mod integrator;
pub mod interface;
pub mod layout;
pub mod rapier;

/// Defined in [`crate::signals`]; re-exported here for compatibility.
pub use crate::signals::AgentSensors;
pub use batch::Batch;
pub use closed_chain::ClosedChain;
pub use collective::{Baumgarte, Collective, Workspace};
pub use free::FreeAgent;
pub use integrator::Rk4;
pub use interface::{AgentTruth, PayloadTruth, Plant, PlantView, WheelContacts};
pub use layout::{StateLayout, AGENT_STATE, PAYLOAD_STATE};
#[cfg(feature = "rapier")]
pub use rapier::RapierPlant;
pub use rapier::{PlantChoice, RapierSettings};

#[cfg(test)]
mod tests;
