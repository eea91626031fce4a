//! `nhwmm._core`: the PyO3 layer over `nhwmm_core`. Thin: converts, checks shapes, maps errors,
//! releases the GIL for whole runs. No physics here.

mod controller;
mod conv;
mod errors;
mod monitor;
mod sim;
mod simulation;
mod value;
mod wmm;

use pyo3::prelude::*;

/// Loads numpy's C API now, where a failure (a Ctrl-C during the import, say) is an exception;
/// later uses find it loaded and cannot fail (the numpy crate panics if loading fails there).
fn load_numpy_api(py: Python<'_>) -> PyResult<()> {
    let numpy = py.import("numpy")?;
    let core = if numpy.hasattr("_core")? {
        "numpy._core.multiarray"
    } else {
        "numpy.core.multiarray"
    };
    py.import(core)?;
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        numpy::PyArray1::<f64>::zeros(py, 0, false);
    }))
    .map_err(|_| pyo3::exceptions::PyImportError::new_err("numpy's C API could not be loaded"))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    load_numpy_api(m.py())?;
    m.add_class::<wmm::PyWmmParams>()?;
    m.add_class::<wmm::PyWmm>()?;
    m.add_class::<controller::PyAgentController>()?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_single, m)?)?;
    m.add_function(wrap_pyfunction!(sim::resolve_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sim::evaluate_reference, m)?)?;
    m.add_function(wrap_pyfunction!(sim::preset, m)?)?;
    m.add_function(wrap_pyfunction!(sim::grasp_description, m)?)?;
    m.add_function(wrap_pyfunction!(sim::internal_forces, m)?)?;
    m.add_function(wrap_pyfunction!(sim::plan_path, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
