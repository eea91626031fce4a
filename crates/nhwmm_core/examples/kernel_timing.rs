//! Times case I and formation(N) on each kernel build, interleaved:
//! `cargo run --release -p nhwmm_core --example kernel_timing [N] [reps] [threads]`.

use nhwmm_core::lanes::KernelChoice;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::simulate;
use std::time::Instant;

fn main() -> Result<(), nhwmm_core::Error> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(256);
    let reps: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(5);
    let threads: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(1);
    let kernels = [KernelChoice::Scalar, KernelChoice::Sse2, KernelChoice::Avx2];
    let mut case1 = Scenario::paper_case1();
    case1.run.record_every = 100;
    let mut form = Scenario::formation(n)?;
    form.run.duration = (400.0 / n as f64).max(0.2);
    form.run.record_every = 1_000_000_000;
    form.run.threads = threads;
    for (name, s) in [("case1 every 100", &case1), ("formation", &form)] {
        let mut times = vec![Vec::new(); kernels.len()];
        for _ in 0..reps {
            for (k, kernel) in kernels.iter().enumerate() {
                let mut s = s.clone();
                s.run.kernel = *kernel;
                let start = Instant::now();
                let o = simulate(&s)?;
                times[k].push(start.elapsed().as_secs_f64() / o.steps as f64);
            }
        }
        for (k, kernel) in kernels.iter().enumerate() {
            times[k].sort_by(f64::total_cmp);
            let med = times[k][reps / 2];
            let agents = if name == "formation" { n } else { 2 };
            println!(
                "{name:16} {kernel:?}: {:.2} us/step, {:.3} us/agent-step",
                med * 1e6,
                med * 1e6 / agents as f64
            );
        }
    }
    Ok(())
}
