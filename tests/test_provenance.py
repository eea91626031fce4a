"""Provenance of written results and the CLI's output folders (issue 11, item 5): every
``result.npz`` and ``metrics.json`` says which nhwmm wrote it and holds the resolved scenario,
which reproduces the run bitwise; a new run never mixes its files into another run's folder
unless told to (``--force``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

import nhwmm
from nhwmm import Result, Scenario


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "nhwmm", *args], capture_output=True,
                          text=True, timeout=300)


def test_result_and_metrics_carry_version_and_scenario(tmp_path: Path) -> None:
    out = tmp_path / "f3"
    p = _cli("run", "formation", "--agents", "3", "--duration", "0.3", "--no-animation",
             "--set", "payload.estimated_mass=2.5", "--out", str(out))
    assert p.returncode == 0, p.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["nhwmm_version"] == nhwmm.__version__
    loaded = Result.load_npz(out / "result.npz")
    assert loaded.meta["nhwmm_version"] == nhwmm.__version__
    # the scenario in metrics.json and in result.npz is the resolved one, override included ...
    for table in (metrics["scenario"], loaded.meta["scenario"]):
        again = Scenario.from_dict(table)
        assert again == nhwmm.formation(3).replace(
            {"payload.estimated_mass": 2.5, "duration": 0.3})
    # ... and it reproduces the run bitwise
    rerun = nhwmm.simulate(Scenario.from_dict(metrics["scenario"]), progress=False)
    for name in ("payload_pose", "q", "tau", "grasp_force"):
        assert np.array_equal(getattr(rerun, name), getattr(loaded, name)), name
    # `files` lists what the run wrote into the folder, figures included
    listed = set(metrics["files"])
    assert {"result.npz", "metrics.json", "payload.png", "agents.png"} <= listed
    assert listed == {p.name for p in out.iterdir()}


def test_a_folder_of_another_run_is_refused_without_force(tmp_path: Path) -> None:
    out = tmp_path / "run"
    first = _cli("run", "formation", "--agents", "3", "--duration", "0.2", "--no-animation",
                 "--per-agent-figures", "--out", str(out))
    assert first.returncode == 0, first.stderr
    assert (out / "agent2.png").is_file()
    (out / "notes.txt").write_text("the user's own file\n")
    before = (out / "metrics.json").read_bytes()
    second = _cli("single", "--duration", "0.2", "--out", str(out))
    assert second.returncode == 2
    assert "holds another run's files" in second.stderr and "--force" in second.stderr
    assert "Traceback" not in second.stderr
    assert (out / "metrics.json").read_bytes() == before  # nothing touched
    # with --force the previous run's files go (agent2.png is not the single run's), the
    # user's file stays
    forced = _cli("single", "--duration", "0.2", "--force", "--out", str(out))
    assert forced.returncode == 0, forced.stderr
    names = {p.name for p in out.iterdir()}
    assert "agent2.png" not in names and "payload.png" not in names
    assert {"single.png", "result.npz", "metrics.json", "notes.txt"} <= names
    assert json.loads((out / "metrics.json").read_text())["name"] == "single"


def test_force_removes_only_plain_names_listed(tmp_path: Path) -> None:
    """A doctored metrics.json cannot make --force delete outside the folder."""
    out = tmp_path / "run"
    out.mkdir()
    outside = tmp_path / "keep.txt"
    outside.write_text("x")
    (out / "metrics.json").write_text(json.dumps({"files": ["../keep.txt", str(outside), ".."]}))
    p = _cli("single", "--duration", "0.1", "--force", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert outside.read_text() == "x"


def test_paper_target_checks_both_case_folders(tmp_path: Path) -> None:
    (tmp_path / "case2").mkdir()
    (tmp_path / "case2" / "result.npz").write_bytes(b"")
    p = _cli("run", "paper", "--duration", "0.1", "--no-animation", "--out", str(tmp_path))
    assert p.returncode == 2 and "case2" in p.stderr
    assert not (tmp_path / "case1").exists()  # refused before anything ran
