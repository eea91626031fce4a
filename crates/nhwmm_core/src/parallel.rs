//! A small persistent worker pool for the data-parallel regions inside one simulation step.
//!
//! One 1 ms step of a large collective (N = 1024 agents) holds a dozen passes over the agents
//! (each plant evaluation: two O(N) passes with the 3 x 3 payload solve between them; the N
//! controllers), each lasting tens to hundreds of microseconds. That is too short to spawn
//! threads per pass, and a general scheduler (rayon's injector) allocates per job, which the
//! stepping loop must not. [`Workers`] keeps `threads - 1` threads alive for the life of a
//! simulation; [`Workers::run`] hands them one region (`f(part)` for every part), runs the first
//! share on the calling thread and returns when every part is done. It allocates nothing.
//!
//! # Determinism
//!
//! The parts are split statically and contiguously: with `parts = p` over `t` threads, thread `k`
//! runs parts `k * (p / t) + min(k, p % t)` onward, `p / t` of them plus one for the first
//! `p % t` threads (thread 0 is the caller). A part's index, never the thread that runs it,
//! decides what it computes, and a part writes only its own outputs ([`for_each_chunk_mut`] hands
//! each part its own disjoint pieces of the output slices); no part reads another's outputs of
//! the same region and nothing is reduced across parts inside the pool. So every output is the
//! same bits whatever the thread count, whether the pool is busy (a concurrent [`Workers::run`]
//! on the same pool runs all its parts on its own thread) and whether a call is nested (run
//! inline). Reductions over parts (sums of forces over agents) belong to the caller after the
//! region, in part order, so they too keep one order.
//!
//! # Waiting: spin, then park
//!
//! A job is an epoch counter the caller bumps (after storing the job) and a `remaining` counter
//! each worker decrements when its share is done. An idle worker polls the epoch with
//! [`std::hint::spin_loop`] for at most [`SPIN`] (5 us; checking the clock every [`SPIN_CHECK`]
//! polls), then parks ([`std::thread::park`]); the caller unparks every worker after each bump,
//! a token the worker keeps if it is still spinning, so no wake-up is lost. The caller, after its
//! own share, spins on `remaining` for the same time and then yields its core
//! ([`std::thread::yield_now`]) until the workers are done, so that a worker preempted on an
//! oversubscribed machine gets to run. An idle pool therefore sleeps after 5 us: nothing spins
//! forever. Neither parking, unparking nor yielding allocates. [`Workers::with_spin`] sets
//! another time.
//!
//! The numbers, from `cargo test --release -p nhwmm_core --test parallel -- --ignored
//! --nocapture --test-threads=1`, on the project's 2-core machine while it was saturated by other
//! jobs (load average 7 to 8, four compilers): an empty [`Workers::run`] with 2 threads took
//! 19 us back to back and 16 us after an idle gap (workers parked), and ten 1024-item regions of
//! about 100 us each ran 0.88 times as fast on 2 threads as on 1. Spinning 20 or 50 us was
//! worse there (2 threads 0.80 and 0.48 times as fast as 1): a spinning thread takes the core its
//! partner needs. On a machine with a free core per thread a round trip is a few hundred
//! nanoseconds; measure before choosing a spin.
//!
//! # Panics
//!
//! A panic in `f` on a worker is caught there ([`std::panic::catch_unwind`]); after every part
//! has finished (or panicked) the first payload is resumed on the caller, a panic of the caller's
//! own share first. The pool stays usable afterwards.

use crate::error::{Error, Result};
use std::any::Any;
use std::cell::UnsafeCell;
use std::ops::Range;
use std::panic::{self, AssertUnwindSafe, RefUnwindSafe, UnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// The most threads a pool may have (the caller included), as for `simulate_many(threads=...)`.
pub const MAX_THREADS: usize = 1024;

/// How long an idle worker, and the caller waiting for its workers, polls before it parks
/// (worker) or starts yielding its core (caller), unless [`Workers::with_spin`] says otherwise:
/// 5 us, about the serial work between two regions of one step (a 3 x 3 payload solve). Longer
/// spins lost on the shared 2-core machine (see the module documentation).
pub const SPIN: Duration = Duration::from_micros(5);

/// Polls ([`std::hint::spin_loop`]) between two looks at the clock while spinning.
pub const SPIN_CHECK: u32 = 64;

/// A pool of `threads - 1` persistent worker threads plus the calling thread, for data-parallel
/// regions inside one simulation step (see the [module documentation](self)).
///
/// `Workers` is `Send + Sync`: clones of a simulation may share one `Arc<Workers>`. Dropping it
/// stops and joins the workers.
pub struct Workers {
    shared: Arc<Shared>,
    /// The worker threads `1..threads`, for unparking them.
    threads: Vec<Thread>,
    handles: Vec<JoinHandle<()>>,
    size: usize,
}

/// One region: `f` for parts `0..parts` over `threads` threads.
#[derive(Clone, Copy)]
struct Job {
    /// The caller's closure with its lifetime erased; see the safety argument in [`Workers::run`].
    f: *const (dyn Fn(usize) + Sync + 'static),
    parts: usize,
}

/// What the caller and the workers share.
struct Shared {
    /// Bumped by the caller (Release) after it has written `job`; a worker that sees a new value
    /// (Acquire) reads `job`.
    epoch: AtomicUsize,
    /// The current job. Written only by the thread holding `busy`, and only while no worker
    /// uses it (`remaining == 0`); read by the workers between seeing the epoch bump and
    /// decrementing `remaining`.
    job: UnsafeCell<Job>,
    /// Workers not yet done with the current job.
    remaining: AtomicUsize,
    /// Held by the thread running a job on the pool (a try-lock).
    busy: AtomicBool,
    shutdown: AtomicBool,
    /// How long a waiting thread polls before it parks or yields ([`SPIN`] by default).
    spin: Duration,
    /// The first panic payload of a worker during the current job.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
}

// SAFETY: `job` is the only field that is not `Sync`. It is written only by the thread that
// holds `busy` (acquired with Acquire, released with Release, so consecutive holders are
// ordered) and only while `remaining == 0`, that is after every worker's last read of the previous
// job (each worker reads `job` before its Release decrement of `remaining`, which the caller
// observes with Acquire). Workers read it only after an Acquire load of `epoch` that sees the
// caller's Release bump, which follows the write. The pointer in it is dereferenced only under
// the protocol of `Workers::run`. So no access to `job` races, and `Shared` can be shared and
// sent between threads.
unsafe impl Sync for Shared {}
// SAFETY: as above; the raw pointer in `job` refers to a `Sync` closure.
unsafe impl Send for Shared {}

// A panic inside `run` leaves the pool as it was (every worker finished, `busy` released, the
// panic slot emptied), so observing it after a caught panic is fine.
impl UnwindSafe for Workers {}
impl RefUnwindSafe for Workers {}

/// The parts thread `k` of `threads` runs out of `parts`: contiguous, in thread order, their
/// sizes differing by at most one (the first `parts % threads` threads take one more).
pub fn share(parts: usize, threads: usize, k: usize) -> Range<usize> {
    let base = parts / threads;
    let extra = parts % threads;
    let start = k * base + k.min(extra);
    start..start + base + usize::from(k < extra)
}

impl Workers {
    /// A pool of `threads` threads: the caller and `threads - 1` spawned workers (1: none, every
    /// part runs on the caller). `threads` must be 1 to [`MAX_THREADS`]
    /// ([`Error::InvalidParameter`] naming `threads`); a worker the system refuses to start is
    /// [`Error::ThreadSpawn`] (the workers already started are stopped again).
    pub fn new(threads: usize) -> Result<Workers> {
        Workers::with_spin(threads, SPIN)
    }

    /// As [`Workers::new`], with the workers (waiting for a job) and the caller (waiting for the
    /// workers) polling for `spin` before they park or yield instead of [`SPIN`]: longer suits a
    /// machine with a free core per thread, shorter one shared with other work.
    pub fn with_spin(threads: usize, spin: Duration) -> Result<Workers> {
        if threads == 0 || threads > MAX_THREADS {
            return Err(Error::InvalidParameter {
                name: "threads".into(),
                value: threads as f64,
                requirement: "an integer from 1 to 1024",
            });
        }
        let shared = Arc::new(Shared {
            epoch: AtomicUsize::new(0),
            job: UnsafeCell::new(Job {
                f: &|_| {},
                parts: 0,
            }),
            remaining: AtomicUsize::new(0),
            busy: AtomicBool::new(false),
            shutdown: AtomicBool::new(false),
            spin,
            panic: Mutex::new(None),
        });
        let mut workers = Workers {
            shared,
            threads: Vec::with_capacity(threads - 1),
            handles: Vec::with_capacity(threads - 1),
            size: threads,
        };
        for k in 1..threads {
            let shared = Arc::clone(&workers.shared);
            let spawned = thread::Builder::new()
                .name(format!("nhwmm-worker-{k}"))
                .spawn(move || worker(&shared, k, threads));
            match spawned {
                Ok(handle) => {
                    workers.threads.push(handle.thread().clone());
                    workers.handles.push(handle);
                }
                Err(e) => {
                    // `workers` drops here, stopping and joining the workers started so far
                    return Err(Error::ThreadSpawn {
                        index: k,
                        threads,
                        reason: e.to_string(),
                    });
                }
            }
        }
        Ok(workers)
    }

    /// The number of threads, the caller included.
    pub fn threads(&self) -> usize {
        self.size
    }

    /// Runs `f(part)` for every part in `0..parts`, split statically and contiguously over the
    /// threads ([`share`]; the caller takes the first share), and returns when all are done.
    /// Allocates nothing.
    ///
    /// Which thread runs a part never changes what the part computes as long as `f` writes only
    /// its own part's outputs, so results do not depend on the thread count. If another thread is
    /// already running a job on this pool, or `run` is called from inside `f`, all parts run on
    /// the calling thread, in order. A panic in `f` is resumed here once every part is done.
    pub fn run(&self, parts: usize, f: &(dyn Fn(usize) + Sync)) {
        if parts == 0 {
            return;
        }
        if self.size == 1 || parts == 1 || !self.try_acquire() {
            (0..parts).for_each(f);
            return;
        }
        let shared = &*self.shared;
        // SAFETY (lifetime erasure): the workers get `f` as a `'static` pointer, but they call
        // it only between seeing this job's epoch bump and decrementing `remaining`. This
        // function neither returns nor unwinds before `remaining` is back to 0: the caller's own
        // share runs under `catch_unwind`, the wait below cannot panic, and the payloads are
        // resumed only after it. Workers catch their own panics, so each decrements `remaining`
        // once per job whatever `f` does. Hence no worker touches `f` after `run` returns, while
        // the borrow it came from is alive. The fat-pointer transmute changes only the trait
        // object's lifetime bound, not its layout.
        let f_static: *const (dyn Fn(usize) + Sync + 'static) =
            unsafe { std::mem::transmute(f as *const (dyn Fn(usize) + Sync + '_)) };
        // SAFETY: we hold `busy` and `remaining == 0` (see `Shared`'s Sync argument).
        unsafe {
            *shared.job.get() = Job { f: f_static, parts };
        }
        shared.remaining.store(self.size - 1, Ordering::Relaxed);
        shared.epoch.fetch_add(1, Ordering::Release);
        for t in &self.threads {
            t.unpark();
        }
        let own = panic::catch_unwind(AssertUnwindSafe(|| {
            share(parts, self.size, 0).for_each(f);
        }));
        wait_for(shared.spin, || {
            shared.remaining.load(Ordering::Acquire) == 0
        });
        let theirs = shared
            .panic
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        shared.busy.store(false, Ordering::Release);
        if let Err(payload) = own {
            panic::resume_unwind(payload);
        }
        if let Some(payload) = theirs {
            panic::resume_unwind(payload);
        }
    }

    fn try_acquire(&self) -> bool {
        self.shared
            .busy
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .is_ok()
    }
}

impl Drop for Workers {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::Release);
        for t in &self.threads {
            t.unpark();
        }
        for h in self.handles.drain(..) {
            // a worker never panics (it catches `f`'s panics), so join gives Ok
            let _ = h.join();
        }
    }
}

impl std::fmt::Debug for Workers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workers")
            .field("threads", &self.size)
            .finish()
    }
}

/// Polls `done` with [`std::hint::spin_loop`] for up to `spin`, then with
/// [`std::thread::yield_now`] until it holds.
fn wait_for(spin: Duration, done: impl Fn() -> bool) {
    let start = Instant::now();
    loop {
        for _ in 0..SPIN_CHECK {
            if done() {
                return;
            }
            std::hint::spin_loop();
        }
        if start.elapsed() > spin {
            break;
        }
    }
    while !done() {
        thread::yield_now();
    }
}

/// Worker `k` of `threads`: waits for a job (spin, then park), runs its share, reports.
fn worker(shared: &Shared, k: usize, threads: usize) {
    let mut seen = 0usize;
    loop {
        let epoch = wait_for_job(shared, seen);
        let Some(epoch) = epoch else { return };
        seen = epoch;
        // SAFETY: the Acquire load that saw `epoch` follows the caller's write of `job`, and the
        // caller does not write it again before our decrement of `remaining` below.
        let job = unsafe { *shared.job.get() };
        let result = panic::catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: `run` keeps the closure borrowed until `remaining` reaches 0, which needs
            // our decrement below (the lifetime erasure argument in `Workers::run`).
            let f = unsafe { &*job.f };
            share(job.parts, threads, k).for_each(f);
        }));
        if let Err(payload) = result {
            let mut slot = shared.panic.lock().unwrap_or_else(|e| e.into_inner());
            if slot.is_none() {
                *slot = Some(payload);
            }
        }
        shared.remaining.fetch_sub(1, Ordering::Release);
    }
}

/// Waits until the epoch differs from `seen` (the new epoch) or the pool shuts down (None).
fn wait_for_job(shared: &Shared, seen: usize) -> Option<usize> {
    let poll = || {
        let e = shared.epoch.load(Ordering::Acquire);
        if e != seen {
            Some(Some(e))
        } else if shared.shutdown.load(Ordering::Acquire) {
            Some(None)
        } else {
            None
        }
    };
    let spin = shared.spin;
    let start = Instant::now();
    loop {
        for _ in 0..SPIN_CHECK {
            if let Some(r) = poll() {
                return r;
            }
            std::hint::spin_loop();
        }
        if start.elapsed() > spin {
            break;
        }
    }
    loop {
        if let Some(r) = poll() {
            return r;
        }
        // an unpark before this park leaves a token: park returns at once, no wake-up is lost
        thread::park();
    }
}

/// Slices that split by item index into disjoint mutable pieces: `&mut [T]`, and pairs and
/// triples of them of one length (per-agent scratch, per-agent outputs ...), which split
/// together.
pub trait SplitMut<'a>: Sized {
    /// One piece: `&'a mut [T]`, or a tuple of them.
    type Piece;
    /// The slices as raw pointers, shareable with the workers.
    #[doc(hidden)]
    type Raw: Copy + Send + Sync;
    /// The raw form and the common length (a tuple of slices of different lengths panics).
    #[doc(hidden)]
    fn into_raw(self) -> (Self::Raw, usize);
    /// The piece `range` of `raw`.
    ///
    /// # Safety
    /// `raw` comes from [`SplitMut::into_raw`] of a borrow that lives for `'a`, `range` lies
    /// within its length, and no two calls on one `raw` take overlapping ranges.
    #[doc(hidden)]
    unsafe fn piece(raw: Self::Raw, range: Range<usize>) -> Self::Piece;
}

/// A `*mut T` to hand to other threads; only [`SplitMut`] dereferences it.
#[doc(hidden)]
pub struct RawSlice<T>(*mut T);

impl<T> Clone for RawSlice<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for RawSlice<T> {}
// SAFETY: a `RawSlice` is used only to make disjoint `&mut [T]` pieces, each on one thread; that
// is sending `&mut [T]` to another thread, which needs `T: Send` only.
unsafe impl<T: Send> Send for RawSlice<T> {}
// SAFETY: as above; sharing the pointer itself gives no access.
unsafe impl<T: Send> Sync for RawSlice<T> {}

impl<'a, T: Send> SplitMut<'a> for &'a mut [T] {
    type Piece = &'a mut [T];
    type Raw = RawSlice<T>;
    #[inline]
    fn into_raw(self) -> (RawSlice<T>, usize) {
        (RawSlice(self.as_mut_ptr()), self.len())
    }
    #[inline]
    unsafe fn piece(raw: RawSlice<T>, range: Range<usize>) -> &'a mut [T] {
        // SAFETY: the caller's contract: within the slice, disjoint, borrowed for 'a.
        unsafe { std::slice::from_raw_parts_mut(raw.0.add(range.start), range.len()) }
    }
}

/// A slice split in groups of `stride` items (the last group may be short): item `i` of the
/// split is `slice[i * stride .. (i + 1) * stride]`, so it pairs with another slice of one item
/// per group (a chunk of `stride` agents with its per-agent outputs, say).
pub struct Groups<'a, T> {
    /// The slice.
    pub slice: &'a mut [T],
    /// Items per group, at least 1.
    pub stride: usize,
}

#[doc(hidden)]
pub struct RawGroups<T> {
    ptr: *mut T,
    len: usize,
    stride: usize,
}

impl<T> Clone for RawGroups<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for RawGroups<T> {}
// SAFETY: as RawSlice: pieces are handed out disjointly, for items that are Send.
unsafe impl<T: Send> Send for RawGroups<T> {}
// SAFETY: as above.
unsafe impl<T: Send> Sync for RawGroups<T> {}

impl<'a, T: Send> SplitMut<'a> for Groups<'a, T> {
    type Piece = &'a mut [T];
    type Raw = RawGroups<T>;
    #[inline]
    fn into_raw(self) -> (RawGroups<T>, usize) {
        assert!(self.stride > 0, "Groups: stride must be at least 1");
        let len = self.slice.len();
        (
            RawGroups {
                ptr: self.slice.as_mut_ptr(),
                len,
                stride: self.stride,
            },
            len.div_ceil(self.stride),
        )
    }
    #[inline]
    unsafe fn piece(raw: RawGroups<T>, range: Range<usize>) -> &'a mut [T] {
        let start = (range.start * raw.stride).min(raw.len);
        let end = (range.end.saturating_mul(raw.stride)).min(raw.len);
        // SAFETY: the caller's contract (disjoint group ranges within the split) makes these
        // item ranges disjoint and within the slice, borrowed for 'a.
        unsafe { std::slice::from_raw_parts_mut(raw.ptr.add(start), end - start) }
    }
}

impl<'a, A: SplitMut<'a>, B: SplitMut<'a>> SplitMut<'a> for (A, B) {
    type Piece = (A::Piece, B::Piece);
    type Raw = (A::Raw, B::Raw);
    #[inline]
    fn into_raw(self) -> (Self::Raw, usize) {
        let (a, n) = self.0.into_raw();
        let (b, m) = self.1.into_raw();
        assert_eq!(n, m, "for_each_chunk_mut: slices of different lengths");
        ((a, b), n)
    }
    #[inline]
    unsafe fn piece(raw: Self::Raw, range: Range<usize>) -> Self::Piece {
        // SAFETY: the caller's contract holds for each slice of the tuple.
        unsafe { (A::piece(raw.0, range.clone()), B::piece(raw.1, range)) }
    }
}

impl<'a, A: SplitMut<'a>, B: SplitMut<'a>, C: SplitMut<'a>> SplitMut<'a> for (A, B, C) {
    type Piece = (A::Piece, B::Piece, C::Piece);
    type Raw = (A::Raw, B::Raw, C::Raw);
    #[inline]
    fn into_raw(self) -> (Self::Raw, usize) {
        let (a, n) = self.0.into_raw();
        let (b, m) = self.1.into_raw();
        let (c, l) = self.2.into_raw();
        assert!(
            n == m && m == l,
            "for_each_chunk_mut: slices of different lengths"
        );
        ((a, b, c), n)
    }
    #[inline]
    unsafe fn piece(raw: Self::Raw, range: Range<usize>) -> Self::Piece {
        // SAFETY: the caller's contract holds for each slice of the tuple.
        unsafe {
            (
                A::piece(raw.0, range.clone()),
                B::piece(raw.1, range.clone()),
                C::piece(raw.2, range),
            )
        }
    }
}

/// Splits `items` (a slice, or a pair or triple of slices of one length) into `chunk`-long
/// disjoint pieces (the last may be shorter) and runs `f(chunk_index, piece)` for each on the
/// pool: the safe way to hand each part its own mutable outputs. The pieces depend on `chunk`
/// only, never on the thread count. Allocates nothing. Panics if `chunk` is 0 with items to split,
/// or the slices of a tuple differ in length.
pub fn for_each_chunk_mut<'a, S, F>(w: &Workers, items: S, chunk: usize, f: F)
where
    S: SplitMut<'a>,
    F: Fn(usize, S::Piece) + Sync,
{
    let (raw, len) = items.into_raw();
    if len == 0 {
        return;
    }
    assert!(chunk > 0, "for_each_chunk_mut: chunk must be at least 1");
    let parts = len.div_ceil(chunk);
    w.run(parts, &|i| {
        let start = i * chunk;
        let end = start + chunk.min(len - start); // no overflow near usize::MAX (zero-sized T)
                                                  // SAFETY: `run` calls each part index in 0..parts exactly once, so the ranges
                                                  // `i * chunk .. min((i + 1) * chunk, len)` are disjoint and within `len`; `items` was
                                                  // borrowed for 'a by the caller and given up to us.
        f(i, unsafe { S::piece(raw, start..end) });
    });
}

/// `f(i, piece_i)` for every item `i` of a split (a slice, [`Groups`], or a pair or triple of
/// them with as many items each): on the pool's threads in contiguous blocks of items, or one
/// after another on the caller without a pool (`None`, or one thread). The results are the same
/// either way when `f` writes only its own pieces.
pub fn for_each_part<'a, S: SplitMut<'a>>(
    workers: Option<&Workers>,
    items: S,
    f: impl Fn(usize, S::Piece) + Sync,
) {
    match workers {
        Some(w) if w.threads() > 1 => for_each_chunk_mut(w, items, 1, f),
        _ => {
            let (raw, len) = items.into_raw();
            for i in 0..len {
                // SAFETY: one item at a time, each once, within the split: the pieces are
                // disjoint and borrowed for 'a, as `for_each_chunk_mut` hands them out.
                f(i, unsafe { S::piece(raw, i..i + 1) });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_cover_the_parts_in_order_and_differ_by_at_most_one() {
        for threads in 1..=9 {
            for parts in 0..40 {
                let mut next = 0;
                for k in 0..threads {
                    let r = share(parts, threads, k);
                    assert_eq!(r.start, next, "parts {parts} threads {threads} k {k}");
                    assert!(r.len() == parts / threads || r.len() == parts / threads + 1);
                    next = r.end;
                }
                assert_eq!(next, parts);
            }
        }
        // no overflow for the largest part counts
        assert_eq!(share(usize::MAX, 1024, 1023).end, usize::MAX);
    }

    #[test]
    fn thread_counts_outside_1_to_1024_are_refused_naming_threads() {
        for bad in [0, MAX_THREADS + 1, usize::MAX] {
            let e = Workers::new(bad).unwrap_err();
            assert!(
                matches!(&e, Error::InvalidParameter { name, .. } if name == "threads"),
                "{e}"
            );
        }
        assert_eq!(Workers::new(3).unwrap().threads(), 3);
    }

    #[test]
    fn a_chunk_pair_splits_together() {
        let w = Workers::new(2).unwrap();
        let mut a = [0usize; 10];
        let mut b = [0.0f64; 10];
        for_each_chunk_mut(&w, (&mut a[..], &mut b[..]), 3, |i, (pa, pb)| {
            assert_eq!(pa.len(), pb.len());
            for (x, y) in pa.iter_mut().zip(pb.iter_mut()) {
                *x = i;
                *y = i as f64 * 0.5;
            }
        });
        assert_eq!(a, [0, 0, 0, 1, 1, 1, 2, 2, 2, 3]);
        assert_eq!(b[9], 1.5);
    }

    #[test]
    #[should_panic(expected = "different lengths")]
    fn a_chunk_pair_of_different_lengths_panics() {
        let w = Workers::new(1).unwrap();
        let mut a = [0u8; 3];
        let mut b = [0u8; 4];
        for_each_chunk_mut(&w, (&mut a[..], &mut b[..]), 2, |_, _| {});
    }
}
