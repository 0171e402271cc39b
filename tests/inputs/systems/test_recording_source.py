import numpy as np
from numpy.testing import assert_allclose

from igrip_drake.estimator.wires import MEASUREMENT_BUFFER, MEASUREMENT_SIZE
from igrip_drake.inputs.recording import Recording
from igrip_drake.inputs.systems.recording_source import RecordingSource


def MakeRecording():
    n = 6
    times = np.arange(n) * 0.1
    right = np.column_stack([times, np.zeros(n), np.zeros(n)])
    right[3] = np.nan  # dropout
    detected = np.array([[True], [False], [False], [True], [False], [False]])
    positions = np.full((n, 1, 3), np.nan)
    positions[detected[:, 0], 0] = [[0.0, 0.3, 0.0], [0.01, 0.3, 0.0]]
    quaternions = np.full((n, 1, 4), np.nan)
    quaternions[detected[:, 0], 0] = [1, 0, 0, 0]
    return Recording(
        times=times,
        received_times=times + 0.05,
        hands={"right": right, "left": np.full((n, 3), np.nan)},
        hand_confidence={"right": np.ones(n), "left": np.full(n, np.nan)},
        object_names=["006_mustard_bottle"],
        object_positions=positions,
        object_quaternions=quaternions,
        object_detected=detected,
    )


def At(system, t):
    context = system.CreateDefaultContext()
    context.SetTime(t)
    right = system.get_measurements_output_port("right").Eval(context)
    objects = system.get_object_observations_output_port().Eval(context)
    return right.reshape(MEASUREMENT_BUFFER, MEASUREMENT_SIZE), objects


def test_nothing_before_the_first_frame_arrives():
    system = RecordingSource(MakeRecording(), ["right", "left"])
    rows, objects = At(system, 0.04)  # frame 0 arrives at 0.05
    assert np.all(np.isneginf(rows[:, 3]))
    assert not rows[:, 4].any()
    assert objects[8] == 0.0


def test_latency_and_buffer():
    system = RecordingSource(MakeRecording(), ["right"])
    rows, _ = At(system, 0.36)  # frames 0..3 delivered, 4 not yet
    assert_allclose(rows[:, 3], [0.0, 0.1, 0.2, 0.3])
    assert_allclose(rows[:, 4], [1, 1, 1, 0])  # frame 3 is a dropout
    assert_allclose(rows[2, :3], [0.2, 0, 0])


def test_newest_detection_per_object():
    system = RecordingSource(MakeRecording(), ["right"])
    _, objects = At(system, 0.3)  # frames 0..2: detection at frame 0
    assert_allclose(objects, [0.0, 0.3, 0, 1, 0, 0, 0, 0.0, 1])
    _, objects = At(system, 0.6)
    assert_allclose(objects, [0.01, 0.3, 0, 1, 0, 0, 0, 0.3, 1])
