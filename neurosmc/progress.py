"""Progress over simulated time: a bar on a terminal, plain periodic lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Callable as progress(k, total) from the simulation loop.

    Args:
        label: what is running.
        duration: simulated seconds of the whole run (shown as simulated time).
        stream: where to write (default: stderr at the first report).
        every_fraction: when not a terminal, a line every this fraction of the run.
        plain: force plain lines (True) or a bar (False); default: a bar on a terminal only.

    Picklable until its first report, so a worker process can carry one.
    """

    def __init__(self, label: str, duration: float, stream: TextIO | None = None, every_fraction: float = 0.1,
                 plain: bool | None = None):
        self.label = label
        self.duration = duration
        self.stream = stream
        self.plain = plain
        self.every = every_fraction
        self._next = every_fraction
        self._start: float | None = None

    def _begin(self) -> None:
        if self.stream is None:
            self.stream = sys.stderr
        if self.plain is None:
            self.plain = not bool(getattr(self.stream, "isatty", lambda: False)())
        self._start = time.perf_counter()

    @property
    def is_tty(self) -> bool:
        return not self.plain

    def __call__(self, k: int, total: int) -> None:
        if self._start is None:
            self._begin()
        frac = k / total
        elapsed = time.perf_counter() - self._start
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        sim_t = frac * self.duration
        if self.is_tty:
            width = 30
            bar = "#" * int(width * frac) + "-" * (width - int(width * frac))
            end = "\n" if k >= total else ""
            self.stream.write(f"\r{self.label} [{bar}] t={sim_t:6.2f}/{self.duration:g} s  {elapsed:5.1f}s"
                              f" elapsed, ~{eta:4.0f}s left{end}")
            self.stream.flush()
        elif frac + 1e-12 >= self._next or k >= total:
            self.stream.write(f"{self.label}: {100 * frac:5.1f}% (t={sim_t:.2f}/{self.duration:g} s simulated, "
                              f"{elapsed:.1f}s elapsed)\n")
            self.stream.flush()
            while self._next <= frac + 1e-12:
                self._next += self.every
