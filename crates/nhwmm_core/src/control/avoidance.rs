//! Collision avoidance of the base in the end-effector task's null space: an exponential control
//! barrier function (CBF) on the clearance of the base footprint, acting on the look-ahead
//! command `xdd_a*` of eq. (19) (`docs/avoidance.md` argues the choice).
//!
//! The footprint is the disc of radius `R` (`control.footprint_radius`) centred on the
//! look-ahead point P_a, the point the base task controls with full authority (eq. 17: `Phi` is
//! invertible, so any acceleration of P_a is one wheel acceleration away). For every object the
//! agent senses ([`Proximity`]) the barrier is the clearance beyond the safety distance `s`:
//!
//! ```text
//! obstacle:    h = d(P_a) - R - s                    d: signed distance, n = grad d
//! other base:  h = |P_a - P_a,j| - 2 R - s           n = (P_a - P_a,j) / |P_a - P_a,j|
//! hdot = n . (xd_a - v_j)
//! ```
//! and the exponential CBF condition `hddot + k_v hdot + k_p h >= 0` keeps `h >= 0` from any
//! start with `h >= 0` and `hdot + lambda_1 h >= 0` (`k_p = lambda_1 lambda_2`, `k_v = lambda_1 +
//! lambda_2`). With `hddot = n . (xdd_a - a_j) + v_rel^T H v_rel`, `H` the Hessian of `d` (positive
//! semi-definite outside a convex obstacle, `(I - n n^T) / |P_a - P_a,j|` for a base) and the
//! object's acceleration taken as zero (constant velocity), each condition is a half-plane of the
//! look-ahead acceleration:
//!
//! ```text
//! obstacle:    n . xdd_a >= -k_v hdot - k_p h               (dropping v^T H v >= 0: conservative)
//! other base:  n . xdd_a >= (-k_v hdot - k_p h) / 2         (each of the two takes half)
//! ```
//! The base must also stay within its arm's reach of the end-effector, whose motion the
//! primary task fixes (acceleration `u` of eq. 15): with `d = x_E - x_a`, `n_d = d / |d|` and
//! the reach annulus `[r_min + m, r_max - m]` (`r_max = l_1 + l_2`, `r_min = |l_1 - l_2|`, the
//! margin `m` = [`REACH_MARGIN`] plus the shoulder's offset from P_a), the barriers
//! `h = r_max - m - |d|` and `h = |d| - r_min - m` give two more half-planes
//!
//! ```text
//! n_d . xdd_a >= n_d . u + |v_perp|^2 / |d| - k_v hdot - k_p h     (outer: hdot = -n_d . (xd_E - xd_a))
//! -n_d . xdd_a >= -n_d . u - |v_perp|^2 / |d| - k_v hdot - k_p h   (inner: hdot = n_d . (xd_E - xd_a))
//! ```
//! (`v_perp` the part of `xd_E - xd_a` across `n_d`; their gains are [`REACH_KP`],
//! [`REACH_KV`]), so that where the obstacles would push a
//! base out of reach the program has no solution and says so instead of letting the closed chain
//! break.
//!
//! The commanded acceleration is the one nearest `xdd_a*` in all half-planes, a quadratic
//! program in two unknowns solved exactly by enumerating its active sets (none, one, two
//! constraints: at most `1 + K + K (K - 1) / 2` candidates for `K <= MAX_SENSED + 2` half-planes,
//! the sensed ones and the two of the arm's reach, no
//! allocation). If no point satisfies every condition the period is reported infeasible and the
//! conditions are given up in order, the other bases' first, then the obstacles', keeping the
//! reach (the payload is held whatever happens).

use crate::math::Vec2;
use crate::signals::{Proximity, SensedKind, MAX_SENSED};

/// Settings of the avoidance term. Defaults: `docs/scenarios.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvoidanceSettings {
    /// `s`: the clearance kept from every obstacle and other base, m. Default 0.1.
    pub safety_distance: f64,
    /// `R`: radius of the base footprint disc about P_a, m. Default 0.33 (the 0.32 m square
    /// platform whose centre is `L = 0.1` m behind P_a fits in it).
    pub footprint_radius: f64,
    /// `k_p` of the barrier condition, 1/s^2. Default 4.
    pub kp: f64,
    /// `k_v` of the barrier condition, 1/s. Default 4.
    pub kv: f64,
}

impl Default for AvoidanceSettings {
    fn default() -> Self {
        AvoidanceSettings {
            safety_distance: 0.1,
            footprint_radius: 0.33,
            kp: 4.0,
            kv: 4.0,
        }
    }
}

/// The margin kept inside the arm's reach annulus, m.
pub const REACH_MARGIN: f64 = 0.05;

/// `k_p`, `k_v` of the reach barriers, 1/s^2 and 1/s: the end-effector's own gains (eq. 15's
/// defaults), so that the reach condition binds only near the annulus' edge and not during the
/// end-effector's initial transient (a few m/s^2).
pub const REACH_KP: f64 = 100.0;
pub const REACH_KV: f64 = 20.0;

/// What the base task knows when the avoidance term shapes its command: the nominal command and
/// the motion of P_a and of the end-effector, by the agent's own model and sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseTaskState {
    /// `xdd_a*` of eq. (19).
    pub nominal: Vec2,
    /// P_a's position and velocity.
    pub lookahead: Vec2,
    pub lookahead_velocity: Vec2,
    /// The end-effector's position, velocity and commanded acceleration `u` (eq. 15).
    pub ee: Vec2,
    pub ee_velocity: Vec2,
    pub ee_acceleration: Vec2,
}

/// The arm's reach annulus about P_a, m: `(r_min, r_max)` already shrunk by the margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    pub min: f64,
    pub max: f64,
}

impl Reach {
    /// The annulus of an arm `l_1`, `l_2` whose shoulder is `offset` m from P_a, shrunk by
    /// [`REACH_MARGIN`] and the offset.
    pub fn new(l1: f64, l2: f64, offset: f64) -> Self {
        let m = REACH_MARGIN + offset.abs();
        Reach {
            min: (l1 - l2).abs() + m,
            max: l1 + l2 - m,
        }
    }
}

/// What the avoidance term did in one period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AvoidanceReport {
    /// A barrier condition was active: the look-ahead command was changed.
    pub active: bool,
    /// No look-ahead acceleration satisfies every condition (or the null space cannot realize
    /// it: set by the agent from the base task's conditioning).
    pub infeasible: bool,
    /// The smallest barrier value `h` over the sensed objects, m (infinite if none).
    pub min_barrier: f64,
}

/// One half-plane `g . a >= b` of the look-ahead acceleration.
#[derive(Debug, Clone, Copy, Default)]
struct HalfPlane {
    g: Vec2,
    b: f64,
}

/// Numerical slack of the feasibility check, m/s^2.
const FEASIBLE_SLACK: f64 = 1e-9;

/// The look-ahead acceleration nearest `x.nominal` that satisfies every barrier condition of
/// the objects in `reading` and, with `reach`, of the arm's reach.
pub fn safe_acceleration(
    settings: &AvoidanceSettings,
    x: &BaseTaskState,
    reach: Option<&Reach>,
    reading: &Proximity,
) -> (Vec2, AvoidanceReport) {
    let (r, s) = (settings.footprint_radius, settings.safety_distance);
    let (nominal, velocity) = (&x.nominal, &x.lookahead_velocity);
    let mut planes = [HalfPlane::default(); MAX_SENSED + 2];
    let mut k = 0;
    let mut n_obstacles_end = 0;
    if let Some(reach) = reach {
        let d = x.ee - x.lookahead;
        let dist = d.norm();
        if dist > 0.0 {
            let n = d / dist;
            let v = x.ee_velocity - x.lookahead_velocity;
            let v_perp = v - n * n.dot(&v);
            let curvature = v_perp.norm_squared() / dist;
            let (ho, hdo) = (reach.max - dist, -n.dot(&v));
            planes[k] = HalfPlane {
                g: n,
                b: n.dot(&x.ee_acceleration) + curvature - REACH_KV * hdo - REACH_KP * ho,
            };
            let (hi, hdi) = (dist - reach.min, n.dot(&v));
            planes[k + 1] = HalfPlane {
                g: -n,
                b: -n.dot(&x.ee_acceleration) - curvature - REACH_KV * hdi - REACH_KP * hi,
            };
            k += 2;
        }
    }
    let mut min_barrier = f64::INFINITY;
    let n_reach = k;
    // obstacles first, then the other bases: the order in which conditions are given up
    for pass in [SensedKind::Obstacle, SensedKind::Base] {
        for o in reading.objects().iter().filter(|o| o.kind == pass) {
            let (h, share) = match o.kind {
                SensedKind::Obstacle => (o.distance - r - s, 1.0),
                SensedKind::Base => (o.distance - 2.0 * r - s, 0.5),
            };
            min_barrier = min_barrier.min(h);
            let hdot = o.normal.dot(&(velocity - o.velocity));
            planes[k] = HalfPlane {
                g: o.normal,
                b: share * (-settings.kv * hdot - settings.kp * h),
            };
            k += 1;
        }
        if pass == SensedKind::Obstacle {
            n_obstacles_end = k;
        }
    }
    let all = &planes[..k];
    if violation(all, nominal) <= FEASIBLE_SLACK {
        let report = AvoidanceReport {
            active: false,
            infeasible: false,
            min_barrier,
        };
        return (*nominal, report);
    }
    // all conditions; if none satisfies them all, the arm's reach and the obstacles; then the
    // reach alone (the payload is held whatever happens)
    let (a, infeasible) = match nearest_feasible(all, nominal) {
        Some(a) => (a, false),
        None => (
            nearest_feasible(&planes[..n_obstacles_end], nominal)
                .or_else(|| nearest_feasible(&planes[..n_reach], nominal))
                .unwrap_or(*nominal),
            true,
        ),
    };
    let report = AvoidanceReport {
        active: true,
        infeasible,
        min_barrier,
    };
    (a, report)
}

/// The largest violation `b - g . a` of the half-planes at `a` (0 if it satisfies all).
fn violation(planes: &[HalfPlane], a: &Vec2) -> f64 {
    planes
        .iter()
        .map(|p| p.b - p.g.dot(a))
        .fold(0.0f64, f64::max)
}

/// The point nearest `nominal` in every half-plane, by enumerating the active sets (the
/// projection on one constraint's line, the corner of two), or `None` if there is none.
fn nearest_feasible(planes: &[HalfPlane], nominal: &Vec2) -> Option<Vec2> {
    if violation(planes, nominal) <= FEASIBLE_SLACK {
        return Some(*nominal);
    }
    let mut best: Option<(f64, Vec2)> = None;
    let mut consider = |a: Vec2| {
        if violation(planes, &a) <= FEASIBLE_SLACK {
            let cost = (a - nominal).norm_squared();
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, a));
            }
        }
    };
    for p in planes {
        consider(nominal + p.g * (p.b - p.g.dot(nominal)));
    }
    for (i, p) in planes.iter().enumerate() {
        for q in &planes[i + 1..] {
            let det = p.g.x * q.g.y - p.g.y * q.g.x;
            if det.abs() > 1e-9 {
                consider(Vec2::new(
                    (p.b * q.g.y - p.g.y * q.b) / det,
                    (p.g.x * q.b - p.b * q.g.x) / det,
                ));
            }
        }
    }
    best.map(|(_, a)| a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signals::SensedObject;
    use crate::testutil::Rng;

    fn state(nominal: Vec2, velocity: Vec2) -> BaseTaskState {
        BaseTaskState {
            nominal,
            lookahead: Vec2::zeros(),
            lookahead_velocity: velocity,
            ee: Vec2::new(0.5, 0.0),
            ee_velocity: Vec2::zeros(),
            ee_acceleration: Vec2::zeros(),
        }
    }

    fn obstacle(distance: f64, normal: Vec2) -> SensedObject {
        SensedObject {
            kind: SensedKind::Obstacle,
            distance,
            normal: normal.normalize(),
            velocity: Vec2::zeros(),
        }
    }

    #[test]
    fn a_far_object_leaves_the_command_alone_and_a_near_one_bends_it_minimally() {
        let set = AvoidanceSettings::default();
        let mut r = Proximity::default();
        r.push(obstacle(3.0, Vec2::new(1.0, 0.0)), 3.0);
        let nominal = Vec2::new(-1.0, 0.5);
        let (a, rep) = safe_acceleration(&set, &state(nominal, Vec2::zeros()), None, &r);
        assert_eq!(a, nominal);
        assert!(!rep.active);
        // near: the condition n . a >= -k_p h binds; only the normal component changes
        r.clear();
        r.push(obstacle(0.5, Vec2::new(1.0, 0.0)), 0.5);
        let (a, rep) = safe_acceleration(&set, &state(nominal, Vec2::new(-0.2, 0.0)), None, &r);
        let h = 0.5 - set.footprint_radius - set.safety_distance;
        let b = -set.kv * -0.2 - set.kp * h;
        assert!(rep.active && !rep.infeasible);
        assert!((a - Vec2::new(b, 0.5)).norm() < 1e-12, "{a}");
    }

    #[test]
    fn the_quadratic_program_is_solved_exactly_against_a_brute_force_search() {
        // random half-planes: the enumerated optimum is feasible and no grid point that is
        // feasible is nearer the nominal command
        let mut rng = Rng::new(11);
        let set = AvoidanceSettings::default();
        let mut infeasible = 0;
        for _ in 0..200 {
            let mut r = Proximity::default();
            let k = 1 + (rng.uniform(0.0, 5.0) as usize);
            for _ in 0..k {
                let ang = rng.uniform(0.0, std::f64::consts::TAU);
                let d = rng.uniform(0.3, 1.0);
                r.push(obstacle(d, Vec2::new(ang.cos(), ang.sin())), d);
            }
            let nominal = Vec2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
            let v = Vec2::new(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
            let (a, rep) = safe_acceleration(&set, &state(nominal, v), None, &r);
            let planes: Vec<(Vec2, f64)> = r
                .objects()
                .iter()
                .map(|o| {
                    let h = o.distance - set.footprint_radius - set.safety_distance;
                    (o.normal, -set.kv * o.normal.dot(&v) - set.kp * h)
                })
                .collect();
            let ok = |x: &Vec2| planes.iter().all(|(g, b)| g.dot(x) >= b - 1e-9);
            if rep.infeasible {
                infeasible += 1;
                continue;
            }
            assert!(ok(&a), "{a} violates");
            let cost = (a - nominal).norm();
            for i in -60..=60 {
                for j in -60..=60 {
                    let x = a + Vec2::new(i as f64, j as f64) * 0.05;
                    if ok(&x) {
                        assert!((x - nominal).norm() >= cost - 1e-9, "{x} beats {a}");
                    }
                }
            }
        }
        eprintln!("{infeasible} of 200 random programs infeasible");
        assert!(infeasible < 200);
    }

    #[test]
    fn opposite_walls_closer_than_the_footprint_are_infeasible() {
        let set = AvoidanceSettings::default();
        let mut r = Proximity::default();
        // squeezed: both barriers negative and demanding opposite accelerations
        r.push(obstacle(0.2, Vec2::new(1.0, 0.0)), 0.2);
        r.push(obstacle(0.2, Vec2::new(-1.0, 0.0)), 0.2);
        let (_, rep) = safe_acceleration(&set, &state(Vec2::zeros(), Vec2::zeros()), None, &r);
        assert!(rep.active && rep.infeasible);
    }
}
