"""The command line on bad input, memory errors and Ctrl-C: a message naming the option, key or
file, no traceback, and the exit codes of docs/errors.md."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import nhwmm
from nhwmm import cli, errors
from nhwmm.cli import (EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_OUT_OF_MEMORY, main)
from nhwmm.results import Result


def _cli(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "nhwmm", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize("args, named", [
    (["run", "formation", "--agents", "-1"], "--agents: must be at least 0, got -1"),
    (["run", "formation", "--agents", "1"], "at least 2 agents"),
    (["run", "formation", "--agents", "9" * 400], "--agents: an integer of 400 digits"),
    (["run", "case1", "--record-every", "0"], "--record-every: must be at least 1"),
    (["run", "case1", "--duration", "nan"], "--duration: must be a finite number > 0"),
    (["run", "case1", "--duration", "1e400"], "--duration: must be a finite number > 0"),
    (["single", "--duration", "-1"], "--duration: must be a finite number > 0"),
    (["run", "case1", "--set", "dt=" + "1" * 400], "config key `dt`: the integer <400-digit"),
    (["single", "--set", "dt=" + "1" * 400], "config key `dt`: the integer <400-digit"),
    (["run", "case1", "--set", "dt=" + "1" * 5000], "--set dt: unreadable value"),
    (["run", "case1", "--set", "dt=" + "[" * 5000 + "]" * 5000], "--set dt: unreadable value"),
    (["run", "case1", "--set", "payload.mas=1"], "payload.mas"),
    (["run", "case1", "--set", "dt=[[[[[[1]]]]]]"], "config key `dt`"),
    (["single", "--set", "dt=1", "--set", "dt.x=2"], "--set dt.x: `dt` is set to a value"),
    (["run", "/dev/zero"], "/dev/zero: not a regular file"),
    (["run", "case3"], "'case3': neither a preset name"),
])
def test_bad_input_exits_2_naming_it(args, named, tmp_path):
    p = _cli(*args, "--out", "out", cwd=tmp_path)
    assert p.returncode == EXIT_BAD_INPUT, p.stderr
    assert named in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "out").exists()


def test_bad_scenario_files_exit_2_naming_the_file(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    latin = tmp_path / "latin1.toml"
    latin.write_bytes(b'name = "caf\xe9"\n')
    deep = tmp_path / "deep.toml"
    deep.write_text("dt = " + "[" * 600 + "1.0" + "]" * 600 + "\n")
    for path, named in ((fifo, "not a regular file"), (latin, "not UTF-8 text"),
                        (deep, "nested more than 64 levels deep"),
                        (tmp_path, "not a regular file")):
        p = _cli("run", str(path), "--out", "out", cwd=tmp_path)
        assert p.returncode == EXIT_BAD_INPUT, p.stderr
        assert f"{path}: {named}" in p.stderr and "Traceback" not in p.stderr


def test_unwritable_out_is_found_before_the_run(tmp_path, monkeypatch, capsys):
    def no_run(*args, **kwargs):
        raise AssertionError("the run started")
    monkeypatch.setattr(cli, "simulate", no_run)
    monkeypatch.setattr(cli, "simulate_single", no_run)
    monkeypatch.setattr(cli, "simulate_many", no_run)
    a_file = tmp_path / "file"
    a_file.write_text("")
    read_only = tmp_path / "ro"
    read_only.mkdir()
    read_only.chmod(0o500)
    outs = [a_file, a_file / "sub", Path("/proc/nhwmm-out")]
    if os.geteuid() != 0:  # root writes into read-only folders
        outs.append(read_only / "out")
    try:
        for out in outs:
            for argv in (["run", "case1"], ["run", "paper"], ["single"]):
                assert main([*argv, "--out", str(out)]) == EXIT_BAD_INPUT
                err = capsys.readouterr().err
                assert f"--out {out}" in err and "cannot write there" in err
    finally:
        read_only.chmod(0o700)


def test_output_folders_named_by_the_command_keep_only_safe_characters(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text('name = "../a/b c*é"\nduration = 0.01\n')
    p = _cli("run", str(toml), "--no-animation", cwd=tmp_path)
    assert p.returncode == EXIT_OK, p.stderr
    assert sorted(x.name for x in tmp_path.iterdir()) == ["nhwmm-.._a_b_c__", "s.toml"]
    assert (tmp_path / "nhwmm-.._a_b_c__" / "metrics.json").is_file()
    assert cli._folder_name("..") == "__" and cli._folder_name("") == "_"
    assert cli._folder_name("case1-v2.0_x") == "case1-v2.0_x"


def test_memory_error_exits_4_with_a_message(tmp_path, monkeypatch, capsys):
    def oom(*args, **kwargs):
        raise MemoryError("memory allocation of 115200064 bytes failed")
    monkeypatch.setattr(cli, "simulate", oom)
    assert main(["run", "case1", "--out", str(tmp_path)]) == EXIT_OUT_OF_MEMORY
    err = capsys.readouterr().err
    assert "out of memory: memory allocation of 115200064 bytes failed" in err
    monkeypatch.setattr(cli, "simulate_single", oom)
    assert main(["single", "--out", str(tmp_path)]) == EXIT_OUT_OF_MEMORY


class _Interrupted(KeyboardInterrupt):
    """What an interrupted run raises: a KeyboardInterrupt carrying the partial result."""

    def __init__(self, result):
        super().__init__()
        self.result = result


def test_an_interrupt_carrying_a_partial_result_writes_it_and_exits_130(tmp_path, monkeypatch,
                                                                       capsys):
    partial = nhwmm.simulate(nhwmm.paper_case1().replace(duration=0.05))

    def interrupted(*args, **kwargs):
        raise _Interrupted(partial)
    monkeypatch.setattr(cli, "simulate", interrupted)
    assert main(["run", "case1", "--out", str(tmp_path)]) == EXIT_INTERRUPTED
    assert "interrupted; writing what was computed" in capsys.readouterr().err
    back = Result.load_npz(tmp_path / "result.npz")
    assert back.n_samples == partial.n_samples == 51
    assert (tmp_path / "fig7_payload.png").stat().st_size > 0
    assert not (tmp_path / "animation.gif").exists()  # no animation after Ctrl-C
    # parallel runs carry one result per scenario
    monkeypatch.setattr(cli, "simulate_many", lambda *a, **k: (_ for _ in ()).throw(
        _Interrupted([partial, partial])))
    assert main(["run", "paper", "--out", str(tmp_path / "p")]) == EXIT_INTERRUPTED
    for case in ("case1", "case2"):
        assert json.loads((tmp_path / "p" / case / "metrics.json").read_text())["final_time"] \
            == pytest.approx(0.05)
    # an interrupt without a result still exits 130
    monkeypatch.setattr(cli, "simulate", lambda *a, **k: (_ for _ in ()).throw(
        KeyboardInterrupt()))
    assert main(["run", "case1", "--out", str(tmp_path / "none")]) == EXIT_INTERRUPTED


@pytest.mark.parametrize("argv", [["run", "case1", "--no-animation"],
                                  ["run", "paper", "--no-animation"], ["single"]])
def test_ctrl_c_during_a_run_writes_what_was_computed_and_exits_130(argv, tmp_path):
    # SIGINT from a timer thread 1 s into a run of 10 simulated hours (minutes of wall time)
    script = textwrap.dedent(f"""
        import os, signal, sys, threading
        from nhwmm.cli import main
        threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
        sys.exit(main({argv!r} + ["--duration", "36000", "--record-every", "1000",
                                  "--out", "out"]))
    """)
    p = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True,
                       text=True, timeout=90)
    assert p.returncode == EXIT_INTERRUPTED, p.stderr
    assert "interrupted" in p.stderr and "Traceback" not in p.stderr
    folders = [tmp_path / "out" / c for c in ("case1", "case2")] if "paper" in argv \
        else [tmp_path / "out"]
    for folder in folders:
        partial = Result.load_npz(folder / "result.npz")
        assert 1 <= partial.n_samples and partial.t[-1] < 36000.0
        assert json.loads((folder / "metrics.json").read_text())["final_time"] < 36000.0


def test_the_error_table_lists_every_class_and_exit_code():
    # docs/errors.md is the one table of errors: a class or exit code added later needs its row
    text = (Path(__file__).resolve().parents[1] / "docs" / "errors.md").read_text()
    classes = [name for name, obj in vars(errors).items()
               if isinstance(obj, type) and issubclass(obj, BaseException)
               and obj.__module__ == errors.__name__]
    assert "NhwmmError" in classes and "DivergenceError" in classes
    for name in classes:
        assert f"| `{name}` |" in text, name
    for name in dir(cli):
        if name.startswith("EXIT_"):
            assert f"\n| {getattr(cli, name)} |" in text, name


def test_a_write_error_after_the_run_exits_1_naming_the_path(tmp_path, monkeypatch, capsys):
    # the run is fine; writing its results fails (disk full): not "bad input" (2) but 1
    def full(result, out):
        raise OSError(28, "No space left on device", str(out / "result.npz"))
    monkeypatch.setattr(cli, "_write_data", full)
    code = main(["run", "case1", "--duration", "0.01", "--no-animation",
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_WRITE_FAILED == 1
    assert "could not be written" in err and str(tmp_path / "o" / "result.npz") in err
    assert "No space left on device" in err and "Traceback" not in err


def test_a_ctrl_c_while_the_results_are_written_keeps_result_and_metrics(tmp_path):
    # a Ctrl-C that arrived while result.npz was written used to leave it truncated and no
    # metrics.json; the test-only hook sends SIGINT at that moment
    import os

    env = {**os.environ, cli._TEST_INTERRUPT_ENV: "1"}
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "nhwmm", "run", "case1", "--duration", "0.5",
                        "--out", str(out)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300, env=env)
    assert p.returncode == EXIT_INTERRUPTED, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr, p.stderr
    r = Result.load_npz(out / "result.npz")
    assert r.n_samples >= 2
    record = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert record["files"] == ["result.npz", "metrics.json"]
    # nothing else: no temporary files, the figures and animation skipped
    assert sorted(f.name for f in out.iterdir()) == ["metrics.json", "result.npz"]


@pytest.mark.parametrize("bad", ["/nonexist/a.rrd", "{tmp}", "/dev/full"])
def test_an_rrd_path_that_cannot_be_written_is_refused_before_the_run(tmp_path, bad):
    # it used to fail after the run with rerun's RuntimeError traceback (exit 1), the result lost
    bad = bad.format(tmp=tmp_path)
    out = tmp_path / "out"
    p = _cli("run", "case1", "--duration", "0.2", "--no-animation", "--out", str(out),
             "--rrd", bad, cwd=tmp_path)
    assert p.returncode == EXIT_BAD_INPUT and "--rrd" in p.stderr, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr and not out.exists()
    p = _cli("view", str(tmp_path / "x.npz"), "--save", bad, cwd=tmp_path)
    assert p.returncode == EXIT_BAD_INPUT and "--save" in p.stderr, (p.returncode, p.stderr)
    with pytest.raises(errors.ConfigError, match=r"^viewer .*cannot write there"):
        nhwmm.simulate(nhwmm.Scenario.from_preset("case1").replace(duration=0.2), viewer=bad)
