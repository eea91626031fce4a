"""The paper's case studies and N-agent formations, run through the Python API, with the
behaviour the paper reports (Figures 7-10) checked on the numbers."""

from __future__ import annotations

import numpy as np
import pytest

import nhwmm


@pytest.fixture(scope="module")
def case1() -> nhwmm.Result:
    return nhwmm.simulate(nhwmm.paper_case1())


@pytest.fixture(scope="module")
def case2() -> nhwmm.Result:
    return nhwmm.simulate(nhwmm.paper_case2())


def test_case1_payload_converges_within_2_s(case1: nhwmm.Result) -> None:
    m = case1.metrics()
    assert m["initial_payload_error"] == pytest.approx(0.05 * np.sqrt(2), rel=1e-9)
    assert m["payload_error_2s"] < 5e-4 * m["initial_payload_error"]  # measured: 4.3e-5


def test_case1_every_agent_converges_within_4_s(case1: nhwmm.Result) -> None:
    t = case1.t
    late = t >= 4.0
    for i in range(case1.n_agents):
        assert case1.ee_error(i)[late].max() < 5e-5  # measured: 5.2e-6
        assert case1.base_error(i)[late].max() < 5e-5  # measured: 1.5e-6


def test_case1_internal_force_settles_at_its_set_point(case1: nhwmm.Result) -> None:
    err = case1.internal_force_error()
    t = case1.t
    assert np.abs(err[t >= 1.0]).max() < 2e-3  # N, after the initial transient; measured: 2.1e-4
    assert np.abs(case1.internal_force_desired[0, 0]) > 1.0  # a real squeeze, not zero


def test_case1_closure_and_grasp_forces(case1: nhwmm.Result) -> None:
    assert case1.closure_residual.max() < 1e-12  # measured: 7.1e-14
    # the measured grasp forces follow the distributed set points once the payload tracks
    late = case1.t >= 4.0
    diff = case1.grasp_force[late] - case1.grasp_force_desired[late]
    assert np.abs(diff).max() < 2e-3  # N; measured: 1.9e-4


def test_case2_is_bounded_but_worse(case1: nhwmm.Result, case2: nhwmm.Result) -> None:
    m1, m2 = case1.metrics(), case2.metrics()
    # measured: 1.4e-4 vs 2.6e-6 m; ee 2.1e-4 m
    assert m2["payload_rms_error_after_4s"] > 20 * m1["payload_rms_error_after_4s"]
    assert m2["payload_rms_error_after_4s"] < 1.5e-3
    assert max(m2["ee_max_error_after_4s"]) < 2e-3
    assert m2["internal_force_settled_error"] > m1["internal_force_settled_error"]
    assert np.isfinite(case2.q).all()


@pytest.mark.parametrize("n", [3, 4, 6, 8])
def test_formations_converge(n: int) -> None:
    r = nhwmm.simulate(nhwmm.formation(n).replace(duration=6.0, record_every=10))
    late = r.t >= 4.0
    # measured (N = 3..8): payload <= 4.3e-6, ee <= 7.1e-6, base <= 9.6e-6, closure <= 1.5e-13
    assert r.payload_error()[late].max() < 5e-5
    for i in range(n):
        assert r.ee_error(i)[late].max() < 1e-4
        assert r.base_error(i)[late].max() < 1e-4
    assert r.closure_residual.max() < 2e-12


def test_batches_are_bitwise_identical_whatever_the_thread_count() -> None:
    scenarios = [nhwmm.paper_case1().replace(duration=1.0), nhwmm.formation(3).replace(duration=1.0)] * 3
    one = nhwmm.simulate_many(scenarios, threads=1)
    many = nhwmm.simulate_many(scenarios, threads=2)
    # three case I runs: the first two side by side in the SIMD lanes, the third alone (on the
    # scalar path, as auto runs two agents); the three formation(3) runs in one batch of 9
    # agents in the lanes
    kernels = [r.meta["kernel"] for r in one]
    lanes = kernels[0]
    assert lanes != "scalar" and kernels == [lanes, lanes, lanes, lanes, "scalar", lanes]
    alone = [nhwmm.simulate(s.replace(kernel=k)) for s, k in zip(scenarios, kernels)]
    for a, b in zip(one, many):
        assert a.meta["kernel"] == b.meta["kernel"]
        for name in a.signal_names:
            assert np.array_equal(a[name], b[name]), name
    for a, b in zip(one, alone):
        for name in a.signal_names:
            assert np.array_equal(a[name], b[name]), name


def test_grasp_description_from_python() -> None:
    grasps = np.array([[0.0, 0.2], [0.0, -0.2]])
    d = nhwmm.grasp_description(grasps, 0.3)
    assert np.allclose(d["G"] @ d["G_inv"], np.eye(4), atol=1e-12)
    assert np.abs(d["W"] @ d["E"]).max() < 1e-13
    # a squeeze of 5 N: equal and opposite forces along the bar, pushing inward
    u = d["E"][2:, 0]  # unit vector from grasp 0 to grasp 1 (world frame)
    forces = np.array([5.0 * u, -5.0 * u])
    assert nhwmm.internal_forces(grasps, 0.3, forces) == pytest.approx([-5.0], abs=1e-12)
    with pytest.raises(nhwmm.ScenarioError):
        nhwmm.grasp_description(np.zeros((2, 2)), 0.0)


@pytest.mark.parametrize("n", [2, 5, 12])
def test_formation_bases_clear_each_other(n: int) -> None:
    r = nhwmm.simulate(nhwmm.formation(n).replace(duration=20.0, record_every=50))
    base = r.q[:, :, :2]  # base CMs, (T, N, 2)
    gaps = np.linalg.norm(base[:, :, None, :] - base[:, None, :, :], axis=-1)
    gaps[:, np.arange(n), np.arange(n)] = np.inf
    # a base is about 0.35 m long and 0.34 m wide: keep 0.5 m between centres
    assert gaps.min() > 0.5


def test_work_energy_balance_of_the_controlled_closed_chain() -> None:
    """E(t) - E(0) equals the motors' work: the grasp joints and the rolling constraints do no
    work, so everything the controllers put in shows up as kinetic energy (Drake-style check)."""
    r = nhwmm.simulate(nhwmm.paper_case1().replace(duration=5.0))
    dt = np.diff(r.t)
    # torques are held over each control period; the trapezoid rule on nu is O(dt^2)
    power_k = np.einsum("tij,tij->t", r.tau[:-1], r.nu[:-1])
    power_k1 = np.einsum("tij,tij->t", r.tau[:-1], r.nu[1:])
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power_k + power_k1) * dt)])
    energy = r.kinetic_energy - r.kinetic_energy[0]
    scale = np.abs(work).max()
    assert scale > 0.01  # the motors did real work (J)
    assert np.abs(energy - work).max() < 1e-6 * scale  # measured: 4.5e-8


def test_runs_release_the_gil(count_while) -> None:
    """Another Python thread runs while a simulation runs in Rust (see conftest's
    ``_count_while``)."""
    cfg = nhwmm._core.preset("formation", 64)
    cfg["duration"] = 1.0
    cfg["record_every"] = 10**6
    assert count_while(lambda: nhwmm._core.simulate(cfg)) > 100  # about 0.05 s of Rust
