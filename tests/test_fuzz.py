"""The fuzz suite: seeded hostile inputs through the Python API and the command line.

The corpus (default 10,000 cases, seed 7; ``pytest tests/test_fuzz.py --fuzz-cases 20000
--fuzz-seed 3`` or env ``NHWMM_FUZZ_CASES`` / ``NHWMM_FUZZ_SEED`` for others) runs in worker
processes (one per core) under a 3 GB address-space limit and a 30 s timeout per case. The test
fails on any crash (a signal, an abort), hang (timeout), PanicException, non-finite value in a
returned array or result, unexpected CLI exit code, or an exception other than the project's
errors (nhwmm.NhwmmError subclasses), MemoryError and KeyboardInterrupt. It judges the whole
corpus, prints a summary table (cases per category, failures per kind) and names each failing
case with the command that reproduces it in one process:

    python tests/fuzz/worker.py --seed 7 --case INDEX

The generator is tests/fuzz/cases.py; what counts as a failure is in docs/errors.md.
"""

from __future__ import annotations

import os
import random

import pytest

from fuzz import cases
from fuzz.harness import run_corpus


def test_fuzz_corpus(fuzz_cases: int, fuzz_seed: int) -> None:
    report = run_corpus(fuzz_seed, fuzz_cases, workers=min(2, os.cpu_count() or 1))
    print("\n" + report.summary())
    assert len(report.answers) == fuzz_cases
    assert not report.failures, (
        f"{len(report.failures)} failing cases\n{report.summary()}\n{report.failure_text()}"
    )


def test_cases_are_reproducible() -> None:
    # a case is a pure function of (seed, index): what the failure message's command relies on
    for index in (0, 17, 1234):
        a, b = cases.make_case(7, index), cases.make_case(7, index)
        assert (a.category, a.target, a.detail) == (b.category, b.target, b.detail)
        for c in (a, b):
            for clean in c.cleanup:
                clean()


def test_corpus_reaches_every_category_and_key() -> None:
    # the default corpus exercises every category, and the keys come from the presets and
    # WmmParams (a field added later is among them without editing the generator)
    seen = set()
    for index in range(2000):
        rng = random.Random(f"nhwmm-fuzz:7:{index}")
        builders, weights = zip(*cases.CATEGORIES)
        seen.add(rng.choices(builders, weights=weights)[0].__name__)
    assert seen == {b.__name__ for b, _ in cases.CATEGORIES}
    paths = {cases.dotted(p) for p in cases.preset_paths()["case1"]}
    import nhwmm
    for f in nhwmm.WmmParams.field_names():
        assert f"agents.0.params.{f}" in paths and f"agents.1.model.{f}" in paths
    assert {"dt", "duration", "payload.mass", "control.internal_force", "agents.0.grasp"} <= paths
    assert {"record_limit", "closure_limit", "divergence_limit"} <= paths


def test_the_harness_reports_each_injected_failure() -> None:
    # an abort, a hang past the timeout, a NaN returned, a foreign exception, a non-finite
    # Result.meta entry and metrics() value: each must be a failure of its kind (the harness
    # replacing the worker after the crash and the hang), and the control case must pass
    from fuzz.injected import INJECTED
    report = run_corpus(0, len(INJECTED), workers=1, timeout=5.0, injected=True)
    by_index = {a["index"]: a for a in report.answers}
    assert sorted(by_index) == list(range(len(INJECTED)))
    for index, (kind, run) in enumerate(INJECTED):
        answer = by_index[index]
        if kind == "ok":
            assert answer["ok"], answer
        else:
            assert not answer["ok"] and answer["kind"] == kind, (run.__name__, answer)
    assert report.restarts == 2
    details = [a.get("detail", "") for a in report.failures]
    assert "killed by SIGABRT" in details[0] and "within 5 s" in details[1]
    assert ".meta['linkage_condition'] is inf" in details[4]
    assert ".metrics()['final_time'] is nan" in details[5]
    summary = report.summary()
    for counted in ("non-finite 3", "crash 1", "hang 1", "unexpected-exception 1"):
        assert counted in summary, summary


def test_the_judge_allows_only_the_documented_infinity():
    """`clearance_obstacle` is +inf in a run without obstacles (docs/results.md): the judge lets
    that pass, and still reports NaN or -inf there, or +inf in any other signal."""
    import numpy as np

    import nhwmm
    from fuzz.worker import non_finite

    r = nhwmm.simulate({"duration": 0.02, "control": {"avoidance": "on"}})
    assert np.isposinf(r.signals["clearance_obstacle"]).all()
    assert non_finite(r) is None
    for name, bad in (("clearance_obstacle", np.nan), ("clearance_obstacle", -np.inf),
                      ("clearance_agents", np.inf)):
        signals = dict(r.signals)
        signals[name] = signals[name].copy()
        signals[name][0, 0] = bad
        broken = nhwmm.Result(signals, r.meta, r.error, r.wall_time)
        found = non_finite(broken)
        assert found is not None and name in found, (name, bad, found)
