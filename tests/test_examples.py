"""The example scripts run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_mass_uncertainty_sweep(tmp_path) -> None:
    out = tmp_path / "sweep.png"
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / "mass_uncertainty_sweep.py"), "--out", str(out),
         "--points", "3", "--duration", "6"],
        capture_output=True, text=True, timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert out.stat().st_size > 0
    rows = [line.split() for line in run.stdout.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 3
    rms = [float(r[1]) for r in rows]
    # estimates 0.5, 2.25, 4 kg (truth 2 kg): the error grows away from the truth either way
    assert rms[1] < rms[0] and rms[1] < rms[2]


def test_three_agent_scenario_file_runs_and_converges() -> None:
    import nhwmm

    s = nhwmm.Scenario.from_toml(EXAMPLES / "three_agents.toml")
    assert s.n_agents == 3
    d = s.to_dict()
    assert d["agents"][2]["params"]["link2_mass"] == 1.2
    assert d["agents"][2]["model"]["link2_mass"] == 1.07  # unknown to its controller
    r = nhwmm.simulate(s.replace(duration=6.0, record_every=10))
    late = r.t >= 4.0
    # measured: payload 9.8e-6 m, ee 1.0e-5 m
    assert r.payload_error()[late].max() < 1e-4
    assert max(r.ee_error(i)[late].max() for i in range(3)) < 1e-4
