"""Scoring decision sequences against ground truth (plain numpy)."""

from __future__ import annotations

import dataclasses

import numpy as np

from igrip_drake.recording import Trial


@dataclasses.dataclass
class TrialOutcome:
    """How the estimator did on one trial.

    Attributes:
      trial: the ground truth.
      target_time: for a reach, when the target output became right and
        stayed right until contact (s), or None if it was wrong at contact.
      grip_time: the same for the grip (None without a grip label).
      false_activations: for an idle segment, how many times a target was
        committed during it (0 for reaches).
    """

    trial: Trial
    target_time: float | None
    grip_time: float | None
    false_activations: int = 0

    @property
    def is_reach(self) -> bool:
        return self.trial.target is not None

    @property
    def target_identified(self) -> bool:
        """A reach whose target was identified before contact."""
        return (
            self.target_time is not None and self.target_time < self.trial.contact_time
        )

    @property
    def grip_identified(self) -> bool:
        """A reach whose grip was identified before contact."""
        return self.grip_time is not None and self.grip_time < self.trial.contact_time


def StableDecisionTime(
    times: np.ndarray, correct: np.ndarray, start: float, end: float
) -> float | None:
    """The time from which `correct` holds on every frame of [start, end].

    Returns the first frame time of the final all-correct run, or None when
    the last frame of the window is wrong (or the window has no frame).
    """
    window = (times >= start) & (times <= end)
    if not window.any():
        return None
    t, ok = times[window], correct[window]
    if not ok[-1]:
        return None
    wrong = np.flatnonzero(~ok)
    return float(t[wrong[-1] + 1] if len(wrong) else t[0])


def CountCommitments(
    times: np.ndarray, committed: np.ndarray, start: float, end: float
) -> int:
    """Commitments (no target → a target) in [start, end]; a target already
    held when the window opens counts as one."""
    window = (times >= start) & (times <= end)
    c = committed[window].astype(bool)
    if len(c) == 0:
        return 0
    return int(c[0]) + int(np.count_nonzero(c[1:] & ~c[:-1]))


def EvaluateTrial(
    trial: Trial,
    times: np.ndarray,
    targets: np.ndarray,
    grips: np.ndarray,
) -> TrialOutcome:
    """Scores one trial from its hand's per-frame outputs.

    Args:
      trial: the ground truth.
      times: (T,) frame times (s).
      targets: (T,) target object names, None where there is no target.
      grips: (T,) grip names ("palmar"/"pinch"), None where there is none.
    """
    if trial.target is None:
        committed = np.array([t is not None for t in targets])
        count = CountCommitments(times, committed, trial.onset_time, trial.contact_time)
        return TrialOutcome(trial, None, None, count)
    right_target = np.array([t == trial.target for t in targets])
    target_time = StableDecisionTime(
        times, right_target, trial.onset_time, trial.contact_time
    )
    grip_time = None
    if trial.grip is not None:
        right_grip = np.array([g == trial.grip for g in grips])
        grip_time = StableDecisionTime(
            times, right_grip, trial.onset_time, trial.contact_time
        )
    return TrialOutcome(trial, target_time, grip_time)
