//! The reach check before a run: along the whole reference, every agent's desired end-effector
//! (its grasp point on the payload reference) must stay inside its arm's reachable annulus
//! around its desired base path, and a derived base path must not reverse (a cusp).
//!
//! The reference is sampled every [`REACH_CHECK_STEP`] from 0 to `duration` (and at
//! `duration`), at most [`REACH_CHECK_MAX_SAMPLES`] times (a longer run: `duration / samples`). At each sample the desired base pose is the look-ahead point `P_i(t)` with the
//! heading of `P_i'(t)` (kept while the path rests; at t = 0 the run's initial heading), the
//! shoulder follows from the model's kinematics (`model::arm_joints` on the base CM
//! `P_i - L u(phi)`), and
//!
//! ```text
//! |l_1 - l_2| + margin <= |x_E^d(t) - shoulder(t)| <= l_1 + l_2 - margin
//! ```
//! with `margin` = [`REACH_MARGIN`]. A reversal of `P_i'` (its dot product with the last
//! velocity above [`CUSP_MIN_SPEED`] negative) is a cusp. Where the check passes it reports ([`ReachReport`]) the least
//! clearance from the annulus' edges and the least `|sin theta_2|` of the inverse kinematics
//! along the path: the arm's own operational-space inertia `(J_arm M^-1 J_arm^T)^-1` is
//! singular at `sin theta_2 = 0` (arm straight or folded). The Python layer turns
//! `|sin theta_2| <` [`ARM_SINE_WARNING`] into `ReachWarning`. (The whole task's
//! `J M~^-1 J^T`, with the base's columns, stays well conditioned inside the margin: 22.0 at
//! most on the default arm, asserted below 100 in `reach::tests::the_whole_task_stays_well_conditioned_inside_the_margin`.)

use super::Scenario;
use crate::base_path::{BasePath, REST_SPEED};
use crate::error::{Error, Result};
use crate::math::{unit, Vec2, Q};
use crate::model::{arm_inverse_kinematics, arm_joints};

/// Kept inside the reachable annulus' edges by every desired end-effector, m. At the outer
/// edge minus 0.02 m the default arm's elbow is still bent by |sin theta_2| = 0.42.
pub const REACH_MARGIN: f64 = 0.02;

/// Below this least `|sin theta_2|` along the path (theta_2 within 30 degrees of straight or
/// folded) a run warns (`ReachWarning`): the arm alone is near its singularity. On the default
/// arm it is passed at 0.847 m and 0.270 m from the shoulder.
pub const ARM_SINE_WARNING: f64 = 0.5;

/// A base path's direction is compared with its last one at a speed above this, m/s: a
/// reversal between two such motions is a cusp, one slower than 1 mm/s (a spline's ringing
/// about a rest) is a stop.
pub const CUSP_MIN_SPEED: f64 = 1e-3;

/// Sampling step of the reach check, s.
pub const REACH_CHECK_STEP: f64 = 0.01;

/// The most samples the reach check takes (a longer run is sampled more coarsely).
pub const REACH_CHECK_MAX_SAMPLES: usize = 100_000;

/// What the reach check found where it passed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachReport {
    /// The least `|sin theta_2|` of the inverse kinematics of the desired poses, its agent and
    /// time (s).
    pub min_arm_sine: f64,
    pub agent: usize,
    pub time: f64,
    /// The least distance from an annulus edge, m, its agent and time (s).
    pub min_clearance: f64,
    pub clearance_agent: usize,
    pub clearance_time: f64,
}

impl Scenario {
    /// The reach check on the base paths `paths` (one per agent, as [`Scenario::base_paths`])
    /// with the initial headings `headings`; errors [`Error::OutOfReach`] and
    /// [`Error::BaseCusp`] name the agent and the time.
    pub fn check_reach(&self, paths: &[BasePath], headings: &[f64]) -> Result<ReachReport> {
        let duration = self.run.duration;
        let samples = ((duration / REACH_CHECK_STEP).ceil() as usize).min(REACH_CHECK_MAX_SAMPLES);
        let step = if samples > 0 {
            duration / samples as f64
        } else {
            0.0
        };
        let mut heading: Vec<f64> = headings.to_vec();
        let mut previous: Vec<(Vec2, f64)> = vec![(Vec2::zeros(), 0.0); paths.len()];
        let mut report = ReachReport {
            min_arm_sine: f64::INFINITY,
            agent: 0,
            time: 0.0,
            min_clearance: f64::INFINITY,
            clearance_agent: 0,
            clearance_time: 0.0,
        };
        for k in 0..=samples {
            let t = if k == samples {
                duration
            } else {
                k as f64 * step
            };
            let reference = self.reference.at(t);
            for (i, (a, path)) in self.agents.iter().zip(paths).enumerate() {
                let base = path.at(t);
                let v = base.velocity;
                if v.norm() > REST_SPEED && k > 0 {
                    heading[i] = v.y.atan2(v.x);
                }
                if v.norm() > CUSP_MIN_SPEED {
                    let (v0, t0) = previous[i];
                    if v0.norm() > CUSP_MIN_SPEED && v.dot(&v0) < 0.0 {
                        return Err(cusp(i, t0, t, path));
                    }
                    previous[i] = (v, t);
                }
                let p = &a.params;
                let phi = heading[i];
                let cm = base.position - unit(phi) * p.lookahead;
                let q = Q::from_column_slice(&[cm.x, cm.y, phi, 0.0, 0.0, 0.0, 0.0]);
                let (shoulder, _) = arm_joints(p, &q);
                let ee = reference.point(a.grasp).position;
                let distance = (ee - shoulder).norm();
                let (l1, l2) = (p.link1_length, p.link2_length);
                let (min, max) = ((l1 - l2).abs(), l1 + l2);
                let clearance = (distance - min).min(max - distance);
                if !(clearance >= REACH_MARGIN) {
                    return Err(Error::OutOfReach {
                        agent: i,
                        time: t,
                        distance,
                        min: min + REACH_MARGIN,
                        max: max - REACH_MARGIN,
                        margin: REACH_MARGIN,
                    });
                }
                if clearance < report.min_clearance {
                    (
                        report.min_clearance,
                        report.clearance_agent,
                        report.clearance_time,
                    ) = (clearance, i, t);
                }
                let (_, t2) = arm_inverse_kinematics(p, (cm.x, cm.y, phi), ee, a.elbow, i)?;
                let sine = t2.sin().abs();
                if sine < report.min_arm_sine {
                    (report.min_arm_sine, report.agent, report.time) = (sine, i, t);
                }
            }
        }
        Ok(report)
    }
}

/// The cusp error of agent `i` between the samples `t0` and `t` (the motions before and after
/// the reversal): the carrier's least turn radius `|v_c| / |psi_c'|` of the two against the
/// agent's offset.
fn cusp(i: usize, t0: f64, t: f64, path: &BasePath) -> Error {
    let (turn_radius, offset) = match path {
        BasePath::Carried { carrier, offset } => {
            let radius = |t: f64| {
                let (c, [_, w, _]) = carrier.at(t);
                if w != 0.0 {
                    c.velocity.norm() / w.abs()
                } else {
                    f64::INFINITY
                }
            };
            (radius(t0).min(radius(t)), offset.norm())
        }
        BasePath::Line(_) => (f64::INFINITY, 0.0),
    };
    Error::BaseCusp {
        agent: i,
        time: t,
        turn_radius,
        offset,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Value;
    use crate::control::OperationalSpace;
    use crate::math::{Chol4, Nu};
    use crate::model::reduced_terms;
    use crate::scenario::BasePathSpec;
    use crate::trajectory::Path;

    fn report(s: &Scenario) -> Result<ReachReport> {
        let paths = s.base_paths();
        s.check_reach(&paths, &s.initial_headings(&paths))
    }

    #[test]
    fn the_presets_pass_the_reach_check_without_a_warning() {
        // measured: least clearance case I 0.133 m, formation(5) 0.076 m
        for s in [
            Scenario::paper_case1(),
            Scenario::paper_case2(),
            Scenario::formation(5).unwrap(),
            Scenario::formation(40).unwrap(),
        ] {
            let r = report(&s).unwrap();
            assert!(r.min_clearance > 0.05, "{}: {r:?}", s.name);
            assert!(r.min_arm_sine > ARM_SINE_WARNING, "{}: {r:?}", s.name);
        }
    }

    #[test]
    fn a_reference_leaving_the_arms_reach_names_the_agent_and_the_time() {
        // amplitude 0.5: agent 1's grasp (at -0.2 m) swings 0.8 m across from its base (at
        // -0.5 m) at sin = 1; the distance first exceeds 0.856 m before t = 2.5 s
        let mut s = Scenario::paper_case1();
        if let Path::LineSine(l) = &mut s.reference.position {
            l.amplitude.y = 0.5;
        }
        match report(&s) {
            Err(e @ Error::OutOfReach { agent: 1, time, .. }) => {
                // measured: t = 1.45 s, 0.8562 m
                assert!(time > 1.0 && time < 2.5, "{e}");
                let m = e.to_string();
                assert!(
                    m.starts_with("agent 1: at t = 1.45") && m.contains("0.8560]"),
                    "{m}"
                );
            }
            other => panic!("{other:?}"),
        }
        // Scenario::build refuses it too (Python: ScenarioError)
        assert!(matches!(s.build(), Err(Error::OutOfReach { .. })));
    }

    #[test]
    fn a_base_too_close_to_its_grasp_is_out_of_reach_at_the_inner_edge() {
        let mut s = Scenario::paper_case1();
        if let Path::LineSine(l) = &mut s.reference.position {
            l.amplitude = Vec2::zeros();
        }
        // grasp (0, 0.2), base 0.17 m further out: inside |l1 - l2| + 0.02 = 0.172 m
        s.agents[0].base_path = BasePathSpec::Derived {
            offset: Vec2::new(0.0, 0.37),
        };
        assert!(matches!(
            report(&s),
            Err(Error::OutOfReach { agent: 0, time, min, .. }) if time == 0.0 && (min - 0.172).abs() < 1e-12
        ));
        // 0.2 m out: passes, with the elbow folded near its singularity (|sin theta_2| 0.30)
        s.agents[0].base_path = BasePathSpec::Derived {
            offset: Vec2::new(0.0, 0.4),
        };
        let r = report(&s).unwrap();
        assert!(r.agent == 0 && r.min_arm_sine < ARM_SINE_WARNING, "{r:?}");
    }

    #[test]
    fn an_arm_too_short_for_the_margin_says_so_with_its_annulus_in_order() {
        // links of 0.01 and 0.015 m: the annulus [0.005, 0.025] m is 0.02 m wide, less than the
        // 0.04 m the two margins take, so no distance is allowed; the message once printed the
        // allowed interval as the annulus, reversed: [0.0250, 0.0050]
        let mut s = Scenario::paper_case1();
        s.agents[1].params.link1_length = 0.01;
        s.agents[1].params.link2_length = 0.015;
        let e = report(&s).unwrap_err();
        assert!(
            matches!(e, Error::OutOfReach { agent: 1, min, max, .. } if min > max),
            "{e:?}"
        );
        let m = e.to_string();
        assert!(
            m.starts_with("agent 1: at t = 0.0000 s")
                && m.contains("no distance is allowed")
                && m.contains("annulus [0.0050, 0.0250] m (twice its shorter link wide)")
                && m.contains("beyond 0.0200 m"),
            "{m}"
        );
    }

    #[test]
    fn a_turn_tighter_than_an_agents_offset_is_a_cusp() {
        // three agents 0.85 m from the payload centre, the payload heading along its tangent
        // from rest toward a 90 degree corner: starting from rest the carrier turns on a radius
        // |v_c| / |psi_c'| -> 0, and an agent's path reverses where that radius passes its
        // offset (measured: agent 0 at t = 0.55 s)
        let scenario = |heading: Value| {
            let v = Value::table()
                .with("preset", "formation")
                .with("agents", 3.0)
                .with(
                    "reference",
                    Value::table()
                        .with("kind", "waypoints")
                        .with(
                            "points",
                            Value::from(vec![
                                Value::from([0.0, 0.0]),
                                Value::from([1.0, 0.0]),
                                Value::from([1.0, 1.0]),
                            ]),
                        )
                        .with("heading", heading),
                );
            Scenario::from_value(&v).unwrap()
        };
        let s = scenario("tangent".into());
        match report(&s) {
            Err(
                e @ Error::BaseCusp {
                    turn_radius,
                    offset,
                    ..
                },
            ) => {
                assert!(turn_radius < offset && (offset - 0.85).abs() < 1e-9, "{e}");
                assert!(
                    matches!(e, Error::BaseCusp { time, .. } if time < 1.0),
                    "{e}"
                );
                assert!(e.to_string().contains("reverses direction at t = "), "{e}");
            }
            other => panic!("{other:?}"),
        }
        // with a fixed heading the bases translate: no cusp
        assert!(report(&scenario(0.0.into())).is_ok());
    }

    #[test]
    fn the_whole_task_stays_well_conditioned_inside_the_margin() {
        // cond(J M~^-1 J^T) with the base's columns at the annulus' edges less the margin:
        // measured 22.0 (inner) and 15.0 (outer) on the default arm
        let p = crate::model::WmmParams::default();
        let (l1, l2) = (p.link1_length, p.link2_length);
        for (d, elbow) in [
            ((l1 - l2) + REACH_MARGIN + 1e-9, 1.0),
            (l1 + l2 - REACH_MARGIN - 1e-9, -1.0),
        ] {
            let target = Vec2::new(p.mount_offset, d);
            let (t1, t2) = arm_inverse_kinematics(&p, (0.0, 0.0, 0.0), target, elbow, 0).unwrap();
            let q = Q::from_column_slice(&[0.0, 0.0, 0.0, 0.0, 0.0, t1, t2]);
            let terms = reduced_terms(&p, &q, &Nu::zeros());
            let chol = Chol4::new(&terms.mass).unwrap();
            let c = OperationalSpace::new(&chol, &terms.ee.jacobian, 1e-3).condition;
            assert!(c < 100.0, "{d}: {c}");
        }
    }
}
