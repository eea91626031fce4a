//! The one recording path of every run: what the plant's truth and the controllers' outputs give
//! at each recorded period start, into a columnar [`Record`].
//!
//! Every run records `t`, `q` (7), `nu` (4), `tau` (4), `ee`, `ee_desired`, `base`,
//! `base_desired` (2 each), `kinetic_energy`, `ee_condition`, `base_condition`. A run whose
//! agents carry a payload gives the per-agent signals an agent axis (`q`: (N, 7)) and records
//! the payload and force signals too (`payload_pose`, `grasp_force`, `internal_force`, ...:
//! `docs/results.md`); a single agent's signals have no agent axis.

use super::controllers::{AgentOutput, Controllers};
use super::surroundings::Surroundings;
use crate::control::SharedPlan;
use crate::plant::PlantView;
use crate::record::{Record, SignalId};

/// The signals of a run carrying a payload, besides the common ones.
struct PayloadSignals {
    payload_pose: SignalId,
    payload_pose_desired: SignalId,
    payload_twist: SignalId,
    payload_pose_estimate: SignalId,
    shoulder: SignalId,
    elbow: SignalId,
    grasp_force: SignalId,
    grasp_force_desired: SignalId,
    wrist_force: SignalId,
    wrist_force_raw: SignalId,
    grasp_angle: SignalId,
    grasp_rate: SignalId,
    ee_inertia_along_grasp: SignalId,
    internal_force: SignalId,
    internal_force_desired: SignalId,
    closure_residual: SignalId,
}

/// The payload-inertia estimates each agent's payload law used (control::payload_estimation):
/// `payload_mass_estimate`, `payload_inertia_estimate`, (N) per sample, recorded for every run
/// with a payload (constant when the adaptation is off).
struct EstimateSignals {
    mass: SignalId,
    inertia: SignalId,
}

impl EstimateSignals {
    fn declare(rec: &mut Record, n: usize) -> Self {
        EstimateSignals {
            mass: rec.add("payload_mass_estimate", &[n]),
            inertia: rec.add("payload_inertia_estimate", &[n]),
        }
    }

    #[inline]
    fn record(&self, rec: &mut Record, c: &crate::control::CooperativeOutput) {
        rec.push1(self.mass, c.payload_estimate.mass);
        rec.push1(self.inertia, c.payload_estimate.inertia);
    }
}

/// What the controllers and motors gave in a period: each agent's output, the torques applied
/// (after the motors' limits), commanded, and the saturation flags (1 where a motor clipped).
pub(crate) struct Torques<'a, O> {
    pub outputs: &'a [O],
    pub applied: &'a [crate::math::Nu],
    pub commanded: &'a [crate::math::Nu],
    pub saturated: &'a [crate::math::Nu],
}

/// The motors' signals (sim::sensing), recorded when the motors have torque limits:
/// `tau_commanded` (the controller's torques; `tau` is then what the motors applied) and
/// `saturated` (1 where a motor clipped its command, else 0), both (N, 4) / (4).
struct MotorSignals {
    tau_commanded: SignalId,
    saturated: SignalId,
}

impl MotorSignals {
    fn declare(rec: &mut Record, shape: &[usize]) -> Self {
        MotorSignals {
            tau_commanded: rec.add("tau_commanded", shape),
            saturated: rec.add("saturated", shape),
        }
    }

    #[inline]
    fn record<O>(&self, rec: &mut Record, torques: &Torques<'_, O>, i: usize) {
        rec.push(self.tau_commanded, torques.commanded[i].as_slice());
        rec.push(self.saturated, torques.saturated[i].as_slice());
    }
}

/// Signal ids of a run.
pub(crate) struct Signals {
    t: SignalId,
    q: SignalId,
    nu: SignalId,
    tau: SignalId,
    ee: SignalId,
    ee_desired: SignalId,
    base: SignalId,
    base_desired: SignalId,
    kinetic_energy: SignalId,
    ee_condition: SignalId,
    base_condition: SignalId,
    payload: Option<PayloadSignals>,
    estimates: Option<EstimateSignals>,
    motors: Option<MotorSignals>,
    wheels: Option<WheelSignals>,
    avoidance: Option<AvoidanceSignals>,
}

/// The signals of a run with obstacles or collision avoidance (`docs/results.md`), each (N).
struct AvoidanceSignals {
    clearance_obstacle: SignalId,
    clearance_agents: SignalId,
    avoidance_active: SignalId,
    avoidance_infeasible: SignalId,
}

/// The wheel-contact signals of a plant that models them ([`PlantView::reports_wheel_contacts`]):
/// `wheel_slip` (N, 2, 2), m/s, per wheel (right, left) its rolling and lateral slip velocity,
/// and `wheel_normal_force` (N, 2), N.
pub(crate) struct WheelSignals {
    slip: SignalId,
    normal_force: SignalId,
}

impl WheelSignals {
    /// Declares the wheel signals of `n` agents.
    pub(crate) fn declare(rec: &mut Record, n: usize) -> Self {
        WheelSignals {
            slip: rec.add("wheel_slip", &[n, 2, 2]),
            normal_force: rec.add("wheel_normal_force", &[n, 2]),
        }
    }

    /// Records every agent's wheel contacts at the period start.
    fn sample<P: PlantView>(&self, rec: &mut Record, plant: &P, n: usize) {
        for i in 0..n {
            let c = plant.wheel_contacts(i).unwrap_or_default();
            rec.push(
                self.slip,
                &[c.slip[0][0], c.slip[0][1], c.slip[1][0], c.slip[1][1]],
            );
            rec.push(self.normal_force, &c.normal_force);
        }
    }
}

impl Signals {
    /// Declares the signals of a run of `n` agents; `internal` is `Some(M)` (the number of
    /// virtual members) when they carry a payload; `motors` when the motors have torque limits.
    pub(crate) fn declare(
        rec: &mut Record,
        n: usize,
        internal: Option<usize>,
        motors: bool,
    ) -> Self {
        // the agent axis: (N, ...) for a collective, none for one agent alone
        let axis: &[usize] = if internal.is_some() { &[n] } else { &[] };
        let sh = |tail: &[usize]| [axis, tail].concat();
        let t = rec.add("t", &[]);
        let head = internal.map(|_| {
            (
                rec.add("payload_pose", &[3]),
                rec.add("payload_pose_desired", &[3]),
                rec.add("payload_twist", &[3]),
                rec.add("payload_pose_estimate", &sh(&[3])),
            )
        });
        let q = rec.add("q", &sh(&[7]));
        let nu = rec.add("nu", &sh(&[4]));
        let tau = rec.add("tau", &sh(&[4]));
        let ee = rec.add("ee", &sh(&[2]));
        let ee_desired = rec.add("ee_desired", &sh(&[2]));
        let arm = internal.map(|_| (rec.add("shoulder", &sh(&[2])), rec.add("elbow", &sh(&[2]))));
        let base = rec.add("base", &sh(&[2]));
        let base_desired = rec.add("base_desired", &sh(&[2]));
        let payload = match (head, arm, internal) {
            (Some(h), Some(a), Some(m)) => Some(PayloadSignals {
                payload_pose: h.0,
                payload_pose_desired: h.1,
                payload_twist: h.2,
                payload_pose_estimate: h.3,
                shoulder: a.0,
                elbow: a.1,
                grasp_force: rec.add("grasp_force", &sh(&[2])),
                grasp_force_desired: rec.add("grasp_force_desired", &sh(&[2])),
                wrist_force: rec.add("wrist_force", &sh(&[2])),
                wrist_force_raw: rec.add("wrist_force_raw", &sh(&[2])),
                grasp_angle: rec.add("grasp_angle", axis),
                grasp_rate: rec.add("grasp_rate", axis),
                ee_inertia_along_grasp: rec.add("ee_inertia_along_grasp", axis),
                internal_force: rec.add("internal_force", &[m]),
                internal_force_desired: rec.add("internal_force_desired", &[m]),
                closure_residual: rec.add("closure_residual", axis),
            }),
            _ => None,
        };
        Signals {
            t,
            q,
            nu,
            tau,
            ee,
            ee_desired,
            base,
            base_desired,
            kinetic_energy: rec.add("kinetic_energy", &[]),
            ee_condition: rec.add("ee_condition", axis),
            base_condition: rec.add("base_condition", axis),
            payload,
            estimates: internal.map(|_| EstimateSignals::declare(rec, n)),
            motors: motors.then(|| MotorSignals::declare(rec, &sh(&[4]))),
            wheels: None,
            avoidance: None,
        }
    }

    /// Declares the clearance and avoidance signals of a run of `n` agents with surroundings.
    pub(crate) fn declare_avoidance(&mut self, rec: &mut Record, n: usize) {
        self.avoidance = Some(AvoidanceSignals {
            clearance_obstacle: rec.add("clearance_obstacle", &[n]),
            clearance_agents: rec.add("clearance_agents", &[n]),
            avoidance_active: rec.add("avoidance_active", &[n]),
            avoidance_infeasible: rec.add("avoidance_infeasible", &[n]),
        });
    }

    /// Records the clearances of the footprints at `t` (after the surroundings observed the
    /// plant at `t`) and what each agent's avoidance term did (1 or 0).
    pub(crate) fn sample_avoidance<O: AgentOutput>(
        &self,
        rec: &mut Record,
        t: f64,
        env: &Surroundings,
        outputs: &[O],
    ) {
        let Some(sig) = &self.avoidance else { return };
        for (i, o) in outputs.iter().enumerate() {
            let c = env.clearance(i, t);
            let rep = o.avoidance().copied().unwrap_or_default();
            rec.push1(sig.clearance_obstacle, c.obstacle);
            rec.push1(sig.clearance_agents, c.agents);
            rec.push1(sig.avoidance_active, f64::from(u8::from(rep.active)));
            rec.push1(
                sig.avoidance_infeasible,
                f64::from(u8::from(rep.infeasible)),
            );
        }
    }

    /// Declares the signals of a run of this plant and these controllers.
    pub(crate) fn declare_for<P: PlantView, C: Controllers>(
        rec: &mut Record,
        plant: &P,
        controllers: &C,
        motors: bool,
    ) -> Self {
        let internal = controllers.plan().map(|p| p.linkage.n_internal());
        let n = plant.layout().agents;
        let mut signals = Signals::declare(rec, n, internal, motors);
        if plant.reports_wheel_contacts() {
            signals.wheels = Some(WheelSignals::declare(rec, n));
        }
        signals
    }

    /// Records the period start `t`: the plant's truth (after its `begin`), what each agent
    /// computed, and, with a payload, the plan's set points (`plan` with its reference pose at
    /// `t`). `internal` is scratch of M entries.
    pub(crate) fn sample<P: PlantView, O: AgentOutput>(
        &self,
        rec: &mut Record,
        t: f64,
        plant: &P,
        torques: &Torques<'_, O>,
        plan: Option<(&SharedPlan, crate::math::Vec3)>,
        internal: &mut [f64],
    ) {
        rec.push1(self.t, t);
        let payload = match (&self.payload, plant.payload(), plan) {
            (Some(sig), Some(truth), Some(plan)) => Some((sig, truth, plan)),
            _ => None,
        };
        if let Some((sig, truth, (_, desired))) = payload {
            rec.push(sig.payload_pose, truth.pose.as_slice());
            rec.push(sig.payload_twist, truth.twist.as_slice());
            rec.push(sig.payload_pose_desired, desired.as_slice());
        }
        for (i, o) in torques.outputs.iter().enumerate() {
            let truth = plant.truth(i);
            let (control, command) = (o.control(), o.command());
            if let (Some((sig, ..)), Some(c)) = (payload, o.cooperative()) {
                rec.push(sig.payload_pose_estimate, c.payload_pose.as_slice());
                let (shoulder, elbow) = plant.arm_joints(i);
                rec.push(sig.shoulder, shoulder.as_slice());
                rec.push(sig.elbow, elbow.as_slice());
                rec.push(sig.grasp_force, truth.grasp_force.as_slice());
                rec.push(sig.grasp_force_desired, command.ee_force.as_slice());
                rec.push(sig.wrist_force, control.wrist_force_filtered.as_slice());
                rec.push(sig.wrist_force_raw, c.sensors.own.wrist_force.as_slice());
                rec.push1(sig.grasp_angle, c.sensors.grasp_angle);
                rec.push1(sig.grasp_rate, c.sensors.grasp_rate);
                rec.push1(sig.ee_inertia_along_grasp, truth.inertia_along_grasp);
                rec.push1(sig.closure_residual, truth.closure_residual);
            }
            if let (Some(sig), Some(c)) = (&self.estimates, o.cooperative()) {
                sig.record(rec, c);
            }
            rec.push(self.q, truth.q.as_slice());
            rec.push(self.nu, truth.nu.as_slice());
            // the applied torque: the controller's command unless a motor saturated it
            rec.push(self.tau, torques.applied[i].as_slice());
            if let Some(sig) = &self.motors {
                sig.record(rec, torques, i);
            }
            rec.push(self.ee, truth.ee.as_slice());
            rec.push(self.ee_desired, command.ee.position.as_slice());
            rec.push(self.base, truth.lookahead.as_slice());
            rec.push(self.base_desired, command.base.position.as_slice());
            rec.push1(self.ee_condition, control.ee_condition);
            rec.push1(self.base_condition, control.base_condition);
        }
        if let Some((sig, truth, (plan, _))) = payload {
            plan.linkage
                .internal_forces(truth.pose.z, plant.grasp_forces(), internal);
            rec.push(sig.internal_force, internal);
            rec.push(sig.internal_force_desired, &plan.internal_desired);
        }
        rec.push1(self.kinetic_energy, plant.kinetic_energy());
        if let Some(w) = &self.wheels {
            w.sample(rec, plant, plant.layout().agents);
        }
    }
}
