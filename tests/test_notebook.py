"""The example notebook runs top to bottom, and a result shows itself in Jupyter."""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "quickstart.ipynb"


def test_quickstart_notebook_executes_and_shows_the_result(tmp_path):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    html = [o["data"]["text/html"] for o in outputs
            if o.output_type == "execute_result" and "text/html" in o.get("data", {})]
    # the result's own view: metrics with units and inline thumbnails
    assert any("nhwmm-result" in h and "initial_payload_error" in h
               and "data:image/png;base64," in h for h in html)
    # the pandas table with the coordinate names
    assert any("theta_r" in h and "theta_2" in h for h in html)
    # the inline animation (matplotlib's JavaScript player)
    assert any("<script" in h and "anim" in h.lower() for h in html)
    # the figures of 24 agents
    assert any("image/png" in o.get("data", {}) for o in outputs)
