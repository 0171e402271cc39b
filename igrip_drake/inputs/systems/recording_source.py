"""Plays a Recording back as the estimator's input streams."""

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from igrip_drake.estimator.wires import (
    MEASUREMENT_BUFFER,
    MEASUREMENT_SIZE,
    OBSERVATION_SIZE,
    HandMeasurement,
    ObjectObservation,
)
from igrip_drake.inputs.recording import Recording

_OBSERVED = {name: i for i, name in enumerate(ObjectObservation.get_fields())}
"""Column of each ObjectObservation field in a row of object_observations."""


@dataclasses.dataclass(frozen=True)
class _Streams:
    """A recording's streams as RecordingSource reads them."""

    received: np.ndarray
    times: np.ndarray
    hands: dict[str, np.ndarray]
    last_detection: np.ndarray  # newest detection at or before each frame, -1
    positions: np.ndarray
    quaternions: np.ndarray

    @staticmethod
    def Of(recording: Recording, hands: Sequence[str]) -> "_Streams":
        missing = [h for h in hands if h not in recording.hands]
        if missing:
            raise ValueError(f"the recording has no stream for hand(s) {missing}")
        detected = np.asarray(recording.object_detected, dtype=bool)
        frames = np.arange(len(recording.times))[:, None]
        return _Streams(
            received=np.asarray(recording.received_times, dtype=float),
            times=np.asarray(recording.times, dtype=float),
            hands={h: np.asarray(recording.hands[h], dtype=float) for h in hands},
            last_detection=np.maximum.accumulate(
                np.where(detected, frames, -1), axis=0
            ),
            positions=np.asarray(recording.object_positions, dtype=float),
            quaternions=np.asarray(recording.object_quaternions, dtype=float),
        )


class RecordingSource(LeafSystem):
    """Outputs, at time t, what a camera pipeline had delivered by t.

    .. pydrake_system::

        name: RecordingSource
        output_ports:
        - <hand>_measurements (one per hand)
        - object_observations

    A frame is delivered at its `received` time (capture time + latency);
    the outputs are pure functions of the context time and of the streams,
    an abstract parameter (SetRecording plays another recording in the same
    diagram).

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
        self._hand_names = list(hands)
        streams = _Streams.Of(recording, self._hand_names)
        self._num_objects = len(recording.object_names)
        # The streams are a parameter, so that one built diagram can play
        # another recording of the same objects (SetRecording).
        self._streams = self.DeclareAbstractParameter(AbstractValue.Make(streams))
        self._measurement_ports = {
            hand: self.DeclareVectorOutputPort(
                f"{hand}_measurements",
                MEASUREMENT_BUFFER * MEASUREMENT_SIZE,
                lambda context, output, hand=hand: self.CalcMeasurements(
                    hand, context, output
                ),
                prerequisites_of_calc={
                    self.time_ticket(),
                    self.all_parameters_ticket(),
                },
            )
            for hand in hands
        }
        self._observations = self.DeclareVectorOutputPort(
            "object_observations",
            OBSERVATION_SIZE * self._num_objects,
            self.CalcObjectObservations,
            prerequisites_of_calc={self.time_ticket(), self.all_parameters_ticket()},
        )

    def get_measurements_output_port(self, hand: str):
        return self._measurement_ports[hand]

    def get_object_observations_output_port(self):
        return self._observations

    def SetRecording(self, context: Context, recording: Recording) -> None:
        """Plays `recording` (the same number of objects, every hand) in
        `context` instead of the constructor's."""
        if len(recording.object_names) != self._num_objects:
            raise ValueError(
                f"the recording has {len(recording.object_names)} objects,"
                f" this source {self._num_objects}"
            )
        context.get_mutable_abstract_parameter(self._streams).set_value(
            _Streams.Of(recording, self._hand_names)
        )

    def _Data(self, context: Context) -> _Streams:
        return context.get_abstract_parameter(self._streams).get_value()

    def _NewestFrame(self, context: Context) -> int:
        """Index of the newest frame delivered by the context time, or -1."""
        received = self._Data(context).received
        return int(np.searchsorted(received, context.get_time(), "right")) - 1

    def CalcMeasurements(self, hand: str, context: Context, output: BasicVector):
        streams = self._Data(context)
        newest = self._NewestFrame(context)
        rows = np.zeros((MEASUREMENT_BUFFER, MEASUREMENT_SIZE))
        first = newest - MEASUREMENT_BUFFER + 1
        frames = zip(range(first, newest + 1), map(HandMeasurement, rows), strict=True)
        for k, frame in frames:
            if k < 0:
                frame.timestamp = -np.inf
                continue
            p = streams.hands[hand][k]
            frame.position = np.nan_to_num(p)
            frame.timestamp = streams.times[k]
            frame.valid = np.all(np.isfinite(p))
        output.SetFromVector(rows.ravel())

    def CalcObjectObservations(self, context: Context, output: BasicVector):
        s = self._Data(context)
        newest = self._NewestFrame(context)
        values = np.zeros((self._num_objects, OBSERVATION_SIZE))
        if newest >= 0:
            # All objects at once: object j's newest detection is frame k.
            k = s.last_detection[newest]
            j = np.flatnonzero(k >= 0)
            k = k[j]
            values[j, _OBSERVED["x"] : _OBSERVED["z"] + 1] = s.positions[k, j]
            values[j, _OBSERVED["qw"] : _OBSERVED["qz"] + 1] = s.quaternions[k, j]
            values[j, _OBSERVED["timestamp"]] = s.times[k]
            values[j, _OBSERVED["detected"]] = 1.0
        output.SetFromVector(values.ravel())
