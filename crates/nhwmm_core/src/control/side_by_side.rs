//! The decentralized controllers of four agents side by side, for the SIMD kernel builds
//! (`kernel = "sse2" | "avx2" | "auto"`).
//!
//! Each agent still computes from its own sensors and state alone; what is shared is the
//! instruction stream. Per group of up to four agents, one period is
//!
//! | part | how | |
//! |---|---|---|
//! | the model terms `M~`, `h~`, `J`, `Jdot nu`, P_a (`reduced_terms`) and the payload estimate from the agent's own end-effector and grasp joint | four lanes | [`TermsKernel`] |
//! | eq. (8), share of eq. (6), command, avoidance, wrist filter | agent by agent | [`CooperativeAgent::begin`] |
//! | the torques of eqs. (14), (19), prioritized form | four lanes | [`PrioritizedKernel`] |
//! | the torques of every agent of a group with an agent on the paper's projected forms (eqs. 16-17) | agent by agent | [`AgentController::torques`](super::AgentController::torques) |
//! | output | agent by agent | [`CooperativeAgent::finish`] |
//!
//! The middle part branches on each agent's own settings (its estimator, avoidance, shape) and
//! stays scalar. Every lane computes bitwise what [`CooperativeAgent::control_at`] computes but
//! for the sines and cosines of the first part, which are the lanes' own
//! ([`crate::lanes::sincos`], within 2 ulp of the platform's).

use super::agent::{non_finite_state, LawInputs};
use super::base_tracking::NullSpaceMode;
use super::cooperative::{
    payload_sighting, CooperativeAgent, CooperativeOutput, PayloadSighting, Stage,
};
use super::payload::PoseReference;
use super::prioritized::prioritized_torques;
use crate::error::Error;
use crate::lanes::isa::{Isa, LaneKernel};
use crate::lanes::{F64x4, Real};
use crate::math::{Ldl, M2x4, Nu, Rot2, Vec2, Vec3, V2, V4, V7};
use crate::model::{reduced_terms, PointKinematics, ReducedTerms, WmmParams};
use crate::signals::AgentSensors;

/// Agents per group: the lanes of [`F64x4`].
pub const GROUP: usize = F64x4::LANES;

/// The model terms of four agents (their controllers' models) at their sensed states, and
/// each agent's payload estimate from its own end-effector and grasp joint.
pub struct TermsKernel {
    pub params: WmmParams<F64x4>,
    pub q: V7<F64x4>,
    pub nu: V4<F64x4>,
    pub grasp_angle: F64x4,
    pub grasp_rate: F64x4,
    /// Each agent's grasp point, payload frame.
    pub rho: V2<F64x4>,
}

impl LaneKernel for TermsKernel {
    type Output = (ReducedTerms<F64x4>, PayloadSighting<F64x4>);
    #[inline(always)]
    fn run(self) -> Self::Output {
        let terms = reduced_terms(&self.params, &self.q, &self.nu);
        let sighting = payload_sighting(
            &self.params,
            &self.q,
            &self.nu,
            self.grasp_angle,
            self.grasp_rate,
            &terms.ee,
            self.rho,
        );
        (terms, sighting)
    }
}

/// The prioritized torques of four agents (eqs. 14, 19 through `J_a N`), with both tasks'
/// condition numbers and the lanes whose `M~` is not positive definite.
pub struct PrioritizedKernel<'a> {
    pub terms: &'a ReducedTerms<F64x4>,
    pub inputs: LawInputs<F64x4>,
    pub threshold: F64x4,
}

impl LaneKernel for PrioritizedKernel<'_> {
    type Output = (V4<F64x4>, F64x4, F64x4, u32);
    #[inline(always)]
    fn run(self) -> Self::Output {
        let (chol, bad) = Ldl::<4, F64x4>::factor(&self.terms.mass);
        let i = &self.inputs;
        let (tau, ee_condition, base_condition) = prioritized_torques(
            &chol,
            self.terms,
            &i.ee_acceleration,
            &i.lookahead_acceleration,
            &i.force_feedforward,
            &i.force_measured,
            self.threshold,
        );
        (tau, ee_condition, base_condition, bad)
    }
}

/// One period of a group of 1 to [`GROUP`] agents, `agents[k]` reading `sensors[k]`, compiled
/// for `isa`; `emit(k, output)` receives each agent's output in order. `reference(agent)` is
/// the plan's reference at `t` for that agent. On failure, the first failing agent's index in
/// the group and its error (agents after it have begun their period: their filters and
/// estimators have advanced; the run stops there).
pub fn control_group<I: Isa>(
    isa: I,
    agents: &mut [CooperativeAgent],
    t: f64,
    reference: impl Fn(&CooperativeAgent) -> PoseReference,
    sensors: &[AgentSensors],
    mut emit: impl FnMut(usize, CooperativeOutput),
) -> std::result::Result<(), (usize, Error)> {
    let m = agents.len();
    assert!(
        (1..=GROUP).contains(&m) && sensors.len() == m,
        "a group holds 1 to {GROUP} agents and their readings"
    );
    // lanes beyond the group repeat its last agent (their results are not read)
    let lane = |k: usize| k.min(m - 1);
    let own = |k: usize| &sensors[lane(k)].own;
    let rho = |k: usize| {
        let a = &agents[lane(k)];
        a.plan.linkage.grasps()[a.index]
    };
    let lanes = isa.run(TermsKernel {
        params: WmmParams::<F64x4>::gather(|k| agents[lane(k)].low_level.model()),
        q: V7::from_fn(|j, _| F64x4::from_fn(|k| own(k).q[j])),
        nu: V4::from_fn(|j, _| F64x4::from_fn(|k| own(k).nu[j])),
        grasp_angle: F64x4::from_fn(|k| sensors[lane(k)].grasp_angle),
        grasp_rate: F64x4::from_fn(|k| sensors[lane(k)].grasp_rate),
        rho: V2::new(F64x4::from_fn(|k| rho(k).x), F64x4::from_fn(|k| rho(k).y)),
    });

    // agent by agent up to the torques; array::from_fn walks the lanes in order
    let mut last = None;
    let stages: [Stage; GROUP] = std::array::from_fn(|k| match last {
        Some(stage) if k >= m => stage,
        _ => {
            let agent = &mut agents[k];
            let r = reference(agent);
            let (ee, lookahead) = (
                point_lane(&lanes.0.ee, k),
                point_lane(&lanes.0.lookahead, k),
            );
            let sighting = PayloadSighting {
                pose: Vec3::new(
                    lanes.1.pose.x.0[k],
                    lanes.1.pose.y.0[k],
                    lanes.1.pose.z.0[k],
                ),
                twist: Vec3::new(
                    lanes.1.twist.x.0[k],
                    lanes.1.twist.y.0[k],
                    lanes.1.twist.z.0[k],
                ),
                rot: Rot2 {
                    c: lanes.1.rot.c.0[k],
                    s: lanes.1.rot.s.0[k],
                },
            };
            let stage = agent.begin(t, &r, &sensors[k], &sighting, &ee, &lookahead);
            last = Some(stage);
            stage
        }
    });

    let prioritized = agents
        .iter()
        .all(|a| a.low_level.gains().null_space == NullSpaceMode::Prioritized);
    if prioritized {
        let inputs = |f: fn(&LawInputs) -> V2<f64>| {
            V2::new(
                F64x4::from_fn(|k| f(&stages[k].inputs).x),
                F64x4::from_fn(|k| f(&stages[k].inputs).y),
            )
        };
        let (tau, ee_condition, base_condition, bad) = isa.run(PrioritizedKernel {
            terms: &lanes.0,
            inputs: LawInputs {
                ee_acceleration: inputs(|i| i.ee_acceleration),
                lookahead_acceleration: inputs(|i| i.lookahead_acceleration),
                force_feedforward: inputs(|i| i.force_feedforward),
                force_measured: inputs(|i| i.force_measured),
            },
            threshold: F64x4::from_fn(|k| agents[lane(k)].low_level.gains().singularity_threshold),
        });
        for (k, agent) in agents.iter().enumerate() {
            let torques = if bad & (1 << k) != 0 {
                Err(non_finite_state())
            } else {
                Ok((
                    Nu::new(tau[0].0[k], tau[1].0[k], tau[2].0[k], tau[3].0[k]),
                    ee_condition.0[k],
                    base_condition.0[k],
                ))
            };
            let output = agent.finish(&stages[k], torques, &sensors[k]);
            emit(k, output.map_err(|e| (k, e))?);
        }
    } else {
        // the paper's projected forms (eqs. 16-17), agent by agent
        for (k, agent) in agents.iter().enumerate() {
            let torques = agent
                .low_level
                .torques(&terms_lane(&lanes.0, k), &stages[k].inputs);
            let output = agent.finish(&stages[k], torques, &sensors[k]);
            emit(k, output.map_err(|e| (k, e))?);
        }
    }
    Ok(())
}

/// Lane `k` of four agents' task point.
#[inline(always)]
fn point_lane(p: &PointKinematics<F64x4>, k: usize) -> PointKinematics {
    let mut jacobian = M2x4::zeros();
    for (to, from) in jacobian.iter_mut().zip(p.jacobian.iter()) {
        *to = from.0[k];
    }
    PointKinematics {
        position: Vec2::new(p.position.x.0[k], p.position.y.0[k]),
        jacobian,
        bias: Vec2::new(p.bias.x.0[k], p.bias.y.0[k]),
    }
}

/// Lane `k` of four agents' model terms.
fn terms_lane(t: &ReducedTerms<F64x4>, k: usize) -> ReducedTerms {
    ReducedTerms {
        mass: t.mass.map(|v| v.0[k]),
        bias: t.bias.map(|v| v.0[k]),
        ee: point_lane(&t.ee, k),
        lookahead: point_lane(&t.lookahead, k),
        qdot: t.qdot.map(|v| v.0[k]),
    }
}
