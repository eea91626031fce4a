"""nhwmm.trajectories: the builders give reference tables the core reads, and the core's
evaluation (``_core.evaluate_reference``) follows each kind."""

from __future__ import annotations

import math

import numpy as np
import pytest

import nhwmm
from nhwmm import Scenario, _core, trajectories
from nhwmm.errors import ConfigError, NonFiniteError


def _with(reference: dict) -> Scenario:
    return Scenario.from_preset("case1").replace(reference=reference)


def _eval(s: Scenario, t) -> dict:
    return _core.evaluate_reference(s.to_dict(), list(map(float, t)))


def test_line_sine_defaults_are_the_papers_reference():
    paper = Scenario.from_preset("case1")
    s = _with(trajectories.line_sine())
    assert s.to_dict()["reference"] == paper.to_dict()["reference"]
    t = np.linspace(0.0, 20.0, 41)
    w = 0.2 * math.pi
    r = _eval(s, t)
    assert np.array_equal(r["pose"][:, 0], 0.5 + 0.1 * t)
    np.testing.assert_allclose(r["pose"][:, 1], 0.25 * np.sin(w * t), atol=1e-15)
    np.testing.assert_allclose(r["acceleration"][:, 1], -0.25 * w * w * np.sin(w * t), atol=1e-15)


def test_line_sine_phase_per_axis():
    s = _with(trajectories.line_sine(amplitude=(0.05, 0.25), phase=(0.0, math.pi / 2)))
    assert s.to_dict()["reference"]["phase"] == [0.0, math.pi / 2]
    t = np.array([0.0, 1.0, 2.5])
    w = 0.2 * math.pi
    p = _eval(s, t)["pose"]
    np.testing.assert_allclose(p[:, 0], 0.5 + 0.1 * t + 0.05 * np.sin(w * t), atol=1e-15)
    np.testing.assert_allclose(p[:, 1], 0.25 * np.cos(w * t), atol=1e-15)


def test_arc_follows_its_circle_with_the_tangent_heading():
    s = _with(trajectories.arc(center=(0.5, 0.25), radius=0.25, start_angle=-math.pi / 2,
                               speed=0.05, heading="tangent"))
    t = np.linspace(0.0, 10.0, 11)
    r = _eval(s, t)
    theta = -math.pi / 2 + 0.2 * t
    np.testing.assert_allclose(r["pose"][:, 0], 0.5 + 0.25 * np.cos(theta), atol=1e-15)
    np.testing.assert_allclose(r["pose"][:, 1], 0.25 + 0.25 * np.sin(theta), atol=1e-15)
    np.testing.assert_allclose(np.hypot(*r["twist"][:, :2].T), 0.05, rtol=1e-14)
    # tangent of a counter-clockwise circle: theta + pi/2, turning at the angular speed
    np.testing.assert_allclose(np.cos(r["pose"][:, 2] - theta - math.pi / 2), 1.0, atol=1e-14)
    np.testing.assert_allclose(r["twist"][:, 2], 0.2, rtol=1e-12)


def test_waypoints_start_and_end_at_rest_on_their_points():
    pts = [[0.5, 0.0], [0.7, 0.0], [0.7, 0.2]]
    s = _with(trajectories.waypoints(pts, speed=0.05, accel=0.05))
    assert s.to_dict()["reference"]["points"] == pts
    r = _eval(s, [0.0, 1e3])
    np.testing.assert_allclose(r["pose"][:, :2], [pts[0], pts[-1]], atol=1e-12)
    assert np.abs(r["twist"]).max() < 1e-12
    t = np.linspace(0.0, 60.0, 6001)
    tw = _eval(s, t)
    assert np.hypot(*tw["twist"][:, :2].T).max() <= 0.05 * (1 + 1e-9)
    assert np.hypot(*tw["acceleration"][:, :2].T).max() <= 0.05 * (1 + 1e-9)


def test_samples_from_arrays_and_from_csv_are_the_same(tmp_path):
    t = np.array([0.0, 1.0, 2.0, 4.0])
    x = 0.5 + 0.1 * t
    y = np.array([0.0, 0.02, 0.0, -0.03])
    psi = np.array([0.0, 0.05, 0.1, 0.0])
    a = trajectories.samples(t, x, y, psi)
    path = tmp_path / "path.csv"
    path.write_text("t,x,y,psi\n" + "".join(
        ",".join(repr(float(v)) for v in r) + "\n" for r in zip(t, x, y, psi)))
    assert trajectories.samples(path) == a
    r = _eval(_with(a), t)
    np.testing.assert_allclose(r["pose"], np.column_stack([x, y, psi]), atol=1e-15)


def test_bad_values_name_the_key(tmp_path):
    with pytest.raises(ConfigError, match=r"reference\.t\[2\]"):
        _with(trajectories.samples([0.0, 1.0, 1.0], [0.5, 0.5, 0.5], [0.0, 0.0, 0.0]))
    with pytest.raises(ConfigError, match=r"reference\.points"):
        _with(trajectories.waypoints([[0.5, 0.0]]))
    with pytest.raises(ConfigError, match=r"reference\.omega"):
        _with({**trajectories.arc((0.5, 0.25), 0.25), "omega": 1.0})
    with pytest.raises(ConfigError, match="header"):
        bad = tmp_path / "bad.csv"
        bad.write_text("t,x\n0,1\n")
        trajectories.samples(bad)
    with pytest.raises(NonFiniteError):
        _core.evaluate_reference(Scenario.from_preset("case1").to_dict(), [float("nan")])



@pytest.mark.parametrize("reference", [
    trajectories.waypoints([[0.5, 0.0], [0.9, 0.0], [0.9, 0.1]], speed=0.1, accel=0.1),
    trajectories.arc((0.5, 0.25), 0.25, start_angle=-math.pi / 2, speed=0.05),
    trajectories.line_sine(phase=(0.0, 0.5)),
], ids=["waypoints", "arc", "line_sine_phases"])
def test_case1_follows_a_reference_the_arms_can_absorb(reference):
    # paths within the arms' reach of the bases' straight lines; measured RMS 1.9e-6 to 3.0e-6 m
    s = Scenario.from_preset("case1").replace(reference=reference, duration=6.0)
    r = nhwmm.simulate(s)
    t = r.signals["t"]
    e = np.linalg.norm(r.signals["payload_pose"][:, :2] - r.signals["payload_pose_desired"][:, :2],
                       axis=1)
    assert np.sqrt(np.mean(e[t >= 4.0] ** 2)) < 3e-5
