//! `nhwmm.WmmParams` and `nhwmm.Wmm`: one agent's model terms, thin wrappers over `nhwmm_core::model`.

use crate::conv::{matrix, matrix_out, vector_out};
use crate::errors::{to_pyerr, IntoPy};
use nhwmm_core::math::{Nu, Vec2, Q};
use nhwmm_core::model::{self, WmmParams, PARAM_NAMES};
use nhwmm_core::Error;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Physical parameters of one NH-WMM (SI units). Keyword arguments override the defaults.
#[pyclass(name = "WmmParams", module = "nhwmm._core", from_py_object)]
#[derive(Clone)]
#[repr(transparent)]
pub struct PyWmmParams {
    pub inner: WmmParams,
}

/// Applies `kwargs` to `p`, rejecting unknown names and values that are not real numbers
/// (booleans included, as scenario dicts do), then validates.
pub fn params_from_kwargs(
    mut p: WmmParams,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<WmmParams> {
    if let Some(kw) = kwargs {
        for (k, v) in kw.iter() {
            let key: String = k.extract()?;
            // the scenario reader's rules: real numbers only (no booleans, complex, huge ints)
            let value = match crate::value::from_py(&v, &key)? {
                nhwmm_core::config::Value::Number(x) => x,
                _ => {
                    return Err(to_pyerr(Error::Config {
                        key,
                        message: format!("expected a number, got {}", v.get_type().name()?),
                    }))
                }
            };
            p.set(&key, value).py_err()?;
        }
    }
    p.validate().py_err()?;
    Ok(p)
}

#[pymethods]
impl PyWmmParams {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyWmmParams {
            inner: params_from_kwargs(WmmParams::default(), kwargs)?,
        })
    }

    fn __getattr__(&self, name: &str) -> PyResult<f64> {
        self.inner.get(name).ok_or_else(|| {
            pyo3::exceptions::PyAttributeError::new_err(format!("WmmParams has no field `{name}`"))
        })
    }

    /// A copy with some fields changed.
    #[pyo3(signature = (**kwargs))]
    fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyWmmParams {
            inner: params_from_kwargs(self.inner, kwargs)?,
        })
    }

    /// The fields as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for name in PARAM_NAMES {
            d.set_item(name, self.inner.get(name))?;
        }
        Ok(d)
    }

    /// The field names, in order.
    #[staticmethod]
    fn field_names<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, PARAM_NAMES)
    }

    fn __dir__(&self) -> Vec<&'static str> {
        let mut v: Vec<&'static str> = PARAM_NAMES.to_vec();
        v.extend(["replace", "to_dict", "field_names"]);
        v
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        let fields: Vec<String> = PARAM_NAMES
            .iter()
            .map(|n| format!("{n}={}", self.inner.get(n).unwrap_or(f64::NAN)))
            .collect();
        format!("WmmParams({})", fields.join(", "))
    }
}

/// One NH-WMM's model: M, V, A, S, reduced dynamics, task kinematics (see `nhwmm_core::model`).
#[pyclass(name = "Wmm", module = "nhwmm._core")]
pub struct PyWmm {
    p: WmmParams,
}

fn q7(q: &Bound<'_, PyAny>) -> PyResult<Q> {
    matrix::<7, 1>("q", q)
}
fn nu4(nu: &Bound<'_, PyAny>) -> PyResult<Nu> {
    matrix::<4, 1>("nu", nu)
}

#[pymethods]
impl PyWmm {
    #[new]
    #[pyo3(signature = (params = None))]
    fn new(params: Option<PyWmmParams>) -> PyResult<Self> {
        let p = params.map(|p| p.inner).unwrap_or_default();
        p.validate().py_err()?;
        Ok(PyWmm { p })
    }

    /// The parameters.
    #[getter]
    fn params(&self) -> PyWmmParams {
        PyWmmParams { inner: self.p }
    }

    /// M(q) of eq. (11), (7, 7).
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, "q", &model::mass_matrix(&self.p, &q7(q)?))
    }

    /// V(q, qdot) of eq. (11), (7,): Coriolis and centrifugal forces.
    fn bias_forces<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qdot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let qd = matrix::<7, 1>("qdot", qdot)?;
        vector_out(py, "q, qdot", &model::bias_forces(&self.p, &q7(q)?, &qd))
    }

    /// A(q) of eq. (10), (3, 7).
    fn pfaffian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, "q", &model::pfaffian(&self.p, &q7(q)?))
    }

    /// S(q), (7, 4): `qdot = S nu`, `A S = 0`.
    fn null_space_basis<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, "q", &model::null_space_basis(&self.p, &q7(q)?))
    }

    /// Sdot(q, nu), (7, 4).
    fn null_space_basis_dot<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        nu: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, nu) = (q7(q)?, nu4(nu)?);
        let phidot = (model::null_space_basis(&self.p, &q) * nu)[2];
        matrix_out(
            py,
            "q, nu",
            &model::null_space_basis_dot(&self.p, &q, phidot),
        )
    }

    /// M~ = S^T M S, (4, 4).
    fn reduced_mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, "q", &model::reduced_mass_matrix(&self.p, &q7(q)?))
    }

    /// h~ = S^T (M Sdot nu + V), (4,).
    fn reduced_bias<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        nu: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        vector_out(
            py,
            "q, nu",
            &model::reduced_bias(&self.p, &q7(q)?, &nu4(nu)?),
        )
    }

    /// End-effector position, (2,).
    fn ee_position<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        vector_out(
            py,
            "q",
            &model::end_effector(&self.p, &q7(q)?, &Nu::zeros()).position,
        )
    }

    /// J, (2, 4): d(ee)/dt = J nu.
    fn ee_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, "q", &model::ee_jacobian(&self.p, &q7(q)?))
    }

    /// Jdot nu, (2,).
    fn ee_jacobian_dot_nu<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        nu: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        vector_out(
            py,
            "q, nu",
            &model::end_effector(&self.p, &q7(q)?, &nu4(nu)?).bias,
        )
    }

    /// Position of the look-ahead point P_a, (2,).
    fn lookahead_position<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        vector_out(
            py,
            "q",
            &model::lookahead_point(&self.p, &q7(q)?, &Nu::zeros()).position,
        )
    }

    /// Phi of eq. (17), (2, 2): wheel rates to P_a velocity.
    fn lookahead_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, "q", &model::lookahead_jacobian(&self.p, &q7(q)?))
    }

    /// Kinetic energy 1/2 nu^T M~ nu, J.
    fn kinetic_energy(&self, q: &Bound<'_, PyAny>, nu: &Bound<'_, PyAny>) -> PyResult<f64> {
        let e = model::kinetic_energy(&self.p, &q7(q)?, &nu4(nu)?);
        crate::conv::check_result("q, nu", [e].iter())?;
        Ok(e)
    }

    /// nudot for motor torques `tau` (4,) and a planar force `f_ee` (2,) applied at the end-effector.
    #[pyo3(signature = (q, nu, tau, f_ee = None))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        nu: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        f_ee: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let tau = matrix::<4, 1>("tau", tau)?;
        let f = match f_ee {
            Some(f) => matrix::<2, 1>("f_ee", f)?,
            None => Vec2::zeros(),
        };
        let nud =
            model::forward_dynamics(&self.p, &q7(q)?, &nu4(nu)?, &tau, &f).ok_or_else(|| {
                to_pyerr(Error::Singular {
                    what: "reduced mass matrix M~".into(),
                })
            })?;
        vector_out(py, "q, nu, tau, f_ee", &nud)
    }

    /// Arm joint angles (theta_1, theta_2) that put the end-effector at `target` for a base at
    /// `base = (x, y, phi)`; `elbow` = +1 or -1 picks the branch.
    #[pyo3(signature = (base, target, elbow = 1.0))]
    fn arm_inverse_kinematics(
        &self,
        base: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        elbow: f64,
    ) -> PyResult<(f64, f64)> {
        let b = matrix::<3, 1>("base", base)?;
        let t = matrix::<2, 1>("target", target)?;
        model::arm_inverse_kinematics(&self.p, (b[0], b[1], b[2]), t, elbow, 0).py_err()
    }

    fn __repr__(&self) -> String {
        "Wmm(params=WmmParams(...))".into()
    }
}
