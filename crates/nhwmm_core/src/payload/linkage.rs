//! Which grasp points the virtual truss joins: the member selection of the virtual linkage
//! (eqs. 4-7), chosen from the geometry alone.
//!
//! The grasp points are ordered by their angle around the grasp centroid (positions
//! `0 .. N-1`) and placed in bisection order of those positions (0, N/2, N/4, 3N/4, N/8 ...:
//! [`bisection_order`]), so that every stage of the build spreads evenly around the payload. The
//! first two are joined by member 0; every later node is joined to two placed nodes (a Henneberg
//! step, which keeps the truss statically determinate: `2N - 3` members, rigid while the two
//! members are not parallel):
//!
//! - the placed node nearest in angle to `theta + 5 pi / 6` ([`FAR_TURN`]), and
//! - the placed node nearest in angle to `theta - pi / 2` ([`BACK_TURN`]), another one if that is
//!   the first.
//!
//! For grasps on a circle the two members meet at 60 degrees (half the 120 degree arc between
//! the targets), and they reach across the payload, so a load anywhere is carried by members of
//! every direction without long chains of short members. If the two members of this default
//! pair are less than [`FALLBACK_SINE`] from parallel (irregular layouts), the best-braced pair
//! among five candidates (the two above, the placed node nearest to `theta + pi / 2`, and the
//! placed angular neighbours before and after) is used; below [`MIN_BRACING_SINE`] the layout
//! is refused, naming the agents and the angle.
//!
//! The result depends on the geometry only: the centroid is summed in lexicographic order of the
//! points; angle ties are broken by the distance from the centroid, then by x, then by y
//! (coincident points are refused); equally near candidates go to the lower angular position.
//! So the member set, as pairs of grasp points, does not depend on how the agents are numbered.
//! Cost: two sorts and one ordered-set query per target, O(N log N).

use crate::error::{Error, Result};
use crate::math::{cross2, Vec2};
use std::collections::BTreeSet;

/// The minimum distance between grasp points, m.
pub const MIN_GRASP_SEPARATION: f64 = 1e-6;

/// The least `|sin|` of the angle between a node's two new members: below it the layout is
/// refused (the truss would be a mechanism at that node).
pub const MIN_BRACING_SINE: f64 = 1e-6;

/// The turn around the centroid, from a new node, of the placed node its first member goes to:
/// 5 pi / 6 (150 degrees).
pub const FAR_TURN: f64 = 5.0 * std::f64::consts::FRAC_PI_6;

/// The turn of its second member's node: -pi / 2 (a quarter turn back).
pub const BACK_TURN: f64 = -std::f64::consts::FRAC_PI_2;

/// Below this `|sin|` between the default pair of members (0.87 for grasps on a circle: the two members meet at 60 degrees),
/// the best-braced pair among five candidates is taken instead.
pub const FALLBACK_SINE: f64 = 0.3;

/// One Henneberg step: `node` joined to two placed nodes by members `members` (indices into the
/// member list).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub node: usize,
    pub members: [usize; 2],
}

/// The truss topology: member end points (agent indices, `a < b`) and how it was built.
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    /// Grasp centroid, payload frame, m.
    pub centroid: Vec2,
    /// Member end points `(a, b)`, `a < b`, in the order they were placed.
    pub pairs: Vec<(usize, usize)>,
    /// The first two placed nodes (joined by member 0).
    pub base: [usize; 2],
    /// The Henneberg steps after the base, in placement order.
    pub steps: Vec<Step>,
    /// The least `|sin|` of the angle between a step's two members (1 for N = 2).
    pub min_bracing_sine: f64,
}

/// The grasp centroid, summed in lexicographic order of the points (bitwise independent of the
/// agents' numbering).
pub fn centroid(grasps: &[Vec2]) -> Vec2 {
    let mut sorted: Vec<Vec2> = grasps.to_vec();
    sorted.sort_by(|p, q| p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)));
    sorted.iter().fold(Vec2::zeros(), |s, p| s + p) / grasps.len() as f64
}

/// Refuses a pair of grasp points closer than [`MIN_GRASP_SEPARATION`], in O(N) expected time
/// ([`coincident_pair`]).
fn check_separation(grasps: &[Vec2]) -> Result<()> {
    match coincident_pair(grasps, MIN_GRASP_SEPARATION) {
        Some((i, j)) => Err(Error::DegenerateGrasp {
            agents: vec![i, j],
            reason: format!(
                "grasp points coincide (distance {:.3e} m)",
                (grasps[j] - grasps[i]).norm()
            ),
        }),
        None => Ok(()),
    }
}

/// The members of the virtual truss of `grasps` (payload frame): see the module docs. Errors
/// for N < 2, non-finite or coincident points, and for a node whose two members are parallel
/// within [`MIN_BRACING_SINE`] (nearly collinear grasps: the error names the three agents and
/// the angle).
pub fn select_members(grasps: &[Vec2]) -> Result<Topology> {
    let n = grasps.len();
    if n < 2 {
        return Err(Error::TooFewAgents { got: n });
    }
    for (i, g) in grasps.iter().enumerate() {
        if !g.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite {
                quantity: format!("grasp point of agent {i}"),
            });
        }
    }
    check_separation(grasps)?;
    let c = centroid(grasps);
    // angle around the centroid in (-pi, pi] (-0.0 made +0.0 so that atan2 gives +pi, not -pi),
    // then distance, then x, then y
    let key = |i: usize| {
        let d = grasps[i] - c;
        (
            (d.y + 0.0).atan2(d.x + 0.0),
            d.norm(),
            grasps[i].x,
            grasps[i].y,
        )
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| {
        let (a, b) = (key(i), key(j));
        a.0.total_cmp(&b.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.total_cmp(&b.2))
            .then(a.3.total_cmp(&b.3))
    });
    let angles: Vec<f64> = order.iter().map(|&i| key(i).0).collect();
    let mut placed = BTreeSet::new();
    let mut pairs = Vec::with_capacity(2 * n - 3);
    let mut steps = Vec::with_capacity(n - 2);
    let mut min_sine: f64 = 1.0;
    let sequence = bisection_order(n);
    let (b0, b1) = (order[sequence[0]], order[sequence[1]]);
    pairs.push((b0.min(b1), b0.max(b1)));
    placed.insert(sequence[0]);
    placed.insert(sequence[1]);
    for &j in &sequence[2..] {
        let node = order[j];
        // candidates (angular positions), the default pair first
        let near = |target: f64, exclude: Option<usize>| {
            nearest_placed(&angles, &placed, wrap(angles[j] + target), exclude)
        };
        let far = near(FAR_TURN, None);
        let back = near(BACK_TURN, Some(far));
        let mut best = (
            far,
            back,
            bracing_sine(grasps, node, order[far], order[back]),
        );
        if best.2 < FALLBACK_SINE {
            let ahead = near(-BACK_TURN, Some(far));
            let (pred, succ) = placed_neighbours(&placed, j, n);
            let cands = [far, back, ahead, pred, succ];
            for (x, &a) in cands.iter().enumerate() {
                for &b in &cands[x + 1..] {
                    let s = if a == b {
                        0.0
                    } else {
                        bracing_sine(grasps, node, order[a], order[b])
                    };
                    if s > best.2 {
                        best = (a, b, s);
                    }
                }
            }
        }
        let (a, b, sine) = (order[best.0], order[best.1], best.2);
        if sine < MIN_BRACING_SINE {
            return Err(Error::DegenerateGrasp {
                agents: vec![a, b, node],
                reason: format!(
                    "the grasp points are nearly collinear: the virtual truss would brace agent \
                     {node} by two members {:.2e} rad from parallel (at least {MIN_BRACING_SINE:.0e} \
                     needed); spread the grasps",
                    sine.asin()
                ),
            });
        }
        min_sine = min_sine.min(sine);
        let m = pairs.len();
        pairs.push((node.min(a), node.max(a)));
        pairs.push((node.min(b), node.max(b)));
        steps.push(Step {
            node,
            members: [m, m + 1],
        });
        placed.insert(j);
    }
    debug_assert_eq!(pairs.len(), 2 * n - 3);
    Ok(Topology {
        centroid: c,
        pairs,
        base: [b0, b1],
        steps,
        min_bracing_sine: min_sine,
    })
}

/// Angle wrapped to (-pi, pi].
fn wrap(a: f64) -> f64 {
    crate::model::wrap_angle(a)
}

/// `|sin|` of the angle at `node` between the members to `a` and to `b`.
fn bracing_sine(grasps: &[Vec2], node: usize, a: usize, b: usize) -> f64 {
    let u = (grasps[a] - grasps[node]).normalize();
    let v = (grasps[b] - grasps[node]).normalize();
    cross2(u, v).abs()
}

/// The placed position (index into the angular order) nearest in angle to `target`, other than
/// `exclude`; ties go to the lower position. O(log N).
fn nearest_placed(
    angles: &[f64],
    placed: &BTreeSet<usize>,
    target: f64,
    exclude: Option<usize>,
) -> usize {
    let at = angles.partition_point(|&a| a < target);
    let dist = |k: usize| wrap(angles[k] - target).abs();
    let mut best: Option<(f64, usize)> = None;
    let mut consider = |k: usize| {
        if Some(k) != exclude {
            let d = dist(k);
            if best.is_none_or(|(bd, bk)| d < bd || (d == bd && k < bk)) {
                best = Some((d, k));
            }
        }
    };
    // two placed positions on either side (wrapping), enough with one excluded
    for &k in placed
        .range(at..)
        .take(2)
        .chain(placed.iter().take(2))
        .take(2)
    {
        consider(k);
    }
    for &k in placed
        .range(..at)
        .rev()
        .take(2)
        .chain(placed.iter().rev().take(2))
        .take(2)
    {
        consider(k);
    }
    best.map(|(_, k)| k).unwrap_or(0)
}

/// The placed positions before and after position `j` in the angular order (wrapping).
fn placed_neighbours(placed: &BTreeSet<usize>, j: usize, n: usize) -> (usize, usize) {
    let pred = placed
        .range(..j)
        .next_back()
        .or_else(|| placed.iter().next_back())
        .copied()
        .unwrap_or(0);
    let succ = placed
        .range(j + 1..n)
        .next()
        .or_else(|| placed.iter().next())
        .copied()
        .unwrap_or(0);
    (pred, succ)
}

/// The positions 0..n in bisection order: position `floor(v_k n)` for the base-2 radical
/// inverses `v_k` of k = 0, 1, 2, ... (0, 1/2, 1/4, 3/4, 1/8 ...), repeats skipped. Exact in
/// integers; every position appears once because the `2^L >= n` values `j / 2^L` are at most
/// `1/n` apart. O(N).
pub fn bisection_order(n: usize) -> Vec<usize> {
    let bits = usize::BITS - (n.max(2) - 1).leading_zeros();
    let mut seen = vec![false; n];
    let mut out = Vec::with_capacity(n);
    for k in 0..(1usize << bits) {
        let v = k.reverse_bits() >> (usize::BITS - bits);
        let j = ((v as u128 * n as u128) >> bits) as usize;
        if !seen[j] {
            seen[j] = true;
            out.push(j);
        }
    }
    out
}

/// The first pair `(i, j)`, `i < j`, of points closer than `sep` (smallest `j`, then smallest
/// `i`), in O(N) expected time: points are hashed into square cells of side `sep`, so a close
/// pair lies in the same or a neighbouring cell.
fn coincident_pair(points: &[Vec2], sep: f64) -> Option<(usize, usize)> {
    use std::collections::HashMap;
    let cell = |p: &Vec2| ((p.x / sep).floor() as i64, (p.y / sep).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::with_capacity(points.len());
    for (j, p) in points.iter().enumerate() {
        let (cx, cy) = cell(p);
        let mut found: Option<usize> = None;
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                let key = (cx.saturating_add(dx), cy.saturating_add(dy));
                for &i in grid.get(&key).map_or(&[][..], |v| v.as_slice()) {
                    if (points[i] - p).norm() < sep {
                        found = Some(found.map_or(i, |f| f.min(i)));
                    }
                }
            }
        }
        if let Some(i) = found {
            return Some((i, j));
        }
        grid.entry((cx, cy)).or_default().push(j);
    }
    None
}

#[cfg(test)]
mod coincident_tests {
    use super::*;

    /// The quadratic check it replaces, for comparison.
    fn brute(points: &[Vec2], sep: f64) -> Option<(usize, usize)> {
        (0..points.len())
            .flat_map(|j| (0..j).map(move |i| (i, j)))
            .find(|&(i, j)| (points[j] - points[i]).norm() < sep)
    }

    #[test]
    fn grid_check_finds_the_pairs_the_quadratic_check_finds() {
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..200 {
            // points on a coarse lattice of step ~sep so that near pairs and cell edges occur
            let pts: Vec<Vec2> = (0..40)
                .map(|_| {
                    Vec2::new(
                        (rnd() * 12.0).floor() * 0.6e-6,
                        (rnd() * 12.0).floor() * 0.6e-6,
                    )
                })
                .collect();
            assert_eq!(
                coincident_pair(&pts, 1e-6),
                brute(&pts, 1e-6),
                "trial {trial}"
            );
        }
        let far: Vec<Vec2> = (0..1000).map(|i| Vec2::new(0.0, i as f64 * 1e-3)).collect();
        assert_eq!(coincident_pair(&far, 1e-6), None);
    }

    #[test]
    fn grasp_separation_of_60000_agents_is_checked_in_linear_time() {
        // a vertical line: the case a sort-by-x sweep would make quadratic
        let pts: Vec<Vec2> = (0..60_000)
            .map(|i| Vec2::new(0.0, i as f64 * 1e-3))
            .collect();
        assert_eq!(coincident_pair(&pts, 1e-6), None);
        let mut dup = pts.clone();
        dup[59_999] = dup[17];
        assert_eq!(coincident_pair(&dup, 1e-6), Some((17, 59_999)));
    }
}
