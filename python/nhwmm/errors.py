"""Exceptions of nhwmm. Every error raised by the Rust core maps to one of these.

All derive from :class:`NhwmmError`; the ones about bad input also derive from
:class:`ValueError`, so ``except ValueError`` works as users expect.
"""

from __future__ import annotations

from typing import Any


class NhwmmError(Exception):
    """Base class of every nhwmm error."""


class ParameterError(NhwmmError, ValueError):
    """A physical parameter is outside its range (non-positive mass, NaN inertia, ...)."""


class ShapeError(NhwmmError, ValueError):
    """An array has the wrong shape; the message says what was expected and what came."""


class NonFiniteError(NhwmmError, ValueError):
    """An input holds NaN or infinity."""


class ConfigError(NhwmmError, ValueError):
    """A scenario or parameter key is unknown, or its value has the wrong type."""


class ScenarioError(NhwmmError, ValueError):
    """A scenario is not physically possible (N < 2, coincident grasps, unreachable grasp ...)."""


class SingularError(NhwmmError, ArithmeticError):
    """A matrix that must be invertible is singular."""


class DivergenceError(NhwmmError, RuntimeError):
    """A simulation produced NaN, infinite or huge values and stopped.

    Attributes
    ----------
    time, step, quantity, agent
        Where it diverged: simulated time (s), step index, the quantity's name, the agent (or None).
    result
        A :class:`nhwmm.Result` with everything recorded up to the last good step.
    """

    def __init__(self, message: str, time: float, step: int, quantity: str,
                 agent: int | None = None, result: Any = None) -> None:
        super().__init__(message)
        self.time = time
        self.step = step
        self.quantity = quantity
        self.agent = agent
        self.result = result


class MemoryLimitError(ParameterError, MemoryError):
    """A record or buffer would not fit in memory; refused before allocating. The message names
    the size, the limit and the remedy (raise ``record_every``, shorten ``duration``, or raise
    the ``record_limit`` run setting / the ``NHWMM_RECORD_LIMIT`` environment variable). Both a
    :class:`ParameterError` (the settings ask too much) and a :class:`MemoryError`."""


class LinkageWarning(UserWarning):
    """A collective run's grasp layout is badly braced: the virtual linkage's condition number
    ``meta["linkage_condition"]`` exceeds ``nhwmm.simulate.LINKAGE_MAX_CONDITION`` (1e3) or its
    least bracing sine ``meta["linkage_min_bracing_sine"]`` is below
    ``nhwmm.simulate.LINKAGE_MIN_BRACING_SINE`` (0.05). The run completes; the message names the
    measure and the threshold."""


class ReachWarning(UserWarning):
    """Along a collective run's reference an arm comes near its singularity: the least
    ``|sin theta_2|`` of the inverse kinematics of the desired poses (``meta["reach_min_arm_sine"]``,
    the reach check's, for agent ``meta["reach_min_arm_sine_agent"]`` at
    ``meta["reach_min_arm_sine_time"]`` s) is below ``nhwmm.simulate.REACH_MIN_ARM_SINE`` (0.5:
    the elbow within 30 degrees of straight or folded), where the arm's own operational-space
    inertia becomes singular. The run completes; the message names the agent and the time."""


class AvoidanceWarning(UserWarning):
    """A run with collision avoidance had periods where an agent's base found no admissible
    motion (the obstacles and other bases it sensed, its arm's reach and its safety distance
    leave no acceleration, or its null space could not realize it): the signal
    ``avoidance_infeasible`` is set there and ``metrics()["avoidance_infeasible_time"]`` is the
    first such time. The run completes (unless the closed chain breaks); the message names the
    first time and agent."""


class RunInterrupted(KeyboardInterrupt):
    """A run was stopped by Ctrl-C (SIGINT) within about 50 ms; ``except KeyboardInterrupt``
    catches it. Not an :class:`NhwmmError`, so ``except Exception`` does not swallow Ctrl-C.

    Attributes
    ----------
    time, step
        Where the run stopped: simulated time (s) and steps done.
    result
        What was computed: for one run, a :class:`nhwmm.Result` of everything recorded up to the
        stop, its ``error`` set (``quantity`` ``"interrupted"``); for :func:`nhwmm.simulate_many`,
        a list of :class:`nhwmm.Result`, one per scenario, each partial or complete.
    """

    def __init__(self, message: str, time: float = float("nan"), step: int = 0,
                 result: Any = None) -> None:
        super().__init__(message)
        self.time = time
        self.step = step
        self.result = result
