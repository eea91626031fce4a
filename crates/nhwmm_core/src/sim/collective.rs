//! Runs of the collective: a [`Scenario`] built into the closed-chain plant ([`ClosedChain`])
//! and the decentralized controllers ([`Cooperative`]), driven by the one loop
//! ([`Simulation`]).
//!
//! Sensing: each agent reads its own `q`, `nu`, passive grasp angle and rate, and its wrist
//! force sampled at the period's start `t_k` before the new torques act, `F(x_k, tau_{k-1})` (the
//! plant evaluated once more at the end of each step), through the sensor's low-pass filter.

use super::batch::{run_batch, runs_per_batch, Shape};
use super::controllers::Cooperative;
use super::meta::{CollectiveMeta, ResultMeta};
use super::monitor::{Monitor, StopFlag, Unmonitored};
use super::recording::{Signals, WheelSignals};
use super::simulation::{Simulation, RECORD_REMEDY};
use super::surroundings::Surroundings;
use super::Outcome;
use crate::error::Result;
use crate::lanes::Kernel;
use crate::payload::VirtualLinkage;
use crate::plant::{ClosedChain, Plant, PlantChoice};
#[cfg(feature = "rapier")]
use crate::plant::{RapierPlant, RapierSettings};
use crate::record::Record;
use crate::scenario::{Scenario, Setup};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

impl Scenario {
    /// The metadata of a result of this scenario after `steps` steps on the kernel build
    /// `kernel` (the run's [`Outcome::kernel`]).
    pub fn result_meta(&self, steps: usize, kernel: Option<Kernel>) -> ResultMeta {
        let grasps: Vec<_> = self.agents.iter().map(|a| a.grasp).collect();
        let linkage = VirtualLinkage::new(&grasps).ok();
        ResultMeta {
            name: self.name.clone(),
            dt: self.run.dt,
            steps,
            record_every: self.run.record_every,
            agent_params: self.agents.iter().map(|a| a.params).collect(),
            collective: Some(CollectiveMeta {
                members: linkage.as_ref().map_or_else(Vec::new, |l| {
                    l.members().iter().map(|m| (m.a, m.b)).collect()
                }),
                linkage_condition: linkage.as_ref().map(|l| l.condition_number()),
                linkage_min_bracing_sine: linkage.as_ref().map(|l| l.min_bracing_sine()),
                grasps,
                // a finished run's only: an interrupted run's result is made without this pass
                // along the whole reference (56 ms for a 3600 s case I)
                reach: if steps >= self.run.steps() {
                    let paths = self.base_paths();
                    self.check_reach(&paths, &self.initial_headings(&paths))
                        .ok()
                } else {
                    None
                },
                scenario: self.to_value(),
                kernel: kernel.map(|k| k.name()),
            }),
        }
    }
}

impl<P: Plant> Simulation<P, Cooperative> {
    /// The one assembly of a scenario's run on any plant built from `setup.collective`: the
    /// cooperative controllers, the sensing layer (`[sensors]`, `[motors]`) and, with obstacles
    /// or avoidance, the agents' proximity sensor. Every plant gets all of them.
    fn assemble(plant: P, setup: Setup) -> Result<Self> {
        let controllers = Cooperative::new(setup.agents, setup.plan);
        let sim = Simulation::from_parts(plant, controllers, setup.run)?
            .with_sensing(setup.sensors, setup.motors)?;
        match setup.surroundings {
            Some((obstacles, a)) => sim.with_surroundings(Surroundings::new(
                obstacles,
                a.sensing_range,
                a.settings.footprint_radius,
                setup.collective.agents,
            )?),
            None => Ok(sim),
        }
    }
}

impl Simulation<ClosedChain, Cooperative> {
    /// Prepares a run of `setup`; the first wrist force reading is the grasp force at rest torques.
    pub fn new(setup: Setup) -> Result<Self> {
        let kernel = setup.run.kernel.resolve(setup.collective.len())?;
        // Workers::new refuses a thread count outside 1..=1024, naming `threads`
        let workers = if setup.run.threads > 1 {
            Some(std::sync::Arc::new(crate::parallel::Workers::new(
                setup.run.threads,
            )?))
        } else {
            None
        };
        let mut sim = Simulation::on_kernel(setup, kernel)?;
        sim.plant.set_workers(workers.clone());
        sim.controllers.workers = workers;
        Ok(sim)
    }

    /// [`new`](Self::new) on the kernel build `kernel` (whatever `setup.run.kernel` says), on
    /// the calling thread.
    pub(crate) fn on_kernel(setup: Setup, kernel: Kernel) -> Result<Self> {
        let plant = ClosedChain::with_kernel(setup.collective.clone(), setup.x0.clone(), kernel)?;
        let mut sim = Simulation::assemble(plant, setup)?;
        sim.controllers.kernel = kernel;
        Ok(sim)
    }
}

/// Runs a scenario to its end (or to its divergence).
pub fn simulate(s: &Scenario) -> Result<Outcome> {
    simulate_monitored(s, &mut Unmonitored)
}

#[cfg(feature = "rapier")]
impl Simulation<RapierPlant, Cooperative> {
    /// Prepares a run of `setup` on the rapier plant with `settings` (the same controllers).
    pub fn new_rapier(setup: Setup, settings: RapierSettings) -> Result<Self> {
        let plant = RapierPlant::new(setup.collective.clone(), &setup.x0, setup.run.dt, settings)?;
        Simulation::assemble(plant, setup)
    }
}

/// [`simulate`], polling `monitor` after every step (see [`Simulation::run_monitored`]). The
/// scenario's `plant` picks the plant; the loop, controllers and record are the same.
pub fn simulate_monitored(s: &Scenario, monitor: &mut impl Monitor) -> Result<Outcome> {
    match s.plant {
        PlantChoice::Analytic => Simulation::new(s.build()?)?.run_monitored(monitor),
        #[cfg(feature = "rapier")]
        PlantChoice::Rapier(settings) => {
            Simulation::new_rapier(s.build()?, settings)?.run_monitored(monitor)
        }
        #[cfg(not(feature = "rapier"))]
        PlantChoice::Rapier(_) => Err(rapier_unavailable()),
    }
}

/// The error of a scenario asking for the rapier plant in a build without it.
#[cfg(not(feature = "rapier"))]
pub fn rapier_unavailable() -> crate::Error {
    crate::Error::Config {
        key: "plant".into(),
        message: "this build of nhwmm has no rapier plant (cargo feature `rapier`)".into(),
    }
}

/// Runs scenarios in parallel (rayon), same-shape runs side by side in the SIMD lanes
/// ([`super::batch`]); each result is bitwise what [`simulate`] gives alone on the kernel build
/// its `Outcome::kernel` names (a batch resolves `kernel = "auto"` on all its agents).
pub fn simulate_many(scenarios: &[Scenario]) -> Result<Vec<Result<Outcome>>> {
    simulate_many_until(scenarios, &AtomicBool::new(false))
}

/// [`simulate_many`], stopping every run (each with [`Error::Interrupted`](crate::Error::Interrupted) and its record so far)
/// once `stop` is set. The records of all runs together must fit in the record limit (the
/// smallest of the scenarios' `record_limit`s, or the default): checked before any run starts.
pub fn simulate_many_until(
    scenarios: &[Scenario],
    stop: &AtomicBool,
) -> Result<Vec<Result<Outcome>>> {
    simulate_many_counted(scenarios, stop, &AtomicUsize::new(0))
}

/// [`simulate_many_until`], counting in `finished` the runs that have ended (completed,
/// diverged or stopped), so that another thread can report progress while the batch runs.
pub fn simulate_many_counted(
    scenarios: &[Scenario],
    stop: &AtomicBool,
    finished: &AtomicUsize,
) -> Result<Vec<Result<Outcome>>> {
    let mut total: u64 = 0;
    let mut limit: Option<u64> = None;
    for s in scenarios {
        total = total.saturating_add(record_bytes(s));
        if let Some(l) = s.run.record_limit {
            limit = Some(limit.map_or(l, |m: u64| m.min(l)));
        }
    }
    let limit = match limit {
        Some(l) => l,
        None => crate::memory::default_record_limit()?,
    };
    crate::memory::check(
        &format!("the records of {} runs together", scenarios.len()),
        total,
        limit,
        RECORD_REMEDY,
    )?;
    let mut outcomes: Vec<Option<Result<Outcome>>> = (0..scenarios.len()).map(|_| None).collect();
    let ended: Vec<Vec<(usize, Result<Outcome>)>> = batches(scenarios)
        .par_iter()
        .map(|(runs, kernel)| match kernel {
            Some(kernel) => {
                let batch: Vec<&Scenario> = runs.iter().map(|&i| &scenarios[i]).collect();
                // of one shape, as `batches` formed it
                run_batch(&batch, *kernel, stop, finished)
                    .into_iter()
                    .map(|(k, o)| (runs[k], o))
                    .collect()
            }
            None => runs
                .iter()
                .map(|&i| {
                    let out = simulate_monitored(&scenarios[i], &mut StopFlag(stop));
                    finished.fetch_add(1, Ordering::Relaxed);
                    (i, out)
                })
                .collect(),
        })
        .collect();
    for (i, o) in ended.into_iter().flatten() {
        outcomes[i] = Some(o);
    }
    Ok(outcomes.into_iter().flatten().collect())
}

/// `scenarios` split into jobs: batches of same-shape runs in the lanes (their indices and the
/// kernel build), in the order their runs come, and the other runs alone (`None`), one job each.
fn batches(scenarios: &[Scenario]) -> Vec<(Vec<usize>, Option<Kernel>)> {
    let mut jobs = Vec::new();
    // the batches being filled, by shape, in the order they were opened
    let mut open: Vec<(Shape, Vec<usize>)> = Vec::new();
    for (i, s) in scenarios.iter().enumerate() {
        let Some(shape) = Shape::of(s) else {
            jobs.push((vec![i], None));
            continue;
        };
        let full = runs_per_batch(s.agents.len());
        let at = match open.iter().position(|(sh, _)| *sh == shape) {
            Some(at) => at,
            None => {
                open.push((shape, Vec::with_capacity(full)));
                open.len() - 1
            }
        };
        open[at].1.push(i);
        if open[at].1.len() == full {
            let (shape, runs) = open.remove(at);
            jobs.push(batch_job(shape, runs));
        }
    }
    for (shape, runs) in open {
        jobs.push(batch_job(shape, runs));
    }
    // one job a run for the runs that are not batched
    jobs.into_iter()
        .flat_map(|(runs, kernel)| match kernel {
            Some(_) => vec![(runs, kernel)],
            None => runs.into_iter().map(|i| (vec![i], None)).collect(),
        })
        .collect()
}

/// The job of `runs` of one shape: a batch if one is worth making, else each alone.
fn batch_job(shape: Shape, runs: Vec<usize>) -> (Vec<usize>, Option<Kernel>) {
    let kernel = shape.batch_kernel(runs.len());
    (runs, kernel)
}

/// Bytes of the record a run of `s` reserves (without building the plant: the signal layout
/// depends only on N, on whether the motors are limited, on the plant and on whether the run
/// has surroundings).
pub fn record_bytes(s: &Scenario) -> u64 {
    let n = s.agents.len();
    let mut rec = Record::new(s.run.record_capacity());
    let motors = s.motors.torque_limit.is_some();
    let mut sig = Signals::declare(&mut rec, n, Some((2 * n).saturating_sub(3)), motors);
    if matches!(s.plant, PlantChoice::Rapier(_)) {
        WheelSignals::declare(&mut rec, n);
    }
    if s.has_surroundings() {
        sig.declare_avoidance(&mut rec, n);
    }
    rec.bytes()
}
