//! # nhwmm_core
//!
//! Dynamics and decentralized control of a collective of nonholonomic wheeled mobile
//! manipulators (NH-WMMs) carrying one common payload, after "Decentralized dynamic control of a
//! nonholonomic mobile manipulator collective: a simulation study" (ASME DSCC 2008).
//!
//! | symbol | meaning | here |
//! |---|---|---|
//! | `q` | 7 generalized coordinates `[x, y, phi, theta_R, theta_L, theta_1, theta_2]` | [`math::Q`] |
//! | `nu` | 4 reduced velocities `[thetadot_R, thetadot_L, thetadot_1, thetadot_2]` | [`math::Nu`] |
//! | `A(q)` | Pfaffian constraints, eq. (10) | [`model::pfaffian`] |
//! | `S(q)` | null-space basis, `qdot = S nu` | [`model::null_space_basis`] |
//! | `M, V` | mass matrix and Coriolis/centrifugal forces, eq. (11) | [`model::mass_matrix`], [`model::bias_forces`] |
//! | `M~, h~` | `S^T M S`, `S^T (M Sdot nu + V)`, eq. (13) | [`model::reduced_terms`] |
//! | `J` | end-effector Jacobian in `nu` | [`model::end_effector`] |
//! | `Phi` | wheel rates to look-ahead point velocity, eq. (17) | [`model::lookahead_jacobian`] |
//! | `Lambda, Jbar, N` | operational-space inertia, dynamically consistent inverse, null-space projector | [`control::operational_space`] |
//! | `G, G^-1` | grasp description matrix and its inverse, eqs. (4)-(7) | [`payload::grasp`] |
//!
//! Model constant, workspace mutable, algorithms as functions: `&WmmParams` describes a robot,
//! free functions compute its quantities.

// `!(x > 0.0)` is how this crate rejects NaN together with non-positive values: keep it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod base_path;
pub mod config;
pub mod control;
pub mod error;
pub mod formation_shape;
pub mod lanes;
pub mod math;
pub mod memory;
pub mod model;
pub mod obstacles;
pub mod parallel;
pub mod payload;
pub mod planner;
pub mod plant;
pub mod record;
pub mod reference;
pub mod scenario;
pub mod signals;
pub mod sim;
pub mod trajectory;

#[cfg(test)]
mod testutil;

pub use error::{Error, Result};

/// The version of nhwmm (the workspace's), written into every result's metadata
/// (`nhwmm_version`) so a saved result says which code produced it.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
pub use model::WmmParams;
