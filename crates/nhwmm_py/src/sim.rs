//! Whole runs: one call, GIL released; results as dicts of numpy arrays.

use crate::conv::{buffer_out, points};
use crate::errors::{to_pyerr, to_pyerr_with, IntoPy};
use crate::monitor::{simulate_many_interruptible, SignalMonitor};
use crate::value::{from_py, to_py};
use nhwmm_core::config::Value;
use nhwmm_core::model::PARAM_NAMES;
use nhwmm_core::payload::VirtualLinkage;
use nhwmm_core::record::Record;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{self, Outcome, ResultMeta, SingleScenario};
use nhwmm_core::Error;
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

pub(crate) fn scenario_from(config: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    let v = from_py(config, "")?;
    Scenario::from_value(&v).py_err()
}

/// The signals as numpy arrays of shape (T, ...); the buffers move into numpy, uncopied.
fn signals(py: Python<'_>, rec: Record) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for s in rec.signals {
        let mut shape = vec![s.len()];
        shape.extend_from_slice(&s.shape);
        d.set_item(&s.name, buffer_out(py, s.data, &shape)?)?;
    }
    Ok(d)
}

fn params_dict<'py>(py: Python<'py>, p: &nhwmm_core::WmmParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for n in PARAM_NAMES {
        d.set_item(n, p.get(n))?;
    }
    Ok(d)
}

fn error_dict<'py>(py: Python<'py>, e: &Error) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("message", e.to_string())?;
    if let Error::Diverged {
        time,
        step,
        quantity,
        agent,
    } = e
    {
        d.set_item("time", time)?;
        d.set_item("step", step)?;
        d.set_item("quantity", quantity)?;
        d.set_item("agent", agent)?;
    }
    if let Error::Interrupted { time, step } = e {
        d.set_item("time", time)?;
        d.set_item("step", step)?;
        d.set_item("quantity", "interrupted")?;
        d.set_item("agent", py.None())?;
    }
    Ok(d)
}

/// The core's metadata as a dict (members and grasps as numpy arrays).
fn meta_dict<'py>(py: Python<'py>, m: &ResultMeta) -> PyResult<Bound<'py, PyDict>> {
    let meta = PyDict::new(py);
    meta.set_item("nhwmm_version", nhwmm_core::VERSION)?;
    meta.set_item("name", &m.name)?;
    if let Some(c) = &m.collective {
        meta.set_item("n_agents", c.grasps.len())?;
        meta.set_item("linkage_condition", c.linkage_condition)?;
        meta.set_item("linkage_min_bracing_sine", c.linkage_min_bracing_sine)?;
        if let Some(r) = &c.reach {
            meta.set_item("reach_min_arm_sine", r.min_arm_sine)?;
            meta.set_item("reach_min_arm_sine_agent", r.agent)?;
            meta.set_item("reach_min_arm_sine_time", r.time)?;
            meta.set_item("reach_min_clearance", r.min_clearance)?;
        }
        meta.set_item("kernel", c.kernel)?;
        meta.set_item("n_internal", c.members.len())?;
        let members = Array2::from_shape_fn((c.members.len(), 2), |(r, k)| {
            let (a, b) = c.members[r];
            (if k == 0 { a } else { b }) as i64
        });
        meta.set_item("members", members.into_pyarray(py))?;
        let g = Array2::from_shape_fn((c.grasps.len(), 2), |(r, k)| c.grasps[r][k]);
        meta.set_item("grasps", g.into_pyarray(py))?;
    }
    meta.set_item("dt", m.dt)?;
    meta.set_item("steps", m.steps)?;
    meta.set_item("record_every", m.record_every)?;
    if let Some(c) = &m.collective {
        meta.set_item("scenario", to_py(py, &c.scenario)?)?;
    }
    let params = PyList::empty(py);
    for p in &m.agent_params {
        params.append(params_dict(py, p)?)?;
    }
    meta.set_item("agent_params", params)?;
    Ok(meta)
}

/// `{"signals": ..., "meta": ..., "error": ...}` of a run (no "error" if it ran to its end).
pub(crate) fn result<'py>(
    py: Python<'py>,
    meta: &ResultMeta,
    o: Outcome,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("signals", signals(py, o.record)?)?;
    out.set_item("meta", meta_dict(py, meta)?)?;
    if let Some(e) = &o.error {
        out.set_item("error", error_dict(py, e)?)?;
    }
    Ok(out)
}

/// The result of a collective run.
fn collective_result<'py>(
    py: Python<'py>,
    s: &Scenario,
    o: Outcome,
) -> PyResult<Bound<'py, PyDict>> {
    let meta = s.result_meta(o.steps, o.kernel);
    result(py, &meta, o)
}

/// Raises DivergenceError (or RunInterrupted, or the exception a signal handler raised)
/// carrying `result` if the run stopped early.
pub(crate) fn finish<'py>(
    py: Python<'py>,
    result: Bound<'py, PyDict>,
    error: &Option<Error>,
    signal: Option<PyErr>,
) -> PyResult<Bound<'py, PyDict>> {
    match error {
        None => Ok(result),
        Some(e @ Error::Interrupted { .. }) => Err(interrupted(py, e, result.into_any(), signal)),
        Some(e) => {
            let (time, step, quantity, agent) = match e {
                Error::Diverged {
                    time,
                    step,
                    quantity,
                    agent,
                } => (*time, *step, quantity.clone(), *agent),
                other => (f64::NAN, 0, other.to_string(), None),
            };
            let args = PyTuple::new(
                py,
                [
                    e.to_string().into_pyobject(py)?.into_any(),
                    time.into_pyobject(py)?.into_any(),
                    step.into_pyobject(py)?.into_any(),
                    quantity.into_pyobject(py)?.into_any(),
                    agent.into_pyobject(py)?.into_any(),
                    result.into_any(),
                ],
            )?;
            Err(to_pyerr_with(py, e, args))
        }
    }
}

/// The exception for an interrupted run: `RunInterrupted(message, time, step, result)` when the
/// signal handler raised KeyboardInterrupt; what it raised otherwise (the result is then lost).
fn interrupted<'py>(
    py: Python<'py>,
    e: &Error,
    result: Bound<'py, PyAny>,
    signal: Option<PyErr>,
) -> PyErr {
    match signal {
        Some(err) if !err.is_instance_of::<PyKeyboardInterrupt>(py) => err,
        _ => {
            let (time, step) = match e {
                Error::Interrupted { time, step } => (*time, *step),
                _ => (f64::NAN, 0),
            };
            match (e.to_string(), time, step, result).into_pyobject(py) {
                Ok(args) => to_pyerr_with(py, e, args),
                Err(err) => err,
            }
        }
    }
}

/// Runs a scenario dict (see `nhwmm.scenarios`); the whole run happens in Rust without the GIL,
/// which is taken every 50 ms only to run Python's signal handlers (Ctrl-C stops the run) and
/// `progress(step, steps)` if given (an exception it raises stops the run and is raised).
#[pyfunction]
#[pyo3(signature = (config, progress = None))]
pub fn simulate<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyAny>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = scenario_from(config)?;
    let mut monitor = SignalMonitor::new(progress);
    let o = py
        .detach(|| sim::simulate_monitored(&s, &mut monitor))
        .py_err()?;
    if o.error.is_none() {
        monitor.report_end(py, o.steps)?;
    }
    let error = o.error.clone();
    let r = collective_result(py, &s, o)?;
    finish(py, r, &error, monitor.take_signal())
}

/// The most worker threads `simulate_many` accepts.
pub const MAX_THREADS: i64 = 1024;

fn threads_from(threads: Option<&Bound<'_, PyAny>>) -> PyResult<Option<usize>> {
    let Some(t) = threads else { return Ok(None) };
    let bad = |message: String| {
        to_pyerr(Error::Config {
            key: "threads".into(),
            message,
        })
    };
    if t.is_instance_of::<pyo3::types::PyBool>() || !t.is_instance_of::<pyo3::types::PyInt>() {
        return Err(bad(format!(
            "expected an integer, got {}",
            t.get_type().name()?
        )));
    }
    match t.extract::<i64>() {
        Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(Some(n as usize)),
        _ => Err(bad(format!(
            "expected 1 to {MAX_THREADS} worker threads, got {}",
            t.str()?
        ))),
    }
}

/// Runs many scenario dicts in parallel; diverged runs carry an "error" entry instead of raising.
/// Ctrl-C stops every run and raises RunInterrupted whose `result` is the list of (partial) results.
/// `progress(finished, total)`, if given, is called with the runs ended so far at each 50 ms check.
#[pyfunction]
#[pyo3(signature = (configs, threads = None, progress = None))]
pub fn simulate_many<'py>(
    py: Python<'py>,
    configs: &Bound<'py, PyAny>,
    threads: Option<&Bound<'py, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let threads = threads_from(threads)?;
    let mut scenarios = Vec::new();
    for c in configs.try_iter()? {
        scenarios.push(scenario_from(&c?)?);
    }
    let pool = match threads {
        None => None,
        Some(t) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| {
                    to_pyerr(Error::Config {
                        key: "threads".into(),
                        message: e.to_string(),
                    })
                })?,
        ),
    };
    let (outcomes, signal) = simulate_many_interruptible(py, &scenarios, pool.as_ref(), progress)?;
    let outcomes = outcomes.py_err()?;
    let out = PyList::empty(py);
    let mut stopped: Option<Error> = None;
    for (s, o) in scenarios.iter().zip(outcomes) {
        let o = o.py_err()?;
        if let Some(e @ Error::Interrupted { .. }) = &o.error {
            stopped.get_or_insert_with(|| e.clone());
        }
        out.append(collective_result(py, s, o)?)?;
    }
    match (stopped, signal) {
        (Some(e), signal) => Err(interrupted(py, &e, out.into_any(), signal)),
        // every run ended before the stop reached it: the signal still counts
        (None, Some(sig)) => Err(interrupted(
            py,
            &Error::Interrupted {
                time: f64::NAN,
                step: 0,
            },
            out.into_any(),
            Some(sig),
        )),
        (None, None) => Ok(out),
    }
}

/// The fully resolved scenario dict of a (partial) one; errors name the offending key.
#[pyfunction]
pub fn resolve_scenario<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let s = scenario_from(config)?;
    // building checks what validation cannot: grasp geometry and reachability
    s.build().py_err()?;
    to_py(py, &s.to_value())
}

/// The payload reference of a scenario at the times `t` (s): a dict of `pose`, `twist` and
/// `acceleration`, each `(len(t), 3)` (`[x, y, psi]` and their first and second derivatives),
/// evaluated by the core.
#[pyfunction]
pub fn evaluate_reference<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyAny>,
    t: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = scenario_from(config)?;
    nhwmm_core::error::check_finite("t", t.iter()).py_err()?;
    let n = t.len();
    let mut out = [
        Array2::<f64>::zeros((n, 3)),
        Array2::zeros((n, 3)),
        Array2::zeros((n, 3)),
    ];
    for (i, &ti) in t.iter().enumerate() {
        let r = s.reference.at(ti);
        for (a, v) in out.iter_mut().zip([r.pose, r.twist, r.acceleration]) {
            for j in 0..3 {
                a[[i, j]] = v[j];
            }
        }
    }
    let d = PyDict::new(py);
    for (name, a) in ["pose", "twist", "acceleration"].into_iter().zip(out) {
        d.set_item(name, a.into_pyarray(py))?;
    }
    Ok(d)
}

/// A preset scenario: "case1", "case2", "case2_adaptive" or "formation" (with `n_agents`).
#[pyfunction]
#[pyo3(signature = (name, n_agents = 2))]
pub fn preset<'py>(py: Python<'py>, name: &str, n_agents: usize) -> PyResult<Bound<'py, PyAny>> {
    let s = Scenario::preset(name, n_agents).py_err()?;
    to_py(py, &s.to_value())
}

/// One WMM without payload (see `nhwmm.simulate_single`).
#[pyfunction]
#[pyo3(signature = (config = None, progress = None))]
pub fn simulate_single<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let v = match config {
        Some(c) => from_py(c, "")?,
        None => Value::table(),
    };
    let s = SingleScenario::from_value(&v).py_err()?;
    let mut monitor = SignalMonitor::new(progress);
    let o = py
        .detach(|| sim::simulate_single_monitored(&s, &mut monitor))
        .py_err()?;
    if o.error.is_none() {
        monitor.report_end(py, o.steps)?;
    }
    let error = o.error.clone();
    let out = result(py, &s.result_meta(o.steps), o)?;
    finish(py, out, &error, monitor.take_signal())
}

/// The most agents the dense grasp-description helper accepts (G is 2N x 2N, its inverse
/// O(N^3), and the solve is not interruptible); `internal_forces` is the O(N)
/// form for member tensions.
pub const MAX_DENSE_AGENTS: usize = 400;

fn finite_angle(name: &str, v: f64) -> PyResult<()> {
    nhwmm_core::error::check_finite(name, [v].iter()).py_err()
}

fn dense<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyAny> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(r, c)| m[(r, c)])
        .into_pyarray(py)
        .into_any()
}

/// The virtual-linkage grasp description of grasp points `grasps` (N, 2) at payload heading `psi`:
/// G (eq. 4), G^-1 (eq. 7), W (eq. 3), E (member directions) and the members (M, 2). At most
/// `MAX_DENSE_AGENTS` points; computed without the GIL.
#[pyfunction]
#[pyo3(signature = (grasps, psi = 0.0))]
pub fn grasp_description<'py>(
    py: Python<'py>,
    grasps: &Bound<'py, PyAny>,
    psi: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let g = points("grasps", grasps)?;
    finite_angle("psi", psi)?;
    if g.len() > MAX_DENSE_AGENTS {
        return Err(to_pyerr(Error::SizeMismatch {
            quantity: "grasps".into(),
            expected: format!(
                "at most {MAX_DENSE_AGENTS} points (the dense G is 2N x 2N and its inverse O(N^3); \
                 `internal_forces` gives the member tensions in O(N))"
            ),
            got: format!("{} points", g.len()),
        }));
    }
    let (l, gm, gi, w, e) = py
        .detach(|| -> Result<_, Error> {
            let l = VirtualLinkage::new(&g)?;
            let gm = l.grasp_description_matrix(psi)?;
            let gi = l.grasp_description_inverse(psi)?;
            let (w, e) = (l.grasp_matrix(psi), l.internal_force_basis(psi));
            Ok((l, gm, gi, w, e))
        })
        .py_err()?;
    let d = PyDict::new(py);
    d.set_item("G", dense(py, &gm))?;
    d.set_item("G_inv", dense(py, &gi))?;
    d.set_item("W", dense(py, &w))?;
    d.set_item("E", dense(py, &e))?;
    let members = l.members();
    let m = Array2::from_shape_fn((members.len(), 2), |(r, c)| {
        if c == 0 {
            members[r].a as i64
        } else {
            members[r].b as i64
        }
    });
    d.set_item("members", m.into_pyarray(py))?;
    Ok(d)
}

/// Internal forces (member tensions, eq. 4) of grasp forces `forces` (N, 2); O(N).
#[pyfunction]
#[pyo3(signature = (grasps, psi, forces))]
pub fn internal_forces<'py>(
    py: Python<'py>,
    grasps: &Bound<'py, PyAny>,
    psi: f64,
    forces: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let g = points("grasps", grasps)?;
    finite_angle("psi", psi)?;
    let f = points("forces", forces)?;
    let l = VirtualLinkage::new(&g).py_err()?;
    if f.len() != l.len() {
        return Err(to_pyerr(Error::SizeMismatch {
            quantity: "forces".into(),
            expected: format!("shape ({}, 2)", l.len()),
            got: format!("shape ({}, 2)", f.len()),
        }));
    }
    let mut out = vec![0.0; l.n_internal()];
    l.internal_forces(psi, &f, &mut out);
    crate::conv::check_result("grasps, psi, forces", out.iter())?;
    buffer_out(py, out, &[l.n_internal()])
}

/// A collision-free waypoint path (see `nhwmm.plan_path`): `config` holds `obstacles`,
/// `start`, `goal`, `footprint_radius` and optionally `resolution`, `spacing`, `speed`, `accel`.
/// Returns a dict of `points` (K, 2), m, and `times` (K,), s (when the path passes each point).
#[pyfunction]
pub fn plan_path<'py>(py: Python<'py>, config: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let v = from_py(config, "")?;
    let w = py
        .detach(|| nhwmm_core::scenario::plan_from_value(&v))
        .py_err()?;
    let d = PyDict::new(py);
    let pts = Array2::from_shape_fn((w.points.len(), 2), |(i, j)| w.points[i][j]);
    d.set_item("points", pts.into_pyarray(py))?;
    d.set_item("times", numpy::PyArray1::from_slice(py, w.times()))?;
    Ok(d)
}
