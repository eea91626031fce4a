//! Static-size `f64` aliases for the small matrices of one agent and the payload.
//!
//! Sizes follow the paper: 7 generalized coordinates `q`, 4 reduced velocities `nu`
//! (two wheel rates, two arm rates), 3 Pfaffian constraints, a planar end-effector task (2)
//! and a planar payload (3: x, y, psi).

use nalgebra::{SMatrix, SVector};

use crate::lanes::isa::{choose, Blend};
use crate::lanes::Real;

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

/// The same shapes over a kernel's number type `T` ([`crate::lanes::Real`]: `f64` or four lanes).
pub type V2<T> = SVector<T, 2>;
/// 3-vector over `T`.
pub type V3<T> = SVector<T, 3>;
/// 4-vector over `T` (`nu`, `tau`).
pub type V4<T> = SVector<T, 4>;
/// 7-vector over `T` (`q`, `qdot`).
pub type V7<T> = SVector<T, 7>;
/// 2 x 2 over `T`.
pub type M2<T> = SMatrix<T, 2, 2>;
/// 3 x 3 over `T`.
pub type M3<T> = SMatrix<T, 3, 3>;
/// 4 x 4 over `T` (`M~`).
pub type M4<T> = SMatrix<T, 4, 4>;
/// 2 x 4 over `T` (`J`).
pub type M2x4<T> = SMatrix<T, 2, 4>;
/// 3 x 2 over `T` (`W`).
pub type M3x2<T> = SMatrix<T, 3, 2>;
/// 4 x 2 over `T` (`L^-1 J^T`).
pub type M4x2<T> = SMatrix<T, 4, 2>;

/// Unit vector at angle `a`: `(cos a, sin a)`.
#[inline]
pub fn unit(a: f64) -> Vec2 {
    let (s, c) = a.sin_cos();
    Vec2::new(c, s)
}

/// The planar vector rotated by +90 degrees: `z x v = (-v_y, v_x)`.
#[inline]
pub fn perp<T: Real>(v: V2<T>) -> V2<T> {
    V2::new(-v.y, v.x)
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
pub struct Rot2<T = f64> {
    pub c: T,
    pub s: T,
}

impl<T: Real> Rot2<T> {
    #[inline(always)]
    pub fn new(angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        Self { c, s }
    }
    /// `R v`
    #[inline(always)]
    pub fn apply(&self, v: V2<T>) -> V2<T> {
        V2::new(self.c * v.x - self.s * v.y, self.s * v.x + self.c * v.y)
    }
    /// `R^T v`
    #[inline(always)]
    pub fn apply_inverse(&self, v: V2<T>) -> V2<T> {
        V2::new(self.c * v.x + self.s * v.y, -self.s * v.x + self.c * v.y)
    }
}

/// Eigenvalues of a symmetric 2 x 2 matrix, `(l_max, l_min)`.
#[inline(always)]
pub fn sym2_eigenvalues<T: Real>(m: &M2<T>) -> (T, T) {
    let half = T::splat(0.5);
    let (a, b, c) = (m[(0, 0)], half * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
    let mean = half * (a + c);
    let h = half * (a - c);
    let rad = (h * h + b * b).sqrt();
    (mean + rad, mean - rad)
}

/// Eigen-decomposition of a symmetric 2 x 2 matrix: `(l_max, l_min, unit eigenvector of l_max)`
/// (`(1, 0)` where the eigenvector found is zero or NaN).
#[inline(always)]
pub fn sym2_eigen<T: Real>(m: &M2<T>) -> (T, T, V2<T>) {
    let half = T::splat(0.5);
    let (a, b, c) = (m[(0, 0)], half * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
    let (l_max, l_min) = sym2_eigenvalues(m);
    // (l_max - c, b) and (b, l_max - a) are both eigenvectors; take the better-conditioned one
    let v1 = V2::new(l_max - c, b);
    let v2 = V2::new(b, l_max - a);
    let v = V2::blend(v1.dot(&v1).ge_mask(v2.dot(&v2)), v1, v2);
    let norm = v.dot(&v).sqrt();
    let unit = choose::<T, V2<T>>(
        norm.gt_mask(T::zero()),
        || v / norm,
        || V2::new(T::one(), T::zero()),
    );
    (l_max, l_min, unit)
}

/// `a b^T` for two 3 x 2 matrices, summed as nalgebra's product sums (`k = 0` then `k = 1`),
/// so the bits are the same; written out so that a kernel built for one instruction set
/// inlines it (nalgebra's generic product is sometimes left out of line, then built for the
/// baseline set).
#[inline(always)]
pub fn mul_abt<T: Real>(a: &M3x2<T>, b: &M3x2<T>) -> M3<T> {
    let e = |r: usize, c: usize| a[(r, 0)] * b[(c, 0)] + a[(r, 1)] * b[(c, 1)];
    // entries listed row by row; written out (nalgebra's `from_fn` is not always inlined)
    M3::new(
        e(0, 0),
        e(0, 1),
        e(0, 2),
        e(1, 0),
        e(1, 1),
        e(1, 2),
        e(2, 0),
        e(2, 1),
        e(2, 2),
    )
}

/// `m v` for a 4 x 4 matrix, summed column by column as nalgebra's product sums (see
/// [`mul_abt`]).
#[inline(always)]
pub fn mul4<T: Real>(m: &M4<T>, v: &V4<T>) -> V4<T> {
    let e = |r: usize| m[(r, 0)] * v[0] + m[(r, 1)] * v[1] + m[(r, 2)] * v[2] + m[(r, 3)] * v[3];
    V4::new(e(0), e(1), e(2), e(3))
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
pub struct Ldl<const N: usize, T = f64> {
    /// Strict lower triangle of L.
    l: [[T; N]; N],
    /// 1 / D_ii
    inv_d: [T; N],
}

impl<const N: usize, T: Real> Default for Ldl<N, T> {
    /// The factorization of the identity.
    fn default() -> Self {
        Ldl {
            l: [[T::zero(); N]; N],
            inv_d: [T::one(); N],
        }
    }
}

/// The factorization of M~.
pub type Chol4 = Ldl<4>;

impl<const N: usize, T: Real> Ldl<N, T> {
    /// Factorizes `a` (only its lower triangle is read). `None` unless positive definite.
    #[inline(always)]
    pub fn new(a: &SMatrix<T, N, N>) -> Option<Self> {
        let (f, bad) = Self::factor(a);
        (bad == 0).then_some(f)
    }

    /// The factorization of every lane, with the set of lanes ([`Real`]'s lane mask) whose
    /// matrix is not positive definite (a pivot `!(d_j > 0)`); those lanes hold garbage.
    #[inline(always)]
    pub fn factor(a: &SMatrix<T, N, N>) -> (Self, u32) {
        let mut l = [[T::zero(); N]; N];
        let mut d = [T::zero(); N];
        let mut inv_d = [T::zero(); N];
        let mut bad = 0;
        for j in 0..N {
            let mut dj = a[(j, j)];
            for k in 0..j {
                dj -= l[j][k] * l[j][k] * d[k];
            }
            bad |= dj.not_positive();
            d[j] = dj;
            inv_d[j] = T::one() / dj;
            for i in j + 1..N {
                let mut s = a[(i, j)];
                for k in 0..j {
                    s -= l[i][k] * l[j][k] * d[k];
                }
                l[i][j] = s * inv_d[j];
            }
        }
        (Self { l, inv_d }, bad)
    }

    /// Solves `A x = b`.
    #[inline(always)]
    pub fn solve(&self, b: &SVector<T, N>) -> SVector<T, N> {
        self.back(&self.forward(b))
    }

    /// The forward half of a solve: `y = L^-1 b`.
    #[inline(always)]
    pub fn forward(&self, b: &SVector<T, N>) -> SVector<T, N> {
        let mut y = *b;
        for i in 1..N {
            for k in 0..i {
                let yk = y[k];
                y[i] -= self.l[i][k] * yk;
            }
        }
        y
    }

    /// The backward half: `x = L^-T D^-1 y`, so that `solve(b) = back(forward(b))`.
    #[inline(always)]
    pub fn back(&self, y: &SVector<T, N>) -> SVector<T, N> {
        let mut x = *y;
        for i in 0..N {
            x[i] *= self.inv_d[i];
        }
        for i in (0..N.saturating_sub(1)).rev() {
            for k in i + 1..N {
                let xk = x[k];
                x[i] -= self.l[k][i] * xk;
            }
        }
        x
    }

    /// `u^T A^-1 v` from forward halves `y_u = L^-1 u`, `y_v = L^-1 v`: `y_u^T D^-1 y_v`.
    #[inline(always)]
    pub fn inner(&self, yu: &SVector<T, N>, yv: &SVector<T, N>) -> T {
        let mut s = T::zero();
        for i in 0..N {
            s += yu[i] * self.inv_d[i] * yv[i];
        }
        s
    }

    /// `L^-1 B`, column by column.
    #[inline(always)]
    pub fn forward_mat<const C: usize>(&self, b: &SMatrix<T, N, C>) -> SMatrix<T, N, C> {
        let mut y = SMatrix::<T, N, C>::zeros();
        for c in 0..C {
            y.set_column(c, &self.forward(&b.column(c).into_owned()));
        }
        y
    }

    /// `Y_u^T D^-1 Y_v`: with `Y = L^-1 B`, this is `U^T A^-1 V` for forward halves of `U`, `V`.
    #[inline(always)]
    pub fn weighted<const C1: usize, const C2: usize>(
        &self,
        yu: &SMatrix<T, N, C1>,
        yv: &SMatrix<T, N, C2>,
    ) -> SMatrix<T, C1, C2> {
        let mut g = SMatrix::<T, C1, C2>::zeros();
        for a in 0..C1 {
            for b in 0..C2 {
                let mut s = T::zero();
                for i in 0..N {
                    s += yu[(i, a)] * self.inv_d[i] * yv[(i, b)];
                }
                g[(a, b)] = s;
            }
        }
        g
    }

    /// Solves `A X = B` column by column.
    #[inline(always)]
    pub fn solve_mat<const C: usize>(&self, b: &SMatrix<T, N, C>) -> SMatrix<T, N, C> {
        let mut x = SMatrix::<T, N, C>::zeros();
        for c in 0..C {
            x.set_column(c, &self.solve(&b.column(c).into_owned()));
        }
        x
    }
}

/// Inverse of a 2 x 2 matrix, `None` if singular.
#[inline]
pub fn inverse2(m: &Mat2) -> Option<Mat2> {
    let (inv, bad) = inverse2_lanes(m);
    (bad == 0).then_some(inv)
}

/// [`inverse2`] of every lane, with the set of lanes whose determinant is zero or not finite
/// (those lanes hold garbage).
#[inline(always)]
pub fn inverse2_lanes<T: Real>(m: &M2<T>) -> (M2<T>, u32) {
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    let bad = det.zero_or_not_finite();
    let inv = T::one() / det;
    (
        M2::new(
            m[(1, 1)] * inv,
            -m[(0, 1)] * inv,
            -m[(1, 0)] * inv,
            m[(0, 0)] * inv,
        ),
        bad,
    )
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
