"""The objects in SceneGraph: their geometry, and their poses from detections."""

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    IllustrationProperties,
    MakePhongIllustrationProperties,
    Mesh,
    PerceptionProperties,
    ProximityProperties,
    RenderLabel,
    Rgba,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from igrip_drake.estimator.objects import PlacedObject, TrackedObject
from igrip_drake.estimator.wires import OBSERVATION_SIZE

POSE_SIZE = 7
"""Per object: p_WR (3, m), quaternion (w, x, y, z) of R_WR."""


@dataclasses.dataclass
class ObjectPoseSourceParams:
    """Parameters of ObjectPoseSource.

    Attributes:
      time_constant: of the exponential smoothing of detected poses (s);
        detections are noisy (1–2 cm, 2–5°) and objects mostly still.
      jump_distance: a detection this far (m) from the estimate is a jump...
      jump_count: ...adopted outright after this many consecutive ones (the
        object was moved), ignored otherwise (a wrong detection).
    """

    time_constant: float = 0.5
    jump_distance: float = 0.06
    jump_count: int = 3


def PoseVector(X: np.ndarray) -> np.ndarray:
    """[p (3), quaternion wxyz (4)] of a 4×4 pose."""
    q = RigidTransform(X).rotation().ToQuaternion()
    return np.concatenate([X[:3, 3], [q.w(), q.x(), q.y(), q.z()]])


def PoseMatrix(pose: np.ndarray) -> RigidTransform:
    """The RigidTransform of [p (3), quaternion wxyz (4)]."""
    q = np.asarray(pose[3:7], dtype=float)
    return RigidTransform(Quaternion(q / np.linalg.norm(q)), pose[:3])


def _InitialState(objects: Sequence[PlacedObject]) -> np.ndarray:
    """Per object: pose X_WR (7), last fused stamp (−inf), pending jumps (0)."""
    return np.array(
        [np.concatenate([PoseVector(o.X_WR), [-np.inf, 0.0]]) for o in objects]
    ).reshape(-1)


class ObjectPoseSource(LeafSystem):
    """Registers the objects in SceneGraph and poses them from detections.

    .. pydrake_system::

        name: ObjectPoseSource
        input_ports:
        - object_observations
        output_ports:
        - geometry_pose
        - object_poses

    The constructor registers a geometry source with one frame per object
    (its frame R) holding the visual mesh (illustration; perception with the
    object's RenderLabel, for the ray cones) and the watertight proximity
    mesh (signed distances). Each tick, a fresh detection X_WO becomes
    X_WR = X_WO·X_OR and is blended into the held pose (first order,
    `time_constant`); a detection far from the estimate is adopted only once
    it persists (jump_count), so a wrong detection does not move the object.
    Undetected objects keep their pose.

    Ports:
      object_observations: per object [p_WO (3), q_WO (4), timestamp,
        detected] (OBSERVATION_SIZE each), e.g. from RecordingSource.
      geometry_pose: FramePoseVector for SceneGraph's source pose port.
      object_poses: per object X_WR as [p (3), q wxyz (4)] (7N).

    Args:
      scene_graph: where the objects are registered.
      objects: the objects with their initial poses X_WR.
      params: ObjectPoseSourceParams.
      update_period: the tick (s).
    """

    def __init__(
        self,
        scene_graph: SceneGraph,
        objects: Sequence[PlacedObject],
        params: ObjectPoseSourceParams,
        update_period: float,
    ):
        super().__init__()
        self._params = params
        self._n = len(objects)
        self._X_OR = [RigidTransform(o.model.X_OR) for o in objects]
        self._source_id = scene_graph.RegisterSource("igrip_objects")
        self._tracked = [
            self._Register(scene_graph, placed, label=i + 1)
            for i, placed in enumerate(objects)
        ]
        self._frame_ids = [t.frame_id for t in self._tracked]
        self._observations = self.DeclareVectorInputPort(
            "object_observations", OBSERVATION_SIZE * self._n
        )
        # State per object: pose (7), last fused stamp (1), pending jumps (1).
        self._state = self.DeclareDiscreteState(_InitialState(objects))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=update_period, offset_sec=0.0, update=self.DoUpdate
        )
        ticket = {self.discrete_state_ticket(self._state)}
        self._geometry_pose = self.DeclareAbstractOutputPort(
            "geometry_pose",
            lambda: AbstractValue.Make(FramePoseVector()),
            self.CalcGeometryPose,
            prerequisites_of_calc=ticket,
        )
        self._poses = self.DeclareVectorOutputPort(
            "object_poses",
            POSE_SIZE * self._n,
            self.CalcObjectPoses,
            prerequisites_of_calc=ticket,
        )

    def _Register(
        self, scene_graph: SceneGraph, placed: PlacedObject, label: int
    ) -> TrackedObject:
        model, source = placed.model, self._source_id
        frame_id = scene_graph.RegisterFrame(source, GeometryFrame(model.name))
        visual = scene_graph.RegisterGeometry(
            source,
            frame_id,
            GeometryInstance(
                RigidTransform(), Mesh(str(model.visual_mesh)), f"{model.name}/visual"
            ),
        )
        rgba = Rgba(*model.rgba)
        illustration: IllustrationProperties = MakePhongIllustrationProperties(
            np.array(model.rgba)
        )
        scene_graph.AssignRole(source, visual, illustration)
        perception = PerceptionProperties()
        perception.AddProperty("label", "id", RenderLabel(label))
        perception.AddProperty("phong", "diffuse", rgba)
        scene_graph.AssignRole(source, visual, perception)
        proximity = scene_graph.RegisterGeometry(
            source,
            frame_id,
            GeometryInstance(
                RigidTransform(),
                Mesh(str(model.proximity_mesh)),
                f"{model.name}/proximity",
            ),
        )
        scene_graph.AssignRole(source, proximity, ProximityProperties())
        return TrackedObject(model, frame_id, (proximity,), label)

    def tracked_objects(self) -> list[TrackedObject]:
        """The registered objects, in order: what the estimator needs."""
        return list(self._tracked)

    def get_source_id(self):
        return self._source_id

    def get_object_observations_input_port(self):
        return self._observations

    def get_geometry_pose_output_port(self):
        return self._geometry_pose

    def get_object_poses_output_port(self):
        return self._poses

    def SetInitialPoses(
        self, context: Context, objects: Sequence[PlacedObject]
    ) -> None:
        """Holds `objects`' poses X_WR (the same objects, in the same order)
        in `context`, as the constructor does by default: for a diagram
        reused over recordings."""
        if len(objects) != self._n:
            raise ValueError(f"expected {self._n} objects, got {len(objects)}")
        context.SetDiscreteState(self._state, _InitialState(objects))

    def _States(self, context: Context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value().reshape(self._n, 9)

    def DoUpdate(self, context: Context, discrete_state: DiscreteValues) -> None:
        p = self._params
        states = self._States(context).copy()
        observations = self._observations.Eval(context).reshape(
            self._n, OBSERVATION_SIZE
        )
        for state, observation, X_OR in zip(
            states, observations, self._X_OR, strict=True
        ):
            stamp = observation[7]
            if observation[8] < 0.5 or not stamp > state[7]:
                continue
            dt = stamp - state[7] if np.isfinite(state[7]) else np.inf
            state[7] = stamp
            X_WR = PoseMatrix(observation[:7]).multiply(X_OR)
            detected = PoseVector(X_WR.GetAsMatrix4())
            if np.linalg.norm(detected[:3] - state[:3]) > p.jump_distance:
                state[8] += 1
                if state[8] < p.jump_count:
                    continue
                alpha = 1.0  # the object moved: adopt the detection.
            else:
                alpha = 1.0 - np.exp(-dt / p.time_constant)
            state[8] = 0.0
            if detected[3:] @ state[3:7] < 0.0:
                detected[3:] *= -1.0  # the same rotation, on the near side.
            state[:7] = state[:7] + alpha * (detected - state[:7])
            state[3:7] /= np.linalg.norm(state[3:7])
        discrete_state.set_value(self._state, states.ravel())

    def CalcGeometryPose(self, context: Context, value: AbstractValue) -> None:
        poses = FramePoseVector()
        for frame_id, state in zip(self._frame_ids, self._States(context), strict=True):
            poses.set_value(frame_id, PoseMatrix(state[:7]))
        value.set_value(poses)

    def CalcObjectPoses(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._States(context)[:, :7].ravel())
