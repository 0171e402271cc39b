import numpy as np
import pytest
from numpy.testing import assert_allclose

from igrip_drake.estimator.systems.grip_selector import (
    ArrivalHeight,
    ClassifyGrip,
    GripSelector,
    GripSelectorParams,
)
from igrip_drake.estimator.wires import NO_GRIP, PALMAR, PINCH

K = 2


def test_classify_grip_zones_and_gap():
    palmar, pinch = (-1.0, 0.05), (0.08, 1.0)
    assert ClassifyGrip(0.0, NO_GRIP, palmar, pinch) == PALMAR
    assert ClassifyGrip(-2.0, NO_GRIP, palmar, pinch) == PALMAR
    assert ClassifyGrip(0.1, NO_GRIP, palmar, pinch) == PINCH
    # The gap keeps the previous grip: hysteresis.
    assert ClassifyGrip(0.065, PALMAR, palmar, pinch) == PALMAR
    assert ClassifyGrip(0.065, PINCH, palmar, pinch) == PINCH
    assert ClassifyGrip(0.075, NO_GRIP, palmar, pinch) == PINCH


@pytest.fixture
def grip_scene(make_scene):
    def make(reference="hand", time_constant=1e-6):
        params = GripSelectorParams(
            reference_point=reference, time_constant=time_constant
        )
        return make_scene(lambda objects: GripSelector(objects, K, params, 1 / 30))

    return make


def Step(scene, p_WH, target, future=None, v_WH=(0, 0, 0)):
    scene.Fix("estimated_hand_state", np.concatenate([p_WH, v_WH, np.zeros(3)]))
    scene.Fix("hand_tracking", [1.0, 0.0])
    scene.Fix("target_object_index", [target])
    if future is None:
        future = np.tile(np.concatenate([p_WH, np.zeros(3)]), K)
    scene.Fix("future_trajectory", future)
    scene.Update()
    return (
        int(scene.Output("grip")[0]),
        scene.Output("object_grips").astype(int),
        scene.Output("hand_heights"),
    )


def test_height_in_object_frame_decides(grip_scene, scene_objects):
    scene = grip_scene()
    mustard = scene_objects[0]
    top = mustard.X_WR[:3, 3] + [0.05, 0.0, mustard.model.z_max_R]
    grip, grips, heights = Step(scene, top, target=0)
    assert grip == PINCH
    assert_allclose(heights, top[2] - np.array([o.X_WR[2, 3] for o in scene_objects]))
    middle = mustard.X_WR[:3, 3] + [0.08, 0.0, 0.0]
    grip, grips, _ = Step(scene, middle, target=0)
    assert grip == PALMAR
    assert grips[0] == PALMAR


def test_grip_of_the_target_only(grip_scene, scene_objects):
    scene = grip_scene()
    p = scene_objects[0].X_WR[:3, 3] + [0.05, 0, scene_objects[0].model.z_max_R]
    assert Step(scene, p, target=-1)[0] == NO_GRIP
    grip, grips, _ = Step(scene, p, target=1)
    assert grip == grips[1]


def test_future_end_reference(grip_scene, scene_objects):
    scene = grip_scene("future_end")
    mustard = scene_objects[0]
    low = mustard.X_WR[:3, 3] + [0.1, 0, -0.05]
    high = mustard.X_WR[:3, 3] + [0.05, 0, mustard.model.z_max_R]
    future = np.concatenate([low, np.zeros(3), high, np.zeros(3)])
    assert Step(scene, low, target=0, future=future)[0] == PINCH


def test_grip_follows_the_target_input_at_once(grip_scene, scene_objects):
    scene = grip_scene()
    p = scene_objects[0].X_WR[:3, 3] + [0.05, 0, scene_objects[0].model.z_max_R]
    Step(scene, p, target=-1)
    scene.Fix("target_object_index", [0])
    assert int(scene.Output("grip")[0]) == PINCH  # no tick needed


def test_arrival_height_follows_the_heading():
    # 0.3 m from the axis, rising 1 m per 2 m of approach.
    p_RH, v_RH = np.array([0.3, 0.0, 0.0]), np.array([-0.5, 0.0, 0.25])
    z = ArrivalHeight(p_RH, v_RH, radius=0.05, clearance=0.05, max_lookahead=1.0)
    assert_allclose(z, 0.1)
    capped = ArrivalHeight(p_RH, v_RH, radius=0.05, clearance=0.05, max_lookahead=0.2)
    assert_allclose(capped, 0.05)
    leaving = ArrivalHeight(p_RH, -v_RH, radius=0.05, clearance=0.05, max_lookahead=1)
    assert leaving == 0.0


def test_heading_predicts_a_pinch_while_still_low(grip_scene, scene_objects):
    scene = grip_scene("heading")
    mustard = scene_objects[0]
    c = mustard.X_WR[:3, 3]
    p_WH = c + [0.0, -0.25, -0.02]  # below mid-height, 25 cm in front
    rising = np.array([0.0, 0.5, 0.5 * 0.14 / 0.16])  # heading above the top
    grip, grips, heights = Step(scene, p_WH, target=0, v_WH=rising)
    assert grip == PINCH
    assert heights[0] > mustard.model.grip_zones.pinch[0]
    level = np.array([0.0, 0.5, 0.0])
    scene2 = grip_scene("heading")
    assert Step(scene2, p_WH, target=0, v_WH=level)[0] == PALMAR


def test_object_grips_and_heights_show_this_ticks_step(grip_scene, scene_objects):
    """The outputs are the step from the state and the inputs as they stand
    (no tick of delay behind the estimate); the update stores that step."""
    scene = grip_scene()
    system = scene.system
    assert system.num_discrete_state_groups() == 3
    p = scene_objects[0].X_WR[:3, 3] + [0.05, 0, scene_objects[0].model.z_max_R]
    scene.Fix("estimated_hand_state", np.concatenate([p, np.zeros(6)]))
    scene.Fix("hand_tracking", [1.0, 0.0])
    scene.Fix("target_object_index", [0])
    scene.Fix("future_trajectory", np.tile(np.concatenate([p, np.zeros(3)]), K))
    shown = scene.Output("object_grips"), scene.Output("hand_heights")
    assert int(scene.Output("grip")[0]) == PINCH  # before any update
    scene.Update()
    state = scene.system_context.get_discrete_state()
    assert_allclose(shown[0], state.get_value(0))
    assert_allclose(shown[1], state.get_value(1))
    state_port = system.get_estimated_hand_state_input_port().get_index()
    target_port = system.get_target_object_index_input_port().get_index()
    for name in ("object_grips", "hand_heights"):
        o = system.GetOutputPort(name).get_index()
        assert system.HasDirectFeedthrough(state_port, o)
        assert not system.HasDirectFeedthrough(target_port, o)
