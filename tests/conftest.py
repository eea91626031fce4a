"""Test-suite settings.

``NHWMM_REQUIRE_ALL=1`` (set by ``.ci/run``): a test or module skipped because an optional test
dependency (Pinocchio, mypy) cannot be imported fails instead, so that CI cannot pass by
silently skipping the reference checks.
"""

from __future__ import annotations

import os
from collections.abc import Generator
from typing import Any

import pytest

pytest_plugins = ["pytester"]

_MISSING = "could not import"


def _required() -> bool:
    return os.environ.get("NHWMM_REQUIRE_ALL", "") not in ("", "0")


def _fail_missing_dependency(report: Any) -> None:
    if _required() and report.skipped and _MISSING in str(report.longrepr):
        report.outcome = "failed"
        report.longrepr = (f"NHWMM_REQUIRE_ALL is set and an optional test dependency is "
                           f"missing: {report.longrepr}")


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector) -> Generator[None, Any, None]:
    outcome = yield
    _fail_missing_dependency(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Generator[None, Any, None]:
    outcome = yield
    _fail_missing_dependency(outcome.get_result())
