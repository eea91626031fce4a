"""Command line: ``nhwmm run case1 --out DIR``, ``nhwmm single --out DIR``, ``nhwmm --version``.

``nhwmm run TARGET`` runs a scenario (TARGET: ``case1``, ``case2``, ``paper`` for both cases
into ``OUT/case1`` and ``OUT/case2`` and their overlay ``OUT/case_comparison.png``, ``formation`` with ``--agents N``, or a TOML file) and writes into ``--out``: the figures (the paper's for case1 and
case2; for the others ``payload.png``, ``agent0.png``, ``internal_force.png``),
``agents.png`` (every agent's errors; ``--per-agent-figures`` adds ``agent<i>.png`` for each),
``animation.gif`` (unless ``--no-animation``), ``result.npz`` and ``metrics.json``; then prints a
metrics table (with units; per-agent metrics of more than 8 agents as their maximum and median,
the full lists in ``metrics.json``) and the paths. ``nhwmm single`` runs one WMM without payload
and writes ``single.png``, ``result.npz`` and ``metrics.json``. ``nhwmm presets`` lists the
presets; ``nhwmm view result.npz`` shows a written result in the Rerun viewer (or ``--save``
writes an ``.rrd`` file; ``nhwmm run ... --rrd FILE`` writes one after the run). Without ``--record-every``, a run records every step only if the record
fits in ``--max-record-mb`` (200 MB); otherwise it records every k-th step, the smallest k that
fits, and says so. A progress bar appears on stderr (when it is a terminal) for runs longer than
about a second. ``animation.mp4`` is written beside ``animation.gif`` where ffmpeg is installed.

Exit codes (the table in docs/errors.md): 0 success; 2 bad input (the message is printed,
without a traceback); 3 the simulation diverged (what was computed up to the divergence is still
written); 4 out of memory (a record or buffer did not fit); 130 interrupted by Ctrl-C (what was
computed up to the interrupt is written, without the animation); ``nhwmm sweep``: 5 when the
sweep finished but some of its runs failed (the table is written, its ``error`` column says
why). Output folders that the
command names itself (``nhwmm-<scenario name>``) keep only the characters ``[A-Za-z0-9._-]`` of
the name; ``--out`` is checked to be writable before the run, and a folder that holds another
run's ``metrics.json`` or ``result.npz`` is refused unless ``--force`` is given (which removes that
run's files first). ``metrics.json`` carries ``nhwmm_version``, the resolved ``scenario`` and the
``files`` the run wrote.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import contextlib
import shutil
import signal
import sys
import tempfile
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt

from . import __version__
from .animation import animate, mp4_available
from .display import metric_rows
from .errors import ConfigError, DivergenceError, NhwmmError
from .plotting import (
    plot_single,
    save_agent_figures,
    save_case_comparison,
    save_overview_figures,
    save_paper_figures,
)
from .results import Result
from .scenarios import PRESETS, Scenario, _cut, _read_toml, _set_path
from .simulate import _preset_or_file, simulate, simulate_many, simulate_single
from .simulate import simulate as _probe
from .viewer import check_save_path

__all__ = [
    "main", "EXIT_OK", "EXIT_BAD_INPUT", "EXIT_DIVERGED", "EXIT_OUT_OF_MEMORY", "EXIT_INTERRUPTED",
    "EXIT_WRITE_FAILED", "EXIT_RUNS_FAILED",
]

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_OUT_OF_MEMORY = 4
EXIT_INTERRUPTED = 130
EXIT_WRITE_FAILED = 1
"""The run ended but writing its results failed (an OSError: disk full, permissions changed)."""
EXIT_RUNS_FAILED = 5
"""``nhwmm sweep`` finished and wrote its table, but some of its runs failed (diverged, or their
scenario was refused): the rows' ``error`` column says why."""


class _WriteFailed(Exception):
    """An OSError while writing a finished run's results; the message names the path."""


_PAPER_CASES = ("case1", "case2")

#: What ``nhwmm presets`` prints: every run target that is not a file, one line each.
PRESET_LINES = {
    "case1": "the paper's case study I: two WMMs carry a bar along a sine path, exact "
             "payload model (Figures 7-8)",
    "case2": "the paper's case study II: as case1 with the payload mass under-estimated "
             "(1.5 of 2 kg; Figures 9-10)",
    "case2_adaptive": "case2 with the adaptive payload estimate on (mass and yaw inertia "
                      "estimated online by each agent)",
    "paper": "case1 and case2 in parallel, into OUT/case1, OUT/case2, with their overlay",
    "formation": "N agents (--agents, default 3) evenly around a disc payload",
}

#: Default budget of a run's record, MB (``--max-record-mb``).
MAX_RECORD_MB = 200.0


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code.
    """
    args = _parser().parse_args(argv)
    matplotlib.use("Agg")
    try:
        return _quiet_pipe(args.command, args)
    except MemoryError as e:
        print(f"nhwmm: out of memory: {e or 'an allocation failed'}", file=sys.stderr)
        return EXIT_OUT_OF_MEMORY
    except _WriteFailed as e:
        print(f"nhwmm: the run ended but its results could not be written: {e}", file=sys.stderr)
        return EXIT_WRITE_FAILED
    except (NhwmmError, ValueError, OSError) as e:
        print(f"nhwmm: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("nhwmm: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _quiet_pipe(command: Any, args: argparse.Namespace) -> int:
    """Runs ``command(args)``; if the reader of stdout went away (``nhwmm ... | head``), stops
    quietly: stdout is pointed at /dev/null so that the interpreter's final flush is silent."""
    try:
        status = command(args)
        sys.stdout.flush()
        return int(status)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return EXIT_OK


_RUN_EXAMPLES = """\
examples:
  nhwmm run case1 --duration 2 --out out/case1
  nhwmm run formation --agents 6 --duration 1 --no-animation
  nhwmm run case2 --duration 1 --set payload.estimated_mass=1.2 --no-animation
  nhwmm run paper --duration 1 --no-animation --out out/paper
  nhwmm run formation --agents 4 --duration 1 --max-record-mb 1 --no-animation
  nhwmm run case1 --duration 1 --no-animation --rrd out/case1.rrd
  nhwmm run case1 --plant rapier --duration 1 --no-animation --out out/case1_rapier
"""
_SINGLE_EXAMPLES = """\
examples:
  nhwmm single --duration 1 --out out/single
  nhwmm single --duration 1 --set control.ee_kp=400 --set initial_heading=0.2
"""
_PRESETS_EXAMPLES = """\
examples:
  nhwmm presets
"""
_SWEEP_EXAMPLES = """\
examples:
  nhwmm sweep mass.toml --out out/mass-sweep

  # mass.toml: a scenario (as for `nhwmm run`) and a [sweep] table
  preset = "case2"
  duration = 10.0
  [sweep]
  grid = { "payload.estimated_mass" = [1.0, 1.5, 2.0, 3.0], "control.adaptation" = ["off", "desired_compensation"] }
  # samples = { "control.ee_kp" = ["uniform", 50.0, 150.0] }   # with n = 8 draws, seed = 0
"""
_VIEW_EXAMPLES = """\
examples:
  nhwmm view out/case1/result.npz --save out/case1/run.rrd
  rerun out/case1/run.rrd        # opens the saved recording (rerun-sdk's viewer)
"""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nhwmm",
        description="Simulate N nonholonomic wheeled mobile manipulators carrying one payload.",
    )
    parser.add_argument("--version", action="version", version=f"nhwmm {__version__}")
    sub = parser.add_subparsers(dest="subcommand", required=True)

    raw = argparse.RawDescriptionHelpFormatter
    run = sub.add_parser("run", help="run a scenario of the collective", epilog=_RUN_EXAMPLES,
                         formatter_class=raw)
    run.add_argument("target", help="case1, case2, paper (both cases: Figures 7-10), formation, "
                                    "or a TOML scenario file (see `nhwmm presets`)")
    run.add_argument("--agents", type=_int_at_least(0), default=None,
                     help="number of agents of `formation` (default 3) or of a TOML file with "
                          "preset = \"formation\" (replacing its agents)")
    _common_options(run, "payload.estimated_mass=1.5 or control.null_space=paper")
    run.add_argument("--plant", choices=("analytic", "rapier"), default=None,
                     help="the plant to run on: the analytic closed chain or the rapier "
                          "contact model (default: the scenario's `plant`, analytic for the "
                          "presets; docs/rapier.md)")
    run.add_argument("--no-animation", action="store_true",
                     help="do not write animation.gif (nor animation.mp4)")
    run.add_argument("--rrd", type=Path, default=None, metavar="FILE.rrd",
                     help="also write the run as a Rerun recording (needs nhwmm[viewer])")
    run.add_argument("--per-agent-figures", action="store_true",
                     help="also write agent<i>.png for every agent (besides agents.png)")
    run.set_defaults(command=_run)

    single = sub.add_parser("single", help="run one WMM without payload",
                            epilog=_SINGLE_EXAMPLES, formatter_class=raw)
    _common_options(single, "control.ee_kp=400 or initial_heading=0.2")
    single.set_defaults(command=_single)

    presets = sub.add_parser("presets", help="list the preset run targets, one line each",
                             epilog=_PRESETS_EXAMPLES, formatter_class=raw)
    presets.set_defaults(command=_presets)

    sw = sub.add_parser("sweep", help="run a scenario over a grid or random draws of its keys "
                                      "(a [sweep] table) and write the table and plots",
                        description="Run a scenario over a grid or random draws of its keys "
                                    "(a [sweep] table)\nand write the table and plots.\n\n"
                                    "Exit codes: 0 when every run succeeded, 5 when some "
                                    "failed (diverged or refused:\nthe table is still written, "
                                    "its `error` column says why), otherwise as `nhwmm run`\n"
                                    "(docs/errors.md).",
                        epilog=_SWEEP_EXAMPLES, formatter_class=raw)
    sw.add_argument("file", type=Path, help="a TOML scenario file with a [sweep] table (grid = "
                                            "{key = [values]}, samples = {key = [dist, ...]}, n, "
                                            "seed, metrics = [names])")
    sw.add_argument("--out", type=Path, default=None,
                    help="output directory (default: ./nhwmm-sweep-<file stem>)")
    sw.add_argument("--workers", type=_int_at_least(1), default=None,
                    help="local worker processes, at most 1024 and no more than runs "
                         "(default: one per core)")
    sw.add_argument("--force", action="store_true",
                    help="write into an --out folder that holds another run's or sweep's files, "
                         "replacing them; without it such a folder is refused")
    sw.set_defaults(command=_sweep)

    view = sub.add_parser("view", help="show a written result.npz in the Rerun viewer "
                                       "(needs nhwmm[viewer])",
                          epilog=_VIEW_EXAMPLES, formatter_class=raw)
    view.add_argument("npz", type=Path, help="a result.npz written by `nhwmm run`")
    view.add_argument("--save", type=Path, default=None, metavar="FILE.rrd",
                      help="write the recording to this file instead of opening the viewer")
    view.set_defaults(command=_view)
    return parser


def _common_options(p: argparse.ArgumentParser, set_example: str) -> None:
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: ./nhwmm-<scenario name>)")
    p.add_argument("--duration", type=_positive_float(), default=None,
                   help="simulated time, s")
    p.add_argument("--record-every", type=_int_at_least(1), default=None,
                   help="record every k-th step (default: the scenario's, made coarser if the "
                        "record would exceed --max-record-mb)")
    p.add_argument("--max-record-mb", type=_positive_float(), default=MAX_RECORD_MB,
                   help=f"budget of the record without --record-every, MB (default "
                        f"{MAX_RECORD_MB:g})")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="show a progress bar for runs longer than about a second (default: "
                        "when stderr is a terminal)")
    p.add_argument("--force", action="store_true",
                   help="write into an --out folder that holds another run's files, replacing "
                        "them (the files that run's metrics.json lists); without it such a "
                        "folder is refused")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                   help=f"set a scenario key by its dotted path, e.g. {set_example} "
                        "(repeatable; VALUE is read as JSON, else as a string)")


_MAX_INT_DIGITS = 18
"""Longest integer an option takes (beyond, the option is refused before anything runs)."""

MAX_WORKERS = 1024
"""The most worker processes ``nhwmm sweep --workers`` starts (as ``simulate_many``'s threads)."""


def _int_at_least(low: int) -> Any:
    """An argparse type: an integer >= ``low`` with at most 18 digits (argparse names the option
    in the error)."""
    def parse(text: str) -> int:
        digits = text.strip().lstrip("+-")
        if len(digits) > _MAX_INT_DIGITS:
            raise argparse.ArgumentTypeError(f"an integer of {len(digits)} digits is "
                                             "too large")
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") \
                from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {value}")
        return value
    return parse


def _positive_float() -> Any:
    """An argparse type: a finite number > 0 (argparse names the option in the error)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") \
                from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"must be a finite number > 0, got "
                                             f"{text!r}")
        return value
    return parse


def _folder_name(name: str) -> str:
    """``name`` reduced to ``[A-Za-z0-9._-]`` (other characters become ``_``; never empty, never
    ``.`` or ``..``), for the output folders the command names itself."""
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", name)
    return safe if safe.strip(".") else safe.replace(".", "_") or "_"


def _writable_out(out: Path) -> Path:
    """Checks, before a run, that ``out`` is (or can be created as) a folder to write files in:
    a temporary file is made in ``out`` or its nearest existing parent. A ValueError naming
    ``--out`` otherwise. Nothing is created."""
    existing = out.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    try:
        if not existing.is_dir():
            raise NotADirectoryError(f"{existing} is not a folder")
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as e:
        raise ValueError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    return out


_RUN_MARKERS = ("metrics.json", "result.npz", "sweep.json", "sweep.csv")
"""Files whose presence says a folder holds a run's (or a sweep's) output; ``metrics.json`` and
``sweep.json`` list under ``files`` what that run or sweep wrote."""


def _output_folder(out: Path, force: bool) -> Path:
    """``out`` checked before a run: writable (:func:`_writable_out`) and not holding another
    run's files (``metrics.json`` or ``result.npz``), so that two runs' figures never mix. With
    ``force`` the other run's files are removed first: ``result.npz``, ``metrics.json`` and the
    files its ``metrics.json`` lists under ``files`` (nothing else in the folder is touched).
    A ValueError (exit 2) naming the folder otherwise."""
    _writable_out(out)
    found = [name for name in _RUN_MARKERS if (out / name).exists()]
    if not found:
        return out
    if not force:
        raise ValueError(f"--out {out} holds another run's files ({', '.join(found)}); "
                         f"choose another --out, or give --force to replace them")
    listed: list[str] = []
    for manifest in ("metrics.json", "sweep.json"):
        try:
            previous = json.loads((out / manifest).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue  # absent, unreadable or foreign: only the marker files are removed
        if isinstance(previous, dict) and isinstance(previous.get("files"), list):
            listed += [f for f in previous["files"] if isinstance(f, str)]
    for name in [*listed, *_RUN_MARKERS]:
        target = out / name
        # only plain files directly inside `out`: a listed name cannot reach elsewhere
        if Path(name).name == name and name not in ("", ".", "..") and target.is_file():
            try:
                target.unlink()
            except OSError as e:
                raise ValueError(f"--out {out}: cannot remove the previous run's {name} "
                                 f"({e.strerror or e})") from None
    return out


def _interrupted(e: KeyboardInterrupt) -> list[Result]:
    """The partial results an interrupted run carries (``e.result``: a Result, or a list of them
    for parallel runs); empty if it carries none."""
    partial = getattr(e, "result", None)
    if isinstance(partial, Result):
        return [partial]
    if isinstance(partial, (list, tuple)):
        return [r for r in partial if isinstance(r, Result)]
    return []


def _run(args: argparse.Namespace) -> int:
    if args.target == "paper" and not Path(args.target).is_file():
        if args.agents is not None:
            raise ConfigError(_AGENTS_ONLY_FORMATION.format("paper (the paper's two-agent cases)"))
        return _run_paper(args)
    scenario, case = _scenario(args)
    out = _output_folder(args.out or Path(f"nhwmm-{_folder_name(scenario.name)}"), args.force)
    if args.rrd is not None:
        check_save_path(args.rrd, "--rrd")
    if args.record_every is None:
        scenario = _fit_record(scenario, args.max_record_mb)
    try:
        result = simulate(scenario, progress=args.progress)
    except DivergenceError as e:
        print(f"nhwmm: {e}", file=sys.stderr)
        _write_run(e.result, out, case, not args.no_animation, args.per_agent_figures)
        return EXIT_DIVERGED
    except KeyboardInterrupt as e:
        print("nhwmm: interrupted; writing what was computed", file=sys.stderr)
        for partial in _interrupted(e):
            _write_run(partial, out, case, animation=False)
        return EXIT_INTERRUPTED
    _write_run(result, out, case, not args.no_animation, args.per_agent_figures)
    if args.rrd is not None:
        _save_rrd(result, args.rrd)
    return EXIT_OK


def _run_paper(args: argparse.Namespace) -> int:
    """Both case studies of the paper, run in parallel: Figures 7-8 in ``OUT/case1``, 9-10 in
    ``OUT/case2``, and the two metrics side by side."""
    out = args.out or Path("nhwmm-paper")
    changes = _overrides(args)
    scenarios = [Scenario.from_preset(case) for case in _PAPER_CASES]
    if changes:
        scenarios = [s.replace(changes) for s in scenarios]
    for case in _PAPER_CASES:
        _output_folder(out / case, args.force)
    try:
        results = simulate_many(scenarios, progress=args.progress)
    except KeyboardInterrupt as e:
        print("nhwmm: interrupted; writing what was computed", file=sys.stderr)
        for case, partial in zip(_PAPER_CASES, _interrupted(e)):
            _write_run(partial, out / case, case, animation=False)
        return EXIT_INTERRUPTED
    status = EXIT_OK
    for case, result in zip(_PAPER_CASES, results):
        print(f"== {case} ==")
        if result.diverged:
            print(f"nhwmm: {case}: {result.error['message']}", file=sys.stderr)
            status = EXIT_DIVERGED
        _write_run(result, out / case, case, not args.no_animation)
    if all(r.n_samples > 1 for r in results):
        for path in save_case_comparison(results, out):
            print(path)
    return status


def _single(args: argparse.Namespace) -> int:
    config = _nested(_overrides(args))
    out = _output_folder(args.out or Path("nhwmm-single"), args.force)
    try:
        result = simulate_single(progress=args.progress, **config)
    except DivergenceError as e:
        print(f"nhwmm: {e}", file=sys.stderr)
        _write_single(e.result, out)
        return EXIT_DIVERGED
    except KeyboardInterrupt as e:
        print("nhwmm: interrupted; writing what was computed", file=sys.stderr)
        for partial in _interrupted(e):
            _write_single(partial, out)
        return EXIT_INTERRUPTED
    _write_single(result, out)
    return EXIT_OK


def _presets(args: argparse.Namespace) -> int:
    width = max(map(len, PRESET_LINES))
    for name, line in PRESET_LINES.items():
        print(f"{name:<{width}}  {line}")
    return EXIT_OK


SWEEP_KEYS = ("grid", "samples", "n", "seed", "metrics")
"""Keys of a scenario file's ``[sweep]`` table (``nhwmm sweep``)."""


def _sweep(args: argparse.Namespace) -> int:
    """``nhwmm sweep FILE.toml``: the table (``sweep.csv``; ``sweep.parquet`` with pyarrow) and
    ``sweep_<metric>_vs_<parameter>.png`` for every varied key."""
    import concurrent.futures as cf
    import time

    from .errors import RunInterrupted
    from .plotting import save_sweep_figures
    from .sweep import run_count, stop_workers, sweep

    config = _read_toml(args.file)
    table = config.pop("sweep", None)
    if not isinstance(table, dict):
        raise ConfigError(f"{args.file}: no [sweep] table (grid = {{key = [values]}} and/or "
                          "samples = {key = [distribution, ...]} with n)")
    unknown = sorted(set(table) - set(SWEEP_KEYS))
    if unknown:
        raise ConfigError(f"sweep.{unknown[0]}: unknown key; known: {', '.join(SWEEP_KEYS)}")
    base = Scenario(config)
    runs = run_count(table.get("grid"), table.get("samples"), table.get("n"))
    _check_sweep_metrics(table.get("metrics"))
    if args.workers is not None and args.workers > MAX_WORKERS:
        raise ConfigError(f"--workers {args.workers}: at most {MAX_WORKERS}")
    out = _output_folder(args.out or Path(f"nhwmm-sweep-{_folder_name(args.file.stem)}"),
                         args.force)
    out.mkdir(parents=True, exist_ok=True)
    # no more processes than runs (a process pool forks all its workers at once)
    executor = cf.ProcessPoolExecutor(min(args.workers, runs)) if args.workers else None
    start = time.perf_counter()
    status = EXIT_OK
    try:
        # the file's own keys, not `base` resolved: a partial scenario lets each run derive
        # what depends on the swept keys (`preset = "formation"` with a grid over `agents`)
        df = sweep(config, grid=table.get("grid"), samples=table.get("samples"),
                   n=table.get("n"), seed=table.get("seed", 0), executor=executor)
    except RunInterrupted as e:
        df, status = e.result, EXIT_INTERRUPTED
        print("nhwmm: interrupted; writing the finished runs", file=sys.stderr)
        if executor is not None:
            stop_workers(executor)
    finally:
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
    elapsed = time.perf_counter() - start
    paths = [out / "sweep.csv"]
    df.to_csv(paths[0], index=False)
    try:
        import pyarrow  # type: ignore[import-untyped]  # noqa: F401

        try:
            df.to_parquet(out / "sweep.parquet", index=False)
        except (pyarrow.lib.ArrowException, TypeError, ValueError):
            # a column of values of several types (a grid of [1.0, "x"]): parquet columns have
            # one type, so such columns go in as text (sweep.csv has them as they are)
            mixed = [c for c in df.columns if df[c].dtype == object]
            text = df.astype({c: "string" for c in mixed})
            text.to_parquet(out / "sweep.parquet", index=False)
        paths.append(out / "sweep.parquet")
    except ImportError:
        pass
    metrics = table.get("metrics") or ("payload_rms_error_after_4s", "internal_force_peak_error")
    mark = {"payload.estimated_mass": (1.5, "paper's case II (1.5 kg)")}
    paths += save_sweep_figures(df, out, metrics=metrics, mark=mark)
    failed = int(df["error"].notna().sum()) if "error" in df else 0
    paths.append(out / "sweep.json")
    provenance = {"nhwmm_version": __version__, "runs": len(df), "failed": failed,
                  "seconds": elapsed, "sweep": table, "base_scenario": base.to_dict(),
                  "files": sorted(p.name for p in paths)}
    paths[-1].write_text(json.dumps(provenance, indent=2, default=_json_default) + "\n",
                         encoding="utf-8")
    print(f"{len(df)} runs in {elapsed:.1f} s ({failed} diverged or failed)")
    print("wrote:")
    for p in paths:
        print(f"  {p}")
    if failed and status == EXIT_OK:
        print(f"nhwmm: {failed} of {len(df)} runs failed (diverged or refused; the `error` "
              f"column of {paths[0]} says why)", file=sys.stderr)
        status = EXIT_RUNS_FAILED
    return status


def _view(args: argparse.Namespace) -> int:
    from .viewer import view

    if args.save is not None:
        check_save_path(args.save, "--save")
    result = Result.load_npz(args.npz)
    if args.save is not None:
        print("wrote:")
        _save_rrd(result, args.save)
        return EXIT_OK
    try:
        view(result)
    except ImportError as e:
        raise ValueError(str(e)) from None
    return EXIT_OK


def _save_rrd(result: Result, path: Path) -> None:
    """Writes ``result`` as a Rerun recording; a ValueError (exit 2) without rerun-sdk."""
    from .viewer import view

    try:
        print(f"  {view(result, save=path)}")
    except ImportError as e:
        raise ValueError(str(e)) from None


def _fit_record(scenario: Scenario, max_mb: float) -> Scenario:
    """``scenario``, recording every k-th step for the smallest k (a multiple of its
    ``record_every``) whose record fits in ``max_mb`` MB; says so on stderr when k changes.
    The bytes per sample are measured by a run of one recorded step."""
    config = scenario.to_dict()
    every = int(config.get("record_every", 1))
    dt, duration = float(config["dt"]), float(config["duration"])
    probe = Scenario(config).replace({"duration": dt * every, "record_every": every})
    record = _probe(probe, progress=False)
    per_sample = sum(a.nbytes for a in record.signals.values()) / max(record.n_samples, 1)
    steps = math.ceil(duration / dt - 1e-9)
    budget = max_mb * 1e6
    total = per_sample * (steps // every + 2)
    if total <= budget:
        return scenario
    # the run's first and last samples are always recorded: at least two
    room = math.floor(budget * (1 + 1e-12) / per_sample) - 2
    if room < 0:
        raise ConfigError(f"--max-record-mb {max_mb:g}: a run records at least its first and "
                          f"last samples, {2 * per_sample / 1e6:.3g} MB here; raise it")
    # the least k with steps // (every k) <= room, directly (steps may be huge)
    new_every = steps // (room + 1) + 1
    new_every = max(every, math.ceil(new_every / every) * every)
    print(f"nhwmm: recording one sample every {new_every} steps ({new_every * dt:g} s): one "
          f"every {every} would take {total / 1e6:.0f} MB, above --max-record-mb {max_mb:g} "
          "(--record-every chooses)", file=sys.stderr)
    return scenario.replace({"record_every": new_every})


_AGENTS_ONLY_FORMATION = ("--agents applies to `formation` and to TOML files with preset = "
                          "\"formation\", not to {}; give the agents in the scenario's "
                          "`agents` list instead")


def _scenario(args: argparse.Namespace) -> tuple[Scenario, str | None]:
    """The scenario named by ``args.target`` with the command line's overrides, and the paper
    case whose figures to draw (``None``: the overview figures)."""
    n = args.agents
    config, preset = _preset_or_file(args.target, n_agents=3 if n is None else n,
                                     names=list(PRESET_LINES),
                                     hint="; `nhwmm presets` describes the presets")
    if n is not None and preset is None:
        raw = _read_toml(Path(args.target))
        if raw.get("preset") != "formation":
            raise ConfigError(_AGENTS_ONLY_FORMATION.format(
                f"{args.target} (its preset is {raw.get('preset', 'case1')!r})"))
        raw["agents"] = n
        config = Scenario(raw).to_dict()
    elif n is not None and preset != "formation":
        raise ConfigError(_AGENTS_ONLY_FORMATION.format(preset))
    scenario = Scenario(config)
    case = preset if preset in _PAPER_CASES else None
    changes = _overrides(args)
    return (scenario.replace(changes) if changes else scenario), case


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The scenario keys set on the command line (``--duration``, ``--record-every``, ``--set``),
    by dotted path."""
    given = {"duration": args.duration, "record_every": args.record_every,
             "plant": getattr(args, "plant", None)}
    changes = {k: v for k, v in given.items() if v is not None}
    for item in args.settings:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            changes[key] = json.loads(text)
        except json.JSONDecodeError:
            changes[key] = text
        except (RecursionError, ValueError) as e:
            # JSON nested too deep, or an integer with more digits than Python converts
            raise ValueError(f"--set {key}: unreadable value ({type(e).__name__}: "
                             f"{str(e)[:80]})") from None
    return changes


def _check_sweep_metrics(metrics: Any) -> None:
    """Refuses (ConfigError naming ``sweep.metrics``) what is not a list of metric names a
    sweep's table has (``Result.metrics()`` keys, a per-agent one also as ``name[i]``, and the
    timing columns), before any run: an unknown name used to draw nothing, silently."""
    if metrics is None:
        return
    from .sweep import TIMING_COLUMNS

    if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
        raise ConfigError(f"sweep.metrics: expected a list of metric names, got {metrics!r}")
    known = (set(_metric_names()) | set(TIMING_COLUMNS)) - {"name"}
    unknown = [m for m in metrics if re.sub(r"\[\d+\]$", "", m) not in known]
    if unknown:
        raise ConfigError(f"sweep.metrics: unknown metric {unknown[0]!r}; known: "
                          f"{', '.join(sorted(known))}")


def _metric_names() -> list[str]:
    """The names of :meth:`Result.metrics` (the table of their units lists every one)."""
    from .display import METRIC_UNITS

    return list(METRIC_UNITS)


def _nested(changes: dict[str, Any]) -> dict[str, Any]:
    """Dotted paths to nested dicts: ``{"control.ee_kp": 1}`` -> ``{"control": {"ee_kp": 1}}``
    (by the scenarios' dotted-path helper; errors name the ``--set`` key)."""
    out: dict[str, Any] = {}
    for key, value in changes.items():
        _set_path(out, key, value, label=f"--set {_cut(key)}")
    return out


def _writing(write: Any) -> Any:
    """Turns an OSError of ``write(result, out, ...)`` into :class:`_WriteFailed` naming the path."""
    def wrapped(result: Result, out: Path, *args: Any, **kwargs: Any) -> None:
        try:
            write(result, out, *args, **kwargs)
        except OSError as e:
            raise _WriteFailed(f"{e.filename or out}: {e.strerror or e}") from e
    return wrapped


@_writing
def _write_run(result: Result, out: Path, case: str | None, animation: bool,
               per_agent: bool = False) -> None:
    """Writes the result and its metrics, then the figures and the animation; prints them.
    The data come first, so a second Ctrl-C while the figures are drawn keeps them."""
    metrics, paths = _write_data(result, out)
    if result.n_samples >= 2:
        if case is not None:
            paths += save_paper_figures(result, out, case=case)
        else:
            paths += save_overview_figures(result, out)
            paths += save_agent_figures(result, out, per_agent=per_agent)
        if animation:
            paths.append(animate(result, out / "animation.gif"))
            if mp4_available():
                paths.append(animate(result, out / "animation.mp4"))
    else:
        print("nhwmm: fewer than two samples recorded; no figures", file=sys.stderr)
    _list_files(out, paths)
    _report(metrics, paths)


@_writing
def _write_single(result: Result, out: Path) -> None:
    """Writes the result and its metrics, then the single-WMM figure; prints them."""
    metrics, paths = _write_data(result, out)
    if result.n_samples >= 2:
        fig, _ = plot_single(result)
        paths.append(out / "single.png")
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    else:
        print("nhwmm: fewer than two samples recorded; no figure", file=sys.stderr)
    _list_files(out, paths)
    _report(metrics, paths)


def _write_data(result: Result, out: Path) -> tuple[dict[str, Any], list[Path]]:
    """Writes ``result.npz`` and ``metrics.json`` into ``out`` (created); returns the metrics
    and the two paths. ``metrics.json`` holds the provenance (``nhwmm_version``, the resolved
    ``scenario`` that ``Scenario.from_dict`` reads back), the metrics, the error of a diverged or
    interrupted run, and ``files``: what the run wrote into ``out`` (completed by
    :func:`_list_files` once the figures are written)."""
    out.mkdir(parents=True, exist_ok=True)
    metrics = result.metrics()
    paths = [out / "result.npz", out / "metrics.json"]
    # each is written under a temporary name and renamed, with Ctrl-C held until both are in
    # place: an interrupt then skips only the figures (exit 130), never leaving a torn file
    with _sigint_deferred() as interrupted:
        tmp = out / f".result.{os.getpid()}.tmp.npz"
        try:
            result.save_npz(tmp)
            _test_hook_interrupt()
            os.replace(tmp, paths[0])
        finally:
            tmp.unlink(missing_ok=True)
        tmp = out / f".metrics.{os.getpid()}.tmp.json"
        try:
            _write_metrics(result, metrics, tmp, [p.name for p in paths])
            os.replace(tmp, paths[1])
        finally:
            tmp.unlink(missing_ok=True)
    if interrupted:
        raise KeyboardInterrupt
    return metrics, paths


_TEST_INTERRUPT_ENV = "NHWMM_TEST_SIGINT_WHILE_WRITING"
"""Test-only: when this environment variable is ``1``, the command sends itself SIGINT while it
writes ``result.npz`` (after the file's data, before its rename), so that a test can check that
the files survive a Ctrl-C that arrives then (``tests/test_cli_errors.py``). Not for users."""


def _test_hook_interrupt() -> None:
    """See :data:`_TEST_INTERRUPT_ENV`."""
    if os.environ.get(_TEST_INTERRUPT_ENV) == "1":
        os.kill(os.getpid(), signal.SIGINT)


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[list[int]]:
    """Holds SIGINT while the block runs (on the main thread; elsewhere signals cannot be
    handled and nothing changes): a Ctrl-C is recorded in the yielded list instead of raising,
    so the caller can raise ``KeyboardInterrupt`` once the block's files are complete."""
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield received
    finally:
        signal.signal(signal.SIGINT, previous)


def _write_metrics(result: Result, metrics: dict[str, Any], path: Path,
                   files: list[str]) -> None:
    """``metrics.json``: provenance, metrics, error, files (see :func:`_write_data`)."""
    record: dict[str, Any] = {"nhwmm_version": result.meta.get("nhwmm_version", __version__),
                              **metrics}
    if result.error is not None:
        record["error"] = result.error
    record["scenario"] = result.meta.get("scenario")
    record["files"] = files
    path.write_text(json.dumps(record, indent=2, default=_json_default) + "\n",
                    encoding="utf-8")


def _list_files(out: Path, paths: Sequence[Path]) -> None:
    """Rewrites ``files`` of ``out/metrics.json`` with every file the run wrote into ``out``."""
    metrics_path = out / "metrics.json"
    record = json.loads(metrics_path.read_text(encoding="utf-8"))
    record["files"] = sorted({p.name for p in paths if p.parent == out})
    metrics_path.write_text(json.dumps(record, indent=2, default=_json_default) + "\n",
                            encoding="utf-8")


def _json_default(value: Any) -> Any:
    """numpy values in the scenario or metrics as plain JSON."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


def _report(metrics: dict[str, Any], paths: Sequence[Path]) -> None:
    """Prints the metrics as a two-column table, then the files written."""
    rows = metric_rows(metrics)
    width = max(len(k) for k, _, _ in rows)
    for k, v, unit in rows:
        shown = unit and unit != "1" and v != "n/a"
        print(f"{k:<{width}}  {v}{' ' + unit if shown else ''}")
    print("wrote:")
    for p in paths:
        print(f"  {p}")
