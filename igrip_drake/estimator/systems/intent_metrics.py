"""The four i-GRIP metrics of one hand against every object, from SceneGraph."""

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    QueryObject,
    RenderCameraCore,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer
from pydrake.systems.sensors import CameraInfo

from igrip_drake.estimator.cones import ConeCameraRotation, ConeMask, PixelRays_C
from igrip_drake.estimator.objects import TrackedObject
from igrip_drake.estimator.wires import (
    FUTURE_POINT_SIZE,
    METRIC_NAMES,  # noqa: F401 (re-exported until app/ and study/ import wires)
    NUM_METRICS,
    DeclareHandEstimateInputPorts,
    HandState,
    Tracked,
)


@dataclasses.dataclass
class IntentMetricsParams:
    """Parameters of IntentMetrics.

    Attributes:
      cone_angle_deg: full aperture of each cone of rays (deg).
      rays_across: rays across the cone's diameter (the render's width and
        height in pixels; the cone keeps the pixels of the inscribed circle).
      max_range: rays stop at this range (m): an object 2 m away must not
        count like one at 5 cm.
      min_speed: no rays from a future point slower than this (m/s): its
        direction means nothing.
      ray_elevation_gain: the cones' axis is the local velocity with its
        vertical part scaled by this gain: 1 casts along the velocity itself;
        0 along its horizontal heading, which still finds the target while
        the hand rises to come down on a cap or lifts off the table.
      compute_impacts: also render depth, for ray ranges and impact points
        (the visualiser draws them); the metrics need the labels only.
      renderer_name: the SceneGraph renderer that casts the rays.
    """

    cone_angle_deg: float = 40.0
    rays_across: int = 16
    max_range: float = 0.5
    min_speed: float = 0.15
    ray_elevation_gain: float = 0.0
    compute_impacts: bool = False
    renderer_name: str = "igrip_renderer"


@dataclasses.dataclass
class IntentMetricsResult:
    """Everything IntentMetrics computes in one frame (its cache entry).

    Attributes:
      metrics: (NUM_METRICS, N) rows in METRIC_NAMES order:
        rays — fraction of all cast rays whose first hit is the object;
        distance_derivative — d/dt of the hand's distance to the object's
          axis z_R through its centre (m/s, negative when approaching);
        distance — signed distance from the hand to the mesh (m);
        future_distance — from the future points' barycentre to the mesh (m).
      ray_origins: (K, 3) p_WF of the points rays were cast from.
      impacts: per ray origin, (n, 3) p_W of its rays' first hits.
      impact_objects: per ray origin, (n,) object index of each hit (-1 for
        something that is not a tracked object).
      ray_directions: (K, 3) the axis of each ray origin's cone, in W (its
        velocity, the vertical part scaled by ray_elevation_gain).
    """

    metrics: np.ndarray
    ray_origins: np.ndarray
    impacts: list[np.ndarray]
    impact_objects: list[np.ndarray]
    ray_directions: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros((0, 3))
    )

    @staticmethod
    def Empty(num_objects: int) -> "IntentMetricsResult":
        metrics = np.zeros((NUM_METRICS, num_objects))
        metrics[2:] = np.inf
        return IntentMetricsResult(metrics, np.zeros((0, 3)), [], [])


class IntentMetrics(LeafSystem):
    """Computes, for one hand and every object, the four metrics of i-GRIP.

    .. pydrake_system::

        name: IntentMetrics
        input_ports:
        - future_trajectory
        - estimated_hand_state
        - hand_tracking
        - query_object
        output_ports:
        - intent_metrics
        - ray_casts

    1. rays: from each future point, a cone of rays along its velocity, cast
       as a small label image rendered by SceneGraph (``RenderLabelImage``)
       from a camera at the point (field of view = cone aperture, far clip =
       max_range); a pixel is a ray and its label the first object it hits.
       With compute_impacts, a depth image (``RenderDepthImage``) gives each
       ray's range and impact point.
    2. distance derivative: the rate of change of the hand's distance to
       the line through the centre of the object's mesh (R's origin) along
       its long axis z_R, (r·v)/|r| with r and v the components of
       p_WH − p_WR and v_WH across z_R. The hand's lift during transport
       says nothing about the target: only its approach across the axis.
    3. distance: ``ComputeSignedDistanceToPoint`` from the hand, per object.
    4. future distance: the same from the barycentre of the future points.

    One cache entry computes all of them; both outputs read it.

    Ports:
      future_trajectory: K × [p_WF (3), v_WF (3)] from TrajectoryPredictor.
      estimated_hand_state: [p_WH, v_WH, a_WH] (9).
      hand_tracking: [tracked, estimate time] (2); untracked gives no rays
        and infinite distances.
      query_object: SceneGraph's QueryObject.
      intent_metrics: the (NUM_METRICS, N) metrics, row-major (4N).
      ray_casts: the IntentMetricsResult (abstract), for visualisation.

    Args:
      objects: the tracked objects, in the order of the metric columns.
      num_future_points: K, as in TrajectoryPredictorParams.
      params: IntentMetricsParams.
    """

    def __init__(
        self,
        objects: Sequence[TrackedObject],
        num_future_points: int,
        params: IntentMetricsParams,
    ):
        super().__init__()
        self._params = params
        self._num_points = num_future_points
        self._num_objects = len(objects)
        self._frame_ids = [o.frame_id for o in objects]
        self._object_of_geometry = {
            g: i for i, o in enumerate(objects) for g in o.proximity_geometry_ids
        }
        labels = [o.render_label for o in objects]
        self._object_of_label = np.full(max(labels, default=0) + 1, -1, dtype=int)
        self._object_of_label[labels] = np.arange(len(objects))

        n = params.rays_across
        fov = np.radians(params.cone_angle_deg)
        core = RenderCameraCore(
            params.renderer_name,
            CameraInfo(n, n, fov),
            ClippingRange(0.005, params.max_range),
            RigidTransform(),
        )
        self._label_camera = ColorRenderCamera(core, False)
        self._depth_camera = DepthRenderCamera(
            core, DepthRange(0.005, params.max_range)
        )
        self._mask = ConeMask(n, n)
        self._rays_C = PixelRays_C(n, n, fov)[self._mask]

        self._trajectory = self.DeclareVectorInputPort(
            "future_trajectory", FUTURE_POINT_SIZE * num_future_points
        )
        self._state, self._tracking = DeclareHandEstimateInputPorts(self)
        self._query = self.DeclareAbstractInputPort(
            "query_object", AbstractValue.Make(QueryObject())
        )
        self._result = self.DeclareCacheEntry(
            "intent metrics",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    IntentMetricsResult.Empty(self._num_objects)
                ),
                calc=self._CalcResult,
            ),
            {self.all_input_ports_ticket()},
        )
        result_ticket = {self._result.ticket()}
        self._metrics = self.DeclareVectorOutputPort(
            "intent_metrics",
            NUM_METRICS * self._num_objects,
            self.CalcIntentMetrics,
            prerequisites_of_calc=result_ticket,
        )
        self._ray_casts = self.DeclareAbstractOutputPort(
            "ray_casts",
            lambda: AbstractValue.Make(IntentMetricsResult.Empty(self._num_objects)),
            self.CalcRayCasts,
            prerequisites_of_calc=result_ticket,
        )

    def get_future_trajectory_input_port(self):
        return self._trajectory

    def get_estimated_hand_state_input_port(self):
        return self._state

    def get_hand_tracking_input_port(self):
        return self._tracking

    def get_query_object_input_port(self):
        return self._query

    def get_intent_metrics_output_port(self):
        return self._metrics

    def get_ray_casts_output_port(self):
        return self._ray_casts

    @property
    def rays_per_cone(self) -> int:
        return int(self._mask.sum())

    def _CalcResult(self, context: Context, value: AbstractValue) -> None:
        if not Tracked(self._tracking.Eval(context)):
            value.set_value(IntentMetricsResult.Empty(self._num_objects))
            return
        query: QueryObject = self._query.Eval(context)
        x = HandState(self._state.Eval(context))
        future = self._trajectory.Eval(context).reshape(
            self._num_points, FUTURE_POINT_SIZE
        )
        p_WH, v_WH = x.position, x.velocity
        metrics = np.empty((NUM_METRICS, self._num_objects))
        metrics[0], origins, directions, impacts, impact_objects = self._CastRays(
            query, future
        )
        metrics[1] = self._AxisDistanceDerivatives(query, p_WH, v_WH)
        metrics[2] = self._Distances(query, p_WH)
        metrics[3] = self._Distances(query, future[:, :3].mean(axis=0))
        value.set_value(
            IntentMetricsResult(metrics, origins, impacts, impact_objects, directions)
        )

    def _CastRays(self, query: QueryObject, future: np.ndarray):
        """Renders the cones; returns (hit fractions, origins, directions,
        impacts, ids)."""
        world = query.inspector().world_frame_id()
        hits = np.zeros(self._num_objects)
        origins, directions, impacts, impact_objects = [], [], [], []
        axes = future[:, 3:] * [1.0, 1.0, self._params.ray_elevation_gain]
        fast = np.linalg.norm(axes, axis=1) >= self._params.min_speed
        for p_WF, axis_W in zip(future[fast, :3], axes[fast], strict=True):
            X_WC = RigidTransform(RotationMatrix(ConeCameraRotation(axis_W)), p_WF)
            labels = np.asarray(
                query.RenderLabelImage(self._label_camera, world, X_WC).data
            )[..., 0][self._mask]
            objects = self._ObjectsOfLabels(labels)
            hits += np.bincount(objects[objects >= 0], minlength=self._num_objects)
            origins.append(p_WF)
            directions.append(axis_W)
            if self._params.compute_impacts:
                depth = np.asarray(
                    query.RenderDepthImage(self._depth_camera, world, X_WC).data
                )[..., 0][self._mask]
                hit = np.isfinite(depth) & (depth <= self._params.max_range)
                p_WI = X_WC.multiply((self._rays_C[hit] * depth[hit, None]).T).T
                impacts.append(p_WI)
                impact_objects.append(objects[hit])
        total_rays = self._num_points * self.rays_per_cone
        origins = np.array(origins).reshape(-1, 3)
        directions = np.array(directions).reshape(-1, 3)
        return hits / total_rays, origins, directions, impacts, impact_objects

    def _AxisDistanceDerivatives(
        self, query: QueryObject, p_WH: np.ndarray, v_WH: np.ndarray
    ) -> np.ndarray:
        rates = np.empty(self._num_objects)
        for j, frame_id in enumerate(self._frame_ids):
            X_WR = query.GetPoseInWorld(frame_id)
            z_W = X_WR.rotation().col(2)
            r = p_WH - X_WR.translation()
            r -= (r @ z_W) * z_W
            v = v_WH - (v_WH @ z_W) * z_W
            rates[j] = (r @ v) / max(np.linalg.norm(r), 1e-9)
        return rates

    def _ObjectsOfLabels(self, labels: np.ndarray) -> np.ndarray:
        """Object index per label value; -1 for anything else (empty, other)."""
        known = (labels >= 0) & (labels < len(self._object_of_label))
        objects = np.full(labels.shape, -1, dtype=int)
        objects[known] = self._object_of_label[labels[known]]
        return objects

    def _Distances(self, query: QueryObject, p_WQ: np.ndarray) -> np.ndarray:
        distances = np.full(self._num_objects, np.inf)
        for result in query.ComputeSignedDistanceToPoint(p_WQ):
            i = self._object_of_geometry.get(result.id_G)
            if i is not None:
                distances[i] = min(distances[i], result.distance)
        return distances

    def CalcIntentMetrics(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._result.Eval(context).metrics.ravel())

    def CalcRayCasts(self, context: Context, value: AbstractValue) -> None:
        value.set_value(self._result.Eval(context))
