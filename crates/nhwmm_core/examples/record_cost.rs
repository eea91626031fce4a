//! What recording every step costs on case I, in wall time:
//! `cargo run --release -p nhwmm_core --example record_cost -- [rounds]` (default 15).
//!
//! Each round runs case I twice in this process, `record_every = 100` then `record_every = 1`,
//! so that a shared machine's drift hits both alike. The time of a run is its stepping and
//! recording (setup excluded; reserving the record included). Prints each setting's median and
//! best time and the median over the rounds of the ratio of the two.

use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{Simulation, Unmonitored};
use std::time::Instant;

/// Wall time (s) of one case I run recording every `every`-th step.
fn run(every: usize) -> f64 {
    let mut s = Scenario::paper_case1();
    s.run.record_every = every;
    let mut sim = Simulation::new(s.build().expect("case I builds")).expect("case I starts");
    let start = Instant::now();
    let mut rec = sim.recording().expect("case I's record fits");
    let steps = sim.settings.steps();
    sim.run_to(&mut rec, steps, &mut Unmonitored)
        .expect("case I runs to its end");
    let wall = start.elapsed().as_secs_f64();
    assert!(sim.finished());
    std::hint::black_box(rec.into_record());
    wall
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .map_or(15, |a| a.parse().expect("rounds: a positive integer"));
    run(100); // warm-up
    let (mut sparse, mut every) = (Vec::new(), Vec::new());
    for _ in 0..rounds.max(1) {
        sparse.push(run(100));
        every.push(run(1));
    }
    let best = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let ratio = median(every.iter().zip(&sparse).map(|(a, b)| a / b).collect());
    println!("case I, {} interleaved rounds", sparse.len());
    println!("{:<20} {:>10} {:>10}", "", "median ms", "best ms");
    for (name, v) in [
        ("record_every = 100", &sparse),
        ("record_every = 1", &every),
    ] {
        println!(
            "{name:<20} {:>10.1} {:>10.1}",
            median(v.clone()) * 1e3,
            best(v) * 1e3
        );
    }
    println!("median ratio of record_every = 1 to 100: {ratio:.3}");
}
