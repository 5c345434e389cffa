"""Wall seconds of the stages of one scan (:class:`StageClock`), and of a call made on a thread (:func:`timed`)."""

from __future__ import annotations

import time
from typing import Callable

__all__ = ["StageClock", "timed"]


class StageClock:
    """Times the stages of one scan and remembers which one is running (for ``ScanError``).

    ``start(name)`` begins a stage (reporting it to ``progress``); ``stop()``
    records its seconds under its name (or ``key``).
    """

    def __init__(self, progress: Callable[[str], None] | None = None):
        self.progress = progress
        self.stage = "read"
        self.seconds: dict[str, float] = {}
        self._t0 = self._t = time.perf_counter()

    def start(self, stage: str, *, report: bool = True) -> None:
        self.stage = stage
        if report and self.progress is not None:
            self.progress(stage)
        self._t = time.perf_counter()

    def stop(self, key: str | None = None) -> float:
        dt = time.perf_counter() - self._t
        self.seconds[key or self.stage] = dt
        return dt

    def record(self, key: str, seconds: float) -> None:
        """Record the seconds of a stage timed elsewhere (on a thread), and report them to ``progress.done``."""
        self.seconds[key] = float(seconds)
        done = getattr(self.progress, "done", None)
        if done is not None:
            done(key, float(seconds))

    def total(self) -> float:
        self.seconds["total"] = time.perf_counter() - self._t0
        return self.seconds["total"]


def timed(fn, *args, **kwargs):
    """``(fn(*args, **kwargs), wall seconds)``."""
    t = time.perf_counter()
    return fn(*args, **kwargs), time.perf_counter() - t
