"""The clock a recording plays on: from its first frame, long gaps shortened.

A recording's times are those of its tracker's clock: Unix-epoch seconds,
or seconds since some start, possibly negative. A run plays it on the
simulator's clock, *play time*, which starts at 0 at the recording's first
event (its first capture; in a diagram, the estimator tick at or before it)
and runs at the recorded pace, except across a long gap: a stretch of more
than `max_gap` seconds in which no frame is captured or delivered is
shortened to about `max_gap` (by a whole number of estimator ticks, so that
the frames keep their phase to the ticks). A recording that starts within
a tick of 0 thus plays on its own clock.

Nothing happens in the skipped time: the estimator loses the hand after
HandStateEstimatorParams.reset_after (0.5 s), and by `max_gap` (MaxGap:
20 × reset_after, at least 10 s) its decaying states (evidence,
confidences, smoothed poses) are where an hour of waiting would leave them,
to within what changes no decision; so the run is the one of the whole
gap, without simulating it.

The map is built once from the recording's capture and delivery times
(PlayClock.Of) and applied where the recording enters the diagram
(RecordingSource); a run's logs are given back on the recording's clock
(PlayClock.Recorded).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

MAX_GAP = 10.0
"""The longest stretch without any frame event (capture or delivery) that
a recording plays through in full by default (s); longer gaps are
shortened to it. 20 × the default reset_after (0.5 s); the slowest default
decay, the evidence's leak (1.5 s), leaves less than 2e-3 of what it held
(of at most 8 nats) after the rest of it, the confidences (0.15 s) 1e-27,
the smoothed object poses (0.5 s) 2e-9."""


def MaxGap(reset_after: float) -> float:
    """The gap bound for an estimator that loses the hand after
    `reset_after` (s): MAX_GAP, or 20 × reset_after when that is longer."""
    return max(MAX_GAP, 20.0 * reset_after)


@dataclasses.dataclass(frozen=True)
class PlayClock:
    """A piecewise shift between recorded time and play time.

    The recording is cut into stretches at each shortened gap; in stretch
    i, play time = recorded time − offsets[i]. offsets[0] is the time of the
    recording's first event (or the tick before it), so play time starts
    at 0; each later offset adds the time skipped in one gap.

    Attributes:
      starts: (S,) the recorded time of each stretch's first event.
      offsets: (S,) recorded − play time in each stretch, increasing.
      end: the play time of the recording's last event (capture or
        delivery).
    """

    starts: np.ndarray
    offsets: np.ndarray
    end: float

    @staticmethod
    def Identity() -> PlayClock:
        """Play time = recorded time (a stream without a recording)."""
        return PlayClock(np.zeros(1), np.zeros(1), 0.0)

    @staticmethod
    def Of(
        times: ArrayLike,
        received: ArrayLike,
        max_gap: float = MAX_GAP,
        update_period: float | None = None,
    ) -> PlayClock:
        """The clock of a recording with capture `times` and delivery times
        `received` (s, any origin).

        Args:
          max_gap: gaps between consecutive events longer than this (s) are
            shortened; np.inf keeps every gap.
          update_period: the estimator's tick (s); when given, play time 0
            is the tick (a multiple of it on the recorded clock) at or
            before the first event, and a gap is shortened by a whole
            number of ticks (to [max_gap, max_gap + update_period)): the
            ticks fall where they would on the recorded clock. Else play
            time 0 is the first event and gaps become max_gap exactly.

        Raises:
          ValueError: a time is not finite, or max_gap / update_period is
            not positive.
        """
        events = np.sort(
            np.concatenate([np.ravel(times), np.ravel(received)]).astype(float)
        )
        if not np.all(np.isfinite(events)):
            raise ValueError("a recording's times must be finite")
        if not max_gap > 0 or (update_period is not None and not update_period > 0):
            raise ValueError(f"max_gap ({max_gap}) and the period must be > 0")
        if len(events) == 0:
            return PlayClock.Identity()
        excess = np.diff(events) - max_gap
        if update_period is not None:
            excess = np.floor(np.maximum(excess, 0.0) / update_period) * update_period
        long = excess > 0
        origin = events[0]
        if update_period is not None:  # the tick at or before the first event
            origin = min(origin, math.floor(origin / update_period) * update_period)
        starts = np.concatenate([events[:1], events[1:][long]])
        offsets = origin + np.concatenate([[0.0], np.cumsum(excess[long])])
        return PlayClock(starts, offsets, float(events[-1] - offsets[-1]))

    @property
    def play_starts(self) -> np.ndarray:
        """(S,) the play time at which each stretch starts."""
        return self.starts - self.offsets

    @property
    def skipped(self) -> float:
        """The recorded time the shortened gaps skip (s)."""
        return float(self.offsets[-1] - self.offsets[0])

    def Play(self, recorded: ArrayLike) -> np.ndarray:
        """Play times of recorded times: exact for the recording's events;
        a time inside a shortened gap's skipped part maps to the gap's end
        (the map is non-decreasing)."""
        recorded = np.asarray(recorded, dtype=float)
        i = np.maximum(np.searchsorted(self.starts, recorded, "right") - 1, 0)
        play = recorded - self.offsets[i]
        next_start = np.append(self.play_starts[1:], np.inf)
        return np.minimum(play, next_start[i])

    def Recorded(self, play: ArrayLike) -> np.ndarray:
        """Recorded times of play times (in a shortened gap, the time that
        far into it)."""
        play = np.asarray(play, dtype=float)
        i = np.maximum(np.searchsorted(self.play_starts, play, "right") - 1, 0)
        return play + self.offsets[i]
