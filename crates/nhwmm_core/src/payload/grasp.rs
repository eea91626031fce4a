//! Grasp description by the virtual linkage (Williams & Khatib 1993), eqs. (3)-(7).
//!
//! Each end-effector is pinned to the payload at grasp point `rho_i` (payload frame) by a passive
//! revolute joint: it transmits a planar force `F_i` and no moment. The resultant wrench is
//! `F_o = W F` (eq. 3) with `W_i = [I_2; (z x r_i)^T]`, `r_i = R(psi) rho_i`. The internal forces
//! are the forces in the `2N - 3` members of a statically determinate planar truss between the
//! grasp points: member (1, 2), then (k-2, k) and (k-1, k) for k = 3..N. A tension `t_m > 0` in
//! member (j, k) with unit vector `u` from j to k is the pair `F_j = -t u`, `F_k = +t u`; the
//! columns of E collect these. Then (eqs. 4-7)
//!
//! ```text
//! G = [W; (E^T E)^-1 E^T],   G^-1 = [W^T (W W^T)^-1, E],   W E = 0
//! ```
//! Everything is computed in the payload frame once (the truss turns with the payload), so an
//! agent's share of a wrench, and the internal forces of measured grasp forces, cost O(1) per
//! agent.

use crate::error::{Error, Result};
use crate::math::{cross2, perp, rotate, Mat2, Mat3, Mat3x2, Rot2, Vec2, Vec3};
use nalgebra::DMatrix;

/// A member of the virtual truss between grasp points `a < b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Member {
    pub a: usize,
    pub b: usize,
    /// Unit vector from a to b, payload frame.
    pub direction: Vec2,
}

/// The virtual linkage of N grasp points and everything derived from it.
#[derive(Debug, Clone)]
pub struct VirtualLinkage {
    grasps: Vec<Vec2>,
    members: Vec<Member>,
    /// `W_i^T (W W^T)^-1` per agent, payload frame (2 x 3).
    resultant_share: Vec<nalgebra::SMatrix<f64, 2, 3>>,
    /// Members incident to each agent with the sign of the agent's force per unit tension.
    incident: Vec<Vec<(usize, f64)>>,
}

/// `W_i` (3 x 2) for a grasp at `r` (any frame): `[I_2; (z x r)^T]`.
#[inline]
pub fn grasp_map(r: Vec2) -> Mat3x2 {
    let p = perp(r);
    Mat3x2::new(1.0, 0.0, 0.0, 1.0, p.x, p.y)
}

/// The minimum distance between grasp points, m.
pub const MIN_GRASP_SEPARATION: f64 = 1e-6;

impl VirtualLinkage {
    /// The linkage of grasp points `rho_i` (payload frame, m). Errors for N < 2, coincident
    /// points or three consecutive collinear points (the truss would be a mechanism).
    pub fn new(grasps: &[Vec2]) -> Result<Self> {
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
        let mut members = Vec::with_capacity(2 * n - 3);
        let mut push = |a: usize, b: usize| -> Result<()> {
            let d = grasps[b] - grasps[a];
            let len = d.norm();
            if len < MIN_GRASP_SEPARATION {
                return Err(Error::DegenerateGrasp {
                    agents: vec![a, b],
                    reason: format!("grasp points coincide (distance {len:.3e} m)"),
                });
            }
            members.push(Member {
                a,
                b,
                direction: d / len,
            });
            Ok(())
        };
        push(0, 1)?;
        for k in 2..n {
            push(k - 2, k)?;
            push(k - 1, k)?;
        }
        // every pair must be apart, not just truss neighbours
        if let Some((i, j)) = coincident_pair(grasps, MIN_GRASP_SEPARATION) {
            return Err(Error::DegenerateGrasp {
                agents: vec![i, j],
                reason: "grasp points coincide".into(),
            });
        }
        for k in 2..n {
            let (u, v) = (
                members[1 + 2 * (k - 2)].direction,
                members[2 + 2 * (k - 2)].direction,
            );
            if cross2(u, v).abs() < 1e-6 {
                return Err(Error::DegenerateGrasp {
                    agents: vec![k - 2, k - 1, k],
                    reason: "three consecutive grasp points are collinear: the virtual truss \
                             has no stiffness there (reorder the agents)"
                        .into(),
                });
            }
        }
        let mut wwt = Mat3::zeros();
        for g in grasps {
            let w = grasp_map(*g);
            wwt += w * w.transpose();
        }
        let wwt_inv = wwt.try_inverse().ok_or_else(|| Error::Singular {
            what: "W W^T".into(),
        })?;
        let resultant_share = grasps
            .iter()
            .map(|g| grasp_map(*g).transpose() * wwt_inv)
            .collect();
        let mut incident = vec![Vec::new(); n];
        for (m, mem) in members.iter().enumerate() {
            incident[mem.a].push((m, -1.0));
            incident[mem.b].push((m, 1.0));
        }
        Ok(VirtualLinkage {
            grasps: grasps.to_vec(),
            members,
            resultant_share,
            incident,
        })
    }

    /// Number of grasps N.
    pub fn len(&self) -> usize {
        self.grasps.len()
    }

    /// Never empty (N >= 2).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The grasp points rho_i, payload frame.
    pub fn grasps(&self) -> &[Vec2] {
        &self.grasps
    }

    /// The truss members (2N - 3).
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// Number of internal forces, 2N - 3.
    pub fn n_internal(&self) -> usize {
        self.members.len()
    }

    /// Agent `i`'s rows of eq. (6): `F_i = Gbar_res,i F_o + Gbar_int,i F_int`, world frame, for a
    /// payload at heading `psi`, a world-frame wrench `F_o` and member tensions `internal` (N).
    /// Costs O(1): only the members incident to agent i are read.
    pub fn agent_share(&self, i: usize, psi: f64, wrench: &Vec3, internal: &[f64]) -> Vec2 {
        self.agent_share_rotated(i, &Rot2::new(psi), wrench, internal)
    }

    /// [`agent_share`](Self::agent_share) with the payload's rotation given.
    #[inline]
    pub fn agent_share_rotated(
        &self,
        i: usize,
        rot: &Rot2,
        wrench: &Vec3,
        internal: &[f64],
    ) -> Vec2 {
        let f_body = rot.apply_inverse(Vec2::new(wrench.x, wrench.y));
        let w_body = Vec3::new(f_body.x, f_body.y, wrench.z);
        let mut share = self.resultant_share[i] * w_body;
        for &(m, sign) in &self.incident[i] {
            share += self.members[m].direction * (sign * internal[m]);
        }
        rot.apply(share)
    }

    /// The resultant wrench `F_o = W F` (eq. 3), world frame, of world-frame grasp forces.
    pub fn resultant(&self, psi: f64, forces: &[Vec2]) -> Vec3 {
        let mut w = Vec3::zeros();
        for (g, f) in self.grasps.iter().zip(forces) {
            w += grasp_map(rotate(psi, *g)) * f;
        }
        w
    }

    /// The internal forces `F_int = (E^T E)^-1 E^T F` of world-frame grasp forces, written to
    /// `out` (2N - 3), in O(N): the resultant part is removed, then the truss is solved node by
    /// node from the last (method of joints); each node has exactly two new members.
    pub fn internal_forces(&self, psi: f64, forces: &[Vec2], out: &mut [f64]) {
        let n = self.len();
        debug_assert_eq!(out.len(), self.n_internal());
        // resultant in the payload frame
        let mut w = Vec3::zeros();
        for (g, f) in self.grasps.iter().zip(forces) {
            w += grasp_map(*g) * rotate(-psi, *f);
        }
        // residual at node k = F_k - W_k^T (W W^T)^-1 F_o - (already solved members' forces)
        let residual = |k: usize| rotate(-psi, forces[k]) - self.resultant_share[k] * w;
        let solved_at = |k: usize, out: &[f64]| -> Vec2 {
            // members where k is the first node, solved before node k
            let mut s = Vec2::zeros();
            for &(m, sign) in &self.incident[k] {
                if sign < 0.0 {
                    s += self.members[m].direction * (-out[m]);
                }
            }
            s
        };
        for k in (2..n).rev() {
            let (ma, mb) = (1 + 2 * (k - 2), 2 + 2 * (k - 2));
            let rem = residual(k) - solved_at(k, out);
            let a = Mat2::from_columns(&[self.members[ma].direction, self.members[mb].direction]);
            // non-singular: consecutive grasp points are not collinear (checked in `new`)
            let det = a.determinant();
            let t = Vec2::new(
                (a[(1, 1)] * rem.x - a[(0, 1)] * rem.y) / det,
                (-a[(1, 0)] * rem.x + a[(0, 0)] * rem.y) / det,
            );
            out[ma] = t.x;
            out[mb] = t.y;
        }
        let rem = residual(1) - solved_at(1, out);
        out[0] = self.members[0].direction.dot(&rem);
    }

    /// W (3 x 2N), world frame, for a payload at heading `psi` (dense, for users and tests).
    pub fn grasp_matrix(&self, psi: f64) -> DMatrix<f64> {
        let n = self.len();
        let mut w = DMatrix::zeros(3, 2 * n);
        for (i, g) in self.grasps.iter().enumerate() {
            w.fixed_view_mut::<3, 2>(0, 2 * i)
                .copy_from(&grasp_map(rotate(psi, *g)));
        }
        w
    }

    /// E (2N x (2N-3)), world frame: column m holds the grasp forces of a unit tension in member m.
    pub fn internal_force_basis(&self, psi: f64) -> DMatrix<f64> {
        let n = self.len();
        let mut e = DMatrix::zeros(2 * n, self.n_internal());
        for (m, mem) in self.members.iter().enumerate() {
            let u = rotate(psi, mem.direction);
            e.fixed_view_mut::<2, 1>(2 * mem.a, m).copy_from(&(-u));
            e.fixed_view_mut::<2, 1>(2 * mem.b, m).copy_from(&u);
        }
        e
    }

    /// G of eq. (4), 2N x 2N: `[W; (E^T E)^-1 E^T]`.
    pub fn grasp_description_matrix(&self, psi: f64) -> Result<DMatrix<f64>> {
        let w = self.grasp_matrix(psi);
        let e = self.internal_force_basis(psi);
        let ete_inv = (e.transpose() * &e)
            .try_inverse()
            .ok_or_else(|| Error::Singular {
                what: "E^T E".into(),
            })?;
        let n = self.len();
        let mut g = DMatrix::zeros(2 * n, 2 * n);
        g.rows_mut(0, 3).copy_from(&w);
        g.rows_mut(3, 2 * n - 3)
            .copy_from(&(ete_inv * e.transpose()));
        Ok(g)
    }

    /// G^-1 of eq. (7), 2N x 2N: `[W^T (W W^T)^-1, E]`.
    pub fn grasp_description_inverse(&self, psi: f64) -> Result<DMatrix<f64>> {
        let w = self.grasp_matrix(psi);
        let e = self.internal_force_basis(psi);
        let wwt_inv = (&w * w.transpose())
            .try_inverse()
            .ok_or_else(|| Error::Singular {
                what: "W W^T".into(),
            })?;
        let n = self.len();
        let mut gi = DMatrix::zeros(2 * n, 2 * n);
        gi.columns_mut(0, 3).copy_from(&(w.transpose() * wwt_inv));
        gi.columns_mut(3, 2 * n - 3).copy_from(&e);
        Ok(gi)
    }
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
