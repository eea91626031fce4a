"""An animated top view of a run of the collective, written as a GIF or an MP4, or shown inline in
Jupyter (:func:`to_jshtml`, :func:`show`).

The drawing uses only recorded signals (base poses ``q``, arm joints ``shoulder`` / ``elbow`` /
``ee``, the payload pose) and the agents' dimensions from ``meta["agent_params"]``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, writers
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from numpy.typing import NDArray

from .obstacles import _outline, draw_obstacles, move_obstacles, obstacles_of
from .results import Result

__all__ = ["animate", "to_jshtml", "show", "mp4_available", "MAX_FRAMES", "DETAILED_AGENTS"]

#: Default upper bound on the number of frames of a GIF.
MAX_FRAMES = 150

#: Up to this many agents, wheels and joint markers are drawn.
DETAILED_AGENTS = 32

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
    """Writes an animated GIF (or, for a ``.mp4`` path, an MP4 video) of the collective seen
    from above.

    Each base is drawn as a rectangle of length ``2 (|cm_offset| + 0.05)`` and width
    ``2 half_track`` centred on its centre of mass, with its wheels at the axle (``cm_offset``
    behind the centre of mass); each arm as the polyline shoulder - elbow - end-effector; the
    payload as the polygon through its grasp points (a bar for two agents); plus the payload's
    desired path, its path so far, and the time. Above :data:`DETAILED_AGENTS` agents the wheels
    and joint markers are left out and lines get thinner, so that 256 agents stay readable; all
    agents are drawn as a few collections, so a frame costs about the same at any N.

    Parameters
    ----------
    result : Result
        A run of the collective.
    path : str or os.PathLike
        The file to write: ``.mp4`` needs ffmpeg (:func:`mp4_available`); anything else is a GIF.
    fps : int, default 20
        Frames per second.
    stride : int, optional
        Use every ``stride``-th recorded sample (the last sample is always shown). Default: the
        smallest stride giving at most ``max_frames`` frames.
    dpi : int, default 72
        Resolution of the frames.
    max_frames : int, default 150
        Frame budget used to choose the default ``stride``: at most this many frames, the
        last sample included (at least 2).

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
    RuntimeError
        An ``.mp4`` path without ffmpeg.
    """
    out = Path(path)
    mp4 = out.suffix.lower() == ".mp4"
    if mp4 and not mp4_available():
        raise RuntimeError("writing an MP4 needs ffmpeg (not found); write a .gif instead")
    fig, draw, frames = _scene(result, stride, max_frames, fps, dpi)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        if mp4:
            writer = FFMpegWriter(fps=fps)
            with writer.saving(fig, out, dpi):
                for k in frames:
                    draw(k)
                    writer.grab_frame()
        else:
            images = list(_blitted_frames(fig, draw, frames))
            images[0].save(out, format="GIF", save_all=True, append_images=images[1:],
                           duration=round(1000 / fps), loop=0)
    finally:
        plt.close(fig)
    return out


def _blitted_frames(fig: Figure, draw: Callable[[int], None], frames: list[int]) -> Any:
    """PIL images of the frames: the static background (axes, ticks, desired path, legend) is
    rendered once, each frame then redraws only the moving artists over it; each frame gets its
    own 256-colour palette (fast octree quantization)."""
    from PIL import Image

    canvas: Any = fig.canvas  # an Agg canvas: it can copy and restore regions
    axes = [ax for top in fig.axes for ax in (top, *top.child_axes)]
    moving = [(ax, a) for ax in axes
              for a in (*ax.collections, *ax.patches, *ax.lines, *ax.texts) if a.get_animated()]
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    for k in frames:
        draw(k)
        canvas.restore_region(background)
        for ax, artist in moving:
            ax.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        yield Image.fromarray(rgba[:, :, :3].copy()).quantize(256, method=Image.Quantize.FASTOCTREE)


def mp4_available() -> bool:
    """Whether matplotlib finds ffmpeg, needed to write ``.mp4`` animations."""
    return bool(writers.is_available("ffmpeg"))


def to_jshtml(
    result: Result, fps: int = 10, stride: int | None = None, dpi: int = 60,
    max_frames: int = 60,
) -> str:
    """The animation as an HTML page fragment with a JavaScript player (matplotlib's
    ``to_jshtml``), e.g. for ``IPython.display.HTML`` in a notebook (:func:`show` does that).

    Parameters are those of :func:`animate`; fewer frames and a lower resolution by default, as
    the frames are embedded in the page as PNG images.

    Returns
    -------
    str
    """
    fig, draw, frames = _scene(result, stride, max_frames, fps, dpi)
    try:
        anim = FuncAnimation(fig, draw, frames=frames, interval=1000 / fps, blit=False)
        return str(anim.to_jshtml(fps=fps, default_mode="once"))
    finally:
        plt.close(fig)


def show(result: Result, **kwargs: Any) -> Any:
    """The animation inline in Jupyter: ``IPython.display.HTML(to_jshtml(result, **kwargs))``."""
    from IPython.display import HTML

    return HTML(to_jshtml(result, **kwargs))


def _scene(
    result: Result, stride: int | None, max_frames: int, fps: int, dpi: float = 72
) -> tuple[Figure, Callable[[int], None], list[int]]:
    """The figure, a function drawing sample ``k`` into it, and the samples to draw."""
    if not result.is_collective:
        raise TypeError("animate needs a run of the collective")
    n_samples = result.n_samples
    if n_samples == 0:
        raise ValueError("the result has no samples to animate")
    if stride is None:
        if max_frames < 2:
            raise ValueError(f"max_frames must be at least 2 (the first and last sample), "
                             f"got {max_frames}")
        # the strided samples plus the last one make at most max_frames frames
        stride = max(1, math.ceil((n_samples - 1) / (max_frames - 1)))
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
    detailed = n <= DETAILED_AGENTS
    half_length = np.array([abs(p["cm_offset"]) + _BASE_MARGIN for p in params])
    half_track = np.array([p["half_track"] for p in params])
    cm_offset = np.array([p["cm_offset"] for p in params])
    wheel_radius = np.array([p["wheel_radius"] for p in params])
    joints = np.stack([result.shoulder, result.elbow, result.ee], axis=2)  # (T, N, 3, 2)

    fig, ax = plt.subplots(figsize=(6.0, 4.5) if detailed else (7.0, 6.0), layout="constrained",
                           dpi=dpi)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title(result.name if detailed else f"{result.name} ({n} agents)")
    _set_limits(ax, result, params)

    obstacles = obstacles_of(result)
    obstacle_patches = draw_obstacles(ax, obstacles, float(result.t[frames[0]]))
    desired = result.payload_pose_desired
    ax.plot(desired[:, 0], desired[:, 1], "k--", lw=1, label="payload desired")
    (trace,) = ax.plot([], [], "C3", lw=1, label="payload actual")
    payload = Polygon(np.zeros((len(order), 2)), closed=True, fill=n > 2, fc="C3", ec="C3",
                      alpha=0.6 if detailed else 0.2, lw=4 if n == 2 else 1.5, zorder=4)
    ax.add_patch(payload)
    moving = [trace]
    if not detailed:
        # the payload's path is small beside a large collective: magnified in an inset
        zoom = ax.inset_axes((0.3, 0.3, 0.4, 0.4))
        zoom.plot(desired[:, 0], desired[:, 1], "k--", lw=1)
        (zoom_trace,) = zoom.plot([], [], "C3", lw=1.2)
        path = np.concatenate([desired[:, :2], pose[:, :2]])
        lo, hi = path.min(axis=0), path.max(axis=0)
        pad = 0.1 * max(hi[0] - lo[0], hi[1] - lo[1], 1e-3)
        zoom.set_xlim(lo[0] - pad, hi[0] + pad)
        zoom.set_ylim(lo[1] - pad, hi[1] + pad)
        zoom.set_aspect("equal", adjustable="box")
        zoom.set_title("payload centre, magnified", fontsize="x-small")
        zoom.tick_params(labelsize="xx-small")
        zoom.grid(True, alpha=0.3)
        # the inset covers the centre, where the main axes would draw the (tiny) path
        moving = [zoom_trace]
    colors = [f"C{i % 10}" for i in range(n)]
    bodies = PolyCollection([], closed=True, facecolors=colors, edgecolors="k", alpha=0.5,
                            linewidths=1.0 if detailed else 0.3, zorder=2)
    ax.add_collection(bodies)
    wheels = PolyCollection([], closed=True, facecolors="0.15", edgecolors="none", zorder=3)
    if detailed:
        ax.add_collection(wheels)
    arms = LineCollection([], colors="0.2", linewidths=2.0 if detailed else 0.6, zorder=5)
    ax.add_collection(arms)
    hands = ax.scatter(joints[0, :, 2, 0], joints[0, :, 2, 1], s=9 if detailed else 2,
                       color="0.2", zorder=6)
    clock = ax.text(0.02, 0.96, "", transform=ax.transAxes, va="top")
    ax.legend(loc="lower right", fontsize="small")

    def draw(k: int) -> None:
        phi = q[k, :, 2]
        heading = np.stack([np.cos(phi), np.sin(phi)], axis=1)
        cm = q[k, :, :2]
        bodies.set_verts(cast(Any, _rectangles(cm, heading, half_length, half_track)))
        if detailed:
            axle = cm - cm_offset[:, None] * heading
            lateral = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
            centres = np.concatenate([axle + half_track[:, None] * lateral,
                                      axle - half_track[:, None] * lateral])
            wheels.set_verts(cast(Any, _rectangles(centres, np.concatenate([heading, heading]),
                                         np.tile(wheel_radius, 2),
                                         np.full(2 * n, _WHEEL_WIDTH / 2))))
        arms.set_segments(joints[k])
        hands.set_offsets(joints[k, :, 2])
        x, y, psi = pose[k]
        c, s = math.cos(psi), math.sin(psi)
        corners = grasps[order] @ np.array([[c, s], [-s, c]]) + np.array([x, y])
        payload.set_xy(corners)
        for line in moving:
            line.set_data(pose[: k + 1, 0], pose[: k + 1, 1])
        clock.set_text(f"t = {result.t[k]:.2f} s")
        move_obstacles(obstacle_patches, obstacles, float(result.t[k]))

    for artist in (trace, *moving, payload, bodies, wheels, arms, hands, clock,
                   *obstacle_patches):
        artist.set_animated(True)
    draw(frames[0])
    # the layout is computed once; every frame then costs one draw
    fig.canvas.draw()
    fig.set_layout_engine("none")
    return fig, draw, frames


def _rectangles(
    centre: NDArray[np.float64], heading: NDArray[np.float64], half_length: NDArray[np.float64],
    half_width: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Corners (K, 4, 2) of K rectangles, each with its long axis along its unit ``heading``."""
    lateral = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
    a = half_length[:, None] * heading
    b = half_width[:, None] * lateral
    return np.stack([centre + a + b, centre - a + b, centre - a - b, centre + a - b], axis=1)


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
    # obstacles (where they are at the start and the end), as far as 3 m beyond the rest
    near = obstacles_of(result)
    if near and len(result.t):
        outline = np.concatenate([_outline(o, float(t)) for o in near
                                  for t in (result.t[0], result.t[-1])])
        lo = np.maximum(np.minimum(lo, outline.min(axis=0) - 0.05), lo - 3.0)
        hi = np.minimum(np.maximum(hi, outline.max(axis=0) + 0.05), hi + 3.0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
