"""nhwmm: a collective of nonholonomic wheeled mobile manipulators carrying one payload.

The physics and control run in Rust (``nhwmm._core``); this package builds scenarios, runs them
and shows the results.
"""

from __future__ import annotations

from . import errors
from ._core import Wmm, WmmParams, __version__
from .errors import (
    ConfigError,
    DivergenceError,
    NhwmmError,
    NonFiniteError,
    ParameterError,
    ScenarioError,
    ShapeError,
    SingularError,
)

__all__ = [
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
    "__version__",
]
