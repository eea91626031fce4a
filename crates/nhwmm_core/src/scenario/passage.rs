//! Whether the bases can pass the obstacles at all, checked before a run with avoidance: at
//! every sampled time, each agent must have a base position within its arm's reach of its
//! desired grasp point `g_i(t)` (the payload reference at its grasp; the reach annulus shrunk
//! by [`REACH_MARGIN`](crate::control::avoidance::REACH_MARGIN)) whose footprint keeps the
//! safety distance from every obstacle. Where none exists (a gap narrower than the narrowest
//! formation the arms allow: no base fits beside its grasp point) the scenario is refused,
//! naming the gap.
//!
//! A necessary condition, each base taken alone: the run's avoidance may still find the
//! passage infeasible when the other bases crowd it (then reported as it runs, the signal
//! `avoidance_infeasible`).

use super::Scenario;
use crate::control::avoidance::Reach;
use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::obstacles::Obstacle;

/// Sampled times per second of the reference, and at most this many in all.
const SAMPLES_PER_SECOND: f64 = 10.0;
const MAX_SAMPLES: usize = 4000;
/// Radii and directions tried in each reach annulus.
const RADII: usize = 12;
const DIRECTIONS: usize = 72;

impl Scenario {
    /// Checks that every base can pass the obstacles (see the module), with avoidance on and
    /// obstacles present.
    pub(crate) fn check_passage(&self) -> Result<()> {
        if !self.avoidance.enabled || self.obstacles.is_empty() {
            return Ok(());
        }
        let s = &self.avoidance.settings;
        let duration = self.run.duration;
        let n_t = ((duration * SAMPLES_PER_SECOND).ceil() as usize).clamp(1, MAX_SAMPLES);
        for k in 0..=n_t {
            let t = duration * k as f64 / n_t as f64;
            let reference = self.reference.at(t);
            for (i, spec) in self.agents.iter().enumerate() {
                let g = reference.point(spec.grasp).position;
                let m = &spec.params;
                let reach =
                    Reach::new(m.link1_length, m.link2_length, m.mount_offset - m.lookahead);
                if reach.max <= reach.min {
                    continue;
                }
                let clear = |p: &Vec2| {
                    self.obstacles.iter().all(|o| {
                        o.disc_distance(p, s.footprint_radius, t).distance >= s.safety_distance
                    })
                };
                let passable = (0..=RADII).any(|j| {
                    let r = reach.min + (reach.max - reach.min) * j as f64 / RADII as f64;
                    (0..DIRECTIONS).any(|k| {
                        let a = std::f64::consts::TAU * k as f64 / DIRECTIONS as f64;
                        clear(&(g + Vec2::new(a.cos(), a.sin()) * r))
                    })
                });
                if !passable {
                    return Err(blocked(
                        i,
                        t,
                        &g,
                        &self.obstacles,
                        s.footprint_radius,
                        s.safety_distance,
                        &reach,
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The error naming the gap agent `i` cannot pass at `t` (its grasp point at `g`).
fn blocked(
    i: usize,
    t: f64,
    g: &Vec2,
    obstacles: &[Obstacle],
    radius: f64,
    safety: f64,
    reach: &Reach,
) -> Error {
    let mut near: Vec<(f64, usize)> = obstacles
        .iter()
        .enumerate()
        .map(|(k, o)| (o.distance(g, t).distance, k))
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    let what = match near.as_slice() {
        [(da, a), (db, b), ..] => format!(
            "the gap between obstacles[{a}] and obstacles[{b}] ({:.3} m across at the grasp \
             point)",
            da.max(0.0) + db.max(0.0)
        ),
        [(_, a)] => format!("obstacles[{a}]"),
        [] => "the obstacles".into(),
    };
    Error::Infeasible {
        reason: format!(
            "agent {i} cannot pass {what} at t = {t:.2} s: no base position within its arm's \
             reach ({:.3} to {:.3} m) of its grasp point keeps its footprint (radius {radius} \
             m) {safety} m from them: the gap is narrower than the narrowest formation the \
             arms allow",
            reach.min, reach.max
        ),
    }
}

impl Scenario {
    /// With a `formation_scale`, checks that every arm stays within its reach along the run:
    /// `sigma |b_i - g_i|` (the scaled arm vector from the desired grasp point to the desired
    /// base point) inside the reach annulus shrunk by the margin, sampled ten times a second (at
    /// most 4000 times in all) and at every knot.
    pub(crate) fn check_formation_reach(
        &self,
        agents: &[crate::control::CooperativeAgent],
    ) -> Result<()> {
        let Some(f) = &self.formation_scale else {
            return Ok(());
        };
        let duration = self.run.duration;
        let n_t = ((duration * SAMPLES_PER_SECOND).ceil() as usize).clamp(1, MAX_SAMPLES);
        let times = (0..=n_t).map(|k| duration * k as f64 / n_t as f64).chain(
            f.knots()
                .iter()
                .map(|(t, _)| *t)
                .filter(|t| (0.0..=duration).contains(t)),
        );
        for t in times {
            let reference = self.reference.at(t);
            for (i, (spec, agent)) in self.agents.iter().zip(agents).enumerate() {
                let g = reference.point(spec.grasp);
                let b = agent.base_reference.at(t);
                let arm = (f.apply(t, &g, &b).position - g.position).norm();
                let m = &spec.params;
                let reach =
                    Reach::new(m.link1_length, m.link2_length, m.mount_offset - m.lookahead);
                if !(arm >= reach.min && arm <= reach.max) {
                    return Err(Error::Infeasible {
                        reason: format!(
                            "formation_scale: agent {i}'s arm would be {arm:.3} m long at t = \
                             {t:.2} s (scale {:.3}), outside its reach {:.3} to {:.3} m",
                            f.at(t)[0],
                            reach.min,
                            reach.max
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::error::Error;
    use crate::math::Vec2;
    use crate::obstacles::Obstacle;
    use crate::scenario::Scenario;

    fn walls(s: &mut Scenario, half_gap: f64) {
        let wall = |sign: f64| {
            let mut o = Obstacle::polygon(vec![
                Vec2::new(0.6, sign * half_gap),
                Vec2::new(4.0, sign * half_gap),
                Vec2::new(4.0, sign * (half_gap + 0.6)),
                Vec2::new(0.6, sign * (half_gap + 0.6)),
            ]);
            o.validate("w").unwrap();
            o
        };
        s.obstacles = vec![wall(1.0), wall(-1.0)];
        s.avoidance.enabled = true;
    }

    #[test]
    fn a_gap_narrower_than_the_narrowest_formation_is_refused_naming_it() {
        // case I between walls 3.4 m long (longer than twice the reach): a base fits in a gap
        // of half-width 0.43 m (footprint 0.33 m + safety 0.1 m) at its centre line only
        let mut s = Scenario::paper_case1();
        s.reference = crate::control::PayloadReference {
            position: crate::trajectory::Path::LineSine(crate::reference::LineSine::line(
                Vec2::new(0.5, 0.0),
                Vec2::new(0.1, 0.0),
            )),
            ..s.reference
        };
        walls(&mut s, 1.1);
        assert!(s.build().is_ok(), "a wide gap passes");
        walls(&mut s, 0.45);
        assert!(s.build().is_ok(), "the bases can fall in behind the grasps");
        walls(&mut s, 0.42);
        match s.build() {
            Err(Error::Infeasible { reason }) => {
                assert!(reason.contains("obstacles[0] and obstacles[1]"), "{reason}");
                assert!(reason.contains("agent"), "{reason}");
            }
            other => panic!("{other:?}"),
        }
        // the same walls without avoidance: nothing to check (the run records the collision)
        s.avoidance.enabled = false;
        assert!(s.build().is_ok());
    }
}
