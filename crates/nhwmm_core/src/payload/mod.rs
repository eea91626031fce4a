//! The payload and its grasp description.

pub mod body;
pub mod grasp;
pub mod linkage;

pub use body::PayloadInertia;
pub use grasp::{grasp_map, Member, VirtualLinkage};
pub use linkage::{select_members, Topology, MIN_BRACING_SINE, MIN_GRASP_SEPARATION};

#[cfg(test)]
mod tests;
