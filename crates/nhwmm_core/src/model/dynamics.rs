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

use crate::lanes::Real;
use crate::math::{perp, unit, Jac2x7, Mat4, Mat7, Nu, Vec2, M4, Q, V2, V4, V7};
use crate::model::kinematics::{link2_heading, BaseFrameKinematics, PointKinematics};
use crate::model::WmmParams;

/// Everything the plant and the controller need of one agent at one state, computed in one pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedTerms<T = f64> {
    /// M~ = S^T M S (4 x 4, symmetric positive definite).
    pub mass: M4<T>,
    /// h~ = S^T (M Sdot nu + V) (Coriolis and centrifugal, reduced).
    pub bias: V4<T>,
    /// The end-effector: position, J (2 x 4), `Jdot nu`.
    pub ee: PointKinematics<T>,
    /// The look-ahead point P_a: position, `[Phi 0]` (2 x 4), `Phidot z_a`.
    pub lookahead: PointKinematics<T>,
    /// `qdot = S(q) nu`.
    pub qdot: V7<T>,
}

/// The reduced dynamics and the task kinematics of one agent at `(q, nu)`.
///
/// Computed in the base frame and in the unicycle velocities `u = (v, omega, thetadot_1,
/// thetadot_2) = T nu`: there the base and the wheels contribute constants (their velocities
/// are `v h + omega g` with `g` fixed on the base) and only the two links depend on the
/// configuration, through `theta_1` and `theta_1 + theta_2`. Then `M~ = T^T M_u T + I_w`
/// (the wheels' spin) and `h~ = T^T h_u`; points are rotated into the world frame last.
#[inline(always)]
pub fn reduced_terms<T: Real>(p: &WmmParams<T>, q: &V7<T>, nu: &V4<T>) -> ReducedTerms<T> {
    terms_and_kinematics(p, q, nu).0
}

/// [`reduced_terms`] and the base-frame kinematics they were computed from (the plant's
/// evaluation reads the arm's joints off the latter without another sine).
#[inline(always)]
pub(crate) fn terms_and_kinematics<T: Real>(
    p: &WmmParams<T>,
    q: &V7<T>,
    nu: &V4<T>,
) -> (ReducedTerms<T>, BaseFrameKinematics<T>) {
    let kin = BaseFrameKinematics::<T>::new(p, q, nu);
    let (hr, k, v, w, d) = (kin.hr, kin.k, kin.v, kin.w, kin.d);

    // M_u and h_u: base body and wheels (constant geometry), then the links
    let mw2 = T::splat(2.0) * p.wheel_mass;
    let mut mu = M4::zeros();
    mu[(0, 0)] = p.base_mass + mw2;
    mu[(1, 1)] = p.base_mass * d * d
        + mw2 * p.half_track * p.half_track
        + p.base_inertia
        + T::splat(2.0) * p.wheel_diam_inertia;
    let mut hu = V4::new(
        -p.base_mass * d * w * w,
        p.base_mass * d * v * w,
        T::zero(),
        T::zero(),
    );
    for (m, pt) in [
        (p.link1_mass, kin.link1_point(p.link1_com)),
        (p.link2_mass, kin.link2_point(p.link2_com)),
    ] {
        let cols = [V2::new(T::one(), T::zero()), pt.g_omega, pt.g1, pt.g2];
        for r in 0..4 {
            for c in r..4 {
                mu[(r, c)] += m * cols[r].dot(&cols[c]);
            }
            hu[r] += m * cols[r].dot(&pt.bias);
        }
    }
    // link yaw inertias: link 1 turns with omega + thetadot_1, link 2 also with thetadot_2
    let (i1, i2) = (p.link1_inertia, p.link2_inertia);
    mu[(1, 1)] += i1 + i2;
    mu[(1, 2)] += i1 + i2;
    mu[(2, 2)] += i1 + i2;
    mu[(1, 3)] += i2;
    mu[(2, 3)] += i2;
    mu[(3, 3)] += i2;

    // M~ = T^T M_u T (+ wheel spin), h~ = T^T h_u, with T's columns (hr, +-k, 0, 0), e3, e4
    let (vv, vw, ww) = (mu[(0, 0)], mu[(0, 1)], mu[(1, 1)]);
    let mut mass = M4::zeros();
    mass[(0, 0)] = hr * hr * vv + T::splat(2.0) * hr * k * vw + k * k * ww + p.wheel_spin_inertia;
    mass[(1, 1)] = hr * hr * vv - T::splat(2.0) * hr * k * vw + k * k * ww + p.wheel_spin_inertia;
    mass[(0, 1)] = hr * hr * vv - k * k * ww;
    for c in 2..4 {
        mass[(0, c)] = hr * mu[(0, c)] + k * mu[(1, c)];
        mass[(1, c)] = hr * mu[(0, c)] - k * mu[(1, c)];
        for r in 2..=c {
            mass[(r, c)] = mu[(r, c)];
        }
    }
    for r in 0..4 {
        for c in 0..r {
            mass[(r, c)] = mass[(c, r)];
        }
    }
    let bias = V4::new(hr * hu[0] + k * hu[1], hr * hu[0] - k * hu[1], hu[2], hu[3]);

    let pd = kin.rot.apply(V2::new(v, d * w));
    let terms = ReducedTerms::<T> {
        mass,
        bias,
        ee: kin.point_in_world(&kin.link2_point(p.link2_length)),
        lookahead: kin.point_in_world(&kin.base_point(p.lookahead, T::zero())),
        qdot: V7::from_column_slice(&[pd.x, pd.y, w, nu[0], nu[1], nu[2], nu[3]]),
    };
    (terms, kin)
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
    let e12 = unit(link2_heading(q));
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
