//! Grasp description by the virtual linkage (Williams & Khatib 1993), eqs. (3)-(7).
//!
//! Each end-effector is pinned to the payload at grasp point `rho_i` (payload frame) by a passive
//! revolute joint: it transmits a planar force `F_i` and no moment. The resultant wrench is
//! `F_o = W F` (eq. 3) with `W_i = [I_2; (z x r_i)^T]`, `r_i = R(psi) rho_i`. The internal forces
//! are the forces in the `2N - 3` members of a statically determinate planar truss between the
//! grasp points (chosen from the geometry: [`super::linkage`]). A tension `t_m > 0` in
//! member (j, k) with unit vector `u` from j to k is the pair `F_j = -t u`, `F_k = +t u`; the
//! columns of E collect these. Then (eqs. 4-7)
//!
//! ```text
//! G = [W; (E^T E)^-1 E^T],   G^-1 = [W^T (W W^T)^-1, E],   W E = 0
//! ```
//! Everything is computed in the payload frame once (the truss turns with the payload), so an
//! agent's share of a wrench costs O(its number of members), and the internal forces of measured
//! grasp forces O(N) in all.

use super::linkage::{select_members, Topology};
use crate::error::{Error, Result};
use crate::lanes::Real;
use crate::math::{perp, rotate, M3x2, Mat2, Mat3, Rot2, Vec2, Vec3, V2};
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
    topology: Topology,
    /// The node whose equation along member 0 closes the method of joints.
    base_node: usize,
    /// Per agent, the members its Henneberg step placed (unused slots `usize::MAX`).
    own: Vec<[usize; 2]>,
}

/// `W_i` (3 x 2) for a grasp at `r` (any frame): `[I_2; (z x r)^T]`.
#[inline(always)]
pub fn grasp_map<T: Real>(r: V2<T>) -> M3x2<T> {
    let p = perp(r);
    let (one, zero) = (T::one(), T::zero());
    M3x2::new(one, zero, zero, one, p.x, p.y)
}

pub use super::linkage::{MIN_BRACING_SINE, MIN_GRASP_SEPARATION};

impl VirtualLinkage {
    /// The linkage of grasp points `rho_i` (payload frame, m), its members chosen by
    /// [`select_members`]. Errors for N < 2, non-finite or coincident points, or nearly
    /// collinear grasps (the truss would be a mechanism).
    pub fn new(grasps: &[Vec2]) -> Result<Self> {
        let n = grasps.len();
        let topology = select_members(grasps)?;
        let members: Vec<Member> = topology
            .pairs
            .iter()
            .map(|&(a, b)| Member {
                a,
                b,
                direction: (grasps[b] - grasps[a]).normalize(),
            })
            .collect();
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
        // the base's last equation is solved at its higher-numbered node
        let base_node = topology.base[0].max(topology.base[1]);
        let mut own = vec![[usize::MAX; 2]; n];
        own[base_node] = [0, usize::MAX];
        for st in &topology.steps {
            own[st.node] = st.members;
        }
        Ok(VirtualLinkage {
            grasps: grasps.to_vec(),
            members,
            resultant_share,
            incident,
            topology,
            base_node,
            own,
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
    /// Costs O(deg i): only the members incident to agent i are read (at most about 2 log2 N).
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
    /// node in the reverse order of its Henneberg steps (method of joints); each node has exactly
    /// two members not solved yet.
    pub fn internal_forces(&self, psi: f64, forces: &[Vec2], out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.n_internal());
        // world to payload frame: one sin_cos for all 2N rotations (bitwise `rotate(-psi, f)`)
        let to_payload = Rot2::new(-psi);
        // resultant in the payload frame
        let mut w = Vec3::zeros();
        for (g, f) in self.grasps.iter().zip(forces) {
            w += grasp_map(*g) * to_payload.apply(*f);
        }
        // residual at node k = F_k - W_k^T (W W^T)^-1 F_o
        self.solve_joints(
            |k| to_payload.apply(forces[k]) - self.resultant_share[k] * w,
            out,
        );
    }

    /// The force on agent `k` per unit tension of member `m` (payload frame): `-u` at the
    /// member's first node, `+u` at its second.
    #[inline]
    fn column(&self, k: usize, m: usize) -> Vec2 {
        let mem = &self.members[m];
        if mem.b == k {
            mem.direction
        } else {
            -mem.direction
        }
    }

    /// The forces at `k` of the members placed after `k` (their tensions `t`).
    #[inline]
    fn later_forces(&self, k: usize, t: &[f64]) -> Vec2 {
        let mut s = Vec2::zeros();
        for &(m, sign) in &self.incident[k] {
            if !self.own[k].contains(&m) {
                s += self.members[m].direction * (sign * t[m]);
            }
        }
        s
    }

    /// The method of joints: tensions `out` balancing the self-equilibrated node loads
    /// `residual(k)` (payload frame), from the last Henneberg step back to the base.
    fn solve_joints(&self, residual: impl Fn(usize) -> Vec2, out: &mut [f64]) {
        for st in self.topology.steps.iter().rev() {
            let k = st.node;
            let rem = residual(k) - self.later_forces(k, out);
            let [ma, mb] = st.members;
            let a = Mat2::from_columns(&[self.column(k, ma), self.column(k, mb)]);
            // non-singular: the two members are not parallel (checked in `select_members`)
            let det = a.determinant();
            out[ma] = (a[(1, 1)] * rem.x - a[(0, 1)] * rem.y) / det;
            out[mb] = (-a[(1, 0)] * rem.x + a[(0, 0)] * rem.y) / det;
        }
        let k = self.base_node;
        let rem = residual(k) - self.later_forces(k, out);
        let sign = if self.members[0].b == k { 1.0 } else { -1.0 };
        out[0] = sign * self.members[0].direction.dot(&rem);
    }

    /// The transpose of [`solve_joints`](Self::solve_joints) as a map from node loads to
    /// tensions: node loads `z` (payload frame) from tensions `x`; `xbar` is scratch (2N - 3).
    fn solve_joints_transpose(&self, x: &[f64], xbar: &mut [f64], z: &mut [Vec2]) {
        xbar.copy_from_slice(x);
        z.iter_mut().for_each(|v| *v = Vec2::zeros());
        let spread = |k: usize, y: Vec2, xbar: &mut [f64], z: &mut [Vec2]| {
            z[k] = y;
            for &(m, sign) in &self.incident[k] {
                if !self.own[k].contains(&m) {
                    xbar[m] -= sign * self.members[m].direction.dot(&y);
                }
            }
        };
        let k = self.base_node;
        spread(k, self.column(k, 0) * xbar[0], xbar, z);
        for st in &self.topology.steps {
            let k = st.node;
            let [ma, mb] = st.members;
            let a = Mat2::from_columns(&[self.column(k, ma), self.column(k, mb)]);
            let det = a.determinant();
            // y = A^-T (xbar_a, xbar_b)
            let (p, q) = (xbar[ma], xbar[mb]);
            let y = Vec2::new(
                (a[(1, 1)] * p - a[(1, 0)] * q) / det,
                (-a[(0, 1)] * p + a[(0, 0)] * q) / det,
            );
            spread(k, y, xbar, z);
        }
    }

    /// Removes the resultant part of node loads `z` (payload frame): `z - W^T (W W^T)^-1 W z`.
    fn project_internal(&self, z: &mut [Vec2]) {
        let mut w = Vec3::zeros();
        for (g, f) in self.grasps.iter().zip(z.iter()) {
            w += grasp_map(*g) * f;
        }
        for (zi, share) in z.iter_mut().zip(&self.resultant_share) {
            *zi -= share * w;
        }
    }

    /// The member tensions of an even squeeze `s` (N, positive inward): agent i's desired
    /// internal grasp force is `-s u_i`, `u_i` the unit vector from the grasp centroid to its
    /// grasp point (zero for a grasp at the centroid). The part of that pattern with a resultant
    /// (net force or moment about the centroid; zero for centrally symmetric layouts) is
    /// dropped: the tensions are `(E^T E)^-1 E^T f`, the least-squares fit. Returns the tensions
    /// and the dropped fraction `|f - E t| / |f|`. O(N).
    pub fn squeeze_tensions(&self, s: f64) -> (Vec<f64>, f64) {
        let c = self.topology.centroid;
        let f: Vec<Vec2> = self
            .grasps
            .iter()
            .map(|g| {
                let d = g - c;
                let r = d.norm();
                if r < MIN_GRASP_SEPARATION {
                    Vec2::zeros()
                } else {
                    d * (-s / r)
                }
            })
            .collect();
        let mut t = vec![0.0; self.n_internal()];
        self.internal_forces(0.0, &f, &mut t);
        let mut internal = f.clone();
        self.project_internal(&mut internal);
        let total: f64 = f.iter().map(|v| v.norm_squared()).sum();
        let dropped: f64 = f
            .iter()
            .zip(&internal)
            .map(|(a, b)| (a - b).norm_squared())
            .sum();
        let fraction = if total > 0.0 {
            (dropped / total).sqrt()
        } else {
            0.0
        };
        (t, fraction)
    }

    /// The grasp centroid, payload frame, m.
    pub fn centroid(&self) -> Vec2 {
        self.topology.centroid
    }

    /// The least `|sin|` of the angle between the two members that brace a node (1 for N = 2):
    /// how far the layout is from collinear.
    pub fn min_bracing_sine(&self) -> f64 {
        self.topology.min_bracing_sine
    }

    /// cond(E) = sigma_max(E) / sigma_min(E), the 2-norm condition number of the internal-force
    /// basis (frame independent: E only turns with the payload). Internal grasp forces `f` read
    /// back as tensions of norm at most `|f| / sigma_min(E)`. Computed in O(N) per iteration by
    /// power iteration on `E^T E` and on `E^+ E^+T` (`E^+` applied by the method of joints and
    /// its transpose), to a relative change below 1e-12 between iterations or 20000 iterations.
    pub fn condition_number(&self) -> f64 {
        let (n, m) = (self.len(), self.n_internal());
        let start: Vec<f64> = (0..m).map(|k| 1.0 + 0.5 * (k as f64 * 0.7).sin()).collect();
        let mut z = vec![Vec2::zeros(); n];
        let mut scratch = vec![0.0; m];
        // E^T E v
        let big = power_iteration(&start, |v, out| {
            z.iter_mut().for_each(|x| *x = Vec2::zeros());
            for (k, mem) in self.members.iter().enumerate() {
                z[mem.a] -= mem.direction * v[k];
                z[mem.b] += mem.direction * v[k];
            }
            for (k, mem) in self.members.iter().enumerate() {
                out[k] = mem.direction.dot(&(z[mem.b] - z[mem.a]));
            }
        });
        // E^+ E^+T v
        let inv = power_iteration(&start, |v, out| {
            self.solve_joints_transpose(v, &mut scratch, &mut z);
            self.project_internal(&mut z);
            self.solve_joints(|k| z[k], out);
        });
        (big * inv).sqrt()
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

/// The largest eigenvalue of the symmetric positive semi-definite map `apply` by power iteration
/// from `start`, with Rayleigh quotients.
fn power_iteration(start: &[f64], mut apply: impl FnMut(&[f64], &mut [f64])) -> f64 {
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut v: Vec<f64> = start.to_vec();
    let s = norm(&v);
    v.iter_mut().for_each(|x| *x /= s);
    let mut w = vec![0.0; v.len()];
    let mut lambda = 0.0;
    for _ in 0..20000 {
        apply(&v, &mut w);
        let rayleigh: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
        let s = norm(&w);
        if s == 0.0 {
            return 0.0;
        }
        for (a, b) in v.iter_mut().zip(&w) {
            *a = b / s;
        }
        let done = (rayleigh - lambda).abs() <= 1e-12 * rayleigh.abs();
        lambda = rayleigh;
        if done {
            break;
        }
    }
    lambda
}
