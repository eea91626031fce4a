"""``NHWMM_REQUIRE_ALL=1`` turns a skip for a missing optional dependency into a failure."""

from __future__ import annotations

from pathlib import Path

import pytest

CONFTEST = (Path(__file__).parent / "conftest.py").read_text()
MISSING_AT_IMPORT = """
import pytest
pytest.importorskip("nhwmm_no_such_module")
def test_x():
    pass
"""
MISSING_IN_TEST = """
import pytest
def test_x():
    pytest.importorskip("nhwmm_no_such_module")
def test_other_skip():
    pytest.skip("not a missing dependency")
"""


@pytest.mark.parametrize("require", ["1", ""])
def test_missing_dependency_fails_only_when_required(
    pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch, require: str
) -> None:
    monkeypatch.setenv("NHWMM_REQUIRE_ALL", require)
    pytester.makeconftest(CONFTEST)
    pytester.makepyfile(test_a=MISSING_AT_IMPORT, test_b=MISSING_IN_TEST)
    r = pytester.runpytest("-p", "no:cacheprovider", "--continue-on-collection-errors")
    if require:
        # the module-level skip is a collection error, the in-test one a failure; other skips stay
        r.assert_outcomes(failed=1, errors=1, skipped=1)
    else:
        r.assert_outcomes(skipped=3)
