//! Watching a run while it goes: progress, and a way to stop it (Ctrl-C, a stop button, a sweep
//! that has seen enough).
//!
//! A run calls [`Monitor::poll`] once per control period, after the step, with its
//! [`Progress`]. `ControlFlow::Break(())` stops the run: its outcome then has
//! [`Error::Interrupted`](crate::Error::Interrupted) and a record of every sample up to the stop.
//! `poll` is on the stepping path, so implementations must be cheap: [`Throttle`] reads the
//! clock only every few steps (adapting the stride so that happens about once per
//! millisecond) and says when a longer interval has passed; [`StopFlag`] is one relaxed atomic
//! load. The Python bindings combine both: every 50 ms of wall time they take the GIL for
//! `PyErr_CheckSignals` only, and a shared [`StopFlag`] stops every run of `simulate_many`.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Where a run is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Steps done.
    pub step: usize,
    /// Steps the run will take in all.
    pub steps: usize,
    /// Simulated time, s.
    pub time: f64,
}

/// Watches a run; `Break` stops it (see the module doc).
pub trait Monitor {
    fn poll(&mut self, progress: Progress) -> ControlFlow<()>;
}

/// Never stops a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct Unmonitored;

impl Monitor for Unmonitored {
    #[inline]
    fn poll(&mut self, _: Progress) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
}

/// Stops a run once a shared flag is set (by another thread, or by another run).
#[derive(Debug, Clone, Copy)]
pub struct StopFlag<'a>(pub &'a AtomicBool);

impl Monitor for StopFlag<'_> {
    #[inline]
    fn poll(&mut self, _: Progress) -> ControlFlow<()> {
        if self.0.load(Ordering::Relaxed) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// The longest a [`Throttle`] lets pass between two clock reads it aims for.
const CLOCK_EVERY: Duration = Duration::from_millis(1);
/// The most steps between two clock reads.
const MAX_STRIDE: u32 = 1 << 16;

/// Says, cheaply, when `interval` of wall time has passed: a countdown of steps, and a clock read
/// only when it runs out. The stride doubles while reads come less than 0.5 ms apart and halves
/// when they come more than 2 ms apart, so a fast step pays a clock read every many steps and a
/// slow step (a big collective) still gets noticed within about `interval` + one step.
#[derive(Debug, Clone)]
pub struct Throttle {
    interval: Duration,
    stride: u32,
    countdown: u32,
    last_read: Instant,
    last_due: Instant,
}

impl Throttle {
    pub fn new(interval: Duration) -> Self {
        Self::starting_at(interval, Instant::now())
    }

    /// A throttle whose first interval starts at `now` (tests drive it with a fake clock).
    pub fn starting_at(interval: Duration, now: Instant) -> Self {
        Throttle {
            interval,
            stride: 1,
            countdown: 1,
            last_read: now,
            last_due: now,
        }
    }

    /// Called once per step; true when `interval` has passed since it last said so.
    #[inline]
    pub fn due(&mut self) -> bool {
        self.due_with(Instant::now)
    }

    /// [`due`](Self::due) with the clock given: `clock` is called only when the countdown runs
    /// out (what the stride saves).
    #[inline]
    pub fn due_with(&mut self, clock: impl FnOnce() -> Instant) -> bool {
        self.countdown -= 1;
        if self.countdown > 0 {
            return false;
        }
        self.read_clock(clock())
    }

    #[cold]
    fn read_clock(&mut self, now: Instant) -> bool {
        let since = now - self.last_read;
        self.last_read = now;
        if since < CLOCK_EVERY / 2 && self.stride < MAX_STRIDE {
            self.stride *= 2;
        } else if since > CLOCK_EVERY * 2 && self.stride > 1 {
            self.stride /= 2;
        }
        self.countdown = self.stride;
        if now - self.last_due >= self.interval {
            self.last_due = now;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Polls `t` `polls` times on a fake clock that advances `step` per poll; returns the
    /// poll indices at which it was due and how often it read the clock.
    fn drive(t: &mut Throttle, start: Instant, step: Duration, polls: u32) -> (Vec<u32>, u32) {
        let (mut dues, mut reads) = (Vec::new(), 0);
        for k in 1..=polls {
            let now = start + step * k;
            if t.due_with(|| {
                reads += 1;
                now
            }) {
                dues.push(k);
            }
        }
        (dues, reads)
    }

    #[test]
    fn throttle_is_due_after_its_interval_and_reads_the_clock_rarely_on_fast_steps() {
        // 0.1 ms steps: the stride doubles to 8 (reads 0.8 ms apart, between 0.5 and 2 ms)
        let start = Instant::now();
        let mut t = Throttle::starting_at(Duration::from_millis(20), start);
        let (dues, reads) = drive(&mut t, start, Duration::from_micros(100), 2000);
        assert_eq!(t.stride, 8);
        // due at the first read at or after each 20 ms: 200 ms hold 10 intervals (the reads
        // come every 0.8 ms, so the dues are 20.0 or 20.8 ms apart)
        assert!((9..=10).contains(&dues.len()), "{dues:?}");
        assert!(dues[0] >= 200, "{dues:?}");
        for w in dues.windows(2) {
            assert!((200..=208).contains(&(w[1] - w[0])), "{dues:?}");
        }
        // about one read per 8 polls
        assert!(reads <= 2000 / 8 + 3, "{reads} reads");
    }

    #[test]
    fn throttle_stride_shrinks_for_slow_steps() {
        // 3 ms steps (more than 2 ms between reads): the stride halves at every read
        let start = Instant::now();
        let mut t = Throttle::starting_at(Duration::from_millis(10), start);
        t.stride = 1024;
        t.countdown = 1;
        let (dues, _) = drive(&mut t, start, Duration::from_millis(3), 2047);
        assert_eq!(t.stride, 1, "slow steps read the clock every step");
        assert!(!dues.is_empty());
    }

    #[test]
    fn stop_flag_breaks_once_set() {
        let flag = AtomicBool::new(false);
        let mut m = StopFlag(&flag);
        let p = Progress {
            step: 0,
            steps: 1,
            time: 0.0,
        };
        assert_eq!(m.poll(p), ControlFlow::Continue(()));
        flag.store(true, Ordering::Relaxed);
        assert_eq!(m.poll(p), ControlFlow::Break(()));
    }
}
