"""The virtual linkage for any N: member selection, the even squeeze, the internal-force read-out.

Physics comes from the core; these tests only compare recorded signals (the resultant shares use
the core's dense G^-1 and W from :func:`nhwmm.grasp_description`).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import nhwmm
from nhwmm.errors import ConfigError
from nhwmm.scenarios import Scenario
from nhwmm.simulate import LINKAGE_MAX_CONDITION

RUN = {"duration": 3.0, "record_every": 10}


def _squeezed(base: Scenario, s: float) -> Scenario:
    d = base.to_dict()
    del d["control"]["internal_force"]
    d["control"]["squeeze"] = s
    return Scenario.from_dict(d)


@pytest.mark.parametrize("case", [nhwmm.paper_case1, nhwmm.paper_case2])
def test_two_agent_squeeze_is_bitwise_the_member_tension(case) -> None:
    base = case().replace(duration=2.0)
    a = nhwmm.simulate(base)
    b = nhwmm.simulate(_squeezed(base, 5.0))
    assert base.to_dict()["control"]["internal_force"] == [-5.0]
    assert a.signal_names == b.signal_names
    for name in a.signal_names:
        assert np.array_equal(a[name], b[name]), name


def test_squeeze_and_internal_force_together_are_a_config_error() -> None:
    d = nhwmm.paper_case1().to_dict()
    d["control"]["squeeze"] = 5.0
    with pytest.raises(ConfigError, match="squeeze"):
        Scenario.from_dict(d)


def test_formation_defaults_to_an_even_squeeze() -> None:
    control = nhwmm.formation(6).to_dict()["control"]
    assert control["squeeze"] == 5.0 and "internal_force" not in control
    # an explicit internal_force replaces the preset's squeeze
    s = Scenario.from_dict({"preset": "formation", "agents": [{}] * 6,
                            "control": {"internal_force": -2.0}})
    control = s.to_dict()["control"]
    assert "squeeze" not in control and control["internal_force"] == [-2.0] * 9


# Measured peak read-out / largest grasp force: 0.61 (N = 8), 1.17 (32), 0.68 (128), 3.19 (1024);
# the peak is the start-up transient (first samples).
@pytest.mark.parametrize("n", [8, 32, 128, 1024])
def test_internal_force_readout_stays_below_five_grasp_forces(n: int) -> None:
    r = nhwmm.simulate(nhwmm.formation(n).replace(**RUN))
    grasp = np.linalg.norm(r.grasp_force, axis=-1).max()
    ratio = np.abs(r.internal_force).max() / grasp
    print(f"N = {n}: cond(E) {r.meta['linkage_condition']:.1f}, peak read-out / largest grasp "
          f"force {ratio:.3f}")
    assert ratio < 5.0


def _internal_parts(r) -> np.ndarray:
    """Grasp forces minus each agent's share of their resultant, last sample, (N, 2)."""
    grasps = np.asarray(r.meta["grasps"])
    psi = r.payload_pose[-1, 2]
    d = nhwmm.grasp_description(grasps, psi)
    f = r.grasp_force[-1].reshape(-1)
    share = d["G_inv"][:, :3] @ (d["W"] @ f)
    return (f - share).reshape(-1, 2)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_even_squeeze_is_even_under_any_numbering(seed: int) -> None:
    base = nhwmm.formation(8)
    d = base.to_dict()
    perm = np.random.default_rng(seed).permutation(8)
    d["agents"] = [d["agents"][k] for k in perm]
    r = nhwmm.simulate(Scenario.from_dict(d).replace(**RUN))
    parts = _internal_parts(r)
    grasps = np.asarray(r.meta["grasps"])
    psi = r.payload_pose[-1, 2]
    rot = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    inward = -(grasps - grasps.mean(axis=0)) @ rot.T
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    mag = np.linalg.norm(parts, axis=1)
    angle = np.degrees(np.arccos(np.clip((parts * inward).sum(1) / mag, -1.0, 1.0)))
    spread = (mag.max() - mag.min()) / mag.mean()
    print(f"seed {seed}: |internal| {mag.min():.4f}..{mag.max():.4f} N (spread {spread:.2e}), "
          f"worst angle to the centroid {angle.max():.3e} deg")
    assert spread < 0.05
    assert angle.max() < 3.0


def test_conditioning_is_in_the_metadata() -> None:
    r = nhwmm.simulate(nhwmm.formation(8).replace(duration=0.01))
    e = nhwmm.grasp_description(np.asarray(r.meta["grasps"]))["E"]
    assert r.meta["linkage_condition"] == pytest.approx(np.linalg.cond(e), rel=1e-9)
    assert 0.5 < r.meta["linkage_min_bracing_sine"] <= 1.0


THIN = {"duration": 0.02, "control": {"squeeze": 0.0},
        "agents": [{"grasp": [-0.2, 0.0]}, {"grasp": [0.0, 1e-6]}, {"grasp": [0.2, 0.0]}]}


def test_a_thin_layout_warns_naming_the_measure_and_its_threshold() -> None:
    # the middle grasp 1 um off the line through the others: cond(E) 2.4e5, bracing sine 1e-5
    with pytest.warns(nhwmm.errors.LinkageWarning) as w:
        r = nhwmm.simulate(THIN)
    assert r.meta["linkage_condition"] > 1e5 and r.meta["linkage_min_bracing_sine"] < 1e-4
    message = str(w[0].message)
    assert "linkage_condition" in message and "1000" in message
    assert "linkage_min_bracing_sine" in message and "0.05" in message
    with pytest.warns(nhwmm.errors.LinkageWarning, match=r"scenario 1: .*linkage_condition"):
        nhwmm.simulate_many([{"duration": 0.02}, THIN], threads=1)


def _off_line(h: float) -> dict:
    return dict(THIN, agents=[{"grasp": [-0.2, 0.0]}, {"grasp": [0.0, h]}, {"grasp": [0.2, 0.0]}])


def test_the_bracing_threshold_separates_near_layouts_and_formations_do_not_warn() -> None:
    # the middle grasp 4 mm off the line: bracing sine 0.040 (cond(E) 61), below the 0.05
    # threshold; 6 mm off: sine 0.060 (cond(E) 41), above it
    with pytest.warns(nhwmm.errors.LinkageWarning, match="linkage_min_bracing_sine") as w:
        nhwmm.simulate(_off_line(0.004))
    assert "linkage_condition" not in str(w[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error", nhwmm.errors.LinkageWarning)
        r = nhwmm.simulate(_off_line(0.006))
        assert r.meta["linkage_min_bracing_sine"] == pytest.approx(0.06, abs=1e-3)
        for n in (2, 3, 8, 32):
            r = nhwmm.simulate(nhwmm.formation(n).replace(duration=0.01))
            assert r.meta["linkage_condition"] < LINKAGE_MAX_CONDITION
