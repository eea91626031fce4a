//! One NH-WMM: parameters, kinematics, constraints, dynamics.

pub mod constraints;
pub mod dynamics;
pub mod kinematics;
pub mod params;

pub use constraints::{null_space_basis, null_space_basis_dot, pfaffian, UnicycleMap};
pub use dynamics::{
    bias_forces, ee_jacobian, forward_dynamics, kinetic_energy, mass_matrix, reduced_bias,
    reduced_mass_matrix, reduced_terms, ReducedTerms,
};
pub use kinematics::{
    arm_inverse_kinematics, arm_joints, end_effector, lookahead_jacobian, lookahead_point,
    wrap_angle, PointKinematics,
};
pub use params::{WmmParams, PARAM_NAMES};

#[cfg(test)]
mod tests;
