"""The command line for users: presets listed, quiet broken pipes, metrics with units and
summarized for many agents, a record that fits its budget, and every --help example valid."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
import time

import pytest

from nhwmm import Result
from nhwmm.cli import PRESET_LINES, _parser


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "nhwmm", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_presets_lists_every_target_one_line_each(tmp_path):
    p = _cli("presets", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert [line.split()[0] for line in lines] == list(PRESET_LINES)
    assert all(len(line.split()) > 3 for line in lines)


def test_an_unknown_preset_lists_the_presets(tmp_path):
    p = _cli("run", "case3", cwd=tmp_path)
    assert p.returncode == 2
    assert "case1, case2, case2_adaptive, paper, formation" in p.stderr and "nhwmm presets" in p.stderr
    assert "No such file" not in p.stderr and "Traceback" not in p.stderr


def test_a_broken_pipe_is_quiet(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "nhwmm", "presets"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=tmp_path)
    proc.stdout.close()  # the reader is gone before anything is written
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.returncode == 0, err
    assert err == ""


def test_metrics_print_with_units_and_are_summarized_above_eight_agents(tmp_path):
    p = _cli("run", "formation", "--agents", "9", "--duration", "0.3", "--no-animation",
             "--out", "f9", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    rows = {line.split()[0]: line.split(None, 1)[1] for line in p.stdout.splitlines()
            if line and not line.startswith(" ") and line != "wrote:"}
    metrics = json.loads((tmp_path / "f9" / "metrics.json").read_text())
    assert len(metrics["initial_ee_error"]) == 9  # the full table is in metrics.json
    ee = metrics["initial_ee_error"]
    assert rows["initial_ee_error"].startswith(f"max {max(ee):.6g}, median ")
    assert rows["initial_ee_error"].endswith("(over 9 agents) m")
    assert rows["final_time"] == "0.3 s"
    assert rows["internal_force_peak_error"].endswith(" N")
    assert rows["initial_payload_error"].endswith(" m")
    assert rows["payload_error_2s"] == "n/a"
    for name in ("agents.png", "payload.png", "internal_force.png"):
        assert (tmp_path / "f9" / name).stat().st_size > 0


def test_the_record_is_decimated_to_fit_its_budget_and_says_so(tmp_path):
    p = _cli("run", "formation", "--agents", "4", "--duration", "1", "--no-animation",
             "--max-record-mb", "0.5", "--out", "small", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    m = re.search(r"recording one sample every (\d+) steps", p.stderr)
    assert m, p.stderr
    every = int(m.group(1))
    result = Result.load_npz(tmp_path / "small" / "result.npz")
    assert result.meta["record_every"] == every > 1
    size = sum(a.nbytes for a in result.signals.values())
    assert size <= 0.5e6
    # one step finer would not have fitted
    per_sample = size / result.n_samples
    assert per_sample * (1000 // (every - 1) + 2) > 0.5e6
    # within the budget, or with --record-every, every step is kept and nothing is said
    p = _cli("run", "formation", "--agents", "4", "--duration", "1", "--no-animation",
             "--max-record-mb", "0.5", "--record-every", "1", "--out", "full", cwd=tmp_path)
    assert p.returncode == 0 and "recording one sample" not in p.stderr
    assert Result.load_npz(tmp_path / "full" / "result.npz").meta["record_every"] == 1


def test_a_record_budget_below_two_samples_is_refused_not_looped_on(tmp_path):
    # once an endless loop: no decimation fits a budget smaller than the first and last samples
    for target, extra in (("case1", []), ("formation", ["--agents", "300"])):
        p = subprocess.run([sys.executable, "-m", "nhwmm", "run", target, *extra, "--duration",
                            "0.05", "--no-animation", "--out", "o", "--max-record-mb", "1e-9"],
                           capture_output=True, text=True, cwd=tmp_path, timeout=120)
        assert p.returncode == 2, p.stderr
        assert "--max-record-mb 1e-09: a run records at least its first and last samples" \
            in p.stderr, p.stderr


def test_output_folder_names_have_no_spaces(tmp_path):
    (tmp_path / "s.toml").write_text('name = "five heavy"\nduration = 0.1\n')
    p = _cli("run", "s.toml", "--no-animation", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "nhwmm-five_heavy" / "result.npz").is_file()


def _examples(sub):
    text = sub.format_help()
    return [line.strip() for line in text.split("examples:", 1)[1].splitlines()
            if line.strip().startswith("nhwmm ")]


def test_every_help_example_is_valid_for_its_subcommand(tmp_path):
    parser = _parser()
    subs = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert set(subs) == {"run", "single", "presets", "view", "sweep"}
    # the sweep example's scenario file is part of its help text: write it, then run the example
    help_text = subs["sweep"].format_help()
    toml = help_text.split("# mass.toml:", 1)[1].split("\n", 1)[1]
    (tmp_path / "mass.toml").write_text("\n".join(line.strip() for line in toml.splitlines()))
    for example in _examples(subs["sweep"]):
        p = _cli(*shlex.split(example)[1:], cwd=tmp_path)
        assert p.returncode == 0, (example, p.stderr)
    assert (tmp_path / "out" / "mass-sweep" / "sweep.csv").is_file()
    pytest.importorskip("rerun")
    for name in ("run", "single", "presets", "view"):  # `view` reads what `run` wrote
        examples = _examples(subs[name])
        assert examples, name
        for example in examples:
            argv = shlex.split(example.split("#")[0])
            assert argv[1] == name, example
            p = _cli(*argv[1:], cwd=tmp_path)
            assert p.returncode == 0, (example, p.stderr)
            assert "Traceback" not in p.stderr
    assert (tmp_path / "out" / "case1" / "run.rrd").stat().st_size > 0
