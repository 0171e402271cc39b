"""i-GRIP driving a Drake model of an assistive hand, through the public
builder (AddIgripEstimator) and its exported ports only."""

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import Diagram, DiagramBuilder

from igrip_drake.app.diagrams.igrip_diagram import AddScenarioEstimator
from igrip_drake.app.scenario import (
    LoadScenarioInputs,
    Scenario,
    ScenarioError,
    ScenarioInputs,
)
from igrip_drake.device.diagrams.assistive_hand import (
    DEVICE_OUTPUTS,
    DIGIT_JOINTS,
    AddAssistiveHandModel,
    AddDeviceController,
    DeviceModelError,
)
from igrip_drake.inputs.recording import Recording

__all__ = ["DEVICE_OUTPUTS", "DIGIT_JOINTS", "MakeDeviceDemoDiagram"]


def FirstHandPosition(recording: Recording, hand: str) -> np.ndarray:
    """The hand's first measured position (m, W); zeros if never seen."""
    p = np.asarray(recording.hands[hand], dtype=float)
    seen = np.flatnonzero(np.all(np.isfinite(p), axis=1))
    return p[seen[0]] if len(seen) else np.zeros(3)


def MakeDeviceDemoDiagram(
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    *,
    inputs: ScenarioInputs | None = None,
) -> Diagram:
    """The estimator driving one assistive hand per estimated hand.

    A MultibodyPlant (discrete, ``scenario.device.time_step``) holds the
    hand models (AddAssistiveHandModel); its SceneGraph also holds the
    objects (ObjectPoseSource), which the estimator (AddIgripEstimator)
    reads. Per hand: RecordingSource → estimator → DeviceIntent → the
    plant's PD-controlled digit actuators, and estimator → HandFollower →
    the carrier's actuators. The loop closes through the plant's state
    and the estimator's state only: no algebraic loop.

    Exports, per hand, the estimator's outputs and DEVICE_OUTPUTS as
    "<hand>/<name>" ("digit_state" is the hand model's [q, v] from the
    plant, "carrier_state" the carrier's [p_WP, v_WP]), and "object_poses".
    With `meshcat`, AddIgripVisualizers draws the illustration geometry
    (objects and the device hands, under "/drake/objects") and each hand's
    estimator (under "/igrip/<hand>"), as MakeIgripDiagram does.

    Args:
      scenario: objects, hands, source, estimator and device parameters.
      meshcat: an optional Meshcat, started by the caller.
      inputs: the scenario's prepared inputs (LoadScenarioInputs), if any.
    """
    if inputs is None:
        inputs = LoadScenarioInputs(scenario)
    recording = inputs.recording
    device = scenario.device
    period = scenario.estimator.update_period
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=device.time_step, discrete_contact_approximation="sap"
        ),
        builder,
    )
    start = {h: FirstHandPosition(recording, h) for h in scenario.hands}
    try:
        models = {
            h: AddAssistiveHandModel(plant, h, device, start[h]) for h in scenario.hands
        }
    except DeviceModelError as e:
        raise ScenarioError(str(e)) from None
    plant.Finalize()
    added = AddScenarioEstimator(builder, scene_graph, scenario, inputs, meshcat)
    for hand, ports in added.estimator.hands.items():
        intent = AddDeviceController(
            builder, plant, models[hand], ports, device, period
        )
        exports = {
            "digit_state": plant.get_state_output_port(models[hand].instance),
            "carrier_state": plant.get_state_output_port(models[hand].carrier),
        }
        for name in DEVICE_OUTPUTS:
            if name not in exports:
                exports[name] = intent.GetOutputPort(name)
        for name in DEVICE_OUTPUTS:
            builder.ExportOutput(exports[name], f"{hand}/{name}")
    diagram = builder.Build()
    diagram.set_name("igrip_device_demo")
    return diagram
