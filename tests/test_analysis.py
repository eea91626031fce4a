"""``python -m nhwmm.analysis``: the force-loop thresholds the one-period-delay analysis predicts
bracket the ones the simulation shows, for both force feedforward forms."""

from __future__ import annotations

import math

import pytest

import nhwmm
from nhwmm import analysis


@pytest.fixture(scope="module")
def lam() -> tuple[float, float]:
    return analysis.lambda_range(nhwmm.paper_case1())


def test_lambda_is_the_recorded_end_effector_inertia_along_the_bar(lam: tuple[float, float]) -> None:
    lo, hi = lam
    # measured: 2.27 .. 2.59 kg over case I (the arm's configuration changes little)
    assert 1.0 < lo < hi < 1.5 * lo < 5.0


def test_predicted_thresholds() -> None:
    # unfiltered: 1 / lambda and 2 / lambda; filtered, (1 + a) / ((1 - a) lambda) and 2 / ((1 - a) lambda)
    p = analysis.predicted_thresholds(2.0, 1e-3, 0.0)
    assert p == {"desired": 0.5, "measured": 1.0}
    a = math.exp(-0.1)
    p = analysis.predicted_thresholds(2.0, 1e-3, 0.01)
    assert p["desired"] == pytest.approx((1 + a) / ((1 - a) * 2.0), rel=1e-14)
    assert p["measured"] == pytest.approx(2.0 / ((1 - a) * 2.0), rel=1e-14)


@pytest.mark.parametrize("form", analysis.FORCE_FORMS)
def test_observed_unfiltered_threshold_lies_in_the_predicted_range(
    lam: tuple[float, float], form: str
) -> None:
    lo, hi = lam
    dt = 1e-3
    stable_below = analysis.predicted_thresholds(hi, dt, 0.0)[form]
    unstable_above = analysis.predicted_thresholds(lo, dt, 0.0)[form]
    trial = nhwmm.paper_case1().replace(duration=3.0)
    seen = analysis.observed_threshold(trial, form, 0.0, upper=2.0 * unstable_above, iterations=8)
    # measured: desired 0.42 in 0.39 .. 0.44; measured 0.83 in 0.77 .. 0.88
    assert stable_below <= seen <= unstable_above, (stable_below, seen, unstable_above)


def test_command_prints_the_range_and_thresholds(capsys: pytest.CaptureFixture[str]) -> None:
    assert analysis.main(["force-loop", "--duration", "2", "--filter-times", "0"]) == 0
    out = capsys.readouterr().out
    assert "lambda" in out and "desired" in out and "measured" in out
