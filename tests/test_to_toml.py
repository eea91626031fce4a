"""Scenario.to_toml writes the resolved scenario; it loads back to an equal scenario and a
bitwise-identical run."""

from __future__ import annotations

import numpy as np
import pytest

from nhwmm import Scenario, simulate, trajectories


@pytest.mark.parametrize("scenario", [
    Scenario.from_preset("case2"),
    Scenario.from_preset("formation", 3).replace({"agents.1.params": {"link2_mass": 1.25}}),
    Scenario.from_preset("case1").replace(
        reference=trajectories.waypoints([[0.5, 0.0], [0.6, 0.0], [0.6, 0.1]], speed=0.05,
                                         heading="tangent", heading_offset=0.1),
        name='odd "name" é'),
], ids=["case2", "formation3", "waypoints"])
def test_to_toml_loads_back_to_a_bitwise_identical_run(scenario, tmp_path):
    short = scenario.replace(duration=0.2)
    path = tmp_path / "s.toml"
    text = short.to_toml(path)
    assert path.read_text(encoding="utf-8") == text
    back = Scenario.from_toml(path)
    assert back == short and back.to_dict() == short.to_dict()
    a, b = simulate(short), simulate(back)
    for name in ("payload_pose", "payload_pose_desired"):
        assert np.array_equal(a.signals[name], b.signals[name]), name
