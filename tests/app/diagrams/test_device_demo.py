import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from igrip_drake.app.device_runner import RunDeviceDemo
from igrip_drake.app.diagrams.device_demo import (
    DEVICE_OUTPUTS,
    DIGIT_JOINTS,
    MakeDeviceDemoDiagram,
)
from igrip_drake.app.scenario import LoadScenario, LoadScenarioInputs, ScenarioError
from igrip_drake.estimator.diagrams.igrip_estimator import HAND_OUTPUTS

# A right-hand pinch of the mustard bottle's cap, a rest, and a reach to
# empty table space past the objects (idle segments shortened for speed).
SCENARIO = """
objects:
- {name: 003_cracker_box, position: [-0.24, 0.18, 0.0]}
- {name: 021_bleach_cleanser, position: [-0.08, 0.18, 0.0]}
- {name: 006_mustard_bottle, position: [0.08, 0.18, 0.0]}
- {name: 005_tomato_soup_can, position: [0.24, 0.18, 0.0]}
hands: [right]
source: !Simulated
  seed: 3
  trials:
  - {hand: right, target: 006_mustard_bottle, grip: pinch}
  - {hand: right, kind: rest}
  - {hand: right, kind: empty_reach}
  simulator: {idle_duration: [1.5, 2.0]}
"""


@pytest.fixture(scope="module")
def scenario_inputs():
    scenario = LoadScenario(data=SCENARIO)
    return scenario, LoadScenarioInputs(scenario)


@pytest.fixture(scope="module")
def demo_run(scenario_inputs):
    scenario, inputs = scenario_inputs
    return RunDeviceDemo(scenario, inputs=inputs)


def test_composed_diagram_builds_without_algebraic_loop_and_simulates(
    scenario_inputs,
):
    scenario, inputs = scenario_inputs
    # The loop plant → SceneGraph → estimator → device → plant is real (the
    # estimator queries the SceneGraph that the plant poses); Build() would
    # raise on an algebraic loop.
    diagram = MakeDeviceDemoDiagram(scenario, inputs=inputs)
    assert diagram.get_name() == "igrip_device_demo"
    names = {
        diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())
    }
    assert {f"right/{n}" for n in HAND_OUTPUTS + DEVICE_OUTPUTS} <= names
    for system in ("plant", "right/device_intent", "right/hand_follower"):
        diagram.GetSubsystemByName(system)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.5)
    context = simulator.get_context()
    assert diagram.GetOutputPort("right/device_state").Eval(context)[0] == 0
    q = diagram.GetOutputPort("right/digit_state").Eval(context)[: len(DIGIT_JOINTS)]
    # Open, give or take the few hundredths of a radian the digits sway
    # while the carrier follows the resting hand's noisy estimate.
    np.testing.assert_allclose(q, scenario.device.intent.open_posture, atol=0.04)
    # The carrier holds the hand model at the (resting) hand.
    p_WP = diagram.GetOutputPort("right/carrier_state").Eval(context)[:3]
    p_WH = diagram.GetOutputPort("right/estimated_hand_state").Eval(context)[:3]
    assert np.linalg.norm(p_WP - p_WH) < 0.01


def test_device_geometry_is_invisible_to_the_estimator(scenario_inputs):
    scenario, inputs = scenario_inputs
    diagram = MakeDeviceDemoDiagram(scenario, inputs=inputs)
    plant = diagram.GetSubsystemByName("plant")
    inspector = diagram.GetSubsystemByName("scene_graph").model_inspector()
    ids = inspector.GetAllGeometryIds()
    device = [g for g in ids if inspector.GetOwningSourceName(g) == plant.get_name()]
    assert len(device) > 5
    for g in device:
        assert inspector.GetIllustrationProperties(g) is not None
        assert inspector.GetPerceptionProperties(g) is None  # no ray hits it
        assert inspector.GetProximityProperties(g) is None  # no distance to it


def test_pinch_reach_preshapes_to_pinch_before_contact_then_closes(demo_run):
    reach, *_ = demo_run.Events()
    trial = reach.trial
    assert trial.target == "006_mustard_bottle" and trial.grip == "pinch"
    assert reach.preshape_grip == "pinch"
    assert demo_run.object_names[reach.preshape_object] == trial.target
    assert reach.preshape_time < trial.contact_time
    assert reach.grip_at_contact == "pinch"
    assert demo_run.object_names[reach.object_at_contact] == trial.target
    assert reach.state_at_contact in ("pinch_preshape", "pinch_closed")
    assert reach.closed_grip == "pinch"
    assert abs(reach.closed_time - trial.contact_time) < 0.3
    assert reach.opened_time is not None and reach.opened_time > trial.contact_time
    # The command is the posture of the state; the plant's PD actuators
    # track it (time constant about 0.2 s).
    log = demo_run.hands["right"]
    params = demo_run.scenario.device.intent
    command = log.outputs["digit_command"]
    before = np.searchsorted(log.times, reach.closed_time) - 1
    np.testing.assert_allclose(command[before], params.pinch_preshape)
    settled = np.searchsorted(log.times, reach.closed_time + 0.6)
    assert log.times[settled] < reach.opened_time
    np.testing.assert_allclose(command[settled], params.pinch_closed)
    q = log.outputs["digit_state"][settled, : len(DIGIT_JOINTS)]
    np.testing.assert_allclose(q, params.pinch_closed, atol=0.1)


def test_rest_and_passing_by_never_close(demo_run):
    _, rest, passing = demo_run.Events()
    assert (rest.trial.kind, passing.trial.kind) == ("rest", "empty_reach")
    for idle in (rest, passing):
        assert idle.closures == 0
        assert idle.preshapes == 0
        assert idle.closed_time is None


def test_carrier_follows_the_tracked_hand(demo_run):
    log = demo_run.hands["right"]
    tracked = log.outputs["hand_tracking"][:, 0] > 0.5
    error = np.linalg.norm(
        log.outputs["carrier_state"][tracked, :3]
        - log.outputs["estimated_hand_state"][tracked, :3],
        axis=1,
    )
    assert np.median(error) < 0.01


def test_postures_that_do_not_fit_the_model_are_a_scenario_error(scenario_inputs):
    _, inputs = scenario_inputs
    postures = (
        "open_posture",
        "palmar_preshape",
        "pinch_preshape",
        "palmar_closed",
        "pinch_closed",
    )
    two_joints = ", ".join(f"{name}: [0, 0]" for name in postures)
    bad = LoadScenario(data=SCENARIO + f"device: {{intent: {{{two_joints}}}}}\n")
    with pytest.raises(ScenarioError, match="6 digit joints"):
        MakeDeviceDemoDiagram(bad, inputs=inputs)
