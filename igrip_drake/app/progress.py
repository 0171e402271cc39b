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
      log_step: off a terminal, the share of the total between plain lines
        (None: none).
    """

    def __init__(
        self,
        unit: str,
        decimals: int = 0,
        stream: TextIO | None = None,
        width: int = 30,
        log_step: float | None = None,
    ):
        self.unit = unit
        self.decimals = decimals
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.start = time.perf_counter()
        self.log_step = log_step
        self._logged = 0  # plain lines written so far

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
        if elapsed is None:
            elapsed = time.perf_counter() - self.start
        if not self.stream.isatty():
            self._Log(done, total, elapsed)
            return
        self.stream.write("\r" + self.Line(done, total, elapsed))
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()

    def _Log(self, done: float, total: float, elapsed: float) -> None:
        """Off a terminal: a plain line per `log_step` of the total done."""
        if not self.log_step or not total:
            return
        steps = int(min(done, total) / total / self.log_step + 1e-9)
        if steps > self._logged:
            self._logged = steps
            self.stream.write(self.Line(done, total, elapsed).strip() + "\n")
            self.stream.flush()
