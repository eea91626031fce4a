"""The Rerun viewer: a result written as an ``.rrd`` file reads back, with Rerun's own reader, with
the entities, rows and values logged."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import nhwmm

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

TIMED = ["world/agents/bases", "world/agents/arms", "world/agents/grasp_forces",
         "world/payload/outline", "world/payload/center", "series/payload_error",
         "series/ee_error", "series/internal_force", "series/internal_force_desired"]
STATIC = ["world/agents/desired_paths", "world/payload/desired_path"]


@pytest.fixture(scope="module")
def formation3():
    return nhwmm.simulate(nhwmm.formation(3).replace(duration=0.5, record_every=10),
                          progress=False)


def _chunks(path):
    rows, chunks = {}, {}
    for chunk in RrdReader(path).stream():
        entity = str(chunk.entity_path).lstrip("/")
        rows[entity] = rows.get(entity, 0) + chunk.num_rows
        chunks.setdefault(entity, []).append(chunk)
    return rows, chunks


def _column(chunks, suffix):
    """The values of the first column whose name ends with ``suffix``, concatenated over the
    chunks, one list per row."""
    out = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if n.endswith(suffix)]
        assert names, batch.schema.names
        out += batch.column(names[0]).to_pylist()
    return out


def test_rrd_reads_back_with_every_entity_and_row(formation3, tmp_path):
    path = nhwmm.view(formation3, save=tmp_path / "run.rrd")
    assert path == tmp_path / "run.rrd" and path.stat().st_size > 0
    rows, chunks = _chunks(path)
    for entity in TIMED:
        assert rows.get(entity) == formation3.n_samples, (entity, rows)
    for entity in STATIC:
        assert rows.get(entity) == 1, (entity, rows)
    (store,) = [s for s in RrdReader(path).recordings()]
    assert store.application_id == "nhwmm"


def test_rrd_holds_the_recorded_positions_and_forces(formation3, tmp_path):
    path = nhwmm.view(formation3, save=tmp_path / "run.rrd")
    _, chunks = _chunks(path)
    bases = _column(chunks["world/agents/bases"], "positions")
    assert len(bases) == formation3.n_samples
    k = formation3.n_samples - 1
    # Rerun stores positions as float32
    np.testing.assert_allclose(np.array(bases[k]), formation3.q[k, :, :2], rtol=0, atol=1e-5)
    vectors = _column(chunks["world/agents/grasp_forces"], "vectors")
    np.testing.assert_allclose(np.array(vectors[k]),
                               nhwmm.viewer.FORCE_SCALE * formation3.grasp_force[k],
                               rtol=1e-6, atol=1e-6)
    err = _column(chunks["series/payload_error"], "scalars")
    np.testing.assert_allclose(np.ravel(err), formation3.payload_error(), rtol=1e-12)
    forces = _column(chunks["series/internal_force"], "scalars")
    assert len(forces[0]) == formation3.meta["n_internal"]
    np.testing.assert_allclose(np.array(forces), formation3.internal_force, rtol=1e-12)


def test_single_wmm_results_log_their_agent_only(tmp_path):
    single = nhwmm.simulate_single(duration=0.2, record_every=10, progress=False)
    rows, _ = _chunks(nhwmm.view(single, save=tmp_path / "s.rrd"))
    assert rows["world/agents/bases"] == single.n_samples
    assert rows["series/ee_error"] == single.n_samples
    assert not any(e.startswith("world/payload") for e in rows)


def test_simulate_viewer_option_and_the_view_command(tmp_path):
    scenario = nhwmm.paper_case1().replace(duration=0.2, record_every=20)
    result = nhwmm.simulate(scenario, progress=False, viewer=tmp_path / "a.rrd")
    rows, _ = _chunks(tmp_path / "a.rrd")
    assert rows["world/payload/center"] == result.n_samples
    result.save_npz(tmp_path / "result.npz")
    p = subprocess.run([sys.executable, "-m", "nhwmm", "view", str(tmp_path / "result.npz"),
                        "--save", str(tmp_path / "b.rrd")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines() == ["wrote:", f"  {tmp_path / 'b.rrd'}"]
    assert _chunks(tmp_path / "b.rrd")[0] == rows
    p = subprocess.run([sys.executable, "-m", "nhwmm", "run", "case1", "--duration", "0.2",
                        "--record-every", "20", "--no-animation", "--out", str(tmp_path / "o"),
                        "--rrd", str(tmp_path / "c.rrd")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.rstrip().endswith(str(tmp_path / "c.rrd"))
    assert _chunks(tmp_path / "c.rrd")[0] == rows
    single = nhwmm.simulate_single(duration=0.1, record_every=10, progress=False,
                                   viewer=tmp_path / "s.rrd")
    assert _chunks(tmp_path / "s.rrd")[0]["series/ee_error"] == single.n_samples


def test_obstacles_and_clearances_are_logged(tmp_path):
    from nhwmm import obstacles

    moving = obstacles.circle((1.0, 1.2), 0.2, velocity=(-0.1, 0.0))
    wall = obstacles.polygon([[1.0, -1.0], [1.5, -1.0], [1.5, -1.5], [1.0, -1.5]])
    r = nhwmm.simulate(nhwmm.paper_case1().replace(duration=0.5, record_every=10,
                                                   obstacles=[moving, wall]), progress=False)
    rows, chunks = _chunks(nhwmm.view(r, save=tmp_path / "o.rrd"))
    assert rows["world/obstacles/0"] == r.n_samples  # moving: one outline per sample
    assert rows["world/obstacles/1"] == 1  # fixed: static
    assert rows["series/clearance_obstacle"] == r.n_samples
    clear = _column(chunks["series/clearance_obstacle"], "scalars")
    np.testing.assert_allclose(np.array(clear), r["clearance_obstacle"], rtol=1e-12)
