"""Bad input gives a named Python exception (never a panic, an abort or silent NaN)."""

from __future__ import annotations

import numpy as np
import pytest

import nhwmm

Q = np.array([0.1, -0.2, 0.3, 0.0, 0.0, 0.5, -0.7])
NU = np.array([0.1, 0.2, -0.1, 0.3])


@pytest.fixture
def wmm() -> nhwmm.Wmm:
    return nhwmm.Wmm(nhwmm.WmmParams())


@pytest.mark.parametrize(
    "method, args",
    [
        ("mass_matrix", (Q,)),
        ("bias_forces", (Q, np.zeros(7))),
        ("pfaffian", (Q,)),
        ("null_space_basis", (Q,)),
        ("reduced_mass_matrix", (Q,)),
        ("reduced_bias", (Q, NU)),
        ("ee_position", (Q,)),
        ("ee_jacobian", (Q,)),
        ("ee_jacobian_dot_nu", (Q, NU)),
        ("lookahead_position", (Q,)),
        ("lookahead_jacobian", (Q,)),
        ("forward_dynamics", (Q, NU, np.zeros(4), np.zeros(2))),
    ],
)
def test_every_function_rejects_nan_and_wrong_shapes(wmm: nhwmm.Wmm, method: str, args: tuple) -> None:
    f = getattr(wmm, method)
    out = f(*args)
    assert np.isfinite(out).all()
    for k in range(len(args)):
        bad = list(args)
        bad[k] = np.append(args[k], 0.0)
        with pytest.raises(nhwmm.ShapeError, match=r"expected shape \(\d+,\), got shape \(\d+,\)"):
            f(*bad)
        bad[k] = args[k].copy()
        bad[k][0] = np.nan
        with pytest.raises(nhwmm.NonFiniteError, match="NaN or infinity"):
            f(*bad)
        bad[k] = np.ones((2, 2))
        with pytest.raises(ValueError):
            f(*bad)


def test_lists_are_accepted_and_strings_are_not(wmm: nhwmm.Wmm) -> None:
    assert np.allclose(wmm.ee_position(list(Q)), wmm.ee_position(Q))
    with pytest.raises(nhwmm.ShapeError):
        wmm.ee_position("not an array")


@pytest.mark.parametrize("field", ["base_mass", "link1_mass", "wheel_radius", "link2_length", "half_track"])
def test_non_physical_parameters_name_the_field(field: str) -> None:
    for value in (-1.0, 0.0, float("nan")):
        with pytest.raises(nhwmm.ParameterError, match=field):
            nhwmm.WmmParams(**{field: value})


def test_unknown_parameter_is_rejected() -> None:
    with pytest.raises(nhwmm.ConfigError, match="link3_mass"):
        nhwmm.WmmParams(link3_mass=1.0)
    with pytest.raises(nhwmm.ConfigError, match="base_mass"):
        nhwmm.WmmParams(base_mass="heavy")


def test_params_round_trip() -> None:
    p = nhwmm.WmmParams(half_track=0.2)
    assert p.half_track == 0.2
    assert nhwmm.WmmParams(**p.to_dict()) == p
    assert p.replace(link1_mass=3.0).link1_mass == 3.0
    with pytest.raises(AttributeError):
        p.no_such_field


def test_bad_scenarios() -> None:
    with pytest.raises(nhwmm.ScenarioError, match="at least 2 agents"):
        nhwmm.Scenario.from_dict({"agents": [{"grasp": [0.0, 0.2]}]})
    with pytest.raises(nhwmm.ScenarioError, match="coincide"):
        nhwmm.paper_case1().replace({"agents.1.grasp": [0.0, 0.2]})
    with pytest.raises(nhwmm.ScenarioError, match="agent 1"):
        nhwmm.paper_case1().replace({"agents.1.base_start": [0.0, -3.0]})
    with pytest.raises(nhwmm.ConfigError, match="payload.mas"):
        nhwmm.Scenario.from_dict({"payload": {"mas": 2.0}})
    with pytest.raises(nhwmm.ConfigError, match="dt"):
        nhwmm.Scenario.from_dict({"dt": "fast"})
    with pytest.raises(nhwmm.ParameterError, match="payload.mass"):
        nhwmm.Scenario.from_dict({"payload": {"mass": -2.0}})
    with pytest.raises(nhwmm.ParameterError, match="agents\\[0\\].params.link1_mass"):
        nhwmm.Scenario.from_dict({"agents": [{"params": {"link1_mass": -1.0}}, {}]})


def test_divergence_keeps_what_was_computed() -> None:
    with pytest.raises(nhwmm.DivergenceError) as info:
        nhwmm.simulate(nhwmm.paper_case1().replace(dt=0.05))
    e = info.value
    assert e.time > 0 and e.quantity
    r = e.result
    assert 0 < r.n_samples < 401
    assert np.isfinite(r.q).all() and np.isfinite(r.payload_pose).all()


def test_errors_are_ordinary_exceptions() -> None:
    # a Rust panic would surface as pyo3's PanicException, a BaseException that `except
    # Exception` misses; every nhwmm error is an Exception
    for cls in (nhwmm.ShapeError, nhwmm.DivergenceError, nhwmm.SingularError):
        assert issubclass(cls, nhwmm.NhwmmError) and issubclass(cls, Exception)


def test_runs_too_large_to_record_are_refused_before_allocating() -> None:
    with pytest.raises(nhwmm.ParameterError, match="record_every"):
        nhwmm.simulate(nhwmm.paper_case1().replace(duration=1e7))
    with pytest.raises(nhwmm.ParameterError, match="duration"):
        nhwmm.simulate_single(duration=1e9)


def test_zero_and_one_agents_are_refused() -> None:
    for agents in ([], [{"grasp": [0.0, 0.2]}]):
        with pytest.raises(nhwmm.ScenarioError, match="at least 2 agents"):
            nhwmm.Scenario.from_dict({"agents": agents})
    with pytest.raises(nhwmm.ScenarioError, match="at least 2 agents"):
        nhwmm.formation(0)


@pytest.mark.parametrize("kw, name", [({"dt": 0.0}, "dt"), ({"dt": float("nan")}, "dt"),
                                       ({"duration": -1.0}, "duration"),
                                       ({"record_every": 0}, "record_every")])
def test_single_run_settings_are_checked(kw: dict, name: str) -> None:
    with pytest.raises(nhwmm.ParameterError, match=name):
        nhwmm.simulate_single(**kw)


@pytest.mark.parametrize("key, value", [("dt", 0.0), ("dt", -1e-3), ("duration", 0.0),
                                         ("record_every", 0)])
def test_collective_run_settings_are_checked(key: str, value: float) -> None:
    with pytest.raises(nhwmm.ParameterError, match=key):
        nhwmm.simulate({key: value})
