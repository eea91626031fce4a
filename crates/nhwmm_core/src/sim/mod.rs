//! Running simulations: one loop ([`Simulation`], `simulation.rs`) generic over the plant
//! ([`crate::plant::Plant`]) and the controllers ([`Controllers`]), one recording path
//! (`recording.rs`), one settings struct ([`RunSettings`]). One step reads as the pipeline it is:
//! sense -> payload control -> agent control -> plant (forward dynamics with loop closure,
//! integrate) -> record. `collective.rs` and `single.rs` are the two scenario kinds run by it.

pub mod batch;
pub mod collective;
pub mod controllers;
pub mod meta;
pub mod monitor;
mod recording;
pub mod sensing;
pub mod settings;
pub mod simulation;
pub mod single;
pub mod surroundings;

pub use batch::{runs_per_batch, simulate_batch};
pub use collective::{
    record_bytes, simulate, simulate_many, simulate_many_counted, simulate_many_until,
    simulate_monitored,
};
pub use controllers::{AgentOutput, Controllers, Cooperative, FixedReferences, SingleOutput};
pub use meta::{CollectiveMeta, ResultMeta};
pub use monitor::{Monitor, Progress, StopFlag, Throttle, Unmonitored};
pub use settings::RunSettings;
pub use simulation::{Recording, Simulation, RECORD_REMEDY};
pub use single::{simulate_single, simulate_single_monitored, SingleScenario};
pub use surroundings::{Clearance, Surroundings};

use crate::error::Error;
use crate::record::Record;

/// What a run returns: everything recorded, and the error that stopped it early, if any.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub record: Record,
    /// `Some` if the run stopped before its end (divergence, [`Error::Interrupted`]); `record`
    /// holds all up to then.
    pub error: Option<Error>,
    /// Steps completed.
    pub steps: usize,
    /// The kernel build the closed chain's equations ran on (`None` for a plant without them).
    pub kernel: Option<crate::lanes::Kernel>,
}

/// The index of the first non-finite entry of a state or the first above `limit` in magnitude
/// (the caller names it: `StateLayout::name`).
pub(crate) fn check_state(x: &[f64], limit: f64) -> Option<usize> {
    x.iter().position(|v| !(v.abs() <= limit))
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod loop_tests;

#[cfg(test)]
mod avoidance_tests;

#[cfg(test)]
mod adaptation_tests;

#[cfg(test)]
mod batch_tests;
#[cfg(all(test, feature = "rapier"))]
mod rapier_tests;
#[cfg(test)]
mod sensing_tests;
