//! The world around the agents: the obstacles of a scenario and each agent's proximity sensor.
//!
//! Sensor model (`docs/avoidance.md`): at each period start `t_k` agent i senses, from its
//! look-ahead point P_a,i (the centre of its footprint disc of radius `R`),
//!
//! - every obstacle whose clearance `d(P_a,i) - R` is at most `sensing_range`: the signed
//!   distance `d`, its gradient `n` (the direction away from the obstacle's nearest point) and the
//!   obstacle's velocity, exactly (a noiseless range-bearing sensor that also tracks the
//!   obstacle's velocity);
//! - every other base j whose clearance `|P_a,i - P_a,j| - 2 R` is at most `sensing_range`: the
//!   distance and direction of P_a,j and its velocity.
//!
//! At most [`MAX_SENSED`](crate::signals::MAX_SENSED) objects, the nearest. The reading is
//! computed here from the plant's state (each agent's `q`, `nu` and its true parameters), never
//! from another agent's controller; the loop gives it to agent i's controller only.

use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::model::{lookahead_point, WmmParams};
use crate::obstacles::Obstacle;
use crate::plant::PlantView;
use crate::signals::{Proximity, SensedKind, SensedObject};

/// The obstacles and the sensor model of a run, with the scratch the sensing uses (allocated
/// once).
#[derive(Debug, Clone)]
pub struct Surroundings {
    pub obstacles: Vec<Obstacle>,
    /// How far beyond its footprint an agent senses, m.
    pub sensing_range: f64,
    /// `R`: the footprint disc's radius about P_a, m.
    pub footprint_radius: f64,
    /// Each agent's true parameters (where its P_a is).
    params: Vec<WmmParams>,
    /// Each agent's P_a position and velocity at the last [`observe`](Self::observe).
    bases: Vec<(Vec2, Vec2)>,
}

/// The clearances of one agent's footprint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// To the nearest obstacle, m (infinite without obstacles; negative: overlapping).
    pub obstacle: f64,
    /// To the nearest other base's footprint, m.
    pub agents: f64,
}

impl Surroundings {
    /// The surroundings of agents with the true parameters `params`.
    pub fn new(
        obstacles: Vec<Obstacle>,
        sensing_range: f64,
        footprint_radius: f64,
        params: Vec<WmmParams>,
    ) -> Result<Self> {
        for (name, v) in [
            ("control.sensing_range", sensing_range),
            ("control.footprint_radius", footprint_radius),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "finite and non-negative",
                });
            }
        }
        let n = params.len();
        Ok(Surroundings {
            obstacles,
            sensing_range,
            footprint_radius,
            params,
            bases: vec![(Vec2::zeros(), Vec2::zeros()); n],
        })
    }

    /// Number of agents.
    pub fn len(&self) -> usize {
        self.params.len()
    }

    /// No agents?
    pub fn is_empty(&self) -> bool {
        self.params.is_empty()
    }

    /// Reads every agent's P_a position and velocity from the plant's current state.
    pub fn observe<P: PlantView>(&mut self, plant: &P) {
        for (i, (p, slot)) in self.params.iter().zip(self.bases.iter_mut()).enumerate() {
            let s = plant.sensors(i).own;
            let k = lookahead_point(p, &s.q, &s.nu);
            *slot = (k.position, k.jacobian * s.nu);
        }
    }

    /// Agent i's proximity reading at time `t` (after [`observe`](Self::observe)).
    pub fn reading(&self, i: usize, t: f64, out: &mut Proximity) {
        out.clear();
        let r = self.footprint_radius;
        let (p, _) = self.bases[i];
        for o in &self.obstacles {
            let d = o.distance(&p, t);
            let clearance = d.distance - r;
            if clearance <= self.sensing_range {
                out.push(
                    SensedObject {
                        kind: SensedKind::Obstacle,
                        distance: d.distance,
                        normal: d.normal,
                        velocity: o.velocity,
                    },
                    clearance,
                );
            }
        }
        for (j, (pj, vj)) in self.bases.iter().enumerate() {
            if j == i {
                continue;
            }
            let rel = p - pj;
            let dist = rel.norm();
            let clearance = dist - 2.0 * r;
            if clearance <= self.sensing_range {
                let normal = if dist > 0.0 {
                    rel / dist
                } else {
                    Vec2::new(1.0, 0.0)
                };
                out.push(
                    SensedObject {
                        kind: SensedKind::Base,
                        distance: dist,
                        normal,
                        velocity: *vj,
                    },
                    clearance,
                );
            }
        }
    }

    /// Agent i's true clearances at time `t` (after [`observe`](Self::observe)), whatever its
    /// sensing range.
    pub fn clearance(&self, i: usize, t: f64) -> Clearance {
        let r = self.footprint_radius;
        let (p, _) = self.bases[i];
        let obstacle = self
            .obstacles
            .iter()
            .map(|o| o.disc_distance(&p, r, t).distance)
            .fold(f64::INFINITY, f64::min);
        let agents = self
            .bases
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, (pj, _))| (p - pj).norm() - 2.0 * r)
            .fold(f64::INFINITY, f64::min);
        Clearance { obstacle, agents }
    }
}
