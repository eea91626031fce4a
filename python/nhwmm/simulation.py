"""Step-by-step runs: a simulation advanced from Python in pieces, its state readable between them.

The stepping happens in the Rust core with the GIL released, through the same loop and the same
record as :func:`nhwmm.simulate`: a run split into any number of :meth:`Simulation.advance_to`
calls (with or without callbacks) records bitwise what one :func:`~nhwmm.simulate` call records.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _core
from .errors import DivergenceError, ParameterError, RunInterrupted
from .results import Result
from .scenarios import _plain, _short
from .simulate import ScenarioLike, _warn_linkage, _wrap_divergence, scenario_config

__all__ = ["Simulation"]

_MAX_EVERY = 2**63 - 1
"""The most steps between callbacks of :meth:`Simulation.advance_to` (a 64-bit count)."""


class Simulation:
    """A run stepped from Python: ``advance_to(t)``, read the state, go on, ``result()``.

    Parameters
    ----------
    scenario : Scenario, Mapping, str or os.PathLike
        As for :func:`nhwmm.simulate`. :meth:`single` makes a run of one WMM alone.

    Raises
    ------
    ConfigError, ScenarioError, ParameterError
        The scenario is invalid.
    MemoryLimitError
        The record would not fit (it is reserved here, for the whole run, as :func:`simulate`
        does).

    Examples
    --------
    >>> import nhwmm
    >>> sim = nhwmm.Simulation(nhwmm.paper_case1().replace(duration=1.0))
    >>> sim.advance_to(0.5)
    True
    >>> sim.step, sim.q.shape
    (500, (2, 7))
    >>> sim.advance_to(1.0)
    True
    >>> sim.result().n_samples
    1001
    """

    def __init__(self, scenario: ScenarioLike) -> None:
        self._init(_core.Simulation(scenario_config(scenario)))

    @classmethod
    def single(cls, **config: Any) -> Simulation:
        """A step-by-step run of one WMM alone (the keys of :func:`nhwmm.simulate_single`).

        Its views have no agent axis (``q`` is ``(7,)``) and no payload (``payload_pose``,
        ``payload_twist`` and ``grasp_force`` are ``None``), as its results have.
        """
        sim = cls.__new__(cls)
        sim._init(_core.Simulation.single(_plain(config)))
        return sim

    def _init(self, core: _core.Simulation) -> None:
        self._core = core
        self._wall_time = 0.0
        _warn_linkage(core.result()["meta"], stacklevel=4)

    def advance_to(
        self,
        t: float,
        callback: Callable[[Simulation], bool | None] | None = None,
        every: int = 1,
    ) -> bool:
        """Runs the steps ending at or before ``t + dt/2``.

        A ``t`` beyond the scenario's ``duration`` is clamped: the run goes to its last step and
        records the final state (:attr:`finished` becomes True); later calls do nothing. A
        ``t`` more than ``dt/2`` before the current time is refused. The GIL is released while
        stepping.

        Parameters
        ----------
        t : float
            Simulated time to reach, s.
        callback : callable, optional
            ``callback(sim)`` after every step whose number is a multiple of ``every`` (with
            the GIL; it can read the views). True or None goes on, False stops the run there
            (numpy bools count; any other value raises TypeError).
            An exception it raises propagates, the simulation at the step reached (a
            KeyboardInterrupt, Ctrl-C while it runs, as :class:`RunInterrupted`).
        every : int
            Steps between callbacks, at least 1.

        Returns
        -------
        bool
            False if the callback stopped the run, True otherwise.

        Raises
        ------
        DivergenceError
            The run diverged; its ``result`` holds everything recorded up to then. The
            simulation cannot go on (later calls raise it again).
        RunInterrupted
            Ctrl-C; its ``result`` holds everything recorded so far. The simulation stays at
            the step it reached and can go on.
        ParameterError
            ``t`` more than ``dt/2`` before the current time, ``every`` below 1 or above
            2**63 - 1.
        TypeError
            ``callback`` is not callable (refused before any step)
        NonFiniteError
            ``t`` is NaN.
        """
        if callback is not None and not callable(callback):
            # before any step (the core would take one, then fail calling it)
            raise TypeError(f"advance_to: callback must be callable, got "
                            f"{type(callback).__name__}")
        if (isinstance(every, (int, np.integer)) and not isinstance(every, bool)
                and int(every) > _MAX_EVERY):
            raise ParameterError(f"advance_to: every = {_short(int(every))}: at most "
                                 f"{_MAX_EVERY} steps between callbacks")
        wrapped = None if callback is None else (lambda: callback(self))
        start = time.perf_counter()
        try:
            return self._core.advance_to(t, wrapped, every)
        except DivergenceError as e:
            _wrap_divergence(e, self._wall_time + time.perf_counter() - start)
            raise
        except RunInterrupted as e:
            if isinstance(e.result, dict):
                wall = self._wall_time + time.perf_counter() - start
                e.result = Result.from_core(e.result, wall_time=wall)
            raise
        finally:
            self._wall_time += time.perf_counter() - start

    def result(self) -> Result:
        """Everything recorded so far (copies), with the signals and meta of
        :func:`nhwmm.simulate`; ``wall_time`` is the time spent in :meth:`advance_to`.

        Samples are taken at the start of every ``record_every``-th step and at the end of the
        run, so a run not yet finished has no sample of its current state (read the views for
        it). A diverged run's result has ``error`` set.
        """
        return Result.from_core(self._core.result(), wall_time=self._wall_time)

    # ---- the current state (copies) ---------------------------------------------------------

    @property
    def t(self) -> float:
        """Simulated time of the current state, s (``step * dt``)."""
        return self._core.t

    @property
    def step(self) -> int:
        """Steps done."""
        return self._core.step

    @property
    def steps(self) -> int:
        """Steps of the whole run (``round(duration / dt)``)."""
        return self._core.steps

    @property
    def dt(self) -> float:
        """The control period, s."""
        return self._core.dt

    @property
    def finished(self) -> bool:
        """True once the last step and the final state are recorded."""
        return self._core.finished

    @property
    def n_agents(self) -> int:
        """Number of agents (1 for a WMM alone)."""
        return self._core.n_agents

    @property
    def payload_pose(self) -> NDArray[np.float64] | None:
        """The payload's pose ``[x_o, y_o, psi]`` (3,), m and rad; None without a payload."""
        return self._core.payload_pose

    @property
    def payload_twist(self) -> NDArray[np.float64] | None:
        """The payload's twist (3,), m/s and rad/s; None without a payload."""
        return self._core.payload_twist

    @property
    def q(self) -> NDArray[np.float64]:
        """Every agent's ``q`` (N, 7) (``(7,)`` for a WMM alone)."""
        return self._core.q

    @property
    def nu(self) -> NDArray[np.float64]:
        """Every agent's ``nu`` (N, 4) (``(4,)`` for a WMM alone)."""
        return self._core.nu

    @property
    def tau(self) -> NDArray[np.float64]:
        """The motor torques of the last step (N, 4), N m, held over it (zeros before the
        first step); ``(4,)`` for a WMM alone."""
        return self._core.tau

    @property
    def grasp_force(self) -> NDArray[np.float64] | None:
        """The grasp forces (N, 2), N, world frame, at the current state under the torques of
        the last step: what the wrist sensors read next (the record's ``wrist_force_raw`` at
        this step; its ``grasp_force`` at this step is evaluated with the step's own torques
        when the step runs). None without a payload."""
        return self._core.grasp_force

    def __repr__(self) -> str:
        return (
            f"<nhwmm.Simulation: step {self.step} of {self.steps}, "
            f"t = {self.t:g} s{', finished' if self.finished else ''}>"
        )
