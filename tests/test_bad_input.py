"""Bad input gives a named Python exception (never a panic, an abort or silent NaN)."""

from __future__ import annotations

import os
import subprocess
import sys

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
        nhwmm.paper_case1().replace({"agents.1.base_offset": [-0.5, -3.5]})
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
    # the core's record limit raises MemoryLimitError where it is built in, ParameterError before
    refused = getattr(nhwmm.errors, "MemoryLimitError", nhwmm.ParameterError)
    with pytest.raises(refused, match="record_every"):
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


# ---- scenario files and values that name nothing unless checked -----------------------------

def test_scenario_files_must_be_regular_files(tmp_path) -> None:
    for path in ("/dev/zero", "/dev/null", str(tmp_path)):
        with pytest.raises(nhwmm.ConfigError, match=f"{path}: not a regular file"):
            nhwmm.simulate(path)
    link = tmp_path / "zero.toml"
    link.symlink_to("/dev/zero")
    with pytest.raises(nhwmm.ConfigError, match="zero.toml: not a regular file"):
        nhwmm.Scenario.from_toml(link)


def test_a_fifo_is_refused_at_once(tmp_path) -> None:
    # in a child process: a regression would block on the FIFO forever
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    code = ("import nhwmm\ntry:\n    nhwmm.simulate(%r)\nexcept nhwmm.ConfigError as e:\n"
            "    print(e)\n" % str(fifo))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert f"{fifo}: not a regular file" in p.stdout


def test_scenario_files_above_16_mib_are_refused(tmp_path) -> None:
    big = tmp_path / "big.toml"
    with open(big, "w") as f:
        f.write("duration = 1.0\n")
        f.write(("# " + "x" * 1022 + "\n") * (16 * 1024))
    assert big.stat().st_size > nhwmm.scenarios.MAX_TOML_BYTES == 16 * 2**20
    with pytest.raises(nhwmm.ConfigError, match="big.toml: .*larger than the 16777216 bytes"):
        nhwmm.Scenario.from_toml(big)


def test_non_utf8_and_deep_toml_name_the_file(tmp_path) -> None:
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(nhwmm.ConfigError, match=r"latin1.toml: not UTF-8 text \(byte 11"):
        nhwmm.Scenario.from_toml(bad)
    deep = tmp_path / "deep.toml"
    for depth in (100, 600, 5000):
        deep.write_text("dt = " + "[" * depth + "1.0" + "]" * depth + "\n")
        with pytest.raises(nhwmm.ConfigError, match="deep.toml: .*nested more than 64 levels"):
            nhwmm.Scenario.from_toml(deep)


def test_a_string_that_is_neither_preset_nor_file_is_named() -> None:
    with pytest.raises(nhwmm.ConfigError, match="'case3': neither a preset name"):
        nhwmm.simulate("case3")
    with pytest.raises(nhwmm.ConfigError, match="neither a preset name"):
        nhwmm.simulate("x" * 10_000)  # too long for a file name
    # "" and blanks: not the current folder (Path("") is "."), which read as ".: not a regular file"
    for blank in ("", "  "):
        with pytest.raises(nhwmm.ConfigError, match="neither a preset name"):
            nhwmm.simulate(blank)
        with pytest.raises(nhwmm.ConfigError, match="neither a preset name"):
            nhwmm.Simulation(blank)


@pytest.mark.parametrize("run", [
    lambda v: nhwmm.simulate({"dt": v}),
    lambda v: nhwmm.Scenario.from_dict({"dt": v}),
    lambda v: nhwmm.paper_case1().replace(dt=v),
    lambda v: nhwmm.simulate_single(dt=v),
])
def test_integers_beyond_the_float_range_name_the_key(run) -> None:
    for v in (10**400, -(10**400)):
        with pytest.raises(nhwmm.ConfigError, match=r"`dt`: the integer -?<401-digit integer> is "
                                                    "beyond the range of a float"):
            run(v)
    with pytest.raises(nhwmm.ConfigError, match=r"agents\[1\]\.params\.base_mass"):
        nhwmm.simulate({"agents": [{}, {"params": {"base_mass": 10**400}}]})


def test_values_nested_too_deep_name_the_key() -> None:
    v: object = 1.0
    for _ in range(20_000):
        v = {"a": v}
    for run in (lambda: nhwmm.simulate({"control": {"ee_kp": v}}),
                lambda: nhwmm.simulate_single(control={"ee_kp": v}),
                lambda: nhwmm.paper_case1().replace({"control.ee_kp": v})):
        with pytest.raises(nhwmm.ConfigError, match=r"`control\.ee_kp\.a\.a.*nested more "
                                                    "than 64 levels deep"):
            run()
    # a scenario needs 4 levels; 64 are accepted by the Python layer (the core judges the value)
    shallow: object = 1.0
    for _ in range(60):
        shallow = [shallow]
    with pytest.raises(nhwmm.ConfigError, match="dt"):
        nhwmm.simulate({"dt": shallow})


def test_replace_names_keys_that_are_not_paths() -> None:
    s = nhwmm.paper_case1()
    for key in (1, None, (1, 2), b"dt"):
        with pytest.raises(nhwmm.ConfigError, match="a key is a dotted path string"):
            s.replace({key: 2})
    with pytest.raises(nhwmm.ConfigError, match="expected a mapping"):
        s.replace([("dt", 1e-3)])  # type: ignore[arg-type]


def test_numpy_scalars_beyond_float_become_infinite_and_are_refused() -> None:
    with np.errstate(over="ignore"):
        huge = np.longdouble(1e308) * 10
    with pytest.raises(nhwmm.ParameterError, match="dt"):
        nhwmm.simulate({"dt": huge})
    with pytest.raises(nhwmm.ConfigError, match="dt"):
        nhwmm.simulate({"dt": np.datetime64("2020-01-01")})


def test_a_formation_above_the_agent_cap_is_refused_before_it_is_built() -> None:
    # 2^31 agents once built their table first and aborted the process asking for 800 GB
    for n in (10_001, 2**31, 2**32 - 1):
        with pytest.raises(nhwmm.ConfigError, match=f"`agents`: {n} agents; at most 10000"):
            nhwmm.formation(n)
    with pytest.raises(nhwmm.ConfigError, match="at most 10000"):
        nhwmm.Scenario.from_dict({"preset": "formation", "agents": 2**31})
    assert len(nhwmm.formation(10_000).to_dict()["agents"]) == 10_000


def test_simulate_many_refuses_one_scenario_and_an_executor_without_map() -> None:
    for one in ({"duration": 0.05}, "case1", nhwmm.paper_case1()):
        with pytest.raises(nhwmm.ConfigError, match="expected a list of scenarios, got one"):
            nhwmm.simulate_many(one)  # type: ignore[arg-type]
    with pytest.raises(nhwmm.ConfigError, match="`executor` must be a concurrent.futures"):
        nhwmm.simulate_many([{"duration": 0.05}], executor=object())  # type: ignore[arg-type]


def test_formation_sizes_and_simulate_many_threads_are_checked() -> None:
    with pytest.raises(nhwmm.ScenarioError, match="at least 2 agents, got -1"):
        nhwmm.formation(-1)
    with pytest.raises(nhwmm.ConfigError, match="n_agents: expected an integer"):
        nhwmm.formation(2.5)  # type: ignore[arg-type]
    for threads in (0, -1, 10**400, 1025):
        with pytest.raises(nhwmm.ConfigError, match="`threads`: expected 1 to 1024 worker"):
            nhwmm.simulate_many([{"duration": 0.01}], threads=threads)
    for threads in ("2", 2.0, True):
        with pytest.raises(nhwmm.ConfigError, match="`threads`: expected an integer"):
            nhwmm.simulate_many([{"duration": 0.01}], threads=threads)  # type: ignore[arg-type]
    assert len(nhwmm.simulate_many([{"duration": 0.01}], threads=np.int64(1))) == 1


def test_result_files_agent_indices_and_obstacle_helpers_give_named_errors(tmp_path) -> None:
    r = nhwmm.simulate({"duration": 0.02})
    # an npz nhwmm did not write, a file that is no npz, a directory as the target
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(nhwmm.ConfigError, match="not a result nhwmm saved .no `__meta__`"):
        nhwmm.Result.load_npz(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_bytes(b"not an archive at all")
    with pytest.raises(nhwmm.ConfigError, match="junk.npz: not a result nhwmm saved"):
        nhwmm.Result.load_npz(tmp_path / "junk.npz")
    with pytest.raises(FileNotFoundError):
        nhwmm.Result.load_npz(tmp_path / "missing.npz")
    # a result file cut short (a zip archive whose directory is gone: zipfile.BadZipFile)
    whole = r.save_npz(tmp_path / "whole").read_bytes()
    (tmp_path / "cut.npz").write_bytes(whole[: len(whole) // 2])
    with pytest.raises(nhwmm.ConfigError, match="cut.npz: not a result nhwmm saved"):
        nhwmm.Result.load_npz(tmp_path / "cut.npz")
    with pytest.raises(nhwmm.ConfigError, match="a directory; give the file to write"):
        r.save_npz(tmp_path)
    assert not (tmp_path.parent / (tmp_path.name + ".npz")).exists()
    back = nhwmm.Result.load_npz(r.save_npz(tmp_path / "r"))
    assert np.array_equal(back["q"], r["q"])
    # agent indices: integers only (1.5 once reached numpy's IndexError)
    for bad in (1.5, "0", True):
        with pytest.raises(TypeError, match="integer"):
            r.ee_error(bad)  # type: ignore[arg-type]
    assert np.array_equal(r.ee_error(np.int64(1)), r.ee_error(1))
    with pytest.raises(IndexError, match="agent 2 out of range"):
        r.ee_error(2)
    from nhwmm import obstacles

    with pytest.raises(nhwmm.ConfigError, match="obstacles: center: expected 2 numbers"):
        obstacles.circle("ab", 1.0)
    with pytest.raises(nhwmm.ConfigError, match="obstacles: radius: expected a number"):
        obstacles.circle((0.0, 0.0), "wide")  # type: ignore[arg-type]
    with pytest.raises(nhwmm.ConfigError, match="obstacles: points"):
        obstacles.polygon([["a", 1], [2, 3], [4, 5]])
