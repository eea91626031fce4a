//! Sine and cosine of four angles at once, branch-free, for the four-lane kernels.
//!
//! [`sin_cos4`] runs [`sin_cos1`]'s straight-line kernel in each of four lanes; LLVM turns the
//! four copies into packed instructions (2 x SSE2 or 1 x AVX2, whichever the enclosing function
//! is compiled for). Only IEEE `+ - * /`, comparisons and bit operations are used, never FMA, so
//! every instruction set gives bitwise the same results, and a lane equals [`sin_cos1`] of its
//! angle bitwise.
//!
//! # Method
//! 1. **Quadrant.** `n = round(x 2/pi)` by the round-to-nearest trick
//!    `t = x 2/pi + 1.5 2^52`, `n = t - 1.5 2^52` (no `round`, which is a libm call per lane
//!    under SSE2); `n mod 4` is the low two bits of `t`'s mantissa.
//! 2. **Cody-Waite reduction** `r = x - n pi/2` with pi/2 split in four parts, fdlibm's
//!    `e_rem_pio2.c` constants: `pio2_1`, `pio2_2`, `pio2_3` (31, 32 and 28 significant bits, so
//!    `n pio2_i` is exact for `|n| <= 2^21`) and the 53-bit tail `pio2_3t`. `x - n pio2_1` is
//!    exact (Sterbenz); the next two subtractions are error-free transformations (Knuth's
//!    two-sum), so `r` comes out as a double-double `hi + lo` carrying about 150 bits of pi/2:
//!    accurate even where `x` is within 1e-19 of a multiple of pi/2.
//! 3. **Polynomials** on `|r| <= pi/4` (a hair more where the rounding of `x 2/pi` picks the
//!    other neighbour): fdlibm's `__kernel_sin` (degree 13, odd) and `__kernel_cos` (degree 14,
//!    even, with the compensated `1 - r^2/2`), coefficients S1..S6 and C1..C6 as in FreeBSD
//!    msun `k_sin.c` / `k_cos.c` (Sun Microsystems 1993, freely redistributable; also musl's
//!    `__sin.c` / `__cos.c`), both taking the tail `lo`.
//! 4. **Quadrant blend** with bit masks: lanes with odd `n` swap the sine and cosine
//!    polynomials (a select), and the signs are flipped by XOR of the sign bit
//!    (`sin`: `n mod 4` in {2, 3}; `cos`: `n mod 4` in {1, 2}).
//!
//! # Range
//! The fast path is valid for `|x| <= 2^20 pi/2` ([`FAST_RANGE`], about 1.65e6 rad; fdlibm's
//! "medium" range, with a factor 2 to spare on the exact products). One cheap check per call
//! asks whether any lane is outside (or not finite); those lanes, and only those, are recomputed
//! with `f64::sin_cos` (the rare path), so the result is right for every input: NaN gives NaN,
//! +-inf gives NaN as libm does, and signed zeros keep their sign (`sin(-0) = -0`).
//!
//! # Error bound
//! Against `f64::sin_cos` (the platform libm: glibc on Linux), in ulps (the distance in
//! representable doubles between the two results) and absolute, measured by the tests of this
//! module (`cargo test --release -p nhwmm_core --lib lanes -- --nocapture` prints each set):
//!
//! | points | max ulp, sin | max ulp, cos | max abs error | results not equal to libm's |
//! |---|---|---|---|---|
//! | 10^6 seeded uniform in [-pi, pi] | 1 | 1 | 1.1e-16 | 6.1 % of the points |
//! | 10^6 seeded uniform in [-1e3, 1e3] | 1 | 1 | 1.1e-16 | 6.0 % |
//! | 1.43e6 doubles at and next to k pi/2, k up to 2^20 | 0 | 1 | 2.5e-32 | 2 points |
//! | the range end +-[`FAST_RANGE`] and 8 doubles below it | 0 | 0 | 0 | none |
//!
//! `|sin^2 + cos^2 - 1|` is at most 2.2e-16 on every set. The documented (and asserted) bound
//! is **2 ulps of libm** for both sine and cosine over the whole fast range, **2.3e-16
//! absolute** and `|sin^2 + cos^2 - 1| <= 4.5e-16`: 1 ulp is what was measured, and fdlibm's
//! kernels and glibc are each within 1 ulp of the exact value, so they may differ by 2.
//!
//! # Vectorization
//! `objdump -d` of the test binary (`cargo test --release -p nhwmm_core --lib lanes`) shows the
//! non-inlined wrappers of the tests: the default x86_64 build of [`sin_cos4`] is packed SSE2
//! (54 `mulpd`, 36 `addpd`, 36 `subpd`: two registers of two lanes), the AVX2 build packed on
//! `ymm` (27 `vmulpd`, 21 `vaddpd`, 15 `vsubpd`), with no scalar `mulsd` and no call but the
//! one to the cold out-of-range path. `cargo bench --bench nhwmm -- sincos` times both against
//! four `f64::sin_cos` calls.

/// The fast path's range: `|x| <= 2^20 pi/2` (about 1.647e6 rad). Lanes outside it, and
/// non-finite lanes, are computed by `f64::sin_cos`.
pub const FAST_RANGE: f64 = 1_048_576.0 * core::f64::consts::FRAC_PI_2;

/// 2/pi to 53 bits (fdlibm's `invpio2`, 0x3FE45F30_6DC9C883).
const FRAC_2_PI: f64 = core::f64::consts::FRAC_2_PI;
/// 1.5 2^52: adding and subtracting it rounds a double below 2^51 to the nearest integer, which
/// is then the low bits of the sum's mantissa.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

// pi/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T, fdlibm e_rem_pio2.c (hex words in the comments).
/// First 31 significant bits of pi/2 (0x3FF921FB_54400000).
const PIO2_1: f64 = 1.570_796_326_734_125_6;
/// The next 32 bits (0x3DD0B461_1A600000).
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
/// The next 28 bits (0x3BA3198A_2E000000).
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;
/// pi/2 - (PIO2_1 + PIO2_2 + PIO2_3), rounded (0x397B839A_252049C1).
const PIO2_3T: f64 = 8.478_427_660_368_9e-32;

// fdlibm __kernel_sin: sin(r) ~ r + S1 r^3 + ... + S6 r^13 on |r| <= pi/4.
const S1: f64 = -0.166_666_666_666_666_32; // 0xBFC55555_55555549
const S2: f64 = 0.008_333_333_333_322_49; // 0x3F811111_1110F8A6
const S3: f64 = -0.000_198_412_698_298_579_5; // 0xBF2A01A0_19C161D5
const S4: f64 = 2.755_731_370_707_006_8e-6; // 0x3EC71DE3_57B1FE7D
const S5: f64 = -2.505_076_025_340_686_3e-8; // 0xBE5AE5E6_8A2B9CEB
const S6: f64 = 1.589_690_995_211_55e-10; // 0x3DE5D93A_5ACFD57C

// fdlibm __kernel_cos: cos(r) ~ 1 - r^2/2 + C1 r^4 + ... + C6 r^14 on |r| <= pi/4.
const C1: f64 = 0.041_666_666_666_666_6; // 0x3FA55555_5555554C
const C2: f64 = -0.001_388_888_888_887_411; // 0xBF56C16C_16C15177
const C3: f64 = 2.480_158_728_947_673e-5; // 0x3EFA01A0_19CB1590
const C4: f64 = -2.755_731_435_139_066_3e-7; // 0xBE927E4F_809C52AD
const C5: f64 = 2.087_572_321_298_175e-9; // 0x3E21EE9E_BDB4B1C4
const C6: f64 = -1.135_964_755_778_819_5e-11; // 0xBDA8FAE9_BE8838D4

/// sin and cos of four angles at once (radians).
///
/// Each lane is bitwise [`sin_cos1`] of its angle. Within [`FAST_RANGE`] the error is at most
/// 2 ulps against `f64::sin_cos` (1 measured; see the module docs); other lanes are
/// `f64::sin_cos` itself.
#[inline(always)]
pub fn sin_cos4(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    let mut s = [0.0; 4];
    let mut c = [0.0; 4];
    let mut inside = true;
    for k in 0..4 {
        (s[k], c[k]) = kernel(x[k]);
        // `&` not `&&`: one mask for the four lanes, no branch per lane; NaN compares false
        inside &= x[k].abs() <= FAST_RANGE;
    }
    if !inside {
        outside(&x, &mut s, &mut c);
    }
    (s, c)
}

/// The same polynomial for one angle (the kernel the 4-lane version runs in each lane; for
/// tests and for a scalar caller that wants exactly the lane result).
#[inline(always)]
pub fn sin_cos1(x: f64) -> (f64, f64) {
    if x.abs() <= FAST_RANGE {
        kernel(x)
    } else {
        x.sin_cos()
    }
}

/// The rare path: lanes outside [`FAST_RANGE`] or not finite, by libm.
#[cold]
#[inline(never)]
fn outside(x: &[f64; 4], s: &mut [f64; 4], c: &mut [f64; 4]) {
    for k in 0..4 {
        if !(x[k].abs() <= FAST_RANGE) {
            (s[k], c[k]) = x[k].sin_cos();
        }
    }
}

/// `a + b = s + e` exactly, with `s = fl(a + b)` (Knuth's two-sum; no ordering of `|a|, |b|`
/// needed).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// sin and cos of one angle in [`FAST_RANGE`]: reduction, both polynomials, quadrant blend.
/// Straight-line: the same instructions whatever the angle.
#[inline(always)]
fn kernel(x: f64) -> (f64, f64) {
    // 1. quadrant: n = round(x 2/pi); t's low mantissa bits are n mod 4 (two's complement)
    let t = x * FRAC_2_PI + ROUND_MAGIC;
    let n = t - ROUND_MAGIC;
    let quadrant = t.to_bits();
    // 2. r = x - n pi/2 = hi + lo; every product n * PIO2_i is exact for |n| <= 2^21
    let r0 = x - n * PIO2_1; // exact: Sterbenz (or n = 0)
    let (r1, e1) = two_sum(r0, -(n * PIO2_2));
    let (hi, e2) = two_sum(r1, -(n * PIO2_3));
    // |lo| is at most about 1 ulp of hi; not renormalized (hi + lo would turn sin(-0) into +0),
    // the kernels take it as a first-order correction
    let lo = (e1 + e2) - n * PIO2_3T;
    // 3. the two polynomials of r
    let s = kernel_sin(hi, lo).to_bits();
    let c = kernel_cos(hi, lo).to_bits();
    // 4. blend: odd n swaps them; the sign bits follow the quadrant
    let swap = 0u64.wrapping_sub(quadrant & 1);
    let sin = (s & !swap) | (c & swap);
    let cos = (c & !swap) | (s & swap);
    let sin_sign = (quadrant & 2) << 62;
    let cos_sign = ((quadrant ^ (quadrant >> 1)) & 1) << 63;
    (
        f64::from_bits(sin ^ sin_sign),
        f64::from_bits(cos ^ cos_sign),
    )
}

/// fdlibm `__kernel_sin(x, y, 1)`: sin(x + y) for `|x| <= pi/4`, `y` the tail of the argument.
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// fdlibm `__kernel_cos(x, y)`: cos(x + y) for `|x| <= pi/4`, `y` the tail of the argument.
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    /// SplitMix64 (Steele, Lea and Flood 2014), as in `sim::sensing`.
    struct SplitMix64(u64);

    impl SplitMix64 {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }

        /// Uniform in [lo, hi).
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
        }
    }

    /// The doubles in order as integers: `a` and `b` are `|ordinal(a) - ordinal(b)|` ulps apart.
    fn ordinal(a: f64) -> i64 {
        let b = a.to_bits() as i64;
        if b < 0 {
            i64::MIN - b
        } else {
            b
        }
    }

    fn ulps(a: f64, b: f64) -> u64 {
        ordinal(a).abs_diff(ordinal(b))
    }

    /// Largest ulp and absolute errors of sin and cos against libm over `points`, and the
    /// largest |sin^2 + cos^2 - 1|; every point also through `sin_cos4` (bitwise the same).
    #[derive(Debug, Default)]
    struct Errors {
        sin_ulp: u64,
        cos_ulp: u64,
        abs: f64,
        pythagoras: f64,
        points: usize,
        /// points where sin or cos differs from libm at all
        differing: usize,
    }

    fn errors(points: &[f64]) -> Errors {
        let mut e = Errors {
            points: points.len(),
            ..Errors::default()
        };
        for chunk in points.chunks(4) {
            let mut x = [0.0; 4];
            x[..chunk.len()].copy_from_slice(chunk);
            let (s4, c4) = sin_cos4(x);
            for (k, &a) in chunk.iter().enumerate() {
                let (s, c) = sin_cos1(a);
                assert_eq!(
                    (s.to_bits(), c.to_bits()),
                    (s4[k].to_bits(), c4[k].to_bits()),
                    "lane {k} of sin_cos4 differs from sin_cos1 at x = {a:e}"
                );
                let (ls, lc) = a.sin_cos();
                e.differing += usize::from(s != ls || c != lc);
                e.sin_ulp = e.sin_ulp.max(ulps(s, ls));
                e.cos_ulp = e.cos_ulp.max(ulps(c, lc));
                e.abs = e.abs.max((s - ls).abs()).max((c - lc).abs());
                e.pythagoras = e.pythagoras.max((s * s + c * c - 1.0).abs());
            }
        }
        e
    }

    fn random(seed: u64, lo: f64, hi: f64, n: usize) -> Vec<f64> {
        let mut g = SplitMix64(seed);
        (0..n).map(|_| g.uniform(lo, hi)).collect()
    }

    /// The nearest doubles to k pi/2 (as far as `k * FRAC_PI_2` is) and `width` doubles on
    /// each side, for k = 0..=2000 and 10^5 seeded k up to 2^20, both signs.
    fn near_multiples(width: i64) -> Vec<f64> {
        let mut ks: Vec<f64> = (0..=2000).map(|k| k as f64).collect();
        let mut g = SplitMix64(15);
        ks.extend((0..100_000).map(|_| (g.next_u64() % (1 << 20) + 1) as f64));
        ks.push(1_048_576.0);
        let mut out = Vec::new();
        for k in ks {
            let x = k * FRAC_PI_2;
            for d in -width..=width {
                let y = f64::from_bits((x.to_bits() as i64 + d) as u64);
                if y.abs() <= FAST_RANGE {
                    out.push(y);
                    out.push(-y);
                }
            }
        }
        out
    }

    fn range_end() -> Vec<f64> {
        let mut out = Vec::new();
        for d in 0..=8u64 {
            let y = f64::from_bits(FAST_RANGE.to_bits() - d);
            out.push(y);
            out.push(-y);
        }
        out
    }

    /// The measured errors of one point set (printed with `--nocapture`) after asserting the
    /// documented bound: at most 2 ulps of libm for sine and cosine (at most 1 measured on every
    /// set), absolute error at most 2.3e-16 (1.1e-16 measured) and |sin^2 + cos^2 - 1| at most
    /// 4.5e-16 (2.2e-16 measured).
    fn assert_bound(name: &str, points: &[f64]) -> Errors {
        let e = errors(points);
        eprintln!("{name}: {e:?}");
        assert!(e.sin_ulp <= 2 && e.cos_ulp <= 2, "{name}: {e:?}");
        assert!(e.abs <= 2.3e-16, "{name}: {e:?}");
        assert!(e.pythagoras <= 4.5e-16, "{name}: {e:?}");
        e
    }

    #[test]
    fn within_2_ulps_of_libm_on_10e6_points_in_minus_pi_pi() {
        assert_bound("10^6 in [-pi, pi]", &random(1, -PI, PI, 1_000_000));
    }

    #[test]
    fn within_2_ulps_of_libm_on_10e6_points_in_minus_1e3_1e3() {
        assert_bound("10^6 in [-1e3, 1e3]", &random(2, -1e3, 1e3, 1_000_000));
    }

    /// Where `r = x - n pi/2` cancels: sin (or cos) near 1e-10 keeps its relative accuracy only
    /// if the reduction carries pi/2 far beyond 53 bits (dropping PIO2_3T fails this test).
    #[test]
    fn within_2_ulps_of_libm_near_multiples_of_pi_2_up_to_the_range_end() {
        let points = near_multiples(3);
        let e = assert_bound("near k pi/2, k <= 2^20", &points);
        assert!(e.points > 1_000_000);
        // the set does reach the cancellation: |sin| or |cos| below 1e-9 on some points
        let smallest = points
            .iter()
            .filter(|&&x| x != 0.0)
            .map(|&x| {
                let (s, c) = sin_cos1(x);
                s.abs().min(c.abs())
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            smallest > 0.0 && smallest < 1e-9,
            "smallest |sin|, |cos|: {smallest:e}"
        );
    }

    #[test]
    fn within_2_ulps_of_libm_at_the_range_end() {
        assert_bound("the range end", &range_end());
        assert_eq!(FAST_RANGE, 1_647_099.329_165_285_5);
    }

    /// Lanes outside the fast range or not finite are libm's; the other lanes of the same call
    /// stay bitwise the fast kernel's.
    #[test]
    fn outside_and_non_finite_lanes_equal_libm() {
        let above = f64::from_bits(FAST_RANGE.to_bits() + 1);
        let odd = [
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            above,
            -above,
            1e7,
            -3.0e9,
            1e300,
            f64::MAX,
            f64::from_bits(u64::MAX), // a NaN with every payload bit set
        ];
        let normal = [0.5, -2.0, 1e3, -0.0, 1e-300, 5e-324, FAST_RANGE, 7.0];
        let mut g = SplitMix64(3);
        for _ in 0..2000 {
            let mut x = [0.0; 4];
            let mut outside = [false; 4];
            for k in 0..4 {
                outside[k] = g.next_u64() % 3 == 1;
                x[k] = if outside[k] {
                    odd[(g.next_u64() % odd.len() as u64) as usize]
                } else {
                    normal[(g.next_u64() % normal.len() as u64) as usize]
                };
            }
            let (s, c) = sin_cos4(x);
            for k in 0..4 {
                let (ls, lc) = x[k].sin_cos();
                if x[k].is_nan() || x[k].is_infinite() {
                    assert!(s[k].is_nan() && c[k].is_nan(), "x = {}", x[k]);
                    assert!(ls.is_nan() && lc.is_nan());
                } else if outside[k] {
                    assert_eq!(
                        (s[k].to_bits(), c[k].to_bits()),
                        (ls.to_bits(), lc.to_bits())
                    );
                } else {
                    let (s1, c1) = kernel(x[k]);
                    assert_eq!(
                        (s[k].to_bits(), c[k].to_bits()),
                        (s1.to_bits(), c1.to_bits())
                    );
                }
                let (s1, c1) = sin_cos1(x[k]);
                assert_eq!(
                    s[k].to_bits() == s1.to_bits(),
                    c[k].to_bits() == c1.to_bits()
                );
                assert!(s[k].to_bits() == s1.to_bits() || s1.is_nan());
            }
        }
    }

    #[test]
    fn signed_zeros_and_tiny_angles_are_exact() {
        assert_eq!(sin_cos1(0.0), (0.0, 1.0));
        assert!(sin_cos1(0.0).0.is_sign_positive());
        let (s, c) = sin_cos1(-0.0);
        assert!(s == 0.0 && s.is_sign_negative() && c == 1.0, "{s} {c}");
        for x in [1e-300, -1e-300, 5e-324, -5e-324, 1e-9] {
            let (s, c) = sin_cos4([x; 4]);
            let (ls, lc) = x.sin_cos();
            assert_eq!(
                (s[0].to_bits(), c[0].to_bits()),
                (ls.to_bits(), lc.to_bits())
            );
        }
    }

    /// The quadrant blend at the quadrant centres: sin and cos of k pi/2 for k = -8..=8 are
    /// 0 or +-1 to 1e-15, with the signs of each quadrant.
    #[test]
    fn quadrants_have_the_right_signs() {
        for k in -8i32..=8 {
            let (s, c) = sin_cos1(k as f64 * FRAC_PI_2);
            let (es, ec) =
                [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)][k.rem_euclid(4) as usize];
            assert!(
                (s - es).abs() < 1e-15 && (c - ec).abs() < 1e-15,
                "k = {k}: {s} {c}"
            );
            // mid-quadrant: both signs
            let (s, c) = sin_cos1((k as f64 + 0.5) * FRAC_PI_2);
            let q = k.rem_euclid(4);
            assert_eq!((s > 0.0, c > 0.0), (q < 2, q == 0 || q == 3), "k = {k}");
        }
    }

    /// The default build (SSE2 on x86_64) of `sin_cos4`, not inlined, to read in `objdump -d`.
    #[inline(never)]
    fn sin_cos4_default(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
        sin_cos4(x)
    }

    /// `sin_cos4` compiled for AVX2, not inlined, to read in `objdump -d`.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn sin_cos4_avx2(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
        sin_cos4(x)
    }

    /// SSE2 and AVX2 give bitwise the same results (no FMA, no reassociation).
    #[test]
    fn avx2_build_is_bitwise_the_default_build() {
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            let points = random(4, -1e4, 1e4, 100_000);
            for chunk in points.chunks_exact(4) {
                let x = [chunk[0], chunk[1], chunk[2], chunk[3]];
                let a = sin_cos4_default(x);
                // SAFETY: AVX2 was detected just above
                let b = unsafe { sin_cos4_avx2(x) };
                assert_eq!(a.0.map(f64::to_bits), b.0.map(f64::to_bits));
                assert_eq!(a.1.map(f64::to_bits), b.1.map(f64::to_bits));
            }
            return;
        }
        eprintln!("no AVX2 on this CPU: only the default build checked");
        let x = [0.1, 0.2, 0.3, 0.4];
        assert_eq!(sin_cos4_default(x), sin_cos4(x));
    }
}
