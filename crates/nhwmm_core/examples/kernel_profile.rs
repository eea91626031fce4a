//! One formation(N) run on one kernel, for a profiler:
//! `cargo run --release -p nhwmm_core --example kernel_profile N scalar|sse2|avx2 [duration]`.

use nhwmm_core::lanes::KernelChoice;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::simulate;

fn main() -> Result<(), nhwmm_core::Error> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(256);
    let kernel = KernelChoice::parse(args.get(2).map_or("auto", |s| s)).expect("a kernel name");
    let duration: f64 = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(1.0);
    let mut s = Scenario::formation(n)?;
    s.run.duration = duration;
    s.run.record_every = 1_000_000_000;
    s.run.kernel = kernel;
    s.run.threads = std::env::var("NHWMM_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(1);
    let o = simulate(&s)?;
    println!("{} steps", o.steps);
    Ok(())
}
