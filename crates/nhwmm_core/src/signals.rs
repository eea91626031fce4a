//! The values that flow between the plant, the references and the controllers: what an agent
//! senses ([`Sensors`], [`AgentSensors`]), a point of a planar reference path
//! ([`PointReference`]) and what an agent is asked to do ([`AgentCommand`]).
//!
//! A leaf module (it imports only [`crate::math`]), so that imports point down: the plant fills
//! sensor readings, the references produce reference points and the controllers read both, and
//! none of `plant`, `reference` or `control` imports another for these types. `control` never
//! imports `plant`, and `plant` never imports `control`.

use crate::math::{Nu, Vec2, Q};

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

/// What one agent of the collective senses: its own state and wrist force, and the passive grasp
/// joint's angle and rate (payload heading relative to link 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentSensors {
    pub own: Sensors,
    /// rad, wrapped to (-pi, pi].
    pub grasp_angle: f64,
    /// rad/s.
    pub grasp_rate: f64,
}

/// A point of a planar reference: position, velocity, acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointReference {
    pub position: Vec2,
    pub velocity: Vec2,
    pub acceleration: Vec2,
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
