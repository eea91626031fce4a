"""Obstacles of a scenario, the planned payload path around them, and their drawing.

Builders return the dicts of the scenario list ``obstacles`` (keys in ``docs/scenarios.md``,
"Obstacles and avoidance"); the core checks them (a polygon must be convex, a radius positive)
and measures them. Nothing here computes a distance or a path: :func:`plan_path` calls the
core's planner::

    scenario = nhwmm.Scenario.from_preset("case1").replace(
        obstacles=[nhwmm.obstacles.circle((1.0, 0.95), 0.15, velocity=(-0.2, 0.0))],
        control={"avoidance": "on"})
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .errors import ConfigError

__all__ = ["circle", "polygon", "plan_path", "obstacles_of", "draw_obstacles",
           "move_obstacles", "first_infeasible"]


def _pair(value: ArrayLike, name: str) -> list[float]:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"obstacles: {name}: expected 2 numbers, got {value!r} ({e})") \
            from None
    if a.shape != (2,):
        raise ConfigError(f"obstacles: {name}: expected 2 numbers, got shape {a.shape}")
    return [float(a[0]), float(a[1])]


def circle(center: ArrayLike, radius: float, *,
           velocity: ArrayLike = (0.0, 0.0)) -> dict[str, Any]:
    """A disc of ``radius`` (m) about ``center`` (m) at ``t = 0``, translating at ``velocity``
    (m/s; default fixed)."""
    try:
        r = float(radius)
    except (TypeError, ValueError):
        raise ConfigError(f"obstacles: radius: expected a number, got {radius!r}") from None
    return {"kind": "circle", "center": _pair(center, "center"), "radius": r,
            "velocity": _pair(velocity, "velocity")}


def polygon(points: ArrayLike, *, velocity: ArrayLike = (0.0, 0.0)) -> dict[str, Any]:
    """A convex polygon through ``points`` (K, 2), m, in either order (the core puts them
    counter-clockwise and refuses a non-convex list), translating at ``velocity`` (m/s)."""
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"obstacles: points: expected (K, 2) numbers ({e})") from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise ConfigError(f"obstacles: points: expected shape (K, 2), got {p.shape}")
    return {"kind": "polygon", "points": p.tolist(), "velocity": _pair(velocity, "velocity")}


def plan_path(start: ArrayLike, goal: ArrayLike, obstacles: Sequence[Mapping[str, Any]],
              footprint_radius: float, *, resolution: float = 0.05, spacing: float = 0.25,
              speed: float = 0.1, accel: float = 0.1) -> NDArray[np.float64]:
    """A collision-free path for a disc footprint of ``footprint_radius`` (m) from ``start`` to
    ``goal`` among the fixed ``obstacles`` (moving ones are left to the bases' avoidance): the
    core's grid A* (cells of ``resolution`` m) over the obstacles inflated by the footprint and
    one cell, shortened by line of sight and resampled at most ``spacing`` m apart.

    Returns the waypoints (K, 2), m, for :func:`nhwmm.trajectories.waypoints` (with the same
    ``speed`` and ``accel`` the core checked the spline clear with). A scenario can ask for the
    same path directly with ``reference = {kind = "planned", ...}``.

    Raises
    ------
    ScenarioError
        The goal cannot be reached: the start or the goal lies within the footprint of an
        obstacle (named), or the obstacles close every way.
    ConfigError
        ``obstacles`` is not a list of obstacle tables (naming ``obstacles[k]``), or an
        obstacle's keys are wrong.
    """
    if isinstance(obstacles, (str, bytes, Mapping)) or not isinstance(obstacles, Sequence):
        raise ConfigError(f"obstacles: expected a list of obstacle tables (obstacles.circle, "
                          f"obstacles.polygon), got {type(obstacles).__name__}")
    for k, o in enumerate(obstacles):
        if not isinstance(o, Mapping):
            raise ConfigError(f"obstacles[{k}]: expected an obstacle table (obstacles.circle, "
                              f"obstacles.polygon), got {type(o).__name__}")
    config = {
        "obstacles": [dict(o) for o in obstacles],
        "start": _pair(start, "start"),
        "goal": _pair(goal, "goal"),
        "footprint_radius": float(footprint_radius),
        "resolution": float(resolution),
        "spacing": float(spacing),
        "speed": float(speed),
        "accel": float(accel),
    }
    out = _core.plan_path(config)
    return np.asarray(out["points"], dtype=float)


def obstacles_of(source: Any) -> list[dict[str, Any]]:
    """The obstacles of a :class:`~nhwmm.Result` (its ``meta["scenario"]``), a
    :class:`~nhwmm.Scenario` or a scenario dict; ``[]`` if it has none."""
    meta = getattr(source, "meta", None)
    if isinstance(meta, Mapping):
        source = meta.get("scenario", {})
    elif hasattr(source, "to_dict"):
        source = source.to_dict()
    if not isinstance(source, Mapping):
        return []
    return [dict(o) for o in source.get("obstacles", []) or []]


def _outline(o: Mapping[str, Any], t: float) -> NDArray[np.float64]:
    """The obstacle's outline (K, 2) at time ``t``."""
    shift = np.asarray(o.get("velocity", (0.0, 0.0)), dtype=float) * t
    if o.get("kind") == "circle":
        a = np.linspace(0.0, 2.0 * np.pi, 65)
        c = np.asarray(o["center"], dtype=float)
        return c + float(o["radius"]) * np.stack([np.cos(a), np.sin(a)], axis=1) + shift
    return np.asarray(o["points"], dtype=float) + shift


def draw_obstacles(ax: Any, obstacles: Sequence[Mapping[str, Any]], t: float = 0.0, *,
                   until: float | None = None, **style: Any) -> list[Any]:
    """Draws every obstacle at time ``t`` into ``ax`` (grey patches; ``style`` overrides the
    patch keywords) and, with ``until`` (s), a moving obstacle's outline at ``until`` and the
    track of its centre from ``t`` to ``until`` (dotted). Returns the patches drawn at ``t``
    (for :func:`move_obstacles`)."""
    from matplotlib.patches import Polygon

    kw = {"fc": "0.55", "ec": "0.25", "alpha": 0.6, "lw": 1.0, "zorder": 1}
    kw.update(style)
    patches = []
    for k, o in enumerate(obstacles):
        patch = Polygon(_outline(o, t), closed=True, label="obstacle" if k == 0 else None, **kw)
        ax.add_patch(patch)
        patches.append(patch)
        v = np.asarray(o.get("velocity", (0.0, 0.0)), dtype=float)
        if until is not None and np.any(v != 0.0):
            end = _outline(o, until)
            ax.add_patch(Polygon(end, closed=True, fill=False, ec="0.4", ls="--", lw=0.8))
            c0, c1 = _outline(o, t).mean(axis=0), end.mean(axis=0)
            ax.plot([c0[0], c1[0]], [c0[1], c1[1]], ":", color="0.4", lw=0.8)
    return patches


def move_obstacles(patches: Sequence[Any], obstacles: Sequence[Mapping[str, Any]],
                   t: float) -> None:
    """Moves the patches of :func:`draw_obstacles` to time ``t``."""
    for patch, o in zip(patches, obstacles):
        patch.set_xy(_outline(o, t))


def first_infeasible(result: Any) -> tuple[float, int] | None:
    """``(t, agent)`` of the first sample where an agent's avoidance found no admissible base
    motion (the signal ``avoidance_infeasible``), or ``None``."""
    if "avoidance_infeasible" not in result.signal_names:
        return None
    bad = np.asarray(result["avoidance_infeasible"]) > 0.5
    if not bad.any():
        return None
    k = int(np.argmax(bad.any(axis=1)))
    return float(result.t[k]), int(np.argmax(bad[k]))
