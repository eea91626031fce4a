//! The rapier world of a collective, body by body, from the same [`Collective`] (every agent's
//! [`WmmParams`](crate::model::WmmParams), the payload, the grasps) and initial state as the
//! analytic plant. The planar masses and yaw inertias are exactly `WmmParams`'; what the plane
//! leaves out (heights, caster layout, roll and pitch inertias, contact stiffness) is
//! [`Dimensions`], documented in `docs/rapier.md`.
//!
//! Per agent: a base (no collider of its own), two wheels on revolute joints about the base's
//! lateral axis, rolling on the ground by friction contact (spheres of the wheel radius, one point
//! contact each), two frictionless casters fixed to the base, link 1 on a revolute joint about
//! the vertical at the shoulder, link 2 on one at the elbow. The payload hangs on every
//! end-effector by a grasp joint that closes the loop: agent 0's a revolute joint about the
//! vertical (it also fixes the payload's tilt), every other agent's a ball joint (free in every
//! rotation), so that each grasp is the planar pin of the analytic model. Every grasp carries
//! vertical load, so the loop through the ground is over-constrained vertically and the solver's
//! compliance shares the payload's weight (with horizontal-only pins on agents 1.., agent 0 alone
//! carried it and formation(8)'s 8 kg tipped its base over within 0.13 s). All joints are impulse
//! joints (a rapier multibody is a tree and reports no loop reactions).

use super::convert::{planar_at, vector, yaw_rotation};
use super::RapierSettings;
use crate::error::{Error, Result};
use crate::math::{perp, unit, Vec2};
use crate::plant::{Collective, StateLayout};
use rapier3d_f64::dynamics::{
    CoefficientCombineRule, GenericJointBuilder, ImpulseJointHandle, IntegrationParameters,
    JointAxesMask, MassProperties, RevoluteJointBuilder, RigidBodyBuilder, RigidBodyHandle,
    SpringCoefficients,
};
use rapier3d_f64::geometry::{
    ColliderBuilder, ColliderHandle, Group, InteractionGroups, InteractionTestMode,
};
use rapier3d_f64::math::{Pose, Vector};
use rapier3d_f64::pipeline::PhysicsWorld;

/// The 3D choices of the rapier model (what `WmmParams` does not fix). SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dimensions {
    /// Gravity, m/s^2 (along -z).
    pub gravity: f64,
    /// Height of the base's CM above the ground, m.
    pub base_height: f64,
    /// Thickness of the base plate, m: its roll and pitch inertias are `I_yaw / 2 + m t^2 / 12`
    /// (a square plate of the base's yaw inertia).
    pub base_thickness: f64,
    /// Caster ball radius, m.
    pub caster_radius: f64,
    /// The two casters' contact points from the base CM in the base frame, m (x ahead, y left).
    pub casters: [[f64; 2]; 2],
    /// Height of the arm plane (shoulder, elbow, end-effector, payload CM) above the ground, m.
    pub arm_height: f64,
    /// Radius of the links as rods, m: the inertia about a link's own axis is `m rho^2 / 2`; its
    /// pitch inertia equals its yaw inertia.
    pub link_radius: f64,
    /// Contact stiffness with the ground: rapier's contact softness (natural frequency, Hz, and
    /// damping ratio).
    pub contact_frequency: f64,
    pub contact_damping: f64,
}

/// The dimensions the rapier plant is built with.
pub const DIMENSIONS: Dimensions = Dimensions {
    gravity: 9.81,
    base_height: 0.12,
    base_thickness: 0.10,
    caster_radius: 0.025,
    casters: [[0.30, 0.15], [0.30, -0.15]],
    arm_height: 0.30,
    link_radius: 0.03,
    contact_frequency: 5000.0,
    contact_damping: 1.0,
};

/// The rapier handles of one agent.
#[derive(Debug, Clone, Copy)]
pub struct AgentBodies {
    pub base: RigidBodyHandle,
    /// Right and left wheel (`theta_R`, `theta_L`).
    pub wheels: [RigidBodyHandle; 2],
    pub wheel_colliders: [ColliderHandle; 2],
    pub caster_colliders: [ColliderHandle; 2],
    pub link1: RigidBodyHandle,
    pub link2: RigidBodyHandle,
    /// The grasp joint (body 1: link 2, body 2: the payload).
    pub grasp: ImpulseJointHandle,
    /// The wheels' lateral offsets from the base CM in the base frame, m (`-b`, `+b`).
    pub wheel_side: [f64; 2],
}

/// A built world: the rapier sets, the handles, the ground.
pub struct World {
    pub physics: PhysicsWorld,
    pub agents: Vec<AgentBodies>,
    pub payload: RigidBodyHandle,
    pub ground: ColliderHandle,
}

/// What the wheels and casters collide with: only the ground (nothing of the robots collides
/// with anything else).
fn on_ground() -> InteractionGroups {
    InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And)
}

/// Rapier's integration parameters for a control period `dt`.
pub fn integration_parameters(dt: f64, s: &RapierSettings) -> IntegrationParameters {
    let d = DIMENSIONS;
    let soft = SpringCoefficients::new(d.contact_frequency, d.contact_damping);
    IntegrationParameters {
        dt: dt / s.substeps as f64,
        num_solver_iterations: s.iterations,
        contact_softness: soft,
        static_contact_softness: soft,
        // a rolling contact changes every step: recycling would keep stale contact points
        contact_recycling: false,
        warmstart_joints: true,
        ..IntegrationParameters::default()
    }
}

/// A joint of an agent's tree (base, wheels, links): an impulse joint. (A rapier multibody
/// would be exact in reduced coordinates, but with the grasp impulse joints attached to its
/// links it blew up in the first step; see `docs/rapier.md`.)
fn tree_joint(
    w: &mut PhysicsWorld,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    joint: RevoluteJointBuilder,
) -> Result<()> {
    w.insert_impulse_joint(parent, child, joint);
    Ok(())
}

/// Builds the world of `c` at the initial state `x0` (layout [`StateLayout`], at rest).
pub fn build(c: &Collective, x0: &[f64], dt: f64, s: &RapierSettings) -> Result<World> {
    let n = c.len();
    let layout = StateLayout::collective(n);
    if x0.len() != layout.len() {
        return Err(Error::SizeMismatch {
            quantity: "initial state".into(),
            expected: format!("{} entries (6 + 11 N)", layout.len()),
            got: format!("{}", x0.len()),
        });
    }
    let moving = (0..n).any(|i| layout.nu(x0, i).iter().any(|v| *v != 0.0))
        || layout.payload_twist(x0).iter().any(|v| *v != 0.0);
    if moving {
        return Err(Error::Config {
            key: "plant".into(),
            message: "the rapier plant starts at rest: the initial velocities must be zero".into(),
        });
    }
    let d = DIMENSIONS;
    let mut w = PhysicsWorld::new();
    w.gravity = vector(0.0, 0.0, -d.gravity);
    w.integration_parameters = integration_parameters(dt, s);

    let ground_body = w.insert_body(RigidBodyBuilder::fixed());
    let ground = w.insert_collider(
        ColliderBuilder::cuboid(1.0e3, 1.0e3, 0.5)
            .translation(vector(0.0, 0.0, -0.5))
            .friction(s.friction)
            .collision_groups(InteractionGroups::new(
                Group::GROUP_2,
                Group::GROUP_1,
                InteractionTestMode::And,
            )),
        Some(ground_body),
    );

    let pose = layout.payload_pose(x0);
    let pm = c.payload;
    let payload = w.insert_body(
        RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(
                vector(pose.x, pose.y, d.arm_height),
                yaw_rotation(pose.z),
            ))
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                pm.mass,
                vector(pm.inertia / 2.0, pm.inertia / 2.0, pm.inertia),
            ))
            .can_sleep(false),
    );

    let mut agents = Vec::with_capacity(n);
    for (i, p) in c.agents.iter().enumerate() {
        let q = layout.q(x0, i);
        let (cm, phi) = (Vec2::new(q[0], q[1]), q[2]);
        let (h, nrm) = (unit(phi), perp(unit(phi)));
        let body_pose =
            |at: Vec2, z: f64, yaw: f64| Pose::from_parts(planar_at(at, z), yaw_rotation(yaw));
        let dynamic = |pose: Pose, com: Vector, mass: f64, inertia: Vector| {
            RigidBodyBuilder::dynamic()
                .pose(pose)
                .additional_mass_properties(MassProperties::new(com, mass, inertia))
                .can_sleep(false)
        };
        // the base and its casters
        let tilt = p.base_inertia / 2.0 + p.base_mass * d.base_thickness * d.base_thickness / 12.0;
        let base = w.insert_body(dynamic(
            body_pose(cm, d.base_height, phi),
            Vector::ZERO,
            p.base_mass,
            vector(tilt, tilt, p.base_inertia),
        ));
        let caster = |xy: [f64; 2]| {
            ColliderBuilder::ball(d.caster_radius)
                .translation(vector(xy[0], xy[1], d.caster_radius - d.base_height))
                .density(0.0)
                .friction(0.0)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(on_ground())
        };
        let caster_colliders = [
            w.insert_collider(caster(d.casters[0]), Some(base)),
            w.insert_collider(caster(d.casters[1]), Some(base)),
        ];
        // the wheels: right at -b, left at +b, spinning about the base's y axis
        let wheel_side = [-p.half_track, p.half_track];
        let mut wheels = [base; 2];
        let mut wheel_colliders = [ground; 2];
        for k in 0..2 {
            let at = cm - h * p.cm_offset + nrm * wheel_side[k];
            let wheel = w.insert_body(dynamic(
                body_pose(at, p.wheel_radius, phi),
                Vector::ZERO,
                p.wheel_mass,
                vector(
                    p.wheel_diam_inertia,
                    p.wheel_spin_inertia,
                    p.wheel_diam_inertia,
                ),
            ));
            wheel_colliders[k] = w.insert_collider(
                ColliderBuilder::ball(p.wheel_radius)
                    .density(0.0)
                    .friction(s.friction)
                    .collision_groups(on_ground()),
                Some(wheel),
            );
            tree_joint(
                &mut w,
                base,
                wheel,
                RevoluteJointBuilder::new(Vector::Y)
                    .local_anchor1(vector(
                        -p.cm_offset,
                        wheel_side[k],
                        p.wheel_radius - d.base_height,
                    ))
                    .local_anchor2(Vector::ZERO)
                    .contacts_enabled(false),
            )?;
            wheels[k] = wheel;
        }
        // the arm: body origins at the joints, CMs along the links
        let (t1, t12) = (phi + q[5], phi + q[5] + q[6]);
        let shoulder = cm + h * p.mount_offset;
        let elbow = shoulder + unit(t1) * p.link1_length;
        let rod = |m: f64| m * d.link_radius * d.link_radius / 2.0;
        let link1 = w.insert_body(dynamic(
            body_pose(shoulder, d.arm_height, t1),
            vector(p.link1_com, 0.0, 0.0),
            p.link1_mass,
            vector(rod(p.link1_mass), p.link1_inertia, p.link1_inertia),
        ));
        let link2 = w.insert_body(dynamic(
            body_pose(elbow, d.arm_height, t12),
            vector(p.link2_com, 0.0, 0.0),
            p.link2_mass,
            vector(rod(p.link2_mass), p.link2_inertia, p.link2_inertia),
        ));
        tree_joint(
            &mut w,
            base,
            link1,
            RevoluteJointBuilder::new(Vector::Z)
                .local_anchor1(vector(p.mount_offset, 0.0, d.arm_height - d.base_height))
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false),
        )?;
        tree_joint(
            &mut w,
            link1,
            link2,
            RevoluteJointBuilder::new(Vector::Z)
                .local_anchor1(vector(p.link1_length, 0.0, 0.0))
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false),
        )?;
        // the grasp: agent 0 a revolute joint about the vertical, the others ball joints
        let (ee, rho) = (vector(p.link2_length, 0.0, 0.0), c.grasps[i]);
        let on_payload = vector(rho.x, rho.y, 0.0);
        let grasp = if i == 0 {
            w.insert_impulse_joint(
                link2,
                payload,
                RevoluteJointBuilder::new(Vector::Z)
                    .local_anchor1(ee)
                    .local_anchor2(on_payload)
                    .contacts_enabled(false),
            )
        } else {
            w.insert_impulse_joint(
                link2,
                payload,
                GenericJointBuilder::new(JointAxesMask::LOCKED_SPHERICAL_AXES)
                    .local_axis1(Vector::Z)
                    .local_axis2(Vector::Z)
                    .local_anchor1(ee)
                    .local_anchor2(on_payload)
                    .contacts_enabled(false),
            )
        };
        agents.push(AgentBodies {
            base,
            wheels,
            wheel_colliders,
            caster_colliders,
            link1,
            link2,
            grasp,
            wheel_side,
        });
    }
    Ok(World {
        physics: w,
        agents,
        payload,
        ground,
    })
}
