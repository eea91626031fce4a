//! Four-lane `f64` kernels: plain `[f64; 4]` arithmetic that LLVM vectorizes to SSE2 or AVX2.

pub mod sincos;
