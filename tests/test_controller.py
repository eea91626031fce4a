"""The agent controller as a Python value: the same torques the simulation applies, finite at
a singular arm, errors for bad gains."""

from __future__ import annotations

import numpy as np
import pytest

import nhwmm


def test_controller_reproduces_the_simulated_first_command() -> None:
    r = nhwmm.simulate_single(duration=0.01)
    ctrl = nhwmm.AgentController(nhwmm.WmmParams())
    w = 0.2 * np.pi
    # the default single-agent command at t = 0: robot 1's end-effector sinusoid and base line
    ee = np.array([[0.5, 0.1, 0.0], [0.2, 0.25 * w, 0.0]])
    base = np.array([[0.0, 0.1, 0.0], [0.5, 0.0, 0.0]])
    assert np.allclose(ee[:, 0], r.ee_desired[0], atol=1e-15)
    out = ctrl.control(r.q[0], r.nu[0], ee=ee, base=base)
    assert out["tau"] == pytest.approx(r.tau[0], rel=1e-12, abs=1e-12)
    assert out["ee_condition"] == pytest.approx(r.ee_condition[0], rel=1e-12)


def test_stretched_arm_is_finite_and_reported() -> None:
    ctrl = nhwmm.AgentController(gains={"singularity_threshold": 1e-3})
    q = np.array([0.0, 0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0])
    wmm = nhwmm.Wmm()
    target = wmm.ee_position(q) + np.array([0.0, 0.05])
    out = ctrl.control(q, np.array([0.5, -0.5, 0.2, 0.0]), ee=np.column_stack([target, [0, 0], [0, 0]]))
    assert np.isfinite(out["tau"]).all() and np.abs(out["tau"]).max() < 1e4
    assert out["base_condition"] > 1e6


def test_bad_gains_and_shapes() -> None:
    with pytest.raises(nhwmm.ConfigError, match="ee_kpp"):
        nhwmm.AgentController(gains={"ee_kpp": 1.0})
    with pytest.raises(nhwmm.ParameterError, match="ee_kp"):
        nhwmm.AgentController(gains={"ee_kp": -1.0})
    ctrl = nhwmm.AgentController()
    with pytest.raises(nhwmm.ShapeError, match="ee"):
        ctrl.control(np.zeros(7), np.zeros(4), ee=np.zeros((2, 2)))
    with pytest.raises(nhwmm.NonFiniteError, match="nu"):
        ctrl.control(np.zeros(7), np.array([0.0, np.nan, 0.0, 0.0]))


def test_force_feedforward_forms_agree_only_when_the_force_is_at_its_set_point() -> None:
    # tau_1 = J^T (... + F_ff) with F_ff = F_d ("desired") or F_E ("measured"): bitwise the same
    # torques when the wrist reads F_d, different ones otherwise (the exact closed-loop effect of
    # both forms is checked in Rust: control::agent::tests)
    q = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.8, -1.2])
    nu = np.array([0.5, -0.3, 0.2, 0.1])
    fd, fe = np.array([2.0, -1.0]), np.array([-1.0, 3.0])
    gains = {"force_filter_time": 0.0, "null_space": "paper"}
    desired = nhwmm.AgentController(gains=gains)
    measured = nhwmm.AgentController(gains={**gains, "force_feedforward": "measured"})
    same = [c.control(q, nu, ee_force=fd, wrist_force=fd)["tau"] for c in (desired, measured)]
    assert np.array_equal(same[0], same[1])
    differ = [c.control(q, nu, ee_force=fd, wrist_force=fe)["tau"] for c in (desired, measured)]
    assert np.abs(differ[1] - differ[0]).max() > 0.1
    with pytest.raises(nhwmm.ConfigError, match="force_feedforward"):
        nhwmm.AgentController(gains={"force_feedforward": "both"})
