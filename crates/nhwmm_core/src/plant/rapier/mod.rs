//! The second plant: the collective as a multibody contact model on the rapier physics engine
//! (`rapier3d-f64`), a plant the controllers were not derived from. `build.rs` makes the world
//! body by body from the same parameters, `sensors.rs` reads nhwmm's quantities from it,
//! `convert.rs` is the one place where rapier's math types meet nalgebra, `settings.rs` the
//! `[rapier]` table. `docs/rapier.md` has the dimensions, the sensors and the definitions of `q`,
//! `closure_residual` and `grasp_force` on this plant.
//!
//! The settings are plain data and always compiled; the plant needs the `rapier` cargo feature
//! (on by default).

pub mod settings;
pub use settings::{PlantChoice, RapierSettings};

#[cfg(feature = "rapier")]
pub mod build;
#[cfg(feature = "rapier")]
pub mod convert;
#[cfg(feature = "rapier")]
mod plant;
#[cfg(feature = "rapier")]
pub mod sensors;

#[cfg(feature = "rapier")]
pub use plant::RapierPlant;

// its tests run scenarios, so they live above the plant: `sim/rapier_tests.rs`
