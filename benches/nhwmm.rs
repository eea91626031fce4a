//! `cargo bench`: single-agent model terms, one agent's controller, one forward-dynamics solve of
//! the collective (scalar path and SIMD lanes, N = 2 and 256), one closed-loop RK4 step for
//! N = 2 ... 4096 on the scalar path, on the lanes, and on the lanes with two threads, case I end
//! to end on both paths, and the four-lane sine/cosine against libm. Setup is kept out of the
//! timed part; the step bench prints a table of us per agent-step, the sincos bench one of ns per
//! four angles.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use nhwmm_core::lanes::sincos::sin_cos4;
use nhwmm_core::lanes::{Kernel, KernelChoice};
use nhwmm_core::math::{Nu, Vec2, Q};
use nhwmm_core::model::{bias_forces, mass_matrix, reduced_terms, WmmParams};
use nhwmm_core::plant::{PlantView, Workspace};
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{simulate, Simulation};
use std::hint::black_box;
use std::time::{Duration, Instant};

const AGENTS: [usize; 7] = [2, 8, 32, 128, 256, 1024, 4096];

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

/// The kernel builds compared: the scalar reference path and the lanes this CPU runs fastest.
fn kernels() -> [(&'static str, Kernel); 2] {
    // the lanes "auto" takes for a large collective
    let fast = KernelChoice::Auto.resolve(usize::MAX).unwrap();
    [("scalar", Kernel::Scalar), (fast.name(), fast)]
}

fn forward(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant/forward dynamics (accelerations + grasp forces)");
    for n in [2usize, 256] {
        let setup = Scenario::formation(n).unwrap().build().unwrap();
        let col = setup.collective.clone();
        let x = setup.x0.clone();
        let tau = vec![Nu::new(0.1, 0.2, -0.1, 0.05); col.len()];
        let mut xd = vec![0.0; col.state_len()];
        g.throughput(Throughput::Elements(n as u64));
        for (name, kernel) in kernels() {
            let mut ws = Workspace::for_kernel(&col, kernel);
            g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| {
                    col.forward_dynamics(black_box(&x), black_box(&tau), &mut ws, &mut xd)
                        .unwrap()
                })
            });
        }
    }
    g.finish();
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500))
        .sample_size(20);
    let mut table = Vec::new();
    let variants = [
        ("scalar", KernelChoice::Scalar, 1),
        ("SIMD", KernelChoice::Auto, 1),
        ("SIMD, 2 threads", KernelChoice::Auto, 2),
    ];
    for n in AGENTS {
        g.throughput(Throughput::Elements(n as u64));
        let mut row = Vec::new();
        for (name, kernel, threads) in variants {
            let mut s = Scenario::formation(n).unwrap();
            s.run.kernel = kernel;
            s.run.threads = threads;
            let setup = s.build().unwrap();
            let mut sim = Simulation::new(setup.clone()).unwrap();
            g.bench_with_input(
                BenchmarkId::new(format!("closed-loop RK4 step, {name}"), n),
                &n,
                |b, _| b.iter(|| sim.step().unwrap()),
            );
            // a plain timing for the summary table
            let mut sim = Simulation::new(setup).unwrap();
            let steps = (20_000 / n).max(20);
            let t0 = Instant::now();
            for _ in 0..steps {
                sim.step().unwrap();
            }
            row.push(t0.elapsed().as_secs_f64() / steps as f64);
        }
        table.push((n, row));
    }
    g.finish();
    print!("\n{:>6}", "N");
    for (name, _, _) in variants {
        print!(" {:>24}", format!("{name}: us/agent-step"));
    }
    println!();
    for (n, row) in &table {
        print!("{n:>6}");
        for s in row {
            print!(" {:>24.3}", s * 1e6 / *n as f64);
        }
        println!();
    }
    for (v, (name, _, _)) in variants.iter().enumerate() {
        let (lx, ly): (Vec<f64>, Vec<f64>) = table
            .iter()
            .filter(|(n, _)| *n >= 256)
            .map(|(n, row)| ((*n as f64).ln(), row[v].ln()))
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
        println!("{name}: fitted exponent of time per step in N (N >= 256): {k:.3}");
    }
    println!();
}

fn case1(c: &mut Criterion) {
    let mut g = c.benchmark_group("case I end to end (20 s, 20000 steps)");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for (every, kernel) in [
        (1usize, KernelChoice::Scalar),
        (100, KernelChoice::Scalar),
        (1, KernelChoice::Auto),
        (100, KernelChoice::Auto),
    ] {
        let mut s = Scenario::paper_case1();
        s.run.record_every = every;
        s.run.kernel = kernel;
        let id = format!("kernel {}, record_every", kernel.name());
        g.bench_with_input(BenchmarkId::new(id, every), &s, |b, s| {
            b.iter_batched(
                || s.clone(),
                |s| simulate(&s).unwrap(),
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

/// One batch of the sincos bench: this many calls of four angles.
const SINCOS_CALLS: usize = 256;

type SinCos4 = ([f64; 4], [f64; 4]);
/// One way to fill a batch's sines and cosines.
type SinCosBatch = fn(&[[f64; 4]], &mut [SinCos4]);

fn sincos_libm(x: &[[f64; 4]], out: &mut [SinCos4]) {
    for (o, a) in out.iter_mut().zip(x) {
        let r = a.map(f64::sin_cos);
        *o = (r.map(|v| v.0), r.map(|v| v.1));
    }
}

fn sincos_lanes(x: &[[f64; 4]], out: &mut [SinCos4]) {
    for (o, a) in out.iter_mut().zip(x) {
        *o = sin_cos4(*a);
    }
}

/// The same loop compiled for AVX2, as a dispatched kernel would be.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sincos_lanes_avx2(x: &[[f64; 4]], out: &mut [SinCos4]) {
    for (o, a) in out.iter_mut().zip(x) {
        *o = sin_cos4(*a);
    }
}

/// sin and cos of 1024 seeded angles in [-pi, pi] (256 calls of four): `f64::sin_cos` four
/// times per call, `sin_cos4` in the default build (SSE2 on x86_64), and `sin_cos4` compiled
/// for AVX2 where the CPU has it. Prints the median and the fastest ns per four angles of 31
/// plain timings (on a shared machine the fastest is the least disturbed).
fn sincos(c: &mut Criterion) {
    let mut state = 15u64;
    let mut uniform = || {
        // SplitMix64
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        let u = ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64;
        std::f64::consts::PI * (2.0 * u - 1.0)
    };
    let x: Vec<[f64; 4]> = (0..SINCOS_CALLS)
        .map(|_| [uniform(), uniform(), uniform(), uniform()])
        .collect();
    let mut out = vec![([0.0; 4], [0.0; 4]); SINCOS_CALLS];
    let mut kernels: Vec<(&str, SinCosBatch)> = vec![
        ("4 x f64::sin_cos", sincos_libm),
        ("sin_cos4, default build", sincos_lanes),
    ];
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 was detected just above
        kernels.push(("sin_cos4, AVX2", |x, out| unsafe {
            sincos_lanes_avx2(x, out)
        }));
    }
    let mut g = c.benchmark_group("sincos");
    g.throughput(Throughput::Elements(4 * SINCOS_CALLS as u64));
    let mut table = Vec::new();
    for (name, f) in kernels {
        g.bench_function(name, |b| b.iter(|| f(black_box(&x), &mut out)));
        black_box(&out);
        // a plain timing for the summary table
        let mut ns: Vec<f64> = (0..31)
            .map(|_| {
                let t0 = Instant::now();
                for _ in 0..200 {
                    f(black_box(&x), &mut out);
                }
                t0.elapsed().as_secs_f64() * 1e9 / (200 * SINCOS_CALLS) as f64
            })
            .collect();
        black_box(&out);
        ns.sort_by(f64::total_cmp);
        table.push((name, ns[ns.len() / 2], ns[0]));
    }
    g.finish();
    println!(
        "\n{:<26} {:>24} {:>24}",
        "sin and cos", "ns / four angles, median", "fastest"
    );
    for (name, median, fastest) in &table {
        println!("{name:<26} {median:>24.2} {fastest:>24.2}");
    }
    println!();
}

criterion_group!(
    benches,
    model_terms,
    controller,
    forward,
    step,
    case1,
    sincos
);
criterion_main!(benches);
