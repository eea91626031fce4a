//! Which grasp points the virtual truss joins: the member selection of the virtual linkage
//! (eqs. 4-7), chosen from the geometry alone.
//!
//! The grasp points are ordered by their angle around the grasp centroid and split into two
//! rails, the first half `p_0 .. p_{h-1}` and the second half `p_h .. p_{2h-1}` of that order
//! (`h = floor(N/2)`), so that `p_k` and `p_{k+h}` lie roughly opposite each other. The truss is a
//! braced ladder between the rails, built by Henneberg steps (every new node joined to two placed
//! ones, which keeps it statically determinate: `2N - 3` members):
//!
//! ```text
//! rung (p_0, p_h)
//! k = 1 .. h-1:  p_k     joined to p_{k-1} (rail) and p_{k-1+h} (diagonal)
//!                p_{k+h} joined to p_{k+h-1} (rail) and p_k (rung)
//! N odd:         p_{2h}  joined to p_{2h-1} (rail) and p_{h-1} (diagonal)
//! ```
//! Each new node's two members run one along its rail and one across the payload, near a right
//! angle for grasps around the payload, and no node has more than five members (four for even N), whatever N.
//! An even squeeze of a centrally symmetric layout is carried by the rungs alone.
//!
//! The order depends on the geometry only: the centroid is summed in lexicographic order of the
//! points, and angle ties are broken by the distance from the centroid, then by x, then by y
//! (coincident points are refused), so the member set, as pairs of grasp points, does not depend
//! on how the agents are numbered. Cost: one sort, O(N log N).

use crate::error::{Error, Result};
use crate::math::{cross2, Vec2};

/// The minimum distance between grasp points, m.
pub const MIN_GRASP_SEPARATION: f64 = 1e-6;

/// The least `|sin|` of the angle between a node's two new members: below it the layout is
/// refused (the truss would be a mechanism at that node).
pub const MIN_BRACING_SINE: f64 = 1e-6;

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

/// Refuses a pair of grasp points closer than [`MIN_GRASP_SEPARATION`], in O(N log N): a sweep
/// over the points sorted by x compares only points less than the separation apart in x.
fn check_separation(grasps: &[Vec2]) -> Result<()> {
    let mut by_x: Vec<usize> = (0..grasps.len()).collect();
    by_x.sort_by(|&i, &j| grasps[i].x.total_cmp(&grasps[j].x));
    for (k, &i) in by_x.iter().enumerate() {
        for &j in &by_x[k + 1..] {
            if grasps[j].x - grasps[i].x >= MIN_GRASP_SEPARATION {
                break;
            }
            let d = (grasps[j] - grasps[i]).norm();
            if d < MIN_GRASP_SEPARATION {
                return Err(Error::DegenerateGrasp {
                    agents: vec![i.min(j), i.max(j)],
                    reason: format!("grasp points coincide (distance {d:.3e} m)"),
                });
            }
        }
    }
    Ok(())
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
    let p = |k: usize| order[k];
    let h = n / 2;
    let mut pairs = Vec::with_capacity(2 * n - 3);
    let mut steps = Vec::with_capacity(n - 2);
    let mut min_sine: f64 = 1.0;
    let mut join = |node: usize,
                    x: usize,
                    y: usize,
                    pairs: &mut Vec<(usize, usize)>|
     -> Result<()> {
        let (u, v) = (
            (grasps[x] - grasps[node]).normalize(),
            (grasps[y] - grasps[node]).normalize(),
        );
        let s = cross2(u, v).abs();
        if s < MIN_BRACING_SINE {
            return Err(Error::DegenerateGrasp {
                agents: vec![x, y, node],
                reason: format!(
                    "the grasp points are nearly collinear: the virtual truss would brace agent \
                     {node} by two members {:.2e} rad from parallel (at least {MIN_BRACING_SINE:.0e} \
                     needed); spread the grasps",
                    s.asin()
                ),
            });
        }
        min_sine = min_sine.min(s);
        let m = pairs.len();
        pairs.push((node.min(x), node.max(x)));
        pairs.push((node.min(y), node.max(y)));
        steps.push(Step {
            node,
            members: [m, m + 1],
        });
        Ok(())
    };
    pairs.push((p(0).min(p(h)), p(0).max(p(h))));
    for k in 1..h {
        join(p(k), p(k - 1), p(k - 1 + h), &mut pairs)?;
        join(p(k + h), p(k + h - 1), p(k), &mut pairs)?;
    }
    if n % 2 == 1 {
        join(p(2 * h), p(2 * h - 1), p(h - 1), &mut pairs)?;
    }
    debug_assert_eq!(pairs.len(), 2 * n - 3);
    Ok(Topology {
        centroid: c,
        pairs,
        base: [p(0), p(h)],
        steps,
        min_bracing_sine: min_sine,
    })
}
