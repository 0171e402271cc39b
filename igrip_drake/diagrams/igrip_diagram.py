"""Builders: the i-GRIP estimator in someone's diagram, and the whole diagram."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import (
    MakeRenderEngineVtk,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    RenderEngineVtkParams,
    Role,
    SceneGraph,
)
from pydrake.systems.framework import Diagram, DiagramBuilder, InputPort, OutputPort

from igrip_drake.objects import TrackedObject
from igrip_drake.scenario import (
    EstimatorParams,
    LoadScenarioInputs,
    Scenario,
    ScenarioInputs,
)
from igrip_drake.systems.grip_selector import GripSelector
from igrip_drake.systems.hand_state_estimator import HandStateEstimator
from igrip_drake.systems.intent_metrics import IntentMetrics
from igrip_drake.systems.intent_visualizer import IntentVisualizer
from igrip_drake.systems.object_pose_source import ObjectPoseSource
from igrip_drake.systems.recording_source import RecordingSource
from igrip_drake.systems.target_distance import TargetDistance
from igrip_drake.systems.target_selector import TargetSelector
from igrip_drake.systems.trajectory_predictor import TrajectoryPredictor

HAND_OUTPUTS = (
    "estimated_hand_state",
    "hand_state_covariance",
    "hand_tracking",
    "future_trajectory",
    "prediction_horizon",
    "intent_metrics",
    "ray_casts",
    "target_object_index",
    "target_confidence",
    "object_confidences",
    "target_probabilities",
    "metric_confidences",
    "last_intent_metrics",
    "grip",
    "object_grips",
    "hand_heights",
    "target_distance",
    "object_distances",
)
"""The outputs of one hand's estimator chain, exported as "<hand>/<name>"."""

VISUALIZED_OUTPUTS = (
    "estimated_hand_state",
    "hand_tracking",
    "future_trajectory",
    "ray_casts",
    "target_object_index",
    "object_confidences",
    "grip",
    "hand_heights",
)
"""The hand outputs an IntentVisualizer reads (its inputs of the same names)."""


@dataclasses.dataclass
class HandEstimatorPorts:
    """One hand's estimator: its input and every output (see HAND_OUTPUTS).

    Attributes:
      hand_measurements: to connect to the hand's camera stream (see
        HandStateEstimator).
      outputs: output name -> OutputPort, for the names in HAND_OUTPUTS.
    """

    hand_measurements: InputPort
    outputs: dict[str, OutputPort]

    def __getattr__(self, name: str) -> OutputPort:
        try:
            return self.__dict__["outputs"][name]
        except KeyError:
            raise AttributeError(name) from None


@dataclasses.dataclass
class IgripEstimatorPorts:
    """What AddIgripEstimator added: per hand its ports, and the objects in
    the order of target indices and per-object vectors."""

    hands: dict[str, HandEstimatorPorts]
    objects: list[TrackedObject]

    @property
    def object_names(self) -> list[str]:
        return [o.name for o in self.objects]


def AddIgripEstimator(
    builder: DiagramBuilder,
    scene_graph: SceneGraph,
    objects: Sequence[TrackedObject],
    params: EstimatorParams,
    hands: Sequence[str] = ("left", "right"),
) -> IgripEstimatorPorts:
    """Adds one estimator chain per hand to `builder`, reading `scene_graph`.

    The objects must already be registered in `scene_graph` (for example by
    ObjectPoseSource, or by a MultibodyPlant, with a perception role carrying
    their RenderLabel and a watertight proximity geometry). A VTK renderer
    named ``params.intent_metrics.renderer_name`` is added to `scene_graph`
    if it has none of that name. The hands' ``hand_measurements`` inputs are
    left for the caller to connect.

    Returns:
      The per-hand ports; systems are named "<hand>/hand_state_estimator",
      "<hand>/trajectory_predictor", "<hand>/intent_metrics",
      "<hand>/target_selector", "<hand>/grip_selector" and
      "<hand>/target_distance" (the hand-to-object distances a device
      needs, as their own outputs).
    """
    renderer = params.intent_metrics.renderer_name
    if not scene_graph.HasRenderer(renderer):
        scene_graph.AddRenderer(renderer, MakeRenderEngineVtk(RenderEngineVtkParams()))
    period = params.update_period
    num_points = params.trajectory_predictor.num_points
    query = scene_graph.get_query_output_port()
    result = {}
    for hand in hands:
        estimator = builder.AddNamedSystem(
            f"{hand}/hand_state_estimator",
            HandStateEstimator(params.hand_state_estimator, period),
        )
        predictor = builder.AddNamedSystem(
            f"{hand}/trajectory_predictor",
            TrajectoryPredictor(params.trajectory_predictor),
        )
        metrics = builder.AddNamedSystem(
            f"{hand}/intent_metrics",
            IntentMetrics(objects, num_points, params.intent_metrics),
        )
        target = builder.AddNamedSystem(
            f"{hand}/target_selector",
            TargetSelector(len(objects), params.target_selector, period),
        )
        grip = builder.AddNamedSystem(
            f"{hand}/grip_selector",
            GripSelector(objects, num_points, params.grip_selector, period),
        )
        distance = builder.AddNamedSystem(
            f"{hand}/target_distance", TargetDistance(len(objects))
        )
        state = estimator.get_estimated_hand_state_output_port()
        tracking = estimator.get_hand_tracking_output_port()
        trajectory = predictor.get_future_trajectory_output_port()
        for consumer in (predictor, metrics, target, grip):
            builder.Connect(state, consumer.get_estimated_hand_state_input_port())
            builder.Connect(tracking, consumer.get_hand_tracking_input_port())
        for consumer in (metrics, grip):
            builder.Connect(trajectory, consumer.get_future_trajectory_input_port())
            builder.Connect(query, consumer.get_query_object_input_port())
        builder.Connect(
            metrics.get_intent_metrics_output_port(),
            target.get_intent_metrics_input_port(),
        )
        builder.Connect(
            estimator.get_hand_state_covariance_output_port(),
            target.get_hand_state_covariance_input_port(),
        )
        builder.Connect(
            target.get_target_object_index_output_port(),
            grip.get_target_object_index_input_port(),
        )
        builder.Connect(
            target.get_target_object_index_output_port(),
            distance.get_target_object_index_input_port(),
        )
        builder.Connect(
            target.get_last_intent_metrics_output_port(),
            distance.get_last_intent_metrics_input_port(),
        )
        outputs = {}
        for system in (estimator, predictor, metrics, target, grip, distance):
            for i in range(system.num_output_ports()):
                port = system.get_output_port(i)
                outputs[port.get_name()] = port
        assert set(outputs) == set(HAND_OUTPUTS), sorted(outputs)
        result[hand] = HandEstimatorPorts(
            estimator.get_hand_measurements_input_port(), outputs
        )
    return IgripEstimatorPorts(result, list(objects))


def MakeIgripDiagram(
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    *,
    inputs: ScenarioInputs | None = None,
) -> Diagram:
    """The whole estimator diagram, driven by the scenario's source.

    RecordingSource → ObjectPoseSource → SceneGraph, and the hands' streams
    → AddIgripEstimator. Every hand output is exported as "<hand>/<name>"
    (HAND_OUTPUTS), and the objects' poses as "object_poses". With
    `meshcat`, SceneGraph's illustration geometry is drawn there (under
    "/drake/objects") with, for each hand, an IntentVisualizer named
    "<hand>/intent_visualizer" (under "/igrip/<hand>"), and the camera is set
    from ``scenario.visualization``; the rays' impact points are then
    rendered too (IntentMetricsParams.compute_impacts) unless the overlay
    draws none (``max_impacts: 0``).

    Args:
      scenario: the objects, hands, source and estimator parameters.
      meshcat: an optional Meshcat, started by the caller.
      inputs: the scenario's prepared objects and streams, when the caller
        already has them (LoadScenarioInputs); loaded here otherwise.
    """
    if inputs is None:
        inputs = LoadScenarioInputs(scenario)
    builder = DiagramBuilder()
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    AddScenarioEstimator(builder, scene_graph, scenario, inputs, meshcat)
    diagram = builder.Build()
    diagram.set_name("igrip")
    return diagram


@dataclasses.dataclass
class ScenarioEstimator:
    """What AddScenarioEstimator added: the sources and the estimator."""

    recording_source: RecordingSource
    object_pose_source: ObjectPoseSource
    estimator: IgripEstimatorPorts


def AddScenarioEstimator(
    builder: DiagramBuilder,
    scene_graph: SceneGraph,
    scenario: Scenario,
    inputs: ScenarioInputs,
    meshcat: Meshcat | None = None,
) -> ScenarioEstimator:
    """The scenario's sources and the estimator, in `builder`.

    RecordingSource → ObjectPoseSource → `scene_graph`, and the hands'
    streams → AddIgripEstimator; every hand output is exported as
    "<hand>/<name>" (HAND_OUTPUTS), the objects' poses as "object_poses".
    With `meshcat`, AddIgripVisualizers draws them, and the rays' impact
    points are rendered (IntentMetricsParams.compute_impacts) unless the
    overlay draws none (``max_impacts: 0``).
    """
    period = scenario.estimator.update_period
    source = builder.AddNamedSystem(
        "recording_source", RecordingSource(inputs.recording, scenario.hands)
    )
    poses = builder.AddNamedSystem(
        "object_pose_source",
        ObjectPoseSource(
            scene_graph, inputs.objects, scenario.estimator.object_pose_source, period
        ),
    )
    builder.Connect(
        source.get_object_observations_output_port(),
        poses.get_object_observations_input_port(),
    )
    builder.Connect(
        poses.get_geometry_pose_output_port(),
        scene_graph.get_source_pose_port(poses.get_source_id()),
    )
    builder.ExportOutput(poses.get_object_poses_output_port(), "object_poses")
    params = scenario.estimator
    if meshcat is not None and scenario.visualization.overlay.max_impacts > 0:
        # The impacts are drawn: render the depth that gives them.
        params = dataclasses.replace(
            params,
            intent_metrics=dataclasses.replace(
                params.intent_metrics, compute_impacts=True
            ),
        )
    estimator = AddIgripEstimator(
        builder, scene_graph, poses.tracked_objects(), params, scenario.hands
    )
    for hand, ports in estimator.hands.items():
        builder.Connect(
            source.get_measurements_output_port(hand), ports.hand_measurements
        )
        for name, port in ports.outputs.items():
            builder.ExportOutput(port, f"{hand}/{name}")
    if meshcat is not None:
        AddIgripVisualizers(
            builder,
            scene_graph,
            estimator,
            poses.get_object_poses_output_port(),
            scenario,
            meshcat,
        )
    return ScenarioEstimator(source, poses, estimator)


def AddIgripVisualizers(
    builder: DiagramBuilder,
    scene_graph: SceneGraph,
    estimator: IgripEstimatorPorts,
    object_poses: OutputPort,
    scenario: Scenario,
    meshcat: Meshcat,
) -> list[IntentVisualizer]:
    """Draws the objects and each hand's estimator in `meshcat`.

    Adds a MeshcatVisualizer of SceneGraph's illustration geometry (prefix
    "objects") and an IntentVisualizer per hand of `estimator`, all
    publishing at the estimator's update period; hides Meshcat's axes and
    points the camera as ``scenario.visualization`` says.

    Returns:
      The IntentVisualizers, named "<hand>/intent_visualizer".
    """
    period = scenario.estimator.update_period
    MeshcatVisualizer.AddToBuilder(
        builder,
        scene_graph,
        meshcat,
        MeshcatVisualizerParams(
            role=Role.kIllustration, prefix="objects", publish_period=period
        ),
    )
    visualization = scenario.visualization
    meshcat.SetProperty("/Axes", "visible", False)  # not to be taken for rays
    meshcat.SetCameraPose(
        np.array(visualization.camera_position, dtype=float),
        np.array(visualization.camera_target, dtype=float),
    )
    visualizers = []
    for hand, ports in estimator.hands.items():
        visualizer = builder.AddNamedSystem(
            f"{hand}/intent_visualizer",
            IntentVisualizer(
                meshcat,
                estimator.objects,
                hand,
                scenario.estimator.trajectory_predictor.num_points,
                scenario.estimator.intent_metrics,
                visualization.overlay,
                period,
            ),
        )
        for name in VISUALIZED_OUTPUTS:
            builder.Connect(ports.outputs[name], visualizer.GetInputPort(name))
        builder.Connect(object_poses, visualizer.get_object_poses_input_port())
        visualizers.append(visualizer)
    return visualizers
