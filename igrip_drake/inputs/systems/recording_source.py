"""Plays a Recording back as the estimator's input streams."""

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from igrip_drake.estimator.wires import (
    MEASUREMENT_BUFFER,
    MEASUREMENT_SIZE,
    OBSERVATION_SIZE,
    HandMeasurement,
    ObjectObservation,
)
from igrip_drake.inputs.recording import Recording


class RecordingSource(LeafSystem):
    """Outputs, at time t, what a camera pipeline had delivered by t.

    .. pydrake_system::

        name: RecordingSource
        output_ports:
        - <hand>_measurements (one per hand)
        - object_observations

    A frame is delivered at its `received` time (capture time + latency);
    the outputs are pure functions of the context time.

    Ports:
      <hand>_measurements: the MEASUREMENT_BUFFER newest delivered frames,
        oldest first, each [p_WH (3, m), capture timestamp (s), valid]
        (valid = 0 when the hand was not seen in that frame; rows before the
        first frame have timestamp −inf).
      object_observations: per object (recording order) its newest delivered
        detection, OBSERVATION_SIZE values; zeros with detected = 0 before
        the first detection.

    Args:
      recording: the Recording (SI, world frame).
      hands: the hands to output ("left", "right").
    """

    def __init__(self, recording: Recording, hands: Sequence[str]):
        super().__init__()
        missing = [h for h in hands if h not in recording.hands]
        if missing:
            raise ValueError(f"the recording has no stream for hand(s) {missing}")
        self._received = np.asarray(recording.received_times, dtype=float)
        self._times = np.asarray(recording.times, dtype=float)
        self._hands = {h: np.asarray(recording.hands[h], dtype=float) for h in hands}
        self._num_objects = len(recording.object_names)
        # Index of the newest detection at or before each frame, -1 if none.
        detected = np.asarray(recording.object_detected, dtype=bool)
        frames = np.arange(len(self._times))[:, None]
        self._last_detection = np.maximum.accumulate(
            np.where(detected, frames, -1), axis=0
        )
        self._positions = np.asarray(recording.object_positions, dtype=float)
        self._quaternions = np.asarray(recording.object_quaternions, dtype=float)
        self._measurement_ports = {
            hand: self.DeclareVectorOutputPort(
                f"{hand}_measurements",
                MEASUREMENT_BUFFER * MEASUREMENT_SIZE,
                lambda context, output, hand=hand: self.CalcMeasurements(
                    hand, context, output
                ),
                prerequisites_of_calc={self.time_ticket()},
            )
            for hand in hands
        }
        self._observations = self.DeclareVectorOutputPort(
            "object_observations",
            OBSERVATION_SIZE * self._num_objects,
            self.CalcObjectObservations,
            prerequisites_of_calc={self.time_ticket()},
        )

    def get_measurements_output_port(self, hand: str):
        return self._measurement_ports[hand]

    def get_object_observations_output_port(self):
        return self._observations

    def _NewestFrame(self, context: Context) -> int:
        """Index of the newest frame delivered by the context time, or -1."""
        return int(np.searchsorted(self._received, context.get_time(), "right")) - 1

    def CalcMeasurements(self, hand: str, context: Context, output: BasicVector):
        newest = self._NewestFrame(context)
        rows = np.zeros((MEASUREMENT_BUFFER, MEASUREMENT_SIZE))
        first = newest - MEASUREMENT_BUFFER + 1
        frames = zip(range(first, newest + 1), map(HandMeasurement, rows), strict=True)
        for k, frame in frames:
            if k < 0:
                frame.timestamp = -np.inf
                continue
            p = self._hands[hand][k]
            frame.position = np.nan_to_num(p)
            frame.timestamp = self._times[k]
            frame.valid = np.all(np.isfinite(p))
        output.SetFromVector(rows.ravel())

    def CalcObjectObservations(self, context: Context, output: BasicVector):
        newest = self._NewestFrame(context)
        values = np.zeros((self._num_objects, OBSERVATION_SIZE))
        if newest >= 0:
            for j, k in enumerate(self._last_detection[newest]):
                if k >= 0:
                    observation = ObjectObservation(values[j])
                    observation.position = self._positions[k, j]
                    observation.quaternion = self._quaternions[k, j]
                    observation.timestamp = self._times[k]
                    observation.detected = 1.0
        output.SetFromVector(values.ravel())
