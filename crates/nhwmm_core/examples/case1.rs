//! Case study I of the paper from Rust: `cargo run --release -p nhwmm_core --example case1`.
//! An optional argument sets `record_every` (default 1, every step recorded):
//! `cargo run --release -p nhwmm_core --example case1 -- 100`. A second argument picks the
//! kernel build of the plant and the controllers (`auto`, which is `scalar` for two agents,
//! `scalar`, `sse2`, `avx2`): `... --example case1 -- 1 scalar`.

use nhwmm_core::lanes::KernelChoice;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::simulate;
use std::time::Instant;

fn main() -> Result<(), nhwmm_core::Error> {
    let mut scenario = Scenario::paper_case1();
    if let Some(every) = std::env::args().nth(1) {
        scenario.run.record_every = every.parse().map_err(|_| nhwmm_core::Error::Config {
            key: "record_every".into(),
            message: format!("expected a positive integer, got {every}"),
        })?;
    }
    if let Some(name) = std::env::args().nth(2) {
        scenario.run.kernel =
            KernelChoice::parse(&name).ok_or_else(|| nhwmm_core::Error::Config {
                key: "kernel".into(),
                message: format!(
                    "unknown kernel `{name}`; known: {}",
                    KernelChoice::NAMES.join(", ")
                ),
            })?;
    }
    let start = Instant::now();
    let outcome = simulate(&scenario)?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(e) = &outcome.error {
        eprintln!("stopped early: {e}");
    }
    let r = &outcome.record;
    let (t, pose, desired) = (
        r.get("t").unwrap(),
        r.get("payload_pose").unwrap(),
        r.get("payload_pose_desired").unwrap(),
    );
    let error = |k: usize| {
        let (p, d) = (
            &pose.data[3 * k..3 * k + 2],
            &desired.data[3 * k..3 * k + 2],
        );
        ((p[0] - d[0]).powi(2) + (p[1] - d[1]).powi(2)).sqrt()
    };
    println!(
        "{} steps of {} s in {:.1} ms ({:.0}x real time)",
        outcome.steps,
        scenario.run.dt,
        wall * 1e3,
        scenario.run.duration / wall
    );
    for ts in [0.0, 0.5, 1.0, 2.0, 4.0, 20.0] {
        if let Some(k) = t.data.iter().position(|x| *x >= ts - 1e-9) {
            println!("t = {ts:5.1} s   payload position error {:.3e} m", error(k));
        }
    }
    Ok(())
}
