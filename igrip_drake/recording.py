"""Recordings: hand positions and object poses over time, plus ground truth.

In memory a Recording is always in SI units (m, s) and in the world frame W
(table frame, z up); files declare their own units and frame in their header
and are converted once, on load. The file format is documented in README.md.
"""

from __future__ import annotations

import dataclasses

import numpy as np

HANDS = ("left", "right")


@dataclasses.dataclass
class Trial:
    """Ground truth of one trial (a reach, or an idle segment).

    Attributes:
      hand: "left" or "right".
      target: the target object's name, or None for an idle segment.
      grip: "palmar", "pinch", or None when unknown (or idle).
      executed: True when the grasp was executed (hand goes to contact),
        False when simulated, None when unknown.
      start_time: beginning of the trial's segment (s).
      onset_time: movement onset t0 (s); for idle segments, start of the idle.
      contact_time: contact tc, or the end of the approach for a simulated
        grasp (s); for idle segments, end of the idle.
      end_time: end of the trial's segment (s).
      kind: "reach", or for idle segments "rest", "manipulation" or
        "empty_reach".
      camera_side: "left"/"right" when known.
      participant: participant identifier when known.
    """

    hand: str
    target: str | None
    grip: str | None
    executed: bool | None
    start_time: float
    onset_time: float
    contact_time: float
    end_time: float
    kind: str = "reach"
    camera_side: str | None = None
    participant: str | None = None


@dataclasses.dataclass
class Recording:
    """Streams of hand positions and object poses, in SI and world frame.

    Attributes:
      times: (N,) capture timestamps (s), strictly increasing.
      received_times: (N,) when each frame became available (s), >= times;
        equal to `times` when the file does not say (no latency).
      hands: hand name -> (N, 3) p_WH (m); rows of NaN where the hand is
        missing in that frame.
      hand_confidence: hand name -> (N,) in [0, 1] (1 when not given, NaN
        where missing).
      object_names: the M objects, in the order of the object arrays.
      object_positions: (N, M, 3) p_WO (m) of each object's mesh frame O.
      object_quaternions: (N, M, 4) unit quaternions (w, x, y, z) of R_WO.
      object_detected: (N, M) bool; False where the frame holds no fresh pose
        for that object (its position/quaternion rows are then NaN).
      trials: ground truth, possibly empty.
      metadata: free-form header metadata (JSON-serialisable).
    """

    times: np.ndarray
    received_times: np.ndarray
    hands: dict[str, np.ndarray]
    hand_confidence: dict[str, np.ndarray]
    object_names: list[str]
    object_positions: np.ndarray
    object_quaternions: np.ndarray
    object_detected: np.ndarray
    trials: list[Trial] = dataclasses.field(default_factory=list)
    metadata: dict = dataclasses.field(default_factory=dict)

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0]) if len(self.times) else 0.0
