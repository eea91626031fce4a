"""Analyses behind the numbers in ``docs/control.md`` and the README's case table.

``python -m nhwmm.analysis force-loop`` prints the range of the end-effector inertia along the
bar, ``lambda`` (the recorded signal ``ee_inertia_along_grasp``: both agents, the whole run), the
stability thresholds of ``k_f`` that the one-period-delay analysis predicts for both forms of
eq. (14)'s force feedforward, with and without the wrist force filter, and the thresholds
observed by bisection on the simulation.

``python -m nhwmm.analysis cases`` prints case I and II's metrics for every null-space mode and
both force forms, filtered (default) and unfiltered.

``python -m nhwmm.analysis rapier --out docs/figures`` runs case I on both plants, writes the
comparison figure (``rapier_case1.png``: payload paths overlaid, wheel slip, internal forces) and
prints the table of the RMS path difference against the rapier substeps and the friction
coefficient (docs/rapier.md).

The physics is the core's: this module only runs scenarios and reads their records.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import DivergenceError
from .results import Result
from .scenarios import Scenario
from .simulate import simulate, simulate_many

__all__ = [
    "main",
    "lambda_range",
    "predicted_thresholds",
    "observed_threshold",
    "is_stable",
    "case_table",
    "NULL_SPACE_MODES",
    "FORCE_FORMS",
    "rapier_comparison",
    "path_difference",
    "RAPIER_SUBSTEPS",
    "RAPIER_FRICTIONS",
]

RAPIER_SUBSTEPS = (1, 2, 4)
RAPIER_FRICTIONS = (1.0, 0.7, 0.5, 0.3, 0.05)

NULL_SPACE_MODES = ("prioritized", "paper", "paper_inertial")
FORCE_FORMS = ("desired", "measured")
#: A run counts as stable when it completes and its internal-force error over its last second
#: stays below this, N.
STABLE_FORCE_ERROR = 1.0


def _run(scenario: Scenario) -> Result:
    """The run's result, also when it diverged (the part computed up to the divergence)."""
    try:
        return simulate(scenario)
    except DivergenceError as e:
        result: Result = e.result
        return result


def lambda_range(scenario: Scenario) -> tuple[float, float]:
    """Smallest and largest end-effector inertia along the grasp direction, kg, over the run of
    ``scenario`` (every agent, every recorded sample)."""
    lam = _run(scenario).ee_inertia_along_grasp
    return float(lam.min()), float(lam.max())


def predicted_thresholds(lam: float, dt: float, filter_time: float) -> dict[str, float]:
    """Largest stable ``k_f`` of each force form for inertia ``lam`` (kg), control period ``dt``
    and wrist filter time constant ``filter_time`` (s, 0: none).

    With ``a = exp(-dt / T_f)`` (0 unfiltered) and ``x = lambda k_f`` the filtered force error is
    multiplied per period by ``a - (1 - a) x`` ("desired" fed forward) or ``1 - (1 - a) x``
    ("measured"); stable while ``x < (1 + a) / (1 - a)`` or ``0 < x < 2 / (1 - a)``.
    """
    a = math.exp(-dt / filter_time) if filter_time > 0.0 else 0.0
    return {
        "desired": (1.0 + a) / ((1.0 - a) * lam),
        "measured": 2.0 / ((1.0 - a) * lam),
    }


def is_stable(scenario: Scenario, form: str, kf: float, filter_time: float) -> bool:
    """Whether ``scenario`` with that force form, ``k_f`` and filter completes with its
    internal-force error over the last second below :data:`STABLE_FORCE_ERROR`."""
    r = _run(scenario.replace({
        "control.force_feedforward": form,
        "control.ee_kf": kf,
        "control.force_filter_time": filter_time,
    }))
    if r.diverged:
        return False
    late = r.t >= r.t[-1] - 1.0
    return bool(abs(r.internal_force_error()[late]).max() < STABLE_FORCE_ERROR)


def observed_threshold(scenario: Scenario, form: str, filter_time: float, upper: float,
                       iterations: int = 12) -> float:
    """The stability threshold of ``k_f`` found by bisection on ``[0, upper]`` (``upper`` must be
    unstable); the midpoint of the last bracket."""
    lo, hi = 0.0, upper
    if is_stable(scenario, form, hi, filter_time):
        return math.inf
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if is_stable(scenario, form, mid, filter_time):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _force_loop(args: argparse.Namespace) -> int:
    base = Scenario.from_preset(args.case)
    lo, hi = lambda_range(base)
    print(f"{args.case}: lambda (end-effector inertia along the bar, both agents, "
          f"{base.duration:g} s) from {lo:.4f} to {hi:.4f} kg")
    trial = base.replace(duration=args.duration)
    print(f"stable: the {args.duration:g} s run completes with |F_int - F_int^d| < "
          f"{STABLE_FORCE_ERROR:g} N over its last second")
    print("predicted: stable for every k_f below the first number (1 / lambda_max scale), "
          "unstable above the second (lambda_min)")
    print(f"{'form':9s} {'T_f (s)':>8s} {'predicted k_f range':>22s} {'observed k_f':>13s}")
    for filter_time in args.filter_times:
        for form in FORCE_FORMS:
            at_hi = predicted_thresholds(hi, base.dt, filter_time)[form]
            at_lo = predicted_thresholds(lo, base.dt, filter_time)[form]
            seen = observed_threshold(trial, form, filter_time, upper=2.0 * at_lo)
            print(f"{form:9s} {filter_time:8g} {at_hi:10.4f} .. {at_lo:9.4f} {seen:13.4f}")
    return 0


def case_table(null_space_modes: Sequence[str] = NULL_SPACE_MODES,
               forms: Sequence[str] = FORCE_FORMS,
               filter_times: Sequence[float] = (0.01, 0.0)) -> list[dict[str, Any]]:
    """One row per case, null-space mode, force form and filter time: the run's metrics."""
    rows = []
    for case in ("case1", "case2"):
        base = Scenario.from_preset(case)
        for mode in null_space_modes:
            for form in forms:
                for tf in filter_times:
                    r = _run(base.replace({
                        "control.null_space": mode,
                        "control.force_feedforward": form,
                        "control.force_filter_time": tf,
                    }))
                    m = r.metrics()
                    rows.append({"case": case, "null_space": mode, "force_feedforward": form,
                                 "force_filter_time": tf, "diverged": r.diverged,
                                 "diverged_at": r.error["time"] if r.diverged else None, **m})
    return rows


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return _fmt(max((x for x in v if x is not None), default=None))
    return f"{v:.2g}"


def _cases(args: argparse.Namespace) -> int:
    print("| case | null_space | force_feedforward | force_filter_time | payload RMS after 4 s (m) "
          "| max ee error after 4 s (m) | max base error after 4 s (m) "
          "| peak internal-force error (N) | settled internal-force error (N) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in case_table(filter_times=args.filter_times):
        if row["diverged"]:
            cells = [f"diverges at t = {row['diverged_at']:.3f} s"] + [""] * 4
        else:
            cells = [_fmt(row[k]) for k in (
                "payload_rms_error_after_4s", "ee_max_error_after_4s", "base_max_error_after_4s",
                "internal_force_peak_error", "internal_force_settled_error")]
        print(f"| {row['case']} | {row['null_space']} | {row['force_feedforward']} "
              f"| {row['force_filter_time']:g} | " + " | ".join(cells) + " |")
    return 0


def path_difference(a: Result, b: Result, after: float = 0.0) -> float:
    """RMS distance between the payload positions of two runs over their common samples at
    ``t >= after``, m."""
    n = min(len(a.t), len(b.t))
    keep = a.t[:n] >= after - 1e-9
    d = a.payload_pose[:n, :2][keep] - b.payload_pose[:n, :2][keep]
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1)))) if d.size else math.nan


def rapier_comparison(duration: float | None = None,
                      substeps: Sequence[int] = RAPIER_SUBSTEPS,
                      frictions: Sequence[float] = RAPIER_FRICTIONS,
                      ) -> tuple[Result, Result, list[dict[str, Any]]]:
    """Case I on the analytic plant and on rapier (default settings), and one rapier run per
    (substeps, friction): the rows give the RMS payload-path difference to the analytic run
    after 4 s and over the whole run, the peak wheel slip, and where a run diverged."""
    base = Scenario.from_preset("case1")
    if duration is not None:
        base = base.replace(duration=duration)
    grid = [(k, mu) for k in substeps for mu in frictions]
    runs = simulate_many([base, base.replace(plant="rapier")] + [
        base.replace({"plant": "rapier", "rapier": {"substeps": k, "friction": mu}})
        for k, mu in grid])
    analytic, rapier = runs[0], runs[1]
    rows = []
    for (k, mu), r in zip(grid, runs[2:]):
        rows.append({"substeps": k, "friction": mu, "diverged": r.diverged,
                     "diverged_at": r.error["time"] if r.diverged else None,
                     "rms_after_4s": path_difference(analytic, r, 4.0),
                     "rms_whole": path_difference(analytic, r),
                     "peak_slip": float(np.abs(r.wheel_slip).max())})
    return analytic, rapier, rows


def _rapier(args: argparse.Namespace) -> int:
    analytic, rapier, rows = rapier_comparison(args.duration)
    print(f"case I, rapier (friction 1.0, 4 substeps, 20 iterations) vs analytic: payload paths "
          f"differ by {path_difference(analytic, rapier, 4.0):.2g} m RMS after 4 s, "
          f"{path_difference(analytic, rapier):.2g} m over the whole run; peak wheel slip "
          f"{np.abs(rapier.wheel_slip).max():.2g} m/s")
    print()
    print("| substeps | friction | RMS difference after 4 s (m) | whole run (m) "
          "| peak wheel slip (m/s) | outcome |")
    print("|---|---|---|---|---|---|")
    for row in rows:
        outcome = (f"diverges at t = {row['diverged_at']:.3f} s" if row["diverged"]
                   else "completes")
        rms4 = "-" if row["diverged"] else _fmt(row["rms_after_4s"])
        print(f"| {row['substeps']} | {row['friction']:g} | {rms4} | "
              f"{_fmt(row['rms_whole'])} | {_fmt(row['peak_slip'])} | {outcome} |")
    if args.out is not None:
        from .plotting import plot_plant_comparison
        args.out.mkdir(parents=True, exist_ok=True)
        fig, _ = plot_plant_comparison(analytic, rapier)
        path = args.out / "rapier_case1.png"
        fig.savefig(path, dpi=110)
        print(f"\nwrote {path}")
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m nhwmm.analysis", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(required=True)
    f = sub.add_parser("force-loop", help="lambda range and force-loop stability thresholds")
    f.add_argument("--case", default="case1", choices=("case1", "case2"))
    f.add_argument("--duration", type=float, default=5.0, help="length of each trial run, s")
    f.add_argument("--filter-times", type=float, nargs="+", default=[0.0, 0.01],
                   help="wrist filter time constants to analyse, s")
    f.set_defaults(command=_force_loop)
    c = sub.add_parser("cases", help="case I and II metrics for every null-space mode and form")
    c.add_argument("--filter-times", type=float, nargs="+", default=[0.01, 0.0])
    c.set_defaults(command=_cases)
    r = sub.add_parser("rapier", help="case I on the analytic and the rapier plant: figure and "
                                      "substeps x friction table")
    r.add_argument("--out", type=Path, default=None, help="folder for rapier_case1.png")
    r.add_argument("--duration", type=float, default=None, help="run length, s (default: 20)")
    r.set_defaults(command=_rapier)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Runs ``python -m nhwmm.analysis``; returns the exit code."""
    args = _parser().parse_args(argv)
    code: int = args.command(args)
    return code


if __name__ == "__main__":
    raise SystemExit(main())
