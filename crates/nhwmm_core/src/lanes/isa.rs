//! Instruction sets a kernel is compiled for, and branches over lanes.
//!
//! A kernel is a value implementing [`LaneKernel`] (its inputs, and a `run` that is
//! `#[inline(always)]`); [`Isa::run`] runs it as a function compiled for one instruction set.
//! [`Baseline`] is the target's own (SSE2 on x86_64); [`Avx2`] runs it inside one
//! `#[target_feature(enable = "avx2")]` function, into which `run` and everything it inlines is
//! compiled, so one wrapper serves every kernel. No kernel calls `mul_add`, and rustc does not
//! contract `a * b + c` into a fused multiply-add, so both give bitwise the same results.
//!
//! [`choose`] is a branch over lanes: with `f64` (one lane) it runs only the branch taken, as
//! the scalar code would; with four lanes it runs one branch when every lane takes it, and both
//! otherwise, blending them lane by lane. Each lane gets bitwise the value its branch computes.

use nalgebra::SMatrix;

use super::Real;

/// A computation to compile per instruction set: its `run` must be `#[inline(always)]` so that
/// it is compiled into the function [`Isa::run`] calls.
pub trait LaneKernel {
    type Output;
    fn run(self) -> Self::Output;
}

/// An instruction set to compile kernels for.
pub trait Isa: Copy + Send + Sync {
    /// Runs `kernel` compiled for this instruction set.
    fn run<K: LaneKernel>(self, kernel: K) -> K::Output;
}

/// The target's baseline instruction set (SSE2 on x86_64).
#[derive(Debug, Clone, Copy)]
pub struct Baseline;

impl Isa for Baseline {
    #[inline(always)]
    fn run<K: LaneKernel>(self, kernel: K) -> K::Output {
        kernel.run()
    }
}

/// AVX2: a value exists only once the CPU is known to have it ([`Avx2::detect`] is its one
/// constructor), and [`Isa::run`] takes it by value: holding one is the proof.
#[derive(Debug, Clone, Copy)]
pub struct Avx2(());

impl Avx2 {
    /// `Some` if this CPU has AVX2.
    pub fn detect() -> Option<Avx2> {
        super::avx2_available().then_some(Avx2(()))
    }
}

/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<K: LaneKernel>(kernel: K) -> K::Output {
    kernel.run()
}

impl Isa for Avx2 {
    #[inline(always)]
    fn run<K: LaneKernel>(self, kernel: K) -> K::Output {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `self` exists, so `Avx2::detect` found AVX2 on this CPU.
        unsafe {
            run_avx2(kernel)
        }
        #[cfg(not(target_arch = "x86_64"))]
        kernel.run()
    }
}

/// A value made of lanes of `T` that can be blended lane by lane.
pub trait Blend<T: Real>: Sized {
    /// Per lane: `a`'s where the lane's bit of `mask` is set, else `b`'s.
    fn blend(mask: u32, a: Self, b: Self) -> Self;
}

impl<T: Real> Blend<T> for T {
    #[inline(always)]
    fn blend(mask: u32, a: Self, b: Self) -> Self {
        T::select(mask, a, b)
    }
}

impl<T: Real, const R: usize, const C: usize> Blend<T> for SMatrix<T, R, C> {
    #[inline(always)]
    fn blend(mask: u32, a: Self, b: Self) -> Self {
        a.zip_map(&b, |x, y| T::select(mask, x, y))
    }
}

impl<T: Real, A: Blend<T>, B: Blend<T>> Blend<T> for (A, B) {
    #[inline(always)]
    fn blend(mask: u32, a: Self, b: Self) -> Self {
        (A::blend(mask, a.0, b.0), B::blend(mask, a.1, b.1))
    }
}

/// Per lane `if mask { a() } else { b() }`: only the branch every lane takes is run (for `f64`,
/// always just one); when the lanes differ, both, blended.
#[inline(always)]
pub fn choose<T: Real, V: Blend<T>>(mask: u32, a: impl FnOnce() -> V, b: impl FnOnce() -> V) -> V {
    let mask = mask & T::ALL;
    if mask == T::ALL {
        a()
    } else if mask == 0 {
        b()
    } else {
        V::blend(mask, a(), b())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::F64x4;

    #[test]
    fn choose_runs_the_branch_each_lane_takes() {
        let x = F64x4([1.0, -2.0, 3.0, -4.0]);
        let mut ran = (0, 0);
        let mask = x.gt_mask(F64x4::splat(0.0));
        assert_eq!(mask, 0b0101);
        let count = |a: &mut i32| *a += 1;
        let y: F64x4 = choose::<F64x4, _>(
            mask,
            || {
                count(&mut ran.0);
                x * x
            },
            || -x,
        );
        assert_eq!(y, F64x4([1.0, 2.0, 9.0, 4.0]));
        let all = choose::<F64x4, F64x4>(F64x4::ALL, || x, || unreachable!());
        assert_eq!(all, x);
        let none = choose::<F64x4, F64x4>(0b10000, || unreachable!(), || x);
        assert_eq!(none, x, "bits beyond the lanes are ignored");
        let one: f64 = choose::<f64, f64>(0, || unreachable!(), || 2.0);
        assert_eq!(one, 2.0);
        assert_eq!(ran.0, 1);
        let m = choose::<F64x4, (crate::math::M2<F64x4>, F64x4)>(
            0b0011,
            || {
                (
                    crate::math::M2::from_element(F64x4::splat(1.0)),
                    F64x4::splat(5.0),
                )
            },
            || {
                (
                    crate::math::M2::from_element(F64x4::splat(2.0)),
                    F64x4::splat(6.0),
                )
            },
        );
        assert_eq!(m.0[(1, 0)], F64x4([1.0, 1.0, 2.0, 2.0]));
        assert_eq!(m.1, F64x4([5.0, 5.0, 6.0, 6.0]));
    }

    #[test]
    fn comparisons_and_max_follow_f64_lane_by_lane() {
        let a = F64x4([1.0, f64::NAN, 2.0, -0.0]);
        let b = F64x4([1.0, 0.0, f64::NAN, 0.0]);
        assert_eq!(a.gt_mask(b), 0);
        assert_eq!(a.ge_mask(b), 0b1001);
        for k in 0..4 {
            let m = a.max(b).0[k];
            let want = a.0[k].max(b.0[k]);
            assert!(m == want || (m.is_nan() && want.is_nan()), "lane {k}");
            assert_eq!(
                <f64 as Real>::ge_mask(a.0[k], b.0[k]),
                u32::from(a.0[k] >= b.0[k])
            );
        }
        assert_eq!(F64x4::select(0b0110, a, b).0[0], 1.0);
        assert!(F64x4::select(0b0110, a, b).0[1].is_nan());
        assert!(F64x4::select(0b0110, a, b).0[2] == 2.0);
        struct Sum(F64x4);
        impl LaneKernel for Sum {
            type Output = f64;
            #[inline(always)]
            fn run(self) -> f64 {
                (0..4).map(|k| self.0 .0[k]).sum()
            }
        }
        assert_eq!(Baseline.run(Sum(F64x4([1.0, 2.0, 3.0, 4.0]))), 10.0);
        if let Some(avx2) = Avx2::detect() {
            assert_eq!(avx2.run(Sum(F64x4([1.0, 2.0, 3.0, 4.0]))), 10.0);
        }
    }
}
