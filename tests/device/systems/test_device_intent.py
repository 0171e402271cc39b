import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from igrip_drake.device.systems.device_intent import (
    DEVICE_STATES,
    DeviceIntent,
    DeviceIntentParams,
)

N = 2
PERIOD = 1 / 30
FAR = 0.3
NEAR = 0.03  # within contact_distance
CODES = {name: code for code, name in enumerate(DEVICE_STATES)}


class Harness:
    """DeviceIntent alone, its inputs fixed, stepped tick by tick."""

    def __init__(self, params: DeviceIntentParams | None = None):
        self.params = params or DeviceIntentParams()
        self.system = DeviceIntent(N, self.params, PERIOD)
        self.context = self.system.CreateDefaultContext()
        self.tick = 0
        self.Set(target=-1, grip=0, confidence=0.0, distances=[FAR, FAR])

    def Set(self, *, target, grip, confidence, distances, speed=0.0):
        s, c = self.system, self.context
        s.get_target_object_index_input_port().FixValue(c, [target])
        s.get_grip_input_port().FixValue(c, [grip])
        s.get_target_confidence_input_port().FixValue(c, [confidence])
        s.get_object_distances_input_port().FixValue(c, distances)
        s.get_estimated_hand_state_input_port().FixValue(
            c, [0, 0, 0, speed, 0, 0, 0, 0, 0]
        )

    def Step(self, ticks: int = 1) -> str:
        """Applies `ticks` periodic updates; returns the state's name."""
        for _ in range(ticks):
            self.context.SetTime(self.tick * PERIOD)
            self.context.SetDiscreteState(
                self.system.EvalUniquePeriodicDiscreteUpdate(self.context)
            )
            self.tick += 1
        return self.State()

    def State(self) -> str:
        code = self.system.get_device_state_output_port().Eval(self.context)[0]
        return DEVICE_STATES[int(code)]

    def Object(self) -> int:
        return int(self.system.get_device_object_output_port().Eval(self.context)[0])

    def Command(self) -> np.ndarray:
        return self.system.get_digit_command_output_port().Eval(self.context)

    def Decide(self, target=1, grip=2, distance=FAR, confidence=0.7, speed=0.5):
        distances = [FAR] * N
        distances[target] = distance
        self.Set(
            target=target,
            grip=grip,
            confidence=confidence,
            distances=distances,
            speed=speed,
        )


def Preshaped(grip=2) -> Harness:
    """A device pre-shaped for object 1 (pinch by default)."""
    h = Harness()
    h.Decide(grip=grip)
    h.Step(5)
    assert h.State() == ("pinch_preshape" if grip == 2 else "palmar_preshape")
    return h


def test_starts_open_with_the_open_posture():
    h = Harness()
    assert h.State() == "open" and h.Object() == -1
    assert_allclose(h.Command(), h.params.open_posture)


def test_stable_decision_preshapes_for_its_grip():
    h = Harness()
    h.Decide(target=1, grip=2)
    assert h.Step() == "open"  # seen once: not yet stable
    assert h.Step() == "pinch_preshape"  # decided for dwell_time (1 tick)
    assert h.Object() == 1
    assert_allclose(h.Command(), h.params.pinch_preshape)
    h = Harness()
    h.Decide(target=0, grip=1)
    assert h.Step(2) == "palmar_preshape"
    assert_allclose(h.Command(), h.params.palmar_preshape)


def test_flickering_or_weak_decision_does_not_preshape():
    h = Harness()
    for _ in range(10):
        h.Decide(target=1, grip=2)
        h.Step()
        h.Decide(target=1, grip=1)  # the grip flips every tick
        assert h.Step() == "open"
    h.Decide(target=1, grip=2, confidence=0.3)  # under confidence_threshold
    assert h.Step(10) == "open"
    h.Decide(target=1, grip=0)  # no grip yet
    assert h.Step(10) == "open"


def test_contact_closes_when_the_hand_has_arrived():
    h = Preshaped()
    h.Decide(distance=NEAR, speed=0.5)  # close but still fast: not arrived
    assert h.Step(3) == "pinch_preshape"
    h.Decide(distance=NEAR, speed=0.1)
    assert h.Step() == "pinch_closed"
    assert_allclose(h.Command(), h.params.pinch_closed)
    h = Preshaped(grip=1)
    h.Decide(grip=1, distance=NEAR, speed=0.1)
    assert h.Step() == "palmar_closed"
    assert_allclose(h.Command(), h.params.palmar_closed)


def test_closed_holds_while_near_or_untracked_and_opens_when_the_hand_leaves():
    h = Preshaped()
    h.Decide(distance=NEAR, speed=0.0)
    assert h.Step() == "pinch_closed"
    # The estimator's decisions no longer matter while holding...
    h.Set(target=0, grip=1, confidence=0.9, distances=[NEAR, 0.1])
    assert h.Step(10) == "pinch_closed"
    # ...nor does losing the hand (infinite distances).
    h.Set(target=-1, grip=0, confidence=0.0, distances=[np.inf, np.inf])
    assert h.Step(30) == "pinch_closed"
    h.Decide(distance=0.15, speed=0.8)  # beyond release_distance
    assert h.Step() == "open"
    assert h.Object() == -1
    assert_allclose(h.Command(), h.params.open_posture)


def test_released_object_is_not_preshaped_again_until_it_stops_being_the_target():
    h = Preshaped()
    h.Decide(distance=NEAR, speed=0.0)
    h.Step()
    h.Decide(distance=0.15, speed=0.8)  # leaving, still "going for" it
    assert h.Step() == "open"
    assert h.Step(10) == "open"
    h.Set(target=-1, grip=0, confidence=0.0, distances=[FAR, FAR])
    h.Step()
    h.Decide()  # a new reach for it
    assert h.Step(3) == "pinch_preshape"


def test_target_lost_before_contact_opens():
    h = Preshaped()
    h.Set(target=-1, grip=0, confidence=0.0, distances=[FAR, FAR])
    assert h.Step(2) == "pinch_preshape"  # a short loss is a flicker
    h.Decide()
    assert h.Step() == "pinch_preshape"
    h.Set(target=-1, grip=0, confidence=0.0, distances=[FAR, FAR])
    assert h.Step(6) == "pinch_preshape"  # lost for 5 ticks
    assert h.Step() == "open"  # lost for loss_time (6 ticks, 0.2 s)
    assert h.Object() == -1


def test_target_changing_before_contact_preshapes_for_the_new_one():
    h = Preshaped()
    h.Decide(target=0, grip=1)
    assert h.Step(7) == "open"  # object 1 lost for loss_time
    assert h.Step(3) == "palmar_preshape"
    assert h.Object() == 0


def test_stable_grip_change_changes_the_preshape():
    h = Preshaped(grip=2)
    h.Decide(grip=1)
    assert h.Step() == "pinch_preshape"
    assert h.Step() == "palmar_preshape"
    assert h.Object() == 1


def test_closes_with_the_grip_decided_at_arrival():
    h = Preshaped(grip=2)
    h.Decide(grip=1, distance=NEAR, speed=0.1)  # palmar at arrival
    assert h.Step() == "palmar_closed"


def test_preshape_does_not_close_on_another_objects_distance():
    h = Preshaped()
    h.Set(target=1, grip=2, confidence=0.7, distances=[NEAR, FAR])
    assert h.Step(5) == "pinch_preshape"


def test_outputs_depend_on_state_only():
    h = Harness()
    s = h.system
    for i in range(s.num_input_ports()):
        for o in range(s.num_output_ports()):
            assert not s.HasDirectFeedthrough(i, o)
    assert [s.get_output_port(o).get_name() for o in range(3)] == [
        "digit_command",
        "device_state",
        "device_object",
    ]
    assert s.get_digit_command_output_port().size() == 6
    assert s.get_object_distances_input_port().size() == N


def test_feedback_through_the_device_builds_without_algebraic_loop():
    # The command fed back into the device's own inputs (a stand-in for the
    # plant → estimator loop): only the state-only outputs make it buildable.
    builder = DiagramBuilder()
    device = builder.AddSystem(DeviceIntent(N, DeviceIntentParams(), PERIOD))
    builder.Connect(device.get_device_object_output_port(), device.GetInputPort("grip"))
    builder.Connect(
        device.get_device_state_output_port(),
        device.get_target_object_index_input_port(),
    )
    for name, size in (("target_confidence", 1), ("object_distances", N)):
        source = builder.AddSystem(ConstantVectorSource(np.zeros(size)))
        builder.Connect(source.get_output_port(), device.GetInputPort(name))
    source = builder.AddSystem(ConstantVectorSource(np.zeros(9)))
    builder.Connect(
        source.get_output_port(), device.get_estimated_hand_state_input_port()
    )
    diagram = builder.Build()
    diagram.CreateDefaultContext()


def test_inconsistent_params_are_refused():
    with pytest.raises(ValueError, match="postures"):
        DeviceIntent(N, DeviceIntentParams(pinch_closed=[0.0, 1.0]), PERIOD)
    with pytest.raises(ValueError, match="release_distance"):
        DeviceIntent(
            N, DeviceIntentParams(contact_distance=0.1, release_distance=0.05), PERIOD
        )


def test_state_codes_name_the_postures():
    assert CODES == {
        "open": 0,
        "palmar_preshape": 1,
        "pinch_preshape": 2,
        "palmar_closed": 3,
        "pinch_closed": 4,
    }
    assert DeviceIntentParams().Postures().shape == (5, 6)
