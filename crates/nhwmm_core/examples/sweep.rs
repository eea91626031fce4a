//! A payload-mass sweep of case I through `simulate_many`, timed:
//! `cargo run --release -p nhwmm_core --example sweep [runs] [kernel] [record_every] [repeats]`.
//! With `kernel = auto` (the default) the runs go side by side into the lanes two by two;
//! `scalar` runs each alone on the scalar path, as `simulate_many` did before batches.

use nhwmm_core::lanes::KernelChoice;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::simulate_many;
use std::time::Instant;

fn main() -> Result<(), nhwmm_core::Error> {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(64);
    let kernel = KernelChoice::parse(args.get(2).map_or("auto", |s| s)).expect("a kernel name");
    let every: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(100);
    let repeats: usize = args.get(4).and_then(|a| a.parse().ok()).unwrap_or(3);
    let sweep: Vec<Scenario> = (0..runs)
        .map(|k| {
            let mut s = Scenario::paper_case1();
            s.payload.mass = 1.5 + k as f64 / runs as f64;
            s.run.record_every = every;
            s.run.kernel = kernel;
            s
        })
        .collect();
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let t0 = Instant::now();
        let out = simulate_many(&sweep)?;
        let dt = t0.elapsed().as_secs_f64();
        assert!(out
            .iter()
            .all(|o| o.as_ref().is_ok_and(|o| o.error.is_none())));
        best = best.min(dt);
    }
    let steps = sweep[0].steps() as f64;
    println!(
        "{runs} runs of case I, kernel {}, record_every {every}: best of {repeats} {:.3} s, {:.1} ms per run, {:.3} us per agent-step",
        kernel.name(),
        best,
        1e3 * best / runs as f64,
        1e6 * best / (runs as f64 * steps * 2.0)
    );
    Ok(())
}
