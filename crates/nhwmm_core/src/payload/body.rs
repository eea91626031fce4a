//! The payload: a planar rigid body, eq. (2) restricted to the plane.
//!
//! With pose `x_o = [x, y, psi]` and the planar wrench `F_o = [f_x, f_y, m_z]`,
//! `M_o xdd_o + C_o = F_o` with `M_o = diag(m_o, m_o, I_o)`. In the plane `C_o = 0`: gravity is
//! normal to the plane and `omega x I_o omega` vanishes for a rotation about the normal.

use crate::error::{Error, Result};
use crate::math::{Mat3, Vec3};

/// Mass and yaw inertia of the payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadInertia {
    /// m_o, kg.
    pub mass: f64,
    /// I_o about the CM (the payload reference point), kg m^2.
    pub inertia: f64,
}

impl PayloadInertia {
    /// A slender bar of length `l`: `I = m l^2 / 12`.
    pub fn bar(mass: f64, length: f64) -> Self {
        PayloadInertia {
            mass,
            inertia: mass * length * length / 12.0,
        }
    }

    /// A uniform disc of radius `r`: `I = m r^2 / 2`.
    pub fn disc(mass: f64, radius: f64) -> Self {
        PayloadInertia {
            mass,
            inertia: 0.5 * mass * radius * radius,
        }
    }

    /// Both positive and finite? `what` names the owner ("payload", "payload estimate").
    pub fn validate(&self, what: &str) -> Result<()> {
        for (name, v) in [("mass", self.mass), ("inertia", self.inertia)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidParameter {
                    name: format!("{what}.{name}"),
                    value: v,
                    requirement: "positive and finite",
                });
            }
            if v > crate::model::params::MAX_PARAM_MAGNITUDE {
                return Err(Error::InvalidParameter {
                    name: format!("{what}.{name}"),
                    value: v,
                    requirement: "at most 1e12 (the dynamics' products must stay finite)",
                });
            }
        }
        Ok(())
    }

    /// M_o of eq. (2), planar: `diag(m, m, I)`.
    pub fn mass_matrix(&self) -> Mat3 {
        Mat3::from_diagonal(&Vec3::new(self.mass, self.mass, self.inertia))
    }
}
