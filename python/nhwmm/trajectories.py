"""Builders of the ``reference`` table of a scenario: the payload's trajectory.

Each function returns the dict for the scenario key ``reference`` (kinds and keys in
``docs/scenarios.md``, "Payload trajectories"); the core reads and checks it and evaluates the
trajectory (``nhwmm._core.evaluate_reference(config, t)``). Nothing here computes a path::

    scenario = nhwmm.Scenario.from_preset("case1").replace(
        reference=nhwmm.trajectories.arc(center=(0.5, 0.25), radius=0.25, speed=0.05))
"""

from __future__ import annotations

import csv
import os
import stat
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import ConfigError

__all__ = ["arc", "line_sine", "samples", "waypoints"]

Heading = float | str


def _floats(value: Any, name: str, what: str) -> np.ndarray:
    """``value`` as a float array; ConfigError naming ``reference.<name>`` if it is not
    numbers (``what`` says what was expected)."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:
        raise ConfigError(f"reference.{name}: expected {what}, got {_shown(value)} ({e})") \
            from None


def _number(value: Any, name: str) -> float:
    """``float(value)``; ConfigError naming ``reference.<name>`` if it is not a number."""
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"reference.{name}: expected a number, got {_shown(value)}") \
            from None


def _shown(value: Any) -> str:
    import reprlib

    return reprlib.repr(value)


def _pair(value: ArrayLike, name: str) -> list[float]:
    a = _floats(value, name, "2 numbers")
    if a.shape != (2,):
        raise ConfigError(f"reference.{name}: expected 2 numbers, got shape {a.shape}")
    return [float(a[0]), float(a[1])]


def _heading(table: dict[str, Any], heading: Heading, heading_rate: float | None,
             heading_offset: float | None) -> dict[str, Any]:
    table["heading"] = heading if isinstance(heading, str) else _number(heading, "heading")
    if heading_rate is not None:
        table["heading_rate"] = _number(heading_rate, "heading_rate")
    if heading_offset is not None:
        table["heading_offset"] = _number(heading_offset, "heading_offset")
    return table


def line_sine(origin: ArrayLike = (0.5, 0.0), velocity: ArrayLike = (0.1, 0.0),
              amplitude: ArrayLike = (0.0, 0.25), omega: float = 0.2 * np.pi,
              phase: float | ArrayLike = 0.0, *, heading: Heading = 0.0,
              heading_rate: float | None = None,
              heading_offset: float | None = None) -> dict[str, Any]:
    """``origin + velocity t + amplitude sin(omega t + phase)`` (m, m/s, m, rad/s, rad); ``phase``
    one number or ``[p_x, p_y]``. The defaults are the paper's reference. ``heading`` is a
    number (rad, with ``heading_rate`` rad/s) or ``"tangent"`` (with ``heading_offset`` rad)."""
    ph = _floats(phase, "phase", "a number or 2 numbers")
    table: dict[str, Any] = {
        "kind": "line_sine",
        "origin": _pair(origin, "origin"),
        "velocity": _pair(velocity, "velocity"),
        "amplitude": _pair(amplitude, "amplitude"),
        "omega": _number(omega, "omega"),
        "phase": float(ph) if ph.ndim == 0 else _pair(ph, "phase"),
    }
    return _heading(table, heading, heading_rate, heading_offset)


def arc(center: ArrayLike, radius: float, *, start_angle: float = 0.0,
        angular_speed: float | None = None, speed: float | None = None,
        heading: Heading = 0.0, heading_rate: float | None = None,
        heading_offset: float | None = None) -> dict[str, Any]:
    """The circle ``center + radius (cos theta, sin theta)``, ``theta = start_angle +
    angular_speed t`` (m, m, rad, rad/s); give ``angular_speed`` or ``speed`` (m/s), not both
    (the core refuses both)."""
    table: dict[str, Any] = {"kind": "arc", "center": _pair(center, "center"),
                             "radius": _number(radius, "radius"),
                             "start_angle": _number(start_angle, "start_angle")}
    if angular_speed is not None:
        table["angular_speed"] = _number(angular_speed, "angular_speed")
    if speed is not None:
        table["speed"] = _number(speed, "speed")
    return _heading(table, heading, heading_rate, heading_offset)


def waypoints(points: ArrayLike, speed: float = 0.1, accel: float = 0.1, *,
              heading: Heading = 0.0, heading_rate: float | None = None,
              heading_offset: float | None = None) -> dict[str, Any]:
    """A C2 path through ``points`` ((n, 2), m), at rest at the first and the last, with
    ``|v| <= speed`` (m/s) and ``|a| <= accel`` (m/s^2)."""
    p = _floats(points, "points", "an (n, 2) array of [x, y]")
    if p.ndim != 2 or p.shape[1] != 2:
        raise ConfigError(f"reference.points: expected an (n, 2) array of [x, y], got shape "
                          f"{p.shape}")
    table: dict[str, Any] = {"kind": "waypoints", "points": p.tolist(), "speed": _number(speed, "speed"),
                             "accel": _number(accel, "accel")}
    return _heading(table, heading, heading_rate, heading_offset)


def _column(values: ArrayLike, name: str) -> list[float]:
    a = _floats(values, name, "a 1-D array of numbers")
    if a.ndim != 1:
        raise ConfigError(f"reference.{name}: expected a 1-D array, got shape {a.shape}")
    return [float(v) for v in a]


def samples(t: ArrayLike | str | os.PathLike[str], x: ArrayLike | None = None,
            y: ArrayLike | None = None, psi: ArrayLike | None = None, *,
            heading: Heading | None = None, heading_rate: float | None = None,
            heading_offset: float | None = None) -> dict[str, Any]:
    """A sampled path: times ``t`` (s), positions ``x``, ``y`` (m) and optionally headings
    ``psi`` (rad) as 1-D arrays, interpolated by natural cubic splines in the core; or ``t`` a
    CSV file path with a header row naming the columns ``t, x, y`` and optionally ``psi``.
    Without ``psi`` the heading is ``heading`` (default 0) as for the other kinds."""
    if isinstance(t, (str, os.PathLike)):
        if x is not None or y is not None or psi is not None:
            raise ConfigError("samples: give either a CSV path or the arrays t, x, y")
        columns = _read_csv(os.fspath(t))
        t, x, y, psi = columns["t"], columns["x"], columns["y"], columns.get("psi")
    if x is None or y is None:
        raise ConfigError("samples: t, x and y are required")
    table: dict[str, Any] = {"kind": "samples", "t": _column(t, "t"), "x": _column(x, "x"),
                             "y": _column(y, "y")}
    if psi is not None:
        table["psi"] = _column(psi, "psi")
        if heading is not None or heading_rate is not None or heading_offset is not None:
            raise ConfigError("samples: the heading is sampled (psi); do not give heading too")
        return table
    return _heading(table, 0.0 if heading is None else heading, heading_rate, heading_offset)


def _read_csv(path: str) -> dict[str, list[float]]:
    from .scenarios import _open_nonblocking

    try:
        # opened without blocking (a FIFO without a writer would wait forever), then only a
        # regular file is read, as for scenario files
        with open(path, newline="", encoding="utf-8", opener=_open_nonblocking) as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise ConfigError(f"{path}: not a regular file (the samples are a CSV file)")
            rows = list(csv.reader(f))
    except IsADirectoryError:
        raise ConfigError(f"{path}: not a regular file (the samples are a CSV file)") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot read the samples: {e}") from None
    except csv.Error as e:
        # a field over the csv module's limit (128 KiB), a NUL byte ...
        raise ConfigError(f"{path}: not a CSV file of samples: {e}") from None
    if not rows:
        raise ConfigError(f"{path}: empty (expected a header t, x, y[, psi] and rows)")
    names = [c.strip() for c in rows[0]]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"{path}: the header names the column {', '.join(twice)} more than "
                          "once")
    missing = {"t", "x", "y"} - set(names)
    unknown = set(names) - {"t", "x", "y", "psi"}
    if missing or unknown:
        raise ConfigError(f"{path}: the header must name the columns t, x, y and optionally psi "
                          f"(got {', '.join(names)})")
    out: dict[str, list[float]] = {n: [] for n in names}
    for line, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(names):
            raise ConfigError(f"{path}:{line}: expected {len(names)} values, got {len(row)}")
        for n, c in zip(names, row):
            try:
                out[n].append(float(c))
            except ValueError:
                raise ConfigError(f"{path}:{line}: column {n}: not a number: {c!r}") from None
    return out
