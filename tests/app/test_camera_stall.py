"""A camera stall (no frame at all for longer than reset_after) ends tracking,
the target, the grip and the device's pre-shape, frame or no frame."""

import dataclasses

import numpy as np
import pytest

from igrip_drake.app.device_runner import RunDeviceDemo
from igrip_drake.app.scenario import LoadScenario, LoadScenarioInputs
from igrip_drake.device.systems.device_intent import DEVICE_STATES

SCENARIO = """
hands: [right]
estimator: {{target_selector: {{method: {method}}}}}
source: !Simulated
  seed: 3
  trials:
  - {{hand: right, target: 006_mustard_bottle, grip: pinch}}
"""

HOLE = 3.0  # s without any frame


def WithHole(recording, after: float, hole: float):
    """The recording with no frame for `hole` seconds after capture time
    `after` (every later frame, and trial time, `hole` seconds later)."""
    shift = np.where(recording.times > after, hole, 0.0)
    fields = ("start_time", "onset_time", "contact_time", "end_time")
    trials = [
        dataclasses.replace(
            trial,
            **{
                f: getattr(trial, f) + (hole if getattr(trial, f) > after else 0.0)
                for f in fields
            },
        )
        for trial in recording.trials
    ]
    return dataclasses.replace(
        recording,
        times=recording.times + shift,
        received_times=recording.received_times + shift,
        trials=trials,
    )


@pytest.mark.parametrize("method", ["evidence", "weighted_sum"])
def test_a_stall_while_preshaped_drops_tracking_target_and_preshape(method):
    scenario = LoadScenario(data=SCENARIO.format(method=method))
    inputs = LoadScenarioInputs(scenario)
    period = scenario.estimator.update_period
    base = RunDeviceDemo(scenario, inputs=inputs).hands["right"]
    device = base.outputs["device_state"][:, 0]
    preshaped = np.flatnonzero(np.isin(device, [1, 2]))
    assert len(preshaped), "the reach pre-shapes without a stall"
    # Stop the frames just before the pre-shape: the device pre-shapes on
    # the last ones, then sees nothing for HOLE seconds.
    cut = base.times[preshaped[0]] - 2 * period
    recording = WithHole(inputs.recording, cut, HOLE)
    holed = dataclasses.replace(inputs, recording=recording)
    log = RunDeviceDemo(scenario, inputs=holed).hands["right"]
    last = recording.received_times[recording.times <= cut].max()
    resumed = recording.received_times[recording.times > cut].min()
    t, out = log.times, log.outputs
    hole = (t > last) & (t < resumed)
    assert np.isin(out["device_state"][hole, 0], [1, 2]).any()
    # The source's frame reaches the estimator within a tick, which needs
    # reset_after, then a tick more; the selectors read it a tick later.
    reset_after = scenario.estimator.hand_state_estimator.reset_after
    lost = hole & (t > last + reset_after + 2.5 * period)
    assert lost.sum() > HOLE / period / 2
    assert not out["hand_tracking"][lost, 0].any()
    released = hole & (t > last + reset_after + 3.5 * period)
    assert (out["target_object_index"][released, 0] == -1).all()
    assert (out["grip"][released, 0] == 0).all()
    assert (out["target_confidence"][released, 0] == 0).all()
    # The device opens loss_time after the target went.
    loss_time = scenario.device.intent.loss_time
    opened = hole & (t > last + reset_after + loss_time + 4.5 * period)
    assert (out["device_state"][opened, 0] == DEVICE_STATES.index("open")).all()
