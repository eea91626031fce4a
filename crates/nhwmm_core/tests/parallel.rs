//! The worker pool of `nhwmm_core::parallel`: every part runs exactly once, results do not depend
//! on the thread count, panics reach the caller, concurrent and nested use, drop.
//! (Zero allocations per `run`: tests/parallel_no_allocation.rs, a binary of its own.)

use nhwmm_core::parallel::{
    for_each_chunk_mut, for_each_part, share, Groups, Workers, MAX_THREADS,
};
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often each part of `0..parts` ran in one `run`.
fn counts(w: &Workers, parts: usize) -> Vec<usize> {
    let hits: Vec<AtomicUsize> = (0..parts).map(|_| AtomicUsize::new(0)).collect();
    w.run(parts, &|p| {
        hits[p].fetch_add(1, Ordering::Relaxed);
    });
    hits.into_iter().map(|h| h.into_inner()).collect()
}

#[test]
fn every_part_runs_exactly_once() {
    for threads in [1, 2, 3, 4, 7, 8, 16] {
        let w = Workers::new(threads).unwrap();
        assert_eq!(w.threads(), threads);
        for parts in [0, 1, 2, 3, 5, 7, 8, 9, 15, 16, 17, 100, 1023, 1024, 1025] {
            // several rounds on one pool: the epochs follow each other
            for round in 0..3 {
                let c = counts(&w, parts);
                assert!(
                    c.iter().all(|&n| n == 1),
                    "threads {threads} parts {parts} round {round}: {c:?}"
                );
            }
        }
    }
}

#[test]
fn parts_run_on_the_caller_and_the_workers() {
    // two threads, two long parts: part 0 is the caller's, part 1 a worker's
    let w = Workers::new(2).unwrap();
    let me = std::thread::current().id();
    let on_caller: Vec<AtomicUsize> = (0..2).map(|_| AtomicUsize::new(0)).collect();
    w.run(2, &|p| {
        if std::thread::current().id() == me {
            on_caller[p].store(1, Ordering::Relaxed);
        }
    });
    assert_eq!(on_caller[0].load(Ordering::Relaxed), 1);
    assert_eq!(on_caller[1].load(Ordering::Relaxed), 0);
}

/// A per-item computation whose result would change with any mix-up of items or chunks: a few
/// hundred dependent floating-point operations seeded by the index.
fn work(i: usize, scratch: &mut [f64; 4]) -> f64 {
    let mut x = (i as f64 + 0.5).sqrt();
    for k in 0..200 {
        x = (x * 1.000_1 + (k as f64).sin() * 1e-3).cos() + i as f64 * 1e-6;
        scratch[k % 4] += x;
    }
    x + scratch.iter().sum::<f64>()
}

fn outputs(threads: usize, n: usize, chunk: usize) -> (Vec<f64>, Vec<[f64; 4]>) {
    let w = Workers::new(threads).unwrap();
    let mut out = vec![0.0; n];
    let mut scratch = vec![[0.0; 4]; n];
    for _ in 0..3 {
        for_each_chunk_mut(&w, (&mut out[..], &mut scratch[..]), chunk, |c, (o, s)| {
            for (j, (o, s)) in o.iter_mut().zip(s.iter_mut()).enumerate() {
                *o += work(c * chunk + j, s);
            }
        });
    }
    (out, scratch)
}

#[test]
fn results_are_bitwise_the_same_for_1_2_3_and_8_threads() {
    for (n, chunk) in [(1024, 64), (1000, 7), (5, 1), (3, 10)] {
        let (one, s1) = outputs(1, n, chunk);
        for threads in [2, 3, 8] {
            let (many, s) = outputs(threads, n, chunk);
            let same = one
                .iter()
                .zip(&many)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "n {n} chunk {chunk} threads {threads}");
            let same_scratch = s1
                .iter()
                .flatten()
                .zip(s.iter().flatten())
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(
                same_scratch,
                "scratch: n {n} chunk {chunk} threads {threads}"
            );
        }
        // and the chunks really were computed (not left at 0)
        assert!(one.iter().all(|v| v.is_finite() && *v != 0.0));
    }
}

#[test]
fn chunks_cover_the_slice_with_a_short_last_one() {
    let w = Workers::new(3).unwrap();
    let mut v = vec![usize::MAX; 10];
    for_each_chunk_mut(&w, &mut v[..], 4, |c, piece| {
        for (j, x) in piece.iter_mut().enumerate() {
            *x = c * 100 + j;
        }
    });
    assert_eq!(v, [0, 1, 2, 3, 100, 101, 102, 103, 200, 201]);
    // an empty slice runs nothing, even with chunk 0
    let mut empty: Vec<u8> = Vec::new();
    for_each_chunk_mut(&w, &mut empty[..], 0, |_, _| panic!("no part expected"));
    // a triple splits together
    let (mut a, mut b, mut c) = (vec![0u8; 5], vec![0u16; 5], vec![0u32; 5]);
    for_each_chunk_mut(
        &w,
        (&mut a[..], &mut b[..], &mut c[..]),
        2,
        |i, (a, b, c)| {
            a.fill(i as u8);
            b.fill(i as u16 * 10);
            c.fill(i as u32 * 100);
        },
    );
    assert_eq!((a[4], b[2], c[1]), (2, 10, 0));
}

fn message(payload: Box<dyn std::any::Any + Send>) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_default()
}

#[test]
fn a_panic_in_a_part_reaches_the_caller_after_all_parts_and_the_pool_still_works() {
    for threads in [1, 2, 4] {
        let w = Workers::new(threads).unwrap();
        // the panicking part on a worker (the last share), then on the caller (part 0)
        for bad in [15, 0] {
            let done = AtomicUsize::new(0);
            let r = panic::catch_unwind(AssertUnwindSafe(|| {
                w.run(16, &|p| {
                    if p == bad {
                        panic!("part {p} failed");
                    }
                    std::thread::sleep(Duration::from_micros(200));
                    done.fetch_add(1, Ordering::SeqCst);
                });
            }));
            let payload = r.expect_err("the panic must reach the caller");
            assert_eq!(message(payload), format!("part {bad} failed"));
            // every part has run before run unwound, but those after `bad` in its own share,
            // as in a sequential loop
            let own = (0..threads)
                .map(|k| share(16, threads, k))
                .find(|s| s.contains(&bad))
                .unwrap();
            let at_unwind = done.load(Ordering::SeqCst);
            assert_eq!(
                at_unwind,
                15 - (own.end - bad - 1),
                "threads {threads} bad {bad}"
            );
            // nothing keeps running after run returned
            std::thread::sleep(Duration::from_millis(5));
            assert_eq!(done.load(Ordering::SeqCst), at_unwind);
            // and the pool is usable
            assert!(counts(&w, 37).iter().all(|&n| n == 1));
        }
    }
}

#[test]
fn two_threads_running_on_one_pool_get_the_same_results() {
    let w = Arc::new(Workers::new(2).unwrap());
    let reference: Vec<f64> = { (0..512).map(|i| work(i, &mut [0.0; 4])).collect() };
    let handles: Vec<_> = (0..2)
        .map(|_| {
            let w = Arc::clone(&w);
            std::thread::spawn(move || {
                let mut last = Vec::new();
                for _ in 0..200 {
                    let mut out = vec![0.0; 512];
                    for_each_chunk_mut(&w, &mut out[..], 16, |c, piece| {
                        for (j, o) in piece.iter_mut().enumerate() {
                            *o = work(c * 16 + j, &mut [0.0; 4]);
                        }
                    });
                    last = out;
                }
                last
            })
        })
        .collect();
    for h in handles {
        let out = h.join().unwrap();
        assert!(out
            .iter()
            .zip(&reference)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
    // the Arc<Workers> was shared: Workers is Send + Sync
    fn send_sync<T: Send + Sync>(_: &T) {}
    send_sync(&*w);
}

#[test]
fn a_run_while_the_pool_is_busy_runs_all_its_parts_on_its_own_thread() {
    let w = Workers::new(2).unwrap();
    let inner_on_own_thread = AtomicUsize::new(0);
    w.run(2, &|p| {
        if p == 0 {
            // the pool is busy with this job: another thread's run must not wait for it
            std::thread::scope(|s| {
                s.spawn(|| {
                    let me = std::thread::current().id();
                    w.run(4, &|_| {
                        if std::thread::current().id() == me {
                            inner_on_own_thread.fetch_add(1, Ordering::SeqCst);
                        }
                    });
                });
            });
        }
    });
    assert_eq!(inner_on_own_thread.load(Ordering::SeqCst), 4);
}

#[test]
fn a_nested_run_runs_inline_without_deadlock() {
    let w = Workers::new(3).unwrap();
    let hits: Vec<AtomicUsize> = (0..6 * 5).map(|_| AtomicUsize::new(0)).collect();
    w.run(6, &|outer| {
        w.run(5, &|inner| {
            hits[outer * 5 + inner].fetch_add(1, Ordering::Relaxed);
        });
    });
    assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1));
}

#[test]
fn dropping_an_idle_pool_joins_its_workers() {
    for threads in [1, 2, 8, MAX_THREADS.min(64)] {
        let w = Workers::new(threads).unwrap();
        assert!(counts(&w, 100).iter().all(|&n| n == 1));
        // let the workers park, then drop: it returns (joins) instead of hanging
        std::thread::sleep(Duration::from_millis(2));
        drop(w);
    }
    // a pool that never ran a job
    drop(Workers::new(4).unwrap());
}

#[test]
#[ignore = "timing, not a check: cargo test --release -p nhwmm_core --test parallel -- --ignored --nocapture --test-threads=1"]
fn round_trip_of_an_empty_run() {
    let f = |_: usize| {};
    for threads in [2, 3, 4] {
        let w = Workers::new(threads).unwrap();
        let n = 100_000;
        w.run(threads, &f);
        let start = Instant::now();
        for _ in 0..n {
            w.run(threads, &f);
        }
        let hot = start.elapsed().as_nanos() as f64 / n as f64;
        // after an idle gap longer than the spin: the workers have parked
        let mut parked = Vec::new();
        for _ in 0..200 {
            std::thread::sleep(Duration::from_micros(300));
            let start = Instant::now();
            w.run(threads, &f);
            parked.push(start.elapsed().as_nanos() as f64);
        }
        parked.sort_by(f64::total_cmp);
        println!(
            "threads {threads}: empty run back to back {hot:.0} ns; after 300 us idle (parked) \
             median {:.0} ns, 90th percentile {:.0} ns",
            parked[parked.len() / 2],
            parked[parked.len() * 9 / 10]
        );
    }
}

#[test]
#[ignore = "timing, not a check: cargo test --release -p nhwmm_core --test parallel -- --ignored --nocapture --test-threads=1"]
fn speedup_of_step_sized_regions() {
    // ten regions per "step" over 1024 items of about 0.1 us each (about 100 us a region on one
    // core), with a short serial piece between regions: the shape of one plant step
    let n = 1024;
    let item = |i: usize| {
        let mut x = i as f64;
        for _ in 0..25 {
            x = (x * 0.999 + 1.0).sqrt();
        }
        x
    };
    let mut out = vec![0.0; n];
    let mut times = Vec::new();
    for threads in [1, 2] {
        let w = Workers::new(threads).unwrap();
        let steps = 2000;
        let start = Instant::now();
        for _ in 0..steps {
            for _ in 0..10 {
                for_each_chunk_mut(&w, &mut out[..], 64, |c, piece| {
                    for (j, o) in piece.iter_mut().enumerate() {
                        *o = item(c * 64 + j);
                    }
                });
                // the serial part between regions (a 3 x 3 solve's worth)
                std::hint::black_box(out.iter().take(8).sum::<f64>());
            }
        }
        let per_step = start.elapsed().as_secs_f64() / steps as f64 * 1e6;
        times.push(per_step);
        println!("threads {threads}: {per_step:.1} us per step of 10 regions");
    }
    println!("speedup {:.2}", times[0] / times[1]);
}

#[test]
fn groups_pair_with_one_item_per_group_and_the_last_group_may_be_short() {
    // 10 chunks of up to 4 agents (the last one of 2) and their 38 agents' outputs
    let run = |threads: usize| {
        let w = Workers::new(threads).unwrap();
        let mut chunks = vec![0usize; 10];
        let mut agents = vec![usize::MAX; 38];
        let split = (
            &mut chunks[..],
            Groups {
                slice: &mut agents[..],
                stride: 4,
            },
        );
        for_each_part(Some(&w), split, |c, (chunk, agents)| {
            chunk[0] = agents.len();
            for (k, a) in agents.iter_mut().enumerate() {
                *a = 4 * c + k;
            }
        });
        (chunks, agents)
    };
    let (chunks, agents) = run(1);
    assert_eq!(chunks, [4, 4, 4, 4, 4, 4, 4, 4, 4, 2]);
    assert_eq!(agents, (0..38).collect::<Vec<_>>());
    for threads in [2, 3, 8] {
        assert_eq!(
            run(threads),
            (chunks.clone(), agents.clone()),
            "threads {threads}"
        );
    }
}
