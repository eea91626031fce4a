"""Running simulations: one scenario, many in parallel, or one WMM alone.

The runs happen in the Rust core (``nhwmm._core``) with the GIL released; these functions turn
the inputs into scenario dicts and the outputs into :class:`~nhwmm.results.Result` objects.
"""

from __future__ import annotations

import concurrent.futures as cf
import functools
import math
import operator
import os
import threading
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, TypeAlias

from . import _core
from .errors import (
    AvoidanceWarning,
    ConfigError,
    DivergenceError,
    LinkageWarning,
    ReachWarning,
    RunInterrupted,
)
from .progress import ProgressBar, progress_enabled
from .results import Result
from .scenarios import PRESETS, Scenario, _plain, _short

__all__ = ["ScenarioLike", "simulate", "simulate_many", "simulate_single"]

ScenarioLike: TypeAlias = "Scenario | Mapping[str, Any] | str | os.PathLike[str]"
"""What the run functions accept: a :class:`Scenario`, a (partial) scenario dict, a preset name
(``"case1"``, ``"case2"``, ``"formation"``) or the path of a TOML file."""


MAX_THREADS = 1024
"""Most worker threads :func:`simulate_many` takes."""

LINKAGE_MAX_CONDITION = 1e3
"""Above this condition number of the virtual linkage's member matrix ``E`` (the result's
``meta["linkage_condition"]``) a run emits :class:`~nhwmm.errors.LinkageWarning`: the grasps
are badly braced and the internal-force read-out amplifies errors by up to that factor. Layouts
of :func:`nhwmm.formation` stay below 150 up to N = 1024 (docs/collective.md)."""

LINKAGE_MIN_BRACING_SINE = 0.05
"""Below this least sine between a member and the members bracing it (the result's
``meta["linkage_min_bracing_sine"]``, about 3 degrees) a run emits
:class:`~nhwmm.errors.LinkageWarning`."""

REACH_MIN_ARM_SINE = 0.5
"""Below this least ``|sin theta_2|`` along the reference (the result's
``meta["reach_min_arm_sine"]``, from the core's reach check, ``ARM_SINE_WARNING`` in
``scenario/reach.rs``) a run emits :class:`~nhwmm.errors.ReachWarning`."""


def simulate(
    scenario: ScenarioLike,
    progress: bool | None = None,
    viewer: bool | str | os.PathLike[str] | None = None,
) -> Result:
    """Runs one scenario to its end.

    Parameters
    ----------
    scenario : Scenario, Mapping, str or os.PathLike
        A scenario, a (partial) scenario dict, a preset name (``"case1"``, ``"case2"``,
        ``"formation"``) or a TOML file.
    progress : bool, optional
        Show a ``tqdm`` progress bar once the run has taken a second (see :mod:`nhwmm.progress`).
        Default: when stderr is a terminal or in Jupyter.
    viewer : bool, str or os.PathLike, optional
        After the run, log it to the Rerun viewer (``True``: spawn the viewer) or save it to this
        ``.rrd`` file (see :func:`nhwmm.viewer.view`; needs ``nhwmm[viewer]``). The result is
        logged once the run has finished, not streamed while it runs.

    Returns
    -------
    Result
        With ``wall_time`` set.

    Raises
    ------
    DivergenceError
        The run produced a non-finite or huge value. Its ``result`` attribute is a
        :class:`Result` with everything recorded up to the last good step, its ``error`` set.
    RunInterrupted
        Ctrl-C (a KeyboardInterrupt subclass); its ``result`` holds what was recorded so far.
    MemoryLimitError
        The record would not fit in memory (see the ``record_limit`` run setting).
    ConfigError, ScenarioError, ParameterError
        The scenario is invalid.
    """
    _check_viewer(viewer)
    result = _timed(_core.simulate, scenario_config(scenario), progress)
    _show(result, viewer)
    return result


def simulate_many(
    scenarios: Iterable[ScenarioLike],
    threads: int | None = None,
    executor: Executor | None = None,
    progress: bool | None = None,
) -> list[Result]:
    """Runs many scenarios, in parallel.

    Runs of the same shape (the analytic plant, one thread each, the same number of agents,
    ``dt``, ``duration`` and ``kernel``) go side by side into the SIMD lanes, two by two at two
    agents (docs/performance.md, "Batches in the lanes"): ``kernel = "auto"`` then resolves on
    the batch's agents, so case I runs on the lanes where :func:`simulate` alone takes the
    scalar path. Each result is bitwise what :func:`simulate` gives with ``kernel`` set to its
    ``meta["kernel"]``; ``kernel = "scalar"`` runs every scenario alone on the scalar path.

    A run that diverges does not raise: its :class:`Result` holds what was recorded up to the
    divergence and has ``error`` set (``{"message", "time", "step", "quantity", "agent"}``;
    check ``result.diverged``). Invalid scenarios raise before anything runs.

    Parameters
    ----------
    scenarios : iterable of Scenario, Mapping, str or os.PathLike
        As for :func:`simulate`.
    threads : int, optional
        Worker threads of the core's pool, 1 to :data:`MAX_THREADS` (default: one per CPU).
        Not with ``executor``.
    executor : concurrent.futures.Executor, optional
        Run each scenario as one :func:`simulate` call mapped over this executor instead (a
        process pool, a dask ``distributed`` client's executor ...). Scenarios and results are
        sent as picklable dicts and :class:`Result` objects.
    progress : bool, optional
        A progress bar of the runs done, once the batch has taken a second (with ``executor``
        or on the core's own pool). Default as for :func:`simulate`.

    Returns
    -------
    list of Result
        In the order of ``scenarios``. ``wall_time`` is set only with ``executor``.

    Raises
    ------
    ValueError
        Both ``threads`` and ``executor`` were given.
    ConfigError
        ``threads`` is not an integer of 1 to :data:`MAX_THREADS`; ``scenarios`` is one scenario
        (not a list of them); ``executor`` has no ``map``; or as for :func:`simulate`.
    RunInterrupted
        Ctrl-C stopped every run; its ``result`` is the list of (partial) results. With an
        ``executor`` that has ``submit``: the runs not started are cancelled (``None`` in the
        list); on a ``ThreadPoolExecutor`` the running ones stop within about 50 ms and give
        their partial results; on other executors (a process pool, a cluster) the runs still
        going are not waited for (``None``; the executor is the caller's and is left running).
    MemoryLimitError
        The records of all runs together would not fit in memory.
    """
    if threads is not None and executor is not None:
        raise ValueError("give `threads` or `executor`, not both")
    if threads is not None:
        threads = _thread_count(threads)
    if isinstance(scenarios, (Mapping, str, bytes, os.PathLike, Scenario)):
        raise ConfigError("simulate_many: expected a list of scenarios, got one "
                          f"({type(scenarios).__name__}); wrap it in a list")
    if executor is not None and not callable(getattr(executor, "map", None)):
        raise ConfigError("simulate_many: `executor` must be a concurrent.futures.Executor "
                          f"(with .map), got {type(executor).__name__}")
    configs = [Scenario(scenario_config(s)).to_dict() for s in scenarios]
    if executor is not None:
        if callable(getattr(executor, "submit", None)):
            return _simulate_on(executor, configs, progress)
        results = []
        with _bar(progress, "runs", "run") as bar:
            for r in executor.map(_simulate_captured, configs):
                results.append(r)
                bar(len(results), len(configs))
        return results
    try:
        with _bar(progress, "runs", "run") as bar:
            outs = _core.simulate_many(configs, threads, bar)
    except RunInterrupted as e:
        if isinstance(e.result, list):
            e.result = [Result.from_core(out) for out in e.result]
        raise
    results = [Result.from_core(out) for out in outs]
    for i, r in enumerate(results):
        _warn_linkage(r.meta, f"scenario {i}: ", stacklevel=3)
        _warn_avoidance(r, f"scenario {i}: ", stacklevel=3)
    return results


def simulate_single(
    progress: bool | None = None,
    viewer: bool | str | os.PathLike[str] | None = None,
    **config: Any,
) -> Result:
    """Runs one WMM without payload: its end-effector tracks a path while its base tracks a line.

    The defaults are robot 1 of the paper's case study I without the payload.

    Parameters
    ----------
    progress, viewer : optional
        As for :func:`simulate`.
    **config
        Keys of the single-WMM scenario, all optional: ``params``, ``model`` (WmmParams field
        overrides), ``control`` (``ee_kp``, ``ee_kv``, ``ee_kf``, ``base_kp``, ``base_kv``,
        ``null_space``, ``force_feedforward``, ``force_filter_time``,
        ``singularity_threshold``), ``ee_reference``, ``base_reference`` (``origin``,
        ``velocity``, ``amplitude``, ``omega``, ``phase``), ``initial_ee_offset``,
        ``initial_base_offset``, ``initial_heading``, ``elbow``, ``dt``, ``duration``,
        ``record_every``, ``divergence_limit``, ``record_limit``, ``kernel``, ``threads``.

    Returns
    -------
    Result
        A single-WMM result (no payload signals; per-agent signals shaped ``(T, ...)``).

    Raises
    ------
    DivergenceError, RunInterrupted, MemoryLimitError
        As for :func:`simulate`.
    ConfigError, ParameterError
        Unknown key, wrong type, non-physical value.
    """
    _check_viewer(viewer)
    result = _timed(_core.simulate_single, _plain(config), progress)
    _show(result, viewer)
    return result


def scenario_config(scenario: ScenarioLike) -> dict[str, Any]:
    """The scenario dict to hand to the core for anything :func:`simulate` accepts.

    A string that names an existing file is read as TOML, even if it equals a preset name;
    otherwise a preset name gives that preset.

    Parameters
    ----------
    scenario : Scenario, Mapping, str or os.PathLike

    Returns
    -------
    dict

    Raises
    ------
    ConfigError
        A string that is neither a preset name nor an existing path; a file that
        :meth:`Scenario.from_toml` refuses; a value nested too deep or an integer beyond the
        float range (naming the key).
    OSError
        A path object whose file cannot be read.
    TypeError
        ``scenario`` is none of the accepted types.
    """
    if isinstance(scenario, Scenario):
        return scenario.to_dict()
    if isinstance(scenario, Mapping):
        return _plain(scenario)
    if isinstance(scenario, (str, os.PathLike)):
        return _preset_or_file(scenario)[0]
    raise TypeError(
        "expected a Scenario, a scenario dict, a preset name or a TOML path, got "
        f"{type(scenario).__name__}"
    )


def _preset_or_file(
    target: str | os.PathLike[str],
    n_agents: int = 2,
    names: Sequence[str] = PRESETS,
    hint: str = "",
) -> tuple[dict[str, Any], str | None]:
    """The scenario dict a preset name or a TOML path gives, and the preset's name (``None`` for a
    file): the one preset-or-file dispatch (:func:`scenario_config`, the command line).

    A string that names an existing file is read as TOML, even if it equals a preset name;
    otherwise a preset name gives that preset (``formation`` of ``n_agents`` agents). A string
    that is neither is a ConfigError listing ``names`` (the caller's targets), then ``hint``.
    """
    if isinstance(target, str):
        exists = _exists(target)
        if target in PRESETS and not exists:
            return Scenario.from_preset(target, n_agents).to_dict(), target
        if not exists:
            raise ConfigError(
                f"{_short(target)}: neither a preset name ({', '.join(names)}) nor a file{hint}"
            )
    return Scenario.from_toml(target).to_dict(), None


def _thread_count(threads: Any) -> int:
    """``threads`` as an int of 1 to :data:`MAX_THREADS`; a ConfigError naming `threads`
    otherwise."""
    try:
        if isinstance(threads, bool):
            raise TypeError
        count = operator.index(threads)
    except TypeError:
        raise ConfigError(
            f"config key `threads`: expected an integer, got {type(threads).__name__}"
        ) from None
    if not 1 <= count <= MAX_THREADS:
        raise ConfigError(
            f"config key `threads`: expected 1 to {MAX_THREADS} worker threads, got "
            f"{_short(count)}"
        )
    return count


def _exists(name: str) -> bool:
    """Whether the path ``name`` exists (False for names no file can have, and for ``""``,
    which ``Path`` would read as the current folder)."""
    if not name.strip():
        return False
    try:
        return Path(name).exists()
    except (OSError, ValueError):
        return False


def _simulate_captured(config: dict[str, Any], stop: threading.Event | None = None) -> Result:
    """:func:`simulate`, with a divergence returned as the partial result instead of raised;
    with ``stop``, the run ends (its partial result returned) soon after ``stop`` is set."""
    try:
        if stop is None:
            return simulate(config)
        return _timed(_core.simulate, scenario_config(config), stop=stop)
    except DivergenceError as e:
        return e.result
    except RunInterrupted as e:
        if stop is None or not stop.is_set() or not isinstance(e.result, Result):
            raise
        return e.result


def _simulate_on(executor: Executor, configs: list[dict[str, Any]],
                 progress: bool | None) -> list[Result]:
    """:func:`simulate_many` on ``executor`` (with ``submit``), in the order of ``configs``; on
    Ctrl-C, :class:`RunInterrupted` with what was computed (see :func:`simulate_many`)."""
    threads = isinstance(executor, cf.ThreadPoolExecutor)
    stop = threading.Event()
    task = functools.partial(_simulate_captured, stop=stop) if threads else _simulate_captured
    futures: list[cf.Future[Result]] = []
    try:
        with _bar(progress, "runs", "run") as bar:
            futures = [executor.submit(task, c) for c in configs]
            done = 0
            for _ in cf.as_completed(futures):
                done += 1
                bar(done, len(configs))
        return [f.result() for f in futures]
    except KeyboardInterrupt as e:
        stop.set()
        for f in futures:
            f.cancel()
        if threads:  # the running runs see `stop` within about 50 ms
            try:
                cf.wait(futures)
            except KeyboardInterrupt:  # a second Ctrl-C: do not wait
                pass
        results: list[Any] = []
        for f in futures:
            ok = f.done() and not f.cancelled() and f.exception() is None
            results.append(f.result() if ok else None)
        got = sum(r is not None for r in results)
        raise RunInterrupted(
            f"simulate_many interrupted: {got} of {len(configs)} runs gave a (partial) result",
            result=results,
        ) from e


def _check_viewer(viewer: bool | str | os.PathLike[str] | None) -> None:
    """Before a run: a ``viewer`` path must be writable (a ConfigError naming ``viewer``), so a
    bad path does not lose the finished result."""
    if viewer is not None and not isinstance(viewer, bool):
        from .viewer import check_save_path

        check_save_path(viewer, "viewer")


def _show(result: Result, viewer: bool | str | os.PathLike[str] | None) -> None:
    """Logs ``result`` to the Rerun viewer (``True``) or an ``.rrd`` file (a path)."""
    if viewer is not None and viewer is not False:
        from .viewer import view

        view(result, save=None if viewer is True else viewer)


def _bar(progress: bool | None, desc: str, unit: str) -> ProgressBar:
    """A progress bar, or one that never appears when progress is off."""
    return ProgressBar(desc, unit, delay=None if progress_enabled(progress) else math.inf)


def _timed(run: Any, config: dict[str, Any], progress: bool | None = None,
           stop: threading.Event | None = None) -> Result:
    """Calls a ``_core`` run function, timing it, with a progress bar if enabled; a divergence's
    partial result becomes a :class:`Result` too. With ``stop``, the run is interrupted
    (:class:`RunInterrupted`) at its next progress poll after ``stop`` is set."""
    start = time.perf_counter()
    try:
        if progress_enabled(progress):
            name = str(config.get("name") or config.get("preset") or "run")
            with ProgressBar(name, "step") as bar:
                out = run(config, bar)
        elif stop is not None:
            def check(step: int, steps: int) -> None:
                if stop.is_set():
                    raise KeyboardInterrupt
            out = run(config, check)
        else:
            out = run(config)
    except DivergenceError as e:
        _wrap_divergence(e, time.perf_counter() - start)
        if isinstance(e.result, Result):
            _warn_linkage(e.result.meta)
            _warn_avoidance(e.result)
        raise
    except RunInterrupted as e:
        if isinstance(e.result, Mapping):
            e.result = Result.from_core(e.result, wall_time=time.perf_counter() - start)
        raise
    result = Result.from_core(out, wall_time=time.perf_counter() - start)
    _warn_linkage(result.meta)
    _warn_avoidance(result)
    return result


def _warn_avoidance(result: Result, where: str = "", stacklevel: int = 4) -> None:
    """Emits :class:`AvoidanceWarning` when an agent's avoidance found no admissible base
    motion at some sample (the signal ``avoidance_infeasible``)."""
    from .obstacles import first_infeasible

    first = first_infeasible(result)
    if first is not None:
        t, agent = first
        warnings.warn(
            f"{where}collision avoidance infeasible from t = {t:.3f} s (agent {agent} first): "
            "no base motion keeps the safety distance within the arm's reach; see the signal "
            "`avoidance_infeasible`", AvoidanceWarning, stacklevel=stacklevel)


def _warn_linkage(meta: Mapping[str, Any], where: str = "", stacklevel: int = 4) -> None:
    """Emits :class:`LinkageWarning` when a run's virtual linkage is badly braced: its
    ``linkage_condition`` above :data:`LINKAGE_MAX_CONDITION` or its
    ``linkage_min_bracing_sine`` below :data:`LINKAGE_MIN_BRACING_SINE` (collective runs only;
    the single-WMM run has no linkage)."""
    cond = meta.get("linkage_condition")
    sine = meta.get("linkage_min_bracing_sine")
    problems = []
    if isinstance(cond, (int, float)) and not cond <= LINKAGE_MAX_CONDITION:
        problems.append(f"linkage_condition cond(E) = {cond:.3g} > {LINKAGE_MAX_CONDITION:g}")
    if isinstance(sine, (int, float)) and not sine >= LINKAGE_MIN_BRACING_SINE:
        problems.append(f"linkage_min_bracing_sine = {sine:.3g} < {LINKAGE_MIN_BRACING_SINE:g}")
    if problems:
        warnings.warn(
            f"{where}the grasps are badly braced ({'; '.join(problems)}): the internal forces "
            "are poorly determined by the layout; spread the grasp points off a line",
            LinkageWarning, stacklevel=stacklevel)
    sine = meta.get("reach_min_arm_sine")
    if isinstance(sine, (int, float)) and not sine >= REACH_MIN_ARM_SINE:
        warnings.warn(
            f"{where}agent {meta.get('reach_min_arm_sine_agent')}: at t = "
            f"{meta.get('reach_min_arm_sine_time'):.4g} s its arm comes near its singularity "
            f"along the reference (|sin theta_2| = {sine:.3g} < {REACH_MIN_ARM_SINE:g}: the elbow "
            "nearly straight or folded); move its base_offset toward the middle of the arm's reach",
            ReachWarning, stacklevel=stacklevel)


def _wrap_divergence(e: DivergenceError, wall_time: float) -> None:
    """Turns the raw dict in ``e.result`` into a :class:`Result` carrying the error."""
    if isinstance(e.result, Mapping):
        error = {
            "message": str(e),
            "time": e.time,
            "step": e.step,
            "quantity": e.quantity,
            "agent": e.agent,
        }
        e.result = Result(e.result["signals"], e.result["meta"], error, wall_time)
