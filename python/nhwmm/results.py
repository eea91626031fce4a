"""Results of a run: the recorded signals, the run's metadata, and statistics over them.

Every physical quantity comes from the Rust core; this module only computes statistics over the
recorded arrays (errors, RMS, maxima) and stores or exports them.
"""

from __future__ import annotations

import json
import operator
import os
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .errors import ConfigError

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Result"]

_META_KEY = "__meta__"
_NDARRAY_TAG = "__ndarray__"

#: Times (s) at which :meth:`Result.metrics` reports the payload error (the paper's claims:
#: the initial deviation decreases within 2 s, every trajectory converges within 4 s).
CHECKPOINTS = (2.0, 4.0)
#: Start (s) of the window over which :meth:`Result.metrics` reports RMS and maximum errors.
SETTLED_FROM = 4.0
#: Fraction of the run (at its end) over which the settled internal force error is averaged.
SETTLED_FRACTION = 0.25


class Result:
    """The outcome of one simulation.

    Each recorded signal is an attribute (``r.t``, ``r.payload_pose``, ``r.q`` ...): a float64
    array whose first axis is time. Results of the collective (:func:`nhwmm.simulate`) have
    per-agent signals shaped ``(T, N, ...)``; results of one WMM alone
    (:func:`nhwmm.simulate_single`) have no payload signals and per-agent signals shaped
    ``(T, ...)``. Methods taking an agent index accept ``i = 0`` for the latter.

    Parameters
    ----------
    signals : Mapping[str, numpy.ndarray]
        The recorded signals, each shaped ``(T, ...)``.
    meta : Mapping
        The run's metadata (``name``, ``dt``, ``steps``, ``agent_params`` ... see ``_core.pyi``).
    error : dict, optional
        For a run that diverged: ``{"message", "time", "step", "quantity", "agent"}``.
    wall_time : float, optional
        Wall-clock duration of the run, s, when known.

    Attributes
    ----------
    meta : dict
        The run's metadata.
    error : dict or None
        Why the run stopped early, or ``None`` for a complete run.
    wall_time : float or None
        Wall-clock duration of the run, s.
    """

    def __init__(
        self,
        signals: Mapping[str, NDArray[np.float64]],
        meta: Mapping[str, Any],
        error: Mapping[str, Any] | None = None,
        wall_time: float | None = None,
    ) -> None:
        self._signals = {name: np.asarray(v) for name, v in signals.items()}
        self.meta = dict(meta)
        self.error = None if error is None else dict(error)
        self.wall_time = wall_time

    @classmethod
    def from_core(cls, out: Mapping[str, Any], wall_time: float | None = None) -> Result:
        """Wraps the dict a ``_core.simulate*`` function returns.

        Parameters
        ----------
        out : Mapping
            ``{"signals": ..., "meta": ...}`` and, for a diverged run of ``simulate_many``,
            ``"error"``.
        wall_time : float, optional
            Wall-clock duration of the run, s.

        Returns
        -------
        Result
        """
        return cls(out["signals"], out["meta"], out.get("error"), wall_time)

    # ---- access ---------------------------------------------------------------------------

    def __getattr__(self, name: str) -> NDArray[np.float64]:
        signals = self.__dict__.get("_signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(
            f"Result has no signal or attribute `{name}`; signals: {', '.join(signals)}"
        )

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(self._signals))

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self._signals[name]

    @property
    def signals(self) -> dict[str, NDArray[np.float64]]:
        """The signals by name (the dict itself; its arrays are the result's)."""
        return self._signals

    @property
    def signal_names(self) -> tuple[str, ...]:
        """Names of the recorded signals, in recording order."""
        return tuple(self._signals)

    @property
    def is_collective(self) -> bool:
        """True for a run of the collective (with a payload), False for one WMM alone."""
        return "payload_pose" in self._signals

    @property
    def n_agents(self) -> int:
        """Number of agents (1 for a single-WMM run)."""
        return int(self.meta.get("n_agents", 1))

    @property
    def n_samples(self) -> int:
        """Number of recorded samples T."""
        return int(self._signals["t"].shape[0])

    @property
    def name(self) -> str:
        """The scenario's name."""
        return str(self.meta.get("name", ""))

    @property
    def diverged(self) -> bool:
        """True if the run stopped early."""
        return self.error is not None

    def agent_signal(self, name: str, i: int) -> NDArray[np.float64]:
        """Agent ``i``'s part of a per-agent signal, shaped ``(T, ...)``.

        Parameters
        ----------
        name : str
            A per-agent signal (``"q"``, ``"ee"``, ``"base_desired"`` ...).
        i : int
            Agent index, ``0 <= i < n_agents``.

        Returns
        -------
        numpy.ndarray

        Raises
        ------
        IndexError
            ``i`` is not an agent of this run.
        TypeError
            ``i`` is not an integer.
        """
        if isinstance(i, bool):
            raise TypeError(f"agent index: expected an integer, got {i!r}")
        i = operator.index(i)
        if not 0 <= i < self.n_agents:
            raise IndexError(f"agent {i} out of range: this run has {self.n_agents} agent(s)")
        data = self._signals[name]
        return data[:, i] if self.is_collective else data

    def __len__(self) -> int:
        return self.n_samples

    def __repr__(self) -> str:
        t_end = float(self.t[-1]) if self.n_samples else 0.0
        state = f", diverged at t = {self.error['time']:.6g} s" if self.error else ""
        return (
            f"Result(name={self.name!r}, n_agents={self.n_agents}, samples={self.n_samples}, "
            f"t_end={t_end:.6g}{state})"
        )

    # ---- statistics -----------------------------------------------------------------------

    def payload_error_xy(self) -> NDArray[np.float64]:
        """Payload position error, desired minus actual, ``(T, 2)`` [m]."""
        self._require_collective("payload_error_xy")
        return self.payload_pose_desired[:, :2] - self.payload_pose[:, :2]

    def payload_error(self) -> NDArray[np.float64]:
        """Euclidean payload position error ``|r_d - r|``, ``(T,)`` [m]."""
        return np.linalg.norm(self.payload_error_xy(), axis=1)

    def ee_error_xy(self, i: int = 0) -> NDArray[np.float64]:
        """Agent ``i``'s end-effector error, desired minus actual, ``(T, 2)`` [m]."""
        return self.agent_signal("ee_desired", i) - self.agent_signal("ee", i)

    def ee_error(self, i: int = 0) -> NDArray[np.float64]:
        """Euclidean end-effector error of agent ``i``, ``(T,)`` [m]."""
        return np.linalg.norm(self.ee_error_xy(i), axis=1)

    def base_error_xy(self, i: int = 0) -> NDArray[np.float64]:
        """Agent ``i``'s look-ahead point error, desired minus actual, ``(T, 2)`` [m]."""
        return self.agent_signal("base_desired", i) - self.agent_signal("base", i)

    def base_error(self, i: int = 0) -> NDArray[np.float64]:
        """Euclidean look-ahead point (base) error of agent ``i``, ``(T,)`` [m]."""
        return np.linalg.norm(self.base_error_xy(i), axis=1)

    def internal_force_error(self) -> NDArray[np.float64]:
        """Internal force minus its set point, one column per member, ``(T, M)`` [N]."""
        self._require_collective("internal_force_error")
        return self.internal_force - self.internal_force_desired

    def metrics(self) -> dict[str, Any]:
        """Summary statistics of the run.

        A statistic whose time window is not covered by the run (e.g. the error at 4 s of a 1 s
        run) is ``None``. Per-agent statistics are lists indexed by agent.

        Returns
        -------
        dict
            Always: ``final_time`` (s), ``samples``, ``steps``, ``diverged``,
            ``real_time_factor`` (simulated over wall-clock time; ``None`` if the wall time is
            unknown), ``initial_ee_error``, ``initial_base_error`` (m, per agent),
            ``ee_max_error_after_4s``, ``base_max_error_after_4s`` (m, per agent).
            For the collective also: ``initial_payload_error``, ``payload_error_2s``,
            ``payload_error_4s`` (m), ``payload_error_2s_fraction``,
            ``payload_error_4s_fraction`` (of the initial error), ``payload_rms_error_after_4s``
            (m), ``internal_force_peak_error`` (max over members and time of
            ``|F_int - F_int^d|``, N), ``internal_force_peak_error_after_4s`` (the same from 4 s
            on, past the start-up transient, N), ``internal_force_settled_error`` (mean of that over the
            last 25 % of the run, N), ``max_closure_residual`` (m),
            ``payload_mass_estimate_final`` (kg), ``payload_inertia_estimate_final`` (kg m^2,
            each agent's last estimate).
            With obstacles or avoidance (``docs/avoidance.md``) also: ``min_clearance_obstacle``,
            ``min_clearance_agents`` (m, over agents and time; ``None`` without obstacles or
            with no other base), ``avoidance_active_time`` (s, per agent: how long the barrier
            bent its base command), ``avoidance_infeasible_time`` (s: the first sample where an
            agent found no admissible base motion; ``None`` if none).
        """
        n = self.n_samples
        t = self.t
        final_time = float(t[-1]) if n else 0.0
        rtf = (
            final_time / self.wall_time
            if self.wall_time is not None and self.wall_time > 0.0
            else None
        )
        late = t >= SETTLED_FROM
        agents = range(self.n_agents)
        m: dict[str, Any] = {
            "name": self.name,
            "final_time": final_time,
            "samples": n,
            "steps": int(self.meta.get("steps", 0)),
            "diverged": self.diverged,
            "real_time_factor": rtf,
            "initial_ee_error": [_first(self.ee_error(i)) for i in agents],
            "initial_base_error": [_first(self.base_error(i)) for i in agents],
            "ee_max_error_after_4s": [_max(self.ee_error(i)[late]) for i in agents],
            "base_max_error_after_4s": [_max(self.base_error(i)[late]) for i in agents],
        }
        if not self.is_collective:
            return m
        err = self.payload_error()
        e0 = _first(err)
        m["initial_payload_error"] = e0
        for tc in CHECKPOINTS:
            e = _at(t, err, tc)
            key = f"payload_error_{tc:g}s"
            m[key] = e
            m[f"{key}_fraction"] = e / e0 if e is not None and e0 else None
        m["payload_rms_error_after_4s"] = (
            float(np.sqrt(np.mean(err[late] ** 2))) if late.any() else None
        )
        f_err = np.abs(self.internal_force_error())
        m["internal_force_peak_error"] = _max(f_err)
        m["internal_force_peak_error_after_4s"] = _max(f_err[late]) if late.any() else None
        if n:
            tail = t >= t[-1] - SETTLED_FRACTION * (t[-1] - t[0])
            m["internal_force_settled_error"] = float(np.mean(f_err[tail]))
        else:
            m["internal_force_settled_error"] = None
        m["max_closure_residual"] = _max(self.closure_residual)
        for name in ("payload_mass_estimate", "payload_inertia_estimate"):
            if name in self.signals and n:
                m[f"{name}_final"] = [float(x) for x in self.signals[name][-1]]
        if "clearance_obstacle" in self._signals:
            m.update(self._avoidance_metrics())
        return m

    def _avoidance_metrics(self) -> dict[str, Any]:
        """The clearance and avoidance metrics of a run with obstacles or avoidance."""
        t = self.t
        dt = float(t[1] - t[0]) if len(t) > 1 else 0.0

        def least(x: NDArray[np.float64]) -> float | None:
            finite = x[np.isfinite(x)]
            return float(finite.min()) if finite.size else None

        active = np.asarray(self["avoidance_active"]) > 0.5
        bad = np.asarray(self["avoidance_infeasible"]) > 0.5
        first_bad = t[bad.any(axis=1)]
        return {
            "min_clearance_obstacle": least(self["clearance_obstacle"]),
            "min_clearance_agents": least(self["clearance_agents"]),
            "avoidance_active_time": [float(active[:, i].sum() * dt)
                                      for i in range(self.n_agents)],
            "avoidance_infeasible_time": float(first_bad[0]) if first_bad.size else None,
        }

    def _require_collective(self, what: str) -> None:
        if not self.is_collective:
            raise TypeError(f"`{what}` needs a run of the collective; this is a single-WMM run")

    # ---- storage --------------------------------------------------------------------------

    def save_npz(self, path: str | os.PathLike[str]) -> Path:
        """Saves the result to a compressed ``.npz`` file.

        Each signal is stored as an array of its name; the metadata, the error and the wall time
        are stored as JSON text under the key ``__meta__`` (arrays in the metadata keep their
        dtype and shape). :meth:`load_npz` restores the result exactly.

        Parameters
        ----------
        path : str or os.PathLike
            Destination; numpy appends ``.npz`` if missing.

        Returns
        -------
        pathlib.Path
            The file written.

        Raises
        ------
        ConfigError
            ``path`` is a directory.
        """
        path = Path(path)
        if path.is_dir():
            raise ConfigError(f"{path}: a directory; give the file to write (e.g. "
                              f"{path / 'result.npz'})")
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        header = {"meta": self.meta, "error": self.error, "wall_time": self.wall_time}
        text = json.dumps(header, default=_encode_json)
        np.savez_compressed(path, **{_META_KEY: np.array(text)}, **self._signals)
        return path

    @classmethod
    def load_npz(cls, path: str | os.PathLike[str]) -> Result:
        """Loads a result written by :meth:`save_npz`.

        Parameters
        ----------
        path : str or os.PathLike
            The ``.npz`` file.

        Returns
        -------
        Result

        Raises
        ------
        ConfigError
            ``path`` is no ``.npz`` file that :meth:`save_npz` wrote (not an npz archive,
            damaged or truncated compressed data, without nhwmm's header, or signals missing,
            of inconsistent shapes or not numeric). A missing file is ``FileNotFoundError``.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                if not hasattr(data, "files") or _META_KEY not in data.files:
                    raise ConfigError(f"{path}: not a result nhwmm saved (no `{_META_KEY}` "
                                      "entry); Result.save_npz writes them")
                header = json.loads(str(data[_META_KEY]), object_hook=_decode_json)
                signals = {k: data[k] for k in data.files if k != _META_KEY}
            if not isinstance(header, dict) or not isinstance(header.get("meta"), dict):
                raise ValueError(f"`{_META_KEY}` is not the header save_npz writes")
            result = cls(signals, header["meta"], header["error"], header["wall_time"])
            _check_signals(result)
            return result
        except (FileNotFoundError, IsADirectoryError, PermissionError):
            raise
        except ConfigError as e:
            raise ConfigError(f"{path}: not a result nhwmm saved: {e}") from None
        except RecursionError:
            raise ConfigError(f"{path}: not a result nhwmm saved (its `{_META_KEY}` nests too "
                              "deep)") from None
        except (ValueError, KeyError, TypeError, OSError, EOFError, zipfile.BadZipFile,
                zlib.error, NotImplementedError) as e:
            # zlib.error, EOFError, BadZipFile: damaged or truncated compressed data
            raise ConfigError(f"{path}: not a result nhwmm saved ({type(e).__name__}: "
                              f"{str(e)[:200]})") from None

    def to_pandas(self, signals: str | Sequence[str] | None = None) -> pd.DataFrame:
        """The signals as a long-form DataFrame with named columns (see :mod:`nhwmm.tables`).

        Parameters
        ----------
        signals : str or sequence of str, optional
            Signals of one kind (agent, member or run signals). Default: every agent signal.
            One signal gives columns named by its components (``t, agent, x, y, phi, theta_r,
            theta_l, theta_1, theta_2`` for ``"q"``); several give ``<signal>.<component>``.

        Returns
        -------
        pandas.DataFrame
            ``df.attrs["units"]`` maps every column to its unit (``nhwmm.units_table()`` lists
            them all).
        """
        from .tables import to_pandas

        return to_pandas(self, signals)

    def to_csv(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Writes one CSV file per signal, plus ``meta.json``, into ``directory``.

        Each file ``<signal>.csv`` is the long-form table of :meth:`to_pandas` for that signal:
        its header names every column with its unit, e.g. ``t [s],agent,x [m],y [m],phi [rad],
        theta_r [rad],...`` for ``q.csv`` (one row per sample and agent), ``t [s],member,a,b,
        internal_force [N]`` for ``internal_force.csv``, ``t [s],x [m],y [m],psi [rad]`` for
        ``payload_pose.csv``. Values are written with 17 significant digits, so they read back
        exactly.

        Parameters
        ----------
        directory : str or os.PathLike
            Created if missing.

        Returns
        -------
        list of pathlib.Path
            The files written (``t.csv`` holds the time alone).
        """
        from .tables import to_pandas

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for name in self._signals:
            df = to_pandas(self, name)
            units = df.attrs["units"]
            df.columns = [f"{c} [{units[c]}]" if units.get(c) else c for c in df.columns]
            path = out / f"{name}.csv"
            df.to_csv(path, index=False, float_format="%.17g")
            paths.append(path)
        meta_path = out / "meta.json"
        header = {"meta": self.meta, "error": self.error, "wall_time": self.wall_time}
        meta_path.write_text(json.dumps(header, default=_encode_json, indent=2), encoding="utf-8")
        paths.append(meta_path)
        return paths

    # ---- display --------------------------------------------------------------------------

    def _repr_html_(self) -> str:
        """Jupyter's view: a header line, the metrics table with units and figure thumbnails
        (inline PNG)."""
        from .display import result_html

        return result_html(self)


def _first(x: NDArray[np.float64]) -> float | None:
    return float(x[0]) if x.size else None


def _max(x: NDArray[np.float64]) -> float | None:
    return float(np.max(x)) if x.size else None


def _at(t: NDArray[np.float64], x: NDArray[np.float64], tc: float) -> float | None:
    """``x`` at time ``tc`` (linear interpolation between samples), or None outside the run."""
    if not t.size or not t[0] <= tc <= t[-1]:
        return None
    return float(np.interp(tc, t, x))


def _encode_json(obj: Any) -> Any:
    """JSON encoding of the numpy values found in metadata."""
    if isinstance(obj, np.ndarray):
        return {_NDARRAY_TAG: obj.tolist(), "dtype": obj.dtype.str, "shape": list(obj.shape)}
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot store a {type(obj).__name__} in result metadata")


def _decode_json(obj: dict[str, Any]) -> Any:
    if _NDARRAY_TAG in obj:
        return np.array(obj[_NDARRAY_TAG], dtype=np.dtype(obj["dtype"])).reshape(obj["shape"])
    return obj


def _check_signals(result: Result) -> None:
    """Refuses (ConfigError) a loaded result whose signals are not what a run records: ``t``
    missing or not 1-D, a signal that is not numeric or has another number of samples, an
    agent signal of another number of agents or components, a member signal of another number
    of members (what :meth:`Result.to_pandas` and the plots rely on)."""
    from .tables import SIGNALS

    signals = result.signals
    if "t" not in signals:
        raise ConfigError("no signal `t` (the sample times)")
    n_t = signals["t"].shape[0] if signals["t"].ndim == 1 else None
    if n_t is None:
        raise ConfigError(f"signal `t` has shape {signals['t'].shape}, expected (T,)")
    collective = result.is_collective
    for name, data in signals.items():
        if not (np.issubdtype(data.dtype, np.number) or data.dtype == np.bool_):
            raise ConfigError(f"signal `{name}` is not numeric (dtype {data.dtype})")
        if data.ndim == 0 or data.shape[0] != n_t:
            raise ConfigError(f"signal `{name}` has shape {data.shape}; expected {n_t} samples "
                              "(the length of `t`) first")
        info = SIGNALS.get(name)
        if info is None:
            continue
        width = len(info.components)
        if info.kind == "agent" and collective:
            lead: tuple[int, ...] = (n_t, result.n_agents)
        elif info.kind == "member":
            members = np.asarray(result.meta.get("members", np.zeros((0, 2))))
            if members.ndim != 2 or members.shape[1] != 2:
                raise ConfigError(f"meta `members` has shape {members.shape}, expected (M, 2)")
            lead = (n_t, members.shape[0])
        else:
            lead = (n_t,)
        if data.shape[: len(lead)] != lead or int(np.prod(data.shape[len(lead):])) != width:
            raise ConfigError(f"signal `{name}` has shape {data.shape}; expected {lead} and "
                              f"{width} component(s)")
