//! Operational-space quantities of a task in the reduced coordinates (Khatib 1987):
//!
//! ```text
//! Lambda = (J M~^-1 J^T)^-1,   Jbar = M~^-1 J^T Lambda,   N = I - Jbar J,   N^T = I - J^T Jbar^T
//! ```
//! `Jbar` is the dynamically consistent generalized inverse; torques `N^T tau_0` produce no
//! acceleration of the task. Near singular configurations `J M~^-1 J^T` loses rank; the inverse
//! is then damped (see [`damped_inverse`]) so every output stays finite, and the condition
//! number is reported.

use crate::lanes::isa::choose;
use crate::lanes::Real;
use crate::math::{
    inverse2_lanes, sym2_eigen, sym2_eigenvalues, Chol4, Jac2x4, Mat2, Mat4, Mat4x2, M2, V2,
};

/// The condition number reported for a singular (or worse than this) matrix, so every
/// recorded condition number is finite.
pub const MAX_CONDITION: f64 = 1e16;

/// A damped inverse of a symmetric positive semi-definite 2 x 2 matrix `C`, with the condition
/// number `c_max / c_min` of `C`, capped at [`MAX_CONDITION`].
///
/// With eigenvalues `c_i` and `eps = threshold`: exact inverse while `c_min >= eps c_max`;
/// below that each eigenvalue is inverted as `c / (c^2 + mu^2)` with the variable damping
/// `mu^2 = (eps c_max)^2 - c_min^2` (zero at the threshold, `eps c_max` at the singularity), so the
/// inverse is continuous and bounded by `1 / (eps c_max)` (the small eigenvalue inverts to
/// `c_min / (eps c_max)^2`, which is the exact `1 / c_min` at the threshold).
///
/// Written once over [`Real`]: one task (`f64`) or four agents' tasks side by side, each lane
/// bitwise what `f64` gives it (the branches are [`choose`]s over lanes).
#[inline(always)]
pub fn damped_inverse<T: Real>(c: &M2<T>, threshold: T) -> (M2<T>, T) {
    let (c_max, c_min) = sym2_eigenvalues(c);
    let max_condition = T::splat(MAX_CONDITION);
    choose::<T, (M2<T>, T)>(
        c_max.gt_mask(T::zero()),
        || {
            let c_min = c_min.max(T::zero());
            let condition = T::select(
                (c_min * max_condition).gt_mask(c_max),
                c_max / c_min,
                max_condition,
            );
            let floor = threshold * c_max;
            let (inverse, singular) = inverse2_lanes(c);
            let lambda = choose::<T, M2<T>>(
                c_min.ge_mask(floor) & !singular,
                || inverse,
                || {
                    let mu2 = (floor * floor - c_min * c_min).max(T::zero());
                    let (_, _, v) = sym2_eigen(c);
                    let inv = |x: T| x / (x * x + mu2);
                    let w = V2::new(-v.y, v.x);
                    v * v.transpose() * inv(c_max) + w * w.transpose() * inv(c_min)
                },
            );
            (lambda, condition)
        },
        || (M2::zeros(), max_condition),
    )
}

/// The operational-space description of one 2-D task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperationalSpace {
    /// `M~^-1 J^T` (4 x 2).
    pub minv_jt: Mat4x2,
    /// Lambda: operational-space inertia (2 x 2), damped near singularities.
    pub lambda: Mat2,
    /// Jbar = M~^-1 J^T Lambda (4 x 2).
    pub jbar: Mat4x2,
    /// Condition number of `J M~^-1 J^T` (1 is perfect; singular: [`MAX_CONDITION`]).
    pub condition: f64,
}

impl OperationalSpace {
    /// The task `J` for the factorized reduced mass matrix `M~ = L L^T`.
    pub fn new(chol: &Chol4, j: &Jac2x4, threshold: f64) -> Self {
        let minv_jt = chol.solve_mat(&j.transpose());
        let (lambda, condition) = damped_inverse(&(j * minv_jt), threshold);
        OperationalSpace {
            minv_jt,
            lambda,
            jbar: minv_jt * lambda,
            condition,
        }
    }

    /// `N = I - Jbar J` (4 x 4), the dynamically consistent null-space projector (velocities);
    /// torques are projected by its transpose.
    pub fn null_space_projector(&self, j: &Jac2x4) -> Mat4 {
        Mat4::identity() - self.jbar * j
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::F64x4;

    /// Every lane of the four-lane damped inverse is bitwise the `f64` one, whichever branch
    /// (exact, damped, zero) each lane takes next to the others.
    #[test]
    fn lanes_take_each_lanes_own_branch_bitwise() {
        let cases = [
            Mat2::new(2.0, 0.3, 0.3, 1.0),          // exact inverse
            Mat2::new(1.0, 1.0, 1.0, 1.0000001),    // c_min below the floor: damped
            Mat2::new(1.0, 1.0, 1.0, 1.0),          // singular: damped
            Mat2::new(-1.0, 0.0, 0.0, -2.0),        // c_max <= 0: zero
            Mat2::zeros(),                          // zero
            Mat2::new(f64::NAN, 0.0, 0.0, 1.0),     // not finite: zero
            Mat2::new(1e-3, 0.0, 0.0, 1.0),         // at the floor: exact
            Mat2::new(4.0, -2.0, -2.0, 1.0 + 1e-9), // nearly singular, eigenvector (1, -0.5)
        ];
        let threshold = 1e-3;
        let bits = |m: &Mat2, c: f64| (m.map(f64::to_bits), c.to_bits());
        let mut combos = 0;
        for a in 0..cases.len() {
            for b in 0..cases.len() {
                for (c, d) in [(a, b), (b, a), (a, a), ((a + 3) % cases.len(), b)] {
                    let pick = [a, b, c, d];
                    let lanes =
                        M2::<F64x4>::from_fn(|r, col| F64x4::from_fn(|k| cases[pick[k]][(r, col)]));
                    let (inv, cond) = damped_inverse(&lanes, F64x4::splat(threshold));
                    for (k, &i) in pick.iter().enumerate() {
                        let (want, want_cond) = damped_inverse(&cases[i], threshold);
                        let got = inv.map(|v| v.0[k]);
                        assert_eq!(
                            bits(&got, cond.0[k]),
                            bits(&want, want_cond),
                            "case {i} in lane {k} of {pick:?}: {got} vs {want}"
                        );
                    }
                    combos += 1;
                }
            }
        }
        assert_eq!(combos, 4 * cases.len() * cases.len());
        // the cases take all three branches
        assert_eq!(damped_inverse(&cases[3], threshold).0, Mat2::zeros());
        let exact = damped_inverse(&cases[0], threshold).0 * cases[0];
        assert!((exact - Mat2::identity()).norm() < 1e-15);
        let damped = damped_inverse(&cases[2], threshold).0;
        assert!(damped.iter().all(|v| v.is_finite()) && damped.norm() > 0.0);
    }
}
