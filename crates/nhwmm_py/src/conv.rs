//! numpy <-> nalgebra at the boundary, with dtype, shape and finiteness checks that name the
//! argument.

use crate::errors::to_pyerr;
use nalgebra::SMatrix;
use nhwmm_core::math::Vec2;
use nhwmm_core::Error;
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyComplex;

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn bad_dtype(name: &str, got: String) -> PyErr {
    to_pyerr(Error::SizeMismatch {
        quantity: name.into(),
        expected: "real numbers (an int or float array)".into(),
        got,
    })
}

/// Any array-like as a float64 array: float64 arrays as they are, integer and other float
/// arrays converted; complex, boolean, object and string data refused, naming `name` and the
/// dtype (numpy would drop imaginary parts with only a warning).
pub fn real_array<'py>(
    name: &str,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'py, f64>>() {
        return Ok(a);
    }
    let np = obj.py().import("numpy")?;
    let arr = if obj.cast::<PyUntypedArray>().is_ok() {
        obj.clone()
    } else {
        if obj.is_instance_of::<PyComplex>() {
            return Err(bad_dtype(name, "a complex number".into()));
        }
        match np.call_method1("asarray", (obj,)) {
            Ok(a) => a,
            Err(_) => return Err(bad_dtype(name, obj.get_type().name()?.to_string())),
        }
    };
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !(kind == "i" || kind == "u" || kind == "f") {
        let dtype = arr.getattr("dtype")?.str()?.to_string();
        return Err(bad_dtype(name, format!("dtype {dtype}")));
    }
    let converted = arr.call_method1("astype", ("float64",))?;
    converted
        .extract::<PyReadonlyArrayDyn<'py, f64>>()
        .map_err(|_| {
            bad_dtype(
                name,
                obj.get_type().name().map_or("?".into(), |n| n.to_string()),
            )
        })
}

/// Reads a real array of exactly `R` x `C` entries (a vector when `C == 1`, shape `(R,)`).
pub fn matrix<const R: usize, const C: usize>(
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<SMatrix<f64, R, C>> {
    let arr = real_array(name, obj)?;
    let shape = arr.shape().to_vec();
    let expected: Vec<usize> = if C == 1 { vec![R] } else { vec![R, C] };
    if shape != expected {
        return Err(to_pyerr(Error::SizeMismatch {
            quantity: name.into(),
            expected: format!("shape {}", shape_str(&expected)),
            got: format!("shape {}", shape_str(&shape)),
        }));
    }
    let view = arr.as_array();
    let mut m = SMatrix::<f64, R, C>::zeros();
    for (idx, v) in view.indexed_iter() {
        let (r, c) = if C == 1 {
            (idx[0], 0)
        } else {
            (idx[0], idx[1])
        };
        m[(r, c)] = *v;
    }
    if !m.iter().all(|v| v.is_finite()) {
        return Err(to_pyerr(Error::NonFinite {
            quantity: name.into(),
        }));
    }
    Ok(m)
}

/// Reads a real, finite `(N, 2)` array of points (exactly two dimensions).
pub fn points(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<Vec2>> {
    let arr = real_array(name, obj)?;
    let a = arr.as_array();
    if a.ndim() != 2 || a.shape()[1] != 2 {
        return Err(to_pyerr(Error::SizeMismatch {
            quantity: name.into(),
            expected: "shape (N, 2)".into(),
            got: format!("shape {}", shape_str(a.shape())),
        }));
    }
    if !a.iter().all(|v| v.is_finite()) {
        return Err(to_pyerr(Error::NonFinite {
            quantity: name.into(),
        }));
    }
    let n = a.shape()[0];
    Ok((0..n).map(|r| Vec2::new(a[[r, 0]], a[[r, 1]])).collect())
}

/// Refuses a result that overflowed, naming the `inputs` it came from.
pub fn check_result<'a>(inputs: &str, values: impl IntoIterator<Item = &'a f64>) -> PyResult<()> {
    if values.into_iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(to_pyerr(Error::NonFinite {
            quantity: format!("result for inputs {inputs} (too large)"),
        }))
    }
}

/// A vector as a 1-D numpy array (refused if not finite: see [`check_result`]).
pub fn vector_out<'py, const R: usize>(
    py: Python<'py>,
    inputs: &str,
    v: &SMatrix<f64, R, 1>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    check_result(inputs, v.iter())?;
    Ok(PyArray1::from_slice(py, v.as_slice()))
}

/// A matrix as a 2-D numpy array (row-major copy; refused if not finite).
pub fn matrix_out<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    inputs: &str,
    m: &SMatrix<f64, R, C>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    check_result(inputs, m.iter())?;
    Ok(Array2::from_shape_fn((R, C), |(r, c)| m[(r, c)]).into_pyarray(py))
}

/// A row-major buffer of shape `shape` as a numpy array.
pub fn buffer_out<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let arr = PyArray1::from_vec(py, data);
    Ok(arr.reshape(shape.to_vec())?.into_any())
}
