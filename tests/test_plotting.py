"""Figures: error panels on a log scale, and case I and II overlaid."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import nhwmm  # noqa: E402
from nhwmm.plotting import plot_agent, plot_case_comparison, plot_errors_case2, plot_payload  # noqa: E402


@pytest.fixture(scope="module")
def runs() -> list[nhwmm.Result]:
    return nhwmm.simulate_many([nhwmm.paper_case1().replace(duration=6.0, record_every=10),
                                nhwmm.paper_case2().replace(duration=6.0, record_every=10)])


def test_error_panels_are_logarithmic(runs: list[nhwmm.Result]) -> None:
    r = runs[0]
    for draw, panels in ((plot_payload, [1]), (plot_agent, [1]), (plot_errors_case2, [0, 1])):
        fig, axes = draw(r)
        assert [axes[k].get_yscale() for k in panels] == ["log"] * len(panels), draw.__name__
        plt.close(fig)
    fig, axes = plot_payload(r, log=False)
    assert axes[1].get_yscale() == "linear"
    plt.close(fig)


def test_case_comparison_overlays_both_cases(runs: list[nhwmm.Result]) -> None:
    fig, (a, b, c) = plot_case_comparison(runs)
    assert a.get_yscale() == "log" and c.get_yscale() == "log"
    names = [line.get_label() for line in a.get_lines()]
    assert names == ["case1", "case2"]
    # the drawn payload errors: case II's stays well above case I's after 4 s
    (t1, e1), (t2, e2) = (line.get_data() for line in a.get_lines())
    late1, late2 = np.asarray(t1) >= 4.0, np.asarray(t2) >= 4.0
    assert np.median(np.asarray(e2)[late2]) > 10 * np.median(np.asarray(e1)[late1])
    plt.close(fig)
