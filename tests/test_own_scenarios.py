"""Scenarios of a user's own: base paths derived from the payload's, the reach check, and the
README's four examples (nhwmm.scenarios.EXAMPLES) on the analytic plant and on rapier."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import nhwmm
from nhwmm import scenarios
from nhwmm.errors import ConfigError, ReachWarning, ScenarioError


def _min_base_distance(r: nhwmm.Result) -> float:
    q = np.stack([r.agent_signal("q", i)[:, :2] for i in range(r.n_agents)], axis=1)
    return min(float(np.linalg.norm(q[:, i] - q[:, j], axis=1).min())
               for i in range(r.n_agents) for j in range(i))


# measured payload RMS error after 4 s and least base distance: waypoint_turn 3.0e-7 m, 1.00 m;
# turn_in_place 1.9e-14 m, 1.17 m; circle 1.6e-8 m, 1.44 m; formation_north 9.3e-7 m, 1.00 m
@pytest.mark.parametrize("name", sorted(scenarios.EXAMPLES))
def test_examples_converge_with_bases_apart(name: str) -> None:
    s = scenarios.EXAMPLES[name]()
    with warnings.catch_warnings():
        warnings.simplefilter("error", ReachWarning)
        r = nhwmm.simulate(s)
    assert not r.diverged
    assert r.metrics()["payload_rms_error_after_4s"] < 1e-3
    assert _min_base_distance(r) >= 0.4


def test_examples_converge_on_the_rapier_plant_too() -> None:
    """The issue's target on the contact plant: payload error below 2 cm after 4 s. Measured
    (first 5 s of each, `plant = "rapier"` defaults; `python -m nhwmm.analysis examples --plant
    rapier --duration 5`): largest error after 4 s 1.2e-5 m
    (waypoint_turn), 6.0e-6 m (turn_in_place), 2.2e-5 m (circle), 1.8e-4 m (formation_north);
    the bound, 2 mm, is 10x the worst and 10x stricter than the issue's 2 cm."""
    names = sorted(scenarios.EXAMPLES)
    runs = nhwmm.simulate_many([scenarios.EXAMPLES[k]().replace({"plant": "rapier",
                                                                  "duration": 5.0})
                                for k in names], progress=False)
    for name, r in zip(names, runs):
        assert not r.diverged, name
        after = r.t >= 4.0
        assert after.sum() > 100, name
        assert float(np.max(r.payload_error()[after])) < 2e-3, name
        assert _min_base_distance(r) >= 0.4, name


def test_turn_in_place_ends_turned_by_the_angle() -> None:
    r = nhwmm.simulate(scenarios.turn_in_place())
    # measured: |pose - (0.5, 0, pi/2)| below 1e-9 at the end
    assert np.allclose(r.payload_pose[-1], [0.5, 0.0, np.pi / 2], atol=1e-6)


def test_the_formation_north_command_is_the_example() -> None:
    s = nhwmm.formation(5).replace({"reference.velocity": [0.0, 0.1]})
    assert s.replace(name="formation_north") == scenarios.formation_north()


def test_replacing_the_reference_origin_moves_the_derived_bases() -> None:
    # the bug report: reference.origin = [2, 1] was refused (grasp 1.53 m from the shoulder)
    r = nhwmm.simulate(nhwmm.paper_case1().replace({"reference.origin": [2.0, 1.0]},
                                                   duration=6.0))
    # agent 0's look-ahead point starts at the origin plus its offset (-0.5, 0.5)
    assert np.allclose(r.agent_signal("base_desired", 0)[0], [1.5, 1.5])
    assert r.metrics()["payload_rms_error_after_4s"] < 1e-3


def test_base_start_is_refused_with_a_derived_path_and_read_with_a_line() -> None:
    with pytest.raises(ConfigError, match=r"agents\[0\]\.base_start.*base_path = \"line\""):
        nhwmm.paper_case1().replace({"agents.0.base_start": [0.0, 0.5]})
    with pytest.raises(ConfigError, match=r"agents\[0\]\.base_offset"):
        nhwmm.Scenario.from_dict({"agents": [{"base_path": "line", "base_offset": [0, 1]}, {}]})
    with pytest.raises(ConfigError, match=r"agents\[0\]\.base_path.*derived, line"):
        nhwmm.Scenario.from_dict({"agents": [{"base_path": "curve"}, {}]})
    # "line" keeps the derived path's start and the reference's velocity: the same run
    line = nhwmm.Scenario.from_dict({"agents": [{"base_path": "line"}, {"base_path": "line"}]})
    assert line.to_dict()["agents"][0]["base_start"] == [0.0, 0.5]
    assert line.to_dict()["agents"][0]["base_velocity"] == [0.1, 0.0]
    a = nhwmm.simulate(line.replace(duration=1.0))
    b = nhwmm.simulate(nhwmm.paper_case1().replace(duration=1.0))
    assert np.array_equal(a.q, b.q)
    # to_toml round trip of a line agent
    assert nhwmm.Scenario.from_dict(line.to_dict()) == line


def test_reach_check_errors_name_agent_and_time() -> None:
    with pytest.raises(ScenarioError, match=r"agent 1: at t = 1\.45.* s .*0\.1720, 0\.8560"):
        nhwmm.paper_case1().replace({"reference.amplitude": [0.0, 0.5]})
    tangent_corner = {"preset": "formation", "agents": 3,
                      "reference": nhwmm.trajectories.waypoints(
                          [(0, 0), (1, 0), (1, 1)], heading="tangent")}
    with pytest.raises(ScenarioError, match=r"reverses direction at t = .*offset 0\.8500 m"):
        nhwmm.Scenario.from_dict(tangent_corner)


def test_an_arm_near_its_singularity_warns() -> None:
    # grasp (0, 0.2), base 0.2 m further out on a straight reference: |sin theta_2| = 0.298
    s = nhwmm.paper_case1().replace({"reference.amplitude": [0.0, 0.0],
                                     "agents.0.base_offset": [0.0, 0.4],
                                     "agents.0.initial_base_offset": [0.0, 0.0]}, duration=0.1)
    with pytest.warns(ReachWarning, match=r"agent 0: at t = 0 s .*\|sin theta_2\| = 0\.298"):
        nhwmm.simulate(s)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ReachWarning)
        nhwmm.simulate(nhwmm.paper_case1().replace(duration=0.1))


def test_the_bug_report_commands_run(tmp_path) -> None:
    # `nhwmm run formation --agents 5 --set 'reference.velocity=[0,0.1]'` diverged at t = 2.0 s
    # and `--set 'reference.origin=[2,1]'` was refused; both run now (the example's metric
    # is checked above, here the command line's path to it over 3 s)
    import json
    import subprocess
    import sys

    for i, change in enumerate(["reference.velocity=[0,0.1]", "reference.origin=[2,1]"]):
        p = subprocess.run([sys.executable, "-m", "nhwmm", "run", "formation", "--agents", "5",
                            "--set", change, "--duration", "5", "--no-animation", "--out",
                            f"o{i}"], capture_output=True, text=True, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        metrics = json.loads((tmp_path / f"o{i}" / "metrics.json").read_text())
        # measured: 1.1e-6 m and 1.0e-6 m over 4 s to 5 s
        assert metrics["payload_rms_error_after_4s"] < 1e-3, change
