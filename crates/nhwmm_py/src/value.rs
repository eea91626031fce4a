//! Python objects <-> `nhwmm_core::config::Value` (dicts, lists, numbers, strings, booleans).

use crate::errors::to_pyerr;
use nhwmm_core::config::Value;
use nhwmm_core::Error;
use numpy::PyReadonlyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// Converts a Python object; `path` names it in errors.
pub fn from_py(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() || obj.is_instance_of::<PyFloat>() {
        return Ok(Value::Number(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(Value::Text(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut entries = Vec::with_capacity(d.len());
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                to_pyerr(Error::Config {
                    key: path.to_string(),
                    message: "keys must be strings".into(),
                })
            })?;
            let sub = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            entries.push((key, from_py(&v, &sub)?));
        }
        return Ok(Value::Table(entries));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            items.push(from_py(&v?, &format!("{path}[{i}]"))?);
        }
        return Ok(Value::List(items));
    }
    if let Ok(arr) = obj.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        return Ok(Value::List(
            arr.as_array().iter().map(|v| Value::Number(*v)).collect(),
        ));
    }
    // numpy scalars and other numbers
    if let Ok(v) = obj.extract::<f64>() {
        return Ok(Value::Number(v));
    }
    Err(to_pyerr(Error::Config {
        key: if path.is_empty() {
            "<root>".into()
        } else {
            path.to_string()
        },
        message: format!("unsupported value of type {}", obj.get_type().name()?),
    }))
}

/// Converts a Value into plain Python objects (dict, list, float, str, bool).
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(x) => PyFloat::new(py, *x).into_any(),
        Value::Text(s) => PyString::new(py, s).into_any(),
        Value::List(items) => {
            let l = PyList::empty(py);
            for it in items {
                l.append(to_py(py, it)?)?;
            }
            l.into_any()
        }
        Value::Table(entries) => {
            let d = PyDict::new(py);
            for (k, it) in entries {
                d.set_item(k, to_py(py, it)?)?;
            }
            d.into_any()
        }
    })
}
