//! Runs of same-shape scenarios side by side in the SIMD lanes ([`simulate_many`]'s batches).
//!
//! Scenarios of the analytic plant with the same number of agents, time step, duration and
//! kernel choice, on one thread each, go into batches of [`runs_per_batch`] runs: at N = 2 two
//! runs fill a chunk of four lanes, at N = 3 four runs fill three. Each run keeps its own
//! [`Simulation`] (controllers, sensing, record, checks); one [`Batch`] plant steps their
//! collectives together. A period of the batch is the loop's period
//! ([`super::simulation`]) with each plant call made once for all runs:
//!
//! ```text
//! every run    sense and control                  (Simulation::control)
//! batch        begin(t_k, dt, tau)                 -> each run's evaluation
//! every run    closure check, record               (Simulation::after_begin)
//! batch        advance(t_k, dt, tau)               -> each run's x_{k+1}
//! every run    clock, state check                  (Simulation::after_advance)
//! batch        sample_sensors(tau)                 -> each run's wrist samples
//! ```
//! A run that diverges ends with its error and its record so far, as alone; the others go on,
//! repacked into a new batch without it. A stop ends every run with
//! [`Error::Interrupted`]. Each run's outcome is bitwise what
//! [`super::simulate`] gives for it alone on the batch's kernel build (`meta["kernel"]`; a
//! batch resolves `kernel = "auto"` on all its agents, so at N = 2 on the lanes where a run
//! alone takes the scalar path).
//!
//! [`simulate_many`]: super::simulate_many

use super::monitor::{Monitor, Progress, StopFlag};
use super::simulation::{Recording, Simulation};
use super::Outcome;
use crate::error::{Error, Result};
use crate::lanes::{Kernel, KernelChoice};
use crate::math::Nu;
use crate::plant::{Batch, PlantChoice};
use crate::scenario::Scenario;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// What runs of a batch must share: N, the time step, the number of steps, the kernel choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Shape {
    agents: usize,
    dt_bits: u64,
    steps: usize,
    kernel: KernelChoice,
}

impl Shape {
    /// The shape of `s` if it can run in a batch: the analytic plant, one thread, a valid time
    /// step (anything else runs alone and reports its own errors).
    pub(crate) fn of(s: &Scenario) -> Option<Shape> {
        let ok = matches!(s.plant, PlantChoice::Analytic)
            && s.run.threads == 1
            && s.run.dt.is_finite()
            && s.run.dt > 0.0
            && s.run.duration.is_finite();
        ok.then(|| Shape {
            agents: s.agents.len(),
            dt_bits: s.run.dt.to_bits(),
            steps: s.run.steps(),
            kernel: s.run.kernel,
        })
    }

    /// The kernel build a batch of `runs` such runs steps on, if the batch is worth making: a
    /// lane build, with lanes that runs alone would leave empty.
    pub(crate) fn batch_kernel(&self, runs: usize) -> Option<Kernel> {
        if runs < 2 || self.agents < 2 || self.agents.is_multiple_of(LANES) {
            return None;
        }
        match self.kernel.resolve(self.agents * runs) {
            Ok(Kernel::Scalar) | Err(_) => None,
            Ok(k) => Some(k),
        }
    }
}

/// Lanes of the SIMD builds.
const LANES: usize = <crate::lanes::F64x4 as crate::lanes::Real>::LANES;

/// How many runs of N agents a batch holds: the fewest that fill whole chunks of four lanes
/// (2 at N = 2, 4 at N odd), 1 when N fills them alone.
pub fn runs_per_batch(agents: usize) -> usize {
    let mut k = 1;
    while !(agents * k).is_multiple_of(LANES) {
        k += 1;
    }
    k
}

/// One run of a batch: its simulation (whose plant the batch writes into), its record, and
/// where its outcome goes.
struct Seat {
    index: usize,
    sim: Simulation,
    rec: Recording,
}

impl Seat {
    /// The run's outcome, ended by `error` if given.
    fn outcome(self, error: Option<Error>, kernel: Kernel) -> (usize, Result<Outcome>) {
        (
            self.index,
            Ok(Outcome {
                record: self.rec.into_record(),
                error,
                steps: self.sim.step,
                kernel: Some(kernel),
            }),
        )
    }
}

/// Runs `scenarios` side by side as one batch on `kernel` on the calling thread (what
/// [`simulate_many`](super::simulate_many) does with each batch it forms); returns each one's index in `scenarios`
/// and its outcome, in the order the runs ended, and counts the ended runs in `finished`. The
/// scenarios must be of one shape: the analytic plant, the same number of agents, time step
/// and duration; a scenario that is not fails the whole call with [`Error::Config`] naming
/// `scenarios[k]` (only [`simulate_many`](super::simulate_many)'s own batching runs such a
/// scenario alone). Setting `stop` ends every run with
/// [`Error::Interrupted`] and its record so far.
pub fn simulate_batch(
    scenarios: &[&Scenario],
    kernel: Kernel,
    stop: &AtomicBool,
    finished: &AtomicUsize,
) -> Result<Vec<(usize, Result<Outcome>)>> {
    let first = scenarios.first().and_then(|s| Shape::of(s));
    for (k, s) in scenarios.iter().enumerate() {
        let alike = Shape::of(s)
            .zip(first)
            .is_some_and(|(a, b)| (a.agents, a.dt_bits, a.steps) == (b.agents, b.dt_bits, b.steps));
        if !alike {
            return Err(Error::Config {
                key: format!("scenarios[{k}]"),
                message: "a batch's runs need the analytic plant, one thread each, and the \
                          first run's number of agents, time step and duration"
                    .into(),
            });
        }
    }
    Ok(run_batch(scenarios, kernel, stop, finished))
}

/// [`simulate_batch`] of scenarios of one shape.
pub(crate) fn run_batch(
    scenarios: &[&Scenario],
    kernel: Kernel,
    stop: &AtomicBool,
    finished: &AtomicUsize,
) -> Vec<(usize, Result<Outcome>)> {
    let mut out = Vec::with_capacity(scenarios.len());
    let end = |out: &mut Vec<_>, o: (usize, Result<Outcome>)| {
        out.push(o);
        finished.fetch_add(1, Ordering::Relaxed);
    };
    let mut seats = Vec::with_capacity(scenarios.len());
    for (index, s) in scenarios.iter().enumerate() {
        let seat = s.build().and_then(|setup| {
            let sim = Simulation::on_kernel(setup, kernel)?;
            let rec = sim.recording()?;
            Ok(Seat { index, sim, rec })
        });
        match seat {
            Ok(seat) => seats.push(seat),
            Err(e) => end(&mut out, (index, Err(e))),
        }
    }
    let mut monitor = StopFlag(stop);
    // the runs that end in a period: their seat and error (None: the run is complete)
    let mut ended: Vec<(usize, Option<Error>)> = Vec::with_capacity(seats.len());
    // one batch plant of the runs going on, packed again when some end (the new one prepares
    // afresh: the same bits, as a run alone after its own sample)
    while !seats.is_empty() {
        let mut plant = match Batch::new(seats.iter().map(|s| &s.sim.plant), kernel) {
            Ok(plant) => plant,
            Err(e) => {
                for seat in seats.drain(..) {
                    end(&mut out, (seat.index, Err(e.clone())));
                }
                break;
            }
        };
        let mut tau = vec![Nu::zeros(); plant.agents() * plant.len()];
        let stopped = periods(&mut plant, &mut seats, &mut tau, &mut ended, &mut monitor);
        ended.sort_by_key(|e| e.0);
        for (r, error) in ended.drain(..).rev() {
            end(&mut out, seats.remove(r).outcome(error, kernel));
        }
        if stopped {
            for seat in seats.drain(..) {
                let stopped = Error::Interrupted {
                    time: seat.sim.t,
                    step: seat.sim.step,
                };
                end(&mut out, seat.outcome(Some(stopped), kernel));
            }
        }
    }
    out
}

/// Runs the periods of `seats` on `plant` (their batch) until some run ends (into `ended`) or
/// `monitor` stops the others (returns true), polling it after every step before the last.
fn periods(
    plant: &mut Batch,
    seats: &mut [Seat],
    tau: &mut [Nu],
    ended: &mut Vec<(usize, Option<Error>)>,
    monitor: &mut impl Monitor,
) -> bool {
    let n = plant.agents();
    while ended.is_empty() {
        let first = &seats[0].sim;
        let (t, dt, steps) = (first.t, first.settings.dt, first.settings.steps());
        let (last, _) = first.period_kind();
        for (r, seat) in seats.iter_mut().enumerate() {
            match seat.sim.control() {
                Ok(()) => tau[n * r..n * (r + 1)].copy_from_slice(seat.sim.torques()),
                Err(e) => ended.push((r, Some(seat.sim.end_with(e)))),
            }
        }
        plant.begin(t, dt, tau);
        settle(plant, seats, ended, |plant, r, seat| {
            plant.write_evaluation(r, &mut seat.sim.plant);
            let (_, record) = seat.sim.period_kind();
            seat.sim.after_begin(seat.rec.target(record))
        });
        if last {
            for (r, seat) in seats.iter_mut().enumerate() {
                if ended.iter().all(|e| e.0 != r) {
                    seat.sim.set_finished();
                    ended.push((r, None));
                }
            }
            return false;
        }
        plant.advance(t, dt, tau);
        settle(plant, seats, ended, |plant, r, seat| {
            plant.write_state(r, &mut seat.sim.plant);
            seat.sim.after_advance()
        });
        // the wrist sensors sample F(x_{k+1}, tau_k) at t_{k+1}, before the next torques
        plant.sample_sensors(tau);
        settle(plant, seats, ended, |plant, r, seat| {
            plant.write_sensed(r, &mut seat.sim.plant);
            Ok(())
        });
        // polled as each run alone polls, by the runs going on (they share a clock)
        let going = seats
            .iter()
            .enumerate()
            .find(|(r, _)| ended.iter().all(|e| e.0 != *r));
        if let Some((_, seat)) = going {
            let progress = Progress {
                step: seat.sim.step,
                steps,
                time: seat.sim.t,
            };
            if seat.sim.step < steps && monitor.poll(progress).is_break() {
                return true;
            }
        }
    }
    false
}

/// After a call of the batch plant: each run still going ends with its collective's failure
/// (as its divergence, as alone), or else goes on with `then` (its part of the period), ending
/// if that fails.
fn settle(
    plant: &mut Batch,
    seats: &mut [Seat],
    ended: &mut Vec<(usize, Option<Error>)>,
    mut then: impl FnMut(&Batch, usize, &mut Seat) -> Result<()>,
) {
    for (r, seat) in seats.iter_mut().enumerate() {
        if ended.iter().any(|e| e.0 == r) {
            continue;
        }
        let result = match plant.take_failure(r) {
            Some(e) => Err(seat.sim.plant_error(e)),
            None => then(plant, r, seat),
        };
        if let Err(e) = result {
            ended.push((r, Some(seat.sim.end_with(e))));
        }
    }
}
