"""Injected cases that the harness must report as failures: its self-test.

``python tests/fuzz/worker.py --injected ...`` (and ``run_corpus(..., injected=True)``) takes
case ``i`` from :data:`INJECTED` instead of the generated corpus. Each case is one failure kind
(the key), the last a control that passes; tests/test_fuzz.py checks that the harness names
every failure kind and accepts the control.
"""

from __future__ import annotations

import os
import time
from typing import Any

from fuzz.cases import Case


def _abort() -> Any:
    os.abort()


def _sleep() -> Any:
    time.sleep(3600.0)


def _nan() -> Any:
    return {"value": [1.0, float("nan")]}


def _foreign() -> Any:
    raise AttributeError("'NoneType' object has no attribute 'x'")


def _nan_in_meta() -> Any:
    import nhwmm
    r = nhwmm.simulate({"duration": 0.003})
    r.meta["linkage_condition"] = float("inf")
    return r


def _nan_in_metrics() -> Any:
    import nhwmm
    r = nhwmm.simulate({"duration": 0.003})
    metrics = r.metrics()
    r.metrics = lambda: dict(metrics, final_time=float("nan"))  # type: ignore[method-assign]
    return r


def _fine() -> Any:
    import nhwmm
    return nhwmm.simulate({"duration": 0.003})


INJECTED: list[tuple[str, Any]] = [
    ("crash", _abort),
    ("hang", _sleep),
    ("non-finite", _nan),
    ("unexpected-exception", _foreign),
    ("non-finite", _nan_in_meta),
    ("non-finite", _nan_in_metrics),
    ("ok", _fine),
]
"""(the failure kind the harness must report, or "ok"; the case's run)."""


def injected_case(seed: int, index: int) -> Case:
    """Case ``index`` of :data:`INJECTED` (``seed`` unused: the signature of ``make_case``)."""
    kind, run = INJECTED[index]
    return Case("injected", kind, f"injected {run.__name__}", run)
