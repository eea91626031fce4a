//! Plants: the simulated physics.

pub mod integrator;

pub use integrator::Rk4;
