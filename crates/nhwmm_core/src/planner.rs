//! A collision-free path for the collective's footprint, a disc of radius `r` about the
//! payload's reference point, from a start to a goal among fixed obstacles: A* on a grid over
//! the obstacles inflated by `r` plus one grid cell, the grid path shortened by line of sight,
//! then resampled so that the waypoint spline (`trajectory::Waypoints`) follows the polyline
//! closely, and the spline itself checked clear of the inflated obstacles.
//!
//! Setup-time code (it allocates); the run only evaluates the resulting [`Waypoints`].
//! Moving obstacles are not planned around (the bases' avoidance term handles them).

use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::obstacles::Obstacle;
use crate::scenario::MAX_WAYPOINTS;
use crate::trajectory::{Path, Waypoints};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The most grid cells one search may use.
pub const MAX_GRID_CELLS: usize = 4_000_000;

/// What to plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRequest {
    pub start: Vec2,
    pub goal: Vec2,
    /// The footprint disc's radius, m: the path keeps its centre this far from every obstacle.
    pub radius: f64,
    /// Grid cell size, m. Default 0.05.
    pub resolution: f64,
    /// Largest spacing of the waypoints handed to the spline, m. Default 0.25. The resampled
    /// path may have at most [`MAX_WAYPOINTS`] points.
    pub spacing: f64,
    /// What the keys are prefixed with in error messages: `"reference."` (the default, a
    /// scenario's `reference` table) or `""` (`nhwmm.plan_path`'s own arguments).
    pub key_prefix: String,
}

impl PlanRequest {
    /// A request with the default resolution and spacing.
    pub fn new(start: Vec2, goal: Vec2, radius: f64) -> Self {
        PlanRequest {
            start,
            goal,
            radius,
            resolution: 0.05,
            spacing: 0.25,
            key_prefix: "reference.".into(),
        }
    }
}

fn infeasible(reason: String) -> Error {
    Error::Infeasible { reason }
}

/// The clearance of the point `p` beyond `radius` to the nearest fixed obstacle, and its index.
fn clearance(obstacles: &[Obstacle], p: &Vec2, radius: f64) -> (f64, Option<usize>) {
    obstacles
        .iter()
        .enumerate()
        .filter(|(_, o)| o.velocity == Vec2::zeros())
        .map(|(i, o)| (o.disc_distance(p, radius, 0.0).distance, Some(i)))
        .fold((f64::INFINITY, None), |a, b| if b.0 < a.0 { b } else { a })
}

#[derive(Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    cell: usize,
}
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        other.f.total_cmp(&self.f).then(other.cell.cmp(&self.cell))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The planned polyline from `req.start` to `req.goal` (both included), resampled at most
/// `req.spacing` apart. Errors ([`Error::Infeasible`]) name why the goal cannot be reached: the
/// start or the goal is within the footprint of an obstacle (named by its index), or the
/// obstacles close every way for a footprint of this radius. A resampled path of more than
/// [`MAX_WAYPOINTS`] points is refused before it is built ([`Error::Config`] naming `spacing`),
/// as is a `resolution` so coarse that distinct start and goal share a grid cell with no clear
/// line between them.
pub fn plan_polyline(obstacles: &[Obstacle], req: &PlanRequest) -> Result<Vec<Vec2>> {
    let key = |name: &str| format!("{}{name}", req.key_prefix);
    for (name, v) in [
        ("footprint_radius", req.radius),
        ("resolution", req.resolution),
        ("spacing", req.spacing),
    ] {
        if !(v.is_finite() && (0.0..=crate::model::params::MAX_PARAM_MAGNITUDE).contains(&v))
            || (name != "footprint_radius" && v == 0.0)
        {
            return Err(Error::InvalidParameter {
                name: key(name),
                value: v,
                requirement: "finite, positive (footprint_radius: non-negative) and at most 1e12",
            });
        }
    }
    crate::error::check_finite(&key("start"), req.start.iter())?;
    crate::error::check_finite(&key("goal"), req.goal.iter())?;
    let r = req.radius;
    for (what, p) in [("start", req.start), ("goal", req.goal)] {
        let (c, i) = clearance(obstacles, &p, r);
        if c < 0.0 {
            return Err(infeasible(format!(
                "reference: the {what} [{:.3}, {:.3}] is within {r} m (the footprint radius) of \
                 obstacles[{}]",
                p.x,
                p.y,
                i.unwrap_or(0)
            )));
        }
    }
    let h = req.resolution;
    // the grid: a box holding start, goal and every fixed obstacle, one footprint around
    let (mut lo, mut hi) = (req.start.inf(&req.goal), req.start.sup(&req.goal));
    for o in obstacles.iter().filter(|o| o.velocity == Vec2::zeros()) {
        let (c, rad) = o.bounding_circle(0.0);
        lo = lo.inf(&(c - Vec2::repeat(rad)));
        hi = hi.sup(&(c + Vec2::repeat(rad)));
    }
    let pad = r + 4.0 * h;
    lo -= Vec2::repeat(pad);
    hi += Vec2::repeat(pad);
    let nx = ((hi.x - lo.x) / h).ceil() as usize + 1;
    let ny = ((hi.y - lo.y) / h).ceil() as usize + 1;
    if nx.saturating_mul(ny) > MAX_GRID_CELLS {
        return Err(Error::InvalidParameter {
            name: key("resolution"),
            value: h,
            requirement: "coarse enough for at most 4e6 grid cells over the obstacles",
        });
    }
    let point = |c: usize| lo + Vec2::new((c % nx) as f64, (c / nx) as f64) * h;
    let cell_of = |p: &Vec2| {
        let i = ((p.x - lo.x) / h).round() as usize;
        let j = ((p.y - lo.y) / h).round() as usize;
        j.min(ny - 1) * nx + i.min(nx - 1)
    };
    // free cells keep one more cell of clearance than the footprint (the grid's error)
    let margin = h;
    let free: Vec<bool> = (0..nx * ny)
        .map(|c| clearance(obstacles, &point(c), r + margin).0 >= 0.0)
        .collect();
    let (s, g) = (cell_of(&req.start), cell_of(&req.goal));
    // the shortcut's test: the straight line from a to b keeps the footprint and half a cell clear
    let clear = |a: &Vec2, b: &Vec2| {
        let n = (((b - a).norm() / (h / 4.0)).ceil() as usize).max(1);
        (0..=n).all(|k| {
            let p = a + (b - a) * (k as f64 / n as f64);
            clearance(obstacles, &p, r + margin / 2.0).0 >= 0.0
        })
    };
    let distance = (req.goal - req.start).norm();
    if s == g && distance > 1e-9 {
        // one cell holds both: the grid cannot tell a way, only the straight line can be tried
        if !clear(&req.start, &req.goal) {
            return Err(Error::Config {
                key: key("resolution"),
                message: format!(
                    "{h} m puts the start and the goal ({distance:.3e} m apart) in one grid \
                     cell, and the straight line between them is not clear; use a resolution \
                     finer than their distance"
                ),
            });
        }
        return resample(&[req.start, req.goal], req, &key);
    }
    let mut cost = vec![f64::INFINITY; nx * ny];
    let mut parent = vec![usize::MAX; nx * ny];
    let mut heap = BinaryHeap::new();
    let heuristic = |c: usize| (point(c) - point(g)).norm();
    cost[s] = 0.0;
    heap.push(Open {
        f: heuristic(s),
        cell: s,
    });
    let steps: [(isize, isize); 8] = [
        (1, 0),
        (-1, 0),
        (0, 1),
        (0, -1),
        (1, 1),
        (1, -1),
        (-1, 1),
        (-1, -1),
    ];
    let mut found = false;
    while let Some(Open { f, cell }) = heap.pop() {
        if cell == g {
            found = true;
            break;
        }
        if f > cost[cell] + heuristic(cell) + 1e-12 {
            continue;
        }
        let (ci, cj) = ((cell % nx) as isize, (cell / nx) as isize);
        for (di, dj) in steps {
            let (i, j) = (ci + di, cj + dj);
            if i < 0 || j < 0 || i >= nx as isize || j >= ny as isize {
                continue;
            }
            let next = j as usize * nx + i as usize;
            // the start and goal cells may sit in the margin: they were checked above
            if !free[next] && next != g {
                continue;
            }
            let c = cost[cell] + h * ((di * di + dj * dj) as f64).sqrt();
            if c < cost[next] {
                cost[next] = c;
                parent[next] = cell;
                heap.push(Open {
                    f: c + heuristic(next),
                    cell: next,
                });
            }
        }
    }
    if !found {
        let (_, near) = clearance(obstacles, &req.goal, r);
        return Err(infeasible(format!(
            "reference: the goal [{:.3}, {:.3}] cannot be reached from the start [{:.3}, {:.3}] \
             by a footprint of radius {r} m: the obstacles (nearest the goal: obstacles[{}]) \
             close every way",
            req.goal.x,
            req.goal.y,
            req.start.x,
            req.start.y,
            near.unwrap_or(0)
        )));
    }
    let mut cells = vec![g];
    while let Some(&c) = cells.last() {
        if c == s {
            break;
        }
        cells.push(parent[c]);
    }
    cells.reverse();
    let mut grid_path: Vec<Vec2> = cells.iter().map(|&c| point(c)).collect();
    grid_path[0] = req.start;
    *grid_path.last_mut().expect("at least the goal") = req.goal;
    // shortcut: from each kept point, the farthest later point in clear line of sight
    let mut kept = vec![grid_path[0]];
    let mut i = 0;
    while i + 1 < grid_path.len() {
        let mut j = grid_path.len() - 1;
        while j > i + 1 && !clear(&grid_path[i], &grid_path[j]) {
            j -= 1;
        }
        kept.push(grid_path[j]);
        i = j;
    }
    resample(&kept, req, &key)
}

/// The polyline `kept` with every segment resampled at most `req.spacing` apart, so the spline
/// hugs it; refused ([`Error::Config`] naming `spacing`) before allocating if that takes more
/// than [`MAX_WAYPOINTS`] points.
fn resample(kept: &[Vec2], req: &PlanRequest, key: &dyn Fn(&str) -> String) -> Result<Vec<Vec2>> {
    // counted in floating point: a tiny spacing makes a segment's count overflow a usize
    let pieces = |w: &[Vec2]| ((w[1] - w[0]).norm() / req.spacing).ceil().max(1.0);
    let total = 1.0 + kept.windows(2).map(pieces).sum::<f64>();
    if total > MAX_WAYPOINTS as f64 {
        let length: f64 = kept.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let segments = kept.len() - 1;
        let remedy = if segments + 1 < MAX_WAYPOINTS {
            format!(
                "raise spacing to at least {:.4} m or shorten the path",
                length / (MAX_WAYPOINTS - 1 - segments) as f64
            )
        } else {
            "shorten the path or use a coarser resolution".to_string()
        };
        return Err(Error::Config {
            key: key("spacing"),
            message: format!(
                "{} m resamples the planned path ({} m long, {segments} straight pieces) into \
                 {total:.3e} waypoints; at most {MAX_WAYPOINTS}: {remedy}",
                crate::error::float(req.spacing),
                crate::error::float4(length)
            ),
        });
    }
    let mut out = Vec::with_capacity(total as usize);
    out.push(kept[0]);
    for w in kept.windows(2) {
        let n = pieces(w) as usize;
        for k in 1..=n {
            out.push(w[0] + (w[1] - w[0]) * (k as f64 / n as f64));
        }
    }
    out.dedup_by(|a, b| (*a - *b).norm() <= 1e-9);
    if out.len() < 2 {
        return Err(infeasible(format!(
            "reference: the start and the goal coincide ([{:.3}, {:.3}]): nothing to plan",
            req.start.x, req.start.y
        )));
    }
    Ok(out)
}

/// The planned waypoint trajectory ([`plan_polyline`] through [`Waypoints::new`] with `speed`
/// and `accel`), checked clear: every point of the spline, sampled every 2 mm of path, keeps the
/// footprint radius from every fixed obstacle.
pub fn plan_path(
    obstacles: &[Obstacle],
    req: &PlanRequest,
    speed: f64,
    accel: f64,
) -> Result<Waypoints> {
    let points = plan_polyline(obstacles, req)?;
    let w = Waypoints::new(points, speed, accel, "reference")?;
    let t_end = w.duration();
    let path = Path::Waypoints(w.clone());
    let n = ((t_end * speed / 0.002).ceil() as usize).clamp(1, 1_000_000);
    for k in 0..=n {
        let t = t_end * k as f64 / n as f64;
        let pos = path.at(t).position;
        let (c, i) = clearance(obstacles, &pos, req.radius);
        if c < 0.0 {
            return Err(infeasible(format!(
                "reference: the smoothed path comes {:.4} m inside the footprint's clearance \
                 of obstacles[{}] at t = {t:.2} s; use a finer `resolution` or a smaller \
                 `spacing`",
                -c,
                i.unwrap_or(0)
            )));
        }
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field() -> Vec<Obstacle> {
        vec![
            Obstacle::circle(Vec2::new(1.0, 0.0), 0.4),
            Obstacle::circle(Vec2::new(2.2, 0.6), 0.3),
            {
                let mut o = Obstacle::polygon(vec![
                    Vec2::new(3.0, -1.0),
                    Vec2::new(3.6, -1.0),
                    Vec2::new(3.6, 0.3),
                    Vec2::new(3.0, 0.3),
                ]);
                o.validate("p").unwrap();
                o
            },
        ]
    }

    #[test]
    fn the_planned_spline_keeps_the_footprint_clear_and_ends_at_the_goal() {
        let obs = field();
        let req = PlanRequest::new(Vec2::new(0.0, 0.0), Vec2::new(4.5, 0.0), 0.3);
        let w = plan_path(&obs, &req, 0.2, 0.1).unwrap();
        let t_end = w.duration();
        let w_points = w.points.clone();
        let w = Path::Waypoints(w);
        let mut worst = f64::INFINITY;
        for k in 0..=4000 {
            let p = w.at(t_end * k as f64 / 4000.0).position;
            worst = worst.min(clearance(&obs, &p, 0.3).0);
        }
        assert!(worst >= 0.0, "clearance {worst}");
        eprintln!("smallest clearance beyond the footprint {worst:.4} m"); // measured: 0.03 m
        assert!((w.at(t_end + 1.0).position - req.goal).norm() < 1e-12);
        // the straight line is blocked: the path is longer than it but not absurdly
        let len: f64 = w_points.windows(2).map(|s| (s[1] - s[0]).norm()).sum();
        assert!(len > 4.5 && len < 7.0, "length {len}");
    }

    #[test]
    fn an_unreachable_goal_is_refused_naming_why() {
        let obs = field();
        // inside an obstacle's footprint
        let req = PlanRequest::new(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.5), 0.3);
        match plan_path(&obs, &req, 0.2, 0.1) {
            Err(Error::Infeasible { reason }) => {
                assert!(
                    reason.contains("goal") && reason.contains("obstacles[0]"),
                    "{reason}"
                )
            }
            other => panic!("{other:?}"),
        }
        // enclosed by a ring of circles
        let ring: Vec<Obstacle> = (0..12)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 12.0;
                Obstacle::circle(Vec2::new(5.0 + a.cos(), a.sin()), 0.15)
            })
            .collect();
        let req = PlanRequest::new(Vec2::new(0.0, 0.0), Vec2::new(5.0, 0.0), 0.2);
        match plan_path(&ring, &req, 0.2, 0.1) {
            Err(Error::Infeasible { reason }) => {
                assert!(reason.contains("close every way"), "{reason}")
            }
            other => panic!("{other:?}"),
        }
        // the same ring lets a small footprint through its gaps (0.22 m wide)
        let req = PlanRequest::new(Vec2::new(0.0, 0.0), Vec2::new(5.0, 0.0), 0.03);
        assert!(plan_path(&ring, &req, 0.2, 0.1).is_ok());
    }
}
