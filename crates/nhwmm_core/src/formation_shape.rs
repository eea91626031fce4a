//! Formations that change shape: a scale `sigma(t)` of every arm's nominal vector, so that the
//! collective narrows (the arms fold, `sigma < 1`) to pass a gap and widens again.
//!
//! The grasps are fixed on the rigid payload, so what can change shape is where the bases are
//! relative to their grasp points. Agent i's desired look-ahead point becomes
//!
//! ```text
//! b_i~(t)   = g_i + sigma (b_i - g_i)
//! b_i~'(t)  = g_i' + sigma' (b_i - g_i) + sigma (b_i' - g_i')
//! b_i~''(t) = g_i'' + sigma'' (b_i - g_i) + 2 sigma' (b_i' - g_i') + sigma (b_i'' - g_i'')
//! ```
//! with `g_i(t)` its desired grasp point (the payload reference at its grasp: the agent's desired
//! end-effector path) and `b_i(t)` its base path (a line, or derived from the payload's path).
//! `sigma(t)` goes through the given knots `(t_k, sigma_k)` with a quintic smoothstep between
//! consecutive knots (C2, at rest at every knot) and holds the end values outside them. The arms'
//! reach is checked before the run (`Scenario::build`): `sigma |b_i - g_i|` must stay inside
//! every arm's reach annulus.

use crate::error::{Error, Result};
use crate::signals::PointReference;

/// The most knots of a scale profile.
pub const MAX_KNOTS: usize = 1000;

/// `sigma(t)`: knots `(t_k, sigma_k)`, `t_k` strictly increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct FormationScale {
    knots: Vec<(f64, f64)>,
}

impl FormationScale {
    /// The profile through `knots`; errors name `{key}`: at least one knot, at most
    /// [`MAX_KNOTS`], finite, times strictly increasing, scales positive.
    pub fn new(knots: Vec<(f64, f64)>, key: &str) -> Result<Self> {
        if knots.is_empty() || knots.len() > MAX_KNOTS {
            return Err(Error::Config {
                key: key.into(),
                message: format!(
                    "expected 1 to {MAX_KNOTS} [t, scale] pairs, got {}",
                    knots.len()
                ),
            });
        }
        for (k, (t, s)) in knots.iter().enumerate() {
            if !(t.is_finite() && s.is_finite() && t.abs() <= 1e12 && *s > 0.0 && *s <= 1e3) {
                return Err(Error::Config {
                    key: format!("{key}[{k}]"),
                    message: "expected a finite time (s) and a scale in (0, 1000]".into(),
                });
            }
            if k > 0 && !(*t > knots[k - 1].0) {
                return Err(Error::Config {
                    key: format!("{key}[{k}]"),
                    message: "times must increase strictly".into(),
                });
            }
        }
        Ok(FormationScale { knots })
    }

    /// The knots.
    pub fn knots(&self) -> &[(f64, f64)] {
        &self.knots
    }

    /// `[sigma, sigma', sigma'']` at `t` (no allocation).
    #[inline]
    pub fn at(&self, t: f64) -> [f64; 3] {
        let first = self.knots[0];
        let last = self.knots[self.knots.len() - 1];
        if t <= first.0 {
            return [first.1, 0.0, 0.0];
        }
        if t >= last.0 {
            return [last.1, 0.0, 0.0];
        }
        let k = self.knots.partition_point(|(tk, _)| *tk <= t) - 1;
        let ((t0, s0), (t1, s1)) = (self.knots[k], self.knots[k + 1]);
        let h = t1 - t0;
        let u = (t - t0) / h;
        // 10 u^3 - 15 u^4 + 6 u^5 and its derivatives
        let p = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
        let dp = 30.0 * u * u * (1.0 - u) * (1.0 - u);
        let ddp = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u);
        let d = s1 - s0;
        [s0 + d * p, d * dp / h, d * ddp / (h * h)]
    }

    /// The base point `b~ = g + sigma (b - g)` with its derivatives at `t`.
    #[inline]
    pub fn apply(&self, t: f64, grasp: &PointReference, base: &PointReference) -> PointReference {
        let [s, ds, dds] = self.at(t);
        let (r, dr, ddr) = (
            base.position - grasp.position,
            base.velocity - grasp.velocity,
            base.acceleration - grasp.acceleration,
        );
        PointReference {
            position: grasp.position + r * s,
            velocity: grasp.velocity + r * ds + dr * s,
            acceleration: grasp.acceleration + r * dds + dr * (2.0 * ds) + ddr * s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec2;

    #[test]
    fn the_scale_is_c2_and_holds_its_end_values() {
        let f = FormationScale::new(vec![(2.0, 1.0), (6.0, 0.6), (9.0, 0.6), (12.0, 1.0)], "s")
            .unwrap();
        assert_eq!(f.at(0.0), [1.0, 0.0, 0.0]);
        assert_eq!(f.at(7.0), [0.6, 0.0, 0.0]);
        assert_eq!(f.at(20.0), [1.0, 0.0, 0.0]);
        let h = 1e-5;
        let mut worst: f64 = 0.0;
        for k in 1..1400 {
            // off the knots, where the third derivative steps (C2, not C3)
            let t = k as f64 * 0.01 + 0.005;
            let (m, c, p) = (f.at(t - h), f.at(t), f.at(t + h));
            worst = worst
                .max(((p[0] - m[0]) / (2.0 * h) - c[1]).abs())
                .max(((p[1] - m[1]) / (2.0 * h) - c[2]).abs());
        }
        assert!(worst < 1e-7, "{worst}"); // measured: below 1e-9
                                          // the base point's derivatives by the product rule, against finite differences
        let g = |t: f64| PointReference {
            position: Vec2::new(0.1 * t, 0.2 * (0.5 * t).sin()),
            velocity: Vec2::new(0.1, 0.1 * (0.5 * t).cos()),
            acceleration: Vec2::new(0.0, -0.05 * (0.5 * t).sin()),
        };
        let b = |t: f64| PointReference {
            position: Vec2::new(0.1 * t - 0.2, 0.6),
            velocity: Vec2::new(0.1, 0.0),
            acceleration: Vec2::zeros(),
        };
        for t in [3.0, 4.5, 10.0, 11.5] {
            let (m, c, p) = (
                f.apply(t - h, &g(t - h), &b(t - h)),
                f.apply(t, &g(t), &b(t)),
                f.apply(t + h, &g(t + h), &b(t + h)),
            );
            assert!(((p.position - m.position) / (2.0 * h) - c.velocity).norm() < 1e-8);
            assert!(((p.velocity - m.velocity) / (2.0 * h) - c.acceleration).norm() < 1e-8);
        }
    }

    #[test]
    fn bad_profiles_are_refused_naming_the_knot() {
        for (knots, at) in [
            (vec![], "s"),
            (vec![(0.0, 1.0), (0.0, 0.5)], "s[1]"),
            (vec![(0.0, 1.0), (1.0, -0.5)], "s[1]"),
            (vec![(f64::NAN, 1.0)], "s[0]"),
        ] {
            match FormationScale::new(knots, "s") {
                Err(Error::Config { key, .. }) => assert_eq!(key, at),
                other => panic!("{other:?}"),
            }
        }
    }
}
