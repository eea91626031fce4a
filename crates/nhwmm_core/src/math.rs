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

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a - tau * (a / tau).round();
    if w <= -std::f64::consts::PI {
        w + tau
    } else {
        w
    }
}

/// A planar rotation by its cosine and sine, computed once and applied many times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rot2 {
    pub c: f64,
    pub s: f64,
}

impl Rot2 {
    #[inline]
    pub fn new(angle: f64) -> Self {
        let (s, c) = angle.sin_cos();
        Rot2 { c, s }
    }
    /// `R v`
    #[inline]
    pub fn apply(&self, v: Vec2) -> Vec2 {
        Vec2::new(self.c * v.x - self.s * v.y, self.s * v.x + self.c * v.y)
    }
    /// `R^T v`
    #[inline]
    pub fn apply_inverse(&self, v: Vec2) -> Vec2 {
        Vec2::new(self.c * v.x + self.s * v.y, -self.s * v.x + self.c * v.y)
    }
}

/// Eigenvalues of a symmetric 2 x 2 matrix, `(l_max, l_min)`.
#[inline]
pub fn sym2_eigenvalues(m: &Mat2) -> (f64, f64) {
    let (a, b, c) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
    let mean = 0.5 * (a + c);
    let h = 0.5 * (a - c);
    let rad = (h * h + b * b).sqrt();
    (mean + rad, mean - rad)
}

/// Eigen-decomposition of a symmetric 2 x 2 matrix: `(l_max, l_min, unit eigenvector of l_max)`.
pub fn sym2_eigen(m: &Mat2) -> (f64, f64, Vec2) {
    let (a, b, c) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
    let (l_max, l_min) = sym2_eigenvalues(m);
    // (l_max - c, b) and (b, l_max - a) are both eigenvectors; take the better-conditioned one
    let v1 = Vec2::new(l_max - c, b);
    let v2 = Vec2::new(b, l_max - a);
    let v = if v1.norm_squared() >= v2.norm_squared() {
        v1
    } else {
        v2
    };
    let norm = v.norm();
    (
        l_max,
        l_min,
        if norm > 0.0 {
            v / norm
        } else {
            Vec2::new(1.0, 0.0)
        },
    )
}

/// All entries finite?
#[inline]
pub fn all_finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// `L D L^T` factorization of a small symmetric positive definite matrix (unit lower `L`,
/// diagonal `D`), unrolled by the compiler and free of square roots: the reduced mass matrix M~
/// (4 x 4) and the payload system (3 x 3) are factorized several times per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ldl<const N: usize> {
    /// Strict lower triangle of L.
    l: [[f64; N]; N],
    /// 1 / D_ii
    inv_d: [f64; N],
}

impl<const N: usize> Default for Ldl<N> {
    /// The factorization of the identity.
    fn default() -> Self {
        Ldl {
            l: [[0.0; N]; N],
            inv_d: [1.0; N],
        }
    }
}

/// The factorization of M~.
pub type Chol4 = Ldl<4>;

impl<const N: usize> Ldl<N> {
    /// Factorizes `a` (only its lower triangle is read). `None` unless positive definite.
    #[inline]
    pub fn new(a: &SMatrix<f64, N, N>) -> Option<Self> {
        let mut l = [[0.0; N]; N];
        let mut d = [0.0; N];
        let mut inv_d = [0.0; N];
        for j in 0..N {
            let mut dj = a[(j, j)];
            for k in 0..j {
                dj -= l[j][k] * l[j][k] * d[k];
            }
            if !(dj > 0.0) {
                return None;
            }
            d[j] = dj;
            inv_d[j] = 1.0 / dj;
            for i in j + 1..N {
                let mut s = a[(i, j)];
                for k in 0..j {
                    s -= l[i][k] * l[j][k] * d[k];
                }
                l[i][j] = s * inv_d[j];
            }
        }
        Some(Ldl { l, inv_d })
    }

    /// Solves `A x = b`.
    #[inline]
    pub fn solve(&self, b: &SVector<f64, N>) -> SVector<f64, N> {
        self.back(&self.forward(b))
    }

    /// The forward half of a solve: `y = L^-1 b`.
    #[inline]
    pub fn forward(&self, b: &SVector<f64, N>) -> SVector<f64, N> {
        let mut y = *b;
        for i in 1..N {
            for k in 0..i {
                y[i] -= self.l[i][k] * y[k];
            }
        }
        y
    }

    /// The backward half: `x = L^-T D^-1 y`, so that `solve(b) = back(forward(b))`.
    #[inline]
    pub fn back(&self, y: &SVector<f64, N>) -> SVector<f64, N> {
        let mut x = *y;
        for i in 0..N {
            x[i] *= self.inv_d[i];
        }
        for i in (0..N.saturating_sub(1)).rev() {
            for k in i + 1..N {
                x[i] -= self.l[k][i] * x[k];
            }
        }
        x
    }

    /// `u^T A^-1 v` from forward halves `y_u = L^-1 u`, `y_v = L^-1 v`: `y_u^T D^-1 y_v`.
    #[inline]
    pub fn inner(&self, yu: &SVector<f64, N>, yv: &SVector<f64, N>) -> f64 {
        let mut s = 0.0;
        for i in 0..N {
            s += yu[i] * self.inv_d[i] * yv[i];
        }
        s
    }

    /// `L^-1 B`, column by column.
    #[inline]
    pub fn forward_mat<const C: usize>(&self, b: &SMatrix<f64, N, C>) -> SMatrix<f64, N, C> {
        let mut y = SMatrix::<f64, N, C>::zeros();
        for c in 0..C {
            y.set_column(c, &self.forward(&b.column(c).into_owned()));
        }
        y
    }

    /// `Y_u^T D^-1 Y_v`: with `Y = L^-1 B`, this is `U^T A^-1 V` for forward halves of `U`, `V`.
    #[inline]
    pub fn weighted<const C1: usize, const C2: usize>(
        &self,
        yu: &SMatrix<f64, N, C1>,
        yv: &SMatrix<f64, N, C2>,
    ) -> SMatrix<f64, C1, C2> {
        let mut g = SMatrix::<f64, C1, C2>::zeros();
        for a in 0..C1 {
            for b in 0..C2 {
                let mut s = 0.0;
                for i in 0..N {
                    s += yu[(i, a)] * self.inv_d[i] * yv[(i, b)];
                }
                g[(a, b)] = s;
            }
        }
        g
    }

    /// Solves `A X = B` column by column.
    #[inline]
    pub fn solve_mat<const C: usize>(&self, b: &SMatrix<f64, N, C>) -> SMatrix<f64, N, C> {
        let mut x = SMatrix::<f64, N, C>::zeros();
        for c in 0..C {
            x.set_column(c, &self.solve(&b.column(c).into_owned()));
        }
        x
    }
}

/// Inverse of a 2 x 2 matrix, `None` if singular.
#[inline]
pub fn inverse2(m: &Mat2) -> Option<Mat2> {
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    Some(Mat2::new(
        m[(1, 1)] * inv,
        -m[(0, 1)] * inv,
        -m[(1, 0)] * inv,
        m[(0, 0)] * inv,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Rng;

    #[test]
    fn wrap_angle_lands_in_the_half_open_interval_and_keeps_the_angle() {
        use std::f64::consts::{PI, TAU};
        let mut rng = Rng::new(30);
        let mut worst: f64 = 0.0;
        for _ in 0..1000 {
            let a = rng.uniform(-50.0, 50.0);
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            // same direction: a - w is a whole number of turns
            let turns = (a - w) / TAU;
            worst = worst.max((turns - turns.round()).abs());
            assert!((turns - turns.round()).abs() < 1e-12, "{a} -> {w}"); // measured: 0
        }
        eprintln!("worst fractional turn {worst:e}");
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(0.0), 0.0);
    }

    #[test]
    fn chol4_solves_spd_systems() {
        let mut rng = Rng::new(31);
        for _ in 0..200 {
            let a = Mat4::from_fn(|_, _| rng.uniform(-1.0, 1.0));
            let m = a * a.transpose() + Mat4::identity() * 0.1;
            let b = Nu::from_fn(|_, _| rng.uniform(-1.0, 1.0));
            let x = Chol4::new(&m).unwrap().solve(&b);
            assert!((m * x - b).norm() < 1e-11 * (1.0 + x.norm()));
        }
        assert!(Chol4::new(&(-Mat4::identity())).is_none());
    }

    #[test]
    fn ldl_halves_compose_to_a_solve() {
        let mut rng = Rng::new(33);
        let a = Mat4::from_fn(|_, _| rng.uniform(-1.0, 1.0));
        let m = a * a.transpose() + Mat4::identity() * 0.1;
        let f = Chol4::new(&m).unwrap();
        let (u, v) = (
            Nu::from_fn(|_, _| rng.uniform(-1.0, 1.0)),
            Nu::from_fn(|_, _| rng.uniform(-1.0, 1.0)),
        );
        assert!((f.back(&f.forward(&u)) - f.solve(&u)).norm() < 1e-14);
        let exact = u.dot(&(m.try_inverse().unwrap() * v));
        assert!(
            (f.inner(&f.forward(&u), &f.forward(&v)) - exact).abs() < 1e-12 * (1.0 + exact.abs())
        );
    }

    #[test]
    fn sym2_eigen_is_an_eigen_decomposition() {
        let mut rng = Rng::new(32);
        for _ in 0..200 {
            let (a, b, c) = (
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
            );
            let m = Mat2::new(a, b, b, c);
            let (l1, l2, v) = sym2_eigen(&m);
            assert!(l1 >= l2);
            assert!((m * v - v * l1).norm() < 1e-12);
            assert!((l1 + l2 - (a + c)).abs() < 1e-12);
        }
    }
}
