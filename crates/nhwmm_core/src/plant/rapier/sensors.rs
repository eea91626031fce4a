//! What the rapier world reads as nhwmm's quantities: each agent's `q` and `nu` from its bodies'
//! poses and velocities, the wrist force from the grasp joint's impulse, the wheels' slip and
//! normal force from their contacts (`docs/rapier.md`).

use super::build::{AgentBodies, World};
use super::convert::{body_axis, heading, planar, twist_angle, vector};
use crate::math::{wrap_angle, Nu, Vec2, Vec3, Q};
use crate::model::WmmParams;
use crate::plant::WheelContacts;
use rapier3d_f64::dynamics::{ImpulseJointHandle, RigidBody};
use rapier3d_f64::math::Vector;
use rapier3d_f64::pipeline::PhysicsWorld;

/// The angles read from rotations, each unwrapped continuously from the last reading:
/// `[phi, theta_R, theta_L, theta_1, theta_2]`.
pub type Angles = [f64; 5];

/// `previous + wrap(raw - previous)`: the continuous angle nearest `previous`.
#[inline]
fn unwrap(previous: f64, raw: f64) -> f64 {
    previous + wrap_angle(raw - previous)
}

/// Agent `a`'s `q` and `nu`; `angles` (the last reading) is updated.
///
/// `x, y`: the base body's CM; `phi`: the heading of its x axis; `theta_R`, `theta_L`: the
/// wheels' rotation relative to the base about its lateral axis; `theta_1`: link 1's relative to
/// the base, `theta_2`: link 2's relative to link 1, about their joints' axes. `nu`: the same
/// relative rotations' rates (relative angular velocity along the joint axis).
pub fn agent_state(w: &World, a: &AgentBodies, angles: &mut Angles) -> (Q, Nu) {
    let b = &w.physics.bodies;
    let (base, l1, l2) = (&b[a.base], &b[a.link1], &b[a.link2]);
    let (wr, wl) = (&b[a.wheels[0]], &b[a.wheels[1]]);
    let rb = *base.rotation();
    let (axle, up_b, up_1) = (
        body_axis(&rb, 1),
        body_axis(&rb, 2),
        body_axis(l1.rotation(), 2),
    );
    let rel = |child: &RigidBody, parent: &RigidBody, axis: Vector| {
        twist_angle(&(parent.rotation().inverse() * *child.rotation()), axis)
    };
    let raw = [
        heading(&rb),
        rel(wr, base, Vector::Y),
        rel(wl, base, Vector::Y),
        rel(l1, base, Vector::Z),
        rel(l2, l1, Vector::Z),
    ];
    for (a, r) in angles.iter_mut().zip(raw) {
        *a = unwrap(*a, r);
    }
    let p = base.translation();
    let q = Q::from_column_slice(&[
        p.x, p.y, angles[0], angles[1], angles[2], angles[3], angles[4],
    ]);
    let wb = base.angvel();
    let nu = Nu::new(
        (wr.angvel() - wb).dot(axle),
        (wl.angvel() - wb).dot(axle),
        (l1.angvel() - wb).dot(up_b),
        (l2.angvel() - l1.angvel()).dot(up_1),
    );
    (q, nu)
}

/// The payload's pose `[x_o, y_o, psi]` (psi unwrapped from `psi_previous`) and twist.
pub fn payload_state(w: &World, psi_previous: f64) -> (Vec3, Vec3) {
    let p = &w.physics.bodies[w.payload];
    let (t, v, om) = (p.translation(), p.linvel(), p.angvel());
    let psi = unwrap(psi_previous, heading(p.rotation()));
    (Vec3::new(t.x, t.y, psi), Vec3::new(v.x, v.y, om.z))
}

/// The end-effector (the grasp joint's anchor on link 2) and the look-ahead point P_a, world
/// frame, projected on the plane.
pub fn points(w: &World, a: &AgentBodies, p: &WmmParams) -> (Vec2, Vec2) {
    let b = &w.physics.bodies;
    let ee = b[a.link2]
        .position()
        .transform_point(vector(p.link2_length, 0.0, 0.0));
    let pa = b[a.base]
        .position()
        .transform_point(vector(p.lookahead, 0.0, 0.0));
    (planar(ee), planar(pa))
}

/// The shoulder and elbow (the origins of links 1 and 2), projected on the plane.
pub fn arm_joints(w: &World, a: &AgentBodies) -> (Vec2, Vec2) {
    let b = &w.physics.bodies;
    (
        planar(b[a.link1].translation()),
        planar(b[a.link2].translation()),
    )
}

/// The linear impulse the grasp joint applied to the payload, world frame, horizontal part, N s
/// (see [`joint_impulse`]).
pub fn grasp_impulse(w: &World, a: &AgentBodies) -> Vec2 {
    planar(joint_impulse(&w.physics, a.grasp))
}

/// The linear impulse an impulse joint applied to its body 2 in rapier's last step, world frame,
/// N s. Rapier keeps a joint's impulses in the joint's frame on body 1, as what body 2 applies
/// to body 1: body 2 receives their negative (the read-out tests check sign and scale against
/// Newton's law).
pub fn joint_impulse(w: &PhysicsWorld, joint: ImpulseJointHandle) -> Vector {
    let j = w.impulse_joints.get(joint).expect("a joint of this world");
    let frame = *w.bodies[j.body1()].rotation() * j.data.local_frame1.rotation;
    -(frame * vector(j.impulses[0], j.impulses[1], j.impulses[2]))
}

/// Agent `a`'s wheel contacts; `step` is rapier's step `dt / substeps` (a contact pair's impulse
/// is the total over the step's internal substeps).
pub fn wheel_contacts(w: &World, a: &AgentBodies, p: &WmmParams, step: f64) -> WheelContacts {
    let b = &w.physics.bodies;
    let base = &b[a.base];
    let h = body_axis(base.rotation(), 0);
    let fwd = Vec2::new(h.x, h.y).normalize();
    let left = Vec2::new(-fwd.y, fwd.x);
    let mut out = WheelContacts::default();
    for k in 0..2 {
        let wheel = &b[a.wheels[k]];
        let contact = wheel.translation() - vector(0.0, 0.0, p.wheel_radius);
        let v = planar(wheel.velocity_at_point(contact));
        out.slip[k] = [v.dot(&fwd), v.dot(&left)];
        out.normal_force[k] = normal_impulse(w, a.wheel_colliders[k]) / step;
    }
    out
}

/// The vertical impulse of the ground on collider `c` over rapier's last step, N s.
pub fn normal_impulse(w: &World, c: rapier3d_f64::geometry::ColliderHandle) -> f64 {
    // the ground only pushes up: the magnitude of the pair's (vertical) impulse
    w.physics
        .narrow_phase
        .contact_pair(c, w.ground)
        .map_or(0.0, |pair| pair.total_impulse().z.abs())
}

/// The internal substep of rapier's solver for a control period `dt`, s.
pub fn internal_substep(dt: f64, substeps: usize, iterations: usize) -> f64 {
    dt / (substeps * iterations) as f64
}
