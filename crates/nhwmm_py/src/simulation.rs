//! `nhwmm._core.Simulation`: a run stepped from Python. Thin: the core's
//! [`Simulation::run_to`] into a [`Recording`] kept between calls (so a run split into pieces
//! records bitwise what one `simulate` call records), the GIL released while stepping, Ctrl-C
//! through the same [`SignalMonitor`] as the one-shot runs, copies of the current state.

use crate::conv::buffer_out;
use crate::errors::{to_pyerr, IntoPy};
use crate::monitor::SignalMonitor;
use crate::sim::{finish, result, scenario_from};
use crate::value::from_py;
use nhwmm_core::config::Value;
use nhwmm_core::lanes::Kernel;
use nhwmm_core::plant::Plant;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{Controllers, Outcome, Recording, ResultMeta, Simulation, SingleScenario};
use nhwmm_core::Error;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard, TryLockError};

/// What a result's metadata is made from.
enum Source {
    Collective(Box<Scenario>),
    Single(Box<SingleScenario>),
}

impl Source {
    fn meta(&self, steps: usize, kernel: Option<Kernel>) -> ResultMeta {
        match self {
            Source::Collective(s) => s.result_meta(steps, kernel),
            Source::Single(s) => s.result_meta(steps),
        }
    }
}

/// One value of the current state: its entries and shape.
type View = (Vec<f64>, Vec<usize>);

/// A simulation and its record, whatever the plant and controllers.
trait Stepped: Send {
    fn run_to(&mut self, until: usize, monitor: &mut SignalMonitor) -> Result<(), Error>;
    fn step(&self) -> usize;
    fn t(&self) -> f64;
    fn steps(&self) -> usize;
    fn dt(&self) -> f64;
    fn finished(&self) -> bool;
    fn agents(&self) -> usize;
    /// The meta and a copy of everything recorded so far.
    fn outcome(&self) -> (ResultMeta, Outcome);
    /// `q` (7) or `nu` (4) of every agent: `(N, k)` with a payload, `(k,)` for one agent alone.
    fn agent_state(&self, nu: bool) -> View;
    fn tau(&self) -> View;
    /// The payload's pose (`twist` false) or twist, if there is a payload.
    fn payload(&self, twist: bool) -> Option<View>;
    fn grasp_forces(&self) -> Option<View>;
}

struct Run<P: Plant, C: Controllers> {
    sim: Simulation<P, C>,
    rec: Recording,
    source: Source,
}

impl<P: Plant, C: Controllers> Run<P, C> {
    fn new(sim: Simulation<P, C>, source: Source) -> Result<Self, Error> {
        let rec = sim.recording()?;
        Ok(Run { sim, rec, source })
    }

    /// The agent axis of per-agent views: `[N]` with a payload, none for one agent alone.
    fn axis(&self) -> Vec<usize> {
        let l = self.sim.plant.layout();
        if l.payload {
            vec![l.agents]
        } else {
            Vec::new()
        }
    }
}

impl<P, C> Stepped for Run<P, C>
where
    P: Plant + Send,
    C: Controllers + Send,
    C::Output: Send,
{
    fn run_to(&mut self, until: usize, monitor: &mut SignalMonitor) -> Result<(), Error> {
        self.sim.run_to(&mut self.rec, until, monitor)
    }
    fn step(&self) -> usize {
        self.sim.step
    }
    fn t(&self) -> f64 {
        self.sim.t
    }
    fn steps(&self) -> usize {
        self.sim.settings.steps()
    }
    fn dt(&self) -> f64 {
        self.sim.settings.dt
    }
    fn finished(&self) -> bool {
        self.sim.finished()
    }
    fn agents(&self) -> usize {
        self.sim.plant.layout().agents
    }
    fn outcome(&self) -> (ResultMeta, Outcome) {
        let o = Outcome {
            record: self.rec.record().clone(),
            error: self.sim.divergence().cloned(),
            steps: self.sim.step,
            kernel: self.sim.plant.kernel(),
        };
        (self.source.meta(self.sim.step, o.kernel), o)
    }
    fn agent_state(&self, nu: bool) -> View {
        let (l, x) = (self.sim.plant.layout(), self.sim.plant.state());
        let (width, off) = if nu { (4, 7) } else { (7, 0) };
        let mut data = Vec::with_capacity(width * l.agents);
        for i in 0..l.agents {
            let o = l.agent(i) + off;
            data.extend_from_slice(&x[o..o + width]);
        }
        (data, [self.axis(), vec![width]].concat())
    }
    fn tau(&self) -> View {
        let data = self.sim.torques().iter().flat_map(|t| t.iter().copied());
        (data.collect(), [self.axis(), vec![4]].concat())
    }
    fn payload(&self, twist: bool) -> Option<View> {
        let (l, x) = (self.sim.plant.layout(), self.sim.plant.state());
        let v = match (l.payload, twist) {
            (false, _) => return None,
            (true, false) => l.payload_pose(x),
            (true, true) => l.payload_twist(x),
        };
        Some((v.as_slice().to_vec(), vec![3]))
    }
    fn grasp_forces(&self) -> Option<View> {
        let l = self.sim.plant.layout();
        if !l.payload {
            return None;
        }
        let f = self.sim.grasp_forces();
        let data = f.iter().flat_map(|v| v.iter().copied()).collect();
        Some((data, vec![f.len(), 2]))
    }
}

/// The step `advance_to(t)` runs to: the last step ending at or before `t + dt/2`, at most the
/// run's last (a later `t` is clamped to the end); a `t` before the current time is refused.
fn target_step(t: f64, step: usize, steps: usize, dt: f64) -> Result<usize, Error> {
    if t.is_nan() {
        return Err(Error::NonFinite {
            quantity: "t".into(),
        });
    }
    let k = (t / dt + 0.5).floor();
    if k < step as f64 {
        return Err(Error::InvalidParameter {
            name: "t".into(),
            value: t,
            requirement: "not before the simulation's time minus dt/2 (a run only goes forward)",
        });
    }
    Ok(if k >= steps as f64 { steps } else { k as usize })
}

/// A run stepped from Python (see `nhwmm.Simulation`).
#[pyclass(name = "Simulation", module = "nhwmm._core")]
pub struct PySimulation {
    run: Mutex<Box<dyn Stepped>>,
}

impl PySimulation {
    fn new_run(run: Box<dyn Stepped>) -> Self {
        PySimulation {
            run: Mutex::new(run),
        }
    }

    /// The run, or an error if another thread is advancing it.
    fn lock(&self) -> PyResult<MutexGuard<'_, Box<dyn Stepped>>> {
        match self.run.try_lock() {
            Ok(g) => Ok(g),
            Err(TryLockError::Poisoned(p)) => Ok(p.into_inner()),
            Err(TryLockError::WouldBlock) => Err(PyRuntimeError::new_err(
                "the simulation is being advanced by another thread",
            )),
        }
    }

    /// The exception of a run stopped by `e` (DivergenceError, RunInterrupted, or what a signal
    /// handler raised), carrying the result so far.
    fn stopped(&self, py: Python<'_>, e: Error, signal: Option<PyErr>) -> PyErr {
        let out = self.lock().and_then(|r| {
            let (meta, mut o) = r.outcome();
            drop(r);
            o.error = Some(e.clone());
            result(py, &meta, o)
        });
        match out {
            Ok(out) => match finish(py, out, &Some(e), signal) {
                Err(err) => err,
                Ok(_) => PyRuntimeError::new_err("a stopped run raised nothing"),
            },
            Err(err) => err,
        }
    }

    fn view<'py>(&self, py: Python<'py>, v: Option<View>) -> PyResult<Option<Bound<'py, PyAny>>> {
        v.map(|(data, shape)| buffer_out(py, data, &shape))
            .transpose()
    }
}

#[pymethods]
impl PySimulation {
    /// A collective run of a scenario dict (as `simulate` takes), at step 0, its record reserved.
    #[new]
    fn new(py: Python<'_>, config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let s = scenario_from(config)?;
        let run = py
            .detach(|| -> Result<Box<dyn Stepped>, Error> {
                // the scenario's plant; the loop, controllers and record are the same
                Ok(match s.plant {
                    nhwmm_core::plant::PlantChoice::Analytic => {
                        let sim = Simulation::new(s.build()?)?;
                        Box::new(Run::new(sim, Source::Collective(Box::new(s)))?)
                    }
                    nhwmm_core::plant::PlantChoice::Rapier(settings) => {
                        let sim = Simulation::new_rapier(s.build()?, settings)?;
                        Box::new(Run::new(sim, Source::Collective(Box::new(s)))?)
                    }
                })
            })
            .py_err()?;
        Ok(Self::new_run(run))
    }

    /// A run of one WMM alone (the keys of `simulate_single`).
    #[staticmethod]
    #[pyo3(signature = (config = None))]
    fn single(config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let v = match config {
            Some(c) => from_py(c, "")?,
            None => Value::table(),
        };
        let s = SingleScenario::from_value(&v).py_err()?;
        let run = Run::new(s.build().py_err()?, Source::Single(Box::new(s))).py_err()?;
        Ok(Self::new_run(Box::new(run)))
    }

    /// Runs the steps ending at or before `t + dt/2` (clamped to the run's end), without the GIL;
    /// `callback()` (if given) after every step whose number is a multiple of `every`, with the
    /// GIL; it returns True or None to go on, False to stop. Returns False if the callback
    /// stopped the run, True otherwise.
    #[pyo3(signature = (t, callback = None, every = 1))]
    fn advance_to(
        &self,
        py: Python<'_>,
        t: f64,
        callback: Option<Bound<'_, PyAny>>,
        every: i64,
    ) -> PyResult<bool> {
        if every < 1 {
            return Err(to_pyerr(Error::InvalidParameter {
                name: "every".into(),
                value: every as f64,
                requirement: "at least 1 (steps between callbacks)",
            }));
        }
        let every = every as usize;
        let target = {
            let r = self.lock()?;
            target_step(t, r.step(), r.steps(), r.dt()).py_err()?
        };
        let mut monitor = SignalMonitor::new(None);
        loop {
            let mut g = self.lock()?;
            let (step, steps) = (g.step(), g.steps());
            if g.finished() || (step >= target && target < steps) {
                return Ok(true);
            }
            let next = match callback {
                Some(_) => ((step / every + 1) * every).min(target),
                None => target,
            };
            let run: &mut dyn Stepped = &mut **g;
            if let Err(e) = py.detach(|| run.run_to(next, &mut monitor)) {
                drop(g);
                return Err(self.stopped(py, e, monitor.take_signal()));
            }
            let step = g.step();
            drop(g);
            if let Some(cb) = &callback {
                if step.is_multiple_of(every) {
                    let r = match cb.call0() {
                        Ok(r) => r,
                        Err(e) if e.is_instance_of::<PyKeyboardInterrupt>(py) => {
                            // Ctrl-C while the callback ran: stopped as in a step
                            let time = self.lock()?.t();
                            let stop = Error::Interrupted { time, step };
                            return Err(self.stopped(py, stop, Some(e)));
                        }
                        Err(e) => return Err(e),
                    };
                    if r.is_none() {
                        continue;
                    }
                    // a bool or numpy.bool_ (what a comparison of views gives)
                    match r.extract::<bool>() {
                        Ok(true) => {}
                        Ok(false) => return Ok(false),
                        Err(_) => {
                            return Err(PyTypeError::new_err(format!(
                                "the callback of advance_to must return True, False or None, \
                                 got {}",
                                r.get_type().name()?
                            )))
                        }
                    }
                }
            }
        }
    }

    /// `{"signals", "meta"}` of everything recorded so far (copies; `error` if it diverged).
    fn result<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (meta, o) = self.lock()?.outcome();
        result(py, &meta, o)
    }

    /// Simulated time of the current state, s.
    #[getter]
    fn t(&self) -> PyResult<f64> {
        Ok(self.lock()?.t())
    }

    /// Steps done.
    #[getter]
    fn step(&self) -> PyResult<usize> {
        Ok(self.lock()?.step())
    }

    /// Steps of the whole run.
    #[getter]
    fn steps(&self) -> PyResult<usize> {
        Ok(self.lock()?.steps())
    }

    /// The control period, s.
    #[getter]
    fn dt(&self) -> PyResult<f64> {
        Ok(self.lock()?.dt())
    }

    /// Has the run recorded its last step?
    #[getter]
    fn finished(&self) -> PyResult<bool> {
        Ok(self.lock()?.finished())
    }

    /// Number of agents.
    #[getter]
    fn n_agents(&self) -> PyResult<usize> {
        Ok(self.lock()?.agents())
    }

    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (data, shape) = self.lock()?.agent_state(false);
        buffer_out(py, data, &shape)
    }

    #[getter]
    fn nu<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (data, shape) = self.lock()?.agent_state(true);
        buffer_out(py, data, &shape)
    }

    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (data, shape) = self.lock()?.tau();
        buffer_out(py, data, &shape)
    }

    #[getter]
    fn payload_pose<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let v = self.lock()?.payload(false);
        self.view(py, v)
    }

    #[getter]
    fn payload_twist<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let v = self.lock()?.payload(true);
        self.view(py, v)
    }

    #[getter]
    fn grasp_force<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let v = self.lock()?.grasp_forces();
        self.view(py, v)
    }
}
