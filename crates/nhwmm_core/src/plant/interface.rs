//! The interface every plant implements: what the simulation loop ([`crate::sim::Simulation`])
//! asks of the physics, and nothing else. The analytic closed chain ([`super::ClosedChain`]),
//! the free single agent ([`super::FreeAgent`]) and the rapier plant (`plant::rapier`, feature
//! `rapier`) implement it; a new plant implements the same methods and runs under the same loop, controllers and record
//! (`docs/architecture.md` has the checklist).
//!
//! One control period `[t_k, t_k + dt]`, as the loop calls it:
//!
//! ```text
//! sensors(i)              each agent's reading at x_k (its wrist force: the latest sample)
//! begin(t_k, dt, tau)     evaluate at x_k with the new torques (truth and checks read this)
//! closure_violation(lim)  the first agent whose loop no longer closes, if any
//! truth(i), arm_joints(i), payload(), grasp_forces(), kinetic_energy()   recorded at t_k
//! advance(t_k, dt, tau)   x_k -> x_{k+1}, the torques held over dt
//! state()                 checked for non-finite and huge entries (named by layout())
//! sample_sensors(tau)     the wrist sensors sample at t_{k+1}, before the next torques
//! ```

use super::{AgentSensors, StateLayout};
use crate::error::Result;
use crate::lanes::Kernel;
use crate::math::{Nu, Vec2, Vec3, Q};

/// The ground truth of one agent at the period's start `t_k` (world frame), for the record.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AgentTruth {
    /// Generalized coordinates `q` (7).
    pub q: Q,
    /// Reduced velocities `nu` (4).
    pub nu: Nu,
    /// End-effector position, m.
    pub ee: Vec2,
    /// Look-ahead point P_a, m.
    pub lookahead: Vec2,
    /// `|ee_i - (x_o + R(psi) rho_i)|`, m (0 without a payload).
    pub closure_residual: f64,
    /// F_i, the force the end-effector applies to the payload, N (0 without a payload).
    pub grasp_force: Vec2,
    /// `d^T Lambda d`, kg: the end-effector's operational-space inertia along the unit vector
    /// from the payload's reference point to the grasp point (0 without a payload).
    pub inertia_along_grasp: f64,
}

/// The payload's ground truth at `t_k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadTruth {
    /// `[x_o, y_o, psi]`, m and rad.
    pub pose: Vec3,
    /// `[xdot_o, ydot_o, psidot]`.
    pub twist: Vec3,
}

/// One agent's wheel-ground contacts, for plants that model them (the rapier plant): per wheel,
/// right then left.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WheelContacts {
    /// Velocity of the wheel's material point at its contact relative to the ground, m/s:
    /// `[rolling, lateral]` (along the base's heading, and to its left). Zero when the wheel
    /// rolls without slipping, as the analytic plant's constraints make it.
    pub slip: [[f64; 2]; 2],
    /// The ground's normal force on the wheel, N.
    pub normal_force: [f64; 2],
}

/// What a plant shows of its state `x_k`: the read side of [`Plant`], all that sensing, the
/// checks and the record read. The loop's parts between its plant calls read the plant through
/// this alone, so that a batch of runs (`sim::batch`) can make the plant calls once for all of
/// them ([`super::Batch`]).
pub trait PlantView {
    /// Where the state's entries are (N, payload or not); names entries in divergence messages.
    fn layout(&self) -> StateLayout;

    /// The current state `x_k`, flat (see [`StateLayout`]).
    fn state(&self) -> &[f64];

    /// What agent i's sensors read now: its own `q`, `nu`, its wrist force (the sample of
    /// [`Plant::sample_sensors`], or the initial one) and its passive grasp joint.
    fn sensors(&self, i: usize) -> AgentSensors;

    /// The first agent whose loop-closure residual exceeds `limit` (or is not finite), if any.
    fn closure_violation(&self, limit: f64) -> Option<usize>;

    /// Agent i's ground truth at `x_k`.
    fn truth(&self, i: usize) -> AgentTruth;

    /// Agent i's shoulder (joint 1) and elbow (joint 2) positions at `x_k`, m (recorded with a
    /// payload, for the figures and the animation).
    fn arm_joints(&self, i: usize) -> (Vec2, Vec2);

    /// The payload's ground truth at `x_k` (`None` without a payload).
    fn payload(&self) -> Option<PayloadTruth>;

    /// F_i of every agent at `x_k`, world frame (zeros without a payload).
    fn grasp_forces(&self) -> &[Vec2];

    /// Kinetic energy of everything simulated at `x_k`, J.
    fn kinetic_energy(&self) -> f64;

    /// Does the plant model wheel-ground contacts ([`wheel_contacts`](Self::wheel_contacts))?
    /// The record then holds `wheel_slip` and `wheel_normal_force`. Default: no.
    fn reports_wheel_contacts(&self) -> bool {
        false
    }

    /// Agent i's wheel contacts at `x_k` (`None` for a plant without contact physics).
    fn wheel_contacts(&self, _i: usize) -> Option<WheelContacts> {
        None
    }

    /// The kernel build of the closed chain's equations this plant runs (`None` for a plant
    /// without them).
    fn kernel(&self) -> Option<Kernel> {
        None
    }
}

/// A simulated plant of N agents (and maybe a payload), advanced one control period at a time
/// with zero-order-hold torques. Static dispatch: the loop is generic over it, and none of these
/// methods may allocate (`tests/no_allocation.rs` runs the analytic plants through them; the
/// rapier plant's world step is rapier's and is not counted).
pub trait Plant: PlantView {
    /// Evaluates the plant at `x_k` with the torques `tau` (one per agent) about to be held over
    /// `[t, t + dt]`: afterwards [`truth`](PlantView::truth),
    /// [`arm_joints`](PlantView::arm_joints), [`grasp_forces`](PlantView::grasp_forces),
    /// [`kinetic_energy`](PlantView::kinetic_energy) and
    /// [`closure_violation`](PlantView::closure_violation) describe `x_k`. A plant whose truth
    /// needs no evaluation may do nothing here.
    fn begin(&mut self, t: f64, dt: f64, tau: &[Nu]) -> Result<()>;

    /// Advances the state from `t` to `t + dt` with `tau` held (after [`begin`](Self::begin) with
    /// the same arguments). On an error the state is left unchanged.
    fn advance(&mut self, t: f64, dt: f64, tau: &[Nu]) -> Result<()>;

    /// The wrist force sensors sample at the new state `x_{k+1}`, with the torques of the period
    /// that just ended still acting: `F(x_{k+1}, tau_k)`. The next
    /// [`sensors`](PlantView::sensors) read this sample.
    fn sample_sensors(&mut self, tau: &[Nu]) -> Result<()>;
}

/// Agent i's `q` and `nu` of a flat state (a helper for plants).
#[inline]
pub(crate) fn agent_state(layout: &StateLayout, x: &[f64], i: usize) -> (Q, Nu) {
    (layout.q(x, i), layout.nu(x, i))
}
