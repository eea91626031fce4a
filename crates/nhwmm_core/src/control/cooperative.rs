//! One agent of the collective, decentralized: it estimates the payload's pose from its own
//! sensors and the known payload geometry, runs the high-level law of eq. (8) itself, keeps its own
//! share of eq. (6), and passes that to its low-level controller (eqs. 14-19). Nothing here reads
//! another agent's state.

use super::agent::{AgentController, ControlOutput, LawInputs};
use super::avoidance::{safe_acceleration, AvoidanceReport, AvoidanceSettings, Reach};
use super::payload::{resultant_wrench, PayloadGains, PayloadReference, PoseReference};
use super::payload_estimation::{Adaptation, PayloadEstimator};
use crate::base_path::BasePath;
use crate::error::Result;
use crate::formation_shape::FormationScale;
use crate::lanes::Real;
use crate::math::{perp, Nu, Rot2, Vec2, Vec3, V2, V3, V4, V7};
use crate::model::{link2_heading, link2_yaw_rate, reduced_terms, PointKinematics, WmmParams};
use crate::payload::{PayloadInertia, VirtualLinkage};
use crate::signals::{AgentCommand, AgentSensors, Proximity};
use std::sync::Arc;

/// What every agent knows before the run: the payload's geometry, its estimated inertia, the
/// payload-level gains and set points, and the shared reference.
#[derive(Debug, Clone)]
pub struct SharedPlan {
    pub linkage: VirtualLinkage,
    /// M^_o of eq. (8): the estimate, not the truth (with adaptation: the initial estimate).
    pub payload_model: PayloadInertia,
    /// Whether and how each agent adapts its estimate of M^_o (gains, bounds).
    pub adaptation: Adaptation,
    pub gains: PayloadGains,
    pub reference: PayloadReference,
    /// F_int^d: one tension per virtual member (2N - 3), N.
    pub internal_desired: Vec<f64>,
}

/// The decentralized controller of agent `index`.
#[derive(Debug, Clone)]
pub struct CooperativeAgent {
    pub index: usize,
    pub plan: Arc<SharedPlan>,
    pub low_level: AgentController,
    /// Desired path of this agent's look-ahead point (derived from the payload's or a line).
    pub base_reference: BasePath,
    /// This agent's estimate of M^_o (fixed or adaptive), run from its own payload estimate.
    pub estimator: PayloadEstimator,
    /// Collision avoidance of the base (`control.avoidance = "on"`), with the agent's latest
    /// proximity reading; `None`: off.
    pub avoidance: Option<Avoidance>,
    /// The formation's shape change (`formation_scale`): the base path pulled toward the
    /// agent's desired grasp point by `sigma(t)`; `None`: the base path as it is.
    pub shape: Option<Arc<FormationScale>>,
}

/// One agent's avoidance term: its settings and what its proximity sensor read last (set by
/// [`CooperativeAgent::sense`] before each [`CooperativeAgent::control`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Avoidance {
    pub settings: AvoidanceSettings,
    /// The arm's reach about P_a by the agent's model ([`Reach::new`]).
    pub reach: Reach,
    pub reading: Proximity,
}

/// Everything one agent computed in one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CooperativeOutput {
    pub control: ControlOutput,
    /// The agent's estimate of the payload pose and twist.
    pub payload_pose: Vec3,
    pub payload_twist: Vec3,
    /// F_o of eq. (8) as this agent computed it.
    pub wrench: Vec3,
    /// The estimate of M^_o this period's F_o used.
    pub payload_estimate: PayloadInertia,
    /// This agent's command (desired end-effector path and force, desired base path).
    pub command: AgentCommand,
    /// What the agent read this period (its own state, raw wrist force, grasp joint): everything
    /// its output depends on besides the time, its own filter state and its proximity reading.
    pub sensors: AgentSensors,
    /// What the avoidance term did (inactive when avoidance is off).
    pub avoidance: AvoidanceReport,
}

impl CooperativeAgent {
    /// The payload pose and twist from this agent's own sensors: its end-effector and the
    /// passive grasp joint, with the known grasp point.
    pub fn estimate_payload(&self, s: &AgentSensors) -> (Vec3, Vec3) {
        let t = reduced_terms(self.low_level.model(), &s.own.q, &s.own.nu);
        let sighting = self.estimate_from_terms(s, &t.ee);
        (sighting.pose, sighting.twist)
    }

    fn estimate_from_terms(&self, s: &AgentSensors, ee: &PointKinematics) -> PayloadSighting {
        payload_sighting(
            self.low_level.model(),
            &s.own.q,
            &s.own.nu,
            s.grasp_angle,
            s.grasp_rate,
            ee,
            self.plan.linkage.grasps()[self.index],
        )
    }

    /// This agent's command at time `t` given its payload estimate (the inertia estimator
    /// advances by one period).
    pub fn command(
        &mut self,
        reference: &PoseReference,
        pose: &Vec3,
        twist: &Vec3,
        t: f64,
    ) -> (AgentCommand, Vec3) {
        self.command_rotated(reference, pose, twist, &Rot2::new(pose.z), t)
    }

    fn command_rotated(
        &mut self,
        reference: &PoseReference,
        pose: &Vec3,
        twist: &Vec3,
        rot: &Rot2,
        t: f64,
    ) -> (AgentCommand, Vec3) {
        let plan = &*self.plan;
        let wrench = self
            .estimator
            .wrench_and_update(&plan.gains, reference, pose, twist);
        let ee_force =
            plan.linkage
                .agent_share_rotated(self.index, rot, &wrench, &plan.internal_desired);
        let ee = reference.point(plan.linkage.grasps()[self.index]);
        let base = match &self.shape {
            None => self.base_reference.at(t),
            Some(f) => f.apply(t, &ee, &self.base_reference.at(t)),
        };
        let cmd = AgentCommand { ee, ee_force, base };
        (cmd, wrench)
    }

    /// The proximity reading the next [`control`](Self::control) uses (ignored when avoidance
    /// is off).
    pub fn sense(&mut self, reading: &Proximity) {
        if let Some(a) = &mut self.avoidance {
            a.reading = *reading;
        }
    }

    /// One control period: estimate the payload, compute eq. (8) and this agent's share of eq. (6),
    /// then the low-level law (eqs. 14-19). The model terms are computed once.
    pub fn control(&mut self, t: f64, s: &AgentSensors) -> Result<CooperativeOutput> {
        let reference = self.plan.reference.at(t);
        self.control_at(t, &reference, s)
    }

    /// [`control`](Self::control) with the plan's reference at `t` already evaluated
    /// (`self.plan.reference.at(t)`: the same for every agent of the plan, so a caller running
    /// many agents evaluates it once).
    pub fn control_at(
        &mut self,
        t: f64,
        reference: &PoseReference,
        s: &AgentSensors,
    ) -> Result<CooperativeOutput> {
        let terms = reduced_terms(self.low_level.model(), &s.own.q, &s.own.nu);
        let sighting = self.estimate_from_terms(s, &terms.ee);
        let stage = self.begin(t, reference, s, &sighting, &terms.ee, &terms.lookahead);
        let torques = self.low_level.torques(&terms, &stage.inputs);
        self.finish(&stage, torques, s)
    }

    /// A period up to the low-level torques, from the agent's payload estimate (`sighting`,
    /// [`payload_sighting`]) and the two task points by the controller's model at the sensed
    /// state (the `ee` and `lookahead` of `reduced_terms(self.low_level.model(), q, nu)`): eq. (8) (the
    /// estimator advances), this agent's share of eq. (6), its command, the avoidance term, and
    /// the inputs of the low-level law (its wrist filter advances).
    pub fn begin(
        &mut self,
        t: f64,
        reference: &PoseReference,
        s: &AgentSensors,
        sighting: &PayloadSighting,
        ee: &PointKinematics,
        lookahead: &PointKinematics,
    ) -> Stage {
        let PayloadSighting { pose, twist, rot } = *sighting;
        let payload_estimate = self.estimator.estimate();
        let (command, wrench) = self.command_rotated(reference, &pose, &twist, &rot, t);
        let mut avoidance = AvoidanceReport {
            min_barrier: f64::INFINITY,
            ..Default::default()
        };
        let inputs = match &self.avoidance {
            None => self
                .low_level
                .law_inputs(&s.own, ee, lookahead, &command, |x| x.nominal),
            Some(a) => self
                .low_level
                .law_inputs(&s.own, ee, lookahead, &command, |x| {
                    let (safe, report) =
                        safe_acceleration(&a.settings, x, Some(&a.reach), &a.reading);
                    avoidance = report;
                    safe
                }),
        };
        Stage {
            pose,
            twist,
            wrench,
            payload_estimate,
            command,
            inputs,
            avoidance,
        }
    }

    /// The period's output from its [`begin`](Self::begin) and the low-level torques (with
    /// both tasks' condition numbers) for its inputs.
    pub fn finish(
        &self,
        stage: &Stage,
        torques: Result<(Nu, f64, f64)>,
        s: &AgentSensors,
    ) -> Result<CooperativeOutput> {
        let control = self.low_level.output(&stage.inputs, torques)?;
        let mut avoidance = stage.avoidance;
        if self.avoidance.is_some() {
            // a damped base task does not realize the safe acceleration exactly
            let damped =
                control.base_condition * self.low_level.gains().singularity_threshold > 1.0;
            avoidance.infeasible |= avoidance.active && damped;
        }
        Ok(CooperativeOutput {
            control,
            payload_pose: stage.pose,
            payload_twist: stage.twist,
            wrench: stage.wrench,
            payload_estimate: stage.payload_estimate,
            command: stage.command,
            sensors: *s,
            avoidance,
        })
    }
}

/// An agent's estimate of the payload pose and twist from its own sensors, with `R(psi)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadSighting<T: Real = f64> {
    /// `[x, y, psi]` of the payload.
    pub pose: V3<T>,
    pub twist: V3<T>,
    pub rot: Rot2<T>,
}

/// The payload pose and twist from one agent's own sensors: its end-effector `ee` by its model
/// (position and `J`), the passive grasp joint's angle and rate, and the known grasp point `rho`
/// (payload frame): `psi = phi + theta_1 + theta_2 + grasp angle`, `p_o = p_ee - R(psi) rho`,
/// `v_o = J nu - psidot z x R(psi) rho`. Written over [`Real`]: one agent or four side by side.
#[inline(always)]
pub fn payload_sighting<T: Real>(
    model: &WmmParams<T>,
    q: &V7<T>,
    nu: &V4<T>,
    grasp_angle: T,
    grasp_rate: T,
    ee: &PointKinematics<T>,
    rho: V2<T>,
) -> PayloadSighting<T> {
    // the payload heading is link 2's plus the passive grasp joint's angle
    let psi = link2_heading(q) + grasp_angle;
    let psid = link2_yaw_rate(model, nu) + grasp_rate;
    let rot = Rot2::new(psi);
    let r = rot.apply(rho);
    let pos = ee.position - r;
    let vel = ee.jacobian * nu - perp(r) * psid;
    PayloadSighting {
        pose: V3::new(pos.x, pos.y, psi),
        twist: V3::new(vel.x, vel.y, psid),
        rot,
    }
}

/// One agent's period up to its low-level torques ([`CooperativeAgent::begin`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage {
    /// The agent's estimate of the payload pose and twist.
    pub pose: Vec3,
    pub twist: Vec3,
    /// F_o of eq. (8).
    pub wrench: Vec3,
    /// The estimate of M^_o that F_o used.
    pub payload_estimate: PayloadInertia,
    pub command: AgentCommand,
    /// What the low-level torques depend on besides the model terms.
    pub inputs: LawInputs,
    /// What the avoidance term did.
    pub avoidance: AvoidanceReport,
}

/// Desired grasp force of every agent computed centrally, with the dense G^-1 of eq. (7), from the
/// true payload state: the reference the decentralized computation must equal.
pub fn central_grasp_forces(
    plan: &SharedPlan,
    t: f64,
    pose: &Vec3,
    twist: &Vec3,
) -> Result<Vec<Vec2>> {
    let reference = plan.reference.at(t);
    let wrench = resultant_wrench(&plan.payload_model, &plan.gains, &reference, pose, twist);
    let gi = plan.linkage.grasp_description_inverse(pose.z)?;
    let rhs = nalgebra::DVector::from_iterator(
        gi.ncols(),
        wrench
            .iter()
            .copied()
            .chain(plan.internal_desired.iter().copied()),
    );
    let f = gi * rhs;
    Ok((0..plan.linkage.len())
        .map(|i| Vec2::new(f[2 * i], f[2 * i + 1]))
        .collect())
}
