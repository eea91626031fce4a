//! `cargo bench`: single-agent model terms, one agent's controller, one forward-dynamics solve of
//! the collective, one closed-loop RK4 step for N = 2 ... 1024, and case I end to end.
//! Setup is kept out of the timed part; the step bench prints a table of us per agent-step.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use nhwmm_core::math::{Nu, Vec2, Q};
use nhwmm_core::model::{bias_forces, mass_matrix, reduced_terms, WmmParams};
use nhwmm_core::plant::{Plant, Workspace};
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{simulate, Simulation};
use std::hint::black_box;
use std::time::{Duration, Instant};

const AGENTS: [usize; 6] = [2, 8, 32, 128, 512, 1024];

fn model_terms(c: &mut Criterion) {
    let p = WmmParams::default();
    let q = Q::from_column_slice(&[0.1, -0.2, 0.3, 1.0, 2.0, -0.6, 1.1]);
    let nu = Nu::new(0.5, -0.3, 0.2, -0.4);
    let mut g = c.benchmark_group("model");
    g.bench_function("reduced_terms (M~, h~, J, Jdot nu, P_a)", |b| {
        b.iter(|| reduced_terms(&p, black_box(&q), black_box(&nu)))
    });
    let qd = nhwmm_core::model::null_space_basis(&p, &q) * nu;
    g.bench_function("mass_matrix + bias_forces (7 coordinates)", |b| {
        b.iter(|| {
            (
                mass_matrix(&p, black_box(&q)),
                bias_forces(&p, black_box(&q), black_box(&qd)),
            )
        })
    });
    g.finish();
}

fn controller(c: &mut Criterion) {
    let setup = Scenario::paper_case1().build().unwrap();
    let sim = Simulation::new(setup).unwrap();
    let s = sim
        .plant
        .collective
        .sensors(sim.plant.state(), 0, Vec2::new(0.5, -1.0));
    let mut agent = sim.controllers.agents[0].clone();
    c.bench_function("controller/one agent (eq. 8 share + eqs. 14-19)", |b| {
        b.iter(|| agent.control(black_box(1.0), black_box(&s)).unwrap())
    });
}

fn forward(c: &mut Criterion) {
    let setup = Scenario::paper_case1().build().unwrap();
    let col = setup.collective.clone();
    let x = setup.x0.clone();
    let tau = vec![Nu::new(0.1, 0.2, -0.1, 0.05); col.len()];
    let mut ws = Workspace::new(col.len());
    let mut xd = vec![0.0; col.state_len()];
    c.bench_function(
        "plant/forward dynamics, N = 2 (accelerations + grasp forces)",
        |b| {
            b.iter(|| {
                col.forward_dynamics(black_box(&x), black_box(&tau), &mut ws, &mut xd)
                    .unwrap()
            })
        },
    );
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500))
        .sample_size(20);
    let mut table = Vec::new();
    for n in AGENTS {
        let setup = Scenario::formation(n).unwrap().build().unwrap();
        g.throughput(Throughput::Elements(n as u64));
        let mut sim = Simulation::new(setup.clone()).unwrap();
        g.bench_with_input(BenchmarkId::new("closed-loop RK4 step", n), &n, |b, _| {
            b.iter(|| sim.step().unwrap())
        });
        // a plain timing for the summary table
        let mut sim = Simulation::new(setup).unwrap();
        let steps = (20_000 / n).max(20);
        let t0 = Instant::now();
        for _ in 0..steps {
            sim.step().unwrap();
        }
        let per_step = t0.elapsed().as_secs_f64() / steps as f64;
        table.push((n, per_step));
    }
    g.finish();
    println!(
        "\n{:>6} {:>14} {:>18} {:>14}",
        "N", "us / step", "us / agent-step", "x real time"
    );
    for (n, s) in &table {
        println!(
            "{n:>6} {:>14.2} {:>18.3} {:>14.1}",
            s * 1e6,
            s * 1e6 / *n as f64,
            1e-3 / s
        );
    }
    let (lx, ly): (Vec<f64>, Vec<f64>) = table
        .iter()
        .map(|(n, s)| ((*n as f64).ln(), s.ln()))
        .unzip();
    let (mx, my) = (
        lx.iter().sum::<f64>() / lx.len() as f64,
        ly.iter().sum::<f64>() / ly.len() as f64,
    );
    let k = lx
        .iter()
        .zip(&ly)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / lx.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    println!("fitted exponent of time per step in N: {k:.3}\n");
}

fn case1(c: &mut Criterion) {
    let mut g = c.benchmark_group("case I end to end (20 s, 20000 steps)");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for every in [1usize, 100] {
        let mut s = Scenario::paper_case1();
        s.run.record_every = every;
        g.bench_with_input(BenchmarkId::new("record_every", every), &s, |b, s| {
            b.iter_batched(
                || s.clone(),
                |s| simulate(&s).unwrap(),
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, model_terms, controller, forward, step, case1);
criterion_main!(benches);
