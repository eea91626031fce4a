"""pytest options of nhwmm's suite: the size and seed of the fuzz corpus (tests/test_fuzz.py)."""

from __future__ import annotations

import os

import pytest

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
