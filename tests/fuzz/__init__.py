"""The fuzz suite of nhwmm: seeded hostile inputs through the Python API and the command line.

- :mod:`fuzz.cases`: the generator. Case ``(seed, index)`` is a pure function of both numbers,
  drawn from the keys of the resolved presets and the fields of ``WmmParams`` (so keys added
  later are fuzzed too).
- :mod:`fuzz.worker`: runs cases in a child process under a memory limit; also the command that
  reproduces one case: ``python tests/fuzz/worker.py --seed S --case I``.
- :mod:`fuzz.harness`: hands cases to worker processes (one per core), restarts a worker after a
  crash or a timeout, collects every failure and prints a summary table.

The pytest entry is ``tests/test_fuzz.py``; see docs/errors.md for what counts as a failure.
"""
