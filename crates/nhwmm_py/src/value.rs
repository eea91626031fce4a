//! Python objects <-> `nhwmm_core::config::Value` (dicts, lists, numbers, strings, booleans).

use crate::errors::to_pyerr;
use nhwmm_core::config::Value;
use nhwmm_core::Error;
use numpy::PyUntypedArray;
use pyo3::exceptions::PyOverflowError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// The deepest nesting of tables and lists a configuration may have (a scenario needs 4).
pub const MAX_DEPTH: usize = 64;

fn config_err(path: &str, message: String) -> PyErr {
    to_pyerr(Error::Config {
        key: if path.is_empty() {
            "<root>".into()
        } else {
            path.to_string()
        },
        message,
    })
}

/// Converts a Python object; `path` names it in errors. Nesting deeper than [`MAX_DEPTH`],
/// complex numbers, numpy booleans and integers beyond the float range are refused.
pub fn from_py(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    convert(obj, path, 0)
}

fn number(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    match obj.extract::<f64>() {
        Ok(v) => Ok(Value::Number(v)),
        Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => Err(config_err(
            path,
            "integer too large (beyond the float range, about 1.8e308)".into(),
        )),
        Err(e) => Err(e),
    }
}

fn convert(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<Value> {
    if depth > MAX_DEPTH {
        return Err(config_err(
            path,
            format!("nested more than {MAX_DEPTH} levels deep"),
        ));
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() || obj.is_instance_of::<PyFloat>() {
        return number(obj, path);
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(Value::Text(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut entries = Vec::with_capacity(d.len());
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| config_err(path, "keys must be strings".into()))?;
            let sub = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            entries.push((key, convert(&v, &sub, depth + 1)?));
        }
        return Ok(Value::Table(entries));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            items.push(convert(&v?, &format!("{path}[{i}]"), depth + 1)?);
        }
        return Ok(Value::List(items));
    }
    if obj.is_instance_of::<PyComplex>() {
        return Err(config_err(
            path,
            "expected a real number, got a complex one".into(),
        ));
    }
    if let Ok(dtype) = obj.getattr("dtype") {
        // numpy arrays and scalars: real numbers only, nested as lists by dimension
        let kind: String = dtype.getattr("kind")?.extract()?;
        if !(kind == "i" || kind == "u" || kind == "f") {
            return Err(config_err(
                path,
                format!("expected real numbers, got numpy dtype {}", dtype.str()?),
            ));
        }
        if obj.cast::<PyUntypedArray>().is_ok() {
            let arr = crate::conv::real_array(path, obj)?;
            let a = arr.as_array();
            return Ok(nest(&a.view()));
        }
        return number(obj, path);
    }
    Err(config_err(
        path,
        format!("unsupported value of type {}", obj.get_type().name()?),
    ))
}

/// An n-d array as nested lists (a 0-d array as a number).
fn nest(a: &numpy::ndarray::ArrayViewD<'_, f64>) -> Value {
    use numpy::ndarray::Axis;
    match a.ndim() {
        0 => Value::Number(a.iter().next().copied().unwrap_or(f64::NAN)),
        1 => Value::List(a.iter().map(|v| Value::Number(*v)).collect()),
        _ => Value::List(a.axis_iter(Axis(0)).map(|sub| nest(&sub)).collect()),
    }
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
