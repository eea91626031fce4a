"""An animated top view of a run of the collective, written as a GIF.

The drawing uses only recorded signals (base poses ``q``, arm joints ``shoulder`` / ``elbow`` /
``ee``, the payload pose) and the agents' dimensions from ``meta["agent_params"]``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.patches import Polygon
from numpy.typing import NDArray

from .results import Result

__all__ = ["animate", "MAX_FRAMES"]

#: Default upper bound on the number of frames of a GIF.
MAX_FRAMES = 150

#: How far the drawn base extends beyond the CM and the axle, m.
_BASE_MARGIN = 0.05
#: Drawn wheel width, m.
_WHEEL_WIDTH = 0.025


def animate(
    result: Result,
    path: str | os.PathLike[str],
    fps: int = 20,
    stride: int | None = None,
    dpi: int = 72,
    max_frames: int = MAX_FRAMES,
) -> Path:
    """Writes an animated GIF of the collective seen from above.

    Each base is drawn as a rectangle of length ``2 (|cm_offset| + 0.05)`` and width
    ``2 half_track`` centred on its centre of mass, with its wheels at the axle (``cm_offset``
    behind the centre of mass); each arm as the polyline shoulder - elbow - end-effector; the
    payload as the polygon through its grasp points (a bar for two agents); plus the payload's
    desired path, its path so far, and the time.

    Parameters
    ----------
    result : Result
        A run of the collective.
    path : str or os.PathLike
        The GIF to write.
    fps : int, default 20
        Frames per second of the GIF.
    stride : int, optional
        Use every ``stride``-th recorded sample (the last sample is always shown). Default: the
        smallest stride giving at most ``max_frames`` frames.
    dpi : int, default 72
        Resolution of the frames.
    max_frames : int, default 150
        Frame budget used to choose the default ``stride``.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    TypeError
        ``result`` is a single-WMM run (it records no arm joints and no payload).
    ValueError
        ``result`` has no samples, or ``stride`` / ``fps`` is not positive.
    """
    if not result.is_collective:
        raise TypeError("animate needs a run of the collective")
    n_samples = result.n_samples
    if n_samples == 0:
        raise ValueError("the result has no samples to animate")
    if stride is None:
        stride = max(1, math.ceil(n_samples / max_frames))
    if stride < 1 or fps < 1:
        raise ValueError(f"stride and fps must be positive, got stride={stride}, fps={fps}")
    frames = list(range(0, n_samples, stride))
    if frames[-1] != n_samples - 1:
        frames.append(n_samples - 1)

    params = result.meta["agent_params"]
    grasps = np.asarray(result.meta["grasps"], dtype=float)
    order = _polygon_order(grasps)
    q, pose = result.q, result.payload_pose
    n = result.n_agents

    fig, ax = plt.subplots(figsize=(6.0, 4.5), layout="constrained")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title(result.name)
    _set_limits(ax, result, params)

    desired = result.payload_pose_desired
    ax.plot(desired[:, 0], desired[:, 1], "k--", lw=1, label="payload desired")
    (trace,) = ax.plot([], [], "C3", lw=1, label="payload actual")
    payload = Polygon(np.zeros((len(order), 2)), closed=True, fill=n > 2, fc="C3", ec="C3",
                      alpha=0.6, lw=4 if n == 2 else 1.5, zorder=4)
    ax.add_patch(payload)
    bodies, wheels, arms = [], [], []
    for i in range(n):
        body = Polygon(np.zeros((4, 2)), closed=True, fc=f"C{i % 10}", ec="k", alpha=0.5, zorder=2)
        ax.add_patch(body)
        bodies.append(body)
        pair = [Polygon(np.zeros((4, 2)), closed=True, fc="0.15", ec="none", zorder=3)
                for _ in range(2)]
        for w in pair:
            ax.add_patch(w)
        wheels.append(pair)
        (arm,) = ax.plot([], [], "-o", color="0.2", lw=2, ms=3, zorder=5)
        arms.append(arm)
    clock = ax.text(0.02, 0.96, "", transform=ax.transAxes, va="top")
    ax.legend(loc="lower right", fontsize="small")

    def draw(k: int) -> None:
        for i in range(n):
            p = params[i]
            x, y, phi = q[k, i, :3]
            heading = np.array([math.cos(phi), math.sin(phi)])
            lateral = np.array([-heading[1], heading[0]])
            cm = np.array([x, y])
            half_length = abs(p["cm_offset"]) + _BASE_MARGIN
            bodies[i].set_xy(_rectangle(cm, heading, half_length, p["half_track"]))
            axle = cm - p["cm_offset"] * heading
            for side, wheel in zip((1.0, -1.0), wheels[i]):
                centre = axle + side * p["half_track"] * lateral
                wheel.set_xy(_rectangle(centre, heading, p["wheel_radius"], _WHEEL_WIDTH / 2))
            joints = np.stack([result.shoulder[k, i], result.elbow[k, i], result.ee[k, i]])
            arms[i].set_data(joints[:, 0], joints[:, 1])
        x, y, psi = pose[k]
        c, s = math.cos(psi), math.sin(psi)
        corners = grasps[order] @ np.array([[c, s], [-s, c]]) + np.array([x, y])
        payload.set_xy(corners)
        trace.set_data(pose[: k + 1, 0], pose[: k + 1, 1])
        clock.set_text(f"t = {result.t[k]:.2f} s")

    # the layout is computed once; every frame then costs one draw
    fig.canvas.draw()
    fig.set_layout_engine("none")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = PillowWriter(fps=fps)
    try:
        with writer.saving(fig, out, dpi):
            for k in frames:
                draw(k)
                writer.grab_frame()
    finally:
        plt.close(fig)
    return out


def _rectangle(
    centre: NDArray[np.float64], heading: NDArray[np.float64], half_length: float,
    half_width: float,
) -> NDArray[np.float64]:
    """Corners (4, 2) of a rectangle with its long axis along the unit vector ``heading``."""
    lateral = np.array([-heading[1], heading[0]])
    a, b = half_length * heading, half_width * lateral
    return np.stack([centre + a + b, centre - a + b, centre - a - b, centre + a - b])


def _polygon_order(grasps: NDArray[np.float64]) -> NDArray[np.intp]:
    """Grasp indices sorted by angle around their centroid, so the polygon does not cross
    itself."""
    d = grasps - grasps.mean(axis=0)
    return np.argsort(np.arctan2(d[:, 1], d[:, 0]))


def _set_limits(ax: plt.Axes, result: Result, params: list[dict[str, float]]) -> None:
    """Fixed axis limits covering every drawn point of the whole run."""
    points = np.concatenate([
        result.q[:, :, :2].reshape(-1, 2),
        result.ee.reshape(-1, 2),
        result.payload_pose[:, :2],
        result.payload_pose_desired[:, :2],
    ])
    margin = max(max(abs(p["cm_offset"]) + _BASE_MARGIN, p["half_track"]) for p in params) + 0.1
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
