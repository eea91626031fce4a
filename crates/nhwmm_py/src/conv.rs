//! numpy <-> nalgebra at the boundary, with shape and finiteness checks that name the argument.

use crate::errors::to_pyerr;
use nalgebra::SMatrix;
use nhwmm_core::Error;
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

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

/// Reads a float64 array of exactly `R` x `C` entries (a vector when `C == 1`, shape `(R,)`).
pub fn matrix<const R: usize, const C: usize>(
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<SMatrix<f64, R, C>> {
    let arr: PyReadonlyArrayDyn<'_, f64> = match obj.extract() {
        Ok(a) => a,
        Err(_) => {
            // lists, tuples, other dtypes: let numpy convert, then check
            let np = obj.py().import("numpy")?;
            let converted = np.call_method1("asarray", (obj, "float64"));
            match converted.and_then(|c| {
                c.extract::<PyReadonlyArrayDyn<'_, f64>>()
                    .map_err(PyErr::from)
            }) {
                Ok(a) => a,
                Err(_) => {
                    return Err(to_pyerr(Error::SizeMismatch {
                        quantity: name.into(),
                        expected: "an array of float64".into(),
                        got: obj.get_type().name()?.to_string(),
                    }))
                }
            }
        }
    };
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

/// A vector as a 1-D numpy array.
pub fn vector_out<'py, const R: usize>(
    py: Python<'py>,
    v: &SMatrix<f64, R, 1>,
) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

/// A matrix as a 2-D numpy array (row-major copy).
pub fn matrix_out<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((R, C), |(r, c)| m[(r, c)]).into_pyarray(py)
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
