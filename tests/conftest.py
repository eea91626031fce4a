"""Test-suite settings.

``NHWMM_REQUIRE_ALL=1`` (set by ``.ci/run``): a test or module skipped because an optional test
dependency (Pinocchio, mypy) cannot be imported fails instead, so that CI cannot pass by
silently skipping the reference checks.

``--fuzz-cases N`` / ``--fuzz-seed S`` (or env ``NHWMM_FUZZ_CASES`` / ``NHWMM_FUZZ_SEED``): the
size and seed of the fuzz corpus (tests/test_fuzz.py).
"""

from __future__ import annotations

import os
from collections.abc import Generator
from typing import Any

import pytest

pytest_plugins = ["pytester"]

_MISSING = "could not import"

DEFAULT_FUZZ_CASES = 10000
DEFAULT_FUZZ_SEED = 7


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--fuzz-cases", type=int, default=None,
                     help="cases of the fuzz corpus (default: env NHWMM_FUZZ_CASES or "
                          f"{DEFAULT_FUZZ_CASES})")
    parser.addoption("--fuzz-seed", type=int, default=None,
                     help=f"seed of the fuzz corpus (default: env NHWMM_FUZZ_SEED or "
                          f"{DEFAULT_FUZZ_SEED})")


@pytest.fixture
def fuzz_cases(request: pytest.FixtureRequest) -> int:
    given = request.config.getoption("--fuzz-cases")
    return int(given if given is not None else
               os.environ.get("NHWMM_FUZZ_CASES", DEFAULT_FUZZ_CASES))


@pytest.fixture
def fuzz_seed(request: pytest.FixtureRequest) -> int:
    given = request.config.getoption("--fuzz-seed")
    return int(given if given is not None else
               os.environ.get("NHWMM_FUZZ_SEED", DEFAULT_FUZZ_SEED))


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
