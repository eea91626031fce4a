"""Scenarios: everything that defines one simulation of the collective.

A :class:`Scenario` holds a *resolved* scenario dict, i.e. the complete description that the Rust
core returns from ``_core.resolve_scenario``: every key present, every value checked. Scenarios are
built from the paper's presets (:func:`paper_case1`, :func:`paper_case2`), from an N-agent
formation (:func:`formation`), from a partial dict (:meth:`Scenario.from_dict`) or from a TOML
file (:meth:`Scenario.from_toml`). The schema of the dict is documented in
:mod:`nhwmm._core` (see ``_core.pyi``); absent keys take the defaults of the preset named by the
``preset`` key (``"case1"`` when absent).

Examples
--------
>>> import nhwmm
>>> s = nhwmm.paper_case1().replace(duration=5.0, **{"payload.estimated_mass": 1.5})
>>> s.duration
5.0
"""

from __future__ import annotations

import copy
import math
import os
import re
import reprlib
import stat
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .errors import ConfigError, NonFiniteError, ParameterError, ScenarioError, ShapeError

__all__ = [
    "Scenario", "PRESETS", "MAX_TOML_BYTES", "MAX_NESTING", "paper_case1", "paper_case2",
    "paper_case2_adaptive",
    "formation", "EXAMPLES", "waypoint_turn", "turn_in_place", "circle", "formation_north",
    "PLANTS",
]

PRESETS = ("case1", "case2", "case2_adaptive", "formation")
"""Names accepted by :meth:`Scenario.from_preset`."""

MAX_TOML_BYTES = 16 * 1024 * 1024
"""Largest scenario file :meth:`Scenario.from_toml` reads, bytes (16 MiB)."""

MAX_NESTING = 64
"""Deepest nesting of tables and lists a scenario value may have (a scenario needs 4)."""


class Scenario:
    """A complete, validated simulation scenario.

    Parameters
    ----------
    config : Mapping
        A (possibly partial) scenario dict. It is resolved by the core: absent keys take the
        defaults of the preset named by ``config["preset"]`` (``"case1"`` when absent).

    Raises
    ------
    ConfigError
        Unknown key or wrong type; the message names the key (e.g. ``payload.mas``).
    ScenarioError
        Fewer than two agents, coincident grasps, an unreachable grasp.
    ParameterError
        A non-physical value (non-positive mass, time step ...).

    Notes
    -----
    The scenario stores the resolved dict, so derived defaults are frozen at construction: after
    ``replace(**{"payload.mass": 3.0})`` the estimated mass and the inertia keep their resolved
    values. To let the core derive them again, build a new scenario from a partial dict instead.
    """

    __slots__ = ("_config",)

    def __init__(self, config: Mapping[str, Any]) -> None:
        if not isinstance(config, Mapping):
            raise TypeError(f"a scenario is built from a mapping, got {type(config).__name__}")
        self._config: dict[str, Any] = _core.resolve_scenario(_plain(config))

    @classmethod
    def from_dict(cls, config: Mapping[str, Any]) -> Scenario:
        """Builds a scenario from a (partial) scenario dict.

        Parameters
        ----------
        config : Mapping
            Scenario keys; see the class documentation.

        Returns
        -------
        Scenario
        """
        return cls(config)

    @classmethod
    def from_preset(cls, name: str, n_agents: int = 2) -> Scenario:
        """One of the built-in scenarios.

        Parameters
        ----------
        name : {"case1", "case2", "case2_adaptive", "formation"}
            The paper's case study I or II (two agents), case II with the adaptive payload
            estimate on, or ``n_agents`` around a disc payload.
        n_agents : int, default 2
            Number of agents; used by ``"formation"`` only.

        Returns
        -------
        Scenario

        Raises
        ------
        ConfigError
            ``name`` is no preset name, ``n_agents`` is not an integer, or a formation of more
            than 10000 agents (refused before anything is built).
        ScenarioError
            ``n_agents`` < 2 (or too large to address).
        """
        if not isinstance(name, str):
            raise ConfigError(f"preset name: expected a string, got {type(name).__name__}")
        if isinstance(n_agents, bool) or not isinstance(n_agents, (int, np.integer)):
            raise ConfigError(f"n_agents: expected an integer, got {type(n_agents).__name__}")
        if not 0 <= n_agents < 2**32:
            raise ScenarioError(f"n_agents: a scenario needs at least 2 agents, got {n_agents}"
                                if n_agents < 2 else f"n_agents: {n_agents} agents is too many")
        return cls(_core.preset(name, int(n_agents)))

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Scenario:
        """Reads a scenario from a TOML file.

        The file holds the keys of a scenario dict at its top level, for example::

            preset = "case2"
            duration = 10.0

            [payload]
            estimated_mass = 1.2

            [[agents]]
            grasp = [0.0, 0.2]

        Parameters
        ----------
        path : str or os.PathLike
            The TOML file.

        Returns
        -------
        Scenario

        Raises
        ------
        ConfigError
            The file is not a regular file (a directory, a device such as ``/dev/zero``, a FIFO),
            is larger than :data:`MAX_TOML_BYTES` (16 MiB), is not UTF-8, is not valid TOML,
            nests deeper than :data:`MAX_NESTING`, or a key is unknown or has the wrong type.
            The message starts with the file name.
        ScenarioError, ParameterError
            As for the constructor; the message starts with the file name.
        OSError
            The file does not exist or cannot be read (permissions).
        """
        path = Path(path)
        data = _read_toml(path)
        try:
            return cls(data)
        except (ConfigError, ScenarioError, ParameterError, ShapeError, NonFiniteError) as e:
            raise type(e)(f"{path}: {e}") from e

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario dict (a deep copy; changing it does not change the scenario).

        Returns
        -------
        dict
        """
        return copy.deepcopy(self._config)

    def to_toml(self, path: str | os.PathLike[str] | None = None) -> str:
        """The resolved scenario as TOML text, which :meth:`from_toml` reads back to an equal
        scenario and a bitwise-identical run (floats are written by ``repr``, exactly).

        Parameters
        ----------
        path : path-like, optional
            Also write the text to this file.

        Returns
        -------
        str
        """
        config = self._config
        lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in config.items()
                 if not isinstance(v, dict) and not _is_table_list(v)]
        for k, v in config.items():
            if isinstance(v, dict):
                lines += ["", f"[{_toml_key(k)}]"]
                lines += [f"{_toml_key(kk)} = {_toml_value(vv)}" for kk, vv in v.items()]
        for k, v in config.items():
            if _is_table_list(v):
                for item in v:
                    lines += ["", f"[[{_toml_key(k)}]]"]
                    lines += [f"{_toml_key(kk)} = {_toml_value(vv)}" for kk, vv in item.items()]
        text = "\n".join(lines) + "\n"
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text

    def replace(self, changes: Mapping[str, Any] | None = None, /, **kwargs: Any) -> Scenario:
        """A copy with some values changed.

        Keys are dotted paths into the scenario dict; list entries are addressed by their index.
        Paths with dots are passed in a mapping or unpacked: ``replace({"agents.0.elbow": 1})``
        or ``replace(**{"payload.estimated_mass": 1.5}, duration=5.0)``.

        Parameters
        ----------
        changes : Mapping, optional
            ``{dotted path: new value}``.
        **kwargs
            More changes; top-level keys such as ``duration=5.0``.

        Returns
        -------
        Scenario
            The changed scenario, resolved and validated again.

        Raises
        ------
        ConfigError
            A path goes through a value that is not a table or list, or indexes past the end of a
            list; or the core rejects the changed dict (unknown key, wrong type).
        """
        if changes is not None and not isinstance(changes, Mapping):
            raise ConfigError(
                f"replace: expected a mapping of dotted paths, got {type(changes).__name__}"
            )
        all_changes = dict(changes or {})
        all_changes.update(kwargs)
        config = self.to_dict()
        for path, value in all_changes.items():
            if not isinstance(path, str):
                raise ConfigError(
                    f"config key {_short(path)}: a key is a dotted path string, got "
                    f"{type(path).__name__}"
                )
            _set_path(config, path, value)
        return Scenario(config)

    @property
    def name(self) -> str:
        """The scenario's name."""
        return str(self._config["name"])

    @property
    def n_agents(self) -> int:
        """Number of agents N."""
        return len(self._config["agents"])

    @property
    def dt(self) -> float:
        """Integration and control period, s."""
        return float(self._config["dt"])

    @property
    def duration(self) -> float:
        """Simulated time, s."""
        return float(self._config["duration"])

    @property
    def record_every(self) -> int:
        """Every how many steps a sample is recorded."""
        return int(self._config["record_every"])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self._config == other._config

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"Scenario(name={self.name!r}, n_agents={self.n_agents}, dt={self.dt!r}, "
            f"duration={self.duration!r})"
        )


PLANTS = ("analytic", "rapier")
"""The plants a scenario can run on (its ``plant`` key): the analytic closed chain the
controllers were derived from, and the multibody contact model on rapier (docs/rapier.md)."""


def _on_plant(s: Scenario, plant: str) -> Scenario:
    """``s`` on ``plant`` (the core checks the name: an unknown one is a ConfigError)."""
    return s if plant == "analytic" else s.replace(plant=plant)


def paper_case1(plant: str = "analytic") -> Scenario:
    """Case study I of the paper: two NH-WMMs carry a 2 kg, 0.4 m bar along
    ``[0.5 + 0.1 t, 0.25 sin(0.2 pi t)]`` with an exact payload model.

    Parameters
    ----------
    plant : {"analytic", "rapier"}
        The plant the scenario runs on (default: the analytic closed chain).

    Returns
    -------
    Scenario
    """
    return _on_plant(Scenario.from_preset("case1"), plant)


def paper_case2(plant: str = "analytic") -> Scenario:
    """Case study II of the paper: case I with the payload mass underestimated (1.5 kg for 2 kg).

    Parameters
    ----------
    plant : {"analytic", "rapier"}
        The plant the scenario runs on (default: the analytic closed chain).

    Returns
    -------
    Scenario
    """
    return _on_plant(Scenario.from_preset("case2"), plant)


def paper_case2_adaptive(plant: str = "analytic") -> Scenario:
    """Case study II with adaptation on: each agent starts from the wrong 1.5 kg and estimates the
    payload's mass and yaw inertia online from its own payload estimate
    (``control.adaptation = "desired_compensation"``, docs/control.md). The estimates are recorded
    as ``payload_mass_estimate`` and ``payload_inertia_estimate`` (T, N).

    Parameters
    ----------
    plant : {"analytic", "rapier"}
        The plant the scenario runs on (default: the analytic closed chain).

    Returns
    -------
    Scenario
    """
    return _on_plant(Scenario.from_preset("case2_adaptive"), plant)


def formation(n: int, plant: str = "analytic") -> Scenario:
    """``n`` agents spread evenly around a disc payload, following the paper's reference.

    Parameters
    ----------
    n : int
        Number of agents, at least 2.
    plant : {"analytic", "rapier"}
        The plant the scenario runs on (default: the analytic closed chain).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        ``n < 2``.
    """
    return _on_plant(Scenario.from_preset("formation", n), plant)


def waypoint_turn() -> Scenario:
    """Five agents carry an 8 kg disc along waypoints with a 90 degree turn
    (``(0.5, 0) -> (1.5, 0) -> (1.5, 1)``, 0.1 m/s and 0.1 m/s^2 at most), the payload's heading
    fixed: each base follows the path at its offset and turns its own heading through the corner.

    Returns
    -------
    Scenario
    """
    from . import trajectories

    return formation(5).replace(
        {"payload.mass": 8.0, "payload.estimated_mass": 8.0, "duration": 30.0,
         "reference": trajectories.waypoints([(0.5, 0.0), (1.5, 0.0), (1.5, 1.0)])},
        name="waypoint_turn")


def turn_in_place(angle: float = math.pi / 2, turn_time: float = 10.0) -> Scenario:
    """Four agents hold the payload in place and turn it by ``angle`` (rad) in ``turn_time``
    (s): the heading is sampled every 0.25 s from a quintic smooth step (at rest at both ends),
    the position fixed at (0.5, 0); each base drives on the circle of its offset about the
    payload's centre. The run lasts ``turn_time + 10`` s.

    Returns
    -------
    Scenario
    """
    from . import trajectories

    duration = turn_time + 10.0
    t = np.arange(0.0, duration + 0.25, 0.25)
    u = np.clip(t / turn_time, 0.0, 1.0)
    psi = angle * u**3 * (10.0 - 15.0 * u + 6.0 * u**2)
    ref = trajectories.samples(t, np.full_like(t, 0.5), np.zeros_like(t), psi)
    return formation(4).replace({"reference": ref, "duration": duration}, name="turn_in_place")


def circle(radius: float = 1.5, speed: float = 0.1) -> Scenario:
    """Three agents carry the payload once around a circle of ``radius`` (m) at ``speed``
    (m/s), starting at (0.5, 0) heading along +x, the payload's heading along the tangent: the
    formation turns with the circle (each agent 0.85 m from the centre, inside the radius, so
    no base path cusps).

    Returns
    -------
    Scenario
    """
    from . import trajectories

    ref = trajectories.arc(center=(0.5, radius), radius=radius, start_angle=-math.pi / 2,
                           speed=speed, heading="tangent")
    duration = math.ceil(2 * math.pi * radius / speed)
    return formation(3).replace({"reference": ref, "duration": float(duration)}, name="circle")


def formation_north() -> Scenario:
    """``formation(5)`` along the paper's reference turned north
    (``reference.velocity = [0, 0.1]``): what
    ``nhwmm run formation --agents 5 --set 'reference.velocity=[0,0.1]'`` runs. The derived base
    paths follow the new line, the bases heading north.

    Returns
    -------
    Scenario
    """
    return formation(5).replace({"reference.velocity": [0.0, 0.1]}, name="formation_north")


EXAMPLES = {"waypoint_turn": waypoint_turn, "turn_in_place": turn_in_place, "circle": circle,
            "formation_north": formation_north}
"""The scenarios of the README's "Scenarios of your own" by name (``python -m nhwmm.analysis
examples`` runs them and draws their figures)."""


def _is_table_list(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_string(k)


_TOML_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n",
                 "\f": "\\f", "\r": "\\r"}


def _toml_string(text: str) -> str:
    """``text`` as a TOML basic string: backslash, quote and control characters escaped (as
    TOML requires), every other character as is (``json.dumps`` would write characters beyond
    U+FFFF as surrogate pairs, which TOML refuses)."""
    return '"' + re.sub(
        r'[\\"\x00-\x1f\x7f]',
        lambda m: _TOML_ESCAPES.get(m.group(), f"\\u{ord(m.group()):04X}"),
        text,
    ) + '"'


def _toml_value(v: Any) -> str:
    """One TOML value (tables nested in a table are written inline)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        if not v:
            return "{}"
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise ConfigError(f"to_toml: a value of type {type(v).__name__} has no TOML form")


def _read_toml(path: Path) -> dict[str, Any]:
    """The table of the TOML file ``path``: only a regular file up to :data:`MAX_TOML_BYTES`,
    UTF-8, at most :data:`MAX_NESTING` deep; any other ConfigError names the file."""
    try:
        with open(path, "rb", opener=_open_nonblocking) as f:
            info = os.fstat(f.fileno())
            if not stat.S_ISREG(info.st_mode):
                raise ConfigError(f"{path}: not a regular file (a scenario is a TOML file)")
            if info.st_size > MAX_TOML_BYTES:
                raise ConfigError(f"{path}: {info.st_size} bytes, larger than the "
                                  f"{MAX_TOML_BYTES} bytes a scenario file may have")
            raw = f.read(MAX_TOML_BYTES + 1)
    except IsADirectoryError:
        raise ConfigError(f"{path}: not a regular file (a scenario is a TOML file)") from None
    if len(raw) > MAX_TOML_BYTES:
        raise ConfigError(f"{path}: larger than the {MAX_TOML_BYTES} bytes a scenario file "
                          "may have")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not UTF-8 text (byte {e.start}: {e.reason})") from None
    if _deepest_key(text) > MAX_NESTING:
        raise ConfigError(f"{path}: nested more than {MAX_NESTING} levels deep")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: invalid TOML: {e}") from e
    except RecursionError:
        raise ConfigError(f"{path}: nested more than {MAX_NESTING} levels deep") from None
    try:
        return _plain(data)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None


_KEY_PART = r"""(?:[A-Za-z0-9_-]++|"(?:[^"\\\n]++|\\.)*+"|'[^'\n]*+')"""
_TOML_TOKENS = re.compile(
    # a dotted key or header (outside strings and comments a dotted run is a key, or in a
    # value a number or a date, with one dot), then the strings and comments to step over
    r"(?P<dotted>(?<![A-Za-z0-9_-])" + _KEY_PART + r"(?:[ \t]*+\.[ \t]*+" + _KEY_PART + r")++)"
    + r'''|"""(?:[^"\\]++|\\.|"(?!""))*+(?:"""(?:""?)?)?'''
    + r"""|'''(?:[^']++|'(?!''))*+(?:'''(?:''?)?)?"""
    + r'''|"(?:[^"\\\n]++|\\.)*+"?'''
    + r"""|'[^'\n]*+'?"""
    + r"|#[^\n]*+",
    re.DOTALL,
)
_KEY_PARTS = re.compile(_KEY_PART)


def _deepest_key(text: str) -> int:
    """The most parts of a dotted key or table header of the TOML ``text``, found in one
    linear pass before parsing (``tomllib`` takes time quadratic in a key's parts: a 200 KB
    key of 100,000 parts ran for minutes). Dots inside strings, comments and quoted key parts
    do not count."""
    deepest = 1
    for m in _TOML_TOKENS.finditer(text):
        dotted = m.group("dotted")
        if dotted is not None and dotted.count(".") >= deepest:
            deepest = max(deepest, len(_KEY_PARTS.findall(dotted)))
    return deepest


def _open_nonblocking(file: str, flags: int) -> int:
    """``os.open`` that does not block on a FIFO without a writer (it is refused after)."""
    return os.open(file, flags | getattr(os, "O_NONBLOCK", 0))


def _plain(value: Any, where: str = "", depth: int = 0) -> Any:
    """A deep copy of ``value`` with mappings as dicts, tuples and arrays as lists and numpy
    scalars as Python numbers (what the core reads).

    Raises ConfigError naming the key path (``where``) for nesting deeper than
    :data:`MAX_NESTING` and for integers beyond the range of a float."""
    if depth > MAX_NESTING:
        shown = _cut(where)
        raise ConfigError(f"config key `{shown}`: nested more than {MAX_NESTING} levels deep")
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), where, depth)
    if isinstance(value, np.generic):
        return _plain(_python_scalar(value), where, depth)
    if isinstance(value, Mapping):
        return {_utf8(str(k), f"{where}.{k}" if where else str(k)):
                _plain(v, f"{where}.{k}" if where else str(k), depth + 1)
                for k, v in value.items()}
    if isinstance(value, str):
        return _utf8(value, where)
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]", depth + 1) for i, v in enumerate(value)]
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            float(value)
        except OverflowError:
            raise ConfigError(
                f"config key `{where}`: the integer {_short(value)} is beyond the range of a "
                "float"
            ) from None
    return value


def _utf8(text: str, where: str) -> str:
    """``text`` if it is Unicode text (no lone surrogate, which has no UTF-8 form and no TOML
    one); else ConfigError naming the key path ``where``."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as e:
        shown = where.encode("utf-8", "backslashreplace").decode("utf-8")
        raise ConfigError(
            f"config key `{_cut(shown)}`: not Unicode text (a lone surrogate "
            f"U+{ord(text[e.start]):04X} at character {e.start})"
        ) from None
    return text


def _python_scalar(value: np.generic) -> Any:
    """The Python number (or bool, str) of a numpy scalar; ``np.longdouble`` becomes a float
    (infinite beyond the float range, which the core then refuses)."""
    out = value.item()
    if not isinstance(out, np.generic):
        return out
    if isinstance(value, np.floating):
        with np.errstate(over="ignore"):
            return float(value)
    if isinstance(value, np.complexfloating):
        with np.errstate(over="ignore"):
            return complex(value)
    return str(value)


def _short(value: Any, width: int = 40) -> str:
    """``repr(value)`` cut to ``width`` characters (a 400-digit integer, a huge list ...)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"{'-' if value < 0 else ''}<{len(str(abs(value)))}-digit integer>"
    text = reprlib.repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def _cut(text: str, width: int = 60) -> str:
    """``text`` cut to ``width`` characters with "..." (a key path in a message)."""
    return text if len(text) <= width else text[: width - 3] + "..."


def _set_path(
    config: dict[str, Any], path: str, value: Any, label: str | None = None
) -> None:
    """Sets ``config[a][b][...] = value`` for the dotted ``path`` ``"a.b...."``: the one
    dotted-path helper (``Scenario.replace`` and the command line's ``--set``).

    Missing tables on the way are created (the core then judges their keys); integers address
    list entries. Errors are ConfigErrors starting with ``label`` (default: "config key
    `<path so far>`").
    """
    parts = path.split(".")

    def name(where: str) -> str:
        return label if label is not None else f"config key `{where}`"

    if not all(parts):
        raise ConfigError(f"{name(_cut(path))}: empty path component")
    if len(parts) > MAX_NESTING:
        # before the walk below, which joins the path so far at every level
        raise ConfigError(f"{name(_cut(path))}: nested more than {MAX_NESTING} levels deep "
                          f"({len(parts)} dotted parts)")
    node: Any = config
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            try:
                index = int(part)
            except ValueError:
                raise ConfigError(f"{name(where)}: `{part}` is not a list index") from None
            if not -len(node) <= index < len(node):
                raise ConfigError(
                    f"{name(where)}: index {index} out of range (the list has "
                    f"{len(node)} entries)"
                )
            if last:
                node[index] = _plain(value, where)
            else:
                node = node[index]
        elif isinstance(node, dict):
            if last:
                node[part] = _plain(value, where)
            else:
                node = node.setdefault(part, {})
        else:
            parent = ".".join(parts[:depth])
            raise ConfigError(
                f"{name(where)}: `{parent}` is set to a value (a {type(node).__name__}), not a "
                "table or list"
            )
