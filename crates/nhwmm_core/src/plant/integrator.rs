//! The classical fourth-order Runge-Kutta method, with its Butcher tableau as named constants,
//! over a flat state slice. Buffers are allocated once; a step allocates nothing.

use crate::error::Result;

/// Nodes c of the classical RK4 tableau.
pub const RK4_C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
/// Weights b of the classical RK4 tableau.
pub const RK4_B: [f64; 4] = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];
/// The (sub-diagonal) coupling a_{i,i-1} of the classical RK4 tableau; all other a_ij are 0.
pub const RK4_A: [f64; 3] = [0.5, 0.5, 1.0];

/// Scratch of an RK4 integrator for states of a fixed length: the current stage's derivative,
/// the weighted sum of the derivatives so far and the stage state. Three state-sized buffers,
/// not five (each `k_i` is folded into the sum once the next stage state is formed), so that a
/// large collective's step touches less memory; the sum is formed in the order of the update
/// `h (b1 k1 + b2 k2 + b3 k3 + b4 k4)` (left to right), so the results are the same bits.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k: Vec<f64>,
    sum: Vec<f64>,
    stage: Vec<f64>,
}

impl Rk4 {
    /// Buffers for states of length `n`.
    pub fn new(n: usize) -> Self {
        Rk4 {
            k: vec![0.0; n],
            sum: vec![0.0; n],
            stage: vec![0.0; n],
        }
    }

    /// The state length.
    pub fn len(&self) -> usize {
        self.stage.len()
    }

    /// Whether the state is empty.
    pub fn is_empty(&self) -> bool {
        self.stage.is_empty()
    }

    /// Advances `x` from `t` to `t + h` for `xdot = f(t, x)`; `f(t, x, xdot)` writes into `xdot`.
    /// On an error from `f`, `x` is left unchanged.
    pub fn step<F>(&mut self, x: &mut [f64], t: f64, h: f64, mut f: F) -> Result<()>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<()>,
    {
        self.begin(x, t, h, &mut f)?;
        self.finish(x, t, h, f)
    }

    /// The first stage alone: `k1 = f(t, x)`. Lets a caller observe what `f` computed at the
    /// step's start (constraint forces, say) before [`finish`](Self::finish).
    pub fn begin<F>(&mut self, x: &[f64], t: f64, h: f64, mut f: F) -> Result<()>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<()>,
    {
        debug_assert_eq!(x.len(), self.stage.len());
        f(t + RK4_C[0] * h, x, &mut self.k)
    }

    /// Stages 2-4 and the update, after [`begin`](Self::begin) on the same `x`, `t`, `h`.
    pub fn finish<F>(&mut self, x: &mut [f64], t: f64, h: f64, mut f: F) -> Result<()>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<()>,
    {
        let Rk4 { k, sum, stage } = self;
        // k holds k1: stage 2's state, and the sum b1 k1
        for (((s, acc), xi), ki) in stage
            .iter_mut()
            .zip(sum.iter_mut())
            .zip(x.iter())
            .zip(k.iter())
        {
            *s = xi + RK4_A[0] * h * ki;
            *acc = RK4_B[0] * ki;
        }
        for stage_i in 1..3 {
            f(t + RK4_C[stage_i] * h, stage, k)?;
            for (((s, acc), xi), ki) in stage
                .iter_mut()
                .zip(sum.iter_mut())
                .zip(x.iter())
                .zip(k.iter())
            {
                *s = xi + RK4_A[stage_i] * h * ki;
                *acc += RK4_B[stage_i] * ki;
            }
        }
        f(t + RK4_C[3] * h, stage, k)?;
        for ((xi, acc), ki) in x.iter_mut().zip(sum.iter()).zip(k.iter()) {
            *xi += h * (acc + RK4_B[3] * ki);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fourth_order_on_harmonic_oscillator() {
        // x'' = -x: the error at t = 1 must shrink ~16x when h halves.
        let err = |h: f64| {
            let mut rk = Rk4::new(2);
            let mut x = [1.0, 0.0];
            let n = (1.0 / h).round() as usize;
            for i in 0..n {
                rk.step(&mut x, i as f64 * h, h, |_, s, d| {
                    d[0] = s[1];
                    d[1] = -s[0];
                    Ok(())
                })
                .unwrap();
            }
            (x[0] - 1f64.cos()).abs()
        };
        let ratio = err(0.02) / err(0.01);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }
}
