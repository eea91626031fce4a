"""Working with results: progress bars, pandas tables with units, the notebook view, figures and
animations that scale to many agents."""

from __future__ import annotations

import io
import shutil
import subprocess
import time

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

import nhwmm  # noqa: E402
from nhwmm import _core, animation, plotting, progress  # noqa: E402
from nhwmm.display import metric_rows  # noqa: E402
from nhwmm.errors import ConfigError  # noqa: E402
from nhwmm.tables import SIGNALS  # noqa: E402


@pytest.fixture(scope="module")
def case1():
    return nhwmm.simulate(nhwmm.paper_case1().replace(duration=1.0, record_every=20),
                          progress=False)


@pytest.fixture(scope="module")
def formation12():
    return nhwmm.simulate(nhwmm.formation(12).replace(duration=1.0, record_every=20),
                          progress=False)


@pytest.fixture(scope="module")
def formation40():
    return nhwmm.simulate(nhwmm.formation(40).replace(duration=0.5, record_every=25),
                          progress=False)


@pytest.fixture(scope="module")
def single():
    return nhwmm.simulate_single(duration=0.5, record_every=10, progress=False)


# ---- progress -------------------------------------------------------------------------------

def test_core_calls_the_progress_callback_with_steps_done_and_total():
    calls = []

    def seen(step, steps):
        if not calls:
            time.sleep(0.06)  # the next check is then due at once: a second call
        calls.append((step, steps))

    # a run of about 150 ms: the first check comes after 50 ms
    config = nhwmm.formation(32).replace(duration=6.0, record_every=100).to_dict()
    out = _core.simulate(config, seen)
    steps = out["meta"]["steps"]
    assert len(calls) >= 2, calls
    assert all(total == steps for _, total in calls)
    done = [d for d, _ in calls]
    assert done == sorted(done) and 0 < done[0] and done[-1] <= steps


def test_a_run_shorter_than_one_check_reports_its_end():
    # the core checks every 50 ms of wall time; a run or batch that ends before the first
    # check still gets one call with where it ended
    calls = []
    config = nhwmm.formation(4).replace(duration=0.02, record_every=10).to_dict()
    out = _core.simulate(config, lambda step, steps: calls.append((step, steps)))
    steps = out["meta"]["steps"]
    assert calls and calls[-1] == (steps, steps), calls
    calls.clear()
    _core.simulate_many([config, config], None, lambda done, total: calls.append((done, total)))
    assert calls and calls[-1] == (2, 2), calls


def test_an_exception_in_the_progress_callback_stops_the_run_and_is_raised():
    def stop(step, steps):
        raise ConfigError(f"stopped at {step}")

    config = nhwmm.formation(32).replace(duration=20.0, record_every=100).to_dict()
    with pytest.raises(ConfigError, match="stopped at"):
        _core.simulate(config, stop)
    with pytest.raises(ConfigError, match="stopped at"):
        _core.simulate_single({"duration": 200.0, "record_every": 1000}, stop)


def test_a_batch_on_the_cores_pool_reports_the_runs_finished():
    # 6 runs of about 0.1 s each on 2 threads (0.3 s in all): the 50 ms checks see the count rise
    calls = []
    configs = [nhwmm.formation(16).replace(duration=6.0, record_every=100).to_dict()] * 6
    outs = _core.simulate_many(configs, 2, lambda done, total: calls.append((done, total)))
    assert len(outs) == 6 and all("error" not in o for o in outs)
    assert len(calls) >= 2, calls
    assert all(total == 6 for _, total in calls)
    done = [d for d, _ in calls]
    assert done == sorted(done) and done[-1] <= 6 and done[0] < 6
    # the bar does not change the results: bitwise what a batch without it gives
    plain = _core.simulate_many(configs[:2], 2)
    for a, b in zip(outs[:2], plain):
        for k, v in b["signals"].items():
            assert np.array_equal(a["signals"][k], v), k


def test_an_exception_in_the_batch_progress_callback_stops_every_run():
    def stop(done, total):
        raise ConfigError(f"stopped with {done} of {total}")

    configs = [nhwmm.formation(16).replace(duration=20.0, record_every=100).to_dict()] * 2
    with pytest.raises(ConfigError, match="stopped with"):
        _core.simulate_many(configs, 2, stop)


def test_the_bar_appears_only_after_its_delay_and_completes():
    out = io.StringIO()
    with progress.ProgressBar("run", delay=3600.0, file=out) as bar:
        bar(10, 100)
    assert bar.bar is None and out.getvalue() == ""
    out = io.StringIO()
    with progress.ProgressBar("run", delay=0.0, file=out) as bar:
        bar(10, 100)
        bar(40, 100)
    assert bar.bar.n == 100 and "100/100" in out.getvalue()


def test_simulate_shows_the_bar_only_when_asked(monkeypatch, capsys):
    monkeypatch.setattr(progress, "DELAY", 0.0)
    scenario = nhwmm.formation(32).replace(duration=2.0, record_every=100)
    nhwmm.simulate(scenario, progress=True)
    err = capsys.readouterr().err
    steps = round(2.0 / scenario.to_dict()["dt"])
    assert f"{steps}/{steps}" in err
    nhwmm.simulate(scenario, progress=False)
    nhwmm.simulate(scenario)  # stderr is not a terminal under pytest: no bar by default
    assert capsys.readouterr().err == ""
    assert progress.progress_enabled(None) is False


# ---- tables ---------------------------------------------------------------------------------

def test_to_pandas_q_is_long_form_with_coordinate_names_and_units(case1):
    df = case1.to_pandas("q")
    assert list(df.columns) == ["t", "agent", "x", "y", "phi", "theta_r", "theta_l", "theta_1",
                                "theta_2"]
    assert len(df) == case1.n_samples * 2
    one = df[df.agent == 1]
    np.testing.assert_array_equal(one["t"].to_numpy(), case1.t)
    np.testing.assert_array_equal(one["theta_2"].to_numpy(), case1.q[:, 1, 6])
    np.testing.assert_array_equal(one["phi"].to_numpy(), case1.q[:, 1, 2])
    units = df.attrs["units"]
    assert units["t"] == "s" and units["x"] == "m" and units["theta_1"] == "rad"


def test_to_pandas_every_agent_signal_prefixes_the_signal(case1):
    df = case1.to_pandas()
    assert {"t", "agent", "q.x", "q.theta_r", "nu.thetadot_1", "tau.tau_l", "ee.x",
            "grasp_force.fy", "closure_residual", "ee_condition"} <= set(df.columns)
    assert df.attrs["units"]["tau.tau_l"] == "N m"
    assert df.attrs["units"]["grasp_force.fy"] == "N"
    np.testing.assert_array_equal(df[df.agent == 0]["grasp_force.fy"], case1.grasp_force[:, 0, 1])


def test_to_pandas_members_and_run_signals(formation12):
    r = formation12
    df = r.to_pandas("internal_force")
    m = r.meta["n_internal"]
    assert list(df.columns) == ["t", "member", "a", "b", "internal_force"]
    assert len(df) == r.n_samples * m
    row = df.iloc[m + 3]  # sample 1, member 3
    assert row["t"] == r.t[1] and row["internal_force"] == r.internal_force[1, 3]
    assert (row["a"], row["b"]) == tuple(r.meta["members"][3])
    pose = r.to_pandas(["payload_pose", "kinetic_energy"])
    assert list(pose.columns) == ["t", "payload_pose.x", "payload_pose.y", "payload_pose.psi",
                                  "kinetic_energy"]
    assert pose.attrs["units"]["payload_pose.psi"] == "rad"
    assert pose.attrs["units"]["kinetic_energy"] == "J"
    with pytest.raises(ValueError, match="different kinds"):
        r.to_pandas(["q", "payload_pose"])
    with pytest.raises(KeyError, match="no signal"):
        r.to_pandas("nope")


def test_every_recorded_signal_is_described_with_matching_components(case1, single):
    for r in (case1, single):
        for name in r.signal_names:
            info = SIGNALS[name]
            trailing = r[name].shape[(2 if r.is_collective and info.kind == "agent" else 1):]
            assert len(info.components) == int(np.prod(trailing)) or info.kind == "member", name
            assert len(info.units) == len(info.components)
    table = nhwmm.units_table()
    assert set(table.signal) == set(SIGNALS)
    assert table[(table.signal == "q") & (table.component == "theta_r")].unit.item() == "rad"


def test_single_wmm_table_has_agent_zero(single):
    df = single.to_pandas("q")
    assert (df.agent == 0).all() and len(df) == single.n_samples
    np.testing.assert_array_equal(df["theta_l"], single.q[:, 4])


# ---- the notebook view ----------------------------------------------------------------------

def test_repr_html_has_metrics_with_units_and_inline_png_thumbnails(case1, single):
    page = case1._repr_html_()
    assert "payload_error_2s" not in page or "n/a" in page
    assert "<td style='text-align:left'>initial_payload_error</td>" in page
    e0 = case1.metrics()["initial_payload_error"]
    assert f"{e0:.6g}</td><td>m</td>" in page
    assert page.count("src='data:image/png;base64,") == 2
    assert single._repr_html_().count("data:image/png;base64,") == 1


def test_metric_rows_summarize_more_than_eight_agents(formation12, case1):
    m = formation12.metrics()
    rows = {k: (v, u) for k, v, u in metric_rows(m)}
    ee = m["initial_ee_error"]
    assert rows["initial_ee_error"] == (
        f"max {max(ee):.6g}, median {float(np.median(ee)):.6g} (over 12 agents)", "m")
    rows2 = {k: v for k, v, _ in metric_rows(case1.metrics())}
    assert rows2["initial_ee_error"].count(",") == 1  # two agents: listed


def test_to_jshtml_embeds_a_player_with_every_frame(case1):
    page = animation.to_jshtml(case1, max_frames=5, dpi=30)
    fig, _, frames = animation._scene(case1, None, 5, 10)
    plt.close(fig)
    assert "<script" in page and "animation" in page.lower()
    # 51 samples, max_frames 5: stride 13, samples 0, 13, 26, 39 and the last, 50
    assert page.count("data:image/png;base64,") == len(frames) == 5
    assert frames == [0, 13, 26, 39, 50]


# ---- figures that scale ---------------------------------------------------------------------

def test_internal_force_envelope_draws_min_median_max_and_the_worst_members(formation12):
    r = formation12
    fig, ax = plotting.plot_internal_force(r)
    median = ax.lines[0]
    np.testing.assert_allclose(median.get_ydata(), np.median(r.internal_force, axis=1))
    band = ax.collections[0].get_paths()[0].vertices[:, 1]
    assert band.min() == pytest.approx(r.internal_force.min())
    assert band.max() == pytest.approx(r.internal_force.max())
    worst = plotting.worst_members(r, 3)
    err = np.abs(r.internal_force_error()).max(axis=0)
    assert err[worst[0]] == err.max() and list(err[worst]) == sorted(err[worst], reverse=True)
    for line, k in zip(ax.lines[2:], worst):
        np.testing.assert_array_equal(line.get_ydata(), r.internal_force[:, k])
    assert len(ax.lines) == 2 + 3
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    a, b = r.meta["members"][worst[0]]
    assert labels[0] == f"min-max of {r.meta['n_internal']} members"
    assert labels[3].startswith(f"member {a + 1}-{b + 1} ")
    plt.close(fig)


def test_plot_agents_small_multiples_then_heat_maps(formation12, formation40):
    fig, axes = plotting.plot_agents(formation12)
    assert len(axes) == 12 and axes[11].get_title() == "robot 12"
    np.testing.assert_array_equal(axes[5].lines[0].get_ydata(), formation12.ee_error(5))
    plt.close(fig)
    fig, axes = plotting.plot_agents(formation40)
    image = axes[0].images[0].get_array()
    assert image.shape == (40, formation40.n_samples)
    np.testing.assert_allclose(np.asarray(image[7]), np.maximum(
        formation40.ee_error(7), image.min()))
    plt.close(fig)


def test_save_agent_figures_one_file_per_agent_on_request(formation12, tmp_path):
    names = [p.name for p in plotting.save_agent_figures(formation12, tmp_path, dpi=40)]
    assert names == ["agents.png"]
    names = [p.name for p in plotting.save_agent_figures(formation12, tmp_path, per_agent=True,
                                                         dpi=40)]
    assert names == ["agents.png"] + [f"agent{i}.png" for i in range(12)]


def test_animation_of_many_agents_draws_every_agent_and_the_magnified_path(formation40,
                                                                          tmp_path):
    path = animation.animate(formation40, tmp_path / "a.gif", max_frames=6, dpi=40)
    fig, draw, frames = animation._scene(formation40, None, 6, 20, 40)
    with Image.open(path) as im:
        assert im.n_frames == len(frames) == 6  # 21 samples, stride 4
    ax = fig.axes[0]
    bodies = ax.collections[0]
    draw(frames[-1])
    assert len(bodies.get_paths()) == 40
    centre = bodies.get_paths()[7].vertices[:4].mean(axis=0)
    np.testing.assert_allclose(centre, formation40.q[frames[-1], 7, :2], atol=1e-12)
    assert len(ax.child_axes) == 1  # the inset with the payload path
    plt.close(fig)


def test_mp4_beside_the_gif_where_ffmpeg_exists(case1, tmp_path):
    if not animation.mp4_available():
        with pytest.raises(RuntimeError, match="ffmpeg"):
            animation.animate(case1, tmp_path / "a.mp4")
        pytest.skip("ffmpeg is not installed: MP4 export not exercised")
    path = animation.animate(case1, tmp_path / "a.mp4", max_frames=5, dpi=40)
    assert path.read_bytes()[4:8] == b"ftyp"  # an ISO media file, not an empty or text file
    ffprobe = shutil.which("ffprobe")
    if ffprobe is not None:  # ffmpeg's package ships it: count the frames written
        frames = subprocess.run(
            [ffprobe, "-v", "error", "-count_frames", "-select_streams", "v:0",
             "-show_entries", "stream=nb_read_frames", "-of", "csv=p=0", str(path)],
            capture_output=True, text=True, check=True).stdout.strip()
        assert int(frames) == 5


def test_a_batch_on_an_executor_shows_the_runs_done(monkeypatch, capsys):
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.setattr(progress, "DELAY", 0.0)
    scenarios = [nhwmm.paper_case1().replace(duration=0.1, record_every=50)] * 3
    with ThreadPoolExecutor(2) as pool:
        results = nhwmm.simulate_many(scenarios, executor=pool, progress=True)
    assert len(results) == 3
    assert "3/3" in capsys.readouterr().err
    with ThreadPoolExecutor(2) as pool:
        nhwmm.simulate_many(scenarios, executor=pool, progress=False)
    assert capsys.readouterr().err == ""
