//! One Python exception per core error, all under `nhwmm.errors.NhwmmError` (defined in Python).

use nhwmm_core::Error;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

fn class_name(e: &Error) -> &'static str {
    match e {
        Error::InvalidParameter { .. } => "ParameterError",
        Error::NonFinite { .. } => "NonFiniteError",
        Error::SizeMismatch { .. } => "ShapeError",
        Error::Config { .. } => "ConfigError",
        Error::TooFewAgents { .. }
        | Error::DegenerateGrasp { .. }
        | Error::Unreachable { .. }
        | Error::OutOfReach { .. }
        | Error::BaseCusp { .. } => "ScenarioError",
        Error::Infeasible { .. } => "ScenarioError",
        Error::Singular { .. } => "SingularError",
        Error::Diverged { .. } => "DivergenceError",
        Error::Interrupted { .. } => "RunInterrupted",
        Error::OutOfMemory { .. } => "MemoryLimitError",
        _ => "NhwmmError",
    }
}

/// Builds the Python exception for `e` (with `args` for the exception's constructor).
pub fn to_pyerr_with(py: Python<'_>, e: &Error, args: Bound<'_, PyTuple>) -> PyErr {
    let class = py
        .import("nhwmm.errors")
        .and_then(|m| m.getattr(class_name(e)));
    match class.and_then(|c| c.call1(args)) {
        Ok(obj) => PyErr::from_value(obj),
        Err(err) => err,
    }
}

/// Converts a core error into its Python exception.
pub fn to_pyerr(e: Error) -> PyErr {
    Python::attach(|py| match PyTuple::new(py, [e.to_string()]) {
        Ok(args) => to_pyerr_with(py, &e, args),
        Err(_) => PyRuntimeError::new_err(e.to_string()),
    })
}

/// `Result<T, Error>` to `PyResult<T>`.
pub trait IntoPy<T> {
    fn py_err(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for Result<T, Error> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(to_pyerr)
    }
}
