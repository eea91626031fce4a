"""Step-by-step runs (`nhwmm.Simulation`): split runs equal one `simulate()` call bitwise, the
views are the state the record holds, callbacks see and stop the run, Ctrl-C and divergence
leave a result."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import nhwmm
from nhwmm import Result, Simulation
from nhwmm.errors import DivergenceError, NonFiniteError, ParameterError, RunInterrupted


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_bitwise_equal(a: Result, b: Result) -> None:
    assert a.signal_names == b.signal_names
    for name in a.signal_names:
        assert a[name].shape == b[name].shape, name
        assert np.array_equal(_bits(a[name]), _bits(b[name])), name
    assert a.meta.keys() == b.meta.keys()
    for key, value in a.meta.items():
        if isinstance(value, np.ndarray):
            assert np.array_equal(value, b.meta[key]), key
        else:
            assert value == b.meta[key], key


CASE1 = nhwmm.paper_case1().replace(duration=0.6)
FORMATION = nhwmm.formation(5).replace(duration=0.4, record_every=7)


@pytest.mark.parametrize("scenario", [CASE1, FORMATION], ids=["case1", "formation5"])
def test_split_runs_equal_one_simulate_call_bitwise(scenario: nhwmm.Scenario) -> None:
    whole = nhwmm.simulate(scenario)
    dt, end = whole.meta["dt"], scenario.duration
    # uneven pieces, a target reached twice, times off the step grid (rounded to the nearest
    # step end), and past the end (clamped)
    for cuts in ([0.0, 0.0013, 0.1, 0.1, 0.2504, 0.35, 10.0], [end - dt, end + 0.4 * dt],
                 [1e9]):
        sim = Simulation(scenario)
        for t in cuts:
            assert sim.advance_to(t) is True
            assert sim.step == min(round(t / dt), sim.steps)
        assert sim.finished
        assert_bitwise_equal(sim.result(), whole)


@pytest.mark.parametrize("scenario", [CASE1, FORMATION], ids=["case1", "formation5"])
def test_runs_with_callbacks_equal_one_simulate_call_bitwise(scenario: nhwmm.Scenario) -> None:
    whole = nhwmm.simulate(scenario)
    sim = Simulation(scenario)
    seen: list[int] = []

    def watch(s: Simulation) -> bool | None:
        seen.append(s.step)
        assert s.q.shape == (s.n_agents, 7)
        return None

    assert sim.advance_to(0.05, callback=watch, every=3)
    assert seen == list(range(3, 51, 3))
    # a callback that stops the run, then a plain call going on from there
    assert sim.advance_to(0.3, callback=lambda s: s.step < 120, every=10) is False
    assert sim.step == 120
    assert sim.advance_to(0.2) is True
    assert sim.step == 200
    assert sim.advance_to(1.0, callback=lambda s: True, every=1)
    assert_bitwise_equal(sim.result(), whole)


def test_views_are_the_state_the_record_holds() -> None:
    scenario = FORMATION.replace(record_every=1)
    whole = nhwmm.simulate(scenario)
    sim = Simulation(scenario)
    assert np.array_equal(sim.tau, np.zeros((5, 4)))
    for k in (0, 1, 37, 200):
        sim.advance_to(k * sim.dt)
        assert sim.step == k and sim.t == k * sim.dt == whole.t[k]
        assert np.array_equal(sim.q, whole.q[k])
        assert np.array_equal(sim.nu, whole.nu[k])
        assert np.array_equal(sim.payload_pose, whole.payload_pose[k])
        assert np.array_equal(sim.payload_twist, whole.payload_twist[k])
        # the torques of the last step; the grasp forces under them at the current state
        if k > 0:
            assert np.array_equal(sim.tau, whole.tau[k - 1])
        assert np.array_equal(sim.grasp_force, whole.wrist_force_raw[k])
    # copies: writing to one changes nothing
    q = sim.q
    q[:] = 0.0
    assert np.array_equal(sim.q, whole.q[200])
    # the partial result holds the samples of the steps run so far
    part = sim.result()
    assert part.n_samples == 200 and part.meta["steps"] == 200
    assert np.array_equal(_bits(part.q), _bits(whole.q[:200]))


def test_single_agent_runs_split_equal_simulate_single() -> None:
    config: dict[str, Any] = {"duration": 0.5, "record_every": 4}
    whole = nhwmm.simulate_single(**config)
    sim = Simulation.single(**config)
    assert sim.payload_pose is None and sim.payload_twist is None and sim.grasp_force is None
    assert sim.n_agents == 1
    sim.advance_to(0.123, callback=lambda s: None, every=5)
    assert sim.q.shape == (7,) and sim.nu.shape == (4,) and sim.tau.shape == (4,)
    sim.advance_to(0.5)
    assert_bitwise_equal(sim.result(), whole)


def test_scenarios_are_taken_as_simulate_takes_them(tmp_path: Path) -> None:
    short = {"preset": "case1", "duration": 0.05}
    path = tmp_path / "short.toml"
    path.write_text('preset = "case1"\nduration = 0.05\n')
    results = []
    for s in (short, nhwmm.Scenario(short), str(path), path):
        sim = Simulation(s)
        sim.advance_to(1.0)
        results.append(sim.result())
    for r in results[1:]:
        assert_bitwise_equal(r, results[0])
    assert Simulation("case2").steps == 20000
    with pytest.raises(nhwmm.ConfigError, match="neither a preset name"):
        Simulation("case3")


def test_bad_targets_and_callbacks_are_refused_and_leave_the_run_usable() -> None:
    sim = Simulation(CASE1)
    sim.advance_to(0.1)
    with pytest.raises(ParameterError, match="`t`"):
        sim.advance_to(0.05)
    with pytest.raises(NonFiniteError, match="`t`"):
        sim.advance_to(float("nan"))
    with pytest.raises(ParameterError, match="every"):
        sim.advance_to(0.2, callback=lambda s: None, every=0)
    with pytest.raises(TypeError, match="True, False or None, got int"):
        sim.advance_to(0.2, callback=lambda s: 1, every=10)
    assert sim.step == 110
    # numpy's bools count as bools
    assert sim.advance_to(0.2, callback=lambda s: np.bool_(False), every=10) is False
    assert sim.step == 120

    def boom(s: Simulation) -> None:
        raise ValueError("from the callback")

    with pytest.raises(ValueError, match="from the callback"):
        sim.advance_to(0.2, callback=boom, every=10)
    assert sim.step == 130
    # a target within dt/2 of the current time runs nothing
    sim.advance_to(0.13 - 0.4 * sim.dt)
    assert sim.step == 130
    sim.advance_to(float("inf"))
    assert sim.finished
    assert_bitwise_equal(sim.result(), nhwmm.simulate(CASE1))


def test_divergence_carries_the_partial_result_like_simulate() -> None:
    bad = nhwmm.paper_case1().replace(dt=0.05)  # far too large for the impedance loop
    with pytest.raises(DivergenceError) as one:
        nhwmm.simulate(bad)
    sim = Simulation(bad)
    sim.advance_to(0.5)
    with pytest.raises(DivergenceError) as split:
        sim.advance_to(100.0, callback=lambda s: None, every=3)
    e, f = split.value, one.value
    assert (e.time, e.step, e.quantity, e.agent) == (f.time, f.step, f.quantity, f.agent)
    assert isinstance(e.result, Result) and e.result.error is not None
    assert e.result.error["quantity"] == f.quantity
    assert_bitwise_equal(e.result, f.result)
    # it cannot go on; its result keeps the error
    with pytest.raises(DivergenceError):
        sim.advance_to(200.0)
    assert sim.result().diverged and sim.result().error["step"] == f.step


def test_ctrl_c_raises_run_interrupted_and_the_run_goes_on_from_its_step() -> None:
    long = {"duration": 3600.0, "record_every": 1000}
    sim = Simulation(long)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(RunInterrupted) as info:
            sim.advance_to(3600.0)
    finally:
        timer.cancel()
    e = info.value
    assert 0 < e.step < sim.steps and e.step == sim.step and e.time == sim.t
    assert isinstance(e.result, Result) and e.result.error["quantity"] == "interrupted"
    assert e.result.n_samples == -(-e.step // 1000)
    # it goes on; the interrupted run equals one run to the same step
    target = (e.step + 2500) * sim.dt
    sim.advance_to(target)
    straight = Simulation(long)
    straight.advance_to(target)
    assert sim.step == straight.step == e.step + 2500
    assert_bitwise_equal(sim.result(), straight.result())


@pytest.mark.parametrize("every", [None, 100])
def test_advancing_releases_the_gil(count_while, every: int | None) -> None:
    """Another Python thread counts while `advance_to` steps, with or without callbacks (see
    conftest's ``_count_while``)."""
    sim = Simulation(dict(nhwmm._core.preset("formation", 64), duration=1.0,
                          record_every=10**6))
    calls: list[int] = []

    def run() -> None:
        if every is None:
            sim.advance_to(1.0)
        else:
            sim.advance_to(1.0, callback=lambda s: calls.append(s.step), every=every)

    assert count_while(run) > 100
    assert sim.finished and len(calls) == (0 if every is None else 10)


def test_a_simulation_advancing_in_one_thread_refuses_another() -> None:
    # the run holds its lock while it steps without the GIL: another thread's read is refused
    # at once instead of waiting for it while holding the GIL
    sim = Simulation({"duration": 3600.0, "record_every": 10**6})
    started = threading.Event()

    def watch(s: Simulation) -> bool:
        started.set()
        return s.step < 200_000

    worker = threading.Thread(target=sim.advance_to, args=(3600.0, watch, 1000))
    worker.start()
    started.wait()
    refused = 0
    for _ in range(200):
        try:
            sim.q
        except RuntimeError as e:
            assert "another thread" in str(e)
            refused += 1
        time.sleep(0.001)
    worker.join()
    assert refused > 0 and sim.step == 200_000


def test_ctrl_c_in_a_callback_raises_run_interrupted_with_the_result() -> None:
    sim = Simulation(CASE1)

    def ctrl_c(s: Simulation) -> None:
        if s.step == 40:
            raise KeyboardInterrupt

    with pytest.raises(RunInterrupted) as info:
        sim.advance_to(0.3, callback=ctrl_c, every=20)
    e = info.value
    assert (e.step, sim.step) == (40, 40) and e.time == sim.t
    assert e.result.n_samples == 40 and e.result.error["quantity"] == "interrupted"
    sim.advance_to(1.0)
    assert_bitwise_equal(sim.result(), nhwmm.simulate(CASE1))


def test_the_readme_example_runs() -> None:
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    section = readme.split("### Step-by-step runs", 1)[1]
    code = section.split("```py\n", 1)[1].split("```", 1)[0]
    namespace: dict[str, Any] = {"nhwmm": nhwmm}
    exec(compile(code, "README.md", "exec"), namespace)
    sim, r = namespace["sim"], namespace["r"]
    assert sim.finished and r.n_samples == 4001
    assert_bitwise_equal(r, nhwmm.simulate(nhwmm.formation(5).replace(duration=4.0)))
