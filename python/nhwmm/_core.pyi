"""Type stubs of ``nhwmm._core``, the Rust core of nhwmm (PyO3).

Conventions: SI units; ``q = [x, y, phi, theta_R, theta_L, theta_1, theta_2]`` with ``(x, y)`` the
base centre of mass; ``nu = [thetadot_R, thetadot_L, thetadot_1, thetadot_2]`` (``qdot = S nu``);
arrays are float64. Errors are the classes of :mod:`nhwmm.errors`.

Scenario dict schema (every key optional; absent keys take the defaults of the preset named by
``preset``, ``"case1"`` when absent)::

    preset: "case1" | "case2" | "case2_adaptive" | "formation"
    name: str
    dt, duration, divergence_limit, closure_limit, record_limit: float   (record_limit: bytes)
    record_every, threads: int
    kernel: "auto" | "scalar" | "sse2" | "avx2"
    payload: {mass, inertia, estimated_mass, estimated_inertia: float,
              initial_offset: [dx, dy, dpsi], mass_bounds, inertia_bounds: [min, max]}
    plant: "analytic" | "rapier"
    rapier: {friction: float, substeps, iterations: int}   (plant = "rapier" only)
    reference: {kind: "line_sine" | "arc" | "waypoints" | "samples" | "planned", ...}
               (line_sine: origin: [x, y], velocity: [vx, vy], amplitude: [ax, ay],
                omega, phase, heading_rate, heading_offset: float,
                heading: float | "tangent"; the other kinds' keys: docs/scenarios.md)
    obstacles: [{kind: "circle", center: [x, y], radius: float, velocity: [vx, vy]}
                | {kind: "polygon", points: [[x, y], ...], velocity: [vx, vy]}]
    formation_scale: [[t, scale], ...]
    control: {payload_kp, payload_kv: [3] | float, ee_kp, ee_kv, ee_kf, base_kp, base_kv: float,
              null_space: "prioritized" | "paper" | "paper_inertial",
              force_feedforward: "desired" | "measured",
              force_filter_time, singularity_threshold: float,
              internal_force: float | list of 2N-3 floats, squeeze: float (not both),
              adaptation: "off" | "desired_compensation" | "slotine_li",
              adaptation_gain: [gamma_m, gamma_I],
              avoidance: "on" | "off", safety_distance, footprint_radius, sensing_range,
              avoidance_kp, avoidance_kv: float}
    closure: {alpha, beta: float}
    sensors: {wrist_force_noise, encoder_noise, encoder_bias, rate_noise, sample_period: float,
              wrist_force_bias: [fx, fy], seed: int}
    motors: {torque_limit: float | [4]}
    agents: [{grasp, initial_base_offset: [x, y],
              base_path: "derived" | "line", base_offset: [x, y] (derived only),
              base_start, base_velocity: [x, y] ("line" only),
              initial_heading: float, elbow: 1 | -1,
              params: {WmmParams field: float}, model: {WmmParams field: float}}]
"""

from collections.abc import Callable, Sequence
from typing import Any, TypedDict, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

_F64 = NDArray[np.float64]

__all__ = [
    "__version__",
    "AgentController",
    "Simulation",
    "Wmm",
    "WmmParams",
    "grasp_description",
    "internal_forces",
    "plan_path",
    "preset",
    "resolve_scenario",
    "evaluate_reference",
    "simulate",
    "simulate_many",
    "simulate_single",
]

class _GraspDescription(TypedDict):  # stub-only type
    """The virtual-linkage grasp description of N grasp points, M = 2N - 3 members."""

    G: _F64
    """(2N, 2N): grasp forces to ``[resultant force, moment; internal forces]`` (eq. 4)."""
    G_inv: _F64
    """(2N, 2N): its inverse (eq. 7)."""
    W: _F64
    """(3, 2N): grasp forces to the payload wrench (eq. 3)."""
    E: _F64
    """(2N, M): member tensions to grasp forces (member directions)."""
    members: NDArray[np.int64]
    """(M, 2): the agent index pair of each member."""

class _RunOutput(TypedDict, total=False):  # stub-only type
    """What the simulate functions return (``error`` only for a run that stopped early: a diverged
    run of simulate_many, or :meth:`Simulation.result` of a diverged simulation)."""

    signals: dict[str, _F64]
    meta: dict[str, Any]
    error: dict[str, Any]

def preset(name: str, n_agents: int = 2) -> dict[str, Any]:
    """A fully resolved preset scenario: ``"case1"``, ``"case2"``, ``"case2_adaptive"`` (two
    agents) or ``"formation"`` (``n_agents`` around a disc payload)."""

def resolve_scenario(config: dict[str, Any]) -> dict[str, Any]:
    """The fully resolved scenario dict of a (partial) one.

    Raises ConfigError (unknown key, wrong type; the message names the key), ScenarioError
    (N < 2, coincident grasps, unreachable grasps), ParameterError (non-physical values)."""

class _ReferenceSamples(TypedDict):  # stub-only type
    """The payload reference at given times."""

    pose: _F64
    """(len(t), 3): [x, y, psi] (m, m, rad)."""
    twist: _F64
    """(len(t), 3): its first derivative (m/s, m/s, rad/s)."""
    acceleration: _F64
    """(len(t), 3): its second derivative (m/s^2, m/s^2, rad/s^2)."""

def evaluate_reference(config: dict[str, Any], t: Sequence[float]) -> _ReferenceSamples:
    """The payload reference of a scenario dict at the times ``t`` (s), evaluated by the core.

    Raises ConfigError (a bad scenario key, the message names it), NonFiniteError (NaN or
    infinite times)."""

def simulate(
    config: dict[str, Any], progress: Callable[[int, int], object] | None = None
) -> _RunOutput:
    """Runs a scenario dict without the GIL; ``progress(step, steps)`` is called every 50 ms
    (an exception it raises stops the run and is raised).

    ``signals`` (each ``(T, ...)``): t, payload_pose, payload_pose_desired, payload_twist (T, 3);
    payload_pose_estimate (T, N, 3); q (T, N, 7); nu, tau (T, N, 4); ee, ee_desired, shoulder,
    elbow, base, base_desired, grasp_force, grasp_force_desired, wrist_force (filtered),
    wrist_force_raw (T, N, 2); internal_force, internal_force_desired (T, M); closure_residual,
    ee_condition, base_condition, grasp_angle, grasp_rate, ee_inertia_along_grasp,
    payload_mass_estimate, payload_inertia_estimate (T, N); kinetic_energy (T,); with motor
    torque limits also tau_commanded, saturated (T, N, 4) (``tau`` is then the applied torque);
    with obstacles or avoidance clearance_obstacle, clearance_agents, avoidance_active,
    avoidance_infeasible (T, N); on the rapier plant wheel_slip (T, N, 2, 2) and
    wheel_normal_force (T, N, 2).
    ``meta``: name, n_agents, kernel (the kernel build of the plant and the controllers that
    ran: "scalar", "sse2" or "avx2"; None on rapier), n_internal, members (M, 2), grasps (N, 2), linkage_condition
    (cond(E) of the virtual truss), linkage_min_bracing_sine (least |sin| between the two members
    bracing a node), reach_min_arm_sine, reach_min_arm_sine_agent, reach_min_arm_sine_time,
    reach_min_clearance (the reach check along the reference, docs/scenarios.md), dt, steps,
    record_every, scenario (the resolved dict), agent_params (N dicts of WmmParams fields).

    Raises DivergenceError(message, time, step, quantity, agent, result) with ``result`` the same
    dict holding everything recorded before the divergence; RunInterrupted(message, time, step,
    result) on Ctrl-C (signals are checked every 50 ms); MemoryLimitError if the record would
    not fit in ``record_limit``."""

def simulate_many(
    configs: list[dict[str, Any]],
    threads: int | None = None,
    progress: Callable[[int, int], object] | None = None,
) -> list[_RunOutput]:
    """Runs scenario dicts in parallel (``threads``: 1 to 1024), same-shape runs side by side in
    the SIMD lanes (each bitwise what it gives alone on its ``meta["kernel"]``); a diverged
    run's dict has ``error``: {message, time, step, quantity, agent} instead of raising. Ctrl-C stops every run
    and raises RunInterrupted with ``result`` the list of (partial) dicts; MemoryLimitError if
    the records together would not fit."""

def simulate_single(
    config: dict[str, Any] | None = None, progress: Callable[[int, int], object] | None = None
) -> _RunOutput:
    """One WMM without payload (``progress`` as for :func:`simulate`). Keys: params, model (WmmParams overrides), control (ee_kp,
    ee_kv, ee_kf, base_kp, base_kv, null_space, force_feedforward, force_filter_time,
    singularity_threshold), ee_reference, base_reference ({origin, velocity, amplitude, omega,
    phase}), initial_ee_offset, initial_base_offset, initial_heading, elbow, dt, duration,
    record_every, divergence_limit, record_limit, kernel, threads.

    Signals: t, kinetic_energy, ee_condition, base_condition (T,); q (T, 7); nu, tau (T, 4);
    ee, ee_desired, base, base_desired (T, 2)."""

def grasp_description(grasps: ArrayLike, psi: float = 0.0) -> _GraspDescription:
    """The virtual-linkage grasp description of grasp points ``grasps`` (N, 2) (payload frame)
    at payload heading ``psi``; at most 400 points (use :func:`internal_forces`, O(N), beyond)."""

def internal_forces(grasps: ArrayLike, psi: float, forces: ArrayLike) -> _F64:
    """Internal forces (M,) (member tensions, eq. 4) of grasp forces ``forces`` (N, 2)."""

class _PlannedPath(TypedDict):  # stub-only type
    points: _F64
    times: _F64

def plan_path(config: dict[str, Any]) -> _PlannedPath:
    """A collision-free waypoint path (``obstacles``, ``start``, ``goal``, ``footprint_radius``,
    optional ``resolution``, ``spacing``, ``speed``, ``accel``): ``points`` (K, 2), m, and
    ``times`` (K,), s. Raises ScenarioError for an unreachable goal."""

@final
class WmmParams:
    """Physical parameters of one NH-WMM (SI units). Keyword arguments override the defaults
    (the paper's Table 1)."""

    base_mass: float
    base_inertia: float
    cm_offset: float
    wheel_radius: float
    half_track: float
    wheel_mass: float
    wheel_spin_inertia: float
    wheel_diam_inertia: float
    mount_offset: float
    lookahead: float
    link1_length: float
    link1_mass: float
    link1_inertia: float
    link1_com: float
    link2_length: float
    link2_mass: float
    link2_inertia: float
    link2_com: float

    def __new__(cls, **kwargs: float) -> WmmParams: ...
    def replace(self, **kwargs: float) -> WmmParams:
        """A copy with some fields changed."""
    def to_dict(self) -> dict[str, float]:
        """The fields as a dict."""
    @staticmethod
    def field_names() -> list[str]:
        """The field names, in order."""
    def __eq__(self, value: object, /) -> bool: ...

@final
class Wmm:
    """One NH-WMM's model: M, V, A, S, reduced dynamics, task kinematics."""

    def __new__(cls, params: WmmParams | None = None) -> Wmm: ...
    @property
    def params(self) -> WmmParams:
        """The parameters."""
    def mass_matrix(self, q: ArrayLike) -> _F64:
        """M(q) of eq. (11), (7, 7)."""
    def bias_forces(self, q: ArrayLike, qdot: ArrayLike) -> _F64:
        """V(q, qdot) of eq. (11), (7,): Coriolis and centrifugal forces."""
    def pfaffian(self, q: ArrayLike) -> _F64:
        """A(q) of eq. (10), (3, 7)."""
    def null_space_basis(self, q: ArrayLike) -> _F64:
        """S(q), (7, 4): ``qdot = S nu``, ``A S = 0``."""
    def null_space_basis_dot(self, q: ArrayLike, nu: ArrayLike) -> _F64:
        """Sdot(q, nu), (7, 4)."""
    def reduced_mass_matrix(self, q: ArrayLike) -> _F64:
        """M~ = S^T M S, (4, 4)."""
    def reduced_bias(self, q: ArrayLike, nu: ArrayLike) -> _F64:
        """h~ = S^T (M Sdot nu + V), (4,)."""
    def ee_position(self, q: ArrayLike) -> _F64:
        """End-effector position, (2,)."""
    def ee_jacobian(self, q: ArrayLike) -> _F64:
        """J, (2, 4): d(ee)/dt = J nu."""
    def ee_jacobian_dot_nu(self, q: ArrayLike, nu: ArrayLike) -> _F64:
        """Jdot nu, (2,)."""
    def lookahead_position(self, q: ArrayLike) -> _F64:
        """Position of the look-ahead point P_a, (2,)."""
    def lookahead_jacobian(self, q: ArrayLike) -> _F64:
        """Phi of eq. (17), (2, 2): wheel rates to P_a velocity."""
    def kinetic_energy(self, q: ArrayLike, nu: ArrayLike) -> float:
        """Kinetic energy 1/2 nu^T M~ nu, J."""
    def forward_dynamics(
        self, q: ArrayLike, nu: ArrayLike, tau: ArrayLike, f_ee: ArrayLike | None = None
    ) -> _F64:
        """nudot (4,) for motor torques ``tau`` (4,) and a planar force ``f_ee`` (2,) at the
        end-effector."""
    def arm_inverse_kinematics(
        self, base: ArrayLike, target: ArrayLike, elbow: float = 1.0
    ) -> tuple[float, float]:
        """Arm joint angles (theta_1, theta_2) putting the end-effector at ``target`` for a base
        at ``(x, y, phi)``; ``elbow`` = +1 or -1 picks the branch."""

@final
class AgentController:
    """One agent's controller: end-effector hybrid impedance (eq. 15) as the primary task, the
    base's look-ahead point in the null space (eqs. 16-19). It sees only what it is given."""

    def __new__(
        cls,
        model: WmmParams | None = None,
        gains: dict[str, Any] | None = None,
        dt: float = 1e-3,
    ) -> AgentController: ...
    def control(
        self,
        q: ArrayLike,
        nu: ArrayLike,
        ee: ArrayLike | None = None,
        base: ArrayLike | None = None,
        ee_force: ArrayLike | None = None,
        wrist_force: ArrayLike | None = None,
    ) -> dict[str, Any]:
        """Torques for the sensed state; ``ee`` and ``base`` are (2, 3): desired position,
        velocity, acceleration as columns. Returns tau (4,), ee_acceleration (2,),
        ee_condition, base_condition."""
    def reset(self) -> None:
        """Forgets the wrist-force filter's state."""

@final
class Simulation:
    """A run stepped from Python (wrapped by :class:`nhwmm.Simulation`): the core's one loop
    into one record kept between calls, so a run split anywhere records bitwise what
    :func:`simulate` records. The record is reserved here for the whole run."""

    def __new__(cls, config: dict[str, Any]) -> Simulation:
        """A collective run of a scenario dict (as :func:`simulate` takes) at step 0."""
    @staticmethod
    def single(config: dict[str, Any] | None = None) -> Simulation:
        """A run of one WMM alone (the keys of :func:`simulate_single`)."""
    def advance_to(
        self, t: float, callback: Callable[[], bool | None] | None = None, every: int = 1
    ) -> bool:
        """Runs the steps ending at or before ``t + dt/2`` without the GIL (a ``t`` past the
        end is clamped to the last step, which records the final state; a ``t`` before the
        current time raises ParameterError, NaN NonFiniteError). ``callback()`` runs with the
        GIL after every step whose number is a multiple of ``every``: True or None goes on,
        False stops (returns False; numpy bools count); anything else raises TypeError.
        Raises DivergenceError (as :func:`simulate`, ``result`` the dict so far; the run cannot
        go on) and RunInterrupted on Ctrl-C, also from a KeyboardInterrupt out of the callback
        (``result`` the dict so far; the run can go on)."""
    def result(self) -> _RunOutput:
        """A copy of everything recorded so far, with the meta of :func:`simulate` (``steps``
        the steps done); ``error`` if the run diverged."""
    @property
    def t(self) -> float:
        """Simulated time of the current state, s."""
    @property
    def step(self) -> int:
        """Steps done."""
    @property
    def steps(self) -> int:
        """Steps of the whole run."""
    @property
    def dt(self) -> float:
        """The control period, s."""
    @property
    def finished(self) -> bool:
        """Has the run recorded its last step?"""
    @property
    def n_agents(self) -> int:
        """Number of agents."""
    @property
    def q(self) -> _F64:
        """(N, 7) ((7,) for one WMM alone), a copy."""
    @property
    def nu(self) -> _F64:
        """(N, 4) ((4,) for one WMM alone), a copy."""
    @property
    def tau(self) -> _F64:
        """The torques of the last step (N, 4) ((4,) alone), zeros before the first."""
    @property
    def payload_pose(self) -> _F64 | None:
        """(3,); None without a payload."""
    @property
    def payload_twist(self) -> _F64 | None:
        """(3,); None without a payload."""
    @property
    def grasp_force(self) -> _F64 | None:
        """(N, 2) at the current state under the last step's torques (the record's
        ``wrist_force_raw`` at this step); None without a payload."""
