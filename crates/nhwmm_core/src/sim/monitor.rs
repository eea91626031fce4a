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
        let now = Instant::now();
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
        self.countdown -= 1;
        if self.countdown > 0 {
            return false;
        }
        self.read_clock()
    }

    #[cold]
    fn read_clock(&mut self) -> bool {
        let now = Instant::now();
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

    #[test]
    fn throttle_is_due_after_its_interval_and_reads_the_clock_rarely_on_fast_steps() {
        let mut t = Throttle::new(Duration::from_millis(20));
        let start = Instant::now();
        let mut dues = 0;
        let mut polls = 0u64;
        while start.elapsed() < Duration::from_millis(200) {
            polls += 1;
            if t.due() {
                dues += 1;
            }
        }
        // dues are at least 20 ms apart: at most 10 in 200 ms
        assert!((1..=10).contains(&dues), "{dues} dues in {polls} polls");
        // fast polls: the stride grew beyond one clock read per poll
        assert!(t.stride > 1, "stride {}", t.stride);
    }

    #[test]
    fn throttle_stride_shrinks_for_slow_steps() {
        let mut t = Throttle::new(Duration::from_millis(10));
        t.stride = 1024;
        t.countdown = 1;
        for _ in 0..12 {
            std::thread::sleep(Duration::from_millis(3));
            t.countdown = 1;
            t.due();
        }
        assert_eq!(t.stride, 1, "slow steps read the clock every step");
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
