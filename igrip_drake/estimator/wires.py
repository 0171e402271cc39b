"""The wire contract: sizes and meanings of the vectors that pass between
systems. Producers and consumers import this module, never each other.

Every layout is a `namedview` over a flat vector, so that an entry is read
by name (``HandMeasurement(row).valid``), never by a literal offset.
"""

import numpy as np
from pydrake.common.containers import namedview

HandMeasurement = namedview("HandMeasurement", ["x", "y", "z", "timestamp", "valid"])
"""One camera frame of one hand: p_WH (m, W), capture timestamp (s), valid
(1 = the hand was seen in that frame)."""

MEASUREMENT_SIZE = len(HandMeasurement.get_fields())

MEASUREMENT_BUFFER = 4
"""Frames per `hand_measurements` input (newest last), so that a tick that
sees two new camera frames processes both."""

ObjectObservation = namedview(
    "ObjectObservation",
    ["x", "y", "z", "qw", "qx", "qy", "qz", "timestamp", "detected"],
)
"""One object's newest detection: p_WO (m, W), quaternion (w, x, y, z) of
R_WO, capture timestamp (s), detected (1 once the object has been seen)."""

OBSERVATION_SIZE = len(ObjectObservation.get_fields())

HandTracking = namedview("HandTracking", ["tracked", "estimate_time"])
"""Whether the hand estimate is usable (1/0) and the time of its
estimate (s)."""

TRACKING_SIZE = len(HandTracking.get_fields())

STATE_SIZE = 9
"""Estimated hand state [p_WH (3), v_WH (3), a_WH (3)] in W (m, m/s, m/s²)."""

METRIC_NAMES = ("rays", "distance_derivative", "distance", "future_distance")
"""The four i-GRIP metrics, in the order of every per-object metric block."""

NUM_METRICS = len(METRIC_NAMES)

POSE_SIZE = 7
"""An object pose: p_WO (3, m) and the quaternion (w, x, y, z) of R_WO."""


def Tracked(tracking: np.ndarray) -> bool:
    """Whether a `hand_tracking` vector says the hand is tracked."""
    return bool(tracking[0] > 0.5)
