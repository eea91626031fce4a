//! Desired paths of the bases' look-ahead points `P_a` (the `r_base` of eqs. 16-19).
//!
//! A base path is either a straight line given by the user ([`BasePath::Line`], the paper's
//! `r_base = r_0 + v t`) or **derived** from the payload's reference ([`BasePath::Carried`]):
//! the payload's *carrier* `(p_c(t), psi_c(t))` ([`Carrier`]) with the agent's nominal offset
//! `o_i` fixed in the carried frame,
//!
//! ```text
//! P_i(t)   = p_c + R(psi_c) o_i
//! P_i'(t)  = v_c + psi_c' perp(R o_i)
//! P_i''(t) = a_c + psi_c'' perp(R o_i) - psi_c'^2 R o_i
//! ```
//!
//! Grasps are fixed in the payload frame, so keeping the offset fixed in the same frame keeps
//! every arm's grasp vector `R (rho_i - o_i)` constant along any carrier motion: the arms absorb
//! only what the carrier leaves out (the paper's sinusoid about a line). The carrier is
//! [`Path::carrier`] (the line of a `line_sine`, else the path itself) with the reference's
//! heading evaluated on it (so a tangent heading of a `line_sine` is the line's direction).

use crate::math::{perp, Rot2, Vec2};
use crate::reference::LineSine;
use crate::signals::PointReference;
use crate::trajectory::{Heading, Path};
use std::sync::Arc;

/// Speed below which a base path counts as at rest (its direction undefined), m/s.
pub const REST_SPEED: f64 = 1e-9;

/// The part of the payload's reference the bases follow: the carrier path and the reference's
/// heading on it.
#[derive(Debug, Clone, PartialEq)]
pub struct Carrier {
    pub path: Path,
    pub heading: Heading,
}

impl Carrier {
    /// The carrier of the payload reference `(position, heading)`.
    pub fn of(position: &Path, heading: &Heading) -> Self {
        Carrier {
            path: position.carrier(),
            heading: heading.clone(),
        }
    }

    /// Carrier position, velocity, acceleration and `[psi_c, psi_c', psi_c'']` at `t` (no
    /// allocation).
    #[inline]
    pub fn at(&self, t: f64) -> (PointReference, [f64; 3]) {
        (self.path.at(t), self.heading.at(&self.path, t))
    }
}

/// The desired path of one agent's look-ahead point.
#[derive(Debug, Clone, PartialEq)]
pub enum BasePath {
    /// `start + velocity t` (also what a derived path is when its carrier is a line at constant
    /// speed and constant heading: the same numbers as the paper's straight base paths).
    Line(LineSine),
    /// `p_c + R(psi_c) offset`, the carrier shared by all agents.
    Carried { carrier: Arc<Carrier>, offset: Vec2 },
}

impl BasePath {
    /// The derived path of the agent at `offset` (payload frame, m) from the carrier: a
    /// [`BasePath::Line`] when the carrier is a straight line at constant speed with a constant
    /// heading, else [`BasePath::Carried`].
    pub fn derived(carrier: &Arc<Carrier>, offset: Vec2) -> Self {
        match (
            carrier.path.as_line(),
            carrier.heading.constant_on(&carrier.path),
        ) {
            (Some((origin, velocity)), Some(psi)) => BasePath::Line(LineSine::line(
                origin + Rot2::new(psi).apply(offset),
                velocity,
            )),
            _ => BasePath::Carried {
                carrier: carrier.clone(),
                offset,
            },
        }
    }

    /// Position, velocity and acceleration of `P_i` at `t` (no allocation).
    #[inline]
    pub fn at(&self, t: f64) -> PointReference {
        match self {
            BasePath::Line(l) => l.at(t),
            BasePath::Carried { carrier, offset } => {
                let (c, [psi, w, wd]) = carrier.at(t);
                let r = Rot2::new(psi).apply(*offset);
                PointReference {
                    position: c.position + r,
                    velocity: c.velocity + perp(r) * w,
                    acceleration: c.acceleration + perp(r) * wd - r * (w * w),
                }
            }
        }
    }

    /// The direction the base starts in, rad: that of `P_i'(0)`; where the path starts at rest,
    /// that of `P_i''(0)` (the limit of the direction of motion), else that of the first motion
    /// found at steps of `step` up to `horizon`; 0 for a path that never moves.
    pub fn initial_heading(&self, horizon: f64, step: f64) -> f64 {
        let p = self.at(0.0);
        let dir = |v: Vec2| v.y.atan2(v.x);
        if let BasePath::Line(l) = self {
            // the straight line's direction (exactly the paper's base heading)
            return if l.velocity.norm() > 0.0 {
                dir(l.velocity)
            } else {
                0.0
            };
        }
        if p.velocity.norm() > REST_SPEED {
            return dir(p.velocity);
        }
        if p.acceleration.norm() > REST_SPEED {
            return dir(p.acceleration);
        }
        let n = if step > 0.0 && horizon.is_finite() {
            (horizon / step).ceil().min(1e7) as usize
        } else {
            0
        };
        (1..=n)
            .map(|k| self.at(k as f64 * step).velocity)
            .find(|v| v.norm() > REST_SPEED)
            .map_or(0.0, dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::CircularArc;

    fn fd_check(b: &BasePath, t: f64) {
        let h = 1e-5;
        let (m, p, c) = (b.at(t - h), b.at(t + h), b.at(t));
        let v = (p.position - m.position) / (2.0 * h);
        let a = (p.velocity - m.velocity) / (2.0 * h);
        // central differences: error ~ h^2 |jerk| (measured below 1e-9)
        assert!((v - c.velocity).norm() < 1e-7, "{v} vs {}", c.velocity);
        assert!(
            (a - c.acceleration).norm() < 1e-7,
            "{a} vs {}",
            c.acceleration
        );
    }

    #[test]
    fn carried_path_derivatives_match_finite_differences() {
        let arc = Path::Arc(CircularArc {
            center: Vec2::new(0.3, -0.2),
            radius: 1.5,
            start_angle: 0.4,
            angular_speed: 0.2,
        });
        for heading in [
            Heading::Tangent { offset: 0.3 },
            Heading::Rate {
                heading: 0.1,
                rate: -0.4,
            },
        ] {
            let c = Arc::new(Carrier::of(&arc, &heading));
            let b = BasePath::derived(&c, Vec2::new(0.4, -0.7));
            assert!(matches!(b, BasePath::Carried { .. }));
            for t in [0.0, 0.7, 3.1] {
                fd_check(&b, t);
            }
        }
    }

    #[test]
    fn offset_is_fixed_in_the_carried_frame() {
        // the grasp vector rho - o in the payload frame stays constant along the carrier
        let arc = Path::Arc(CircularArc {
            center: Vec2::zeros(),
            radius: 2.0,
            start_angle: 0.0,
            angular_speed: 0.1,
        });
        let heading = Heading::Tangent { offset: 0.0 };
        let c = Arc::new(Carrier::of(&arc, &heading));
        let o = Vec2::new(0.0, 0.85);
        let b = BasePath::derived(&c, o);
        for t in [0.0, 2.0, 9.0] {
            let (p, [psi, ..]) = c.at(t);
            let rel = Rot2::new(psi).apply_inverse(b.at(t).position - p.position);
            assert!((rel - o).norm() < 1e-12, "{rel}");
        }
    }

    #[test]
    fn a_line_sine_carrier_is_its_line_and_gives_the_papers_straight_base_path() {
        let r = LineSine::paper();
        let c = Arc::new(Carrier::of(
            &Path::LineSine(r),
            &Heading::Rate {
                heading: 0.0,
                rate: 0.0,
            },
        ));
        let o = Vec2::new(-0.5, 0.5);
        let b = BasePath::derived(&c, o);
        // bitwise the paper's r_base = [0.1 t, 0.3 + l/2]
        assert_eq!(
            b,
            BasePath::Line(LineSine::line(Vec2::new(0.0, 0.5), r.velocity))
        );
        assert_eq!(b.initial_heading(20.0, 0.01), 0.0);
    }

    #[test]
    fn a_path_starting_at_rest_starts_in_the_direction_of_its_acceleration() {
        // an in-place turn: heading psi = t^2 / 2 (rate 0 at t = 0)
        let still = Path::LineSine(LineSine::line(Vec2::new(1.0, 1.0), Vec2::zeros()));
        let t = [0.0, 1.0, 2.0, 3.0];
        let psi: Vec<f64> = t.iter().map(|t| t * t / 2.0).collect();
        let heading = Heading::Sampled(crate::trajectory::CubicSpline::new(
            &t,
            &psi,
            crate::trajectory::EndCondition::Clamped(0.0, 3.0),
        ));
        let c = Arc::new(Carrier::of(&still, &heading));
        let b = BasePath::derived(&c, Vec2::new(1.0, 0.0));
        assert!(b.at(0.0).velocity.norm() < 1e-12);
        // P'' = psi'' perp(o) = (0, 1): heading pi/2, counter-clockwise about the payload (a
        // spline's second derivative at its first knot is its straight continuation's, zero, so
        // the first motion is found at t = 0.01 s, psi = 5e-5 rad later: 5e-5 off)
        let h = b.initial_heading(3.0, 0.01);
        assert!((h - std::f64::consts::FRAC_PI_2).abs() < 1e-4, "{h}");
    }
}
