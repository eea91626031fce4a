"""Progress bars for runs: a ``tqdm.auto`` bar that appears once a run has taken about a second.

The Rust core calls a progress callback from its periodic check (every 50 ms of wall time, when it
takes the GIL to run Python's signal handlers); :class:`ProgressBar` is such a callback. The bar
is created lazily, only after :data:`DELAY` seconds, so short runs print nothing.
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import Any

__all__ = ["DELAY", "ProgressBar", "progress_enabled"]

DELAY = 1.0
"""Seconds a run must take before its progress bar appears."""


def _in_jupyter() -> bool:
    """True inside a Jupyter kernel (an IPython shell of the ZMQ kind)."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    try:
        shell = ipython.get_ipython()
    except AttributeError:
        return False
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


def progress_enabled(progress: bool | None) -> bool:
    """Whether to show a bar: ``progress`` if given, else when stderr is a terminal or in
    Jupyter."""
    if progress is not None:
        return bool(progress)
    if _in_jupyter():
        return True
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):
        return False


class ProgressBar:
    """A callback ``bar(done, total)`` that shows a ``tqdm.auto`` bar after :data:`DELAY` s.

    Use as a context manager; the bar (if it appeared) is completed and closed on exit.

    Parameters
    ----------
    desc : str
        Label of the bar.
    unit : str
        What ``done`` counts (``"step"``, ``"run"``).
    delay : float, optional
        Seconds before the bar appears (default :data:`DELAY`).
    file : file-like, optional
        Where tqdm writes (default: stderr).
    """

    def __init__(self, desc: str = "", unit: str = "step", delay: float | None = None,
                 file: Any = None) -> None:
        self.desc = desc
        self.unit = unit
        self.delay = DELAY if delay is None else delay
        self.file = file
        self.start = time.perf_counter()
        self.bar: Any = None
        self.done = 0
        self.total = 0

    def __call__(self, done: int, total: int) -> None:
        self.done, self.total = int(done), int(total)
        if self.bar is None:
            if time.perf_counter() - self.start < self.delay:
                return
            from tqdm.auto import tqdm

            # starts at what is done: the rate counts from the bar's appearance
            self.bar = tqdm(total=self.total, initial=self.done, desc=self.desc, unit=self.unit,
                            file=self.file, dynamic_ncols=True, leave=True)
        self.bar.total = self.total
        self.bar.update(self.done - self.bar.n)

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self.bar is not None:
            if kind is None:
                self.bar.update(self.bar.total - self.bar.n)
            self.bar.close()
