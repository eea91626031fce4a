//! Batches of runs side by side in the lanes ([`super::batch`]): each run is bitwise the run
//! alone on the batch's kernel build, through divergences, stops and repacking.

use super::batch::runs_per_batch;
use super::{simulate, simulate_many, simulate_many_until, Outcome};
use crate::error::Error;
use crate::lanes::{Kernel, KernelChoice};
use crate::scenario::Scenario;
use std::sync::atomic::AtomicBool;

/// `s` alone on `kernel`.
fn alone(s: &Scenario, kernel: Kernel) -> Outcome {
    let mut s = s.clone();
    s.run.kernel = kernel.into();
    simulate(&s).unwrap()
}

/// Same steps, same error, and every recorded value the same bits.
fn assert_bitwise(a: &Outcome, b: &Outcome, what: &str) {
    assert_eq!(a.steps, b.steps, "{what}: steps");
    assert_eq!(a.error, b.error, "{what}: error");
    assert_eq!(a.record.signals.len(), b.record.signals.len(), "{what}");
    for (x, y) in a.record.signals.iter().zip(&b.record.signals) {
        assert_eq!(x.name, y.name, "{what}");
        assert!(
            x.data.len() == y.data.len()
                && x.data
                    .iter()
                    .zip(&y.data)
                    .all(|(u, v)| u.to_bits() == v.to_bits()),
            "{what}: {} differs",
            x.name
        );
    }
}

#[test]
fn runs_per_batch_fills_whole_chunks_of_four_lanes() {
    assert_eq!(
        [2, 3, 4, 5, 6, 7, 8].map(runs_per_batch),
        [2, 4, 1, 4, 2, 4, 1]
    );
}

#[test]
fn batched_runs_are_bitwise_each_run_alone_on_the_batch_kernel() {
    // the paper's two cases side by side (one batch), a third case I recorded every 7th step
    // (a batch of one at the end runs alone, on auto's scalar path), and four three-agent
    // formations (one batch: 12 agents in 3 chunks, two collectives straddling chunks)
    let mut case1 = Scenario::paper_case1();
    case1.run.duration = 0.6;
    let mut case2 = Scenario::paper_case2();
    case2.run.duration = 0.6;
    let mut sevens = case1.clone();
    sevens.run.record_every = 7;
    let mut three = Vec::new();
    for k in 0..4 {
        let mut s = Scenario::formation(3).unwrap();
        s.run.duration = 0.3;
        s.run.record_every = 1 + k;
        s.payload.mass *= 1.0 + 0.1 * k as f64;
        three.push(s);
    }
    let mut all = vec![case1.clone(), three[0].clone(), case2.clone()];
    all.extend(three[1..].iter().cloned());
    all.push(sevens.clone());
    let out = simulate_many(&all).unwrap();
    let lanes = KernelChoice::Auto.resolve(4).unwrap();
    assert_ne!(lanes, Kernel::Scalar);
    for (i, (s, o)) in all.iter().zip(&out).enumerate() {
        let o = o.as_ref().unwrap();
        assert!(o.error.is_none(), "run {i}: {:?}", o.error);
        // the last case I has no second run of its shape left to pair with
        let kernel = if i == all.len() - 1 {
            Kernel::Scalar
        } else {
            lanes
        };
        assert_eq!(o.kernel, Some(kernel), "run {i}");
        assert_bitwise(o, &alone(s, kernel), &format!("run {i} ({})", s.name));
    }
    // the batch is not the scalar path: the lanes' sine and cosine differ in the last bits
    let scalar = alone(&case1, Kernel::Scalar);
    let batched = out[0].as_ref().unwrap();
    assert_ne!(batched.record, scalar.record);
    // ... by rounding only (docs/performance.md: 1.3e-14 of the largest value over case I)
    let (a, b) = (
        batched.record.get("payload_pose").unwrap(),
        scalar.record.get("payload_pose").unwrap(),
    );
    let worst = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(u, v)| (u - v).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-11, "{worst:e}");
}

#[test]
fn a_run_that_diverges_in_a_batch_ends_as_alone_and_the_others_go_on() {
    // four case I runs, two batches: one run stops on its state check (a wheel rate passes
    // 3 rad/s at step 130), one on its closure check (a limit of 3e-14 m, near the rounding
    // noise the residual stays at), the others run to the end
    let mut s = Scenario::paper_case1();
    s.run.duration = 1.0;
    let mut far = s.clone();
    far.run.divergence_limit = 3.0;
    let mut tight = s.clone();
    tight.run.closure_limit = 3e-14;
    let mut heavy = s.clone();
    heavy.payload.mass = 2.5;
    let all = [s.clone(), far, tight, heavy];
    let out = simulate_many(&all).unwrap();
    let lanes = KernelChoice::Auto.resolve(4).unwrap();
    let mut stopped = Vec::new();
    for (i, (s, o)) in all.iter().zip(&out).enumerate() {
        let o = o.as_ref().unwrap();
        assert_eq!(o.kernel, Some(lanes));
        let a = alone(s, lanes);
        assert_bitwise(o, &a, &format!("run {i}"));
        if let Some(Error::Diverged { step, quantity, .. }) = &o.error {
            stopped.push((i, *step, quantity.clone()));
        }
    }
    eprintln!("stopped: {stopped:?}");
    assert_eq!(stopped.len(), 2, "{stopped:?}");
    assert_eq!(stopped[0].0, 1);
    assert_eq!(
        (stopped[1].0, stopped[1].2.as_str()),
        (2, "closure_residual")
    );
    // mid-run, not at the first or last step
    for (_, step, _) in &stopped {
        assert!((10..990).contains(step), "{stopped:?}");
    }
}

#[test]
fn a_stop_ends_every_run_of_a_batch_with_its_record_so_far() {
    let mut s = Scenario::paper_case1();
    s.run.duration = 0.5;
    let all = [s.clone(), Scenario::paper_case2()];
    let mut all = all.to_vec();
    all[1].run.duration = 0.5;
    let out = simulate_many_until(&all, &AtomicBool::new(true)).unwrap();
    for o in &out {
        let o = o.as_ref().unwrap();
        // polled after the first step, as a run alone
        assert!(
            matches!(o.error, Some(Error::Interrupted { step: 1, .. })),
            "{:?}",
            o.error
        );
        assert_eq!(o.steps, 1);
        assert_eq!(o.record.len(), 1);
    }
}
