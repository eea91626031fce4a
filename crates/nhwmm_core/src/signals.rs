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
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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

/// The most objects one proximity reading holds (the nearest are kept).
pub const MAX_SENSED: usize = 16;

/// What a sensed object is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SensedKind {
    /// An obstacle (circle or convex polygon).
    #[default]
    Obstacle,
    /// Another agent's base.
    Base,
}

/// One object an agent's proximity sensor sees, measured from the agent's look-ahead point P_a
/// (the centre of its base footprint disc).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensedObject {
    pub kind: SensedKind,
    /// Obstacle: signed distance from P_a to its boundary; base: distance between the two
    /// look-ahead points, m.
    pub distance: f64,
    /// Unit vector from the object toward P_a (the gradient of `distance`).
    pub normal: Vec2,
    /// The object's velocity (an obstacle's translation, a base's P_a velocity), m/s.
    pub velocity: Vec2,
}

/// One agent's proximity reading: the obstacles and other bases within its sensing range, at
/// most [`MAX_SENSED`] of them (the nearest). Fixed size: filled every period without
/// allocating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proximity {
    objects: [SensedObject; MAX_SENSED],
    /// Each object's clearance to the footprint, by which the nearest are kept.
    clearance: [f64; MAX_SENSED],
    len: usize,
}

impl Default for Proximity {
    fn default() -> Self {
        Proximity {
            objects: [SensedObject::default(); MAX_SENSED],
            clearance: [0.0; MAX_SENSED],
            len: 0,
        }
    }
}

impl Proximity {
    /// Forgets every object.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Adds an object at `clearance` (m) from the footprint; when full, it replaces the farthest
    /// one if it is nearer.
    pub fn push(&mut self, o: SensedObject, clearance: f64) {
        if self.len < MAX_SENSED {
            self.objects[self.len] = o;
            self.clearance[self.len] = clearance;
            self.len += 1;
            return;
        }
        let mut far = 0;
        for k in 1..MAX_SENSED {
            if self.clearance[k] > self.clearance[far] {
                far = k;
            }
        }
        if clearance < self.clearance[far] {
            self.objects[far] = o;
            self.clearance[far] = clearance;
        }
    }

    /// The objects sensed.
    pub fn objects(&self) -> &[SensedObject] {
        &self.objects[..self.len]
    }
}
