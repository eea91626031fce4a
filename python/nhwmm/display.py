"""Showing a result: the metrics with their units as text rows (the command line) or an HTML table
with figure thumbnails (Jupyter's ``_repr_html_``).

A per-agent metric of more than :data:`FULL_AGENTS` agents is summarized as its maximum and median
over the agents (the full lists are in ``Result.metrics()`` and the CLI's ``metrics.json``).
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .results import Result

__all__ = ["FULL_AGENTS", "METRIC_UNITS", "metric_rows", "figure_png", "result_html"]

FULL_AGENTS = 8
"""Up to this many agents, per-agent metrics are shown agent by agent."""

METRIC_UNITS: dict[str, str] = {
    "name": "",
    "final_time": "s",
    "samples": "",
    "steps": "",
    "diverged": "",
    "real_time_factor": "1",
    "initial_ee_error": "m",
    "initial_base_error": "m",
    "ee_max_error_after_4s": "m",
    "base_max_error_after_4s": "m",
    "initial_payload_error": "m",
    "payload_error_2s": "m",
    "payload_error_2s_fraction": "1",
    "payload_error_4s": "m",
    "payload_error_4s_fraction": "1",
    "payload_rms_error_after_4s": "m",
    "internal_force_peak_error": "N",
    "internal_force_peak_error_after_4s": "N",
    "internal_force_settled_error": "N",
    "payload_mass_estimate_final": "kg",
    "payload_inertia_estimate_final": "kg m^2",
    "max_closure_residual": "m",
    "min_clearance_obstacle": "m",
    "min_clearance_agents": "m",
    "avoidance_active_time": "s",
    "avoidance_infeasible_time": "s",
}
"""Unit of every metric of :meth:`Result.metrics` (``1``: a ratio; empty: a count or a name)."""


def fmt(v: Any) -> str:
    """A metric value as text (``n/a`` for None, 6 significant digits for floats)."""
    if v is None:
        return "n/a"
    if isinstance(v, (bool, int, str)):
        return str(v)
    if isinstance(v, float):
        return f"{v:.6g}"
    return ", ".join(fmt(x) for x in v)


def metric_rows(metrics: dict[str, Any], full_agents: int = FULL_AGENTS
                ) -> list[tuple[str, str, str]]:
    """``(name, value text, unit)`` per metric; per-agent lists longer than ``full_agents``
    become ``max ..., median ... (over N agents)``."""
    rows = []
    for key, v in metrics.items():
        if isinstance(v, (list, tuple)) and len(v) > full_agents:
            known = [x for x in v if x is not None]
            text = (f"max {fmt(float(np.max(known)))}, median {fmt(float(np.median(known)))} "
                    f"(over {len(v)} agents)" if known else "n/a")
        else:
            text = fmt(v)
        rows.append((key, text, METRIC_UNITS.get(key, "")))
    return rows


def figure_png(fig: Figure, dpi: int = 60) -> bytes:
    """The figure as PNG bytes; the figure is closed."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buf.getvalue()


def _thumbnails(result: Result) -> list[tuple[str, Callable[[], Any]]]:
    from . import plotting

    if result.n_samples < 2:
        return []
    if not result.is_collective:
        return [("single WMM", lambda: plotting.plot_single(result))]
    return [("payload", lambda: plotting.plot_payload(result)),
            ("internal forces", lambda: plotting.plot_internal_force(result))]


def result_html(result: Result) -> str:
    """HTML of a result: its repr, the metrics table (with units) and figure thumbnails."""
    from matplotlib.figure import Figure

    rows = "".join(
        f"<tr><td style='text-align:left'>{html.escape(k)}</td>"
        f"<td style='text-align:right'>{html.escape(v)}</td><td>{html.escape(u)}</td></tr>"
        for k, v, u in metric_rows(result.metrics()))
    images = []
    for title, draw in _thumbnails(result):
        fig = draw()[0]
        if isinstance(fig, Figure):
            data = base64.b64encode(figure_png(fig)).decode("ascii")
            images.append(f"<img alt='{html.escape(title)}' title='{html.escape(title)}' "
                          f"src='data:image/png;base64,{data}' style='max-height:220px'/>")
    error = (f"<p style='color:#b00'>{html.escape(str(result.error.get('message', '')))}</p>"
             if result.error else "")
    return (f"<div class='nhwmm-result'><p><code>{html.escape(repr(result))}</code></p>{error}"
            "<table><thead><tr><th>metric</th><th>value</th><th>unit</th></tr></thead>"
            f"<tbody>{rows}</tbody></table><div>{''.join(images)}</div></div>")
