//! The kernel builds against each other: the SIMD lanes (`kernel = "sse2"`, `"avx2"`) agree with
//! the scalar reference path to `max|a - b| <= 1e-12 max|b|` in every recorded array over a whole
//! case I run and over formation(64) (measured: 1.3e-14 on case I, 4.8e-14 on formation(64)),
//! but one: `closure_residual`, the loop-closure residual, is rounding noise of the closure
//! itself (~1e-13 m in both paths), so two paths that round differently differ by a fair part
//! of its own size (1.2e-2 and 8.8e-3 of its largest value, measured); it is held to an absolute
//! bound instead (measured 8.9e-16 m and 1.3e-15 m; the bound is 2e-14 m). The two lane builds are bitwise
//! equal to each other (no fused multiply-add anywhere); repeat runs are bitwise equal; a run is
//! bitwise the same with any number of threads (`threads`).

use nhwmm_core::lanes::{avx2_available, Kernel, KernelChoice};
use nhwmm_core::record::Record;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{simulate, Simulation};

fn run(mut s: Scenario, kernel: KernelChoice) -> Record {
    s.run.kernel = kernel;
    let o = simulate(&s).expect("the scenario runs");
    assert!(o.error.is_none(), "{kernel:?} stopped early: {:?}", o.error);
    o.record
}

/// Per signal: `max|a - b| / max|b|` (0 for a signal that is 0 in both) and `max|a - b|`.
fn relative_differences(a: &Record, b: &Record) -> Vec<(String, f64, f64)> {
    assert_eq!(a.signals.len(), b.signals.len());
    a.signals
        .iter()
        .zip(&b.signals)
        .map(|(x, y)| {
            assert_eq!(x.name, y.name);
            assert_eq!(x.data.len(), y.data.len(), "{}", x.name);
            let scale = y.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let diff = x
                .data
                .iter()
                .zip(&y.data)
                .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
            let rel = if diff == 0.0 { 0.0 } else { diff / scale };
            (x.name.clone(), rel, diff)
        })
        .collect()
}

fn bitwise_equal(a: &Record, b: &Record) -> bool {
    a.signals.iter().zip(&b.signals).all(|(x, y)| {
        x.name == y.name
            && x.data.len() == y.data.len()
            && x.data
                .iter()
                .zip(&y.data)
                .all(|(p, q)| p.to_bits() == q.to_bits())
    })
}

fn lanes_match_the_scalar_path(name: &str, s: Scenario) {
    let scalar = run(s.clone(), KernelChoice::Scalar);
    let sse2 = run(s.clone(), KernelChoice::Sse2);
    let diffs = relative_differences(&sse2, &scalar);
    let worst = diffs
        .iter()
        .filter(|d| d.0 != "closure_residual")
        .cloned()
        .fold(
            (String::new(), 0.0, 0.0),
            |w, d| if d.1 > w.1 { d } else { w },
        );
    eprintln!(
        "{name}: largest relative difference sse2 vs scalar {:e} ({})",
        worst.1, worst.0
    );
    for (signal, rel, abs) in &diffs {
        if signal == "closure_residual" {
            // measured: see the module comment
            eprintln!("{name}: closure_residual differs by {abs:e} m ({rel:e} of its largest)");
            assert!(
                *abs <= 2e-14,
                "{name} closure_residual: sse2 vs scalar {abs:e} m"
            );
        } else {
            assert!(*rel <= 1e-12, "{name} {signal}: sse2 vs scalar {rel:e}");
        }
    }
    if avx2_available() {
        let avx2 = run(s.clone(), KernelChoice::Avx2);
        assert!(
            bitwise_equal(&avx2, &sse2),
            "{name}: avx2 and sse2 lanes differ"
        );
    }
    assert!(
        bitwise_equal(&run(s, KernelChoice::Sse2), &sse2),
        "{name}: repeat differs"
    );
}

#[test]
fn case1_on_the_lanes_matches_the_scalar_path() {
    lanes_match_the_scalar_path("case1", Scenario::paper_case1());
}

#[test]
fn formation64_on_the_lanes_matches_the_scalar_path() {
    let mut s = Scenario::formation(64).expect("formation(64)");
    s.run.duration = 2.0;
    lanes_match_the_scalar_path("formation64", s);
}

#[test]
fn any_thread_count_gives_bitwise_the_same_run() {
    for kernel in [KernelChoice::Scalar, KernelChoice::Sse2, KernelChoice::Auto] {
        let mut s = Scenario::formation(64).expect("formation(64)");
        s.run.duration = 0.5;
        s.run.kernel = kernel;
        let one = run(s.clone(), kernel);
        for threads in [2, 3, 7] {
            let mut t = s.clone();
            t.run.threads = threads;
            assert!(
                bitwise_equal(&run(t, kernel), &one),
                "{kernel:?}: threads = {threads} differs from threads = 1"
            );
        }
    }
}

#[test]
fn auto_takes_the_scalar_path_for_two_agents_and_the_lanes_from_three() {
    // with two agents a chunk of four lanes has two idle ones: the lanes cost more there
    assert_eq!(KernelChoice::Auto.resolve(2).unwrap(), Kernel::Scalar);
    let lanes = KernelChoice::Auto.resolve(3).unwrap();
    assert_ne!(lanes, Kernel::Scalar);
    assert_eq!(KernelChoice::Sse2.resolve(2).unwrap(), Kernel::Lanes);
    let case1 = Simulation::new(Scenario::paper_case1().build().unwrap()).unwrap();
    assert_eq!(case1.controllers.kernel, Kernel::Scalar);
    let three = Simulation::new(Scenario::formation(3).unwrap().build().unwrap()).unwrap();
    assert_eq!(three.controllers.kernel, lanes);
}
