//! Helpers for the unit tests: a seeded generator and random states.

use crate::math::{Nu, Q};

/// SplitMix64: small, seeded, reproducible.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn q(&mut self) -> Q {
        let pi = std::f64::consts::PI;
        Q::from_fn(|i, _| {
            if i < 2 {
                self.uniform(-2.0, 2.0)
            } else {
                self.uniform(-pi, pi)
            }
        })
    }
    pub fn nu(&mut self) -> Nu {
        Nu::from_fn(|_, _| self.uniform(-3.0, 3.0))
    }
    pub fn qdot(&mut self) -> Q {
        Q::from_fn(|_, _| self.uniform(-2.0, 2.0))
    }
}
