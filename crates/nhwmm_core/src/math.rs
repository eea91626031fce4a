//! Static-size `f64` aliases for the small matrices of one agent and the payload.
//!
//! Sizes follow the paper: 7 generalized coordinates `q`, 4 reduced velocities `nu`
//! (two wheel rates, two arm rates), 3 Pfaffian constraints, a planar end-effector task (2)
//! and a planar payload (3: x, y, psi).

use nalgebra::{SMatrix, SVector};

/// Generalized coordinates `q = [x, y, phi, theta_R, theta_L, theta_1, theta_2]`.
pub type Q = SVector<f64, 7>;
/// Reduced (independent) velocities `nu = [thetadot_R, thetadot_L, thetadot_1, thetadot_2]`.
pub type Nu = SVector<f64, 4>;
/// A planar vector (positions, forces).
pub type Vec2 = SVector<f64, 2>;
/// A planar pose or twist `[x, y, psi]`, or a planar wrench `[f_x, f_y, m_z]`.
pub type Vec3 = SVector<f64, 3>;
/// M(q) of eq. (11).
pub type Mat7 = SMatrix<f64, 7, 7>;
/// A(q) of eq. (10).
pub type Pfaffian = SMatrix<f64, 3, 7>;
/// S(q), the null-space basis of A(q): `qdot = S nu`.
pub type Basis = SMatrix<f64, 7, 4>;
/// 4 x 4 blocks in reduced coordinates (S^T M S, projectors).
pub type Mat4 = SMatrix<f64, 4, 4>;
/// 2 x 4 task Jacobians in reduced coordinates.
pub type Jac2x4 = SMatrix<f64, 2, 4>;
/// 4 x 2 (transposed Jacobians, generalized inverses).
pub type Mat4x2 = SMatrix<f64, 4, 2>;
/// 2 x 7 point Jacobians in full coordinates.
pub type Jac2x7 = SMatrix<f64, 2, 7>;
/// 2 x 2 (operational-space inertia, Phi of eq. 17).
pub type Mat2 = SMatrix<f64, 2, 2>;
/// 3 x 3 (payload inertia, the collective's payload-level system).
pub type Mat3 = SMatrix<f64, 3, 3>;
/// 3 x 2 (one grasp's column block of the grasp matrix W).
pub type Mat3x2 = SMatrix<f64, 3, 2>;

/// Unit vector at angle `a`: `(cos a, sin a)`.
#[inline]
pub fn unit(a: f64) -> Vec2 {
    let (s, c) = a.sin_cos();
    Vec2::new(c, s)
}

/// The planar vector rotated by +90 degrees: `z x v = (-v_y, v_x)`.
#[inline]
pub fn perp(v: Vec2) -> Vec2 {
    Vec2::new(-v.y, v.x)
}

/// The scalar planar cross product `a x b = a_x b_y - a_y b_x`.
#[inline]
pub fn cross2(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Rotation of a planar vector by angle `a`.
#[inline]
pub fn rotate(a: f64, v: Vec2) -> Vec2 {
    let (s, c) = a.sin_cos();
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Eigen-decomposition of a symmetric 2 x 2 matrix: `(l_max, l_min, unit eigenvector of l_max)`.
pub fn sym2_eigen(m: &Mat2) -> (f64, f64, Vec2) {
    let a = m[(0, 0)];
    let b = 0.5 * (m[(0, 1)] + m[(1, 0)]);
    let c = m[(1, 1)];
    let mean = 0.5 * (a + c);
    let half_diff = 0.5 * (a - c);
    let rad = half_diff.hypot(b);
    let l_max = mean + rad;
    let l_min = mean - rad;
    // eigenvector of l_max: angle theta with tan(2 theta) = 2b / (a - c)
    let theta = 0.5 * b.atan2(half_diff);
    (l_max, l_min, unit(theta))
}

/// All entries finite?
#[inline]
pub fn all_finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}
