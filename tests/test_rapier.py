"""The rapier plant from Python: the ``plant=`` keyword, the ``plant`` and ``[rapier]`` keys,
the extra arrays, step-by-step runs. The physics targets are asserted in Rust
(``crates/nhwmm_core/src/sim/rapier_tests.rs``); these runs are short."""

from __future__ import annotations

import numpy as np
import pytest

import nhwmm
from nhwmm import ConfigError, Simulation

SHORT = 0.05


def test_the_plant_keyword_switches_the_plant_and_round_trips_through_toml(tmp_path) -> None:
    s = nhwmm.paper_case1(plant="rapier")
    assert s.to_dict()["plant"] == "rapier"
    assert s.to_dict()["rapier"] == {"friction": 1.0, "substeps": 4, "iterations": 20}
    assert nhwmm.paper_case1().to_dict()["plant"] == "analytic"
    assert "rapier" not in nhwmm.paper_case1().to_dict()
    path = tmp_path / "s.toml"
    s.replace({"rapier.friction": 0.5}).to_toml(path)
    back = nhwmm.Scenario.from_toml(path)
    assert back.to_dict()["rapier"]["friction"] == 0.5
    for make in (nhwmm.paper_case2, lambda plant: nhwmm.formation(3, plant=plant)):
        assert make(plant="rapier").to_dict()["plant"] == "rapier"


@pytest.mark.parametrize(("changes", "key"), [
    ({"plant": "mujoco"}, "plant"),
    ({"plant": "rapier", "rapier": {"friction": 0.0}}, "rapier.friction"),
    ({"plant": "rapier", "rapier": {"friction": float("nan")}}, "rapier.friction"),
    ({"plant": "rapier", "rapier": {"substeps": 0}}, "rapier.substeps"),
    ({"plant": "rapier", "rapier": {"substeps": 65}}, "rapier.substeps"),
    ({"plant": "rapier", "rapier": {"iterations": 101}}, "rapier.iterations"),
    ({"plant": "rapier", "rapier": {"frction": 1.0}}, "rapier.frction"),
    ({"rapier": {"friction": 1.0}}, "rapier"),
])
def test_bad_plant_settings_are_config_errors_naming_the_key(changes, key) -> None:
    with pytest.raises(ConfigError, match=f"`{key}`"):
        nhwmm.Scenario(changes)


def test_a_rapier_run_has_the_analytic_arrays_and_the_wheel_contacts() -> None:
    a = nhwmm.simulate(nhwmm.paper_case1().replace(duration=SHORT))
    r = nhwmm.simulate(nhwmm.paper_case1(plant="rapier").replace(duration=SHORT))
    for name in a.signals:
        assert r[name].shape == a[name].shape, name
    T = len(r.t)
    assert r.wheel_slip.shape == (T, 2, 2, 2)
    assert r.wheel_normal_force.shape == (T, 2, 2)
    # the wheels carry the robots' weight (43-57 N each at rest, docs/rapier.md)
    assert np.all((r.wheel_normal_force > 20.0) & (r.wheel_normal_force < 90.0))
    # the first 50 ms on both plants: the payload paths stay within 1 mm (measured 1e-5 m)
    gap = np.linalg.norm(r.payload_pose[:, :2] - a.payload_pose[:, :2], axis=1)
    assert gap.max() < 1e-3
    assert r.to_pandas("wheel_slip").attrs["units"]["right_rolling"] == "m/s"


def test_step_by_step_on_rapier_equals_one_simulate_call_bitwise() -> None:
    s = nhwmm.paper_case1(plant="rapier").replace(duration=SHORT)
    whole = nhwmm.simulate(s)
    sim = Simulation(s)
    assert sim.advance_to(0.021)
    assert sim.advance_to(1.0)
    part = sim.result()
    for name in whole.signals:
        assert np.array_equal(part[name].view(np.uint64), whole[name].view(np.uint64)), name


def test_the_cli_runs_on_rapier(tmp_path) -> None:
    from nhwmm.cli import main

    out = tmp_path / "out"
    assert main(["run", "case1", "--plant", "rapier", "--duration", "0.02", "--no-animation",
                 "--out", str(out)]) == 0
    data = np.load(out / "result.npz")
    assert "wheel_slip" in data


def test_the_rapier_analysis_tabulates_the_grid_it_is_given() -> None:
    from nhwmm.analysis import path_difference, rapier_comparison

    analytic, rapier, rows = rapier_comparison(duration=SHORT, substeps=(4,),
                                               frictions=(1.0, 0.05))
    assert [(r["substeps"], r["friction"]) for r in rows] == [(4, 1.0), (4, 0.05)]
    assert path_difference(analytic, analytic) == 0.0
    # the default rapier run is the grid's (4, 1.0) run
    assert rows[0]["rms_whole"] == path_difference(analytic, rapier)
    assert not rows[0]["diverged"] and rows[1]["diverged"]
