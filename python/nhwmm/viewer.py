"""A run in the Rerun viewer (https://rerun.io): the collective seen from above, plus its time
series, logged from a finished :class:`~nhwmm.results.Result` (needs ``pip install
nhwmm[viewer]``).

Entities (all on the timeline ``t``, seconds of simulated time):

- ``world/payload/outline`` (LineStrips2D): the polygon through the grasp points (a bar for two
  agents); ``world/payload/center`` (Points2D) its centre of mass; ``world/payload/desired_path``
  (static LineStrips2D) the desired path of the centre;
- ``world/agents/bases`` (Points2D, one per agent, labelled ``robot i+1`` up to 16 agents): the
  base centres of mass; ``world/agents/arms`` (LineStrips2D) shoulder - elbow - end effector;
  ``world/agents/grasp_forces`` (Arrows2D) at the end effectors, ``FORCE_SCALE`` m per N;
  ``world/agents/desired_paths`` (static LineStrips2D) every end effector's desired path;
- ``series/payload_error`` (m), ``series/ee_error`` (m, one series per agent),
  ``series/internal_force`` and ``series/internal_force_desired`` (N, one series per member)
  (Scalars).

A single-WMM result has ``world/agents/...`` and ``series/ee_error`` only (no payload).
The data are sent as columns (``rerun.send_columns``) of numpy arrays.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .animation import _polygon_order
from .results import Result

__all__ = ["FORCE_SCALE", "view"]

FORCE_SCALE = 0.01
"""Length of a grasp-force arrow per newton, m/N."""

_LABELLED = 16
"""Up to this many agents, bases carry a label."""


def check_save_path(save: str | os.PathLike[str], key: str) -> Path:
    """Checks, before a run, that the ``.rrd`` file ``save`` can be written: not a folder nor a
    device, in an existing folder where a file can be made, and writable if it exists. A
    :class:`~nhwmm.errors.ConfigError` naming ``key`` (``viewer``, ``--rrd``, ``--save``)
    otherwise. Needs no rerun-sdk; nothing is created."""
    from .errors import ConfigError
    import tempfile

    path = Path(save)
    try:
        if path.is_dir():
            raise IsADirectoryError(f"{path} is a folder; give the .rrd file to write")
        if path.exists() and not path.is_file():
            raise OSError(f"{path} is not a regular file")
        if path.exists() and not os.access(path, os.W_OK):
            raise PermissionError(f"{path} is not writable")
        folder = path.absolute().parent
        if not folder.is_dir():
            raise FileNotFoundError(f"no folder {folder}")
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        raise ConfigError(f"{key} {save}: cannot write there ({e.strerror or e})") from None
    return path


def _rerun() -> Any:
    try:
        import rerun as rr
    except ImportError:
        raise ImportError("the viewer needs rerun-sdk: pip install 'nhwmm[viewer]'") from None
    return rr


def view(
    result: Result,
    save: str | os.PathLike[str] | None = None,
    spawn: bool | None = None,
    application_id: str = "nhwmm",
) -> Path | None:
    """Logs a result to the Rerun viewer, or saves it as an ``.rrd`` file.

    Parameters
    ----------
    result : Result
    save : str or os.PathLike, optional
        Write the recording to this ``.rrd`` file (open it with ``rerun FILE``).
    spawn : bool, optional
        Start a Rerun viewer and stream to it. Default: when ``save`` is not given.
    application_id : str, default "nhwmm"

    Returns
    -------
    pathlib.Path or None
        The ``.rrd`` file written, if ``save``.

    Raises
    ------
    ImportError
        rerun-sdk is not installed.
    """
    rr = _rerun()
    rec = rr.RecordingStream(application_id)
    path = None
    if save is not None:
        path = Path(save)
        rec.save(path)
    if spawn or (spawn is None and save is None):
        rec.spawn()
    _log(rr, rec, result)
    rec.flush()
    if path is not None:
        rec.disconnect()
    return path


def _log_obstacles(rr: Any, rec: Any, result: Result, send: Any) -> None:
    """The obstacles (fixed ones static, moving ones as outlines over time) and the bases'
    clearances, for a run with obstacles or avoidance."""
    from .obstacles import _outline, obstacles_of

    t = np.asarray(result.t, dtype=np.float64)
    for k, o in enumerate(obstacles_of(result)):
        entity = f"world/obstacles/{k}"
        if np.any(np.asarray(o.get("velocity", (0.0, 0.0)), dtype=float) != 0.0):
            strips = np.stack([np.vstack([p, p[:1]]) for p in (_outline(o, ti) for ti in t)])
            send(entity, rr.LineStrips2D.columns(strips=strips).partition([1] * len(t)))
        else:
            p = _outline(o, 0.0)
            rec.log(entity, rr.LineStrips2D([np.vstack([p, p[:1]])], radii=0.006), static=True)
    if "clearance_obstacle" not in result.signal_names:
        return
    n = result.n_agents
    for name in ("clearance_obstacle", "clearance_agents"):
        data = np.asarray(result[name]).reshape(len(t), n)
        data = np.where(np.isfinite(data), data, np.nan)
        send(f"series/{name}",
             rr.Scalars.columns(scalars=data.reshape(-1)).partition([n] * len(t)))


def _log(rr: Any, rec: Any, result: Result) -> None:
    t = np.asarray(result.t, dtype=np.float64)
    n_t, n = t.shape[0], result.n_agents
    if n_t == 0:
        return
    times = [rr.TimeColumn("t", duration=t)]

    def agents(name: str) -> np.ndarray:
        data = np.asarray(result[name])
        return data.reshape(n_t, n, -1) if result.is_collective else data.reshape(n_t, 1, -1)

    def send(entity: str, columns: Any) -> None:
        rr.send_columns(entity, indexes=times, columns=columns, recording=rec)

    per_agent = [n] * n_t
    q = agents("q")
    bases = q[:, :, :2]
    labels = [f"robot {i + 1}" for i in range(n)] if n <= _LABELLED else None
    send("world/agents/bases", rr.Points2D.columns(
        positions=bases.reshape(-1, 2),
        labels=None if labels is None else labels * n_t).partition(per_agent))
    if "shoulder" in result.signals:
        arms = np.stack([agents("shoulder"), agents("elbow"), agents("ee")], axis=2)
        send("world/agents/arms",
             rr.LineStrips2D.columns(strips=arms.reshape(-1, 3, 2)).partition(per_agent))
    ee = agents("ee")
    desired = agents("ee_desired")
    rec.log("world/agents/desired_paths",
            rr.LineStrips2D([desired[:, i] for i in range(n)], radii=0.003), static=True)
    ee_err = np.stack([result.ee_error(i) for i in range(n)], axis=1)  # (T, N), the result's own
    send("series/ee_error", rr.Scalars.columns(scalars=ee_err.reshape(-1)).partition(per_agent))
    if not result.is_collective:
        return
    force = agents("grasp_force")
    send("world/agents/grasp_forces", rr.Arrows2D.columns(
        origins=ee.reshape(-1, 2), vectors=(FORCE_SCALE * force).reshape(-1, 2)
    ).partition(per_agent))
    pose = np.asarray(result.payload_pose)
    grasps = np.asarray(result.meta["grasps"], dtype=np.float64).reshape(-1, 2)
    order = _polygon_order(grasps)
    ring = grasps[np.append(order, order[0])] if n > 2 else grasps
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (T, 2, 2)
    outline = pose[:, None, :2] + np.einsum("tij,kj->tki", rot, ring)
    send("world/payload/outline",
         rr.LineStrips2D.columns(strips=outline).partition([1] * n_t))
    send("world/payload/center",
         rr.Points2D.columns(positions=pose[:, :2]).partition([1] * n_t))
    rec.log("world/payload/desired_path",
            rr.LineStrips2D([np.asarray(result.payload_pose_desired)[:, :2]], radii=0.004),
            static=True)
    send("series/payload_error", rr.Scalars.columns(scalars=result.payload_error()))
    _log_obstacles(rr, rec, result, send)
    for name in ("internal_force", "internal_force_desired"):
        data = np.asarray(result[name]).reshape(n_t, -1)
        m = data.shape[1]
        if m:
            send(f"series/{name}",
                 rr.Scalars.columns(scalars=data.reshape(-1)).partition([m] * n_t))
