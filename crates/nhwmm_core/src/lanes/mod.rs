//! Lanes: the number type the per-agent kernels of the plant and the controllers are written over.
//!
//! A kernel written once over `T: Real` runs one agent at a time with `T = f64` (the scalar
//! path, the reference) or four agents side by side with `T = F64x4` (the SIMD path). `F64x4`
//! is plain `[f64; 4]` arithmetic in `#[inline(always)]` lane loops, which LLVM turns into packed
//! instructions of whatever instruction set the enclosing function is compiled for: each kernel
//! runs through [`isa::Isa::run`], compiled once for the baseline (SSE2 on x86_64) and once
//! under `#[target_feature(enable = "avx2")]`, one of them picked at run time ([`Kernel`]).
//!
//! Only IEEE `+ - * /`, `sqrt`, comparisons and selects are used, never a fused multiply-add,
//! so every lane computes bitwise what the scalar path computes with the same operations, on any
//! of the instruction sets. The one exception is the sine and cosine: the lanes use the
//! polynomial of [`sincos`], the scalar path the platform's `sin_cos`; their difference (a few
//! ulp) is what separates the two paths' results (`docs/performance.md`).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use crate::error::{Error, Result};

pub mod isa;
pub mod sincos;

/// The number type of a kernel: `f64` (one lane) or [`F64x4`] (four lanes).
///
/// Lane masks are bit sets, bit `k` for lane `k`.
pub trait Real:
    nalgebra::Scalar
    + Copy
    + Debug
    + Default
    + num_traits::Zero
    + num_traits::One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Send
    + Sync
{
    /// Number of lanes.
    const LANES: usize;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lane `k`'s value.
    fn lane(self, k: usize) -> f64;
    /// Lanes from a function of the lane index.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// `(sin, cos)` of every lane.
    fn sin_cos(self) -> (Self, Self);
    /// Square root of every lane.
    fn sqrt(self) -> Self;
    /// Lanes where `!(x > 0)` (non-positive or NaN).
    fn not_positive(self) -> u32;
    /// Lanes where `x == 0` or `x` is not finite.
    fn zero_or_not_finite(self) -> u32;
    /// Per lane: `0` where `cond <= 0`, else `value` (NaN in `cond` keeps `value`).
    fn zero_where_not_above_zero(cond: Self, value: Self) -> Self;
    /// Lanes where `self > rhs` (false where either is NaN).
    fn gt_mask(self, rhs: Self) -> u32;
    /// Lanes where `self >= rhs` (false where either is NaN).
    fn ge_mask(self, rhs: Self) -> u32;
    /// Per lane: `a` where the lane's bit of `mask` is set, else `b`.
    fn select(mask: u32, a: Self, b: Self) -> Self;
    /// Per lane, `f64::max` (the non-NaN one where one of the two is NaN).
    fn max(self, rhs: Self) -> Self;
    /// The mask of every lane.
    const ALL: u32 = (1 << Self::LANES) - 1;
}

impl Real for f64 {
    const LANES: usize = 1;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn lane(self, _k: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn not_positive(self) -> u32 {
        u32::from(!(self > 0.0))
    }
    #[inline(always)]
    fn zero_or_not_finite(self) -> u32 {
        u32::from(self == 0.0 || !self.is_finite())
    }
    #[inline(always)]
    fn zero_where_not_above_zero(cond: Self, value: Self) -> Self {
        if cond <= 0.0 {
            0.0
        } else {
            value
        }
    }
    #[inline(always)]
    fn gt_mask(self, rhs: Self) -> u32 {
        u32::from(self > rhs)
    }
    #[inline(always)]
    fn ge_mask(self, rhs: Self) -> u32 {
        u32::from(self >= rhs)
    }
    #[inline(always)]
    fn select(mask: u32, a: Self, b: Self) -> Self {
        if mask & 1 != 0 {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn max(self, rhs: Self) -> Self {
        f64::max(self, rhs)
    }
}

/// Four f64 lanes. Aligned to 32 bytes so that a lane vector is one AVX register load.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; 4]);

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident, $opa:tt) => {
        impl $tr for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, rhs: F64x4) -> F64x4 {
                let (a, b) = (self.0, rhs.0);
                F64x4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
        impl $tra for F64x4 {
            #[inline(always)]
            fn $fa(&mut self, rhs: F64x4) {
                for k in 0..4 {
                    self.0[k] $opa rhs.0[k];
                }
            }
        }
    };
}
lanewise!(Add, add, +, AddAssign, add_assign, +=);
lanewise!(Sub, sub, -, SubAssign, sub_assign, -=);
lanewise!(Mul, mul, *, MulAssign, mul_assign, *=);
lanewise!(Div, div, /, DivAssign, div_assign, /=);

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        let a = self.0;
        F64x4([-a[0], -a[1], -a[2], -a[3]])
    }
}

impl num_traits::Zero for F64x4 {
    #[inline(always)]
    fn zero() -> Self {
        F64x4([0.0; 4])
    }
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.0.iter().all(|v| *v == 0.0)
    }
}

impl num_traits::One for F64x4 {
    #[inline(always)]
    fn one() -> Self {
        F64x4([1.0; 4])
    }
}

impl Real for F64x4 {
    const LANES: usize = 4;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x4([v; 4])
    }
    #[inline(always)]
    fn lane(self, k: usize) -> f64 {
        self.0[k]
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        F64x4([f(0), f(1), f(2), f(3)])
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = sincos::sin_cos4(self.0);
        (F64x4(s), F64x4(c))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let a = self.0;
        F64x4([a[0].sqrt(), a[1].sqrt(), a[2].sqrt(), a[3].sqrt()])
    }
    #[inline(always)]
    fn not_positive(self) -> u32 {
        let mut m = 0;
        for k in 0..4 {
            m |= u32::from(!(self.0[k] > 0.0)) << k;
        }
        m
    }
    #[inline(always)]
    fn zero_or_not_finite(self) -> u32 {
        let mut m = 0;
        for k in 0..4 {
            let v = self.0[k];
            m |= u32::from(v == 0.0 || !v.is_finite()) << k;
        }
        m
    }
    #[inline(always)]
    fn zero_where_not_above_zero(cond: Self, value: Self) -> Self {
        let mut out = value;
        for k in 0..4 {
            if cond.0[k] <= 0.0 {
                out.0[k] = 0.0;
            }
        }
        out
    }
    #[inline(always)]
    fn gt_mask(self, rhs: Self) -> u32 {
        let mut m = 0;
        for k in 0..4 {
            m |= u32::from(self.0[k] > rhs.0[k]) << k;
        }
        m
    }
    #[inline(always)]
    fn ge_mask(self, rhs: Self) -> u32 {
        let mut m = 0;
        for k in 0..4 {
            m |= u32::from(self.0[k] >= rhs.0[k]) << k;
        }
        m
    }
    #[inline(always)]
    fn select(mask: u32, a: Self, b: Self) -> Self {
        F64x4::from_fn(|k| if mask & (1 << k) != 0 { a.0[k] } else { b.0[k] })
    }
    #[inline(always)]
    fn max(self, rhs: Self) -> Self {
        F64x4::from_fn(|k| f64::max(self.0[k], rhs.0[k]))
    }
}

/// Which build of the plant's and the controllers' kernels a run uses (the `kernel` key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KernelChoice {
    /// The fastest this CPU runs: from [`AUTO_MIN_AGENTS`] agents on, AVX2 lanes where the CPU
    /// has AVX2, else the baseline lanes; below, the scalar path.
    #[default]
    Auto,
    /// One agent at a time in `f64` with the platform's `sin_cos`: the reference path.
    Scalar,
    /// Four agents per lane vector, baseline instruction set (SSE2 on x86_64, NEON on aarch64).
    Sse2,
    /// Four agents per lane vector, AVX2 (x86_64 CPUs that have it; an error elsewhere).
    Avx2,
}

impl KernelChoice {
    /// The names of the `kernel` key.
    pub const NAMES: [&'static str; 4] = ["auto", "scalar", "sse2", "avx2"];

    /// The key's value naming this choice.
    pub fn name(self) -> &'static str {
        match self {
            KernelChoice::Auto => "auto",
            KernelChoice::Scalar => "scalar",
            KernelChoice::Sse2 => "sse2",
            KernelChoice::Avx2 => "avx2",
        }
    }

    /// Parses a `kernel` value.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "auto" => Some(KernelChoice::Auto),
            "scalar" => Some(KernelChoice::Scalar),
            "sse2" => Some(KernelChoice::Sse2),
            "avx2" => Some(KernelChoice::Avx2),
            _ => None,
        }
    }

    /// The kernel this choice runs on this CPU for a run of `agents` agents; `Avx2` on a CPU
    /// without AVX2 is an error. `Auto` takes the lanes (AVX2 where the CPU has it, else SSE2)
    /// from [`AUTO_MIN_AGENTS`] agents on, and the scalar path below.
    pub fn resolve(self, agents: usize) -> Result<Kernel> {
        match self {
            KernelChoice::Scalar => Ok(Kernel::Scalar),
            KernelChoice::Sse2 => Ok(Kernel::Lanes),
            KernelChoice::Auto if agents < AUTO_MIN_AGENTS => Ok(Kernel::Scalar),
            KernelChoice::Auto => Ok(if avx2_available() {
                Kernel::LanesAvx2
            } else {
                Kernel::Lanes
            }),
            KernelChoice::Avx2 => {
                if avx2_available() {
                    Ok(Kernel::LanesAvx2)
                } else {
                    Err(Error::Config {
                        key: "kernel".into(),
                        message: "\"avx2\" asked for, but this CPU has no AVX2 (use \"auto\" or \"sse2\")"
                            .into(),
                    })
                }
            }
        }
    }
}

/// The fewest agents for which `kernel = "auto"` runs the SIMD lanes. With two agents a chunk of
/// four lanes has two idle ones and the lanes cost more than the scalar path: per agent-step
/// 1.56 us on AVX2 against 1.38 us scalar at N = 2, 1.12 against 1.30 at N = 3 (`cargo run
/// --release -p nhwmm_core --example step_scaling 3 1 2 3 4 5 6 8`, CPU time).
pub const AUTO_MIN_AGENTS: usize = 3;

/// A resolved kernel build.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kernel {
    /// `T = f64`, one agent at a time.
    #[default]
    Scalar,
    /// `T = F64x4`, baseline instruction set.
    Lanes,
    /// `T = F64x4` under `#[target_feature(enable = "avx2")]`; only built once AVX2 is detected.
    LanesAvx2,
}

impl Kernel {
    /// The name recorded in a run's metadata.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Scalar => "scalar",
            Kernel::Lanes => "sse2",
            Kernel::LanesAvx2 => "avx2",
        }
    }
}

impl From<Kernel> for KernelChoice {
    /// The choice that resolves to `kernel` at any number of agents.
    fn from(kernel: Kernel) -> Self {
        match kernel {
            Kernel::Scalar => KernelChoice::Scalar,
            Kernel::Lanes => KernelChoice::Sse2,
            Kernel::LanesAvx2 => KernelChoice::Avx2,
        }
    }
}

/// Does this CPU have AVX2 (detected at run time)?
pub fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
