"""Progress of one flattening on stderr: a bar on a terminal, one log line per stage elsewhere.

The run reports through three calls (any may be absent; a plain
``progress(name)`` call is :meth:`Progress.stage`):

* ``stage(name)`` -- a stage starts (``"read"``, ``"mesh"``, ``"geodesic"`` ...);
* ``advance(n, total)`` -- ``n`` of the stage's ``total`` items are done
  (absolute, e.g. geodesic sources solved so far);
* ``done(name, seconds)`` -- the stage ended after ``seconds``.

A stage that the run does not close with ``done`` is closed, with the time
measured here, when the next one starts or at :meth:`Progress.close`.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Report the stages of one run on ``stream`` (stderr by default).

    On a terminal a tqdm bar shows the stage and, when the run calls
    :meth:`advance`, the items done (tqdm with ``disable=None``: silent off
    a terminal). Off a terminal each finished stage is one line
    ``flatscan flatten: SCAN: geodesic 12.3 s``.
    """

    def __init__(self, label: str, *, stream=None, command: str = "flatten"):
        self.label = str(label)
        self.stream = stream if stream is not None else sys.stderr
        self.command = command
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._name: str | None = None
        self._t = time.perf_counter()
        self._bar = None
        self.seconds: dict[str, float] = {}

    def __call__(self, name: str) -> None:
        self.stage(name)

    def stage(self, name: str) -> None:
        """Stage ``name`` starts (the previous one, if still open, ends now)."""
        if self._name is not None:
            self.done(self._name, time.perf_counter() - self._t)
        self._name, self._t = str(name), time.perf_counter()
        if self._bar is not None:
            self._bar.reset()
            self._bar.total = None  # reset(total=None) keeps the old total
            self._bar.set_description_str(f"{self.label}: {self._name}")

    def advance(self, n: int, total: int) -> None:
        """``n`` of ``total`` items of the current stage are done."""
        bar = self._ensure_bar()
        if bar is None:
            return
        if bar.total != total:
            bar.reset(total=total)
            bar.set_description_str(f"{self.label}: {self._name}")
        bar.update(max(0, int(n) - bar.n))
        if n >= total:
            bar.refresh()  # the last count is shown even inside tqdm's refresh interval

    def done(self, name: str, seconds: float) -> None:
        """Stage ``name`` ended after ``seconds``."""
        self.seconds[str(name)] = float(seconds)
        if name == self._name:
            self._name = None
        if self.tty:
            return
        print(f"flatscan {self.command}: {self.label}: {name} {seconds:.2f} s", file=self.stream, flush=True)

    def close(self) -> None:
        """End the open stage and remove the bar."""
        if self._name is not None:
            self.done(self._name, time.perf_counter() - self._t)
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def _ensure_bar(self):
        if self._bar is None and self.tty:
            from tqdm import tqdm

            desc = self.label if self._name is None else f"{self.label}: {self._name}"
            self._bar = tqdm(total=None, desc=desc, file=self.stream, leave=False,
                             disable=None, unit="it", dynamic_ncols=True)
        return self._bar

    def __enter__(self):
        if self.tty:
            self._ensure_bar()
        return self

    def __exit__(self, *exc):
        self.close()
        return False
