"""Figures of a run, after the paper's "Simulation results" (Figures 7-10).

Every function draws into the axes it is given (``ax`` for one panel, ``axes`` for several) or
into a new figure (``fig``, or a new pyplot figure), and returns ``(fig, axes)``. Nothing here
needs a display: the functions work under the Agg backend. Robots are numbered from 1 in titles
and legends, as in the paper: agent index ``i`` is "robot i+1". Error panels are drawn on a log
scale by default (``log=False``: linear, signed components), so that errors of 1e-6 m and of
1e-4 m, case I's and case II's, can be told apart.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Literal

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .obstacles import draw_obstacles, obstacles_of
from .results import Result

__all__ = [
    "plot_payload",
    "plot_plant_comparison",
    "plot_agent",
    "plot_single",
    "plot_internal_force",
    "plot_agents",
    "worst_members",
    "save_agent_figures",
    "plot_errors_case2",
    "plot_case_comparison",
    "save_paper_figures",
    "save_case_comparison",
    "save_overview_figures",
    "plot_clearance",
    "plot_estimates",
    "plot_sweep",
    "save_sweep_figures",
]

#: At most this many internal-force members get a legend entry.
LEGEND_CAP = 6
#: Members drawn individually (the worst ones) in the envelope form of the internal forces.
WORST_MEMBERS = 3
#: Up to this many agents, :func:`plot_agents` draws one panel per agent.
GRID_AGENTS = 16

_PANEL_SIZE = (5.0, 4.0)


def plot_payload(
    result: Result, fig: Figure | None = None, axes: Sequence[Axes] | None = None,
    log: bool = True,
) -> tuple[Figure, list[Axes]]:
    """Figure 7 / 9: the payload's motion.

    (a) desired and actual payload path in the plane; (b) x and y tracking error
    (desired minus actual) against time: their magnitudes on a log scale (default), or signed.

    Parameters
    ----------
    result : Result
        A run of the collective.
    fig : Figure, optional
        Figure to draw the two panels in.
    axes : sequence of 2 Axes, optional
        Axes to draw in (takes precedence over ``fig``).
    log : bool, default True
        Error panel on a log scale.

    Returns
    -------
    fig : Figure
    axes : list of 2 Axes
    """
    fig, (a, b) = _panels(2, fig, axes)
    pose, desired = result.payload_pose, result.payload_pose_desired
    a.plot(pose[:, 0], pose[:, 1], "C0", label="actual")
    a.plot(desired[:, 0], desired[:, 1], "k--", label="desired")
    a.plot(pose[:1, 0], pose[:1, 1], "C0o", ms=4, label="start")
    draw_obstacles(a, obstacles_of(result), until=float(result.t[-1]) if len(result) else None)
    _plane(a, "(a) payload path")
    a.legend(loc="best")
    _xy_errors(b, result.t, result.payload_error_xy(), "(b) payload tracking error", log)
    return fig, [a, b]


def plot_agent(
    result: Result, i: int = 0, fig: Figure | None = None, axes: Sequence[Axes] | None = None,
    log: bool = True,
) -> tuple[Figure, list[Axes]]:
    """Figure 8(a) / 8(b): one robot's base (look-ahead point P_a) and end-effector tracking.

    (a) desired and actual base and end-effector paths in the plane; (b) the Euclidean base and
    end-effector errors against time.

    Parameters
    ----------
    result : Result
        A run of the collective, or a single-WMM run (then ``i = 0``).
    i : int, default 0
        Agent index.
    fig : Figure, optional
        Figure to draw the two panels in.
    axes : sequence of 2 Axes, optional
        Axes to draw in (takes precedence over ``fig``).
    log : bool, default True
        Error panel on a log scale.

    Returns
    -------
    fig : Figure
    axes : list of 2 Axes
    """
    label = f"robot {i + 1}" if result.is_collective else "single NH-WMM"
    fig, (a, b) = _panels(2, fig, axes)
    ee, ee_d = result.agent_signal("ee", i), result.agent_signal("ee_desired", i)
    base, base_d = result.agent_signal("base", i), result.agent_signal("base_desired", i)
    a.plot(ee[:, 0], ee[:, 1], "C0", label="end-effector actual")
    a.plot(ee_d[:, 0], ee_d[:, 1], "k--", label="end-effector desired")
    a.plot(base[:, 0], base[:, 1], "C1", label="base actual")
    a.plot(base_d[:, 0], base_d[:, 1], "k:", label="base desired")
    draw_obstacles(a, obstacles_of(result), until=float(result.t[-1]) if len(result) else None)
    _plane(a, f"(a) {label}: base and end-effector paths")
    a.legend(loc="best", fontsize="small")
    b.plot(result.t, result.ee_error(i), "C0", label="end-effector")
    b.plot(result.t, result.base_error(i), "C1", label="base")
    _time(b, f"(b) {label}: tracking error", "|error| (m)")
    if log:
        b.set_yscale("log")
    b.legend(loc="best")
    return fig, [a, b]


def plot_single(
    result: Result, fig: Figure | None = None, axes: Sequence[Axes] | None = None
) -> tuple[Figure, list[Axes]]:
    """Figure 8(a) for one WMM alone (:func:`nhwmm.simulate_single`).

    Parameters
    ----------
    result : Result
        A single-WMM run.
    fig : Figure, optional
    axes : sequence of 2 Axes, optional

    Returns
    -------
    fig : Figure
    axes : list of 2 Axes

    Raises
    ------
    TypeError
        ``result`` is a run of the collective (use :func:`plot_agent`).
    """
    if result.is_collective:
        raise TypeError("plot_single needs a single-WMM run; use plot_agent(result, i)")
    return plot_agent(result, 0, fig=fig, axes=axes)


def plot_internal_force(
    result: Result, ax: Axes | None = None, legend_cap: int = LEGEND_CAP, inset: float | None = 2.0,
    style: Literal["auto", "members", "envelope"] = "auto", worst: int = WORST_MEMBERS,
) -> tuple[Figure, Axes]:
    """Figure 8(c) / 10(c): the internal forces (virtual-linkage member tensions) and their set
    points against time.

    ``style="members"`` draws every member (the paper's form, for two agents: one member);
    ``style="envelope"`` draws, at each time, the minimum-to-maximum band and the median over the
    members, the median set point, and the ``worst`` members (largest peak ``|F_int - F_int^d|``)
    each as a named line: readable at any N. ``"auto"`` (default) is ``"envelope"`` for three or
    more agents.

    Parameters
    ----------
    result : Result
        A run of the collective.
    ax : Axes, optional
        Axes to draw in; default: a new figure.
    legend_cap : int, default 6
        At most this many members are named in the legend (all are drawn).
    inset : float or None, default 2.0
        Also show the first ``inset`` seconds in an inset, magnified around the values taken
        after the first 5 % of that window (the settling after the initial transient); ``None``
        for no inset. (``"members"`` style only.)
    style : {"auto", "members", "envelope"}
    worst : int, default 3
        Members drawn individually in the envelope style.

    Returns
    -------
    fig : Figure
    ax : Axes
    """
    fig, (ax,) = _panels(1, None, None if ax is None else [ax])
    members = np.asarray(result.meta["members"]).reshape(-1, 2)
    force, desired = result.internal_force, result.internal_force_desired
    if style == "auto":
        style = "envelope" if result.n_agents >= 3 else "members"
    if style == "envelope":
        _internal_force_envelope(ax, result.t, members, force, desired, worst)
        return fig, ax
    if style != "members":
        raise ValueError(f"unknown style `{style}`; known: auto, members, envelope")
    for k, (a, b) in enumerate(members):
        color = f"C{k % 10}"
        named = k < legend_cap
        ax.plot(result.t, force[:, k], color=color,
                label=f"member {a + 1}-{b + 1}" if named else None)
        ax.plot(result.t, desired[:, k], "--", color=color, lw=1,
                label="set point" if k == 0 else None)
    title = "internal force" if len(members) == 1 else "internal forces"
    _time(ax, f"(c) {title}", "tension (N)  (< 0: squeeze)")
    legend_title = f"first {legend_cap} of {len(members)}" if len(members) > legend_cap else None
    ax.legend(loc="lower right", fontsize="small", title=legend_title)
    if inset is not None and result.t.size > 1 and result.t[-1] > 2 * inset:
        early = result.t <= inset
        sub = ax.inset_axes((0.45, 0.3, 0.5, 0.4))
        for k in range(len(members)):
            sub.plot(result.t[early], force[early, k], color=f"C{k % 10}", lw=1)
            sub.plot(result.t[early], desired[early, k], "--", color=f"C{k % 10}", lw=0.8)
        settle = early & (result.t >= 0.05 * inset)
        lo = min(force[settle].min(), desired[settle].min())
        hi = max(force[settle].max(), desired[settle].max())
        pad = max(0.2 * (hi - lo), 1e-3)
        sub.set_ylim(lo - pad, hi + pad)
        sub.set_title(f"first {inset:g} s, magnified", fontsize="small")
        sub.tick_params(labelsize="x-small")
        sub.grid(True, alpha=0.3)
    return fig, ax


def worst_members(result: Result, k: int = WORST_MEMBERS) -> np.ndarray:
    """Indices of the ``k`` members with the largest peak ``|F_int - F_int^d|``, worst first."""
    err = np.abs(result.internal_force_error())
    if err.size == 0:
        return np.zeros(0, dtype=np.intp)
    return np.argsort(-err.max(axis=0), kind="stable")[:k]


def _internal_force_envelope(
    ax: Axes, t: np.ndarray, members: np.ndarray, force: np.ndarray, desired: np.ndarray,
    worst: int,
) -> None:
    m = members.shape[0]
    if m == 0 or t.size == 0:
        _time(ax, "(c) internal forces", "tension (N)  (< 0: squeeze)")
        return
    lo, med, hi = np.min(force, axis=1), np.median(force, axis=1), np.max(force, axis=1)
    ax.fill_between(t, lo, hi, color="C0", alpha=0.25, lw=0, label=f"min-max of {m} members")
    ax.plot(t, med, "C0", lw=1.5, label="median")
    ax.plot(t, np.median(desired, axis=1), "k--", lw=1, label="set point (median)")
    err = np.abs(force - desired).max(axis=0)
    for rank, k in enumerate(np.argsort(-err, kind="stable")[:worst]):
        a, b = members[k]
        ax.plot(t, force[:, k], color=f"C{rank + 1}", lw=1,
                label=f"member {a + 1}-{b + 1} (peak |error| {err[k]:.3g} N)")
    _time(ax, "(c) internal forces", "tension (N)  (< 0: squeeze)")
    ax.legend(loc="best", fontsize="small")


def plot_agents(
    result: Result, agents: Sequence[int] | None = None, fig: Figure | None = None,
    grid_max: int = GRID_AGENTS,
) -> tuple[Figure, list[Axes]]:
    """Every agent's tracking errors: small multiples (one panel per agent, shared axes: the
    end-effector and base errors against time, log scale) for up to ``grid_max`` agents; beyond,
    two heat maps, agents against time, of the end-effector and the base error (log colour).

    Parameters
    ----------
    result : Result
        A run of the collective.
    agents : sequence of int, optional
        The agents to show (default: all).
    fig : Figure, optional
    grid_max : int, default 16

    Returns
    -------
    fig : Figure
    axes : list of Axes
    """
    from matplotlib.colors import LogNorm

    idx = list(range(result.n_agents)) if agents is None else [int(i) for i in agents]
    ee = np.stack([result.ee_error(i) for i in idx], axis=1)
    base = np.stack([result.base_error(i) for i in idx], axis=1)
    t = result.t
    if len(idx) <= grid_max:
        cols = min(4, len(idx))
        rows = math.ceil(len(idx) / cols)
        if fig is None:
            fig = plt.figure(figsize=(3.0 * cols, 2.2 * rows + 0.4), layout="constrained")
        grid = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True)
        axes = list(grid.ravel())
        for ax, k, i in zip(axes, range(len(idx)), idx):
            ax.plot(t, ee[:, k], "C0", lw=1, label="end-effector")
            ax.plot(t, base[:, k], "C1", lw=1, label="base")
            ax.set_yscale("log")
            ax.set_title(f"robot {i + 1}", fontsize="small")
            ax.grid(True, alpha=0.3)
        for ax in axes[len(idx):]:
            ax.set_visible(False)
        for ax in grid[-1]:
            ax.set_xlabel("t (s)")
        for ax in grid[:, 0]:
            ax.set_ylabel("|error| (m)")
        axes[0].legend(loc="best", fontsize="x-small")
        return fig, axes[:len(idx)]
    if fig is None:
        fig = plt.figure(figsize=(10.0, 4.5), layout="constrained")
    axes = list(fig.subplots(1, 2, sharey=True))
    positive = np.concatenate([ee[ee > 0], base[base > 0]])
    vmin = float(np.percentile(positive, 1)) if positive.size else 1e-9
    vmax = float(positive.max()) if positive.size else 1.0
    norm = LogNorm(vmin=vmin, vmax=max(vmax, vmin * 10))
    extent = (float(t[0]), float(t[-1]), len(idx) + 0.5, 0.5)
    for ax, data, what in zip(axes, (ee, base), ("end-effector", "base")):
        image = ax.imshow(np.clip(data.T, vmin, None), aspect="auto", extent=extent, norm=norm,
                          cmap="viridis", interpolation="nearest")
        ax.set_title(f"{what} error, {len(idx)} robots")
        ax.set_xlabel("t (s)")
    axes[0].set_ylabel("robot")
    fig.colorbar(image, ax=axes, label="|error| (m)")
    return fig, axes


def plot_clearance(
    result: Result, fig: Figure | None = None, axes: Sequence[Axes] | None = None,
) -> tuple[Figure, list[Axes]]:
    """The bases' clearances (``docs/avoidance.md``): (a) every base footprint's clearance to
    the nearest obstacle and (b) to the nearest other base against time, the safety distance
    dashed, the times an agent's avoidance was active shaded, infeasible ones marked.

    Parameters
    ----------
    result : Result
        A run of the collective with obstacles or avoidance (signals ``clearance_obstacle``,
        ``clearance_agents``, ``avoidance_active``, ``avoidance_infeasible``).
    fig, axes : optional
        Where to draw the two panels.

    Returns
    -------
    fig : Figure
    axes : list of 2 Axes
    """
    if "clearance_obstacle" not in result.signal_names:
        raise ValueError("the result has no clearance signals: a run with `obstacles` or "
                         "`control.avoidance = \"on\"` records them")
    fig, (a, b) = _panels(2, fig, axes)
    t = result.t
    control = result.meta.get("scenario", {}).get("control", {})
    safety = control.get("safety_distance")
    active = np.asarray(result["avoidance_active"]) > 0.5
    bad = np.asarray(result["avoidance_infeasible"]) > 0.5
    for ax, name, title in ((a, "clearance_obstacle", "(a) clearance to the nearest obstacle"),
                            (b, "clearance_agents", "(b) clearance to the nearest other base")):
        data = np.asarray(result[name])
        for i in range(result.n_agents):
            ax.plot(t, data[:, i], f"C{i % 10}", lw=1, label=f"robot {i + 1}")
        if safety is not None and control.get("avoidance") == "on":
            ax.axhline(float(safety), color="k", ls="--", lw=1, label="safety distance")
        ax.axhline(0.0, color="C3", lw=0.8)
        on = active.any(axis=1)
        if on.any():
            ax.fill_between(t, 0, 1, where=on, color="0.85", transform=ax.get_xaxis_transform(),
                            label="avoidance active", zorder=0)
        if bad.any():
            ax.plot(t[bad.any(axis=1)], np.zeros(int(bad.any(axis=1).sum())), "rx", ms=3,
                    label="infeasible")
        _time(ax, title, "clearance (m)")
        ax.legend(loc="best", fontsize="x-small")
    return fig, [a, b]


def save_agent_figures(
    result: Result, out_dir: str | os.PathLike[str], per_agent: bool = False, dpi: int = 120
) -> list[Path]:
    """Writes ``agents.png`` (:func:`plot_agents`: every agent's errors) and, with
    ``per_agent``, ``agent<i>.png`` (:func:`plot_agent`) for every agent ``i``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    figures: list[tuple[str, Callable[[], tuple[Figure, object]]]] = [
        ("agents.png", lambda: plot_agents(result))]
    if per_agent:
        figures += [(f"agent{i}.png", lambda i=i: plot_agent(result, i))  # type: ignore[misc]
                    for i in range(result.n_agents)]
    return _save_all(figures, out_dir, dpi, result.name)


def plot_errors_case2(
    result: Result, i: int = 0, fig: Figure | None = None, axes: Sequence[Axes] | None = None,
    log: bool = True,
) -> tuple[Figure, list[Axes]]:
    """Figure 10: (a) base tracking error of robot ``i+1``, (b) its end-effector tracking error
    (x and y, desired minus actual; magnitudes on a log scale by default), (c) the internal
    force(s).

    Parameters
    ----------
    result : Result
        A run of the collective.
    i : int, default 0
        Agent index.
    fig : Figure, optional
        Figure to draw the three panels in.
    axes : sequence of 3 Axes, optional
        Axes to draw in (takes precedence over ``fig``).
    log : bool, default True
        Error panels on a log scale.

    Returns
    -------
    fig : Figure
    axes : list of 3 Axes
    """
    fig, (a, b, c) = _panels(3, fig, axes)
    for ax, err, what, tag in (
        (a, result.base_error_xy(i), "base", "a"),
        (b, result.ee_error_xy(i), "end-effector", "b"),
    ):
        _xy_errors(ax, result.t, err, f"({tag}) robot {i + 1}: {what} tracking error", log)
    plot_internal_force(result, ax=c)
    return fig, [a, b, c]


def plot_case_comparison(
    results: Sequence[Result], fig: Figure | None = None, axes: Sequence[Axes] | None = None
) -> tuple[Figure, list[Axes]]:
    """Runs overlaid (e.g. case I and case II): (a) payload tracking error ``|x_o^d - x_o|`` on a
    log scale, (b) the internal force(s) and set points, (c) ``|F_int - F_int^d|`` on a log
    scale.

    Parameters
    ----------
    results : sequence of Result
        Runs of the collective; each is labelled by its name.
    fig : Figure, optional
        Figure to draw the three panels in.
    axes : sequence of 3 Axes, optional
        Axes to draw in (takes precedence over ``fig``).

    Returns
    -------
    fig : Figure
    axes : list of 3 Axes
    """
    fig, (a, b, c) = _panels(3, fig, axes)
    for k, r in enumerate(results):
        color = f"C{k % 10}"
        a.plot(r.t, r.payload_error(), color=color, label=r.name)
        for m in range(r.internal_force.shape[1]):
            b.plot(r.t, r.internal_force[:, m], color=color, label=r.name if m == 0 else None)
            c.plot(r.t, np.abs(r.internal_force_error()[:, m]), color=color,
                   label=r.name if m == 0 else None)
        if k == 0:
            b.plot(r.t, r.internal_force_desired, "k--", lw=1, label="set point")
    _time(a, "(a) payload tracking error", "|error| (m)")
    _time(b, "(b) internal force", "tension (N)  (< 0: squeeze)")
    _time(c, "(c) internal force error", "|F_int - F_int^d| (N)")
    for ax in (a, c):
        ax.set_yscale("log")
    for ax in (a, b, c):
        ax.legend(loc="best")
    return fig, [a, b, c]


def plot_plant_comparison(
    analytic: Result, rapier: Result, fig: Figure | None = None,
    axes: Sequence[Axes] | None = None,
) -> tuple[Figure, list[Axes]]:
    """One scenario on the analytic and the rapier plant: (a) the payload paths overlaid with
    the reference, (b) their distance ``|x_o^rapier - x_o^analytic|`` (log scale), (c) the rapier
    run's wheel slip (rolling and lateral, every wheel), (d) the internal forces of both.

    Parameters
    ----------
    analytic, rapier : Result
        Runs of the same scenario; ``rapier`` must have ``wheel_slip``.
    fig : Figure, optional
        Figure to draw the four panels in.
    axes : sequence of 4 Axes, optional
        Axes to draw in (takes precedence over ``fig``).

    Returns
    -------
    fig : Figure
    axes : list of 4 Axes
    """
    fig, (a, b, c, d) = _panels(4, fig, axes)
    a.plot(analytic.payload_pose_desired[:, 0], analytic.payload_pose_desired[:, 1], "k--",
           lw=1, label="reference")
    for r, color, name in ((analytic, "C0", "analytic"), (rapier, "C1", "rapier")):
        a.plot(r.payload_pose[:, 0], r.payload_pose[:, 1], color=color, label=name)
        for m in range(r.internal_force.shape[1]):
            d.plot(r.t, r.internal_force[:, m], color=color, label=name if m == 0 else None)
    d.plot(analytic.t, analytic.internal_force_desired, "k--", lw=1, label="set point")
    n = min(len(analytic.t), len(rapier.t))
    gap = np.linalg.norm(rapier.payload_pose[:n, :2] - analytic.payload_pose[:n, :2], axis=1)
    b.plot(analytic.t[:n], np.maximum(gap, 1e-12), color="C1")
    b.set_yscale("log")
    slip = rapier.wheel_slip
    for i in range(slip.shape[1]):
        for w, wheel in enumerate(("R", "L")):
            c.plot(rapier.t, slip[:, i, w, 0], lw=1, label=f"agent {i} {wheel} rolling")
            c.plot(rapier.t, slip[:, i, w, 1], lw=1, ls=":", label=f"agent {i} {wheel} lateral")
    _plane(a, "(a) payload paths")
    _time(b, "(b) distance between the payload paths", "|x_o^rapier - x_o^analytic| (m)")
    _time(c, "(c) wheel slip on rapier", "slip velocity (m/s)")
    _time(d, "(d) internal force", "tension (N)  (< 0: squeeze)")
    for ax in (a, c, d):
        ax.legend(loc="best", fontsize="small")
    return fig, [a, b, c, d]


def plot_estimates(
    results: Sequence[Result], fig: Figure | None = None, axes: Sequence[Axes] | None = None
) -> tuple[Figure, list[Axes]]:
    """The payload-inertia estimates of runs overlaid (agent 1's; the agents' agree): (a) the
    mass estimate, (b) the yaw-inertia estimate, each with the truth dashed.

    Parameters
    ----------
    results : sequence of Result
        Runs of the collective; each is labelled by its name.
    fig : Figure, optional
    axes : sequence of 2 Axes, optional

    Returns
    -------
    fig : Figure
    axes : list of 2 Axes
    """
    fig, (a, b) = _panels(2, fig, axes)
    for k, r in enumerate(results):
        color = f"C{k % 10}"
        a.plot(r.t, r["payload_mass_estimate"][:, 0], color=color, label=r.name)
        b.plot(r.t, r["payload_inertia_estimate"][:, 0], color=color, label=r.name)
    if results:
        payload = results[0].meta.get("scenario", {}).get("payload", {})
        if "mass" in payload:
            a.axhline(payload["mass"], color="k", ls="--", lw=1, label="truth")
        if "inertia" in payload:
            b.axhline(payload["inertia"], color="k", ls="--", lw=1, label="truth")
    _time(a, "(d) payload mass estimate", "m^ (kg)")
    _time(b, "(e) payload yaw inertia estimate", "I^ (kg m^2)")
    for ax in (a, b):
        ax.legend(loc="best")
    return fig, [a, b]


def plot_sweep(
    table: object,
    parameter: str,
    metric: str,
    by: str | None = None,
    mark: tuple[float, str] | None = None,
    ax: Axes | None = None,
    log: bool = True,
) -> tuple[Figure, Axes]:
    """A metric of a sweep's table (:func:`nhwmm.sweep`) against one varied parameter: the runs
    as points (one line per value of ``by``), diverged runs as red crosses at the top.

    Parameters
    ----------
    table : pandas.DataFrame
        The table of :func:`nhwmm.sweep`.
    parameter, metric : str
        Column names (a varied key, a metric).
    by : str, optional
        A column whose values split the runs into lines (e.g. ``control.adaptation``).
    mark : (float, str), optional
        A vertical line at this parameter value with this label (e.g. the paper's case II).
    ax : Axes, optional
    log : bool, default True
        Log scale of the metric.

    Returns
    -------
    fig : Figure
    ax : Axes
    """
    import pandas as pd

    df = table if isinstance(table, pd.DataFrame) else pd.DataFrame(table)
    if ax is None:
        fig, ax = plt.subplots(figsize=_PANEL_SIZE, layout="constrained")
    else:
        fig = ax.figure  # type: ignore[assignment]
    ok = df["error"].isna() if "error" in df else pd.Series(True, index=df.index)
    groups = [(None, df)] if by is None else list(df.groupby(by, sort=True))
    for k, (name, g) in enumerate(groups):
        good = g[ok.loc[g.index]].sort_values(parameter)
        values = pd.to_numeric(good[metric], errors="coerce")
        ax.plot(good[parameter], values, "o-", color=f"C{k % 10}", ms=4,
                label=None if name is None else f"{by} = {name}")
    bad = df[~ok]
    if len(bad):
        top = pd.to_numeric(df.loc[ok, metric], errors="coerce").max()
        ax.plot(bad[parameter], [top if np.isfinite(top) else 1.0] * len(bad), "rx",
                label="diverged / failed")
    if mark is not None:
        ax.axvline(mark[0], color="k", ls=":", lw=1, label=mark[1])
    finite = pd.to_numeric(df[metric], errors="coerce")
    if log and (finite > 0).any():
        ax.set_yscale("log")
    ax.set_xlabel(parameter)
    ax.set_ylabel(metric)
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best")
    return fig, ax


def save_sweep_figures(
    table: object,
    out_dir: str | os.PathLike[str],
    metrics: Sequence[str] = ("payload_rms_error_after_4s", "internal_force_peak_error"),
    mark: dict[str, tuple[float, str]] | None = None,
    dpi: int = 120,
) -> list[Path]:
    """For every varied parameter of a sweep table (the columns between ``run`` and the first
    metric) and every metric: ``sweep_<metric>_vs_<parameter>.png`` into ``out_dir``, the other
    varied columns (if few values) as separate lines. ``mark`` maps a parameter to the value and
    label of a vertical line.

    Returns
    -------
    list of Path
        The files written.
    """
    import pandas as pd

    df = table if isinstance(table, pd.DataFrame) else pd.DataFrame(table)
    params = [c for c in df.attrs.get("parameters", []) if c in df]
    paths = []
    for p in params:
        others = [c for c in params if c != p and df[c].nunique() <= 6]
        by = others[0] if others else None
        for m in metrics:
            if m not in df:
                continue
            safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in f"{m}_vs_{p}")

            def draw(p: str = p, m: str = m, by: str | None = by) -> tuple[Figure, object]:
                return plot_sweep(df, p, m, by=by, mark=(mark or {}).get(p))

            paths += _save_all([(f"sweep_{safe}.png", draw)], out_dir, dpi, "")
    return paths


def save_paper_figures(
    result: Result,
    out_dir: str | os.PathLike[str],
    case: Literal["case1", "case2"] = "case1",
    dpi: int = 120,
) -> list[Path]:
    """Writes the paper's figures of one case study as PNG files.

    ``case="case1"``: ``fig7_payload.png`` (Figure 7), ``fig8a_robot1.png``,
    ``fig8b_robot2.png``, ``fig8c_internal_force.png`` (Figure 8).
    ``case="case2"``: ``fig9_payload.png`` (Figure 9), ``fig10_errors.png`` (Figure 10, robot 1)
    and ``fig10_errors_robot2.png`` (the same for robot 2).

    Parameters
    ----------
    result : Result
        A run of the collective (at least two agents, so any N works).
    out_dir : str or os.PathLike
        Created if missing.
    case : {"case1", "case2"}
    dpi : int, default 120

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    if case == "case1":
        figures = [
            ("fig7_payload.png", lambda: plot_payload(result)),
            ("fig8a_robot1.png", lambda: plot_agent(result, 0)),
            ("fig8b_robot2.png", lambda: plot_agent(result, 1)),
            ("fig8c_internal_force.png", lambda: plot_internal_force(result)),
        ]
    elif case == "case2":
        figures = [
            ("fig9_payload.png", lambda: plot_payload(result)),
            ("fig10_errors.png", lambda: plot_errors_case2(result, 0)),
            ("fig10_errors_robot2.png", lambda: plot_errors_case2(result, 1)),
        ]
    else:
        raise ValueError(f"unknown case `{case}`; known: case1, case2")
    return _save_all(figures, out_dir, dpi, result.name)


def save_case_comparison(
    results: Sequence[Result], out_dir: str | os.PathLike[str], dpi: int = 120
) -> list[Path]:
    """Writes ``case_comparison.png`` (:func:`plot_case_comparison` of ``results``) into
    ``out_dir`` and returns its path in a list."""
    figures = [("case_comparison.png", lambda: plot_case_comparison(results))]
    return _save_all(figures, out_dir, dpi, " vs ".join(r.name for r in results))


def save_overview_figures(
    result: Result, out_dir: str | os.PathLike[str], agent: int = 0, dpi: int = 120
) -> list[Path]:
    """Writes ``payload.png`` (:func:`plot_payload`), ``agent<i>.png`` (:func:`plot_agent`) and
    ``internal_force.png`` (:func:`plot_internal_force`) for any run of the collective, and
    ``clearance.png`` (:func:`plot_clearance`) for a run with obstacles or avoidance.

    Parameters
    ----------
    result : Result
        A run of the collective.
    out_dir : str or os.PathLike
        Created if missing.
    agent : int, default 0
        The agent of ``agent<i>.png``.
    dpi : int, default 120

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    figures = [
        ("payload.png", lambda: plot_payload(result)),
        (f"agent{agent}.png", lambda: plot_agent(result, agent)),
        ("internal_force.png", lambda: plot_internal_force(result)),
    ]
    if "clearance_obstacle" in result.signal_names:
        figures.append(("clearance.png", lambda: plot_clearance(result)))
    return _save_all(figures, out_dir, dpi, result.name)


def _save_all(
    figures: Sequence[tuple[str, Callable[[], tuple[Figure, object]]]],
    out_dir: str | os.PathLike[str],
    dpi: int,
    title: str,
) -> list[Path]:
    """Draws each ``(file name, draw function)``, titles it, saves it into ``out_dir`` and
    closes it."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, draw in figures:
        fig, _ = draw()
        if title:
            fig.suptitle(title)
        path = out / name
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        paths.append(path)
    return paths


def _panels(n: int, fig: Figure | None, axes: Sequence[Axes] | None) -> tuple[Figure, list[Axes]]:
    """``n`` axes: the given ones, or new ones side by side in ``fig`` or a new figure."""
    if axes is not None:
        axes = list(np.ravel(np.asarray(axes, dtype=object)))
        if len(axes) != n:
            raise ValueError(f"expected {n} axes, got {len(axes)}")
        return axes[0].figure, axes
    if fig is None:
        fig = plt.figure(figsize=(_PANEL_SIZE[0] * n, _PANEL_SIZE[1]), layout="constrained")
    return fig, list(fig.subplots(1, n, squeeze=False)[0])


def _plane(ax: Axes, title: str) -> None:
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def _xy_errors(ax: Axes, t: np.ndarray, err: np.ndarray, title: str, log: bool) -> None:
    """x and y error components against time: magnitudes on a log scale, or signed."""
    if log:
        ax.plot(t, np.abs(err[:, 0]), "C0", label="|x error|")
        ax.plot(t, np.abs(err[:, 1]), "C1", label="|y error|")
        _time(ax, title, "|error| (m)")
        ax.set_yscale("log")
    else:
        ax.plot(t, err[:, 0], "C0", label="x error")
        ax.plot(t, err[:, 1], "C1", label="y error")
        _time(ax, title, "error (m)")
    ax.legend(loc="best")


def _time(ax: Axes, title: str, ylabel: str) -> None:
    ax.set_title(title)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
