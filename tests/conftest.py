"""Test-suite settings.

``NHWMM_REQUIRE_ALL=1`` (set by ``.ci/run``): a test or module skipped because an optional test
dependency (Pinocchio, mypy) cannot be imported fails instead, so that CI cannot pass by
silently skipping the reference checks.

``--fuzz-cases N`` / ``--fuzz-seed S`` (or env ``NHWMM_FUZZ_CASES`` / ``NHWMM_FUZZ_SEED``): the
size and seed of the fuzz corpus (tests/test_fuzz.py).

SIGINT: a runner that starts the tests from the background of a non-interactive shell hands
them SIGINT ignored (POSIX), Python then installs no handler, and every child process inherits
the ignore; the Ctrl-C tests (tests/test_hostile_core.py, test_cli_errors.py,
test_simulation.py) need it delivered, so the suite puts Python's own handler back.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Generator
from typing import Any

import pytest

pytest_plugins = ["pytester"]

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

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


def _count_while(run: Callable[[], object]) -> int:
    """How often another Python thread counts while ``run()`` runs. The interpreter's switch
    interval is raised so that the calling thread never hands the GIL over by itself: the other
    thread can only count while a native call has released it (holding the GIL, as a Python busy
    loop does, gives 0 or 1)."""
    during = [0]
    running = threading.Event()
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            if running.is_set():
                during[0] += 1
            time.sleep(0)  # hand the GIL back at once

    interval = sys.getswitchinterval()
    worker = threading.Thread(target=spin)
    worker.start()
    try:
        sys.setswitchinterval(5.0)
        running.set()
        run()
        running.clear()
    finally:
        sys.setswitchinterval(interval)
        stop.set()
        worker.join()
    return during[0]


@pytest.fixture
def count_while() -> Callable[[Callable[[], object]], int]:
    """:func:`_count_while`: counts of another thread while a call runs (GIL release tests)."""
    return _count_while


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
