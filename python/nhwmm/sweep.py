"""Robustness sweeps: one scenario run over a grid of values, or random draws, of any scenario keys.

:func:`sweep` varies dotted scenario keys (``payload.estimated_mass``, ``control.payload_kp``,
``agents``, ``reference.amplitude`` ...) and returns a pandas DataFrame with one row per run: the
run's parameters, then :meth:`nhwmm.Result.metrics` flattened (a per-agent list ``x`` becomes
columns ``x[0]``, ``x[1]`` ...), and ``error`` (``None``, or the message of the divergence or of
the invalid scenario: such a run is a row too).

The runs are independent, so they go to a ``concurrent.futures.Executor``: by default a process
pool over the local cores; pass ``Client(...).get_executor()`` of ``dask.distributed`` to run them
across machines. Each task is picklable: the resolved scenario dict; each answer is the row (a
dict of numbers and strings), never the recorded arrays, so a sweep of thousands of runs needs no
more memory than its table. (The core's own ``simulate_many`` pool would keep every run's record,
about 16 MB for the paper's 20 s, until the batch ends: a process pool of metrics does not.)

Determinism: random draws are made here, in the calling process, from ``numpy``'s
``default_rng(seed)`` before anything runs, and each run is deterministic, so the same sweep with
the same seed gives the same table whatever the executor and the number of workers, except the
timing columns :data:`TIMING_COLUMNS`.
"""

from __future__ import annotations

import concurrent.futures as cf
import copy
import itertools
import math
import os
import time
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _core
from .errors import ConfigError, DivergenceError, NhwmmError, RunInterrupted
from .progress import ProgressBar, progress_enabled
from .results import Result
from .scenarios import Scenario, _set_path
from .simulate import ScenarioLike, scenario_config

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["sweep", "TIMING_COLUMNS", "DISTRIBUTIONS"]

TIMING_COLUMNS = ("wall_time", "real_time_factor")
"""Columns that depend on the machine and its load, not on the sweep's parameters."""

DISTRIBUTIONS = ("uniform", "loguniform", "normal", "choice")
"""Random distributions of ``samples``: ``("uniform", lo, hi)``, ``("loguniform", lo, hi)``,
``("normal", mean, std)``, ``("choice", [v0, v1, ...])``."""


def sweep(
    base_scenario: ScenarioLike,
    grid: Mapping[str, Sequence[Any]] | None = None,
    samples: Mapping[str, Sequence[Any]] | None = None,
    n: int | None = None,
    seed: int = 0,
    executor: cf.Executor | None = None,
    progress: bool | None = None,
) -> pd.DataFrame:
    """Runs ``base_scenario`` over a grid and/or random draws of scenario keys.

    Parameters
    ----------
    base_scenario : Scenario, Mapping, str or os.PathLike
        The scenario every run starts from (as for :func:`nhwmm.simulate`). Each run sets its
        keys into a copy of this dict and resolves it: a partial dict (or a TOML file) lets the
        core derive what depends on them, e.g. ``{"preset": "formation"}`` with
        ``grid={"agents": [2, 4, 8]}`` varies N; a resolved :class:`Scenario` keeps its other
        values (as :meth:`Scenario.replace` does).
    grid : Mapping of str to sequence, optional
        ``{dotted key: values}``: every combination of the values (a Cartesian product, the first
        key varying slowest).
    samples : Mapping of str to tuple, optional
        ``{dotted key: distribution}`` (see :data:`DISTRIBUTIONS`): ``n`` random draws, for every
        grid point when ``grid`` is given too.
    n : int, optional
        Number of random draws (required with ``samples``).
    seed : int, default 0
        Seed of the draws.
    executor : concurrent.futures.Executor, optional
        Where the runs go (e.g. ``dask.distributed.Client(...).get_executor()``). Default: a
        ``ProcessPoolExecutor`` of one worker per core (the platform's start method: fork on
        Linux; where it is spawn, call ``sweep`` under ``if __name__ == "__main__":``), shut
        down at the end.
    progress : bool, optional
        A progress bar of the runs done (default: when stderr is a terminal or in Jupyter).

    Returns
    -------
    pandas.DataFrame
        One row per run in the order of the grid and draws: ``run`` (its index), the varied keys
        (one column each, named by the key), the metrics, ``wall_time`` (s) and ``error``.

    Raises
    ------
    ConfigError
        No axis, an unknown distribution or one with parameters that are not finite (or a
        negative standard deviation), ``n`` missing or not a positive integer, ``seed`` not a
        non-negative integer, or more than :data:`MAX_RUNS` runs.
    RunInterrupted
        Ctrl-C: the runs not started are cancelled; its ``result`` is the DataFrame of the rows
        finished so far.
    """
    import pandas as pd

    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ConfigError("sweep: `executor` must be a concurrent.futures.Executor (with "
                          f".submit), got {type(executor).__name__}")
    points = _points(grid, samples, n, seed)
    base = scenario_config(base_scenario)
    Scenario(base)  # an invalid base raises here, before anything runs
    tasks = [(i, p, base) for i, p in enumerate(points)]
    rows: dict[int, dict[str, Any]] = {}
    own = executor is None
    if executor is None:
        workers = max(1, min(len(tasks), os.cpu_count() or 1))
        executor = cf.ProcessPoolExecutor(workers)
    show = progress_enabled(progress)
    bar = ProgressBar("sweep", "run", delay=0.0 if show else math.inf)
    futures: list[cf.Future[dict[str, Any]]] = []
    try:
        with bar:
            futures = [executor.submit(run_row, t) for t in tasks]
            bar(0, len(tasks))
            for f in cf.as_completed(futures):
                row = f.result()
                rows[int(row["run"])] = row
                bar(len(rows), len(tasks))
    except KeyboardInterrupt as e:
        for f in futures:
            f.cancel()
        for f in futures:  # rows finished but not yet collected are kept too
            if f.done() and not f.cancelled() and f.exception() is None:
                row = f.result()
                rows[int(row["run"])] = row
        if own:
            stop_workers(executor)
            own = False
        table = _table(pd, rows, points)
        raise RunInterrupted(
            f"sweep interrupted after {len(rows)} of {len(tasks)} runs", result=table
        ) from e
    finally:
        if own:
            executor.shutdown(wait=True)
    return _table(pd, rows, points)


def run_row(task: tuple[int, Mapping[str, Any], Mapping[str, Any]]) -> dict[str, Any]:
    """One run of a sweep (what the executor runs): ``(index, {key: value}, base dict)`` to the
    row. Picklable both ways; never raises for a bad scenario or a divergence (the row's
    ``error`` says what happened)."""
    index, params, base = task
    row: dict[str, Any] = {"run": index}
    row.update(params)
    start = time.perf_counter()
    try:
        config = copy.deepcopy(dict(base))
        for key, value in params.items():
            _set_path(config, key, value)
        scenario = Scenario(config)
        try:
            result = Result.from_core(_core.simulate(scenario.to_dict()))
            error = None
        except DivergenceError as e:
            result = e.result if isinstance(e.result, Result) else Result.from_core(e.result)
            error = str(e)
        result.wall_time = time.perf_counter() - start
        metrics = _flat(result.metrics())
        # the scenario's name is no metric; a swept `name` stays the row's parameter
        metrics.pop("name", None)
        row.update(metrics)
        row["error"] = error
    except (NhwmmError, ValueError) as e:
        row["error"] = f"{type(e).__name__}: {e}"
    row["wall_time"] = time.perf_counter() - start
    return row


def _flat(metrics: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        if isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                out[f"{k}[{i}]"] = x
        else:
            out[k] = v
    return out


def _table(pd: Any, rows: Mapping[int, dict[str, Any]], points: Sequence[Mapping[str, Any]]
           ) -> pd.DataFrame:
    keys = list(points[0]) if points else []
    ordered = [rows[i] for i in sorted(rows)]
    frame = pd.DataFrame(ordered)
    if frame.empty:
        empty = pd.DataFrame(columns=["run", *keys, "error", "wall_time"])
        empty.attrs["parameters"] = keys
        return empty
    first = ["run", *keys]
    last = [c for c in ("error", "wall_time") if c in frame.columns]
    middle = sorted(c for c in frame.columns if c not in first and c not in last)
    out = frame[first + middle + last].reset_index(drop=True)
    out.attrs["parameters"] = keys
    return out


#: The most runs one sweep may have (grid points times draws); more is refused before anything
#: is drawn or run.
MAX_RUNS = 1_000_000


def run_count(grid: Mapping[str, Sequence[Any]] | None,
              samples: Mapping[str, Sequence[Any]] | None, n: int | None) -> int:
    """The number of runs of a sweep (see :func:`sweep`), its axes checked: at most
    :data:`MAX_RUNS`.

    Raises
    ------
    ConfigError
        No axis, a grid axis that is no non-empty list, ``n`` missing or not a positive integer
        with ``samples``, or more than :data:`MAX_RUNS` runs.
    """
    for what, axes in (("grid", grid), ("samples", samples)):
        if axes is not None and not isinstance(axes, Mapping):
            raise ConfigError(f"sweep.{what}: expected a mapping of dotted scenario keys to "
                              f"{'lists of values' if what == 'grid' else 'distributions'}, "
                              f"got {type(axes).__name__}")
    grid = dict(grid or {})
    if not grid and not samples:
        raise ConfigError("sweep: give a `grid` and/or `samples` (no axis to vary)")
    count = 1
    for k, v in grid.items():
        if not isinstance(k, str):
            raise ConfigError(f"sweep.grid: keys are dotted scenario keys (strings), got {k!r}")
        if isinstance(v, (str, bytes)) or not isinstance(v, Sequence) or len(v) == 0:
            raise ConfigError(f"sweep.grid.{k}: expected a non-empty list of values")
        count *= len(v)
    if samples:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"sweep.n: expected a positive integer of draws, got {n!r}")
        count *= int(n)
    if count > MAX_RUNS:
        shown = str(count) if count < 10**30 else f"about 10^{len(str(count)) - 1}"
        raise ConfigError(f"sweep: {shown} runs (grid points times sweep.n); at most "
                          f"{MAX_RUNS}")
    return count


def stop_workers(executor: cf.Executor) -> None:
    """Shuts ``executor`` down at once: the runs not started are cancelled and, for a
    ``ProcessPoolExecutor``, the worker processes still running a run are terminated (a Ctrl-C
    that reached only this process, as Jupyter's "interrupt kernel" or ``kill -INT`` sends it,
    would otherwise leave them running to their ends)."""
    processes = list((getattr(executor, "_processes", None) or {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()


def _points(grid: Mapping[str, Sequence[Any]] | None, samples: Mapping[str, Sequence[Any]] | None,
            n: int | None, seed: int) -> list[dict[str, Any]]:
    """The runs' parameters: the grid's product, each with ``n`` draws of ``samples``."""
    run_count(grid, samples, n)
    grid = dict(grid or {})
    samples = dict(samples or {})
    for k, spec in samples.items():
        if not isinstance(k, str):
            raise ConfigError(f"sweep.samples: keys are dotted scenario keys (strings), got {k!r}")
        _check_distribution(k, spec)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"sweep.seed: expected a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(seed)
    keys = list(grid)
    out: list[dict[str, Any]] = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        fixed = {k: _plain(v) for k, v in zip(keys, combo)}
        if not samples:
            out.append(fixed)
            continue
        for _ in range(int(n or 0)):
            draw = dict(fixed)
            for k, spec in samples.items():
                draw[k] = _draw(rng, k, spec)
            out.append(draw)
    return out


def _check_distribution(key: str, spec: Any) -> None:
    """Refuses, naming ``sweep.samples.<key>``, a distribution whose numbers are not finite
    or whose bounds or spread cannot be drawn from (before any draw)."""
    if isinstance(spec, (str, bytes)) or not isinstance(spec, Sequence) or len(spec) < 2:
        return  # `_draw` names the expected forms
    kind, *args = spec
    if kind not in ("uniform", "loguniform", "normal") or len(args) != 2:
        return
    try:
        a, b = (float(x) for x in args)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"sweep.samples.{key}: {kind}'s two parameters must be numbers, got "
                          f"{args!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ConfigError(f"sweep.samples.{key}: {kind}'s parameters must be finite, got "
                          f"{a!r}, {b!r}")
    if kind == "uniform" and not math.isfinite(b - a):
        raise ConfigError(f"sweep.samples.{key}: uniform({a!r}, {b!r}): the range is too wide "
                          "to draw from")
    if kind == "normal" and b < 0:
        raise ConfigError(f"sweep.samples.{key}: normal's standard deviation must be >= 0, "
                          f"got {b!r}")


def _draw(rng: np.random.Generator, key: str, spec: Sequence[Any]) -> Any:
    if isinstance(spec, (str, bytes)) or not isinstance(spec, Sequence) or len(spec) < 2:
        raise ConfigError(f"sweep.samples.{key}: expected [distribution, ...]; known: "
                          f"{', '.join(DISTRIBUTIONS)}")
    kind, *args = spec
    try:
        if kind == "uniform" and len(args) == 2:
            return float(rng.uniform(float(args[0]), float(args[1])))
        if kind == "loguniform" and len(args) == 2 and float(args[0]) > 0 < float(args[1]):
            return float(math.exp(rng.uniform(math.log(float(args[0])),
                                              math.log(float(args[1])))))
        if kind == "normal" and len(args) == 2:
            return float(rng.normal(float(args[0]), float(args[1])))
        if kind == "choice" and len(args) == 1 and len(args[0]) > 0:
            return _plain(args[0][int(rng.integers(len(args[0])))])
    except (TypeError, ValueError, OverflowError) as e:
        raise ConfigError(f"sweep.samples.{key}: {e}") from None
    raise ConfigError(f"sweep.samples.{key}: expected one of uniform(lo, hi), loguniform(lo, hi), "
                      f"normal(mean, std), choice([values]); got {list(spec)!r}")


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v
