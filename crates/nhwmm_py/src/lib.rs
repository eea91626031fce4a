//! `nhwmm._core`: the PyO3 layer over `nhwmm_core`. Thin: converts, checks shapes, maps errors,
//! releases the GIL for whole runs. No physics here.

mod controller;
mod conv;
mod errors;
mod sim;
mod value;
mod wmm;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<wmm::PyWmmParams>()?;
    m.add_class::<wmm::PyWmm>()?;
    m.add_class::<controller::PyAgentController>()?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_single, m)?)?;
    m.add_function(wrap_pyfunction!(sim::resolve_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sim::preset, m)?)?;
    m.add_function(wrap_pyfunction!(sim::grasp_description, m)?)?;
    m.add_function(wrap_pyfunction!(sim::internal_forces, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
