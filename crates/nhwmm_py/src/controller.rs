//! `nhwmm.AgentController`: one agent's low-level controller (eqs. 14-19) as a Python value.

use crate::conv::{matrix, vector_out};
use crate::errors::IntoPy;
use crate::value::from_py;
use crate::wmm::PyWmmParams;
use nhwmm_core::control::AgentController;
use nhwmm_core::math::Vec2;
use nhwmm_core::scenario::agent_gains_from_value;
use nhwmm_core::signals::{AgentCommand, PointReference, Sensors};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// One agent's controller: end-effector hybrid impedance (eq. 15) as the primary task, the base's
/// look-ahead point in the null space (eqs. 16-19). It sees only what it is given.
#[pyclass(name = "AgentController", module = "nhwmm._core")]
pub struct PyAgentController {
    inner: AgentController,
}

fn point(name: &str, obj: Option<&Bound<'_, PyAny>>) -> PyResult<PointReference> {
    let Some(obj) = obj else {
        return Ok(PointReference::default());
    };
    let m = matrix::<2, 3>(name, obj)?;
    Ok(PointReference {
        position: m.column(0).into(),
        velocity: m.column(1).into(),
        acceleration: m.column(2).into(),
    })
}

#[pymethods]
impl PyAgentController {
    /// `model`: what the controller believes the agent is; `gains`: the `control` keys of a
    /// scenario (ee_kp, ee_kv, ee_kf, base_kp, base_kv, null_space, force_filter_time,
    /// singularity_threshold); `dt`: the control period, s.
    #[new]
    #[pyo3(signature = (model = None, gains = None, dt = 1e-3))]
    fn new(
        model: Option<PyWmmParams>,
        gains: Option<&Bound<'_, PyAny>>,
        dt: f64,
    ) -> PyResult<Self> {
        let g = match gains {
            Some(g) => agent_gains_from_value(&from_py(g, "control")?).py_err()?,
            None => Default::default(),
        };
        let m = model.map(|m| m.inner).unwrap_or_default();
        Ok(PyAgentController {
            inner: AgentController::new(m, g, dt).py_err()?,
        })
    }

    /// Torques for the sensed state. `ee` and `base` are (2, 3) arrays whose columns are the
    /// desired position, velocity and acceleration (default zero); `ee_force` the desired force
    /// of the end-effector on the payload, `wrist_force` the measured one (both default zero).
    /// Returns a dict: tau (4,), ee_acceleration (2,), ee_condition, base_condition.
    #[pyo3(signature = (q, nu, ee = None, base = None, ee_force = None, wrist_force = None))]
    #[allow(clippy::too_many_arguments)] // the Python signature
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        nu: &Bound<'py, PyAny>,
        ee: Option<&Bound<'py, PyAny>>,
        base: Option<&Bound<'py, PyAny>>,
        ee_force: Option<&Bound<'py, PyAny>>,
        wrist_force: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let two = |name: &str, o: Option<&Bound<'py, PyAny>>| -> PyResult<Vec2> {
            o.map_or(Ok(Vec2::zeros()), |o| matrix::<2, 1>(name, o))
        };
        let sensors = Sensors {
            q: matrix::<7, 1>("q", q)?,
            nu: matrix::<4, 1>("nu", nu)?,
            wrist_force: two("wrist_force", wrist_force)?,
        };
        let cmd = AgentCommand {
            ee: point("ee", ee)?,
            ee_force: two("ee_force", ee_force)?,
            base: point("base", base)?,
        };
        let out = self.inner.control(&sensors, &cmd).py_err()?;
        let d = PyDict::new(py);
        d.set_item(
            "tau",
            vector_out(py, "q, nu, ee, base, ee_force, wrist_force", &out.tau)?,
        )?;
        d.set_item(
            "ee_acceleration",
            vector_out(
                py,
                "q, nu, ee, base, ee_force, wrist_force",
                &out.ee_acceleration,
            )?,
        )?;
        d.set_item("ee_condition", out.ee_condition)?;
        d.set_item("base_condition", out.base_condition)?;
        Ok(d)
    }

    /// Forgets the wrist-force filter's state.
    fn reset(&mut self) {
        self.inner.reset();
    }
}
