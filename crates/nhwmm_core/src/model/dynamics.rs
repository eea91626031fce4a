//! Dynamics of one NH-WMM: M(q) and V(q, qdot) of eq. (11) in the 7 coordinates, and the
//! projected (reduced) dynamics on the feasible motions
//!
//! ```text
//! M~(q) nudot + h~(q, nu) = tau + J^T f_ee,   M~ = S^T M S,   h~ = S^T (M Sdot nu + V)
//! ```
//!
//! Every body is a planar rigid body (the wheels also spin about their axles). With `J_k` the
//! Jacobian of body k's CM and `j_k` that of its angle,
//! `M = sum m_k J_k^T J_k + I_k j_k^T j_k` and `V = sum m_k J_k^T (Jdot_k qdot)`.
//! The reduced terms are computed directly from the bodies' Jacobians in `nu`
//! ([`reduced_terms`]); [`mass_matrix`] and [`bias_forces`] are the 7-coordinate forms, kept
//! for users and as an independent check (`S^T M S` equals `M~` in the tests).

use crate::math::{perp, unit, Jac2x4, Jac2x7, Mat4, Mat7, Nu, Vec2, Q};
use crate::model::kinematics::{
    link1_point, link2_point, shoulder, ArmFrame, BaseFrame, PointKinematics,
};
use crate::model::WmmParams;

/// Everything the plant and the controller need of one agent at one state, computed in one pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedTerms {
    /// M~ = S^T M S (4 x 4, symmetric positive definite).
    pub mass: Mat4,
    /// h~ = S^T (M Sdot nu + V) (Coriolis and centrifugal, reduced).
    pub bias: Nu,
    /// The end-effector: position, J (2 x 4), `Jdot nu`.
    pub ee: PointKinematics,
    /// The look-ahead point P_a: position, `[Phi 0]` (2 x 4), `Phidot z_a`.
    pub lookahead: PointKinematics,
    /// `qdot = S(q) nu`.
    pub qdot: Q,
}

#[inline]
fn add_point_mass(mass: &mut Mat4, bias: &mut Nu, m: f64, pk: &PointKinematics) {
    let jt = pk.jacobian.transpose();
    *mass += (jt * pk.jacobian) * m;
    *bias += jt * (pk.bias * m);
}

#[inline]
fn add_rotor(mass: &mut Mat4, inertia: f64, j: &[f64; 4]) {
    for r in 0..4 {
        for c in 0..4 {
            mass[(r, c)] += inertia * j[r] * j[c];
        }
    }
}

/// The reduced dynamics and the task kinematics of one agent at `(q, nu)`.
pub fn reduced_terms(p: &WmmParams, q: &Q, nu: &Nu) -> ReducedTerms {
    let b = BaseFrame::new(p, q, nu);
    let a = ArmFrame::new(q, nu, b.omega);
    let d = p.cm_offset;
    let mut mass = Mat4::zeros();
    let mut bias = Nu::zeros();

    // base body and wheels (point masses at their CMs, then their rotational inertia)
    add_point_mass(
        &mut mass,
        &mut bias,
        p.base_mass,
        &b.base_point(d, 0.0, 0.0),
    );
    add_point_mass(
        &mut mass,
        &mut bias,
        p.wheel_mass,
        &b.base_point(d, -d, -p.half_track),
    );
    add_point_mass(
        &mut mass,
        &mut bias,
        p.wheel_mass,
        &b.base_point(d, -d, p.half_track),
    );
    let k = b.k;
    add_rotor(
        &mut mass,
        p.base_inertia + 2.0 * p.wheel_diam_inertia,
        &[k, -k, 0.0, 0.0],
    );
    add_rotor(&mut mass, p.wheel_spin_inertia, &[1.0, 0.0, 0.0, 0.0]);
    add_rotor(&mut mass, p.wheel_spin_inertia, &[0.0, 1.0, 0.0, 0.0]);

    // arm
    let sh = shoulder(p, &b);
    add_point_mass(
        &mut mass,
        &mut bias,
        p.link1_mass,
        &link1_point(&b, &a, &sh, p.link1_com),
    );
    add_point_mass(
        &mut mass,
        &mut bias,
        p.link2_mass,
        &link2_point(p, &b, &a, &sh, p.link2_com),
    );
    add_rotor(&mut mass, p.link1_inertia, &[k, -k, 1.0, 0.0]);
    add_rotor(&mut mass, p.link2_inertia, &[k, -k, 1.0, 1.0]);

    ReducedTerms {
        mass,
        bias,
        ee: link2_point(p, &b, &a, &sh, p.link2_length),
        lookahead: b.base_point(d, p.lookahead, 0.0),
        qdot: b.qdot(d, nu),
    }
}

/// M~(q) = S^T M S, 4 x 4.
pub fn reduced_mass_matrix(p: &WmmParams, q: &Q) -> Mat4 {
    reduced_terms(p, q, &Nu::zeros()).mass
}

/// h~(q, nu) = S^T (M Sdot nu + V(q, S nu)), 4.
pub fn reduced_bias(p: &WmmParams, q: &Q, nu: &Nu) -> Nu {
    reduced_terms(p, q, nu).bias
}

/// Kinetic energy `1/2 nu^T M~ nu`, J.
pub fn kinetic_energy(p: &WmmParams, q: &Q, nu: &Nu) -> f64 {
    0.5 * nu.dot(&(reduced_mass_matrix(p, q) * nu))
}

/// Forward dynamics of the free agent: `nudot = M~^-1 (tau + J^T f_ee - h~)` for motor torques
/// `tau` and a planar force `f_ee` applied AT the end-effector (world frame).
/// `None` if M~ is not positive definite (cannot happen for valid parameters).
pub fn forward_dynamics(p: &WmmParams, q: &Q, nu: &Nu, tau: &Nu, f_ee: &Vec2) -> Option<Nu> {
    let t = reduced_terms(p, q, nu);
    let rhs = tau + t.ee.jacobian.transpose() * f_ee - t.bias;
    t.mass.cholesky().map(|c| c.solve(&rhs))
}

/// A body point in the 7 coordinates: Jacobian (2 x 7) and `Jdot qdot`.
struct FullPoint {
    jacobian: Jac2x7,
    bias: Vec2,
}

/// Point fixed on the base at `(px, py)` from the CM.
fn full_base_point(h: Vec2, phidot: f64, px: f64, py: f64) -> FullPoint {
    let n = perp(h);
    let mut j = Jac2x7::zeros();
    j[(0, 0)] = 1.0;
    j[(1, 1)] = 1.0;
    j.set_column(2, &(n * px - h * py));
    FullPoint {
        jacobian: j,
        bias: -(h * px + n * py) * (phidot * phidot),
    }
}

/// M(q) of eq. (11), 7 x 7, in `q = [x, y, phi, theta_R, theta_L, theta_1, theta_2]`.
pub fn mass_matrix(p: &WmmParams, q: &Q) -> Mat7 {
    full_terms(p, q, &Q::zeros()).0
}

/// V(q, qdot) of eq. (11): Coriolis and centrifugal forces, 7 (no gravity: the motion is planar).
/// `qdot` is any 7-vector, feasible or not.
pub fn bias_forces(p: &WmmParams, q: &Q, qdot: &Q) -> Q {
    full_terms(p, q, qdot).1
}

fn full_terms(p: &WmmParams, q: &Q, qd: &Q) -> (Mat7, Q) {
    let h = unit(q[2]);
    let phid = qd[2];
    let e1 = unit(q[2] + q[5]);
    let e12 = unit(q[2] + q[5] + q[6]);
    let w1 = phid + qd[5];
    let w12 = w1 + qd[6];
    let a = p.mount_offset;
    let l1 = p.link1_length;
    let mut m = Mat7::zeros();
    let mut v = Q::zeros();
    let mut add_mass = |mass: f64, pt: &FullPoint| {
        let jt = pt.jacobian.transpose();
        m += (jt * pt.jacobian) * mass;
        v += jt * (pt.bias * mass);
    };
    let d = p.cm_offset;
    add_mass(p.base_mass, &full_base_point(h, phid, 0.0, 0.0));
    add_mass(p.wheel_mass, &full_base_point(h, phid, -d, -p.half_track));
    add_mass(p.wheel_mass, &full_base_point(h, phid, -d, p.half_track));
    // link 1 CM
    let sh = full_base_point(h, phid, a, 0.0);
    let mut l1p = FullPoint {
        jacobian: sh.jacobian,
        bias: sh.bias - e1 * (p.link1_com * w1 * w1),
    };
    let g = perp(e1) * p.link1_com;
    for col in [2, 5] {
        let c = l1p.jacobian.column(col) + g;
        l1p.jacobian.set_column(col, &c);
    }
    add_mass(p.link1_mass, &l1p);
    // link 2 CM
    let mut l2p = FullPoint {
        jacobian: sh.jacobian,
        bias: sh.bias - e1 * (l1 * w1 * w1) - e12 * (p.link2_com * w12 * w12),
    };
    let g1 = perp(e1) * l1 + perp(e12) * p.link2_com;
    let g2 = perp(e12) * p.link2_com;
    for (col, g) in [(2, g1), (5, g1), (6, g2)] {
        let c = l2p.jacobian.column(col) + g;
        l2p.jacobian.set_column(col, &c);
    }
    add_mass(p.link2_mass, &l2p);
    // rotational inertias (angular velocity rows are constant: no bias)
    let mut add_rot = |inertia: f64, cols: &[usize]| {
        for &r in cols {
            for &c in cols {
                m[(r, c)] += inertia;
            }
        }
    };
    add_rot(p.base_inertia + 2.0 * p.wheel_diam_inertia, &[2]);
    add_rot(p.wheel_spin_inertia, &[3]);
    add_rot(p.wheel_spin_inertia, &[4]);
    add_rot(p.link1_inertia, &[2, 5]);
    add_rot(p.link2_inertia, &[2, 5, 6]);
    (m, v)
}

/// The end-effector Jacobian in the 7 coordinates would be `J S^+`; the reduced one is what the
/// controller uses. This helper returns J (2 x 4) alone.
pub fn ee_jacobian(p: &WmmParams, q: &Q) -> Jac2x4 {
    crate::model::kinematics::end_effector(p, q, &Nu::zeros()).jacobian
}
