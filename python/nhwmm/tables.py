"""Tables of a result: the recorded signals as long-form pandas DataFrames with named, unit-carrying
columns, and the table of every signal's components and units.

A signal is one of three kinds, by what its second axis counts:

- ``agent`` signals (``q``, ``ee``, ``grasp_force`` ...): one row per sample and agent, columns
  ``t``, ``agent`` and the components (``x``, ``y``, ``phi``, ``theta_r`` ... for ``q``);
- ``member`` signals (``internal_force``, ``internal_force_desired``): one row per sample and
  member of the virtual linkage, columns ``t``, ``member``, ``a``, ``b`` (the member's two agents)
  and the value;
- ``run`` signals (``payload_pose``, ``kinetic_energy`` ...): one row per sample.

Units are SI; ``1`` marks a dimensionless quantity.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

    from .results import Result

__all__ = ["SIGNALS", "SignalInfo", "signal_info", "to_pandas", "units_table"]


class SignalInfo(NamedTuple):
    """What a recorded signal holds."""

    kind: str
    """``"agent"``, ``"member"`` or ``"run"`` (see the module doc)."""
    components: tuple[str, ...]
    """Names of the entries of its last axis (one name for a scalar per agent/member/sample)."""
    units: tuple[str, ...]
    """Unit of each component."""
    description: str


_XY = ("x", "y")
_M2 = ("m", "m")
_F = ("fx", "fy")
_N2 = ("N", "N")
_POSE = (("x", "y", "psi"), ("m", "m", "rad"))

SIGNALS: dict[str, SignalInfo] = {
    "t": SignalInfo("run", ("t",), ("s",), "time"),
    "payload_pose": SignalInfo("run", *_POSE, "payload pose (centre of mass, heading)"),
    "payload_pose_desired": SignalInfo("run", *_POSE, "desired payload pose"),
    "payload_twist": SignalInfo("run", ("vx", "vy", "omega"), ("m/s", "m/s", "rad/s"),
                                "payload velocity"),
    "kinetic_energy": SignalInfo("run", ("kinetic_energy",), ("J",),
                                 "kinetic energy of robots and payload"),
    "payload_pose_estimate": SignalInfo("agent", *_POSE, "agent's estimate of the payload pose"),
    "q": SignalInfo("agent", ("x", "y", "phi", "theta_r", "theta_l", "theta_1", "theta_2"),
                    ("m", "m", "rad", "rad", "rad", "rad", "rad"),
                    "generalized coordinates (base centre of mass, heading, wheels, arm joints)"),
    "nu": SignalInfo("agent", ("thetadot_r", "thetadot_l", "thetadot_1", "thetadot_2"),
                     ("rad/s",) * 4, "independent velocities (wheels, arm joints)"),
    "tau": SignalInfo("agent", ("tau_r", "tau_l", "tau_1", "tau_2"), ("N m",) * 4,
                      "joint torques applied (wheels, arm joints)"),
    "tau_commanded": SignalInfo("agent", ("tau_r", "tau_l", "tau_1", "tau_2"), ("N m",) * 4,
                                "controller's torques before the motors' limits (with [motors])"),
    "saturated": SignalInfo("agent", ("tau_r", "tau_l", "tau_1", "tau_2"), ("1",) * 4,
                            "1 where a motor clipped its command (with [motors])"),
    "ee": SignalInfo("agent", _XY, _M2, "end-effector position"),
    "ee_desired": SignalInfo("agent", _XY, _M2, "desired end-effector position"),
    "shoulder": SignalInfo("agent", _XY, _M2, "shoulder (arm base) position"),
    "elbow": SignalInfo("agent", _XY, _M2, "elbow position"),
    "base": SignalInfo("agent", _XY, _M2, "base look-ahead point"),
    "base_desired": SignalInfo("agent", _XY, _M2, "desired base look-ahead point"),
    "grasp_force": SignalInfo("agent", _F, _N2, "force of the robot on the payload"),
    "grasp_force_desired": SignalInfo("agent", _F, _N2, "desired grasp force"),
    "wrist_force": SignalInfo("agent", _F, _N2, "wrist force sensor, filtered"),
    "wrist_force_raw": SignalInfo("agent", _F, _N2, "wrist force sensor, unfiltered"),
    "grasp_angle": SignalInfo("agent", ("grasp_angle",), ("rad",), "grasp angle"),
    "grasp_rate": SignalInfo("agent", ("grasp_rate",), ("rad/s",), "grasp angle rate"),
    "ee_inertia_along_grasp": SignalInfo("agent", ("ee_inertia_along_grasp",), ("kg",),
                                         "end-effector inertia along the grasp direction"),
    "closure_residual": SignalInfo("agent", ("closure_residual",), ("m",),
                                   "distance of the end effector from its grasp point"),
    "ee_condition": SignalInfo("agent", ("ee_condition",), ("1",),
                               "condition number of the arm Jacobian"),
    "base_condition": SignalInfo("agent", ("base_condition",), ("1",),
                                 "condition number of the base input matrix"),
    "clearance_obstacle": SignalInfo("agent", ("clearance_obstacle",), ("m",),
                                     "clearance of the base footprint to the nearest obstacle"),
    "clearance_agents": SignalInfo("agent", ("clearance_agents",), ("m",),
                                   "clearance of the base footprint to the nearest other base"),
    "avoidance_active": SignalInfo("agent", ("avoidance_active",), ("1",),
                                   "1 where the avoidance barrier changed the base command"),
    "avoidance_infeasible": SignalInfo("agent", ("avoidance_infeasible",), ("1",),
                                       "1 where no admissible base motion was found"),
    "payload_mass_estimate": SignalInfo("agent", ("payload_mass_estimate",), ("kg",),
                                        "agent's estimate of the payload mass (eq. 8's M_o)"),
    "payload_inertia_estimate": SignalInfo("agent", ("payload_inertia_estimate",), ("kg m^2",),
                                           "agent's estimate of the payload yaw inertia"),
    "wheel_slip": SignalInfo("agent", ("right_rolling", "right_lateral", "left_rolling",
                                       "left_lateral"), ("m/s",) * 4,
                             "wheel slip velocity at the ground contact (rapier plant only)"),
    "wheel_normal_force": SignalInfo("agent", ("right", "left"), _N2,
                                     "ground normal force on each wheel (rapier plant only)"),
    "internal_force": SignalInfo("member", ("internal_force",), ("N",),
                                 "internal force (member tension of the virtual linkage)"),
    "internal_force_desired": SignalInfo("member", ("internal_force_desired",), ("N",),
                                         "internal force set point"),
}
"""Every signal the core records: its kind, component names, units and a description."""


def signal_info(result: Result, name: str) -> SignalInfo:
    """The :class:`SignalInfo` of signal ``name`` of ``result`` (for a signal not in
    :data:`SIGNALS`, components named by index and an empty unit)."""
    info = SIGNALS.get(name)
    if info is not None:
        return info
    data = result[name]
    per_agent_axis = 2 if result.is_collective else 1
    width = int(np.prod(data.shape[per_agent_axis:], dtype=np.int64))
    kind = "agent" if result.is_collective and data.ndim >= 2 else "run"
    comps = (name,) if width == 1 else tuple(f"{name}_{k}" for k in range(width))
    return SignalInfo(kind, comps, ("",) * len(comps), name)


def units_table() -> pd.DataFrame:
    """Every recorded signal's components and units, one row per component.

    Returns
    -------
    pandas.DataFrame
        Columns ``signal``, ``kind``, ``component``, ``unit``, ``description``.
    """
    import pandas as pd

    rows = [(name, info.kind, c, u, info.description)
            for name, info in SIGNALS.items() for c, u in zip(info.components, info.units)]
    return pd.DataFrame(rows, columns=["signal", "kind", "component", "unit", "description"])


def _as_agents(result: Result, name: str) -> np.ndarray:
    """An agent signal as ``(T, N, k)``."""
    data = result[name]
    if not result.is_collective:
        data = data[:, None]
    return data.reshape(data.shape[0], data.shape[1], int(np.prod(data.shape[2:], dtype=np.int64)))


def to_pandas(result: Result, signals: str | Sequence[str] | None = None) -> pd.DataFrame:
    """The signals of ``result`` as one long-form DataFrame (see the module doc).

    Parameters
    ----------
    result : Result
    signals : str or sequence of str, optional
        Signals of one kind. Default: every agent signal. One signal gives columns named by its
        components (``x``, ``y``, ``phi`` ...); several give ``<signal>.<component>``
        (``q.x``, ``ee.y`` ...).

    Returns
    -------
    pandas.DataFrame
        ``df.attrs["units"]`` maps every column to its unit.

    Raises
    ------
    KeyError
        A signal the result does not have.
    ValueError
        Signals of different kinds.
    """
    import pandas as pd

    if signals is None:
        names = [n for n in result.signal_names
                 if n != "t" and signal_info(result, n).kind == "agent"]
    elif isinstance(signals, str):
        names = [signals]
    else:
        names = list(signals)
    missing = [n for n in names if n not in result.signals]
    if missing:
        raise KeyError(f"no signal {', '.join(missing)}; signals: {', '.join(result.signal_names)}")
    infos = {n: signal_info(result, n) for n in names}
    kinds = {i.kind for i in infos.values()}
    if len(kinds) > 1:
        raise ValueError("signals of different kinds in one table: "
                         + ", ".join(f"{n} ({i.kind})" for n, i in infos.items()))
    kind = kinds.pop() if kinds else "agent"
    t = result.t
    n_t = t.shape[0]
    prefix = len(names) > 1
    columns: dict[str, Any] = {}
    units: dict[str, str] = {"t": "s"}
    if kind == "agent":
        n = result.n_agents
        columns["t"] = np.repeat(t, n)
        columns["agent"] = np.tile(np.arange(n), n_t)
        units["agent"] = ""
        for name, info in infos.items():
            flat = _as_agents(result, name).reshape(n_t * n, len(info.components))
            _put(columns, units, name, info, flat, prefix)
    elif kind == "member":
        members = np.asarray(result.meta.get("members", np.zeros((0, 2))), dtype=np.int64)
        m = members.shape[0]
        columns["t"] = np.repeat(t, m)
        columns["member"] = np.tile(np.arange(m), n_t)
        columns["a"] = np.tile(members[:, 0], n_t)
        columns["b"] = np.tile(members[:, 1], n_t)
        units.update(member="", a="", b="")
        for name, info in infos.items():
            _put(columns, units, name, info, result[name].reshape(n_t * m, len(info.components)), prefix)
    else:
        columns["t"] = t
        for name, info in infos.items():
            if name != "t":
                _put(columns, units, name, info, result[name].reshape(n_t, len(info.components)), prefix)
    df = pd.DataFrame(columns)
    df.attrs["units"] = units
    return df


def _put(columns: dict[str, Any], units: dict[str, str], name: str, info: SignalInfo,
         flat: np.ndarray, prefix: bool) -> None:
    scalar = len(info.components) == 1 and info.components[0] == name
    for k, (comp, unit) in enumerate(zip(info.components, info.units)):
        col = f"{name}.{comp}" if prefix and not scalar else comp
        columns[col] = flat[:, k]
        units[col] = unit
