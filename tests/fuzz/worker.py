"""Runs fuzz cases in this process and judges each outcome.

As a worker of the harness (``--serve``): reads case indices from stdin, one a line, and answers
each with one JSON line on its original stdout (what the cases print goes to /dev/null) under a
memory limit (``RLIMIT_AS``, ``--memory-gb``, default 3).

To reproduce one case (the failure message prints this command)::

    python tests/fuzz/worker.py --seed SEED --case INDEX

which prints the case, runs it in this process and shows the traceback of an unexpected
exception.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: makes `fuzz` importable

import numpy as np  # noqa: E402

from fuzz.cases import Case, cli_exit_codes, make_case, show  # noqa: E402
from fuzz.injected import injected_case  # noqa: E402

import nhwmm  # noqa: E402
from nhwmm.results import Result  # noqa: E402

ACCEPTED = (nhwmm.NhwmmError, MemoryError, KeyboardInterrupt)
"""Exceptions a case may end with (besides a case's own ``allow``)."""


#: Signals whose documented values include +inf (docs/results.md): the clearance to the nearest
#: obstacle of a run without obstacles. NaN and -inf in them still fail a case.
INFINITE_WHEN_DOCUMENTED = frozenset({"clearance_obstacle"})


def non_finite(value: Any, where: str = "result", depth: int = 0) -> str | None:
    """The first place in a returned value that holds NaN or infinity, or None (the +inf a
    signal of :data:`INFINITE_WHEN_DOCUMENTED` documents excepted)."""
    if depth > 8:
        return None
    if isinstance(value, Result):
        signals = {k: (np.where(np.isposinf(v), 0.0, v) if k in INFINITE_WHEN_DOCUMENTED else v)
                   for k, v in value.signals.items()}
        found = (non_finite(signals, where + ".signals", depth + 1)
                 or non_finite(value.meta, where + ".meta", depth + 1))
        if found:
            return found
        try:
            metrics = value.metrics()
        except Exception as e:  # noqa: BLE001 -- a result whose metrics fail is a defect
            return f"{where}.metrics() raised {type(e).__name__}: {e}"
        return non_finite(metrics, where + ".metrics()", depth + 1)
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc" and not np.isfinite(value).all():
            bad = np.argwhere(~np.isfinite(value))
            return f"{where}{list(bad[0]) if bad.size else ''} is {value[tuple(bad[0])]!r}"
        return None
    if isinstance(value, (float, np.floating)):
        return None if math.isfinite(value) else f"{where} is {value!r}"
    if isinstance(value, Mapping):
        for k, v in value.items():
            found = non_finite(v, f"{where}[{k!r}]", depth + 1)
            if found:
                return found
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            found = non_finite(v, f"{where}[{i}]", depth + 1)
            if found:
                return found
    return None


def judge(case: Case) -> dict[str, Any]:
    """Runs ``case`` and classifies its outcome: ``ok`` with the outcome's name, or a failure
    ``kind`` (panic, non-finite, unexpected-exception, exit-code) with a detail."""
    try:
        value = case.run()
    except BaseException as e:  # noqa: BLE001 -- judging every outcome is the point
        name = type(e).__name__
        if name == "PanicException":
            return {"ok": False, "kind": "panic", "outcome": name, "detail": str(e)[:300]}
        if isinstance(e, ACCEPTED + case.allow) and not isinstance(e, SystemExit):
            return {"ok": True, "outcome": name}
        return {"ok": False, "kind": "unexpected-exception", "outcome": name,
                "detail": f"{name}: {str(e)[:300]}"}
    finally:
        for clean in case.cleanup:
            clean()
    if case.cli:
        ok = value in cli_exit_codes()
        return {"ok": ok, "outcome": f"exit {value}", "kind": "exit-code",
                "detail": f"exit code {value!r}"}
    found = non_finite(value)
    if found:
        return {"ok": False, "kind": "non-finite", "outcome": "returned", "detail": found}
    return {"ok": True, "outcome": "returned"}


def serve(seed: int, memory_gb: float, injected: bool = False) -> None:
    """The worker loop: case indices on stdin, one JSON answer a line (``injected``: the cases
    of :mod:`fuzz.injected`, the harness's self-test)."""
    make = injected_case if injected else make_case
    limit = int(memory_gb * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    answers = os.fdopen(os.dup(1), "w", buffering=1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    import matplotlib
    matplotlib.use("Agg")
    for line in sys.stdin:
        index = int(line)
        print(f"=== case {index}", file=sys.stderr, flush=True)
        try:
            case = make(seed, index)
        except BaseException as e:  # noqa: BLE001 -- a generator bug is reported, not fatal
            answer = {"ok": False, "kind": "generator", "category": "?", "target": "?",
                      "detail": f"{type(e).__name__}: {e}", "input": ""}
        else:
            start = time.perf_counter()
            answer = judge(case)
            answer["seconds"] = round(time.perf_counter() - start, 4)
            answer.update(category=case.category, target=case.target,
                          input=case.detail[:300])
        answer["index"] = index
        answers.write(json.dumps(answer) + "\n")


def reproduce(seed: int, index: int, injected: bool = False) -> int:
    case = (injected_case if injected else make_case)(seed, index)
    print(f"case {index} of seed {seed}: {case.category} / {case.target}\n  {case.detail}")
    try:
        value = case.run()
    except BaseException as e:  # noqa: BLE001
        if isinstance(e, ACCEPTED + case.allow) and type(e).__name__ != "PanicException":
            print(f"raised {type(e).__name__} (accepted): {e}")
            return 0
        traceback.print_exc()
        return 1
    finally:
        for clean in case.cleanup:
            clean()
    found = non_finite(value) if not case.cli else None
    print(f"returned {show(value)}" + (f"; NON-FINITE: {found}" if found else ""))
    if case.cli and value not in cli_exit_codes():
        print(f"unexpected exit code {value!r}")
        return 1
    return 1 if found else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--case", type=int, help="reproduce this case in this process")
    p.add_argument("--serve", action="store_true", help="run as a worker of the harness")
    p.add_argument("--memory-gb", type=float, default=3.0)
    p.add_argument("--injected", action="store_true",
                   help="the harness's self-test cases (tests/fuzz/injected.py) instead")
    args = p.parse_args()
    if args.serve:
        serve(args.seed, args.memory_gb, args.injected)
        return 0
    if args.case is None:
        p.error("give --case INDEX (or --serve)")
    return reproduce(args.seed, args.case, args.injected)


if __name__ == "__main__":
    sys.exit(main())
