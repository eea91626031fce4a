//! Building a scenario: the closed-chain plant, the shared plan and each agent's controller,
//! and the initial state (payload offset from its reference, bases offset from their paths, arms
//! by inverse kinematics, at rest).

use super::{BasePathSpec, Scenario, Setup};
use crate::base_path::{BasePath, Carrier};
use crate::control::avoidance::Reach;
use crate::control::{AgentController, Avoidance, CooperativeAgent, PayloadEstimator, SharedPlan};
use crate::error::Result;
use crate::math::{rotate, unit, Vec2};
use crate::model::arm_inverse_kinematics;
use crate::payload::VirtualLinkage;
use crate::plant::{Collective, StateLayout};
use std::sync::Arc;

/// Step of the search for the first motion of a base path that starts at rest, s.
const HEADING_SEARCH_STEP: f64 = 0.01;

impl Scenario {
    /// The desired path of every agent's look-ahead point: derived from the payload's carrier
    /// ([`crate::base_path`]) or the agent's straight line.
    pub fn base_paths(&self) -> Vec<BasePath> {
        let carrier = Arc::new(Carrier::of(
            &self.reference.position,
            &self.reference.heading,
        ));
        self.agents
            .iter()
            .map(|a| match a.base_path {
                BasePathSpec::Derived { offset } => BasePath::derived(&carrier, offset),
                BasePathSpec::Line { start, velocity } => {
                    BasePath::Line(crate::reference::LineSine::line(start, velocity))
                }
            })
            .collect()
    }

    /// Each agent's base heading at t = 0: its `initial_heading`, else the direction its base
    /// path starts in ([`BasePath::initial_heading`]).
    pub fn initial_headings(&self, paths: &[BasePath]) -> Vec<f64> {
        self.agents
            .iter()
            .zip(paths)
            .map(|(a, b)| {
                a.initial_heading
                    .unwrap_or_else(|| b.initial_heading(self.run.duration, HEADING_SEARCH_STEP))
            })
            .collect()
    }

    /// Builds the plant, the controllers and the initial state, after the reach check
    /// ([`Scenario::check_reach`]).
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
        let base_paths = self.base_paths();
        let headings = self.initial_headings(&base_paths);
        self.check_reach(&base_paths, &headings)?;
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
        for (((i, a), base), heading) in
            self.agents.iter().enumerate().zip(base_paths).zip(headings)
        {
            let pa = base.at(0.0).position + a.initial_base_offset;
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
                base_reference: base,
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
