"""Command line: ``nhwmm run case1 --out DIR``, ``nhwmm single --out DIR``, ``nhwmm --version``.

``nhwmm run TARGET`` runs a scenario (TARGET: ``case1``, ``case2``, ``paper`` for both cases
into ``OUT/case1`` and ``OUT/case2`` and their overlay ``OUT/case_comparison.png``, ``formation`` with ``--agents N``, or a TOML file) and writes into ``--out``: the figures (the paper's for case1 and
case2; for the others ``payload.png``, ``agent0.png``, ``internal_force.png``),
``animation.gif`` (unless ``--no-animation``), ``result.npz`` and ``metrics.json``; then prints a
metrics table and the paths. ``nhwmm single`` runs one WMM without payload and writes
``single.png``, ``result.npz`` and ``metrics.json``.

Exit codes: 0 success; 2 bad input (the message is printed, without a traceback); 3 the
simulation diverged (what was computed up to the divergence is still written).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt

from . import __version__
from .animation import animate
from .errors import DivergenceError, NhwmmError
from .plotting import plot_single, save_case_comparison, save_overview_figures, save_paper_figures
from .results import Result
from .scenarios import Scenario
from .simulate import simulate, simulate_many, simulate_single

__all__ = ["main", "EXIT_OK", "EXIT_BAD_INPUT", "EXIT_DIVERGED"]

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3

_PAPER_CASES = ("case1", "case2")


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
        return args.command(args)
    except (NhwmmError, ValueError, OSError) as e:
        print(f"nhwmm: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nhwmm",
        description="Simulate N nonholonomic wheeled mobile manipulators carrying one payload.",
    )
    parser.add_argument("--version", action="version", version=f"nhwmm {__version__}")
    sub = parser.add_subparsers(dest="subcommand", required=True)

    run = sub.add_parser("run", help="run a scenario of the collective")
    run.add_argument("target", help="case1, case2, paper (both cases: Figures 7-10), formation, "
                                    "or a TOML scenario file")
    run.add_argument("--agents", type=int, default=3,
                     help="number of agents of `formation` (default 3)")
    _common_options(run)
    run.add_argument("--no-animation", action="store_true", help="do not write animation.gif")
    run.set_defaults(command=_run)

    single = sub.add_parser("single", help="run one WMM without payload")
    _common_options(single)
    single.set_defaults(command=_single)
    return parser


def _common_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: ./nhwmm-<scenario name>)")
    p.add_argument("--duration", type=float, default=None, help="simulated time, s")
    p.add_argument("--record-every", type=int, default=None,
                   help="record every k-th step (default: the scenario's)")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                   help="set a scenario key by its dotted path, e.g. control.null_space=paper or "
                        "payload.estimated_mass=1.5 (repeatable; VALUE is read as JSON, else as "
                        "a string)")


def _run(args: argparse.Namespace) -> int:
    if args.target == "paper" and not Path(args.target).is_file():
        return _run_paper(args)
    scenario, case = _scenario(args)
    out = args.out or Path(f"nhwmm-{scenario.name}")
    try:
        result = simulate(scenario)
    except DivergenceError as e:
        print(f"nhwmm: {e}", file=sys.stderr)
        _write_run(e.result, out, case, not args.no_animation)
        return EXIT_DIVERGED
    _write_run(result, out, case, not args.no_animation)
    return EXIT_OK


def _run_paper(args: argparse.Namespace) -> int:
    """Both case studies of the paper, run in parallel: Figures 7-8 in ``OUT/case1``, 9-10 in
    ``OUT/case2``, and the two metrics side by side."""
    out = args.out or Path("nhwmm-paper")
    changes = _overrides(args)
    scenarios = [Scenario.from_preset(case) for case in _PAPER_CASES]
    if changes:
        scenarios = [s.replace(changes) for s in scenarios]
    results = simulate_many(scenarios)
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
    out = args.out or Path("nhwmm-single")
    try:
        result = simulate_single(**_nested(_overrides(args)))
    except DivergenceError as e:
        print(f"nhwmm: {e}", file=sys.stderr)
        _write_single(e.result, out)
        return EXIT_DIVERGED
    _write_single(result, out)
    return EXIT_OK


def _scenario(args: argparse.Namespace) -> tuple[Scenario, str | None]:
    """The scenario named by ``args.target`` with the command line's overrides, and the paper
    case whose figures to draw (``None``: the overview figures)."""
    target = args.target
    case = None
    if target in _PAPER_CASES and not Path(target).is_file():
        scenario = Scenario.from_preset(target)
        case = target
    elif target == "formation" and not Path(target).is_file():
        scenario = Scenario.from_preset("formation", args.agents)
    else:
        scenario = Scenario.from_toml(target)
    changes = _overrides(args)
    return (scenario.replace(changes) if changes else scenario), case


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The scenario keys set on the command line (``--duration``, ``--record-every``, ``--set``),
    by dotted path."""
    given = {"duration": args.duration, "record_every": args.record_every}
    changes = {k: v for k, v in given.items() if v is not None}
    for item in args.settings:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            changes[key] = json.loads(text)
        except json.JSONDecodeError:
            changes[key] = text
    return changes


def _nested(changes: dict[str, Any]) -> dict[str, Any]:
    """Dotted paths to nested dicts: ``{"control.ee_kp": 1}`` -> ``{"control": {"ee_kp": 1}}``."""
    out: dict[str, Any] = {}
    for key, value in changes.items():
        *parents, leaf = key.split(".")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return out


def _write_run(result: Result, out: Path, case: str | None, animation: bool) -> None:
    """Writes the figures, the animation, the result and its metrics; prints them."""
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    if result.n_samples >= 2:
        if case is not None:
            paths += save_paper_figures(result, out, case=case)
        else:
            paths += save_overview_figures(result, out)
        if animation:
            paths.append(animate(result, out / "animation.gif"))
    else:
        print("nhwmm: fewer than two samples recorded; no figures", file=sys.stderr)
    _write_data(result, out, paths)


def _write_single(result: Result, out: Path) -> None:
    """Writes the single-WMM figure, the result and its metrics; prints them."""
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    if result.n_samples >= 2:
        fig, _ = plot_single(result)
        paths.append(out / "single.png")
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    else:
        print("nhwmm: fewer than two samples recorded; no figure", file=sys.stderr)
    _write_data(result, out, paths)


def _write_data(result: Result, out: Path, paths: list[Path]) -> None:
    """Writes ``result.npz`` and ``metrics.json`` (with the error of a diverged run), then
    prints the metrics and every file written (``paths`` and these two)."""
    metrics = result.metrics()
    paths.append(result.save_npz(out / "result.npz"))
    paths.append(out / "metrics.json")
    record = {**metrics, "error": result.error} if result.error is not None else metrics
    paths[-1].write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    _report(metrics, paths)


def _report(metrics: dict[str, Any], paths: Sequence[Path]) -> None:
    """Prints the metrics as a two-column table, then the files written."""
    rows = [(k, _fmt(v)) for k, v in metrics.items()]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    print("wrote:")
    for p in paths:
        print(f"  {p}")


def _fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, (int, str)):
        return str(v)
    if isinstance(v, float):
        return f"{v:.6g}"
    return ", ".join(_fmt(x) for x in v)
