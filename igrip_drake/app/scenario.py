"""Scenarios: the objects, the hands, the input source and the parameters.

A scenario is YAML loaded by Drake's strict ``yaml_load_typed`` into the
dataclasses below (a misspelt key is an error). The source is a tagged union:
``source: !Simulated {...}`` or ``source: !Recorded {file: ...}``.
"""

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw

from igrip_drake.device.diagrams.assistive_hand import DeviceParams
from igrip_drake.estimator.objects import ObjectModel, PlacedObject
from igrip_drake.estimator.params import EstimatorParams
from igrip_drake.estimator.ray_casting import RAY_BACKENDS
from igrip_drake.estimator.systems.grip_selector import REFERENCE_POINTS
from igrip_drake.inputs.models import ModelError, PrepareObjectModel
from igrip_drake.inputs.recording import HANDS, ReadRecording, Recording
from igrip_drake.simulation.simulator import (
    DefaultSessionTrials,
    ReachSimulatorParams,
    SimulateSession,
    TrialSpec,
)
from igrip_drake.visualization.systems.intent_visualizer import IntentVisualizerParams

DEFAULT_SCENARIO_FILE = Path(__file__).parent / "scenarios" / "default.yaml"


class ScenarioError(Exception):
    """A scenario that cannot be used; the message names the file and field."""


@dataclasses.dataclass
class ObjectPlacement:
    """An object standing in the scene.

    Attributes:
      name: a catalogue name (models/objects.yaml), or any name for `mesh`.
      mesh: path of a user mesh (OBJ/STL/PLY), relative to the scenario file;
        empty for a catalogue object.
      position: where the object's axis meets the table, and the height of
        its base above the table: [x, y, z] in W (m).
      rpy_deg: orientation of the object frame R in W (roll, pitch, yaw, deg);
        zeros stand the object upright.
    """

    name: str = ""
    mesh: str = ""
    position: list[float] = dataclasses.field(default_factory=lambda: [0.0] * 3)
    rpy_deg: list[float] = dataclasses.field(default_factory=lambda: [0.0] * 3)

    def X_WR(self, model: ObjectModel) -> np.ndarray:
        """The pose of R that puts the object's base at `position`."""
        R_WR = RollPitchYaw(np.radians(self.rpy_deg)).ToRotationMatrix()
        p_WR = np.array(self.position) + R_WR.multiply([0.0, 0.0, -model.z_min_R])
        return RigidTransform(R_WR, p_WR).GetAsMatrix4()


@dataclasses.dataclass
class Recorded:
    """Input from a recording file (path relative to the scenario file)."""

    file: str = ""


@dataclasses.dataclass
class Simulated:
    """Input from the seeded human-reach simulator."""

    seed: int = 0
    trials: list[TrialSpec] = dataclasses.field(default_factory=DefaultSessionTrials)
    simulator: ReachSimulatorParams = dataclasses.field(
        default_factory=ReachSimulatorParams
    )


@dataclasses.dataclass
class VisualizationParams:
    """How a run is drawn in Meshcat (only when one is given).

    Attributes:
      camera_position: where the camera starts, in W (m): above the
        participant's right shoulder.
      camera_target: the point it looks at, in W (m).
      overlay: the estimator's drawing (IntentVisualizerParams).
    """

    camera_position: list[float] = dataclasses.field(
        default_factory=lambda: [0.3, -0.3, 0.36]
    )
    camera_target: list[float] = dataclasses.field(
        default_factory=lambda: [-0.04, 0.12, 0.06]
    )
    overlay: IntentVisualizerParams = dataclasses.field(
        default_factory=IntentVisualizerParams
    )


def _DefaultObjects() -> list[ObjectPlacement]:
    names = [
        "003_cracker_box",
        "021_bleach_cleanser",
        "006_mustard_bottle",
        "005_tomato_soup_can",
    ]
    xs = [-0.24, -0.08, 0.08, 0.24]
    return [
        ObjectPlacement(name=n, position=[x, 0.18, 0.0])
        for n, x in zip(names, xs, strict=True)
    ]


@dataclasses.dataclass
class Scenario:
    """Everything one run needs.

    Attributes:
      objects: the objects; with a Recorded source their poses come from the
        recording (placements are ignored), and an empty list takes the
        recording's objects from the catalogue.
      hands: the hands to estimate.
      source: !Simulated or !Recorded.
      estimator: the estimator's parameters.
      device: the assistive hand of `igrip device-demo`.
      visualization: how a run is drawn in Meshcat, when it is.
      duration: simulated time (s); 0 plays the whole source.
      base_dir: the folder relative paths are resolved against (set by
        LoadScenario to the scenario file's folder).
    """

    objects: list[ObjectPlacement] = dataclasses.field(default_factory=_DefaultObjects)
    hands: list[str] = dataclasses.field(default_factory=lambda: list(HANDS))
    source: Recorded | Simulated = dataclasses.field(default_factory=Simulated)
    estimator: EstimatorParams = dataclasses.field(default_factory=EstimatorParams)
    device: DeviceParams = dataclasses.field(default_factory=DeviceParams)
    visualization: VisualizationParams = dataclasses.field(
        default_factory=VisualizationParams
    )
    duration: float = 0.0
    base_dir: str = ""

    def Resolve(self, path: str) -> Path:
        """A path of the scenario, relative to its base_dir."""
        p = Path(path).expanduser()
        return p if p.is_absolute() or not self.base_dir else Path(self.base_dir) / p


def LoadScenario(
    *,
    filename: str | Path | None = None,
    data: str | None = None,
    scenario_name: str | None = None,
) -> Scenario:
    """Loads a Scenario from a YAML file or string, strictly.

    Args:
      filename: a YAML file; relative paths inside resolve against its folder.
      data: YAML text (instead of a file).
      scenario_name: the top-level key holding the scenario, if any.

    Raises:
      ScenarioError: one line naming the file and what is wrong.
    """
    where = str(filename) if filename is not None else "<scenario data>"
    if (filename is None) == (data is None):
        raise ScenarioError("LoadScenario: give exactly one of filename or data")
    if filename is not None and not Path(filename).is_file():
        raise ScenarioError(f"{where}: no such scenario file")
    try:
        scenario = yaml_load_typed(
            schema=Scenario,
            filename=str(filename) if filename is not None else None,
            data=data,
            child_name=scenario_name,
        )
    except (RuntimeError, KeyError, ValueError, TypeError, AssertionError) as e:
        message = str(e).strip().splitlines()[0] if str(e).strip() else repr(e)
        if scenario_name is not None and isinstance(e, KeyError):
            message = f"no scenario named {scenario_name!r}"
        raise ScenarioError(f"{where}: {message}") from None
    if filename is not None and not scenario.base_dir:
        scenario.base_dir = str(Path(filename).resolve().parent)
    _Validate(scenario, where)
    return scenario


def _Validate(scenario: Scenario, where: str) -> None:
    """Checks what the schema cannot; raises ScenarioError."""

    def fail(field: str, message: str):
        raise ScenarioError(f"{where}: {field}: {message}")

    if not scenario.hands:
        fail("hands", "expected at least one of 'left', 'right'")
    for hand in scenario.hands:
        if hand not in HANDS:
            fail("hands", f"expected 'left' or 'right', got {hand!r}")
    if len(set(scenario.hands)) != len(scenario.hands):
        fail("hands", "a hand is listed twice")
    names = [o.name for o in scenario.objects]
    for i, o in enumerate(scenario.objects):
        if not o.name:
            fail(f"objects[{i}].name", "expected a name")
        if len(o.position) != 3:
            fail(f"objects[{i}].position", f"expected 3 numbers, got {len(o.position)}")
        if len(o.rpy_deg) != 3:
            fail(f"objects[{i}].rpy_deg", f"expected 3 numbers, got {len(o.rpy_deg)}")
    if len(set(names)) != len(names):
        fail("objects", "an object name is listed twice")
    if isinstance(scenario.source, Recorded):
        if not scenario.source.file:
            fail("source.file", "expected the path of a recording")
    else:
        if not scenario.objects:
            fail("objects", "a simulated scene needs at least one object")
        for i, trial in enumerate(scenario.source.trials):
            if trial.hand not in scenario.hands:
                fail(
                    f"source.trials[{i}].hand",
                    f"expected one of the scenario's hands {scenario.hands},"
                    f" got {trial.hand!r}",
                )
            if trial.target and trial.target not in names:
                fail(
                    f"source.trials[{i}].target",
                    f"expected one of the scenario's objects {names},"
                    f" got {trial.target!r}",
                )
    estimator = scenario.estimator
    if not estimator.update_period > 0:
        fail("estimator.update_period", "expected a positive period (s)")
    selector = estimator.target_selector
    for key in ("fast_weights", "slow_weights"):
        weights = getattr(selector, key)
        if len(weights) != 4 or min(weights) < 0 or sum(weights) <= 0:
            fail(
                f"estimator.target_selector.{key}",
                "expected 4 non-negative weights (rays, distance derivative,"
                " distance, future distance) with a positive sum",
            )
    if estimator.trajectory_predictor.num_points < 1:
        fail("estimator.trajectory_predictor.num_points", "expected at least 1")
    if estimator.intent_metrics.rays_across < 2:
        fail("estimator.intent_metrics.rays_across", "expected at least 2")
    if estimator.intent_metrics.ray_backend not in RAY_BACKENDS:
        fail(
            "estimator.intent_metrics.ray_backend",
            f"expected one of {', '.join(RAY_BACKENDS)},"
            f" got {estimator.intent_metrics.ray_backend!r}",
        )
    reference = estimator.grip_selector.reference_point
    if reference not in REFERENCE_POINTS:
        fail(
            "estimator.grip_selector.reference_point",
            f"expected one of {', '.join(REFERENCE_POINTS)}, got {reference!r}",
        )
    visualization = scenario.visualization
    for key in ("camera_position", "camera_target"):
        if len(getattr(visualization, key)) != 3:
            fail(f"visualization.{key}", "expected [x, y, z] (m)")
    overlay = visualization.overlay
    for key in ("trail_length", "trail_every", "rim_rays"):
        if getattr(overlay, key) < 1:
            fail(f"visualization.overlay.{key}", "expected at least 1")
    if overlay.max_impacts < 0:
        fail("visualization.overlay.max_impacts", "expected 0 or more")
    if scenario.duration < 0:
        fail("duration", "expected a non-negative duration (s)")
    if not scenario.device.time_step > 0:
        fail("device.time_step", "expected a positive time step (s)")
    try:
        scenario.device.intent.Check()
    except ValueError as e:
        fail("device.intent", str(e))


@dataclasses.dataclass
class ScenarioInputs:
    """A scenario's prepared objects and input streams.

    Attributes:
      recording: the streams (simulated, or read from the file), SI, in W.
      objects: the objects in the recording's object order, each at its
        initial pose (its placement, or its first detection).
    """

    recording: Recording
    objects: list[PlacedObject]


def PrepareObject(scenario: Scenario, placement: ObjectPlacement) -> ObjectModel:
    """The prepared model of a placement (catalogue name or user mesh)."""
    source = str(scenario.Resolve(placement.mesh)) if placement.mesh else placement.name
    model = PrepareObjectModel(source)
    if placement.mesh:
        model = dataclasses.replace(model, name=placement.name)
    return model


def LoadScenarioInputs(scenario: Scenario) -> ScenarioInputs:
    """Simulates or reads the scenario's source and prepares its objects.

    Raises:
      ScenarioError, RecordingError, ModelError: with one-line messages.
    """
    source = scenario.source
    if isinstance(source, Simulated):
        placed = [
            PlacedObject(model, placement.X_WR(model))
            for placement in scenario.objects
            for model in [PrepareObject(scenario, placement)]
        ]
        try:
            recording = SimulateSession(
                placed, source.trials, source.simulator, seed=source.seed
            )
        except ValueError as e:
            raise ScenarioError(f"source: {e}") from None
        return ScenarioInputs(recording, placed)
    path = scenario.Resolve(source.file)
    recording = ReadRecording(path)
    placements = {o.name: o for o in scenario.objects}
    if placements and set(placements) != set(recording.object_names):
        raise ScenarioError(
            f"{path}: objects {sorted(recording.object_names)} differ from the"
            f" scenario's objects {sorted(placements)}"
        )
    placed = []
    for j, name in enumerate(recording.object_names):
        placement = placements.get(name, ObjectPlacement(name=name))
        try:
            model = PrepareObject(scenario, placement)
        except ModelError as e:
            raise ModelError(f"{path}: object {name!r}: {e}") from None
        seen = np.flatnonzero(recording.object_detected[:, j])
        if len(seen) == 0:
            raise ScenarioError(f"{path}: object {name!r} is never detected")
        k = seen[0]
        X_WO = RigidTransform(
            Quaternion(recording.object_quaternions[k, j]),
            recording.object_positions[k, j],
        )
        placed.append(PlacedObject(model, X_WO.GetAsMatrix4() @ np.asarray(model.X_OR)))
    return ScenarioInputs(recording, placed)
