//! Times the closed chain's two halves alone on each kernel build:
//! `cargo run --release -p nhwmm_core --example prepare_timing [N]`.

use nhwmm_core::lanes::Kernel;
use nhwmm_core::math::Nu;
use nhwmm_core::plant::Workspace;
use nhwmm_core::scenario::Scenario;
use std::time::Instant;

fn main() -> Result<(), nhwmm_core::Error> {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(256);
    let setup = Scenario::formation(n)?.build()?;
    let c = &setup.collective;
    let x = &setup.x0;
    let tau = vec![Nu::new(0.1, 0.2, 0.3, 0.4); n];
    let mut xd = vec![0.0; x.len()];
    for kernel in [
        Kernel::Scalar,
        Kernel::Lanes,
        Kernel::LanesAvx2,
        Kernel::Scalar,
    ] {
        let mut ws = Workspace::for_kernel(c, kernel);
        let reps = (200_000 / n).max(10);
        let t0 = Instant::now();
        for _ in 0..reps {
            c.prepare(x, &mut ws)?;
        }
        let prep = t0.elapsed().as_secs_f64() / (reps * n) as f64;
        let t0 = Instant::now();
        for _ in 0..reps {
            c.finish(x, &tau, &mut ws, Some(&mut xd))?;
        }
        let fin = t0.elapsed().as_secs_f64() / (reps * n) as f64;
        println!(
            "{kernel:?}: prepare {:.1} ns/agent, finish {:.1} ns/agent",
            prep * 1e9,
            fin * 1e9
        );
    }
    Ok(())
}
