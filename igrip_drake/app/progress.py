"""The one progress bar of long work: a run's simulated seconds, a study's
tasks."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """A one-line progress bar with the time elapsed and an estimate of the
    time left, redrawn in place; it draws only on a terminal.

    Call it with (done, total) and optionally the seconds elapsed (measured
    from the bar's creation otherwise); it ends the line when done reaches
    total.

    Args:
      unit: what is counted, printed after the counts ("s", "tasks").
      decimals: decimals of the counts.
      stream: where it draws (standard error by default).
      width: characters of the bar.
    """

    def __init__(
        self,
        unit: str,
        decimals: int = 0,
        stream: TextIO | None = None,
        width: int = 30,
    ):
        self.unit = unit
        self.decimals = decimals
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.start = time.perf_counter()

    def Line(self, done: float, total: float, elapsed: float) -> str:
        """The bar's text (without the leading carriage return)."""
        filled = min(self.width, int(self.width * done / total)) if total else 0
        eta = elapsed / done * (total - done) if done else 0.0
        d = self.decimals
        bar = "#" * filled + "." * (self.width - filled)
        return (
            f"  [{bar}] {done:.{d}f}/{total:.{d}f} {self.unit},"
            f" {elapsed:4.0f} s elapsed, ~{eta:4.0f} s left"
        )

    def __call__(self, done: float, total: float, elapsed: float | None = None) -> None:
        if not self.stream.isatty():
            return
        if elapsed is None:
            elapsed = time.perf_counter() - self.start
        self.stream.write("\r" + self.Line(done, total, elapsed))
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()
