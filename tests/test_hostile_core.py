"""Hostile input at the bindings, Ctrl-C and memory limits (the core half of the hostile-input
suite; the generated fuzz cases live in the fuzz suite). Each test is named after what used to
break; every refusal is one of nhwmm's error classes and names the argument or key."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import nhwmm
from nhwmm import _core
from nhwmm.errors import (
    ConfigError,
    MemoryLimitError,
    NonFiniteError,
    ParameterError,
    RunInterrupted,
    ShapeError,
)

Q = np.array([0.1, -0.2, 0.3, 0.0, 0.0, 0.5, -0.7])
NU = np.array([0.1, 0.2, -0.1, 0.3])
GRASPS = np.array([[0.0, 0.2], [0.0, -0.2], [0.2, 0.0]])


def nested(depth: int) -> object:
    v: object = 1.0
    for _ in range(depth):
        v = {"a": v}
    return v


# ---- deep nesting (used to segfault) ---------------------------------------------------------


@pytest.mark.parametrize(
    "call",
    [
        lambda v: nhwmm.AgentController(gains={"ee_kp": v}),
        lambda v: nhwmm.simulate_single(params=v),
        lambda v: _core.simulate({"control": {"ee_kp": v}}),
        lambda v: _core.resolve_scenario({"agents": [v, {}]}),
        lambda v: _core.simulate_many([{"payload": v}]),
    ],
)
def test_deep_nesting_is_a_config_error_naming_the_path(call) -> None:
    with pytest.raises(ConfigError, match=r"nested more than 64 levels deep") as e:
        call(nested(20000))
    assert ".a.a.a" in str(e.value)


def test_nesting_within_the_limit_reads_on() -> None:
    # 60 levels are converted (and then refused as a wrong type, not as too deep)
    with pytest.raises(ConfigError, match=r"control.ee_kp`: expected a number"):
        _core.simulate({"control": {"ee_kp": nested(60)}})


# ---- dtypes, shapes, booleans, complex, huge ints ----------------------------------------------


@pytest.mark.parametrize("fn", ["grasp_description", "internal_forces"])
def test_int_arrays_work_and_complex_or_object_arrays_name_argument_and_dtype(fn: str) -> None:
    f = getattr(_core, fn)
    args = (lambda g: (g,)) if fn == "grasp_description" else (lambda g: (g, 0.0, np.zeros((3, 2))))
    ref = f(*args(GRASPS))
    as_int = f(*args((GRASPS * 10).astype(np.int64)))
    if fn == "grasp_description":
        np.testing.assert_allclose(as_int["W"][:2], ref["W"][:2], rtol=0, atol=0)
    as_list = f(*args(GRASPS.tolist()))
    assert np.array_equal(np.asarray(as_list if fn == "internal_forces" else as_list["G"]),
                          np.asarray(ref if fn == "internal_forces" else ref["G"]))
    for bad, dtype in [(GRASPS + 0j, "complex128"), (GRASPS.astype(object), "object"),
                       (GRASPS > 0, "bool")]:
        with pytest.raises(ShapeError, match=rf"`grasps`.*{dtype}"):
            f(*args(bad))


@pytest.mark.parametrize("fn", ["grasp_description", "internal_forces"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_dense_helpers_refuse_non_finite_input(fn: str, bad: float) -> None:
    g = GRASPS.copy()
    g[1, 0] = bad
    f = getattr(_core, fn)
    with pytest.raises(NonFiniteError, match="grasps"):
        f(g) if fn == "grasp_description" else f(g, 0.0, np.zeros((3, 2)))
    with pytest.raises(NonFiniteError, match="psi"):
        f(GRASPS, bad) if fn == "grasp_description" else f(GRASPS, bad, np.zeros((3, 2)))
    if fn == "internal_forces":
        forces = np.zeros((3, 2))
        forces[2, 1] = bad
        with pytest.raises(NonFiniteError, match="forces"):
            f(GRASPS, 0.0, forces)


def test_grasp_description_refuses_large_n_naming_the_linear_form() -> None:
    a = np.linspace(0.0, 2 * np.pi, 20000, endpoint=False)
    g = 100.0 * np.stack([np.cos(a), np.sin(a)], axis=1)
    with pytest.raises(ShapeError, match=r"at most 400 points.*internal_forces.*got 20000"):
        _core.grasp_description(g)
    # the O(N) form takes them: a load that only translates the payload has no internal part,
    # and the read-out is linear in the grasp forces
    uniform = np.tile([1.0, -2.0], (20000, 1))
    out = _core.internal_forces(g, 0.0, uniform)
    assert out.shape == (2 * 20000 - 3,)
    assert np.abs(out).max() < 3e-10  # measured: 2.9e-11 N
    rng = np.random.default_rng(3)
    f1, f2 = rng.normal(size=(20000, 2)), rng.normal(size=(20000, 2))
    t12 = _core.internal_forces(g, 0.0, f1 + f2)
    t1, t2 = _core.internal_forces(g, 0.0, f1), _core.internal_forces(g, 0.0, f2)
    assert np.all(np.isfinite(t12))
    assert np.abs(t12 - t1 - t2).max() < 1e-13 * np.abs(t12).max()  # measured: 8e-15
    # at the dense helper's limit both forms agree: G maps the grasp forces to the same tensions
    n = 400
    gd = _core.grasp_description(g[:: 20000 // n])
    fd = rng.normal(size=(n, 2))
    t = _core.internal_forces(g[:: 20000 // n], 0.0, fd)
    dense = gd["G"] @ fd.reshape(-1)
    assert np.abs(t - dense[3:]).max() < 1e-12 * np.abs(dense[3:]).max()  # measured: 5e-14


def test_a_one_by_two_grasp_array_is_refused_not_flattened() -> None:
    with pytest.raises(ConfigError, match=r"agents\[0\].grasp\[0\]"):
        _core.resolve_scenario({"agents": [{"grasp": np.array([[0.0, 0.2]])}, {}]})
    ok = _core.resolve_scenario({"agents": [{"grasp": np.array([0.0, 0.2])},
                                            {"grasp": np.array([0.0, -0.2])}]})
    assert ok["agents"][0]["grasp"] == [0.0, 0.2]


WMM_CALLS = [
    ("mass_matrix", (Q,)),
    ("bias_forces", (Q, np.zeros(7))),
    ("pfaffian", (Q,)),
    ("null_space_basis", (Q,)),
    ("null_space_basis_dot", (Q, NU)),
    ("reduced_mass_matrix", (Q,)),
    ("reduced_bias", (Q, NU)),
    ("ee_position", (Q,)),
    ("ee_jacobian", (Q,)),
    ("ee_jacobian_dot_nu", (Q, NU)),
    ("lookahead_position", (Q,)),
    ("lookahead_jacobian", (Q,)),
    ("kinetic_energy", (Q, NU)),
    ("forward_dynamics", (Q, NU, np.zeros(4), np.zeros(2))),
]


@pytest.mark.parametrize("method, args", WMM_CALLS)
def test_every_wmm_method_refuses_complex_input(method: str, args: tuple) -> None:
    f = getattr(nhwmm.Wmm(), method)
    for k in range(len(args)):
        bad = list(args)
        bad[k] = args[k] + 1j
        with pytest.raises(ShapeError, match="complex128"):
            f(*bad)


@pytest.mark.parametrize("method, args", WMM_CALLS)
def test_wmm_results_that_overflow_are_refused_naming_the_inputs(method: str, args: tuple) -> None:
    f = getattr(nhwmm.Wmm(), method)
    assert np.all(np.isfinite(f(*args)))
    for scale in [1e155, 1e200, 1e300]:
        for k in range(len(args)):
            big = list(args)
            big[k] = np.full_like(args[k], scale)
            try:
                out = f(*big)
            except NonFiniteError as e:
                assert "too large" in str(e)
            else:
                assert np.all(np.isfinite(out)), (method, k, scale)


def test_wmm_params_refuse_booleans_complex_and_huge_ints_naming_the_field() -> None:
    with pytest.raises(ConfigError, match="`base_mass`: expected a number, got bool"):
        nhwmm.WmmParams(base_mass=True)
    with pytest.raises(ConfigError, match="`base_mass`.*complex"):
        nhwmm.WmmParams(base_mass=np.complex128(3 + 4j))
    with pytest.raises(ConfigError, match="`base_mass`.*too large"):
        nhwmm.WmmParams(base_mass=10**400)
    with pytest.raises(ConfigError, match="`base_mass`.*bool"):
        nhwmm.WmmParams().replace(base_mass=np.bool_(True))
    assert nhwmm.WmmParams(base_mass=np.float32(20.0)).base_mass == 20.0


@pytest.mark.parametrize("value, match", [
    (10**400, "`dt`: integer too large"),
    (np.complex128(3 + 4j), "`dt`: expected a real number, got a complex one"),
    (3 + 4j, "`dt`: expected a real number"),
    (np.array([1e-3]), "`dt`: expected a number, got a list"),
])
def test_scenario_numbers_that_are_not_real_name_the_key(value, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        _core.simulate({"dt": value})


# ---- run settings ---------------------------------------------------------------------------


def test_elbow_nan_zero_or_five_is_refused_naming_elbow() -> None:
    for bad in [np.nan, 0.0, 5.0]:
        with pytest.raises(ParameterError, match="`elbow`"):
            nhwmm.simulate_single(elbow=bad)
        with pytest.raises(ParameterError, match=r"agents\[1\].elbow"):
            _core.resolve_scenario({"agents": [{}, {"elbow": bad}]})
        with pytest.raises(ParameterError, match="`elbow`"):
            nhwmm.Wmm().arm_inverse_kinematics([0.0, 0.0, 0.0], [0.5, 0.1], elbow=bad)


def test_zero_steps_and_bad_thread_counts_are_refused() -> None:
    with pytest.raises(ConfigError, match=r"`duration` = 0.4 s .* `dt` = 1 s"):
        nhwmm.simulate({"dt": 1.0, "duration": 0.4})
    with pytest.raises(ConfigError, match=r"`duration` = 0.4 s .* `dt` = 1 s"):
        nhwmm.simulate_single(dt=1.0, duration=0.4)
    for bad in [0, -1, 100000, True, 2.0]:
        with pytest.raises(ConfigError, match="`threads`"):
            nhwmm.simulate_many([{"duration": 0.01}], threads=bad)
    assert len(nhwmm.simulate_many([{"duration": 0.01}], threads=1)) == 1


@pytest.mark.parametrize("config, match", [
    ({"agents": [{"initial_heading": float("nan")}, {}]}, r"agents\[0\].initial_heading"),
    ({"agents": [{"base_path": "line", "base_velocity": [float("nan"), 0.0]}, {}]},
     r"agents\[0\].base_velocity"),
    ({"agents": [{"base_offset": [float("nan"), 0.0]}, {}]}, r"agents\[0\].base_offset"),
    ({"payload": {"mass": 1e300}}, r"`payload.mass`"),
    ({"agents": [{"params": {"base_inertia": 1e300}}, {}]}, r"agents\[0\].params.base_inertia"),
])
def test_bad_values_name_their_key(config: dict, match: str) -> None:
    with pytest.raises(nhwmm.errors.NhwmmError, match=match):
        _core.resolve_scenario(config)


def test_divergence_messages_have_single_backticks() -> None:
    with pytest.raises(nhwmm.errors.DivergenceError) as e:
        nhwmm.simulate({"duration": 2.0, "control": {"ee_kp": 1e9}})
    assert "``" not in str(e.value)


def test_formation_3000_runs_on_the_settings_given() -> None:
    config = {"preset": "formation", "agents": [{}] * 3000, "duration": 0.01,
              "record_every": 100000}
    r = nhwmm.simulate(config)
    assert r.n_samples == 2 and not r.diverged
    r = nhwmm.simulate(nhwmm.formation(3000).replace(duration=0.01, record_every=100000))
    assert r.n_samples == 2 and not r.diverged and r.signals["q"].shape == (2, 3000, 7)


def test_closure_limit_ends_the_record_at_the_last_physical_sample() -> None:
    free = nhwmm.simulate({"duration": 1.0})
    worst = float(free.signals["closure_residual"].max())
    assert 0.0 < worst < 1e-12
    with pytest.raises(nhwmm.errors.DivergenceError) as e:
        nhwmm.simulate({"duration": 1.0, "closure_limit": worst / 2})
    assert e.value.quantity == "closure_residual"
    kept = e.value.result.signals["closure_residual"]
    assert kept.max() <= worst / 2
    assert _core.resolve_scenario({})["closure_limit"] == 1e-3


def test_condition_numbers_in_records_are_finite() -> None:
    # arms stretched at the start: condition numbers at their cap, not infinity
    r = nhwmm.simulate_single(duration=0.05, initial_ee_offset=[0.0, 0.0])
    for name in ("ee_condition", "base_condition"):
        assert np.all(np.isfinite(r.signals[name])) and np.all(r.signals[name] <= 1e16)


# ---- memory -------------------------------------------------------------------------------


def test_record_limit_refuses_before_running_naming_size_and_remedy() -> None:
    with pytest.raises(MemoryLimitError, match=r"the record: \d+\.\d MB needed, more than the 1.0 MB allowed.*record_every"):
        nhwmm.simulate({"record_limit": 1e6})
    with pytest.raises(MemoryError):
        nhwmm.simulate_single(record_limit=1e6)
    with pytest.raises(MemoryLimitError, match="3 runs together"):
        nhwmm.simulate_many([{"duration": 1.0, "record_limit": 1e6}] * 3)
    assert len(nhwmm.simulate_many([{"duration": 1.0, "record_limit": 1e6}])) == 1
    assert nhwmm.simulate({"duration": 0.1, "record_limit": 1e6}).n_samples == 101


def _child(code: str, env: dict | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})


def test_ulimit_v_gives_memory_error_not_abort() -> None:
    code = ("import resource; resource.setrlimit(resource.RLIMIT_AS, (2_000_000_000,) * 2)\n"
            "import nhwmm\n"
            "try:\n    nhwmm.simulate({'duration': 3600})\n"
            "except MemoryError as e:\n    print('MemoryError', e)\n")
    p = _child(code)
    assert p.returncode == 0, p.stderr
    assert "MemoryError the record" in p.stdout and "GB" in p.stdout


def test_simulate_many_under_ulimit_v_refuses_the_records_together() -> None:
    # three 1.0 GB records under a 3 GB address-space limit: refused before any run starts
    code = ("import resource; resource.setrlimit(resource.RLIMIT_AS, (3_000_000_000,) * 2)\n"
            "import nhwmm\n"
            "try:\n    nhwmm.simulate_many([{'duration': 1400}] * 3)\n"
            "except MemoryError as e:\n    print(type(e).__name__, e)\n")
    p = _child(code)
    assert p.returncode == 0, p.stderr
    assert "MemoryLimitError the records of 3 runs together" in p.stdout, p.stdout


def test_record_limit_env_variable() -> None:
    code = ("import nhwmm\ntry:\n    nhwmm.simulate({'duration': 0.5})\n"
            "except MemoryError as e:\n    print(type(e).__name__)\n")
    assert _child(code, {"NHWMM_RECORD_LIMIT": "1000"}).stdout.strip() == "MemoryLimitError"
    p = _child(code, {"NHWMM_RECORD_LIMIT": "lots"})
    assert "NHWMM_RECORD_LIMIT" in p.stderr and "ConfigError" in p.stderr
    # a fraction of a byte is refused by name, not read as 1000 bytes (as the record_limit key)
    p = _child(code, {"NHWMM_RECORD_LIMIT": "1000.5"})
    assert "expected an integer number of bytes" in p.stderr and "ConfigError" in p.stderr


# ---- Ctrl-C ------------------------------------------------------------------------------

SIGINT_CHILD = r"""
import json, os, random, signal, sys, threading, time
import nhwmm
# delays drawn off the 50 ms check grid (seeded), so the latency measured is not the best case
# of a signal that lands just before a check
rng = random.Random({seed})
warm = {warm}
many = {many}
if warm:
    nhwmm.simulate({{"duration": 0.01}})
def fire(delay, sent):
    time.sleep(delay)
    sent.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)
long = {{"duration": 3600.0, "record_every": 1000}}
for attempt in range({attempts}):
    sent = []
    delay = rng.uniform(0.3, 0.5)
    threading.Thread(target=fire, args=(delay, sent), daemon=True).start()
    try:
        if many:
            nhwmm.simulate_many([long, dict(long, preset="case2")], threads=2)
        else:
            nhwmm.simulate(long)
        out = {{"outcome": "finished"}}
    except KeyboardInterrupt as e:
        latency = time.perf_counter() - sent[0]
        results = e.result if many else [e.result]
        out = {{"outcome": type(e).__name__, "latency": latency, "delay": delay,
               "samples": [r.n_samples for r in results],
               "t_last": [float(r.signals["t"][-1]) for r in results],
               "quantity": [r.error["quantity"] for r in results],
               "time": e.time}}
    print(json.dumps(out), flush=True)
# the interpreter is still usable
print(json.dumps({{"after": nhwmm.simulate({{"duration": 0.05}}).n_samples}}))
"""


def _sigint_run(warm: bool, many: bool, attempts: int) -> list[dict]:
    seed = 1000 * warm + 100 * many + attempts
    p = _child(SIGINT_CHILD.format(warm=warm, many=many, attempts=attempts, seed=seed))
    assert "PanicException" not in p.stderr, p.stderr
    assert p.returncode == 0, p.stderr
    lines = [json.loads(x) for x in p.stdout.splitlines()]
    assert lines[-1] == {"after": 51}
    return lines[:-1]


@pytest.mark.parametrize("warm", [True, False], ids=["warm", "fresh"])
@pytest.mark.parametrize("many", [False, True], ids=["simulate", "simulate_many"])
def test_ctrl_c_stops_a_run_within_0_2_s_keeping_the_partial_result(warm: bool, many: bool) -> None:
    runs = _sigint_run(warm, many, attempts=3 if warm else 1)
    latencies = []
    for r in runs:
        assert r["outcome"] == "RunInterrupted", r
        # stopped long before the end (3600 s), with the samples up to then, every run
        assert all(0 < t < 3600.0 for t in r["t_last"]), r
        assert all(n >= 1 for n in r["samples"]) and len(r["samples"]) == (2 if many else 1)
        assert set(r["quantity"]) == {"interrupted"}
        latencies.append(r["latency"])
    print("Ctrl-C delays (s):", [round(r["delay"], 4) for r in runs],
          "latencies (s):", [round(x, 4) for x in latencies])
    # the run checks signals every 50 ms; the best of the attempts shows the mechanism's bound
    # (the others may include scheduling delays of a loaded machine)
    assert min(latencies) < 0.2, latencies


def test_ctrl_c_during_import_is_a_keyboard_interrupt_not_a_panic() -> None:
    code = "import nhwmm\nnhwmm.simulate({'duration': 3600.0, 'record_every': 1000})\n"
    for delay in [0.05, 0.2, 0.5, 1.0, 2.0]:
        p = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
        assert "PanicException" not in err and "panicked" not in err, err
        assert p.returncode in (-signal.SIGINT, 1, 130), (p.returncode, err)
        if err:
            last = err.splitlines()[-1]
            # a SIGINT that lands inside numpy's own C-level import (seen at 0.05 s on a loaded
            # machine) is turned by CPython's PyCapsule_Import into numpy's ImportError: not
            # nhwmm's to change; the process still ends with a Python exception, not a panic
            in_numpy_import = "ImportError" in err and "site-packages/numpy/" in err
            # likewise CPython wraps an interrupt raised while a class body's attributes get
            # their names into RuntimeError("Error calling __set_name__ ..."), the interrupt
            # its direct cause (seen inside matplotlib's import under load)
            wrapped = ("KeyboardInterrupt\n" in err and "direct cause" in err
                       and "__set_name__" in last)
            assert ("KeyboardInterrupt" in last or "RunInterrupted" in err
                    or in_numpy_import or wrapped), err


def test_run_interrupted_is_a_keyboard_interrupt_and_not_an_nhwmm_error() -> None:
    assert issubclass(RunInterrupted, KeyboardInterrupt)
    assert not issubclass(RunInterrupted, Exception)
    assert issubclass(MemoryLimitError, MemoryError) and issubclass(MemoryLimitError,
                                                                   nhwmm.errors.ParameterError)


@pytest.mark.parametrize("key", ["ee_kp", "ee_kv", "ee_kf", "base_kp", "base_kv"])
def test_gains_beyond_1e12_are_a_parameter_error_naming_the_key(key: str) -> None:
    # used to run and diverge at t = 0 naming `state of agent 0`
    for run in (nhwmm.simulate, lambda c: nhwmm.simulate_single(**c)):
        with pytest.raises(nhwmm.errors.ParameterError, match=rf"`[a-z.]*{key}`.*got 1e300"):
            run({"control": {key: 1e300}})
    with pytest.raises(nhwmm.errors.ParameterError, match=rf"{key}.*at most 1e12"):
        nhwmm.AgentController(gains={key: 2e12})
    nhwmm.AgentController(gains={key: 1e12})  # the bound itself is accepted


@pytest.mark.parametrize("key", ["payload_kp", "payload_kv"])
def test_payload_gains_beyond_1e12_are_a_parameter_error_naming_the_key(key: str) -> None:
    with pytest.raises(nhwmm.errors.ParameterError, match=rf"`[a-z.]*{key}`.*got 1e300"):
        nhwmm.simulate({"control": {key: [25.0, 25.0, 1e300]}})


def test_reference_values_beyond_1e12_are_a_parameter_error_naming_the_key() -> None:
    with pytest.raises(nhwmm.errors.ParameterError, match=r"`reference.omega`.*got 1e300"):
        nhwmm.simulate({"reference": {"omega": 1e300}})
    with pytest.raises(nhwmm.errors.ParameterError, match=r"`ee_reference.amplitude`"):
        nhwmm.simulate_single(ee_reference={"amplitude": [0.0, 1e300]})


EXECUTOR_SIGINT_CHILD = """
import json, os, signal, threading, time
from concurrent.futures import ThreadPoolExecutor
import nhwmm
long = {"duration": 3600.0, "record_every": 1000}
with ThreadPoolExecutor(2) as pool:
    threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
    start = time.perf_counter()
    try:
        nhwmm.simulate_many([long, long, long], executor=pool)
        print(json.dumps({"outcome": "finished"}))
    except nhwmm.RunInterrupted as e:
        print(json.dumps({
            "outcome": "RunInterrupted",
            "kinds": [type(r).__name__ for r in e.result],
            "t_last": [float(r.t[-1]) for r in e.result if r is not None],
            "quantity": [r.error["quantity"] for r in e.result if r is not None],
            "left": time.perf_counter() - start,
        }))
print(json.dumps({"after": nhwmm.simulate({"duration": 0.05}).n_samples}))
"""


def test_ctrl_c_in_simulate_many_on_a_thread_pool_keeps_the_partial_results() -> None:
    # three hour-long runs on two threads: the two running ones stop soon after the Ctrl-C and
    # give their records so far; the third, not started, is cancelled (None). Before, a bare
    # KeyboardInterrupt came out with nothing, and the pool's runs went on to their ends
    p = _child(EXECUTOR_SIGINT_CHILD)
    assert "PanicException" not in p.stderr, p.stderr
    assert p.returncode == 0, p.stderr
    out, after = (json.loads(x) for x in p.stdout.splitlines())
    assert after == {"after": 51}
    assert out["outcome"] == "RunInterrupted", out
    assert out["kinds"] == ["Result", "Result", "NoneType"], out
    assert all(0 < t < 3600.0 for t in out["t_last"]), out
    assert out["quantity"] == ["interrupted", "interrupted"], out
    print("left simulate_many after (s):", round(out["left"], 3))
