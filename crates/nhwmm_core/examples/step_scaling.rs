//! The stepping's cost per agent-step against N, setup excluded, for the fitted exponent:
//! `cargo run --release -p nhwmm_core --example step_scaling [reps] [threads] [N...]`.
//!
//! For each N (default 256 1024 4096 10000) and kernel (scalar, avx2), interleaved, `reps`
//! times (default 5): a formation(N) simulation built untimed, 5 untimed steps, then about
//! 1,000,000 agent-steps timed (`NHWMM_AGENT_STEPS` sets another count), once for the whole loop (`Simulation::step`) and once for the
//! closed-chain plant alone at the initial state with fixed torques (`begin`, `advance`,
//! `sample_sensors`: what a step asks of the plant). Prints medians and the least-squares
//! exponent k of log(us per step) = a + k log N. With one thread the time is the thread's time
//! on a CPU (`/proc/thread-self/schedstat`), so that waits for a shared machine's cores do not
//! count; with more, the wall clock.

use nhwmm_core::lanes::KernelChoice;
use nhwmm_core::math::Nu;
use nhwmm_core::plant::{ClosedChain, Plant};
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::Simulation;
use std::time::Instant;

/// Time, s: this thread's time on a CPU (`/proc/thread-self/schedstat`, Linux; immune to the
/// waits of a shared machine) with one thread, else the wall clock.
struct Clock {
    cpu: bool,
    wall: Instant,
}

fn on_cpu() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

impl Clock {
    fn now(&self) -> f64 {
        match (self.cpu, on_cpu()) {
            (true, Some(t)) => t,
            _ => self.wall.elapsed().as_secs_f64(),
        }
    }
}

fn fit(ns: &[usize], us_agent: &[f64]) -> f64 {
    let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
    let ys: Vec<f64> = ns
        .iter()
        .zip(us_agent)
        .map(|(&n, u)| (u * n as f64).ln())
        .collect();
    let (mx, my) = (
        xs.iter().sum::<f64>() / xs.len() as f64,
        ys.iter().sum::<f64>() / ys.len() as f64,
    );
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

fn main() -> Result<(), nhwmm_core::Error> {
    let args: Vec<String> = std::env::args().collect();
    let reps: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(5);
    let threads: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(1);
    let mut ns: Vec<usize> = args[3.min(args.len())..]
        .iter()
        .filter_map(|a| a.parse().ok())
        .collect();
    if ns.is_empty() {
        ns = vec![256, 1024, 4096, 10000];
    }
    // NHWMM_KERNELS=scalar or avx2: that one only
    let agent_steps: usize = std::env::var("NHWMM_AGENT_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let clock = Clock {
        cpu: threads == 1,
        wall: Instant::now(),
    };
    let kernels: Vec<KernelChoice> = match std::env::var("NHWMM_KERNELS") {
        Ok(k) => vec![KernelChoice::parse(&k).expect("a kernel name")],
        Err(_) => vec![KernelChoice::Scalar, KernelChoice::Avx2],
    };
    // [kernel][n][rep]: (whole step, plant alone), us per agent-step
    let mut times = vec![vec![Vec::new(); ns.len()]; kernels.len()];
    for _ in 0..reps {
        for (ni, &n) in ns.iter().enumerate() {
            let steps = (agent_steps / n).max(20);
            for (k, kernel) in kernels.iter().enumerate() {
                let mut s = Scenario::formation(n)?;
                s.run.record_every = 1_000_000_000;
                s.run.kernel = *kernel;
                s.run.threads = threads;
                let setup = s.build()?;
                let (c, x0) = (setup.collective.clone(), setup.x0.clone());
                let mut sim = Simulation::new(setup)?;
                for _ in 0..5 {
                    sim.step()?;
                }
                let t0 = clock.now();
                for _ in 0..steps {
                    sim.step()?;
                }
                let whole = (clock.now() - t0) * 1e6 / (steps * n) as f64;
                drop(sim);
                let mut plant = ClosedChain::with_kernel(c, x0, kernel.resolve(n)?)?;
                if threads > 1 {
                    plant.set_workers(Some(std::sync::Arc::new(
                        nhwmm_core::parallel::Workers::new(threads)?,
                    )));
                }
                let tau = vec![Nu::new(0.01, -0.01, 0.02, 0.0); n];
                let dt = s.run.dt;
                let t0 = clock.now();
                for i in 0..steps {
                    let t = i as f64 * dt;
                    plant.begin(t, dt, &tau)?;
                    plant.advance(t, dt, &tau)?;
                    plant.sample_sensors(&tau)?;
                }
                let alone = (clock.now() - t0) * 1e6 / (steps * n) as f64;
                times[k][ni].push((whole, alone));
            }
        }
    }
    println!(
        "us per agent-step ({}), median of {reps}, {threads} thread(s): whole step | plant alone",
        if clock.cpu { "time on the CPU" } else { "wall" }
    );
    for (k, kernel) in kernels.iter().enumerate() {
        let mut whole_m = Vec::new();
        let mut alone_m = Vec::new();
        for (ni, &n) in ns.iter().enumerate() {
            let mut w: Vec<f64> = times[k][ni].iter().map(|t| t.0).collect();
            let mut a: Vec<f64> = times[k][ni].iter().map(|t| t.1).collect();
            w.sort_by(f64::total_cmp);
            a.sort_by(f64::total_cmp);
            let (wm, am) = (w[reps / 2], a[reps / 2]);
            println!(
                "{kernel:?} N = {n:6}: {wm:.3} | {am:.3}   (min {:.3} | {:.3})",
                w[0], a[0]
            );
            whole_m.push(wm);
            alone_m.push(am);
        }
        if ns.len() > 1 {
            println!(
                "{kernel:?} exponent: whole {:.3}, plant {:.3}",
                fit(&ns, &whole_m),
                fit(&ns, &alone_m)
            );
        }
    }
    Ok(())
}
