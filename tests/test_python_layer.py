"""Tests of the pure-Python layer: scenarios, results, run wrappers, plots, animation, CLI.

No physics is asserted here (convergence is tested with the core); these tests check that the
layer passes things through, stores them exactly and draws them. Every simulation is short.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

import nhwmm  # noqa: E402
from nhwmm import plotting  # noqa: E402
from nhwmm.animation import animate  # noqa: E402
from nhwmm.cli import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_OK, main  # noqa: E402
from nhwmm.errors import ConfigError, DivergenceError, ScenarioError  # noqa: E402
from nhwmm.results import Result  # noqa: E402
from nhwmm.simulate import scenario_config  # noqa: E402
from nhwmm.scenarios import Scenario  # noqa: E402

SHORT = 2.0
DIVERGENT = {"control": {"ee_kp": 1e9}, "duration": SHORT}
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def case1() -> Result:
    return nhwmm.simulate(nhwmm.paper_case1().replace(duration=SHORT, record_every=10))


@pytest.fixture(scope="module")
def formation4() -> Result:
    return nhwmm.simulate(nhwmm.formation(4).replace(duration=1.0, record_every=20))


@pytest.fixture(scope="module")
def single() -> Result:
    return nhwmm.simulate_single(duration=SHORT, record_every=10)


def _synthetic(n: int = 3, samples: int = 50) -> Result:
    """A collective result made of arbitrary arrays with the core's shapes."""
    rng = np.random.default_rng(0)
    m = 2 * n - 3
    t = np.linspace(0.0, 5.0, samples)
    shapes = {
        "t": (), "payload_pose": (3,), "payload_pose_desired": (3,), "q": (n, 7),
        "ee": (n, 2), "ee_desired": (n, 2), "base": (n, 2), "base_desired": (n, 2),
        "internal_force": (m,), "internal_force_desired": (m,), "closure_residual": (n,),
    }
    signals = {k: rng.normal(size=(samples, *s)) for k, s in shapes.items()}
    signals["t"] = t
    meta = {"name": "synthetic", "n_agents": n, "steps": samples - 1,
            "members": np.array([[0, 1], [1, 2], [0, 2]][:m], dtype=np.int64),
            "grasps": rng.normal(size=(n, 2))}
    return Result(signals, meta, wall_time=0.5)


# ---- scenarios ------------------------------------------------------------------------------

def test_scenario_round_trip_and_properties():
    for other in (nhwmm.paper_case2(), nhwmm.formation(5)):
        assert Scenario.from_dict(other.to_dict()) == other
    s = nhwmm.paper_case1()
    assert Scenario.from_dict(s.to_dict()) == s
    assert (s.name, s.n_agents, s.dt, s.duration) == ("case1", 2, 1e-3, 20.0)
    assert "case1" in repr(s) and "n_agents=2" in repr(s)
    d = s.to_dict()
    d["duration"] = 1.0
    assert s.duration == 20.0, "to_dict must return a copy"
    assert nhwmm.formation(5).n_agents == 5
    assert nhwmm.paper_case2().to_dict()["payload"]["estimated_mass"] != \
        s.to_dict()["payload"]["estimated_mass"]


def test_scenario_replace_dotted_paths():
    s = nhwmm.paper_case1()
    r = s.replace({"agents.0.elbow": 1.0}, duration=5.0, **{"payload.estimated_mass": 1.5})
    d = r.to_dict()
    assert (d["duration"], d["payload"]["estimated_mass"], d["agents"][0]["elbow"]) == \
        (5.0, 1.5, 1.0)
    assert s.duration == 20.0 and s.to_dict()["agents"][0]["elbow"] == -1.0
    params = s.replace(**{"agents.1.params.base_mass": 20.0}).to_dict()["agents"][1]["params"]
    assert params["base_mass"] == 20.0
    with pytest.raises(ConfigError, match="mas"):
        s.replace(**{"payload.mas": 1.0})
    with pytest.raises(ConfigError, match="agents.5"):
        s.replace(**{"agents.5.elbow": 1.0})
    with pytest.raises(ConfigError, match="dt"):
        s.replace(**{"dt.x": 1.0})


def test_scenario_errors():
    with pytest.raises(ConfigError, match="payload.mas"):
        Scenario.from_dict({"payload": {"mas": 1.0}})
    with pytest.raises(ScenarioError):
        nhwmm.formation(1)
    with pytest.raises(TypeError):
        Scenario(["case1"])


def test_toml_scenario(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text('preset = "case2"\nduration = 3.0\n[payload]\nestimated_mass = 1.2\n')
    s = Scenario.from_toml(good)
    assert (s.duration, s.to_dict()["payload"]["estimated_mass"]) == (3.0, 1.2)

    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[payload]\nmas = 2.0\n")
    with pytest.raises(ConfigError, match=r"payload\.mas") as e:
        Scenario.from_toml(unknown)
    assert "unknown.toml" in str(e.value)

    wrong_type = tmp_path / "wrong.toml"
    wrong_type.write_text('dt = "fast"\n')
    with pytest.raises(ConfigError, match="dt"):
        Scenario.from_toml(wrong_type)

    broken = tmp_path / "broken.toml"
    broken.write_text("dt = = 1\n")
    with pytest.raises(ConfigError, match="broken.toml"):
        Scenario.from_toml(broken)


# ---- results --------------------------------------------------------------------------------

def test_result_access(case1):
    assert case1.n_agents == 2 and case1.is_collective and not case1.diverged
    assert case1.t is case1.signals["t"] and case1["q"] is case1.q
    assert case1.q.shape == (case1.n_samples, 2, 7)
    assert set(case1.signal_names) >= {"payload_pose", "internal_force", "closure_residual"}
    assert case1.wall_time is not None and case1.wall_time > 0
    assert "q" in dir(case1)
    with pytest.raises(AttributeError, match="payload_pose"):
        case1.no_such_signal  # noqa: B018
    with pytest.raises(IndexError):
        case1.ee_error(2)


def test_metrics(case1):
    m = case1.metrics()
    expected = {
        "initial_payload_error", "payload_error_2s", "payload_error_4s",
        "payload_error_2s_fraction", "payload_error_4s_fraction", "payload_rms_error_after_4s",
        "ee_max_error_after_4s", "base_max_error_after_4s", "internal_force_peak_error",
        "internal_force_settled_error", "max_closure_residual", "final_time",
        "real_time_factor",
    }
    assert expected <= m.keys()
    offset = case1.meta["scenario"]["payload"]["initial_offset"]
    assert offset[:2] == [-0.05, 0.05]
    assert m["initial_payload_error"] == pytest.approx(0.05 * math.sqrt(2), abs=1e-9)
    assert m["final_time"] == pytest.approx(SHORT)
    assert m["payload_error_2s"] is not None
    assert m["payload_error_4s"] is None and m["payload_rms_error_after_4s"] is None
    assert len(m["ee_max_error_after_4s"]) == 2
    assert m["real_time_factor"] > 0
    assert m["internal_force_peak_error"] >= m["internal_force_settled_error"] >= 0
    json.dumps(m, allow_nan=False)


def test_statistics_on_synthetic_data():
    r = _synthetic()
    err = r.payload_pose_desired[:, :2] - r.payload_pose[:, :2]
    np.testing.assert_array_equal(r.payload_error_xy(), err)
    np.testing.assert_allclose(r.payload_error(), np.hypot(err[:, 0], err[:, 1]))
    np.testing.assert_array_equal(r.ee_error_xy(2), r.ee_desired[:, 2] - r.ee[:, 2])
    m = r.metrics()
    late = r.t >= 4.0
    assert m["payload_rms_error_after_4s"] == pytest.approx(
        np.sqrt(np.mean(r.payload_error()[late] ** 2)))
    assert m["payload_error_2s"] == pytest.approx(np.interp(2.0, r.t, r.payload_error()))
    assert m["base_max_error_after_4s"][1] == pytest.approx(r.base_error(1)[late].max())
    assert m["real_time_factor"] == pytest.approx(10.0)
    assert m["max_closure_residual"] == pytest.approx(r.closure_residual.max())


def test_single_result(single):
    assert not single.is_collective and single.n_agents == 1
    assert single.q.shape == (single.n_samples, 7)
    assert single.ee_error(0).shape == (single.n_samples,)
    m = single.metrics()
    assert "initial_payload_error" not in m and len(m["initial_ee_error"]) == 1
    with pytest.raises(TypeError):
        single.payload_error()


def test_npz_round_trip_exact(case1, tmp_path):
    path = case1.save_npz(tmp_path / "run")
    assert path.suffix == ".npz"
    back = Result.load_npz(path)
    assert back.signal_names == case1.signal_names
    for name in case1.signal_names:
        np.testing.assert_array_equal(back[name], case1[name])
        assert back[name].dtype == case1[name].dtype
    for key in ("members", "grasps"):
        assert back.meta[key].dtype == case1.meta[key].dtype
        np.testing.assert_array_equal(back.meta[key], case1.meta[key])
    strip = {k: v for k, v in case1.meta.items() if k not in ("members", "grasps")}
    assert {k: v for k, v in back.meta.items() if k not in ("members", "grasps")} == strip
    assert back.wall_time == case1.wall_time and back.error is None
    assert back.metrics() == case1.metrics()


def test_csv_export(case1, tmp_path):
    paths = case1.to_csv(tmp_path / "csv")
    names = {p.name for p in paths}
    assert {"q.csv", "t.csv", "meta.json"} <= names
    header = (tmp_path / "csv" / "q.csv").read_text().splitlines()[0]
    assert header == ("t [s],agent,x [m],y [m],phi [rad],theta_r [rad],theta_l [rad],"
                      "theta_1 [rad],theta_2 [rad]")
    q = np.loadtxt(tmp_path / "csv" / "q.csv", delimiter=",", skiprows=1)
    n = case1.n_agents
    assert q.shape == (case1.n_samples * n, 9)
    # long form: one row per sample and agent, agent varying fastest
    np.testing.assert_array_equal(q[:, 1], np.tile(np.arange(n), case1.n_samples))
    np.testing.assert_array_equal(q[0::n, 0], case1.t)
    np.testing.assert_array_equal(q[0::n, 5], case1.q[:, 0, 3])
    np.testing.assert_array_equal(q[1::n, 8], case1.q[:, 1, 6])
    meta = json.loads((tmp_path / "csv" / "meta.json").read_text())
    assert meta["meta"]["n_agents"] == 2


# ---- running --------------------------------------------------------------------------------

def test_simulate_accepts_every_form(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text("duration = 0.2\nrecord_every = 50\n")
    results = [
        nhwmm.simulate({"duration": 0.2, "record_every": 50}),
        nhwmm.simulate(Scenario.from_toml(toml)),
        nhwmm.simulate(toml),
        nhwmm.simulate(str(toml)),
    ]
    for r in results:
        assert r.n_samples == 5
        np.testing.assert_array_equal(r.q, results[0].q)
    with pytest.raises(TypeError):
        nhwmm.simulate(42)


def test_divergence_gives_partial_result():
    with pytest.raises(DivergenceError) as e:
        nhwmm.simulate(DIVERGENT)
    r = e.value.result
    assert isinstance(r, Result) and r.diverged
    assert r.n_samples < SHORT / 1e-3 + 1
    assert all(np.isfinite(r[name]).all() for name in r.signal_names)
    assert r.error["step"] == e.value.step and r.error["quantity"] == e.value.quantity


def test_simulate_many(tmp_path):
    configs = [{"duration": 0.2, "record_every": 50}, DIVERGENT,
               nhwmm.paper_case2().replace(duration=0.2, record_every=50)]
    results = nhwmm.simulate_many(configs, threads=2)
    assert [r.diverged for r in results] == [False, True, False]
    assert results[1].error["message"].startswith("simulation diverged")
    # case I and II go side by side into the SIMD lanes, where each alone takes the scalar path;
    # each is bitwise the run alone on the batch's kernel
    kernel = results[0].meta["kernel"]
    assert kernel in ("sse2", "avx2") and results[2].meta["kernel"] == kernel
    assert nhwmm.simulate(configs[0]).meta["kernel"] == "scalar"
    on_lanes = [dict(scenario_config(c), kernel=kernel) for c in configs]
    np.testing.assert_array_equal(results[0].q, nhwmm.simulate(on_lanes[0]).q)
    with ThreadPoolExecutor(2) as pool:
        mapped = nhwmm.simulate_many(on_lanes, executor=pool)
    assert [r.diverged for r in mapped] == [False, True, False]
    np.testing.assert_array_equal(mapped[2].q, results[2].q)
    # kernel = "scalar" keeps every run alone on the scalar path
    scalar = nhwmm.simulate_many([dict(scenario_config(c), kernel="scalar") for c in configs])
    assert scalar[0].meta["kernel"] == "scalar"
    np.testing.assert_array_equal(scalar[0].q, nhwmm.simulate(configs[0]).q)
    with pytest.raises(ValueError):
        nhwmm.simulate_many(configs, threads=2, executor=ThreadPoolExecutor(1))
    with pytest.raises(ConfigError):
        nhwmm.simulate_many([{"duration": 0.2}, {"foo": 1}])


# ---- figures and animation ------------------------------------------------------------------

def _nonempty_png(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 0
    with Image.open(path) as im:
        assert im.format == "PNG" and im.size[0] > 100


@pytest.mark.parametrize("draw", [
    lambda r: plotting.plot_payload(r),
    lambda r: plotting.plot_agent(r, 1),
    lambda r: plotting.plot_internal_force(r),
    lambda r: plotting.plot_errors_case2(r),
])
def test_plot_functions(case1, formation4, draw, tmp_path):
    for k, result in enumerate((case1, formation4)):
        fig, axes = draw(result)
        path = tmp_path / f"{k}.png"
        fig.savefig(path)
        plt.close(fig)
        _nonempty_png(path)


def test_plots_into_given_axes(case1, single, tmp_path):
    fig, axes = plt.subplots(2, 3)
    _, got = plotting.plot_payload(case1, axes=axes[0, :2])
    assert got == list(axes[0, :2])
    _, ax = plotting.plot_internal_force(case1, ax=axes[0, 2])
    assert ax is axes[0, 2]
    plotting.plot_single(single, axes=axes[1, :2])
    with pytest.raises(ValueError):
        plotting.plot_payload(case1, axes=axes[1])
    fig.savefig(tmp_path / "grid.png")
    plt.close(fig)
    _nonempty_png(tmp_path / "grid.png")
    fig, _ = plotting.plot_single(single)
    fig.savefig(tmp_path / "single.png")
    plt.close(fig)
    _nonempty_png(tmp_path / "single.png")
    with pytest.raises(TypeError):
        plotting.plot_single(case1)


def test_internal_force_legend_is_capped(formation4):
    fig, ax = plotting.plot_internal_force(formation4, legend_cap=2, style="members")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    (a0, b0), (a1, b1) = formation4.meta["members"][:2]
    assert labels == [f"member {a0 + 1}-{b0 + 1}", "set point", f"member {a1 + 1}-{b1 + 1}"]
    assert len(ax.lines) == 2 * formation4.meta["n_internal"]
    plt.close(fig)


@pytest.mark.parametrize("case, names", [
    ("case1", ["fig7_payload.png", "fig8a_robot1.png", "fig8b_robot2.png",
               "fig8c_internal_force.png"]),
    ("case2", ["fig9_payload.png", "fig10_errors.png", "fig10_errors_robot2.png"]),
])
def test_save_paper_figures(case1, case, names, tmp_path):
    paths = plotting.save_paper_figures(case1, tmp_path, case=case, dpi=60)
    assert [p.name for p in paths] == names
    for p in paths:
        _nonempty_png(p)
    with pytest.raises(ValueError):
        plotting.save_paper_figures(case1, tmp_path, case="case3")


def test_save_overview_figures(formation4, tmp_path):
    paths = plotting.save_overview_figures(formation4, tmp_path, agent=3, dpi=60)
    assert [p.name for p in paths] == ["payload.png", "agent3.png", "internal_force.png"]
    for p in paths:
        _nonempty_png(p)


@pytest.mark.parametrize("which", ["case1", "formation4"])
def test_animation_gif(which, request, tmp_path):
    result = request.getfixturevalue(which)
    path = animate(result, tmp_path / "a.gif", max_frames=8, dpi=40)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames > 1
        assert im.n_frames <= 9


def test_animation_rejects_single(single, tmp_path):
    with pytest.raises(TypeError):
        animate(single, tmp_path / "a.gif")


# ---- command line ---------------------------------------------------------------------------

def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "nhwmm", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_cli_run_case1(tmp_path):
    p = _cli("run", "case1", "--out", "out", "--duration", "1", "--record-every", "10",
             "--no-animation", cwd=tmp_path)
    assert p.returncode == EXIT_OK, p.stderr
    out = tmp_path / "out"
    for name in ("fig7_payload.png", "fig8a_robot1.png", "fig8b_robot2.png",
                 "fig8c_internal_force.png", "result.npz", "metrics.json"):
        assert (out / name).stat().st_size > 0, name
    assert not (out / "animation.gif").exists()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["final_time"] == pytest.approx(1.0)
    assert "initial_payload_error" in p.stdout and "metrics.json" in p.stdout
    assert Result.load_npz(out / "result.npz").n_samples == 101


def test_cli_formation_with_animation(tmp_path):
    code = main(["run", "formation", "--agents", "3", "--out", str(tmp_path),
                 "--duration", "0.5", "--record-every", "100"])
    assert code == EXIT_OK
    for name in ("payload.png", "agent0.png", "internal_force.png", "animation.gif"):
        assert (tmp_path / name).stat().st_size > 0, name


def test_cli_paper_writes_figures_7_to_10(tmp_path):
    code = main(["run", "paper", "--out", str(tmp_path), "--duration", "1", "--record-every", "10",
                 "--no-animation"])
    assert code == EXIT_OK
    for name in ("case1/fig7_payload.png", "case1/fig8a_robot1.png", "case1/fig8b_robot2.png",
                 "case1/fig8c_internal_force.png", "case2/fig9_payload.png",
                 "case2/fig10_errors.png", "case1/metrics.json", "case2/metrics.json",
                 "case_comparison.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    m1 = json.loads((tmp_path / "case1/metrics.json").read_text())
    m2 = json.loads((tmp_path / "case2/metrics.json").read_text())
    assert m1["name"] == "case1" and m2["name"] == "case2"


def test_cli_single(tmp_path, capsys):
    code = main(["single", "--out", str(tmp_path), "--duration", "0.5", "--record-every", "50"])
    assert code == EXIT_OK
    assert (tmp_path / "single.png").stat().st_size > 0
    assert Result.load_npz(tmp_path / "result.npz").n_samples == 11
    assert "single.png" in capsys.readouterr().out


def test_cli_bad_toml(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = 1.0\n[control]\nee_kpp = 3.0\n")
    p = _cli("run", str(bad), "--out", "out", cwd=tmp_path)
    assert p.returncode == EXIT_BAD_INPUT
    assert "control.ee_kpp" in p.stderr and "Traceback" not in p.stderr


def test_cli_bad_input_exit_codes(tmp_path, capsys):
    assert main(["run", str(tmp_path / "missing.toml"), "--out", str(tmp_path)]) == \
        EXIT_BAD_INPUT
    assert main(["run", "formation", "--agents", "1", "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "at least 2 agents" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["run"])
    assert e.value.code == 2


def test_cli_divergence(tmp_path):
    toml = tmp_path / "div.toml"
    toml.write_text("duration = 2.0\ndt = 0.2\n")
    p = _cli("run", str(toml), "--out", "out", cwd=tmp_path)
    assert p.returncode == EXIT_DIVERGED, p.stderr
    assert "diverged" in p.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["diverged"] and metrics["error"]["quantity"]
    partial = Result.load_npz(tmp_path / "out" / "result.npz")
    assert 1 <= partial.n_samples < 11 and partial.error is not None
    assert (tmp_path / "out" / "payload.png").stat().st_size > 0


def test_cli_version():
    p = _cli("--version", cwd=REPO)
    assert p.returncode == 0 and p.stdout.strip() == f"nhwmm {nhwmm.__version__}"


def test_every_error_and_warning_class_is_importable_from_nhwmm():
    """docs/errors.md: every class of nhwmm.errors is also importable from nhwmm (and listed in
    its __all__, so `from nhwmm import *` has them)."""
    import inspect

    import nhwmm
    import nhwmm.errors as errors

    classes = [
        name
        for name, obj in vars(errors).items()
        if inspect.isclass(obj)
        and obj.__module__ == errors.__name__
        and issubclass(obj, (Exception, Warning, KeyboardInterrupt))
    ]
    assert {"MemoryLimitError", "RunInterrupted", "LinkageWarning"} <= set(classes)
    missing = [c for c in classes if getattr(nhwmm, c, None) is not getattr(errors, c)]
    assert missing == [], missing
    unlisted = [c for c in classes if c not in nhwmm.__all__]
    assert unlisted == [], unlisted
