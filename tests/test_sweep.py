"""nhwmm.sweep: one row per run (parameters, metrics, error), the same table whatever the executor
(a local process pool, one thread, a local Dask cluster of two worker processes), diverged and
invalid runs as rows, Ctrl-C keeping the finished rows; and the `nhwmm sweep` command."""

from __future__ import annotations

import concurrent.futures as cf
import json
from pathlib import Path

import pandas as pd
import pytest

import nhwmm
from nhwmm import Scenario
from nhwmm.errors import ConfigError, RunInterrupted
from nhwmm.sweep import TIMING_COLUMNS, sweep

SHORT = {"duration": 0.5}


def _base() -> nhwmm.Scenario:
    return nhwmm.paper_case2().replace(**SHORT)


def _strip(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=[c for c in TIMING_COLUMNS if c in df])


def test_a_grid_gives_one_row_per_combination_with_its_parameters_and_metrics():
    grid = {"payload.estimated_mass": [1.0, 2.0], "control.adaptation": ["off", "slotine_li"]}
    df = sweep(_base(), grid=grid)
    assert len(df) == 4
    assert list(df.columns[:3]) == ["run", "payload.estimated_mass", "control.adaptation"]
    assert df["payload.estimated_mass"].tolist() == [1.0, 1.0, 2.0, 2.0]
    assert df["error"].isna().all()
    # the metrics are Result.metrics() of each run: the fixed estimate stays at its value
    fixed = df[df["control.adaptation"] == "off"]
    assert fixed["payload_mass_estimate_final[0]"].tolist() == [1.0, 2.0]
    one = nhwmm.simulate(_base().replace(**{"payload.estimated_mass": 2.0}), progress=False)
    row = df.iloc[2]
    assert row["payload_rms_error_after_4s"] == one.metrics()["payload_rms_error_after_4s"]
    assert row["internal_force_peak_error"] == one.metrics()["internal_force_peak_error"]


def test_the_same_seed_gives_the_same_table_whatever_the_executor():
    samples = {"control.ee_kp": ("uniform", 60.0, 140.0), "payload.estimated_mass":
               ("choice", [1.5, 2.5])}
    args = dict(grid={"control.payload_kp": [20.0, 30.0]}, samples=samples, n=2, seed=7)
    pooled = sweep(_base(), **args)
    with cf.ThreadPoolExecutor(1) as one:
        serial = sweep(_base(), executor=one, **args)
    pd.testing.assert_frame_equal(_strip(pooled), _strip(serial))
    assert len(pooled) == 4 and pooled["control.ee_kp"].nunique() == 4
    other = sweep(_base(), **{**args, "seed": 8})
    assert not other["control.ee_kp"].equals(pooled["control.ee_kp"])


def test_a_local_dask_cluster_gives_the_same_table():
    distributed = pytest.importorskip("distributed")
    grid = {"payload.estimated_mass": [1.0, 1.5, 2.0]}
    local = sweep(_base(), grid=grid)
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            remote = sweep(_base(), grid=grid, executor=client.get_executor())
    pd.testing.assert_frame_equal(_strip(local), _strip(remote))


def test_a_diverged_or_invalid_run_is_a_row_with_its_error():
    df = sweep(_base(), grid={"divergence_limit": [1e9, 0.1], "payload.estimated_mass": [2.0]})
    assert df["error"].isna().tolist() == [True, False]
    assert "diverged" in df["error"][1].lower() or "divergence" in df["error"][1].lower()
    assert bool(df["diverged"][1])
    bad = sweep(_base(), grid={"payload.estimated_mass": [-1.0, 2.0]})
    assert bad["error"][0].startswith("ParameterError") and "estimated_mass" in bad["error"][0]
    assert bad["error"].isna().tolist() == [False, True]


def test_the_scenario_name_can_be_swept(tmp_path: Path):
    # it raised KeyError "['name'] not in index" (the metrics' name was dropped with the axis)
    from nhwmm.cli import main

    df = sweep(_base().replace(duration=0.05), grid={"name": ["a", "b"]})
    assert df["name"].tolist() == ["a", "b"] and df["error"].isna().all()
    assert "name" not in sweep(_base().replace(duration=0.05),
                               grid={"payload.estimated_mass": [1.0]}).columns
    f = tmp_path / "names.toml"
    f.write_text('preset = "case2"\nduration = 0.05\n[sweep]\ngrid = { name = ["a", "b"] }\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 0
    assert pd.read_csv(tmp_path / "o" / "sweep.csv")["name"].tolist() == ["a", "b"]


def test_a_partial_base_lets_the_number_of_agents_vary():
    df = sweep({"preset": "formation", "duration": 0.2}, grid={"agents": [2, 4]})
    assert df["error"].isna().all()
    assert df["initial_base_error[3]"].isna().tolist() == [True, False]


def test_bad_axes_are_config_errors():
    with pytest.raises(ConfigError, match="no axis"):
        sweep(_base())
    with pytest.raises(ConfigError, match="sweep.n"):
        sweep(_base(), samples={"control.ee_kp": ("uniform", 1.0, 2.0)})
    with pytest.raises(ConfigError, match="sweep.samples.control.ee_kp"):
        sweep(_base(), samples={"control.ee_kp": ("gamma", 1.0, 2.0)}, n=2)


def test_sweeps_too_large_or_with_bad_draws_are_refused_before_anything_runs():
    # n = 10^12 once grew the process's memory at 33 MB/s drawing rows that never ran
    for n in (10**12, 10**400, 1_000_001):
        with pytest.raises(ConfigError, match="runs .grid points times sweep.n.; at most 1000000"):
            sweep(_base(), samples={"payload.mass": ("uniform", 1.0, 2.0)}, n=n)
    with pytest.raises(ConfigError, match="at most 1000000"):
        sweep(_base(), grid={"payload.mass": [1.0] * 1001, "control.ee_kp": [1.0] * 1000})
    nan, inf = float("nan"), float("inf")
    for spec in (("uniform", nan, 2.0), ("uniform", 0.0, inf), ("uniform", -1e308, 1e308),
                 ("loguniform", 1.0, inf), ("normal", 0.0, nan), ("normal", inf, 1.0),
                 ("normal", 0.0, -1.0), ("uniform", 10**400, 1.0), ("uniform", "a", 1.0)):
        with pytest.raises(ConfigError, match="sweep.samples.payload.mass"):
            sweep(_base(), samples={"payload.mass": spec}, n=2)
    with pytest.raises(ConfigError, match="sweep.seed: expected a non-negative integer"):
        sweep(_base(), grid={"payload.mass": [1.0]}, seed=-1)
    with pytest.raises(ConfigError, match="sweep.grid: keys are dotted scenario keys"):
        sweep(_base(), grid={5: [1.0]})  # type: ignore[dict-item]
    with pytest.raises(ConfigError, match="`executor` must be a concurrent.futures.Executor"):
        sweep(_base(), grid={"payload.mass": [1.0]}, executor=5)  # type: ignore[arg-type]


def test_the_command_refuses_too_many_workers_and_starts_no_more_than_runs(tmp_path: Path):
    from nhwmm.cli import main

    f = tmp_path / "mass.toml"
    f.write_text('preset = "case2"\nduration = 0.05\n[sweep]\n'
                 'grid = { "payload.estimated_mass" = [1.0, 1.5] }\n')
    # --workers 10^6 once forked thousands of processes
    assert main(["sweep", str(f), "--out", str(tmp_path / "o1"), "--workers", "1025"]) == 2
    assert not (tmp_path / "o1").exists()
    started: list[int] = []
    real = cf.ProcessPoolExecutor

    class Counting(real):  # type: ignore[misc, valid-type]
        def __init__(self, max_workers: int) -> None:
            started.append(max_workers)
            super().__init__(max_workers)

    cf.ProcessPoolExecutor = Counting  # type: ignore[misc]
    try:
        assert main(["sweep", str(f), "--out", str(tmp_path / "o2"), "--workers", "40"]) == 0
    finally:
        cf.ProcessPoolExecutor = real  # type: ignore[misc]
    assert started == [2]
    assert len(pd.read_csv(tmp_path / "o2" / "sweep.csv")) == 2


_SWEEP_THEN_WAIT = """
import sys
import nhwmm
from nhwmm.errors import RunInterrupted
print("start", flush=True)
try:
    nhwmm.sweep({"duration": 30000.0, "record_every": 10000},
                grid={"payload.estimated_mass": [1.0, 2.0]}, progress=False)
except RunInterrupted as e:
    print("interrupted", len(e.result), flush=True)
    sys.exit(3)
"""


def test_a_ctrl_c_of_the_parent_alone_stops_the_running_workers(tmp_path: Path):
    """Jupyter's "interrupt kernel" and `kill -INT` reach the parent only, not its workers: the
    sweep's own pool terminates them, so nothing of the sweep keeps running (each run here
    would take minutes)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    p = subprocess.Popen([sys.executable, "-c", _SWEEP_THEN_WAIT], stdout=subprocess.PIPE,
                         text=True, start_new_session=True, cwd=tmp_path)
    try:
        assert p.stdout is not None and p.stdout.readline().strip() == "start"
        time.sleep(3.0)  # the two workers are forked and running their rows
        p.send_signal(signal.SIGINT)  # the parent only, not its process group
        out, _ = p.communicate(timeout=60)
        assert p.returncode == 3 and out.strip() == "interrupted 0", (p.returncode, out)
        # no process of the sweep's session is left (the workers were terminated)
        for _ in range(100):
            try:
                os.killpg(p.pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            os.killpg(p.pid, signal.SIGKILL)
            raise AssertionError("worker processes of the sweep were still running")
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)


class _StopsAtRun(cf.Executor):
    """Runs each task at once; the future of task `stop` raises KeyboardInterrupt (Ctrl-C)."""

    def __init__(self, stop: int) -> None:
        self.stop = stop

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
        f: cf.Future = cf.Future()
        if args[0][0] == self.stop:
            f.set_exception(KeyboardInterrupt())
        else:
            f.set_result(fn(*args, **kwargs))
        return f


def test_ctrl_c_keeps_the_finished_rows():
    with pytest.raises(RunInterrupted) as info:
        sweep(_base(), grid={"payload.estimated_mass": [1.0, 1.5, 2.0, 2.5]},
              executor=_StopsAtRun(2))
    done = info.value.result
    assert isinstance(done, pd.DataFrame)
    assert sorted(done["run"].tolist()) == [0, 1, 3]


def test_the_command_writes_the_table_and_plots(tmp_path: Path):
    from nhwmm.cli import main

    f = tmp_path / "mass.toml"
    f.write_text('preset = "case2"\nduration = 0.5\n[sweep]\n'
                 'grid = { "payload.estimated_mass" = [1.0, 1.5] }\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "out")]) == 0
    df = pd.read_csv(tmp_path / "out" / "sweep.csv")
    assert df["payload.estimated_mass"].tolist() == [1.0, 1.5]
    assert (tmp_path / "out" / "sweep_payload_rms_error_after_4s_vs_payload.estimated_mass.png"
            ).exists()
    # provenance: the version, the sweep table, the resolved base scenario and the files written
    prov = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert prov["nhwmm_version"] == nhwmm.__version__ and prov["runs"] == 2
    assert prov["sweep"] == {"grid": {"payload.estimated_mass": [1.0, 1.5]}}
    assert Scenario.from_dict(prov["base_scenario"]) == Scenario.from_dict(
        {"preset": "case2", "duration": 0.5})
    assert set(prov["files"]) == {p.name for p in (tmp_path / "out").iterdir()}
    # a second sweep into the same folder is refused, --force replaces the first one's files
    (tmp_path / "out" / "mine.txt").write_text("kept")
    assert main(["sweep", str(f), "--out", str(tmp_path / "out")]) == 2
    assert main(["sweep", str(f), "--out", str(tmp_path / "out"), "--force"]) == 0
    assert (tmp_path / "out" / "mine.txt").read_text() == "kept"
    f.write_text('preset = "case2"\n[sweep]\ngrd = {}\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o2")]) == 2


def test_the_readme_commands_write_their_figures(tmp_path: Path, capsys):
    from nhwmm.analysis import main as analysis

    assert analysis(["adaptive", "--out", str(tmp_path), "--dpi", "40"]) == 0
    out = capsys.readouterr().out
    assert "| payload RMS error 10-20 s (m) | 2.6e-06 | 0.00014 | 2.8e-06 |" in out
    assert (tmp_path / "adaptive_comparison.png").stat().st_size > 0
    assert analysis(["mass-sweep", "--out", str(tmp_path), "--points", "2", "--dpi", "40"]) == 0
    table = pd.read_csv(tmp_path / "mass_sweep.csv")
    assert table["mass_error"].tolist() == [-0.5, -0.5, 1.0, 1.0]
    assert (tmp_path / "mass_sweep.png").stat().st_size > 0


def test_the_command_sweeps_the_number_of_agents_of_a_formation_file(tmp_path: Path):
    """The file's keys go to each run unresolved, so a grid over `agents` of a formation file
    builds formations of those sizes (it once resolved the file first: every row failed with
    "agents = N only for preset = formation" and the command still exited 0)."""
    from nhwmm.cli import main

    f = tmp_path / "n.toml"
    f.write_text('preset = "formation"\nduration = 0.05\n[sweep]\ngrid = { agents = [2, 3] }\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    df = pd.read_csv(tmp_path / "o" / "sweep.csv")
    assert df["agents"].tolist() == [2, 3]
    assert df["error"].isna().all(), df["error"].tolist()


def test_the_command_exits_5_when_runs_failed_and_0_when_none_did(tmp_path: Path, capsys):
    """A sweep whose every run diverged once exited 0 like a good one; now it writes its table
    and exits 5 (EXIT_RUNS_FAILED), saying how many failed, and a sweep without failures 0."""
    from nhwmm.cli import EXIT_OK, EXIT_RUNS_FAILED, main

    assert EXIT_RUNS_FAILED == 5
    f = tmp_path / "bad.toml"
    f.write_text('preset = "case1"\nduration = 0.05\n[sweep]\n'
                 'grid = { divergence_limit = [1e-3, 2e-3] }\n')
    capsys.readouterr()
    assert main(["sweep", str(f), "--out", str(tmp_path / "bad"), "--workers", "1"]) == 5
    err = capsys.readouterr().err
    assert "nhwmm: 2 of 2 runs failed" in err, err
    df = pd.read_csv(tmp_path / "bad" / "sweep.csv")
    assert len(df) == 2 and df["error"].notna().all()
    assert json.loads((tmp_path / "bad" / "sweep.json").read_text())["failed"] == 2
    # one failed row of two is enough
    f.write_text('preset = "case1"\nduration = 0.05\n[sweep]\n'
                 'grid = { divergence_limit = [1e-3, 1e6] }\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "half"), "--workers", "1"]) == 5
    assert "nhwmm: 1 of 2 runs failed" in capsys.readouterr().err
    f.write_text('preset = "case1"\nduration = 0.05\n[sweep]\n'
                 'grid = { divergence_limit = [1e5, 1e6] }\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "good"), "--workers", "1"]) == EXIT_OK
    assert "failed" not in capsys.readouterr().err
    assert pd.read_csv(tmp_path / "good" / "sweep.csv")["error"].isna().all()


def test_a_grid_of_mixed_types_writes_every_file(tmp_path: Path, capsys):
    """A grid value of another type ("x" among numbers) once stopped `nhwmm sweep` with a raw
    pyarrow message after only sweep.csv; the parquet file now holds such a column as text."""
    from nhwmm.cli import EXIT_RUNS_FAILED, main

    pytest.importorskip("pyarrow")
    f = tmp_path / "mixed.toml"
    f.write_text('preset = "case1"\nduration = 0.05\n[sweep]\n'
                 'grid = { "payload.mass" = [1.0, "x"] }\n')
    out = tmp_path / "o"
    assert main(["sweep", str(f), "--out", str(out), "--workers", "1"]) == EXIT_RUNS_FAILED
    assert "1 of 2 runs failed" in capsys.readouterr().err
    table = pd.read_parquet(out / "sweep.parquet")
    assert list(table["payload.mass"]) == ["1.0", "x"]
    assert table["error"].isna().tolist() == [True, False]
    assert "ConfigError" in table["error"][1] and "payload.mass" in table["error"][1]
    assert (out / "sweep.json").exists() and list(out.glob("sweep_*.png"))
