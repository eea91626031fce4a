//! What each agent believes the payload's inertia `M^_o` of eq. (8) is: a fixed estimate (the
//! paper's controller) or an online estimate by the Slotine-Li adaptive law on the planar
//! payload's regressor. The estimator is owned by each agent's controller
//! ([`super::CooperativeAgent`]) and runs from that agent's own payload estimate only; what the
//! agents share is the plan: the initial estimate, the gains and the bounds ([`Adaptation`]).
//!
//! The planar payload, about its centre of mass in the world frame, is
//! `M_o xdd_o = F_o` with `M_o = diag(m, m, I_zz)` constant (`C_o = 0`, eq. 2), linear in
//! `theta = [m, I_zz]`: `M_o a = Y(a) theta`, `Y(a) = [[a_x, 0], [a_y, 0], [0, a_psi]]`.
//!
//! ```text
//! e      = x_o^d - x_o                (heading wrapped),   ed = xd_o^d - xd_o
//! s      = ed + Lambda e                                   (sliding variable)
//! xdd_r  = xdd_o^d + Lambda ed                             (reference acceleration)
//! F_o    = Y(xdd_r) theta^ + K_D s
//! theta^' = Proj(Gamma Y(xdd_r)^T s)      in [mass_bounds] x [inertia_bounds]
//! ```
//! With `theta^ = theta^_0` and `K_D = M^_0 k`, `F_o` is eq. (8) with `K_ov = Lambda + k`,
//! `K_op = Lambda k`: [`SlotineLi::new`] factors the plan's `K_op`, `K_ov` that way. The
//! Lyapunov argument (`V = s^T M_o s / 2 + theta~^T Gamma^-1 theta~ / 2`, `V' = -s^T K_D s`) and
//! its assumptions are in `docs/control.md`.

use super::payload::{resultant_wrench, PayloadGains, PoseReference};
use crate::error::{float, Error, Result};
use crate::math::Vec3;
use crate::payload::PayloadInertia;

/// Which estimate of the payload inertia the agents' payload law uses (`control.adaptation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AdaptationLaw {
    /// The plan's fixed estimate (the paper's eq. 8). Default.
    #[default]
    Off,
    /// The Slotine-Li adaptive law on the payload regressor, with parameter projection: the
    /// update uses `Y(xdd_r)`, the regressor at the reference acceleration.
    SlotineLi,
    /// The desired-compensation form (Sadegh and Horowitz, 1990): the same F_o, but the update
    /// uses `Y(xdd_o^d)`, the regressor at the desired acceleration only, so that a reference
    /// without acceleration (no excitation) leaves the estimate where it is.
    DesiredCompensation,
}

impl AdaptationLaw {
    /// The TOML name: "off", "slotine_li" or "desired_compensation".
    pub fn name(self) -> &'static str {
        match self {
            AdaptationLaw::Off => "off",
            AdaptationLaw::SlotineLi => "slotine_li",
            AdaptationLaw::DesiredCompensation => "desired_compensation",
        }
    }
}

/// The adaptation settings every agent knows before the run (part of the shared plan).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adaptation {
    /// `control.adaptation`. Default: off.
    pub law: AdaptationLaw,
    /// Gamma = diag(gamma_m, gamma_I) (`control.adaptation_gain`): kg s^2/m^2 (mass) and
    /// kg m^2 s^2 (inertia). Default [2e4, 50].
    pub gain: [f64; 2],
    /// The projection's box for m^, kg (`payload.mass_bounds`). Default [0.1, 100].
    pub mass_bounds: [f64; 2],
    /// The projection's box for I_zz^, kg m^2 (`payload.inertia_bounds`). Default [1e-4, 100].
    pub inertia_bounds: [f64; 2],
}

impl Default for Adaptation {
    fn default() -> Self {
        Adaptation {
            law: AdaptationLaw::Off,
            gain: [2e4, 50.0],
            mass_bounds: [0.1, 100.0],
            inertia_bounds: [1e-4, 100.0],
        }
    }
}

impl Adaptation {
    /// Gains non-negative and finite, bounds positive, finite and ordered, the initial estimate
    /// `initial` inside them (when the law is on). Values out of range are
    /// [`Error::InvalidParameter`]; reversed bounds are [`Error::Config`] naming the key and both
    /// bounds (one value cannot say what is wrong with a pair).
    pub fn validate(&self, initial: &PayloadInertia) -> Result<()> {
        let bounded = crate::model::params::MAX_PARAM_MAGNITUDE;
        for &g in &self.gain {
            if !(g.is_finite() && (0.0..=bounded).contains(&g)) {
                return Err(Error::InvalidParameter {
                    name: "control.adaptation_gain".into(),
                    value: g,
                    requirement: "finite, non-negative and at most 1e12",
                });
            }
        }
        for (name, b, x0) in [
            ("payload.mass_bounds", self.mass_bounds, initial.mass),
            (
                "payload.inertia_bounds",
                self.inertia_bounds,
                initial.inertia,
            ),
        ] {
            for &v in &b {
                if !(v.is_finite() && v > 0.0 && v <= bounded) {
                    return Err(Error::InvalidParameter {
                        name: name.into(),
                        value: v,
                        requirement: "positive, finite and at most 1e12",
                    });
                }
            }
            if b[0] > b[1] {
                return Err(Error::Config {
                    key: name.into(),
                    message: format!(
                        "the bounds are reversed: the lower bound {} is above the upper \
                         bound {}; give [min, max] with min <= max",
                        float(b[0]),
                        float(b[1])
                    ),
                });
            }
            if self.law != AdaptationLaw::Off && !(b[0] <= x0 && x0 <= b[1]) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: x0,
                    requirement: "the initial estimate (payload.estimated_*) within the bounds",
                });
            }
        }
        Ok(())
    }
}

/// The adaptive law's state and constants (one agent's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotineLi {
    /// theta^ = [m^, I_zz^].
    pub estimate: PayloadInertia,
    /// Lambda per axis `[x, y, psi]`, 1/s.
    pub lambda: Vec3,
    /// K_D = M^_0 k per axis: N s/m (x, y), N m s (psi).
    pub kd: Vec3,
    /// Gamma = diag(gamma_m, gamma_I).
    pub gain: [f64; 2],
    /// The update's regressor at the desired acceleration (desired compensation) instead of the
    /// reference acceleration (Slotine-Li).
    pub desired_regressor: bool,
    pub mass_bounds: [f64; 2],
    pub inertia_bounds: [f64; 2],
    /// The control period the estimate is integrated with (explicit Euler), s.
    pub dt: f64,
}

/// `s^2 + kv s + kp = (s + lambda)(s + k)`: `(lambda, k)` with `lambda <= k` for real roots; for
/// complex roots (`kv^2 < 4 kp`) `lambda = k = kv / 2` (the nearest critically damped pair with
/// the same damping sum: the position gain becomes `kv^2 / 4 < kp`).
pub fn factor_gains(kp: f64, kv: f64) -> (f64, f64) {
    let d = kv * kv - 4.0 * kp;
    let lambda = 0.5 * (kv - d.max(0.0).sqrt());
    (lambda, kv - lambda)
}

impl SlotineLi {
    /// The law starting from `initial` with the plan's eq. (8) gains factored into Lambda and
    /// K_D ([`factor_gains`]), integrated at `dt`.
    pub fn new(initial: PayloadInertia, gains: &PayloadGains, a: &Adaptation, dt: f64) -> Self {
        let mut lambda = Vec3::zeros();
        let mut kd = Vec3::zeros();
        let m0 = [initial.mass, initial.mass, initial.inertia];
        for j in 0..3 {
            let (l, k) = factor_gains(gains.kp[j], gains.kv[j]);
            lambda[j] = l;
            kd[j] = m0[j] * k;
        }
        SlotineLi {
            estimate: initial,
            lambda,
            kd,
            gain: a.gain,
            desired_regressor: a.law == AdaptationLaw::DesiredCompensation,
            mass_bounds: a.mass_bounds,
            inertia_bounds: a.inertia_bounds,
            dt,
        }
    }

    /// F_o = Y(xdd_r) theta^ + K_D s with the current estimate, then one explicit Euler step of
    /// `theta^' = Proj(Gamma Y^T s)` (the estimate of the next period). No allocation.
    #[inline]
    pub fn wrench_and_update(
        &mut self,
        reference: &PoseReference,
        pose: &Vec3,
        twist: &Vec3,
    ) -> Vec3 {
        let (e, ed) = reference.errors(pose, twist);
        let s = ed + self.lambda.component_mul(&e);
        let ar = reference.acceleration + self.lambda.component_mul(&ed);
        let th = self.estimate;
        let wrench = Vec3::new(th.mass * ar.x, th.mass * ar.y, th.inertia * ar.z)
            + self.kd.component_mul(&s);
        // Y(a)^T s = [a_x s_x + a_y s_y, a_psi s_psi], a = xdd_r or xdd_o^d
        let ar = if self.desired_regressor {
            reference.acceleration
        } else {
            ar
        };
        let dm = self.gain[0] * (ar.x * s.x + ar.y * s.y);
        let di = self.gain[1] * (ar.z * s.z);
        self.estimate = PayloadInertia {
            mass: (th.mass + self.dt * dm).clamp(self.mass_bounds[0], self.mass_bounds[1]),
            inertia: (th.inertia + self.dt * di)
                .clamp(self.inertia_bounds[0], self.inertia_bounds[1]),
        };
        wrench
    }
}

/// One agent's estimator of the payload inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PayloadEstimator {
    /// The plan's estimate, never changed: eq. (8) exactly as the paper writes it.
    Fixed(PayloadInertia),
    /// Estimated online by [`SlotineLi`].
    Adaptive(SlotineLi),
}

impl PayloadEstimator {
    /// The estimator `a` asks for, starting from `initial`, with the payload gains `gains`, at
    /// the control period `dt`.
    pub fn new(initial: PayloadInertia, gains: &PayloadGains, a: &Adaptation, dt: f64) -> Self {
        match a.law {
            AdaptationLaw::Off => PayloadEstimator::Fixed(initial),
            AdaptationLaw::SlotineLi | AdaptationLaw::DesiredCompensation => {
                PayloadEstimator::Adaptive(SlotineLi::new(initial, gains, a, dt))
            }
        }
    }

    /// The estimate the next call of [`wrench_and_update`](Self::wrench_and_update) uses.
    pub fn estimate(&self) -> PayloadInertia {
        match self {
            PayloadEstimator::Fixed(m) => *m,
            PayloadEstimator::Adaptive(l) => l.estimate,
        }
    }

    /// F_o of this period from the agent's own payload pose and twist estimate, and the
    /// estimator's update. `Fixed` is [`resultant_wrench`] (eq. 8) on the fixed estimate, bitwise.
    #[inline]
    pub fn wrench_and_update(
        &mut self,
        gains: &PayloadGains,
        reference: &PoseReference,
        pose: &Vec3,
        twist: &Vec3,
    ) -> Vec3 {
        match self {
            PayloadEstimator::Fixed(est) => resultant_wrench(est, gains, reference, pose, twist),
            PayloadEstimator::Adaptive(l) => l.wrench_and_update(reference, pose, twist),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference() -> PoseReference {
        PoseReference {
            pose: Vec3::new(0.6, 0.1, 0.2),
            twist: Vec3::new(0.1, -0.05, 0.3),
            acceleration: Vec3::new(0.02, -0.1, 0.4),
        }
    }

    #[test]
    fn at_the_initial_estimate_the_law_is_eq_8() {
        // F_o = Y(xdd_r) theta^0 + M^0 k s equals M^0 (xdd_d + K_ov ed + K_op e) when
        // K_ov = lambda + k, K_op = lambda k (here for the default, critically damped gains)
        let m0 = PayloadInertia::bar(1.5, 0.4);
        let gains = PayloadGains::default();
        let a = Adaptation {
            law: AdaptationLaw::SlotineLi,
            ..Adaptation::default()
        };
        let mut law = SlotineLi::new(m0, &gains, &a, 1e-3);
        let (pose, twist) = (Vec3::new(0.55, 0.14, 0.15), Vec3::new(0.12, -0.02, 0.1));
        let f8 = resultant_wrench(&m0, &gains, &reference(), &pose, &twist);
        let f = law.wrench_and_update(&reference(), &pose, &twist);
        // reached: 1e-15
        assert!((f - f8).norm() < 1e-12, "{f} vs {f8}");
        assert_eq!(factor_gains(25.0, 10.0), (5.0, 5.0));
        let (l, k) = factor_gains(6.0, 5.0);
        assert!((l - 2.0).abs() < 1e-15 && (k - 3.0).abs() < 1e-15);
    }

    #[test]
    fn the_update_is_gamma_y_transpose_s_and_is_projected() {
        // an independent evaluation of theta^' = Gamma Y^T s, Y = [[ax,0],[ay,0],[0,apsi]]
        let m0 = PayloadInertia {
            mass: 1.5,
            inertia: 0.02,
        };
        let gains = PayloadGains::default();
        let a = Adaptation {
            law: AdaptationLaw::SlotineLi,
            gain: [3.0, 2.0],
            ..Adaptation::default()
        };
        let dt = 1e-3;
        let mut law = SlotineLi::new(m0, &gains, &a, dt);
        let r = reference();
        let (pose, twist) = (Vec3::new(0.55, 0.14, 0.15), Vec3::new(0.12, -0.02, 0.1));
        let e = r.pose - pose;
        let ed = r.twist - twist;
        let s: Vec<f64> = (0..3).map(|j| ed[j] + 5.0 * e[j]).collect();
        let ar: Vec<f64> = (0..3).map(|j| r.acceleration[j] + 5.0 * ed[j]).collect();
        let y = [[ar[0], 0.0], [ar[1], 0.0], [0.0, ar[2]]];
        let yts = |c: usize| (0..3).map(|j| y[j][c] * s[j]).sum::<f64>();
        law.wrench_and_update(&r, &pose, &twist);
        assert!((law.estimate.mass - (1.5 + dt * 3.0 * yts(0))).abs() < 1e-15);
        assert!((law.estimate.inertia - (0.02 + dt * 2.0 * yts(1))).abs() < 1e-15);
        // a huge gain drives the estimate to the box's edge, never beyond
        let mut wild = SlotineLi {
            gain: [1e9, 1e9],
            ..SlotineLi::new(m0, &gains, &a, dt)
        };
        for _ in 0..3 {
            wild.wrench_and_update(&r, &pose, &twist);
        }
        assert!(wild.estimate.mass == a.mass_bounds[0] || wild.estimate.mass == a.mass_bounds[1]);
        assert!(
            wild.estimate.inertia == a.inertia_bounds[0]
                || wild.estimate.inertia == a.inertia_bounds[1]
        );
    }

    #[test]
    fn fixed_is_eq_8_bitwise_and_never_changes() {
        let m0 = PayloadInertia::bar(1.5, 0.4);
        let gains = PayloadGains::default();
        let mut est = PayloadEstimator::new(m0, &gains, &Adaptation::default(), 1e-3);
        let (pose, twist) = (Vec3::new(0.55, 0.14, 0.15), Vec3::new(0.12, -0.02, 0.1));
        let f = est.wrench_and_update(&gains, &reference(), &pose, &twist);
        assert_eq!(
            f,
            resultant_wrench(&m0, &gains, &reference(), &pose, &twist)
        );
        assert_eq!(est.estimate(), m0);
    }

    #[test]
    fn bounds_and_gains_are_checked_by_name() {
        let m0 = PayloadInertia::bar(1.5, 0.4);
        let on = Adaptation {
            law: AdaptationLaw::SlotineLi,
            ..Adaptation::default()
        };
        assert!(on.validate(&m0).is_ok());
        let cases = [
            (
                Adaptation {
                    gain: [-1.0, 0.0],
                    ..on
                },
                "control.adaptation_gain",
            ),
            (
                Adaptation {
                    mass_bounds: [1.6, 3.0],
                    ..on
                },
                "payload.mass_bounds",
            ),
            (
                Adaptation {
                    inertia_bounds: [0.0, 1.0],
                    ..on
                },
                "payload.inertia_bounds",
            ),
        ];
        for (a, key) in cases {
            match a.validate(&m0) {
                Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, key),
                other => panic!("{key}: {other:?}"),
            }
        }
        // reversed bounds name the key and both values (once only "got 100")
        for (a, key) in [
            (
                Adaptation {
                    mass_bounds: [100.0, 1.0],
                    ..on
                },
                "payload.mass_bounds",
            ),
            (
                Adaptation {
                    inertia_bounds: [2.0, 0.5],
                    ..Adaptation::default()
                },
                "payload.inertia_bounds",
            ),
        ] {
            let m = a.validate(&m0).unwrap_err().to_string();
            let [lo, hi] = if key == "payload.mass_bounds" {
                ["100", "1"]
            } else {
                ["2", "0.5"]
            };
            assert_eq!(
                m,
                format!(
                    "config key `{key}`: the bounds are reversed: the lower bound {lo} is above \
                     the upper bound {hi}; give [min, max] with min <= max"
                )
            );
        }
    }
}
