//! The payload and its grasp description.

pub mod body;
pub mod grasp;

pub use body::PayloadInertia;
pub use grasp::{grasp_map, Member, VirtualLinkage};

#[cfg(test)]
mod tests;
