"""Analyses behind the numbers in ``docs/control.md`` and the README's case table.

``python -m nhwmm.analysis force-loop`` prints the range of the end-effector inertia along the
bar, ``lambda`` (the recorded signal ``ee_inertia_along_grasp``: both agents, the whole run), the
stability thresholds of ``k_f`` that the one-period-delay analysis predicts for both forms of
eq. (14)'s force feedforward, with and without the wrist force filter, and the thresholds
observed by bisection on the simulation.

``python -m nhwmm.analysis cases`` prints case I and II's metrics for every null-space mode and
both force forms, filtered (default) and unfiltered.

``python -m nhwmm.analysis adaptive --out DIR`` runs case I, case II and case II adaptive, writes
``DIR/adaptive_comparison.png`` (payload error, internal force, the estimates) and prints their
metrics (the README's adaptive table). ``python -m nhwmm.analysis mass-sweep --out DIR`` sweeps
the estimated payload mass from -50 % to +100 % of the truth with and without adaptation
(:func:`nhwmm.sweep`), writes ``DIR/mass_sweep.png`` and ``DIR/mass_sweep.csv`` and prints the
table and the time the sweep took.
``python -m nhwmm.analysis examples [--out DIR]`` runs the scenarios of
``nhwmm.scenarios.EXAMPLES`` (derived base paths: a waypoint turn, a turn in place, a circle, the
formation heading north), prints each one's payload RMS error after 4 s and the least distance
between bases, and with ``--out`` writes ``DIR/own_NAME.png`` (the payload path with the bases'
paths, and the payload error).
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
    "example_table",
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


ADAPTIVE_METRICS = ("payload_rms_error_after_4s", "internal_force_peak_error",
                    "internal_force_peak_error_after_4s", "internal_force_settled_error")


def _window_rms(r: Result, t0: float, t1: float) -> float:
    import numpy as np

    sel = (r.t >= t0) & (r.t <= t1)
    return float(np.sqrt(np.mean(r.payload_error()[sel] ** 2)))


def _adaptive(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt

    from .plotting import plot_case_comparison, plot_estimates
    from .scenarios import paper_case1, paper_case2, paper_case2_adaptive

    runs = [simulate(s(), progress=False) for s in (paper_case1, paper_case2,
                                                     paper_case2_adaptive)]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 5, figsize=(25, 4.2), layout="constrained")
    plot_case_comparison(runs, axes=axes[:3])
    plot_estimates(runs, axes=axes[3:])
    path = out / "adaptive_comparison.png"
    fig.savefig(path, dpi=args.dpi)
    plt.close(fig)
    names = [r.name for r in runs]
    print("| metric | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(runs))
    for k in ADAPTIVE_METRICS:
        print(f"| {k} | " + " | ".join(_fmt(r.metrics()[k]) for r in runs) + " |")
    print("| payload RMS error 10-20 s (m) | "
          + " | ".join(_fmt(_window_rms(r, 10.0, 20.0)) for r in runs) + " |")
    for tc in (2.0, 5.0, 10.0, 20.0):
        at = int(min(len(runs[2].t) - 1, max(0, (runs[2].t < tc - 1e-9).sum())))
        vals = [r["payload_mass_estimate"][at] for r in runs]
        print(f"| mass estimate at {tc:g} s (kg, agents 1/2) | "
              + " | ".join(f"{v[0]:.4f} / {v[1]:.4f}" for v in vals) + " |")
    print(f"wrote {path}")
    return 0


def _mass_sweep(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .plotting import plot_sweep
    from .scenarios import paper_case2
    from .sweep import sweep

    truth = 2.0
    errors = np.linspace(-0.5, 1.0, args.points)
    grid: dict[str, list[Any]] = {
        "payload.estimated_mass": [float(truth * (1 + e)) for e in errors],
        "control.adaptation": ["off", "desired_compensation"],
    }
    start = time.perf_counter()
    df = sweep(paper_case2(), grid=grid, progress=False)
    elapsed = time.perf_counter() - start
    df.insert(1, "mass_error", df["payload.estimated_mass"] / truth - 1.0)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "mass_sweep.csv", index=False)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    mark = (1.5 / truth - 1.0, "paper's case II (1.5 kg)")
    plot_sweep(df, "mass_error", "payload_rms_error_after_4s", by="control.adaptation",
               mark=mark, ax=axes[0])
    plot_sweep(df, "mass_error", "internal_force_peak_error_after_4s", by="control.adaptation",
               mark=mark, ax=axes[1])
    axes[0].set_xlabel("payload mass error (estimated / true - 1)")
    axes[1].set_xlabel("payload mass error (estimated / true - 1)")
    fig.suptitle(f"{len(df)} runs of 20 s, {elapsed:.1f} s wall time")
    fig.savefig(out / "mass_sweep.png", dpi=args.dpi)
    plt.close(fig)
    cols = ["mass_error", "control.adaptation", "payload_rms_error_after_4s",
            "internal_force_peak_error_after_4s", "payload_mass_estimate_final[0]", "error"]
    print(df[cols].to_string(index=False))
    print(f"{len(df)} runs in {elapsed:.1f} s on this machine (process pool, one worker per core)")
    print(f"wrote {out / 'mass_sweep.png'}, {out / 'mass_sweep.csv'}")
    return 0


def _min_base_distance(r: Result) -> float:
    q = r.q[:, :, :2]
    n = q.shape[1]
    return min(float(np.linalg.norm(q[:, i] - q[:, j], axis=1).min())
               for i in range(n) for j in range(i))


def example_table(out: str | None = None, plant: str = "analytic",
                  duration: float | None = None) -> list[dict[str, Any]]:
    """Runs ``nhwmm.scenarios.EXAMPLES`` on ``plant`` (for ``duration`` s if given): per
    example its name, N, the payload RMS and largest error after 4 s (m) and the least distance
    between base CMs (m); with ``out`` a directory, writes ``own_NAME.png`` there (payload and
    base paths, payload error; ``own_NAME_rapier.png`` on rapier)."""
    from .scenarios import EXAMPLES

    rows = []
    for name, build in EXAMPLES.items():
        s = build().replace({"plant": plant})
        if duration is not None:
            s = s.replace(duration=duration)
        r = simulate(s)
        after = r.t >= 4.0
        rows.append({"name": name, "n_agents": r.n_agents,
                     "payload_rms_error_after_4s": r.metrics()["payload_rms_error_after_4s"],
                     "payload_max_error_after_4s": float(np.max(r.payload_error()[after]))
                     if after.any() else math.nan,
                     "min_base_distance": _min_base_distance(r)})
        if out is not None:
            import matplotlib

            matplotlib.use("Agg")
            from pathlib import Path

            from .plotting import plot_payload

            fig, (a, _) = plot_payload(r)
            for i in range(r.n_agents):
                a.plot(r.base[:, i, 0], r.base[:, i, 1], lw=0.8, color="C1",
                       label="bases (look-ahead points)" if i == 0 else None)
            a.legend(loc="best")
            fig.suptitle(f"{name}: {r.n_agents} agents")
            Path(out).mkdir(parents=True, exist_ok=True)
            suffix = "" if plant == "analytic" else f"_{plant}"
            fig.savefig(Path(out) / f"own_{name}{suffix}.png", dpi=90)
            import matplotlib.pyplot as plt

            plt.close(fig)
    return rows


def _examples(args: argparse.Namespace) -> int:
    print(f"{'example':16} {'N':>3} {'payload RMS after 4 s (m)':>26} "
          f"{'largest after 4 s (m)':>22} {'closest bases (m)':>18}")
    for row in example_table(args.out, args.plant, args.duration):
        print(f"{row['name']:16} {row['n_agents']:>3} {row['payload_rms_error_after_4s']:>26.2e} "
              f"{row['payload_max_error_after_4s']:>22.2e} {row['min_base_distance']:>18.3f}")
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
    a = sub.add_parser("adaptive", help="case I, case II and case II adaptive side by side")
    a.add_argument("--out", default="docs/figures")
    a.add_argument("--dpi", type=int, default=90)
    a.set_defaults(command=_adaptive)
    m = sub.add_parser("mass-sweep", help="payload error and internal force versus mass error, "
                                          "with and without adaptation")
    m.add_argument("--out", default="docs/figures")
    m.add_argument("--points", type=int, default=13, help="mass errors from -50 % to +100 %")
    m.add_argument("--dpi", type=int, default=90)
    m.set_defaults(command=_mass_sweep)
    e = sub.add_parser("examples", help="the own-scenario examples: metrics and figures")
    e.add_argument("--out", default=None, help="directory for the figures (own_NAME.png)")
    e.add_argument("--plant", default="analytic", choices=("analytic", "rapier"))
    e.add_argument("--duration", type=float, default=None,
                   help="run length, s (default: each example's own)")
    e.set_defaults(command=_examples)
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
