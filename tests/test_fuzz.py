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
