//! Whole runs: one call, GIL released; results as dicts of numpy arrays.

use crate::conv::buffer_out;
use crate::errors::{to_pyerr, to_pyerr_with, IntoPy};
use crate::value::{from_py, to_py};
use nhwmm_core::config::Value;
use nhwmm_core::model::PARAM_NAMES;
use nhwmm_core::payload::VirtualLinkage;
use nhwmm_core::record::Record;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{self, Outcome, SingleScenario};
use nhwmm_core::Error;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

fn scenario_from(config: &Bound<'_, PyAny>) -> PyResult<Scenario> {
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
    Ok(d)
}

/// `{"signals": ..., "meta": ...}` of a collective run.
fn collective_result<'py>(
    py: Python<'py>,
    s: &Scenario,
    o: Outcome,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let (steps, error) = (o.steps, o.error);
    out.set_item("signals", signals(py, o.record)?)?;
    let meta = PyDict::new(py);
    let n = s.agents.len();
    meta.set_item("name", &s.name)?;
    meta.set_item("n_agents", n)?;
    let grasps: Vec<_> = s.agents.iter().map(|a| a.grasp).collect();
    let linkage = VirtualLinkage::new(&grasps).ok();
    let members: Vec<(usize, usize)> = match &linkage {
        Some(l) => l.members().iter().map(|m| (m.a, m.b)).collect(),
        None => Vec::new(),
    };
    meta.set_item(
        "linkage_condition",
        linkage.as_ref().map(|l| l.condition_number()),
    )?;
    meta.set_item(
        "linkage_min_bracing_sine",
        linkage.as_ref().map(|l| l.min_bracing_sine()),
    )?;
    meta.set_item("n_internal", members.len())?;
    let m = Array2::from_shape_fn((members.len(), 2), |(r, c)| {
        if c == 0 {
            members[r].0 as i64
        } else {
            members[r].1 as i64
        }
    });
    meta.set_item("members", m.into_pyarray(py))?;
    let g = Array2::from_shape_fn((n, 2), |(r, c)| grasps[r][c]);
    meta.set_item("grasps", g.into_pyarray(py))?;
    meta.set_item("dt", s.dt)?;
    meta.set_item("steps", steps)?;
    meta.set_item("record_every", s.record_every)?;
    meta.set_item("scenario", to_py(py, &s.to_value())?)?;
    let params = PyList::empty(py);
    for a in &s.agents {
        params.append(params_dict(py, &a.params)?)?;
    }
    meta.set_item("agent_params", params)?;
    out.set_item("meta", meta)?;
    if let Some(e) = &error {
        out.set_item("error", error_dict(py, e)?)?;
    }
    Ok(out)
}

/// Raises DivergenceError carrying `result` if the run stopped early.
fn finish<'py>(
    py: Python<'py>,
    result: Bound<'py, PyDict>,
    error: &Option<Error>,
) -> PyResult<Bound<'py, PyDict>> {
    match error {
        None => Ok(result),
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

/// Runs a scenario dict (see `nhwmm.scenarios`); the whole run happens in Rust without the GIL.
#[pyfunction]
pub fn simulate<'py>(py: Python<'py>, config: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let s = scenario_from(config)?;
    let o = py.detach(|| sim::simulate(&s)).py_err()?;
    let error = o.error.clone();
    let r = collective_result(py, &s, o)?;
    finish(py, r, &error)
}

/// Runs many scenario dicts in parallel; diverged runs carry an "error" entry instead of raising.
#[pyfunction]
#[pyo3(signature = (configs, threads = None))]
pub fn simulate_many<'py>(
    py: Python<'py>,
    configs: &Bound<'py, PyAny>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyList>> {
    let mut scenarios = Vec::new();
    for c in configs.try_iter()? {
        scenarios.push(scenario_from(&c?)?);
    }
    let outcomes = py.detach(|| -> Result<Vec<_>, Error> {
        match threads {
            None => Ok(sim::simulate_many(&scenarios)),
            Some(t) => {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(t.max(1))
                    .build()
                    .map_err(|e| Error::Config {
                        key: "threads".into(),
                        message: e.to_string(),
                    })?;
                Ok(pool.install(|| sim::simulate_many(&scenarios)))
            }
        }
    });
    let outcomes = outcomes.py_err()?;
    let out = PyList::empty(py);
    for (s, o) in scenarios.iter().zip(outcomes) {
        out.append(collective_result(py, s, o.py_err()?)?)?;
    }
    Ok(out)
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

/// A preset scenario: "case1", "case2" or "formation" (with `n_agents`).
#[pyfunction]
#[pyo3(signature = (name, n_agents = 2))]
pub fn preset<'py>(py: Python<'py>, name: &str, n_agents: usize) -> PyResult<Bound<'py, PyAny>> {
    let s = match name {
        "case1" => Scenario::paper_case1(),
        "case2" => Scenario::paper_case2(),
        "formation" => Scenario::formation(n_agents).py_err()?,
        other => {
            return Err(to_pyerr(Error::Config {
                key: "preset".into(),
                message: format!("unknown preset `{other}`; known: case1, case2, formation"),
            }))
        }
    };
    to_py(py, &s.to_value())
}

/// One WMM without payload (see `nhwmm.simulate_single`).
#[pyfunction]
#[pyo3(signature = (config = None))]
pub fn simulate_single<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let v = match config {
        Some(c) => from_py(c, "")?,
        None => Value::table(),
    };
    let s = SingleScenario::from_value(&v).py_err()?;
    let o = py.detach(|| sim::simulate_single(&s)).py_err()?;
    let out = PyDict::new(py);
    let (steps, error) = (o.steps, o.error);
    out.set_item("signals", signals(py, o.record)?)?;
    let meta = PyDict::new(py);
    meta.set_item("name", "single")?;
    meta.set_item("dt", s.dt)?;
    meta.set_item("steps", steps)?;
    meta.set_item("record_every", s.record_every)?;
    meta.set_item(
        "agent_params",
        PyList::new(py, [params_dict(py, &s.params)?])?,
    )?;
    out.set_item("meta", meta)?;
    if let Some(e) = &error {
        out.set_item("error", error_dict(py, e)?)?;
    }
    finish(py, out, &error)
}

fn grasps_from(grasps: PyReadonlyArray2<'_, f64>) -> PyResult<Vec<nhwmm_core::math::Vec2>> {
    let a = grasps.as_array();
    if a.ncols() != 2 {
        return Err(to_pyerr(Error::SizeMismatch {
            quantity: "grasps".into(),
            expected: "shape (N, 2)".into(),
            got: format!("shape ({}, {})", a.nrows(), a.ncols()),
        }));
    }
    Ok(a.rows()
        .into_iter()
        .map(|r| nhwmm_core::math::Vec2::new(r[0], r[1]))
        .collect())
}

fn dense<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyAny> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(r, c)| m[(r, c)])
        .into_pyarray(py)
        .into_any()
}

/// The virtual-linkage grasp description of grasp points `grasps` (N, 2) at payload heading `psi`:
/// G (eq. 4), G^-1 (eq. 7), W (eq. 3), E (member directions) and the members (M, 2).
#[pyfunction]
#[pyo3(signature = (grasps, psi = 0.0))]
pub fn grasp_description<'py>(
    py: Python<'py>,
    grasps: PyReadonlyArray2<'py, f64>,
    psi: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let l = VirtualLinkage::new(&grasps_from(grasps)?).py_err()?;
    let d = PyDict::new(py);
    d.set_item("G", dense(py, &l.grasp_description_matrix(psi).py_err()?))?;
    d.set_item(
        "G_inv",
        dense(py, &l.grasp_description_inverse(psi).py_err()?),
    )?;
    d.set_item("W", dense(py, &l.grasp_matrix(psi)))?;
    d.set_item("E", dense(py, &l.internal_force_basis(psi)))?;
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

/// Internal forces (member tensions, eq. 4) of grasp forces `forces` (N, 2).
#[pyfunction]
#[pyo3(signature = (grasps, psi, forces))]
pub fn internal_forces<'py>(
    py: Python<'py>,
    grasps: PyReadonlyArray2<'py, f64>,
    psi: f64,
    forces: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let l = VirtualLinkage::new(&grasps_from(grasps)?).py_err()?;
    let f = grasps_from(forces).map_err(|_| {
        to_pyerr(Error::SizeMismatch {
            quantity: "forces".into(),
            expected: "shape (N, 2)".into(),
            got: "other".into(),
        })
    })?;
    if f.len() != l.len() {
        return Err(to_pyerr(Error::SizeMismatch {
            quantity: "forces".into(),
            expected: format!("shape ({}, 2)", l.len()),
            got: format!("shape ({}, 2)", f.len()),
        }));
    }
    let mut out = vec![0.0; l.n_internal()];
    l.internal_forces(psi, &f, &mut out);
    buffer_out(py, out, &[l.n_internal()])
}
