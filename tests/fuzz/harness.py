"""Hands the fuzz corpus to worker processes and collects every outcome.

One worker per core (``workers``), each a ``python tests/fuzz/worker.py --serve`` child under a
memory limit. A case is given ``timeout`` seconds; a worker that dies (a signal: segfault,
abort) or overruns is recorded as a crash or a hang of that case, killed if needed, and replaced
by a fresh worker that continues with the next case. Every failure of the corpus is collected
(the run never stops at the first) and :meth:`Report.summary` tabulates cases per category and
failures per kind.
"""

from __future__ import annotations

import json
import os
import queue
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

WORKER = Path(__file__).resolve().parent / "worker.py"


@dataclass
class Report:
    seed: int
    n_cases: int
    answers: list[dict[str, Any]] = field(default_factory=list)
    restarts: int = 0
    wall_time: float = 0.0

    @property
    def failures(self) -> list[dict[str, Any]]:
        return sorted((a for a in self.answers if not a["ok"]), key=lambda a: a["index"])

    def summary(self) -> str:
        """Cases and failures per category, outcomes, failures per kind."""
        per_cat = Counter(a["category"] for a in self.answers)
        fail_cat = Counter(a["category"] for a in self.failures)
        kinds = Counter(a["kind"] for a in self.failures)
        outcomes = Counter(a.get("outcome", "?") for a in self.answers)
        width = max([len(c) for c in per_cat] + [8])
        lines = [f"fuzz corpus: seed {self.seed}, {self.n_cases} cases, "
                 f"{len(self.answers)} judged, {self.restarts} worker restarts, "
                 f"{self.wall_time:.1f} s", f"{'category':<{width}}  cases  failures"]
        for cat in sorted(per_cat):
            lines.append(f"{cat:<{width}}  {per_cat[cat]:>5}  {fail_cat[cat]:>8}")
        lines.append("outcomes: " + ", ".join(f"{k} {v}" for k, v in outcomes.most_common()))
        slow = sorted(self.answers, key=lambda a: -a.get("seconds", 0.0))[:3]
        lines.append("slowest: " + ", ".join(
            f"case {a['index']} ({a['category']}) {a.get('seconds', 0.0):.2f} s" for a in slow))
        lines.append("failures per kind: "
                     + (", ".join(f"{k} {v}" for k, v in kinds.most_common()) or "none"))
        return "\n".join(lines)

    def failure_text(self, limit: int = 60) -> str:
        rows = []
        for a in self.failures[:limit]:
            rows.append(
                f"[{a['kind']}] case {a['index']} ({a['category']}, {a['target']}): "
                f"{a.get('detail', '')}\n    input: {a.get('input', '')}\n    reproduce: "
                f"python tests/fuzz/worker.py --seed {self.seed} --case {a['index']}"
            )
        more = len(self.failures) - limit
        if more > 0:
            rows.append(f"... and {more} more failures")
        return "\n".join(rows)


class _Worker:
    """One child process running cases one at a time."""

    def __init__(self, seed: int, memory_gb: float, injected: bool = False) -> None:
        self.stderr = tempfile.TemporaryFile()
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
                   MPLBACKEND="Agg", RAYON_NUM_THREADS=os.environ.get("RAYON_NUM_THREADS", "2"))
        self.proc = subprocess.Popen(
            [sys.executable, str(WORKER), "--serve", "--seed", str(seed),
             "--memory-gb", str(memory_gb), *(["--injected"] if injected else [])],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.stderr, env=env,
            start_new_session=True,
        )
        self.buffer = b""

    def ask(self, index: int, timeout: float) -> dict[str, Any] | str:
        """The answer for case ``index``, or ``"crash"`` / ``"hang"``."""
        assert self.proc.stdin and self.proc.stdout
        try:
            self.proc.stdin.write(f"{index}\n".encode())
            self.proc.stdin.flush()
        except BrokenPipeError:
            return "crash"
        deadline = time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        while b"\n" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                return "hang"
            ready, _, _ = select.select([fd], [], [], left)
            if ready:
                chunk = os.read(fd, 65536)
                if not chunk:
                    return "crash"
                self.buffer += chunk
        line, self.buffer = self.buffer.split(b"\n", 1)
        return json.loads(line)

    def stderr_tail(self) -> str:
        """What the worker wrote to stderr during its last case (its last 400 characters)."""
        self.stderr.seek(0, os.SEEK_END)
        size = self.stderr.tell()
        self.stderr.seek(max(0, size - 20000))
        text = self.stderr.read().decode(errors="replace")
        text = text.rsplit("=== case", 1)[-1].split("\n", 1)[-1]
        return text.strip().replace("\n", " | ")[-400:]

    def stop(self) -> int | None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        code = self.proc.wait()
        for f in (self.proc.stdin, self.proc.stdout):
            if f:
                try:
                    f.close()
                except OSError:
                    pass
        self.stderr.close()
        return code

    def close(self) -> None:
        """Ends an idle worker normally (stdin closed)."""
        assert self.proc.stdin
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            pass
        self.stop()


def run_corpus(seed: int, n_cases: int, workers: int = 2, timeout: float = 30.0,
               memory_gb: float = 3.0, injected: bool = False) -> Report:
    """Runs cases ``0 .. n_cases - 1`` of ``seed``; every outcome is in the report.
    ``injected``: the self-test cases of :mod:`fuzz.injected` instead of the corpus."""
    report = Report(seed, n_cases)
    todo: queue.Queue[int] = queue.Queue()
    for i in range(n_cases):
        todo.put(i)
    lock = threading.Lock()
    start = time.monotonic()

    def drive() -> None:
        worker = _Worker(seed, memory_gb, injected)
        while True:
            try:
                index = todo.get_nowait()
            except queue.Empty:
                worker.close()
                return
            answer = worker.ask(index, timeout)
            if isinstance(answer, str):
                tail = worker.stderr_tail() if answer == "crash" else ""
                code = worker.stop()
                if answer == "crash":
                    how = (f"killed by {signal.Signals(-code).name}" if code and code < 0
                           else f"exited with {code}")
                    detail = f"worker {how}; stderr: {tail}"
                else:
                    detail = f"no answer within {timeout:g} s"
                from fuzz.cases import make_case  # the parent rebuilds the case to name it
                from fuzz.injected import injected_case
                try:
                    case = (injected_case if injected else make_case)(seed, index)
                    meta = {"category": case.category, "target": case.target,
                            "input": case.detail[:300]}
                    for clean in case.cleanup:
                        clean()
                except BaseException as e:  # noqa: BLE001
                    meta = {"category": "?", "target": "?", "input": f"<{e!r}>"}
                answer = {"ok": False, "kind": answer, "outcome": answer, "detail": detail,
                          "index": index, **meta}
                with lock:
                    report.restarts += 1
                worker = _Worker(seed, memory_gb, injected)
            with lock:
                report.answers.append(answer)

    threads = [threading.Thread(target=drive) for _ in range(workers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    report.wall_time = time.monotonic() - start
    return report
