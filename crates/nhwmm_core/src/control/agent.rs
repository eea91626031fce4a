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
//! the contact force equals its set point, and behaves as an impedance otherwise. The base command
//! is added in the null space, `tau = tau_1 + N^T tau_0`, in one of two forms ([`NullSpaceMode`]).

use super::base_tracking::{lookahead_acceleration, BaseGains, NullSpaceMode};
use super::impedance::{hybrid_impedance, ImpedanceGains, PointReference};
use super::operational_space::OperationalSpace;
use crate::error::{Error, Result};
use crate::math::{Chol4, Jac2x4, Mat2, Nu, Vec2, Q};
use crate::model::{reduced_terms, ReducedTerms, WmmParams};

/// Gains and options of one agent's controller. Defaults: `docs/parameters.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentGains {
    /// Eq. (15). Default k_p = 100, k_v = 20, k_f = 0.5.
    pub ee: ImpedanceGains,
    /// Eq. (19). Default k_ap = 16, k_av = 8.
    pub base: BaseGains,
    /// How the base task enters the null space. Default: strictly prioritized.
    pub null_space: NullSpaceMode,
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
            force_filter_time: 0.01,
            singularity_threshold: 1e-3,
        }
    }
}

impl AgentGains {
    /// Checks gains are finite and non-negative.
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

/// What one agent measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors {
    /// Joint, wheel and base pose coordinates (odometry / localization).
    pub q: Q,
    /// Wheel and joint rates.
    pub nu: Nu,
    /// Wrist force sensor: the force the end-effector applies to the payload, world frame, N.
    pub wrist_force: Vec2,
}

/// What one agent is asked to do.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AgentCommand {
    /// Desired end-effector path.
    pub ee: PointReference,
    /// Desired force of the end-effector on the payload, F_d of eq. (15).
    pub ee_force: Vec2,
    /// Desired path of the look-ahead point P_a.
    pub base: PointReference,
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

    /// One control period: sensors and command in, torques out. Errors only on a non-finite state.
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
        let f_meas = match self.filtered_force {
            None => s.wrist_force,
            Some(f) => f + (s.wrist_force - f) * self.filter_alpha,
        };
        self.filtered_force = Some(f_meas);
        let chol = Chol4::new(&t.mass).ok_or_else(|| Error::NonFinite {
            quantity: "agent state (q, nu)".into(),
        })?;
        let g = &self.gains;
        let thr = g.singularity_threshold;

        // primary task: end-effector hybrid impedance, eqs. (14)-(15)
        let j = &t.ee.jacobian;
        let os = OperationalSpace::new(&chol, j, thr);
        let u = hybrid_impedance(
            &g.ee,
            &c.ee,
            &c.ee_force,
            &t.ee.position,
            &(j * s.nu),
            &f_meas,
        );
        let f1 = os.lambda * (u - t.ee.bias) + os.jbar.transpose() * t.bias + c.ee_force;
        let tau1 = j.transpose() * f1;

        // secondary task: look-ahead point, eqs. (16)-(19)
        let ja = &t.lookahead.jacobian;
        let ua = lookahead_acceleration(&g.base, &c.base, &t.lookahead.position, &(ja * s.nu));
        // acceleration the primary command produces (with the measured contact force)
        let nudot1 = chol.solve(&(tau1 - t.bias - j.transpose() * f_meas));
        let nproj = os.null_space_projector(j);
        let (tau, base_condition) = match g.null_space {
            NullSpaceMode::Prioritized => {
                let ja1: Jac2x4 = ja * nproj;
                let os2 = OperationalSpace::new(&chol, &ja1, thr);
                let f2 = os2.lambda * (ua - t.lookahead.bias - ja * nudot1);
                (tau1 + ja1.transpose() * f2, os2.condition)
            }
            NullSpaceMode::Paper => {
                let phi: Mat2 = ja.fixed_view::<2, 2>(0, 0).into_owned();
                let phi_inv = phi.try_inverse().ok_or_else(|| Error::Singular {
                    what: "Phi of eq. (17)".into(),
                })?;
                let zdd = phi_inv * (ua - t.lookahead.bias);
                let acc = Nu::new(zdd[0], zdd[1], nudot1[2], nudot1[3]);
                let ext = j.transpose() * f_meas;
                let rows = t.mass * acc + t.bias + ext;
                let tau0 = Nu::new(rows[0], rows[1], 0.0, 0.0);
                let cond_a = {
                    let c_a = ja * chol.solve_mat(&ja.transpose());
                    super::operational_space::damped_inverse(&c_a, thr).1
                };
                (tau1 + nproj.transpose() * tau0, cond_a)
            }
        };
        if !tau.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite {
                quantity: "tau".into(),
            });
        }
        Ok(ControlOutput {
            tau,
            ee_acceleration: u,
            ee_condition: os.condition,
            base_condition,
            wrist_force_filtered: f_meas,
        })
    }
}
