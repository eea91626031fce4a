//! The controller of one agent, eqs. (14)-(19): end-effector hybrid impedance control as the
//! primary task, look-ahead point tracking of the base in the dynamically consistent null space.
//!
//! The controller sees only what the agent senses ([`Sensors`]: its own `q`, `nu` and wrist force)
//! and its [`AgentCommand`]; it owns a copy of the agent's model parameters (which may differ from
//! the plant's) and never reads the plant.
//!
//! In the reduced coordinates `M~ nudot + h~ = tau - J^T F_E` (`F_E`: the force the end-effector
//! applies to the payload). With the primary command
//!
//! ```text
//! F_1 = Lambda (u - Jdot nu) + Jbar^T h~ + F_d,      tau_1 = J^T F_1            (eq. 14)
//! ```
//! the end-effector obeys `xdd = u + Lambda^-1 (F_d - F_E)`: it tracks `u` of eq. (15) exactly when
//! the contact force equals its set point, and behaves as an impedance otherwise. That is the
//! `"desired"` reading of eq. (14)'s `J^T tau_E` ([`ForceFeedforward`]); the paper's own
//! (`"measured"`) feeds the wrist reading `F_E` forward instead, so that `xdd = u` whatever the
//! contact force. The base command is added in the null space, `tau = tau_1 + N^T tau_0`, in one of
//! three forms ([`NullSpaceMode`]).
//!
//! This file only composes; each equation lives with its concept:
//!
//! | step | equations | where |
//! |---|---|---|
//! | filter the wrist reading `F_E` | first-order low-pass | `AgentController::law_inputs` |
//! | end-effector command `u` | eq. (15) | [`hybrid_impedance`] |
//! | look-ahead command `xdd_a*` | eq. (19) | [`lookahead_acceleration`] |
//! | torques, strictly prioritized | eqs. (14), (19) through `J_a N` | [`prioritized_torques`] |
//! | torques, the paper's projected forms | eqs. (14), (16), (17) | [`projected_torques`], [`base_tracking`](super::base_tracking) |

use super::avoidance::BaseTaskState;
use super::base_tracking::{lookahead_acceleration, BaseGains, NullSpaceMode};
use super::impedance::{hybrid_impedance, ImpedanceGains};
use super::prioritized::prioritized_torques;
use super::projected::projected_torques;
use crate::error::{Error, Result};
use crate::lanes::Real;
use crate::math::{Chol4, Nu, Vec2, V2};
use crate::model::{reduced_terms, PointKinematics, ReducedTerms, WmmParams};
use crate::signals::{AgentCommand, Sensors};

/// Which force eq. (14)'s `J^T tau_E` feeds forward.
///
/// With a wrist reading one control period old and the end-effector held by the stiff closed
/// chain, the internal-force error is multiplied each period by `-lambda k_f` (`Desired`) or by
/// `1 - lambda k_f` (`Measured`), `lambda` being the end-effector inertia along the grasp
/// direction: unfiltered, `Desired` is stable for `k_f < 1 / lambda`, `Measured` for
/// `0 < k_f < 2 / lambda` (`docs/control.md`, "The force loop").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceFeedforward {
    /// `F_d`, the desired force: `xdd = u + Lambda^-1 (F_d - F_E)`.
    Desired,
    /// The (filtered) wrist reading `F_E`, as in the paper's eq. (14) and hybrid impedance
    /// control: `xdd = u`.
    Measured,
}

/// Gains and options of one agent's controller. Defaults: `docs/parameters.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentGains {
    /// Eq. (15). Default k_p = 100, k_v = 20, k_f = 0.5.
    pub ee: ImpedanceGains,
    /// Eq. (19). Default k_ap = 16, k_av = 8.
    pub base: BaseGains,
    /// How the base task enters the null space. Default: strictly prioritized.
    pub null_space: NullSpaceMode,
    /// Which force eq. (14) feeds forward. Default: the desired force.
    pub force_feedforward: ForceFeedforward,
    /// Time constant of the wrist force sensor's first-order low-pass filter, s (0: none).
    /// Default 0.01 s.
    pub force_filter_time: f64,
    /// Relative eigenvalue below which operational-space inverses are damped. Default 1e-3.
    pub singularity_threshold: f64,
}

impl Default for AgentGains {
    fn default() -> Self {
        AgentGains {
            ee: ImpedanceGains {
                kp: 100.0,
                kv: 20.0,
                kf: 0.5,
            },
            base: BaseGains { kp: 16.0, kv: 8.0 },
            null_space: NullSpaceMode::Prioritized,
            force_feedforward: ForceFeedforward::Desired,
            force_filter_time: 0.01,
            singularity_threshold: 1e-3,
        }
    }
}

/// The requirement a gain above [`MAX_GAIN_MAGNITUDE`](super::MAX_GAIN_MAGNITUDE) is told.
pub(crate) const GAIN_BOUND_TEXT: &str =
    "at most 1e12 (a controller gain's bound; the defaults are at most 100)";

impl AgentGains {
    /// Checks gains are finite, non-negative and at most [`MAX_GAIN_MAGNITUDE`](super::MAX_GAIN_MAGNITUDE)
    /// (the five gains); the error names the key.
    pub fn validate(&self) -> Result<()> {
        let vals = [
            ("ee_kp", self.ee.kp),
            ("ee_kv", self.ee.kv),
            ("ee_kf", self.ee.kf),
            ("base_kp", self.base.kp),
            ("base_kv", self.base.kv),
            ("force_filter_time", self.force_filter_time),
            ("singularity_threshold", self.singularity_threshold),
        ];
        for (name, v) in vals {
            if !v.is_finite() || v < 0.0 {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "finite and non-negative",
                });
            }
            if name.contains("_k") && v > super::MAX_GAIN_MAGNITUDE {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: GAIN_BOUND_TEXT,
                });
            }
        }
        if self.singularity_threshold >= 1.0 {
            return Err(Error::InvalidParameter {
                name: "singularity_threshold".into(),
                value: self.singularity_threshold,
                requirement: "below 1",
            });
        }
        Ok(())
    }
}

/// The controller's output and diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Motor torques `[tau_R, tau_L, tau_1, tau_2]`, N m.
    pub tau: Nu,
    /// Commanded end-effector acceleration u of eq. (15).
    pub ee_acceleration: Vec2,
    /// Condition number of the end-effector task's `J M~^-1 J^T`.
    pub ee_condition: f64,
    /// Condition number of the base task's (projected, in prioritized mode) `J_a M~^-1 J_a^T`.
    pub base_condition: f64,
    /// The filtered wrist force the law used.
    pub wrist_force_filtered: Vec2,
}

/// One agent's controller.
#[derive(Debug, Clone)]
pub struct AgentController {
    model: WmmParams,
    gains: AgentGains,
    filter_alpha: f64,
    filtered_force: Option<Vec2>,
}

impl AgentController {
    /// A controller that believes the agent has parameters `model`, running every `dt` seconds.
    pub fn new(model: WmmParams, gains: AgentGains, dt: f64) -> Result<Self> {
        model.validate()?;
        gains.validate()?;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "dt".into(),
                value: dt,
                requirement: "positive",
            });
        }
        let filter_alpha = if gains.force_filter_time > 0.0 {
            1.0 - (-dt / gains.force_filter_time).exp()
        } else {
            1.0
        };
        Ok(AgentController {
            model,
            gains,
            filter_alpha,
            filtered_force: None,
        })
    }

    /// The controller's model of its agent.
    pub fn model(&self) -> &WmmParams {
        &self.model
    }

    /// The gains.
    pub fn gains(&self) -> &AgentGains {
        &self.gains
    }

    /// Forgets the sensor filter's state.
    pub fn reset(&mut self) {
        self.filtered_force = None;
    }

    /// One control period: sensors and command in, torques out. Errors on a non-finite state, and
    /// on the paper's null-space forms (eqs. 16-17) when `Phi` is singular.
    pub fn control(&mut self, s: &Sensors, c: &AgentCommand) -> Result<ControlOutput> {
        let t = reduced_terms(&self.model, &s.q, &s.nu);
        self.control_with_terms(s, &t, c)
    }

    /// [`control`](Self::control) with the controller model's terms at the sensed state already
    /// computed (`reduced_terms(self.model(), q, nu)`).
    pub fn control_with_terms(
        &mut self,
        s: &Sensors,
        t: &ReducedTerms,
        c: &AgentCommand,
    ) -> Result<ControlOutput> {
        self.control_shaped(s, t, c, |x| x.nominal)
    }

    /// [`control_with_terms`](Self::control_with_terms) with the look-ahead command `xdd_a*` of
    /// eq. (19) replaced by `shape(state)` before it enters the null space (the avoidance term
    /// of `control/avoidance.rs`; `state` holds `xdd_a*` and the motion of P_a and of the
    /// end-effector by the controller's model, with the end-effector command `u`). The
    /// end-effector task is computed before and does not depend on it.
    pub fn control_shaped(
        &mut self,
        s: &Sensors,
        t: &ReducedTerms,
        c: &AgentCommand,
        shape: impl FnOnce(&BaseTaskState) -> Vec2,
    ) -> Result<ControlOutput> {
        let inputs = self.law_inputs(s, &t.ee, &t.lookahead, c, shape);
        let torques = self.torques(t, &inputs);
        self.output(&inputs, torques)
    }

    /// The first part of a period: the wrist reading filtered (the filter advances), the
    /// end-effector command `u` of eq. (15), the look-ahead command of eq. (19) shaped by
    /// `shape` (see [`control_shaped`](Self::control_shaped)) and the force eq. (14) feeds
    /// forward. `ee` and `lookahead` are the two task points by the controller's model at the
    /// sensed state (the `ee` and `lookahead` of its [`ReducedTerms`]).
    pub fn law_inputs(
        &mut self,
        s: &Sensors,
        ee: &PointKinematics,
        lookahead: &PointKinematics,
        c: &AgentCommand,
        shape: impl FnOnce(&BaseTaskState) -> Vec2,
    ) -> LawInputs {
        let f_meas = match self.filtered_force {
            None => s.wrist_force,
            Some(f) => f + (s.wrist_force - f) * self.filter_alpha,
        };
        self.filtered_force = Some(f_meas);
        let g = &self.gains;
        let j = &ee.jacobian;
        let ja = &lookahead.jacobian;
        let u = hybrid_impedance(
            &g.ee,
            &c.ee,
            &c.ee_force,
            &ee.position,
            &(j * s.nu),
            &f_meas,
        );
        let va = ja * s.nu;
        let ua = shape(&BaseTaskState {
            nominal: lookahead_acceleration(&g.base, &c.base, &lookahead.position, &va),
            lookahead: lookahead.position,
            lookahead_velocity: va,
            ee: ee.position,
            ee_velocity: j * s.nu,
            ee_acceleration: u,
        });
        let force_feedforward = match g.force_feedforward {
            ForceFeedforward::Desired => c.ee_force,
            ForceFeedforward::Measured => f_meas,
        };
        LawInputs {
            ee_acceleration: u,
            lookahead_acceleration: ua,
            force_feedforward,
            force_measured: f_meas,
        }
    }

    /// The second part: the torques of the null-space form in the gains (eqs. 14, 16-19) for
    /// the law's inputs, with both tasks' condition numbers. Errors if `M~` is not positive
    /// definite (a non-finite state) or a paper form's `Phi` is singular.
    pub fn torques(&self, t: &ReducedTerms, inputs: &LawInputs) -> Result<(Nu, f64, f64)> {
        let chol = Chol4::new(&t.mass).ok_or_else(non_finite_state)?;
        let g = &self.gains;
        let thr = g.singularity_threshold;
        let LawInputs {
            ee_acceleration: u,
            lookahead_acceleration: ua,
            force_feedforward: f_ff,
            force_measured: f_meas,
        } = inputs;
        match g.null_space {
            NullSpaceMode::Prioritized => {
                Ok(prioritized_torques(&chol, t, u, ua, f_ff, f_meas, thr))
            }
            NullSpaceMode::Paper | NullSpaceMode::PaperInertial => {
                projected_torques(&chol, t, g.null_space, u, ua, f_ff, f_meas, thr)
            }
        }
    }

    /// The last part: the output, once the torques are checked finite.
    pub fn output(
        &self,
        inputs: &LawInputs,
        torques: Result<(Nu, f64, f64)>,
    ) -> Result<ControlOutput> {
        let (tau, ee_condition, base_condition) = torques?;
        if !tau.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite {
                quantity: "tau".into(),
            });
        }
        Ok(ControlOutput {
            tau,
            ee_acceleration: inputs.ee_acceleration,
            ee_condition,
            base_condition,
            wrist_force_filtered: inputs.force_measured,
        })
    }
}

/// The error of a period whose `M~` is not positive definite.
pub(crate) fn non_finite_state() -> Error {
    Error::NonFinite {
        quantity: "agent state (q, nu)".into(),
    }
}

/// What the torques of one period depend on besides the model terms
/// ([`AgentController::law_inputs`]): one agent's (`f64`) or four side by side.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawInputs<T: Real = f64> {
    /// `u` of eq. (15).
    pub ee_acceleration: V2<T>,
    /// `xdd_a*` of eq. (19), after the avoidance term if any.
    pub lookahead_acceleration: V2<T>,
    /// The force eq. (14) feeds forward (`F_d` or the filtered `F_E`).
    pub force_feedforward: V2<T>,
    /// The filtered wrist reading `F_E`.
    pub force_measured: V2<T>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Q;
    use crate::signals::PointReference;
    use crate::testutil::Rng;

    /// Applies the controller's torques to its own model with the contact force `F_E` acting:
    /// returns `(xdd, xdd_a, u, u_a, condition of the base task)`.
    fn closed_loop(
        gains: AgentGains,
        q: Q,
        nu: Nu,
        fd: Vec2,
        fe: Vec2,
    ) -> (Vec2, Vec2, Vec2, Vec2, f64) {
        let p = WmmParams::default();
        let mut ctrl = AgentController::new(p, gains, 1e-3).unwrap();
        let t = reduced_terms(&p, &q, &nu);
        let cmd = AgentCommand {
            ee: PointReference {
                position: t.ee.position + Vec2::new(0.01, -0.02),
                ..Default::default()
            },
            ee_force: fd,
            base: PointReference {
                position: t.lookahead.position + Vec2::new(-0.03, 0.01),
                ..Default::default()
            },
        };
        let s = Sensors {
            q,
            nu,
            wrist_force: fe,
        };
        let out = ctrl.control(&s, &cmd).unwrap();
        let nudot = t
            .mass
            .cholesky()
            .unwrap()
            .solve(&(out.tau - t.bias - t.ee.jacobian.transpose() * fe));
        let xdd = t.ee.jacobian * nudot + t.ee.bias;
        let xdd_a = t.lookahead.jacobian * nudot + t.lookahead.bias;
        let ua = lookahead_acceleration(
            &gains.base,
            &cmd.base,
            &t.lookahead.position,
            &(t.lookahead.jacobian * nu),
        );
        (xdd, xdd_a, out.ee_acceleration, ua, out.base_condition)
    }

    #[test]
    fn primary_task_is_met_exactly_and_the_base_task_in_its_null_space() {
        // the torques applied to the model itself with a contact force F_E != F_d != 0:
        // xdd = u + Lambda^-1 (F_ff - F_E) (F_ff = F_d or F_E), and in prioritized mode xdd_a = u_a
        let p = WmmParams::default();
        let mut rng = Rng::new(42);
        let mut checked = 0;
        let mut worst = (0.0f64, 0.0f64);
        for _ in 0..100 {
            let (q, nu) = (rng.q(), rng.nu());
            let fd = Vec2::new(rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0));
            let fe = fd + Vec2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
            let lambda_inv = {
                let t = reduced_terms(&p, &q, &nu);
                let j = &t.ee.jacobian;
                j * t.mass.cholesky().unwrap().solve(&j.transpose())
            };
            for ff in [ForceFeedforward::Desired, ForceFeedforward::Measured] {
                for mode in [
                    NullSpaceMode::Prioritized,
                    NullSpaceMode::Paper,
                    NullSpaceMode::PaperInertial,
                ] {
                    let gains = AgentGains {
                        force_filter_time: 0.0,
                        force_feedforward: ff,
                        null_space: mode,
                        ..Default::default()
                    };
                    let (xdd, xdd_a, u, ua, cond) = closed_loop(gains, q, nu, fd, fe);
                    if cond > 1e3 {
                        continue;
                    }
                    // u itself carries k_f (F_d - F_E)
                    let ff_force = if ff == ForceFeedforward::Desired {
                        fd
                    } else {
                        fe
                    };
                    let expected = u + lambda_inv * (ff_force - fe);
                    worst.0 = worst.0.max((xdd - expected).norm() / (1.0 + xdd.norm()));
                    if mode == NullSpaceMode::Prioritized {
                        worst.1 = worst.1.max((xdd_a - ua).norm() / (1.0 + ua.norm()));
                    }
                    assert!(
                        (xdd - expected).norm() < 5e-13 * (1.0 + xdd.norm()), // measured: 2.7e-14
                        "{ff:?} {mode:?}: ee {xdd} vs {expected}"
                    );
                    if mode == NullSpaceMode::Prioritized {
                        assert!(
                            (xdd_a - ua).norm() < 1e-11 * (1.0 + ua.norm()), // measured: 6.5e-13
                            "{ff:?}: base {xdd_a} vs {ua}"
                        );
                    }
                    checked += 1;
                }
            }
        }
        eprintln!("{checked} of 600 cases checked, worst relative errors {worst:?}");
        assert!(checked >= 570, "only {checked} of 600 cases checked");
    }

    #[test]
    fn the_force_error_term_enters_the_command() {
        // u = (motion terms) + k_f (F_d - F_E): the same state and force error, two k_f
        let mut rng = Rng::new(43);
        let (q, nu) = (rng.q(), rng.nu());
        let (fd, fe) = (Vec2::new(2.0, -1.0), Vec2::new(-1.0, 3.0));
        let with = |kf: f64| {
            let mut g = AgentGains::default();
            g.ee.kf = kf;
            closed_loop(g, q, nu, fd, fe).2
        };
        let du = with(0.5) - with(0.0);
        assert!((du - (fd - fe) * 0.5).norm() < 1e-12, "{du}");
    }
}
