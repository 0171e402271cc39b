import numpy as np
import pytest
from numpy.testing import assert_allclose

from igrip_drake.app.scenario import (
    DEFAULT_SCENARIO_FILE,
    LoadScenario,
    ObjectPlacement,
    Recorded,
    Scenario,
    ScenarioError,
    Simulated,
)


def test_default_scenario_loads():
    scenario = LoadScenario(filename=DEFAULT_SCENARIO_FILE, scenario_name="default")
    assert isinstance(scenario.source, Simulated)
    assert [o.name for o in scenario.objects] == [
        "003_cracker_box",
        "021_bleach_cleanser",
        "006_mustard_bottle",
        "005_tomato_soup_can",
    ]
    assert scenario.hands == ["left", "right"]
    assert len(scenario.source.trials) >= 8


def test_tagged_recorded_source_and_relative_path(tmp_path):
    path = tmp_path / "scenario.yaml"
    path.write_text("source: !Recorded {file: data/run.jsonl}\nobjects: []\n")
    scenario = LoadScenario(filename=path)
    assert isinstance(scenario.source, Recorded)
    assert scenario.Resolve(scenario.source.file) == tmp_path / "data" / "run.jsonl"


def test_estimator_params_override():
    scenario = LoadScenario(
        data="estimator: {target_selector: {commit_threshold: 0.6},"
        " trajectory_predictor: {num_points: 3}}"
    )
    assert scenario.estimator.target_selector.commit_threshold == 0.6
    assert scenario.estimator.trajectory_predictor.num_points == 3


def test_device_params_and_the_device_demo_scenario():
    scenario = LoadScenario(
        data="device: {time_step: 0.002, intent: {dwell_time: 0.1,"
        " pinch_preshape: [2, 0.5, 1, 0.6, 1.5, 1.6]}}"
    )
    assert scenario.device.time_step == 0.002
    assert scenario.device.intent.dwell_time == 0.1
    assert scenario.device.intent.pinch_preshape[0] == 2
    demo = LoadScenario(filename=DEFAULT_SCENARIO_FILE, scenario_name="device_demo")
    trials = demo.source.trials
    reaches = {(t.hand, t.grip) for t in trials if t.kind == "reach"}
    assert reaches == {(h, g) for h in ("left", "right") for g in ("palmar", "pinch")}
    assert {t.kind for t in trials} >= {"rest", "empty_reach"}


def test_visualization_params_override():
    scenario = LoadScenario(
        data="visualization: {camera_target: [0, 0.2, 0.1],"
        " overlay: {trail_length: 10, max_impacts: 0}}"
    )
    assert scenario.visualization.camera_target == [0, 0.2, 0.1]
    assert scenario.visualization.overlay.trail_length == 10
    assert scenario.visualization.overlay.max_impacts == 0
    assert scenario.visualization.overlay.prefix == "igrip"


@pytest.mark.parametrize(
    "text, message",
    [
        ("estimator: {target_selektor: {}}", "target_selektor"),
        ("hands: [middle]", "hands"),
        ("objects: [{name: a, position: [1, 2]}]", "objects[0].position"),
        ("source: !Recorded {}", "source.file"),
        (
            "source: !Simulated {trials: [{hand: right, target: nothing}]}",
            "source.trials[0].target",
        ),
        ("estimator: {target_selector: {fast_weights: [1, 2]}}", "fast_weights"),
        ("estimator: {update_period: 0}", "update_period"),
        ("duration: [1]", "duration"),
        ("device: {intent: {dwel_time: 0.1}}", "dwel_time"),
        ("device: {time_step: 0}", "device.time_step"),
        ("device: {intent: {release_distance: 0.05}}", "device.intent"),
        ("device: {intent: {pinch_closed: [1, 2]}}", "device.intent"),
        ("visualization: {camera_position: [0, 1]}", "visualization.camera_position"),
        ("visualization: {overlay: {trail_lenght: 3}}", "trail_lenght"),
        ("visualization: {overlay: {rim_rays: 0}}", "visualization.overlay.rim_rays"),
    ],
)
def test_bad_scenarios_name_the_field(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text + "\n")
    with pytest.raises(ScenarioError) as e:
        LoadScenario(filename=path)
    assert str(path) in str(e.value)
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_missing_file_and_missing_name(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        LoadScenario(filename=tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="nope"):
        LoadScenario(filename=DEFAULT_SCENARIO_FILE, scenario_name="nope")


def test_placement_stands_the_object_on_the_table(object_models):
    model = object_models["006_mustard_bottle"]
    placement = ObjectPlacement(name=model.name, position=[0.1, 0.2, 0.0])
    X_WR = placement.X_WR(model)
    assert_allclose(X_WR[:3, 3], [0.1, 0.2, -model.z_min_R])
    assert_allclose(X_WR[:3, :3], np.eye(3))


def test_the_default_objects_are_the_scene_of_the_embedded_file():
    # Written once (the YAML anchor `scene`), read by Scenario's default and
    # merged into every embedded scenario.
    scene = LoadScenario(filename=DEFAULT_SCENARIO_FILE, scenario_name="scene")
    assert Scenario().objects == scene.objects
    assert len(scene.objects) == 4
    for name in ("default", "mustard_pinch", "device_demo"):
        loaded = LoadScenario(filename=DEFAULT_SCENARIO_FILE, scenario_name=name)
        assert loaded.objects == scene.objects and loaded.hands == ["left", "right"]
    # Each default is a fresh copy.
    Scenario().objects[0].position[0] = 9.0
    assert Scenario().objects == scene.objects


def test_defaults_and_an_override_on_top():
    base = LoadScenario(filename=DEFAULT_SCENARIO_FILE, scenario_name="mustard_pinch")
    override = LoadScenario(
        data="{source: !Simulated {seed: 4},"
        " estimator: {target_selector: {commit_threshold: 0.5}}}",
        defaults=base,
    )
    # What the override says, over what the base says, over the defaults.
    assert override.source.seed == 4
    assert override.source.trials == base.source.trials
    assert override.estimator.target_selector.commit_threshold == 0.5
    assert override.estimator.update_period == base.estimator.update_period
    assert override.base_dir == base.base_dir
    assert base.source.seed == 1  # the defaults are not modified
    with pytest.raises(ScenarioError, match="<scenario data>: duration"):
        LoadScenario(data="{duration: -1}", defaults=base)


def test_a_file_loaded_on_defaults_resolves_against_itself(tmp_path):
    base = LoadScenario(filename=DEFAULT_SCENARIO_FILE, scenario_name="default")
    path = tmp_path / "more.yaml"
    path.write_text("source: !Recorded {file: run.jsonl}\n")
    scenario = LoadScenario(filename=path, defaults=base)
    assert scenario.Resolve(scenario.source.file) == tmp_path / "run.jsonl"
