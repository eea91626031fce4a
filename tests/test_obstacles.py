"""Obstacles, collision avoidance in the null space, the planned path (docs/avoidance.md).

The two examples (``examples/gap.toml``, ``examples/moving_obstacle.toml``) keep every base at
least ``control.safety_distance`` from the obstacles and the other bases while the payload
stays on its path; without avoidance they collide."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import matplotlib
import numpy as np
import pytest

import nhwmm
from nhwmm import Scenario, obstacles, plotting, simulate

matplotlib.use("Agg")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: The clearance may fall below the safety distance by at most this (m): the barrier holds it
#: to about 1e-6 m in the examples (measured below).
MARGIN = 1e-3


def _run(name: str, **replace: object) -> nhwmm.Result:
    s = Scenario.from_toml(EXAMPLES / name)
    return simulate(s.replace(**replace) if replace else s)


@pytest.fixture(scope="module")
def gap() -> nhwmm.Result:
    return _run("gap.toml")


@pytest.fixture(scope="module")
def moving() -> nhwmm.Result:
    return _run("moving_obstacle.toml")


@pytest.mark.parametrize("example", ["gap", "moving"])
def test_examples_keep_the_safety_distance_and_the_payload_on_its_path(example, request):
    r = request.getfixturevalue(example)
    m = r.metrics()
    safety = r.meta["scenario"]["control"]["safety_distance"]
    # measured: gap 0.1000012 / 0.1015 m, moving 0.1222 / 0.1127 m (obstacle / agents)
    assert m["min_clearance_obstacle"] >= safety - MARGIN
    assert m["min_clearance_agents"] >= safety - MARGIN
    assert np.all(r["clearance_obstacle"] >= safety - MARGIN)
    # the end-effector task is undisturbed: measured 2.9e-7 m (gap), 3.6e-6 m (moving)
    assert m["payload_rms_error_after_4s"] < 1e-3
    assert m["avoidance_infeasible_time"] is None
    # the barrier did the work: active for seconds, on every agent of the gap
    assert min(m["avoidance_active_time"]) > 1.0 if example == "gap" else \
        max(m["avoidance_active_time"]) > 1.0


def test_the_gap_narrows_the_formation_and_widens_it_again(gap):
    across = np.abs(gap.base[:, :, 1])  # (T, N): each look-ahead point's distance off the path
    before, narrowest, after = across[0], across.min(axis=0), across[-1]
    # measured: 0.75 m before and after (the bases' lines), 0.56 m at the narrowest (the gap
    # |y| < 1.0 m leaves 0.57 m for a footprint of 0.33 m kept 0.1 m clear)
    assert np.all(before == 0.75)
    assert np.all(narrowest < 0.75 - 0.1)
    assert np.all(np.abs(after - 0.75) < 1e-3)


@pytest.mark.parametrize("example", ["gap.toml", "moving_obstacle.toml"])
def test_without_avoidance_the_examples_collide(example):
    r = _run(example, control={"avoidance": "off"})
    # measured: -0.080 m (gap), -0.127 m (moving)
    assert r.metrics()["min_clearance_obstacle"] < 0.0
    assert not np.any(r["avoidance_active"])


def test_a_gap_narrower_than_the_narrowest_formation_is_refused_before_the_run():
    s = Scenario.from_toml(EXAMPLES / "gap.toml")
    # walls 4 m long 0.84 m apart: no 0.33 m footprint fits 0.1 m clear of both
    narrow = [obstacles.polygon([[2.0, 0.42], [6.0, 0.42], [6.0, 1.0], [2.0, 1.0]]),
              obstacles.polygon([[2.0, -0.42], [6.0, -0.42], [6.0, -1.0], [2.0, -1.0]])]
    with pytest.raises(nhwmm.ScenarioError, match=r"gap between obstacles\[0\] and obstacles\[1\]"):
        simulate(s.replace(obstacles=narrow))  # refused before the first step


def test_an_infeasible_passage_is_reported_as_it_runs():
    # a disc crossing the whole collective: the upper base cannot get out of its way within its
    # arm's reach; the run says so (signal, metric, warning) instead of colliding silently
    s = Scenario.from_preset("case1").replace(
        obstacles=[obstacles.circle((1.0, 3.0), 0.15, velocity=(0.0, -0.25))],
        control={"avoidance": "on"}, duration=11.0)
    with pytest.warns(nhwmm.errors.AvoidanceWarning, match="infeasible from t"):
        r = simulate(s)
    m = r.metrics()
    assert m["avoidance_infeasible_time"] is not None
    first = obstacles.first_infeasible(r)
    assert first is not None and first[0] == pytest.approx(m["avoidance_infeasible_time"])


def test_avoidance_off_is_bitwise_the_run_without_obstacles():
    plain = simulate(Scenario.from_preset("case1").replace(duration=2.0))
    with_obstacle = simulate(Scenario.from_preset("case1").replace(
        duration=2.0, obstacles=[obstacles.circle((1.0, 2.0), 0.2)]))
    for name in plain.signal_names:
        assert np.array_equal(plain[name], with_obstacle[name]), name
    assert "clearance_obstacle" not in plain.signal_names
    # the clearances of the run with the obstacle are recorded: (T, N)
    assert with_obstacle["clearance_obstacle"].shape == (with_obstacle.n_samples, 2)


def test_obstacle_keys_are_checked_naming_the_key():
    s = Scenario.from_preset("case1")
    bad = [
        ({"kind": "circle", "center": [0, 0], "radius": -1.0}, nhwmm.ParameterError,
         r"obstacles\[0\]\.radius"),
        ({"kind": "polygon", "points": [[0, 0], [1, 0], [1, 1], [0.9, 0.1]]}, nhwmm.ConfigError,
         "convex"),
        ({"kind": "polygon", "points": [[0, 0], [1, 0]]}, nhwmm.ConfigError, "3 to"),
        ({"kind": "square", "center": [0, 0]}, nhwmm.ConfigError, "unknown obstacle kind"),
        ({"kind": "circle", "center": [0, 0], "radius": 1.0, "speed": 2.0}, nhwmm.ConfigError,
         r"obstacles\[0\]\.speed"),
    ]
    for obstacle, error, match in bad:
        with pytest.raises(error, match=match):
            simulate(s.replace(obstacles=[obstacle], duration=0.01))
    with pytest.raises(nhwmm.ConfigError, match="control.avoidance"):
        simulate(s.replace(control={"avoidance": "maybe"}, duration=0.01))
    with pytest.raises(nhwmm.ParameterError, match="control.safety_distance"):
        simulate(s.replace(control={"safety_distance": -0.1}, duration=0.01))


@pytest.mark.parametrize("example", ["moving_obstacle.toml", "gap_narrowing.toml"])
def test_scenarios_with_obstacles_round_trip_through_toml(example, tmp_path):
    s = Scenario.from_toml(EXAMPLES / example).replace(duration=0.5)
    path = tmp_path / "s.toml"
    s.to_toml(path)
    back = Scenario.from_toml(path)
    assert back == s
    a, b = simulate(s), simulate(back)
    assert np.array_equal(a["clearance_obstacle"], b["clearance_obstacle"])


def test_the_planner_finds_a_clear_path_and_refuses_an_unreachable_goal():
    field = [obstacles.circle((1.0, 0.0), 0.4), obstacles.circle((2.2, 0.6), 0.3),
             obstacles.polygon([[3.0, -1.0], [3.6, -1.0], [3.6, 0.3], [3.0, 0.3]])]
    points = nhwmm.plan_path((0.0, 0.0), (4.5, 0.0), field, 0.3)
    assert np.allclose(points[0], (0.0, 0.0)) and np.allclose(points[-1], (4.5, 0.0))
    # the scenario's planned reference is the same path, checked clear by the core
    s = Scenario.from_preset("case1").replace(
        obstacles=field, reference={"kind": "planned", "start": [0.0, 0.0], "goal": [4.5, 0.0],
                                    "footprint_radius": 0.3})
    ref = s.to_dict()["reference"]
    assert ref["kind"] == "waypoints" and np.allclose(ref["points"], points)
    t = np.linspace(0.0, 60.0, 3001)
    xy = nhwmm._core.evaluate_reference(s.to_dict(), t)["pose"][:, :2]
    for o in field:
        if o["kind"] == "circle":
            d = np.linalg.norm(xy - np.asarray(o["center"]), axis=1) - o["radius"]
            assert d.min() >= 0.3 - 1e-9  # measured: 0.34 m
    with pytest.raises(nhwmm.ScenarioError, match=r"goal .* within 0.3 m .* obstacles\[0\]"):
        nhwmm.plan_path((0.0, 0.0), (1.0, 0.3), field, 0.3)
    ring = [obstacles.circle((5 + np.cos(a), np.sin(a)), 0.3) for a in np.linspace(0, 6.0, 12)]
    with pytest.raises(nhwmm.ScenarioError, match="close every way"):
        nhwmm.plan_path((0.0, 0.0), (5.0, 0.0), ring, 0.2)


def test_a_planned_path_of_too_many_waypoints_is_refused_naming_spacing(tmp_path):
    # spacing=1e-8 used to abort the process (a failed allocation), 1e-6 to hang
    field = [obstacles.circle((1.0, 0.0), 0.3)]
    with pytest.raises(nhwmm.ConfigError, match=r"`spacing`.*at most 10000.*raise spacing"):
        nhwmm.plan_path((0, 0), (2, 0), field, 0.2, spacing=1e-8)
    with pytest.raises(nhwmm.ConfigError, match=r"`reference.spacing`"):
        Scenario.from_preset("case1").replace(
            obstacles=field, reference={"kind": "planned", "start": [0.0, 0.0],
                                        "goal": [2.0, 0.0], "footprint_radius": 0.2,
                                        "spacing": 1e-6})
    with pytest.raises(nhwmm.ParameterError, match="footprint_radius"):
        nhwmm.plan_path((0, 0), (2, 0), field, 1e300)
    with pytest.raises(nhwmm.ConfigError, match=r"`resolution`.*one grid cell"):
        nhwmm.plan_path((0, 0), (2, 0), field, 0.2, resolution=1e9)
    # the command line refuses it as bad input, before running
    toml = tmp_path / "planned.toml"
    toml.write_text('preset = "case1"\n[[obstacles]]\nkind = "circle"\ncenter = [1.0, 0.0]\n'
                    'radius = 0.3\n[reference]\nkind = "planned"\nstart = [0.0, 0.0]\n'
                    'goal = [2.0, 0.0]\nfootprint_radius = 0.2\nspacing = 1e-8\n')
    p = subprocess.run([sys.executable, "-m", "nhwmm", "run", str(toml), "--out",
                        str(tmp_path / "out"), "--no-animation"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "reference.spacing" in p.stderr, (p.returncode, p.stderr)


def test_obstacles_are_drawn_in_the_figures_and_the_animation(moving, tmp_path):
    from matplotlib.patches import Polygon

    fig, (a, _) = plotting.plot_payload(moving)
    assert any(isinstance(p, Polygon) and p.get_label() == "obstacle" for p in a.patches)
    fig, axes = plotting.plot_clearance(moving)
    assert len(axes) == 2 and len(axes[0].lines) >= 2
    from nhwmm import animation

    fig, draw, frames = animation._scene(moving, None, 10, 5)
    patches = [p for p in fig.axes[0].patches if p.get_label() == "obstacle"]
    draw(frames[-1])
    end = patches[0].get_xy().mean(axis=0)
    start = np.asarray(moving.meta["scenario"]["obstacles"][0]["center"])
    v = np.asarray(moving.meta["scenario"]["obstacles"][0]["velocity"])
    assert np.allclose(end, start + v * moving.t[frames[-1]], atol=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = animation.animate(moving, tmp_path / "a.gif", max_frames=5)
    assert Path(path).stat().st_size > 0


@pytest.mark.parametrize("avoidance", ["on", "off"])
def test_a_formation_that_narrows_passes_the_gap_and_widens_again(avoidance):
    r = _run("gap_narrowing.toml", control={"avoidance": avoidance})
    m = r.metrics()
    across = np.abs(r.base[:, :, 1])
    # measured: 0.53 m through the gap (0.2 + 0.6 * 0.55), 0.75 m after; 0.14 m clear of the
    # walls with or without avoidance; payload RMS 2.4e-8 m
    assert np.all(np.abs(across.min(axis=0) - 0.53) < 5e-3)
    assert np.all(np.abs(across[-1] - 0.75) < 1e-3)
    assert m["min_clearance_obstacle"] > 0.1
    assert m["payload_rms_error_after_4s"] < 1e-3


def test_a_formation_scale_beyond_the_arms_reach_is_refused():
    s = Scenario.from_toml(EXAMPLES / "gap_narrowing.toml")
    with pytest.raises(nhwmm.ScenarioError, match=r"formation_scale: agent 0's arm .* outside its reach"):
        s.replace(formation_scale=[[6.0, 1.0], [11.0, 0.2]])
    with pytest.raises(nhwmm.ConfigError, match=r"formation_scale\[1\]"):
        s.replace(formation_scale=[[6.0, 1.0], [5.0, 0.8]])


def test_six_agents_follow_a_planned_path_through_ten_obstacles_to_the_goal():
    s = Scenario.from_toml(EXAMPLES / "planned_field.toml")
    d = s.to_dict()
    assert len(d["obstacles"]) == 10 and d["reference"]["kind"] == "waypoints"
    r = simulate(s)
    m = r.metrics()
    # measured: 0.151 m to the obstacles, 0.159 m between bases (safety 0.1 m); payload RMS
    # error after 4 s 2.1e-6 m; at rest at the goal (20, 0) at the end
    assert m["min_clearance_obstacle"] >= 0.1 - MARGIN
    assert m["min_clearance_agents"] >= 0.1 - MARGIN
    assert m["payload_rms_error_after_4s"] < 1e-3
    assert m["avoidance_infeasible_time"] is None
    assert np.linalg.norm(r.payload_pose[-1, :2] - (20.0, 0.0)) < 1e-3
