"""One hand's estimator drawn in Meshcat, live and into a replayable recording."""

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Cylinder, Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from igrip_drake.estimator.cones import ConeCameraRotation, ConeMask
from igrip_drake.estimator.motion_model import STATE_SIZE
from igrip_drake.estimator.objects import TrackedObject
from igrip_drake.estimator.systems.grip_selector import PALMAR, PINCH
from igrip_drake.estimator.systems.intent_metrics import (
    IntentMetricsParams,
    IntentMetricsResult,
)
from igrip_drake.estimator.systems.object_pose_source import POSE_SIZE, PoseMatrix

HAND_COLOURS = {
    "left": Rgba(0.15, 0.35, 1.0, 1.0),
    "right": Rgba(0.9, 0.1, 0.1, 1.0),
}
"""The hand sphere, its trail, cones, target cylinder and bars."""

IMPACT_COLOURS = {
    "left": Rgba(0.0, 0.85, 0.95, 1.0),
    "right": Rgba(1.0, 0.2, 0.75, 1.0),
}
"""The ray impacts: cyan for the left hand, magenta for the right."""

GRIP_COLOURS = {
    PALMAR: Rgba(0.15, 0.75, 0.2, 1.0),
    PINCH: Rgba(0.6, 0.25, 0.95, 1.0),
}
"""Palmar green, pinch violet: the band on the target, the marker on the hand."""


@dataclasses.dataclass
class IntentVisualizerParams:
    """Parameters of IntentVisualizer (sizes in m).

    Attributes:
      prefix: everything is drawn under "/<prefix>/<hand>/".
      hand_radius: the hand sphere.
      trail_length: past positions drawn as spheres (the past trajectory).
      trail_every: one past position every this many ticks.
      trail_radius: the past positions' spheres.
      future_radius: the predicted points' spheres.
      impact_radius: the ray impacts' dots.
      max_impacts: impacts drawn per tick (an even subsample of all hits).
      rim_rays: rays drawn per cone, on its rim (plus its axis).
      bar_height: a confidence bar's height at confidence 1.
    """

    prefix: str = "igrip"
    hand_radius: float = 0.018
    trail_length: int = 30
    trail_every: int = 2
    trail_radius: float = 0.005
    future_radius: float = 0.007
    impact_radius: float = 0.004
    max_impacts: int = 40
    rim_rays: int = 8
    bar_height: float = 0.12


class MeshcatWriter:
    """Sends transforms and properties to a Meshcat, and to its recording at
    `time_in_recording`, only when they change.

    A recording holds key frames, and its replay interpolates linearly
    between them; so before a changed value, the previous one is keyed again
    one tick earlier: the replay jumps where the live view jumped instead of
    sliding from a key seconds old. Booleans are stepwise in a replay, and
    need no such key.

    What it remembers is what the Meshcat shows, not data of the system:
    Reset() forgets it, and the next writes send everything again.
    """

    def __init__(self, meshcat: Meshcat, period: float):
        self._meshcat = meshcat
        self._period = period
        # (path, property) -> (compared numbers, value sent, time sent).
        self._last: dict[tuple[str, str], tuple[tuple, object, float]] = {}
        self.shapes_created = False

    def Reset(self) -> None:
        """Forgets what the Meshcat shows: shapes and values are sent anew."""
        self._last.clear()
        self.shapes_created = False

    def SetTransform(self, path: str, X: RigidTransform, time: float) -> None:
        q = X.rotation().ToQuaternion()
        sign = 1.0 if q.w() >= 0 else -1.0  # q and -q are the same rotation
        p = X.translation()
        compared = (p[0], p[1], p[2], sign * q.x(), sign * q.y(), sign * q.z())
        self._Write(
            (path, "transform"),
            compared,
            X,
            1e-4,
            time,
            lambda X, t: self._meshcat.SetTransform(path, X, t),
        )

    def SetScale(self, path: str, scale: Sequence[float], time: float) -> None:
        value = [float(s) for s in scale]
        self._Write(
            (path, "scale"),
            tuple(value),
            value,
            1e-3,
            time,
            lambda v, t: self._meshcat.SetProperty(path, "scale", v, t),
        )

    def SetVisible(self, path: str, visible: bool, time: float) -> None:
        visible = bool(visible)
        last = self._last.get((path, "visible"))
        if last is None or last[1] != visible:
            self._meshcat.SetProperty(path, "visible", visible, time)
            self._last[path, "visible"] = ((), visible, time)

    def _Write(
        self,
        key: tuple[str, str],
        compared: tuple,
        value: object,
        tolerance: float,
        time: float,
        send: Callable[[object, float], None],
    ) -> None:
        last = self._last.get(key)
        if last is not None:
            last_compared, last_value, last_time = last
            if all(
                abs(a - b) <= tolerance
                for a, b in zip(compared, last_compared, strict=True)
            ):
                return
            hold_time = time - self._period
            if last_time < hold_time - 1e-9:
                send(last_value, hold_time)
        send(value, time)
        self._last[key] = (compared, value, time)


class IntentVisualizer(LeafSystem):
    """Draws one hand's estimator in Meshcat, like the paper's Fig. 1b.

    .. pydrake_system::

        name: IntentVisualizer
        input_ports:
        - estimated_hand_state
        - hand_tracking
        - future_trajectory
        - ray_casts
        - target_object_index
        - object_confidences
        - grip
        - hand_heights
        - object_poses

    Under "/<prefix>/<hand>/": the hand (a sphere, left blue, right red), its
    past positions (small spheres), the predicted points (lighter spheres),
    the cone of rays cast from each of them (lines, cut at the median ray range)
    and the rays' impacts (dots: cyan left, magenta right); on the target, a
    wire cylinder in the hand's colour, the selected grip's zone as a band
    (palmar green, pinch violet) and a ring at the height the hand is heading
    for; a grip marker above the hand (a green disc for palmar, two violet
    fingertips for pinch); and in front of each object the hand's confidence
    as a bar (full height: confidence 1). The objects themselves are drawn by
    a MeshcatVisualizer on SceneGraph.

    Meshcat recordings animate only transforms and properties, so every
    shape is created once (pools of spheres, cones, dots), then only moved
    (SetTransform), resized (the "scale" property) and shown or hidden (the
    "visible" property) at each publish, with the context time as time in
    recording: a recorded run replays everything that changed.

    Publishes periodically, at initialization (which redraws everything) and
    when forced. Its only state is the trail of past positions, sampled
    every ``trail_every`` periods.

    Ports:
      estimated_hand_state: [p_WH, v_WH, a_WH] in W (9).
      hand_tracking: [tracked, estimate time] (2); an untracked hand is hidden.
      future_trajectory: K × [p_WF (3), v_WF (3)] in W.
      ray_casts: the IntentMetricsResult of IntentMetrics (abstract).
      target_object_index: the target's index, -1 for none.
      object_confidences: the hand's confidence per object, in [0, 1] (N).
      grip: 0 none, 1 palmar, 2 pinch.
      hand_heights: the reference height in each object frame R (m, N).
      object_poses: per object [p_WR (3), quaternion wxyz of R_WR (4)] (7N).

    Args:
      meshcat: where to draw (started by the caller).
      objects: the tracked objects, in the order of the target indices.
      hand: "left" or "right" (the colours and the path).
      num_future_points: K, as in TrajectoryPredictorParams.
      metrics_params: the IntentMetricsParams of the cones (aperture, range).
      params: IntentVisualizerParams.
      publish_period: the tick (s), the estimator's update_period.
    """

    def __init__(
        self,
        meshcat: Meshcat,
        objects: Sequence[TrackedObject],
        hand: str,
        num_future_points: int,
        metrics_params: IntentMetricsParams,
        params: IntentVisualizerParams,
        publish_period: float,
    ):
        super().__init__()
        if hand not in HAND_COLOURS:
            raise ValueError(f"hand: expected 'left' or 'right', got {hand!r}")
        if params.trail_length < 1 or params.trail_every < 1:
            raise ValueError("trail_length and trail_every must be at least 1")
        self._meshcat = meshcat
        self._models = [o.model for o in objects]
        self._n = len(objects)
        self._hand = hand
        self._k = num_future_points
        self._metrics_params = metrics_params
        self._params = params
        self._writer = MeshcatWriter(meshcat, publish_period)
        self._root = f"/{params.prefix}/{hand}"
        n_rays = metrics_params.rays_across
        self._rays_per_cone = int(ConeMask(n_rays, n_rays).sum())

        self._state = self.DeclareVectorInputPort("estimated_hand_state", STATE_SIZE)
        self._tracking = self.DeclareVectorInputPort("hand_tracking", 2)
        self._trajectory = self.DeclareVectorInputPort(
            "future_trajectory", 6 * num_future_points
        )
        self._ray_casts = self.DeclareAbstractInputPort(
            "ray_casts", AbstractValue.Make(IntentMetricsResult.Empty(self._n))
        )
        self._target = self.DeclareVectorInputPort("target_object_index", 1)
        self._confidences = self.DeclareVectorInputPort("object_confidences", self._n)
        self._grip = self.DeclareVectorInputPort("grip", 1)
        self._heights = self.DeclareVectorInputPort("hand_heights", self._n)
        self._poses = self.DeclareVectorInputPort("object_poses", POSE_SIZE * self._n)

        # The trail: positions (3P), filled flags (P), the next slot (1).
        p = params.trail_length
        self._trail = self.DeclareDiscreteState(np.zeros(4 * p + 1))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=params.trail_every * publish_period,
            offset_sec=0.0,
            update=self.UpdateTrail,
        )
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self.Draw)
        self.DeclareInitializationPublishEvent(self.Redraw)
        self.DeclareForcedPublishEvent(self.Draw)

    def get_estimated_hand_state_input_port(self):
        return self._state

    def get_hand_tracking_input_port(self):
        return self._tracking

    def get_future_trajectory_input_port(self):
        return self._trajectory

    def get_ray_casts_input_port(self):
        return self._ray_casts

    def get_target_object_index_input_port(self):
        return self._target

    def get_object_confidences_input_port(self):
        return self._confidences

    def get_grip_input_port(self):
        return self._grip

    def get_hand_heights_input_port(self):
        return self._heights

    def get_object_poses_input_port(self):
        return self._poses

    @property
    def path(self) -> str:
        """The Meshcat path this hand is drawn under."""
        return self._root

    def UpdateTrail(self, context: Context, discrete_state: DiscreteValues) -> None:
        """Appends the hand's position to the trail, while it is tracked."""
        if self._tracking.Eval(context)[0] < 0.5:
            return
        p = self._params.trail_length
        trail = context.get_discrete_state(self._trail).get_value().copy()
        slot = int(trail[4 * p])
        trail[3 * slot : 3 * slot + 3] = self._state.Eval(context)[:3]
        trail[3 * p + slot] = 1.0
        trail[4 * p] = (slot + 1) % p
        discrete_state.get_mutable_vector(self._trail).SetFromVector(trail)

    # --- Drawing. ---

    def Redraw(self, context: Context) -> None:
        """Creates every shape again and draws the whole state."""
        self._writer.Reset()
        self.Draw(context)

    def Draw(self, context: Context) -> None:
        """Moves, resizes, shows and hides the shapes (created on first use)."""
        if not self._writer.shapes_created:
            self._CreateShapes()
            self._writer.shapes_created = True
        t = context.get_time()
        tracked = self._tracking.Eval(context)[0] >= 0.5
        p_WH = self._state.Eval(context)[:3]
        target = int(round(self._target.Eval(context)[0]))
        if not 0 <= target < self._n:
            target = -1
        grip = int(round(self._grip.Eval(context)[0])) if target >= 0 else 0
        poses = self._poses.Eval(context).reshape(self._n, POSE_SIZE)
        X_WR = [PoseMatrix(pose) for pose in poses]
        self._DrawHand(t, tracked, p_WH, grip)
        self._DrawTrail(t, context)
        self._DrawFuture(t, tracked, p_WH, self._trajectory.Eval(context))
        self._DrawRays(t, tracked, self._ray_casts.Eval(context))
        heights = self._heights.Eval(context)
        self._DrawTarget(t, target, grip, X_WR, heights)
        self._DrawBars(t, X_WR, self._confidences.Eval(context))

    def _DrawHand(self, t: float, tracked: bool, p_WH: np.ndarray, grip: int):
        w, root = self._writer, self._root
        if tracked:
            w.SetTransform(f"{root}/hand", RigidTransform(p_WH), t)
        w.SetVisible(f"{root}/hand", tracked, t)
        w.SetVisible(f"{root}/hand/palmar", grip == PALMAR, t)
        w.SetVisible(f"{root}/hand/pinch", grip == PINCH, t)

    def _DrawTrail(self, t: float, context: Context):
        p = self._params.trail_length
        trail = context.get_discrete_state(self._trail).get_value()
        positions, filled = trail[: 3 * p].reshape(p, 3), trail[3 * p : 4 * p] > 0.5
        for i in range(p):
            path = f"{self._root}/trail/{i}"
            if filled[i]:
                self._writer.SetTransform(path, RigidTransform(positions[i]), t)
            self._writer.SetVisible(path, bool(filled[i]), t)

    def _DrawFuture(self, t: float, tracked: bool, p_WH, trajectory: np.ndarray):
        points = trajectory.reshape(self._k, 6)[:, :3]
        for k, p_WF in enumerate(points):
            path = f"{self._root}/future/{k}"
            # Points inside the hand sphere (a hand at rest) say nothing.
            shown = tracked and np.linalg.norm(p_WF - p_WH) > self._params.hand_radius
            if shown:
                self._writer.SetTransform(path, RigidTransform(p_WF), t)
            self._writer.SetVisible(path, bool(shown), t)

    def _DrawRays(self, t: float, tracked: bool, result: IntentMetricsResult):
        w, root = self._writer, self._root
        max_range = self._metrics_params.max_range
        origins = result.ray_origins if tracked else np.zeros((0, 3))
        directions = result.ray_directions
        for k in range(self._k):
            path = f"{root}/cones/{k}"
            shown = k < len(origins) and k < len(directions)
            if shown:
                R_WC = RotationMatrix(ConeCameraRotation(directions[k]))
                w.SetTransform(path, RigidTransform(R_WC, origins[k]), t)
                # The cone ends at the median range of its rays (misses
                # count as max_range): on an object when most rays hit it.
                ranges = np.full(self._rays_per_cone, max_range)
                if k < len(result.impacts) and len(result.impacts[k]):
                    hit = np.linalg.norm(result.impacts[k] - origins[k], axis=1)
                    hit = hit[: self._rays_per_cone]
                    ranges[: len(hit)] = np.minimum(hit, max_range)
                s = max(float(np.median(ranges)) / max_range, 0.02)
                w.SetScale(f"{path}/rays", [s, s, s], t)
            w.SetVisible(path, shown, t)
        impacts = [p for p in result.impacts if len(p)] if tracked else []
        points = np.concatenate(impacts) if impacts else np.zeros((0, 3))
        m = self._params.max_impacts
        if len(points) > m:
            points = points[np.linspace(0, len(points) - 1, m).round().astype(int)]
        for i in range(m):
            path = f"{root}/impacts/{i}"
            if i < len(points):
                w.SetTransform(path, RigidTransform(points[i]), t)
            w.SetVisible(path, i < len(points), t)

    def _DrawTarget(self, t: float, target: int, grip: int, X_WR, heights):
        w, root = self._writer, self._root
        w.SetVisible(f"{root}/target", target >= 0, t)
        if target < 0:
            return
        model = self._models[target]
        r = model.radius + self._CylinderMargin()
        z_c = 0.5 * (model.z_min_R + model.z_max_R)
        w.SetTransform(
            f"{root}/target",
            X_WR[target].multiply(RigidTransform([0.0, 0.0, z_c])),
            t,
        )
        w.SetScale(f"{root}/target/cylinder", [r, r, model.height], t)
        for code, name in ((PALMAR, "palmar"), (PINCH, "pinch")):
            path = f"{root}/target/{name}"
            shown = grip == code
            if shown:
                low, high = self._Band(model, code)
                z_band = 0.5 * (low + high) - z_c
                w.SetTransform(path, RigidTransform([0.0, 0.0, z_band]), t)
                band_r = model.radius + 0.004
                w.SetScale(f"{path}/band", [band_r, band_r, high - low], t)
            w.SetVisible(path, shown, t)
        height = float(heights[target])
        shown = grip > 0 and model.z_min_R <= height <= model.z_max_R + 0.1
        if shown:
            X_TA = RigidTransform([0.0, 0.0, height - z_c])
            w.SetTransform(f"{root}/target/arrival", X_TA, t)
            w.SetScale(f"{root}/target/arrival/ring", [r, r, 1.0], t)
        w.SetVisible(f"{root}/target/arrival", shown, t)

    def _DrawBars(self, t: float, X_WR, confidences: np.ndarray):
        w, root = self._writer, self._root
        for j, (model, X) in enumerate(zip(self._models, X_WR, strict=True)):
            path = f"{root}/bars/{j}"
            w.SetTransform(path, RigidTransform(self._BarBase(model, X)), t)
            c = float(np.clip(confidences[j], 0.0, 1.0))
            w.SetScale(f"{path}/level", [1.0, 1.0, max(c, 1e-3)], t)
            w.SetVisible(f"{path}/level", c >= 0.005, t)

    # --- Shapes, created once. ---

    def _CreateShapes(self) -> None:
        m, root, prm = self._meshcat, self._root, self._params
        colour = HAND_COLOURS[self._hand]
        light = _Mix(colour, Rgba(1, 1, 1, 1), 0.5)
        m.Delete(root)
        m.SetObject(f"{root}/hand", Sphere(prm.hand_radius), colour)
        palmar, pinch = GRIP_COLOURS[PALMAR], GRIP_COLOURS[PINCH]
        above = prm.hand_radius + 0.012
        m.SetObject(f"{root}/hand/palmar/disc", Cylinder(0.016, 0.005), palmar)
        m.SetTransform(f"{root}/hand/palmar", RigidTransform([0, 0, above]))
        for side in (-1, 1):
            tip = f"{root}/hand/pinch/{'ab'[side > 0]}"
            m.SetObject(tip, Sphere(0.006), pinch)
            m.SetTransform(tip, RigidTransform([0.009 * side, 0, 0]))
        m.SetTransform(f"{root}/hand/pinch", RigidTransform([0, 0, above]))
        trail = Rgba(colour.r(), colour.g(), colour.b(), 0.6)
        for i in range(prm.trail_length):
            m.SetObject(f"{root}/trail/{i}", Sphere(prm.trail_radius), trail)
        for k in range(self._k):
            m.SetObject(f"{root}/future/{k}", Sphere(prm.future_radius), light)
        start, end = _ConeRays(
            np.radians(self._metrics_params.cone_angle_deg),
            self._metrics_params.max_range,
            prm.rim_rays,
        )
        ray_colour = Rgba(colour.r(), colour.g(), colour.b(), 0.55)
        for k in range(self._k):
            m.SetLineSegments(f"{root}/cones/{k}/rays", start, end, 1.0, ray_colour)
        impact = IMPACT_COLOURS[self._hand]
        for i in range(prm.max_impacts):
            m.SetObject(f"{root}/impacts/{i}", Sphere(prm.impact_radius), impact)
        start, end = _WireCylinder()
        m.SetLineSegments(f"{root}/target/cylinder", start, end, 2.0, colour)
        for code, name in ((PALMAR, "palmar"), (PINCH, "pinch")):
            band = GRIP_COLOURS[code]
            m.SetObject(
                f"{root}/target/{name}/band",
                Cylinder(1.0, 1.0),
                Rgba(band.r(), band.g(), band.b(), 0.45),
            )
        start, end = _Circle(48)
        m.SetLineSegments(f"{root}/target/arrival/ring", start, end, 2.0, colour)
        width = 0.01
        frame = Rgba(0.35, 0.35, 0.35, 1.0)
        start, end = _WireBox(width, prm.bar_height)
        for j in range(self._n):
            path = f"{root}/bars/{j}"
            m.SetObject(f"{path}/level/box", Box(width, width, prm.bar_height), colour)
            m.SetTransform(
                f"{path}/level/box", RigidTransform([0, 0, 0.5 * prm.bar_height])
            )
            m.SetLineSegments(f"{path}/frame", start, end, 1.0, frame)

    def _CylinderMargin(self) -> float:
        # The two hands' cylinders around one target stay apart.
        return 0.012 if self._hand == "left" else 0.02

    def _BarBase(self, model, X_WR: RigidTransform) -> np.ndarray:
        """Where the hand's bar stands: on the table, in front of the object
        (toward the participant, −y), left hand's bar on the left."""
        p = X_WR.translation()
        side = -0.007 if self._hand == "left" else 0.007
        return np.array([p[0] + side, p[1] - model.radius - 0.03, 0.0])

    @staticmethod
    def _Band(model, grip: int) -> tuple[float, float]:
        """The grip zone along z_R, within the object (pinch: a little above
        the top too, where the fingers close on a cap)."""
        zones = model.grip_zones
        low, high = zones.palmar if grip == PALMAR else zones.pinch
        top = model.z_max_R + (0.01 if grip == PINCH else 0.0)
        low, high = max(low, model.z_min_R), min(high, top)
        if high - low < 0.01:
            low = high - 0.01
        return low, high


def _Mix(a: Rgba, b: Rgba, f: float) -> Rgba:
    return Rgba(*((1 - f) * np.array(a.rgba) + f * np.array(b.rgba)))


def _Circle(segments: int, radius: float = 1.0, z: float = 0.0):
    """(3, n) starts and ends of a circle's segments in the plane z."""
    angles = np.linspace(0.0, 2 * np.pi, segments + 1)
    points = np.stack(
        [radius * np.cos(angles), radius * np.sin(angles), np.full_like(angles, z)]
    )
    return points[:, :-1], points[:, 1:]


def _WireCylinder(segments: int = 40, verticals: int = 8):
    """A cylinder of radius 1 and height 1 about z, centred: two circles and
    vertical lines."""
    bottom, top = _Circle(segments, z=-0.5), _Circle(segments, z=0.5)
    angles = np.linspace(0.0, 2 * np.pi, verticals, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles)])
    v_start = np.vstack([ring, np.full(verticals, -0.5)])
    v_end = np.vstack([ring, np.full(verticals, 0.5)])
    start = np.hstack([bottom[0], top[0], v_start])
    end = np.hstack([bottom[1], top[1], v_end])
    return start, end


def _ConeRays(aperture: float, length: float, rim_rays: int):
    """Rays of a cone along +z from the origin: the axis, `rim_rays` on its
    rim, and the circle joining their ends (in the cone's camera frame C)."""
    half = 0.5 * aperture
    angles = np.linspace(0.0, 2 * np.pi, rim_rays, endpoint=False)
    rim = length * np.stack(
        [
            np.sin(half) * np.cos(angles),
            np.sin(half) * np.sin(angles),
            np.full(rim_rays, np.cos(half)),
        ]
    )
    origin = np.zeros((3, rim_rays + 1))
    ends = np.hstack([[[0.0], [0.0], [length]], rim])
    circle_start, circle_end = rim, np.roll(rim, -1, axis=1)
    return np.hstack([origin, circle_start]), np.hstack([ends, circle_end])


def _WireBox(width: float, height: float):
    """The edges of a box standing on z = 0, width × width × height."""
    h = width / 2
    corners = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    starts, ends = [], []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        for z in (0.0, height):
            starts.append([a[0], a[1], z])
            ends.append([b[0], b[1], z])
        starts.append([a[0], a[1], 0.0])
        ends.append([a[0], a[1], height])
    return np.array(starts).T, np.array(ends).T
