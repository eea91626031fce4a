//! [`RapierPlant`]: the rapier world as a [`Plant`]. One control period is `substeps` rapier
//! steps with the controller's torques applied as equal and opposite torques on each joint's
//! two bodies (rapier's joint motors are PD servos, not torque sources), re-applied about the
//! joints' current axes before every step.
//!
//! Timing, as the loop's table in [`crate::plant::interface`] asks: after
//! [`advance`](Plant::advance) the world is at `x_{k+1}` and every reading (state, truth, wrist
//! forces, wheel contacts) is taken there; [`begin`](Plant::begin) has nothing left to evaluate.
//! The wrist force `F_i` at `t_{k+1}` is the grasp joint's force over the period that just ended
//! with `tau_k` acting, `F(x_{k+1}, tau_k)` as on the analytic plant: rapier writes back the
//! impulse of a joint's last internal substep (`h = dt / (substeps iterations)`), so each of the
//! period's `substeps` steps contributes `impulse / h` and the reading is their mean.

use super::build::{build, integration_parameters, AgentBodies, World};
use super::convert::{body_axis, twist_angle};
use super::sensors::{self, Angles};
use super::RapierSettings;
use crate::error::Result;
use crate::math::{inverse2, rotate, wrap_angle, Chol4, Mat2, Nu, Vec2, Q};
use crate::model::reduced_terms;
use crate::model::WmmParams;
use crate::plant::interface::{AgentTruth, PayloadTruth, Plant, PlantView, WheelContacts};
use crate::plant::{AgentSensors, Collective, StateLayout};
use crate::signals::Sensors;
use rapier3d_f64::math::Vector;

/// Before t = 0 the world settles under gravity with zero torques for this long, s: the
/// contacts then carry the static loads when the controllers start (they start from the settled
/// state, a few micrometres below the analytic plant's `x_0`, see `docs/rapier.md`).
pub const SETTLE_TIME: f64 = 0.05;

/// The rapier plant: the world, its handles, and the readings of its current state.
pub struct RapierPlant {
    pub collective: Collective,
    pub settings: RapierSettings,
    world: World,
    /// The period the world's timestep was set for, s.
    dt: f64,
    /// The current state in the analytic plants' layout (read from the world).
    x: Vec<f64>,
    angles: Vec<Angles>,
    truths: Vec<AgentTruth>,
    grasp: Vec<(f64, f64)>,
    /// F_i of the last period (mean over its steps), world frame, N.
    forces: Vec<Vec2>,
    /// What each wrist sensor reads next.
    sensed: Vec<Vec2>,
    contacts: Vec<WheelContacts>,
    energy: f64,
}

impl RapierPlant {
    /// The plant of `collective` at the initial state `x0` (at rest), for control period `dt`,
    /// settled for `SETTLE_TIME` (0.05 s) with zero torques. The first wrist readings are zero.
    pub fn new(
        collective: Collective,
        x0: &[f64],
        dt: f64,
        settings: RapierSettings,
    ) -> Result<Self> {
        settings.validate()?;
        collective.validate()?;
        let world = build(&collective, x0, dt, &settings)?;
        let n = collective.len();
        let layout = StateLayout::collective(n);
        let angles = (0..n)
            .map(|i| {
                let q = layout.q(x0, i);
                [q[2], q[3], q[4], q[5], q[6]]
            })
            .collect();
        let mut plant = RapierPlant {
            collective,
            settings,
            world,
            dt,
            x: x0.to_vec(),
            angles,
            truths: vec![AgentTruth::default(); n],
            grasp: vec![(0.0, 0.0); n],
            forces: vec![Vec2::zeros(); n],
            sensed: vec![Vec2::zeros(); n],
            contacts: vec![WheelContacts::default(); n],
            energy: 0.0,
        };
        // settle under gravity, torques zero, so that the contacts carry the static loads at t = 0
        let zero = vec![Nu::zeros(); n];
        for _ in 0..(SETTLE_TIME / dt).ceil() as usize {
            plant.advance(0.0, dt, &zero)?;
        }
        plant.forces.iter_mut().for_each(|f| *f = Vec2::zeros());
        plant.read();
        Ok(plant)
    }

    /// The rapier world (bodies, joints, contacts).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// rapier's internal substep for the current period, s.
    pub fn internal_substep(&self) -> f64 {
        sensors::internal_substep(self.dt, self.settings.substeps, self.settings.iterations)
    }

    /// Applies `tau` about the joints' current axes, equal and opposite on each joint's bodies.
    fn apply_torques(&mut self, tau: &[Nu]) {
        let b = &mut self.world.physics.bodies;
        for (a, t) in self.world.agents.iter().zip(tau) {
            let axle = body_axis(b[a.base].rotation(), 1);
            let up_base = body_axis(b[a.base].rotation(), 2);
            let up_link1 = body_axis(b[a.link1].rotation(), 2);
            for h in [a.base, a.wheels[0], a.wheels[1], a.link1, a.link2] {
                b[h].reset_torques(true);
            }
            b[a.wheels[0]].add_torque(axle * t[0], true);
            b[a.wheels[1]].add_torque(axle * t[1], true);
            b[a.link1].add_torque(up_base * t[2], true);
            b[a.base].add_torque(-(axle * (t[0] + t[1]) + up_base * t[2]), true);
            b[a.link2].add_torque(up_link1 * t[3], true);
            b[a.link1].add_torque(-(up_link1 * t[3]), true);
        }
    }

    /// Reads the state, the truth and the contacts of the world as it is now.
    fn read(&mut self) {
        let n = self.collective.len();
        let layout = StateLayout::collective(n);
        let (pose, twist) = sensors::payload_state(&self.world, self.x[2]);
        self.x[0..3].copy_from_slice(pose.as_slice());
        self.x[3..6].copy_from_slice(twist.as_slice());
        let step = self.dt / self.settings.substeps as f64;
        let b = &self.world.physics.bodies;
        let payload = &b[self.world.payload];
        let mut energy = payload.kinetic_energy();
        for i in 0..n {
            let a: AgentBodies = self.world.agents[i];
            let p = &self.collective.agents[i];
            let (q, nu) = sensors::agent_state(&self.world, &a, &mut self.angles[i]);
            let o = layout.agent(i);
            self.x[o..o + 7].copy_from_slice(q.as_slice());
            self.x[o + 7..o + 11].copy_from_slice(nu.as_slice());
            let (ee, lookahead) = sensors::points(&self.world, &a, p);
            let rho = rotate(pose.z, self.collective.grasps[i]);
            let closure = ee - (pose.xy() + rho);
            self.truths[i] = AgentTruth {
                q,
                nu,
                ee,
                lookahead,
                closure_residual: closure.norm(),
                grasp_force: self.forces[i],
                inertia_along_grasp: inertia_along(p, &q, rho),
            };
            let l2 = &b[a.link2];
            let angle = twist_angle(&(l2.rotation().inverse() * *payload.rotation()), Vector::Z);
            let rate = (payload.angvel() - l2.angvel()).dot(body_axis(l2.rotation(), 2));
            self.grasp[i] = (wrap_angle(angle), rate);
            self.contacts[i] = sensors::wheel_contacts(&self.world, &a, p, step);
            for h in [a.base, a.wheels[0], a.wheels[1], a.link1, a.link2] {
                energy += b[h].kinetic_energy();
            }
        }
        self.energy = energy;
    }
}

/// `d^T Lambda d` of the agent's model at `q`: the end-effector's operational-space inertia
/// along the unit vector `d` from the payload's reference point to the grasp (`rho` rotated to
/// the world), kg; 0 for a grasp at the reference point or a singular arm.
fn inertia_along(p: &WmmParams, q: &Q, rho: Vec2) -> f64 {
    let Some(d) = rho.try_normalize(0.0) else {
        return 0.0;
    };
    let t = reduced_terms(p, q, &Nu::zeros());
    let Some(chol) = Chol4::new(&t.mass) else {
        return 0.0;
    };
    let j = &t.ee.jacobian;
    let (y0, y1) = (
        chol.forward(&j.row(0).transpose()),
        chol.forward(&j.row(1).transpose()),
    );
    let c01 = chol.inner(&y0, &y1);
    let compliance = Mat2::new(chol.inner(&y0, &y0), c01, c01, chol.inner(&y1, &y1));
    inverse2(&compliance).map_or(0.0, |lambda| d.dot(&(lambda * d)))
}

impl PlantView for RapierPlant {
    fn layout(&self) -> StateLayout {
        StateLayout::collective(self.collective.len())
    }

    fn state(&self) -> &[f64] {
        &self.x
    }

    fn sensors(&self, i: usize) -> AgentSensors {
        let t = &self.truths[i];
        AgentSensors {
            own: Sensors {
                q: t.q,
                nu: t.nu,
                wrist_force: self.sensed[i],
            },
            grasp_angle: self.grasp[i].0,
            grasp_rate: self.grasp[i].1,
        }
    }

    fn closure_violation(&self, limit: f64) -> Option<usize> {
        self.truths
            .iter()
            .position(|t| !(t.closure_residual <= limit))
    }

    fn truth(&self, i: usize) -> AgentTruth {
        self.truths[i]
    }

    fn arm_joints(&self, i: usize) -> (Vec2, Vec2) {
        sensors::arm_joints(&self.world, &self.world.agents[i])
    }

    fn payload(&self) -> Option<PayloadTruth> {
        let l = self.layout();
        Some(PayloadTruth {
            pose: l.payload_pose(&self.x),
            twist: l.payload_twist(&self.x),
        })
    }

    /// F_i over the period that ended at `x_k` (zero at the start).
    fn grasp_forces(&self) -> &[Vec2] {
        &self.forces
    }

    /// Of every body: translation and rotation (roll, pitch and the wheels' spin included), J.
    fn kinetic_energy(&self) -> f64 {
        self.energy
    }

    fn reports_wheel_contacts(&self) -> bool {
        true
    }

    fn wheel_contacts(&self, i: usize) -> Option<WheelContacts> {
        Some(self.contacts[i])
    }
}

impl Plant for RapierPlant {
    /// The readings of `x_k` were taken when the world got there: nothing to evaluate.
    fn begin(&mut self, _t: f64, _dt: f64, _tau: &[Nu]) -> Result<()> {
        Ok(())
    }

    fn advance(&mut self, _t: f64, dt: f64, tau: &[Nu]) -> Result<()> {
        if dt != self.dt {
            self.dt = dt;
            self.world.physics.integration_parameters = integration_parameters(dt, &self.settings);
        }
        let h = self.internal_substep();
        for f in self.forces.iter_mut() {
            *f = Vec2::zeros();
        }
        let steps = self.settings.substeps;
        for _ in 0..steps {
            self.apply_torques(tau);
            self.world.physics.step();
            for (f, a) in self.forces.iter_mut().zip(&self.world.agents) {
                *f += sensors::grasp_impulse(&self.world, a) / (h * steps as f64);
            }
        }
        self.read();
        Ok(())
    }

    fn sample_sensors(&mut self, _tau: &[Nu]) -> Result<()> {
        self.sensed.copy_from_slice(&self.forces);
        Ok(())
    }
}
