//! `Workers::run` allocates nothing after the first call, on any thread, and neither does a
//! step of a simulation whose plant splits its agents over threads (`threads = 2`, SIMD
//! lanes): a counting global allocator with one global counter (all threads, unlike
//! tests/no_allocation.rs, which counts the test's own thread). One test in its own binary, so
//! nothing else allocates meanwhile.

use nhwmm_core::lanes::KernelChoice;
use nhwmm_core::parallel::{for_each_chunk_mut, Workers};
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::Simulation;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_thousand_runs_allocate_nothing_on_any_thread() {
    // the harness's main thread prints the test's name (4 allocations) while this test starts:
    // let it finish, so the counter sees only this test's threads
    std::thread::sleep(Duration::from_millis(200));
    for threads in [2, 4] {
        let w = Workers::new(threads).unwrap();
        let sum = AtomicUsize::new(0);
        let mut out = vec![0u64; 1024];
        let region = |p: usize| {
            sum.fetch_add(p, Ordering::Relaxed);
        };
        // the first run: every worker has started and taken a job
        w.run(64, &region);
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for i in 0..1000 {
            w.run(64, &region);
            for_each_chunk_mut(&w, &mut out[..], 100, |c, piece| {
                for x in piece.iter_mut() {
                    *x += (c + i) as u64;
                }
            });
            if i % 100 == 0 {
                // let the workers park now and then, so parking and unparking are counted too
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        let allocations = ALLOCATIONS.load(Ordering::SeqCst) - before;
        assert_eq!(
            allocations, 0,
            "threads {threads}: allocations in 1000 runs"
        );
        // the parts really ran: 1001 runs of parts 0..64, 1000 of the 11 chunks
        assert_eq!(sum.load(Ordering::Relaxed), 1001 * (63 * 64 / 2));
        assert_eq!(out[1023], (0..1000u64).map(|i| 10 + i).sum::<u64>());
    }
    // a run on two threads: its steps allocate nothing either (recorded or not)
    for kernel in [KernelChoice::Scalar, KernelChoice::Sse2] {
        let mut s = Scenario::formation(64).unwrap();
        s.run.kernel = kernel;
        s.run.threads = 2;
        s.run.duration = 1.0;
        let mut sim = Simulation::new(s.build().unwrap()).unwrap();
        for _ in 0..5 {
            sim.step().unwrap();
        }
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for _ in 0..200 {
            sim.step().unwrap();
        }
        let allocations = ALLOCATIONS.load(Ordering::SeqCst) - before;
        assert_eq!(
            allocations, 0,
            "{kernel:?}, threads = 2: allocations in 200 steps"
        );
    }
}
