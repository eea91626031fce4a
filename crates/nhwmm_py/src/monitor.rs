//! Ctrl-C and progress during runs: the core's [`Monitor`] hook, implemented with Python's
//! signal handlers and an optional Python progress callback.
//!
//! A run holds no GIL. Every [`SIGNAL_INTERVAL`] of wall time (measured by the core's
//! [`Throttle`], which reads the clock only every few steps) the monitor takes the GIL for
//! `PyErr_CheckSignals` and, if given, a call `progress(step, steps)` (and once more when the
//! run has ended, [`SignalMonitor::report_end`]); if a handler or the
//! callback raised (KeyboardInterrupt for SIGINT), the run stops with
//! `Error::Interrupted` and its record so far, and the raised exception is kept to decide what
//! to raise. Python runs signal handlers only on its main thread, so `simulate_many` runs its
//! scenarios on another thread and checks signals on the calling one, stopping every run through
//! one shared [`StopFlag`].

use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{self, Monitor, Outcome, Progress, Throttle};
use nhwmm_core::Error;
use pyo3::prelude::*;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

/// How often a run lets Python's signal handlers run.
pub const SIGNAL_INTERVAL: Duration = Duration::from_millis(50);

/// Runs Python's signal handlers, then the progress callback if any, every
/// [`SIGNAL_INTERVAL`]; stops the run if one raised.
pub struct SignalMonitor {
    throttle: Throttle,
    signal: Option<PyErr>,
    progress: Option<Py<PyAny>>,
    /// Where the run was at the last poll, for [`report_end`](Self::report_end).
    last: Option<Progress>,
}

impl SignalMonitor {
    /// `progress`: a Python callable taking `(step, steps)`, or `None`.
    pub fn new(progress: Option<Py<PyAny>>) -> Self {
        SignalMonitor {
            throttle: Throttle::new(SIGNAL_INTERVAL),
            signal: None,
            progress,
            last: None,
        }
    }

    /// After a run that ended without an error: one more `progress(step, steps)` call with
    /// where it ended, so that a run shorter than one [`SIGNAL_INTERVAL`] reports too (a
    /// progress bar asked for then shows its end). An exception the callback raises is
    /// returned.
    pub fn report_end(&self, py: Python<'_>, step: usize) -> PyResult<()> {
        if let (Some(f), Some(p)) = (&self.progress, self.last) {
            f.call1(py, (step, p.steps))?;
        }
        Ok(())
    }

    /// The exception a signal handler raised, if one stopped the run.
    pub fn take_signal(&mut self) -> Option<PyErr> {
        self.signal.take()
    }
}

impl Monitor for SignalMonitor {
    #[inline]
    fn poll(&mut self, p: Progress) -> ControlFlow<()> {
        self.last = Some(p);
        if !self.throttle.due() {
            return ControlFlow::Continue(());
        }
        let progress = &self.progress;
        let checked = Python::attach(|py| {
            py.check_signals()?;
            if let Some(f) = progress {
                f.call1(py, (p.step, p.steps))?;
            }
            Ok::<(), PyErr>(())
        });
        match checked {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                self.signal = Some(e);
                ControlFlow::Break(())
            }
        }
    }
}

type Outcomes = Result<Vec<Result<Outcome, Error>>, Error>;

/// `simulate_many` without the GIL, on `pool` (or rayon's global pool), checking signals on the
/// calling thread every [`SIGNAL_INTERVAL`]; a raised signal stops every run. Returns the
/// outcomes and the exception a signal handler raised, if any.
pub fn simulate_many_interruptible(
    py: Python<'_>,
    scenarios: &[Scenario],
    pool: Option<&rayon::ThreadPool>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(Outcomes, Option<PyErr>)> {
    let stop = AtomicBool::new(false);
    let finished = AtomicUsize::new(0);
    let total = scenarios.len();
    py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel::<Outcomes>();
            let (stop, finished) = (&stop, &finished);
            scope.spawn(move || {
                let run = || sim::simulate_many_counted(scenarios, stop, finished);
                let out = match pool {
                    Some(p) => p.install(run),
                    None => run(),
                };
                // the receiver waits for this message: it cannot be gone
                let _ = tx.send(out);
            });
            let mut signal = None;
            loop {
                let wait = if signal.is_some() {
                    Duration::from_secs(3600)
                } else {
                    SIGNAL_INTERVAL
                };
                match rx.recv_timeout(wait) {
                    // a batch shorter than one check reports its end too (an exception the
                    // callback raises then is raised)
                    Ok(out) => {
                        if let (None, Some(f)) = (&signal, &progress) {
                            Python::attach(|py| {
                                f.call1(py, (finished.load(Ordering::Relaxed), total))
                            })?;
                        }
                        return Ok((out, signal));
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if signal.is_none() {
                            let checked = Python::attach(|py| {
                                py.check_signals()?;
                                if let Some(f) = &progress {
                                    f.call1(py, (finished.load(Ordering::Relaxed), total))?;
                                }
                                Ok::<(), PyErr>(())
                            });
                            if let Err(e) = checked {
                                signal = Some(e);
                                stop.store(true, Ordering::Relaxed);
                            }
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        return Err(pyo3::exceptions::PyRuntimeError::new_err(
                            "simulate_many: the worker thread ended without a result",
                        ))
                    }
                }
            }
        })
    })
}
