//! One NH-WMM: parameters, kinematics, constraints, dynamics.

pub mod constraints;
pub mod dynamics;
pub mod kinematics;
pub mod params;

/// Defined in [`crate::math`]; re-exported here for compatibility.
pub use crate::math::wrap_angle;
pub use constraints::{null_space_basis, null_space_basis_dot, pfaffian, UnicycleMap};
pub use dynamics::{
    bias_forces, forward_dynamics, kinetic_energy, mass_matrix, reduced_bias, reduced_mass_matrix,
    reduced_terms, ReducedTerms,
};
pub use kinematics::{
    arm_inverse_kinematics, arm_joints, ee_jacobian, end_effector, link2_heading, link2_yaw_rate,
    lookahead_jacobian, lookahead_point, PointKinematics,
};
pub use params::{WmmParams, PARAM_NAMES};

#[cfg(test)]
mod tests;
