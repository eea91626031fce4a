//! The kernel builds against each other: the SIMD lanes (`kernel = "sse2"`, `"avx2"`) agree with
//! the scalar reference path to `max|a - b| <= 1e-12 max|b|` in every recorded array over a whole
//! case I run and over formation(64); the two lane builds are bitwise equal to each other (no
//! fused multiply-add anywhere); repeat runs are bitwise equal.

use nhwmm_core::lanes::{avx2_available, KernelChoice};
use nhwmm_core::record::Record;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::simulate;

fn run(mut s: Scenario, kernel: KernelChoice) -> Record {
    s.run.kernel = kernel;
    let o = simulate(&s).expect("the scenario runs");
    assert!(o.error.is_none(), "{kernel:?} stopped early: {:?}", o.error);
    o.record
}

/// Per signal: `max|a - b| / max|b|` (0 for a signal that is 0 in both).
fn relative_differences(a: &Record, b: &Record) -> Vec<(String, f64)> {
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
            (x.name.clone(), rel)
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
        .cloned()
        .fold((String::new(), 0.0), |w, d| if d.1 > w.1 { d } else { w });
    eprintln!(
        "{name}: largest relative difference sse2 vs scalar {:e} ({})",
        worst.1, worst.0
    );
    for (signal, rel) in &diffs {
        assert!(*rel <= 1e-12, "{name} {signal}: sse2 vs scalar {rel:e}");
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
