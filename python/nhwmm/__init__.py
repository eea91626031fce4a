"""nhwmm: a collective of nonholonomic wheeled mobile manipulators carrying one payload.

The physics and control run in Rust (``nhwmm._core``); this package builds scenarios, runs them
and shows the results.

Examples
--------
>>> import nhwmm
>>> result = nhwmm.simulate(nhwmm.paper_case1().replace(duration=2.0))
>>> result.metrics()["initial_payload_error"]  # doctest: +ELLIPSIS
0.0707...

Figures and animations live in :mod:`nhwmm.plotting` and :mod:`nhwmm.animation`; tables in
:mod:`nhwmm.tables` (``Result.to_pandas``), the Rerun viewer in :mod:`nhwmm.viewer`.
"""

from __future__ import annotations

from . import errors, obstacles, trajectories
from ._core import (
    AgentController,
    Wmm,
    WmmParams,
    __version__,
    grasp_description,
    internal_forces,
)
from .obstacles import plan_path
from .errors import (
    AvoidanceWarning,
    ConfigError,
    DivergenceError,
    LinkageWarning,
    MemoryLimitError,
    NhwmmError,
    NonFiniteError,
    ParameterError,
    ReachWarning,
    RunInterrupted,
    ScenarioError,
    ShapeError,
    SingularError,
)
from .results import Result
from .scenarios import Scenario, formation, paper_case1, paper_case2, paper_case2_adaptive
from .simulate import simulate, simulate_many, simulate_single
from .simulation import Simulation
from .sweep import sweep
from .tables import units_table
from .viewer import view

__all__ = [
    "trajectories",
    "obstacles",
    "plan_path",
    "AgentController",
    "Wmm",
    "WmmParams",
    "errors",
    "NhwmmError",
    "ParameterError",
    "ShapeError",
    "NonFiniteError",
    "ConfigError",
    "ScenarioError",
    "SingularError",
    "DivergenceError",
    "MemoryLimitError",
    "RunInterrupted",
    "LinkageWarning",
    "ReachWarning",
    "AvoidanceWarning",
    "__version__",
    "Scenario",
    "paper_case1",
    "paper_case2",
    "paper_case2_adaptive",
    "formation",
    "simulate",
    "simulate_many",
    "simulate_single",
    "Simulation",
    "sweep",
    "Result",
    "units_table",
    "view",
    "grasp_description",
    "internal_forces",
]
