//! `nhwmm._core`: the PyO3 layer over `nhwmm_core`. Thin: converts, checks shapes, maps errors,
//! releases the GIL for whole runs. No physics here.

mod conv;
mod errors;
mod wmm;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<wmm::PyWmmParams>()?;
    m.add_class::<wmm::PyWmm>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
