//! Reference trajectories: a line plus a sinusoid, the shape of the paper's case studies.
//!
//! `r(t) = origin + velocity t + amplitude sin(omega t + phase)` (per axis: `phase = (p_x, p_y)`,
//! the sine of x with `p_x`, of y with `p_y`); the paper's payload reference
//! `r_d = [0.5 + 0.1 t, 0.25 sin(0.2 pi t)]` is `origin = (0.5, 0)`, `velocity = (0.1, 0)`,
//! `amplitude = (0, 0.25)`, `omega = 0.2 pi`.

use crate::error::{check_finite, Error, Result};
use crate::math::Vec2;
use crate::signals::PointReference;

/// `origin + velocity t + amplitude sin(omega t + phase)`, component by component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineSine {
    pub origin: Vec2,
    pub velocity: Vec2,
    pub amplitude: Vec2,
    /// rad/s
    pub omega: f64,
    /// rad, per axis `[x, y]`
    pub phase: Vec2,
}

impl LineSine {
    /// The paper's payload reference, `[0.5 + 0.1 t, 0.25 sin(0.2 pi t)]`.
    pub fn paper() -> Self {
        LineSine {
            origin: Vec2::new(0.5, 0.0),
            velocity: Vec2::new(0.1, 0.0),
            amplitude: Vec2::new(0.0, 0.25),
            omega: 0.2 * std::f64::consts::PI,
            phase: Vec2::zeros(),
        }
    }

    /// A straight line `origin + velocity t`.
    pub fn line(origin: Vec2, velocity: Vec2) -> Self {
        LineSine {
            origin,
            velocity,
            amplitude: Vec2::zeros(),
            omega: 0.0,
            phase: Vec2::zeros(),
        }
    }

    /// The same path shifted by `offset`.
    pub fn shifted(&self, offset: Vec2) -> Self {
        LineSine {
            origin: self.origin + offset,
            ..*self
        }
    }

    /// Checks all values are finite (else `NonFinite` naming `name`) and at most
    /// [`MAX_PARAM_MAGNITUDE`](crate::model::params::MAX_PARAM_MAGNITUDE) = 1e12 in magnitude
    /// (else `InvalidParameter` naming `name.omega`, `name.amplitude` ...: beyond it the
    /// reference's acceleration `amplitude omega^2` overflows at t = 0).
    pub fn validate(&self, name: &str) -> Result<()> {
        check_finite(
            name,
            self.origin
                .iter()
                .chain(self.velocity.iter())
                .chain(self.amplitude.iter())
                .chain(std::iter::once(&self.omega))
                .chain(self.phase.iter()),
        )?;
        let fields: [(&str, &[f64]); 5] = [
            ("origin", self.origin.as_slice()),
            ("velocity", self.velocity.as_slice()),
            ("amplitude", self.amplitude.as_slice()),
            ("omega", std::slice::from_ref(&self.omega)),
            ("phase", self.phase.as_slice()),
        ];
        for (field, values) in fields {
            if let Some(&v) = values
                .iter()
                .find(|v| v.abs() > crate::model::params::MAX_PARAM_MAGNITUDE)
            {
                return Err(Error::InvalidParameter {
                    name: format!("{name}.{field}"),
                    value: v,
                    requirement:
                        "at most 1e12 in magnitude (the reference's products must stay finite)",
                });
            }
        }
        Ok(())
    }

    /// Position, velocity and acceleration at `t`.
    #[inline]
    pub fn at(&self, t: f64) -> PointReference {
        if self.amplitude == Vec2::zeros() {
            return PointReference {
                position: self.origin + self.velocity * t,
                velocity: self.velocity,
                acceleration: Vec2::zeros(),
            };
        }
        let w = self.omega;
        let (s, c) = self.sin_cos(t);
        PointReference {
            position: self.origin + self.velocity * t + self.amplitude.component_mul(&s),
            velocity: self.velocity + self.amplitude.component_mul(&(c * w)),
            acceleration: (-self.amplitude).component_mul(&(s * (w * w))),
        }
    }

    /// `sin` and `cos` of `omega t + phase` per axis (one evaluation when the phases are equal).
    #[inline]
    fn sin_cos(&self, t: f64) -> (Vec2, Vec2) {
        let (sx, cx) = (self.omega * t + self.phase.x).sin_cos();
        let (sy, cy) = if self.phase.y == self.phase.x {
            (sx, cx)
        } else {
            (self.omega * t + self.phase.y).sin_cos()
        };
        (Vec2::new(sx, sy), Vec2::new(cx, cy))
    }

    /// The third derivative at `t`, `-amplitude omega^3 cos(omega t + phase)`.
    pub fn jerk(&self, t: f64) -> Vec2 {
        let w = self.omega;
        let (_, c) = self.sin_cos(t);
        (-self.amplitude).component_mul(&(c * (w * w * w)))
    }
}
