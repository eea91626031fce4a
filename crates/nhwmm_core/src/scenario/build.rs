//! Building a scenario: the closed-chain plant, the shared plan and each agent's controller,
//! and the initial state (payload offset from its reference, bases offset from their paths, arms
//! by inverse kinematics, at rest).

use super::{Scenario, Setup};
use crate::control::avoidance::Reach;
use crate::control::{AgentController, Avoidance, CooperativeAgent, PayloadEstimator, SharedPlan};
use crate::error::Result;
use crate::math::{rotate, unit, Vec2};
use crate::model::arm_inverse_kinematics;
use crate::payload::VirtualLinkage;
use crate::plant::{Collective, StateLayout};
use crate::reference::LineSine;
use std::sync::Arc;

impl Scenario {
    /// Builds the plant, the controllers and the initial state.
    pub fn build(&self) -> Result<Setup> {
        self.validate()?;
        let grasps: Vec<Vec2> = self.agents.iter().map(|a| a.grasp).collect();
        let linkage = VirtualLinkage::new(&grasps)?;
        let collective = Collective {
            agents: self.agents.iter().map(|a| a.params).collect(),
            payload: self.payload,
            grasps: grasps.clone(),
            baumgarte: self.baumgarte,
        };
        collective.validate()?;
        let plan = Arc::new(SharedPlan {
            payload_model: self.payload_estimate,
            adaptation: self.adaptation,
            gains: self.payload_gains,
            reference: self.reference.clone(),
            internal_desired: match self.squeeze {
                Some(sq) => linkage.squeeze_tensions(sq).0,
                None => self.internal_force.clone(),
            },
            linkage,
        });
        // initial state: payload offset from its reference, bases offset from their paths, arms by IK
        let n = self.agents.len();
        let layout = StateLayout::collective(n);
        let mut x0 = vec![0.0; layout.len()];
        let pose0 = self.reference.at(0.0).pose + self.initial_payload_offset;
        x0[0..3].copy_from_slice(pose0.as_slice());
        let mut controllers = Vec::with_capacity(n);
        for (i, a) in self.agents.iter().enumerate() {
            let heading = a.initial_heading.unwrap_or_else(|| {
                if a.base_velocity.norm() > 0.0 {
                    a.base_velocity.y.atan2(a.base_velocity.x)
                } else {
                    0.0
                }
            });
            let pa = a.base_start + a.initial_base_offset;
            let cm = pa - unit(heading) * a.params.lookahead;
            let target = Vec2::new(pose0.x, pose0.y) + rotate(pose0.z, a.grasp);
            let (t1, t2) =
                arm_inverse_kinematics(&a.params, (cm.x, cm.y, heading), target, a.elbow, i)?;
            let o = layout.agent(i);
            x0[o..o + 7].copy_from_slice(&[cm.x, cm.y, heading, 0.0, 0.0, t1, t2]);
            controllers.push(CooperativeAgent {
                index: i,
                plan: plan.clone(),
                low_level: AgentController::new(a.model, self.agent_gains, self.run.dt)?,
                base_reference: LineSine::line(a.base_start, a.base_velocity),
                estimator: PayloadEstimator::new(
                    self.payload_estimate,
                    &self.payload_gains,
                    &self.adaptation,
                    self.run.dt,
                ),
                avoidance: self.avoidance.enabled.then(|| Avoidance {
                    settings: self.avoidance.settings,
                    reach: Reach::new(
                        a.model.link1_length,
                        a.model.link2_length,
                        a.model.mount_offset - a.model.lookahead,
                    ),
                    reading: Default::default(),
                }),
                shape: self.formation_scale.clone().map(Arc::new),
            });
        }
        // before the run: can every base pass the obstacles? (avoidance on)
        self.check_passage()?;
        self.check_formation_reach(&controllers)?;
        Ok(Setup {
            collective,
            agents: controllers,
            plan,
            x0,
            run: self.run,
            surroundings: self
                .has_surroundings()
                .then(|| (self.obstacles.clone(), self.avoidance)),
            sensors: self.sensors,
            motors: self.motors,
        })
    }

    /// Does a run of this scenario sense and record obstacles and other bases?
    pub fn has_surroundings(&self) -> bool {
        !self.obstacles.is_empty() || self.avoidance.enabled
    }
}
