"""The objects in SceneGraph: their geometry, and their poses from detections."""

import dataclasses
from collections.abc import Sequence

import numpy as np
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
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from igrip_drake.estimator.objects import PlacedObject, TrackedObject
from igrip_drake.estimator.wires import (
    OBSERVATION_SIZE,
    POSE_SIZE,
    ObjectObservation,
    ObjectPose,
    PoseMatrix,
    PoseVector,
)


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
      object_poses: per object X_WR as an ObjectPose (POSE_SIZE each).

    State (discrete groups, per object):
      poses: the held X_WR, output as object_poses.
      detection times: the timestamp of the newest fused detection (s,
        −inf before the first).
      pending jumps: consecutive detections far from the held pose.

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
        self._poses_group = self.DeclareDiscreteState(
            np.concatenate([PoseVector(o.X_WR) for o in objects])
        )
        self._times_group = self.DeclareDiscreteState(np.full(self._n, -np.inf))
        self._jumps_group = self.DeclareDiscreteState(self._n)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=update_period, offset_sec=0.0, update=self.DoUpdate
        )
        self._geometry_pose = self.DeclareAbstractOutputPort(
            "geometry_pose",
            lambda: AbstractValue.Make(FramePoseVector()),
            self.CalcGeometryPose,
            prerequisites_of_calc={self.discrete_state_ticket(self._poses_group)},
        )
        self._poses = self.DeclareStateOutputPort("object_poses", self._poses_group)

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

    def _Poses(self, context: Context) -> np.ndarray:
        """The held poses X_WR, (N, POSE_SIZE)."""
        poses = context.get_discrete_state(self._poses_group).get_value()
        return poses.reshape(self._n, POSE_SIZE)

    def SetInitialPoses(
        self, context: Context, objects: Sequence[PlacedObject]
    ) -> None:
        """Holds `objects`' poses X_WR (the same objects, in the same order)
        in `context`, with no detection fused yet, as the constructor does
        by default: for a diagram reused over recordings."""
        if len(objects) != self._n:
            raise ValueError(f"expected {self._n} objects, got {len(objects)}")
        poses = np.concatenate([PoseVector(o.X_WR) for o in objects])
        context.SetDiscreteState(self._poses_group, poses)
        context.SetDiscreteState(self._times_group, np.full(self._n, -np.inf))
        context.SetDiscreteState(self._jumps_group, np.zeros(self._n))

    def DoUpdate(self, context: Context, discrete_state: DiscreteValues) -> None:
        poses = self._Poses(context).copy()
        times = context.get_discrete_state(self._times_group).get_value().copy()
        jumps = context.get_discrete_state(self._jumps_group).get_value().copy()
        observations = self._observations.Eval(context).reshape(
            self._n, OBSERVATION_SIZE
        )
        for j, observation in enumerate(map(ObjectObservation, observations)):
            stamp = observation.timestamp
            if observation.detected < 0.5 or not stamp > times[j]:
                continue
            dt = stamp - times[j] if np.isfinite(times[j]) else np.inf
            times[j] = stamp
            poses[j], jumps[j] = self._Fused(
                poses[j], jumps[j], observation, self._X_OR[j], dt
            )
        discrete_state.set_value(self._poses_group, poses.ravel())
        discrete_state.set_value(self._times_group, times)
        discrete_state.set_value(self._jumps_group, jumps)

    def _Fused(
        self,
        pose: np.ndarray,
        jumps: float,
        observation: ObjectObservation,
        X_OR: RigidTransform,
        dt: float,
    ) -> tuple[np.ndarray, float]:
        """The held pose X_WR and the pending jumps after a new detection,
        `dt` (s) after the previous one."""
        p = self._params
        X_WR = PoseMatrix(observation.pose).multiply(X_OR)
        detected = PoseVector(X_WR.GetAsMatrix4())
        held, new = ObjectPose(pose), ObjectPose(detected)
        if np.linalg.norm(new.position - held.position) > p.jump_distance:
            jumps += 1
            if jumps < p.jump_count:
                return pose, jumps
            alpha = 1.0  # the object moved: adopt the detection.
        else:
            alpha = 1.0 - np.exp(-dt / p.time_constant)
        if new.quaternion @ held.quaternion < 0.0:
            new.quaternion = -new.quaternion  # the same rotation, near side.
        fused = ObjectPose(pose + alpha * (detected - pose))
        fused.quaternion = fused.quaternion / np.linalg.norm(fused.quaternion)
        return fused[:], 0.0

    def CalcGeometryPose(self, context: Context, value: AbstractValue) -> None:
        poses = FramePoseVector()
        for frame_id, pose in zip(self._frame_ids, self._Poses(context), strict=True):
            poses.set_value(frame_id, PoseMatrix(pose))
        value.set_value(poses)
