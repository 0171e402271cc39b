"""The drawing parts of IntentVisualizer: one class per overlay of one hand.

Each overlay creates its shapes once, under the hand's Meshcat path `root`
(`Create`), then only moves, resizes, shows and hides them through a
MeshcatWriter (`Draw`, at the publish time `t`), so that a Meshcat
recording replays everything that changed. Sizes in m, poses in W.
"""

from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Box, Cylinder, Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix

from igrip_drake.estimator.cones import ConeCameraRotation
from igrip_drake.estimator.objects import ObjectModel
from igrip_drake.estimator.systems.intent_metrics import IntentMetricsResult
from igrip_drake.estimator.wires import PALMAR, PINCH
from igrip_drake.visualization.line_shapes import (
    Circle,
    ConeRays,
    Mix,
    WireBox,
    WireCylinder,
)
from igrip_drake.visualization.meshcat_writer import MeshcatWriter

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

_GRIP_NAMES = ((PALMAR, "palmar"), (PINCH, "pinch"))


def _Faded(colour: Rgba, alpha: float) -> Rgba:
    return Rgba(colour.r(), colour.g(), colour.b(), alpha)


class HandMarker:
    """The hand, a sphere at p_WH ("hand"), and above it the grip marker: a
    green disc for palmar ("hand/palmar"), two violet fingertips for pinch
    ("hand/pinch"). Hidden while the hand is not tracked."""

    def __init__(self, root: str, colour: Rgba, radius: float):
        self._root, self._colour, self._radius = root, colour, radius

    def Create(self, meshcat: Meshcat) -> None:
        m, root = meshcat, self._root
        m.SetObject(f"{root}/hand", Sphere(self._radius), self._colour)
        palmar, pinch = GRIP_COLOURS[PALMAR], GRIP_COLOURS[PINCH]
        above = self._radius + 0.012
        m.SetObject(f"{root}/hand/palmar/disc", Cylinder(0.016, 0.005), palmar)
        m.SetTransform(f"{root}/hand/palmar", RigidTransform([0, 0, above]))
        for side in (-1, 1):
            tip = f"{root}/hand/pinch/{'ab'[side > 0]}"
            m.SetObject(tip, Sphere(0.006), pinch)
            m.SetTransform(tip, RigidTransform([0.009 * side, 0, 0]))
        m.SetTransform(f"{root}/hand/pinch", RigidTransform([0, 0, above]))

    def Draw(
        self, w: MeshcatWriter, t: float, tracked: bool, p_WH: np.ndarray, grip: int
    ) -> None:
        root = self._root
        if tracked:
            w.SetTransform(f"{root}/hand", RigidTransform(p_WH), t)
        w.SetVisible(f"{root}/hand", tracked, t)
        w.SetVisible(f"{root}/hand/palmar", grip == PALMAR, t)
        w.SetVisible(f"{root}/hand/pinch", grip == PINCH, t)


class Trail:
    """The hand's past positions, small spheres ("trail/<i>", one per slot
    of the ring of positions)."""

    def __init__(self, root: str, colour: Rgba, length: int, radius: float):
        self._root, self._colour = root, colour
        self._length, self._radius = length, radius

    def Create(self, meshcat: Meshcat) -> None:
        colour = _Faded(self._colour, 0.6)
        for i in range(self._length):
            meshcat.SetObject(f"{self._root}/trail/{i}", Sphere(self._radius), colour)

    def Draw(
        self, w: MeshcatWriter, t: float, positions: np.ndarray, filled: np.ndarray
    ) -> None:
        """positions: (length, 3) p_WH per slot; filled: (length,) bool."""
        for i in range(self._length):
            path = f"{self._root}/trail/{i}"
            if filled[i]:
                w.SetTransform(path, RigidTransform(positions[i]), t)
            w.SetVisible(path, bool(filled[i]), t)


class FuturePoints:
    """The predicted points, lighter spheres ("future/<k>"); those inside the
    hand sphere (a hand at rest) are hidden, they say nothing."""

    def __init__(
        self,
        root: str,
        colour: Rgba,
        num_points: int,
        radius: float,
        hand_radius: float,
    ):
        self._root, self._colour, self._k = root, colour, num_points
        self._radius, self._hand_radius = radius, hand_radius

    def Create(self, meshcat: Meshcat) -> None:
        light = Mix(self._colour, Rgba(1, 1, 1, 1), 0.5)
        for k in range(self._k):
            meshcat.SetObject(f"{self._root}/future/{k}", Sphere(self._radius), light)

    def Draw(
        self,
        w: MeshcatWriter,
        t: float,
        tracked: bool,
        p_WH: np.ndarray,
        points: np.ndarray,
    ) -> None:
        """points: (K, 3) the predicted p_WF."""
        for k, p_WF in enumerate(points):
            path = f"{self._root}/future/{k}"
            shown = tracked and np.linalg.norm(p_WF - p_WH) > self._hand_radius
            if shown:
                w.SetTransform(path, RigidTransform(p_WF), t)
            w.SetVisible(path, bool(shown), t)


class RayCones:
    """The cone of rays cast from each future point ("cones/<k>", its lines
    "cones/<k>/rays"), along its axis and cut at the median range of its
    rays (misses count as max_range): on an object when most rays hit it."""

    def __init__(
        self,
        root: str,
        colour: Rgba,
        num_points: int,
        aperture_deg: float,
        max_range: float,
        rim_rays: int,
        rays_per_cone: int,
    ):
        self._root, self._colour, self._k = root, colour, num_points
        self._aperture, self._max_range = np.radians(aperture_deg), max_range
        self._rim_rays, self._rays_per_cone = rim_rays, rays_per_cone

    def Create(self, meshcat: Meshcat) -> None:
        start, end = ConeRays(self._aperture, self._max_range, self._rim_rays)
        colour = _Faded(self._colour, 0.55)
        for k in range(self._k):
            path = f"{self._root}/cones/{k}/rays"
            meshcat.SetLineSegments(path, start, end, 1.0, colour)

    def Draw(
        self, w: MeshcatWriter, t: float, tracked: bool, result: IntentMetricsResult
    ) -> None:
        origins = result.ray_origins if tracked else np.zeros((0, 3))
        directions = result.ray_directions
        for k in range(self._k):
            path = f"{self._root}/cones/{k}"
            shown = k < len(origins) and k < len(directions)
            if shown:
                R_WC = RotationMatrix(ConeCameraRotation(directions[k]))
                w.SetTransform(path, RigidTransform(R_WC, origins[k]), t)
                s = self._Length(result, origins, k) / self._max_range
                s = max(s, 0.02)
                w.SetScale(f"{path}/rays", [s, s, s], t)
            w.SetVisible(path, shown, t)

    def _Length(self, result: IntentMetricsResult, origins, k: int) -> float:
        """The median range (m) of cone k's rays."""
        max_range = self._max_range
        ranges = np.full(self._rays_per_cone, max_range)
        if k < len(result.impacts) and len(result.impacts[k]):
            hit = np.linalg.norm(result.impacts[k] - origins[k], axis=1)
            hit = hit[: self._rays_per_cone]
            ranges[: len(hit)] = np.minimum(hit, max_range)
        return float(np.median(ranges))


class Impacts:
    """The rays' first hits, dots ("impacts/<i>"): an even subsample of at
    most `max_impacts` of all of them."""

    def __init__(self, root: str, colour: Rgba, radius: float, max_impacts: int):
        self._root, self._colour = root, colour
        self._radius, self._max = radius, max_impacts

    def Create(self, meshcat: Meshcat) -> None:
        for i in range(self._max):
            path = f"{self._root}/impacts/{i}"
            meshcat.SetObject(path, Sphere(self._radius), self._colour)

    def Draw(
        self, w: MeshcatWriter, t: float, tracked: bool, result: IntentMetricsResult
    ) -> None:
        impacts = [p for p in result.impacts if len(p)] if tracked else []
        points = np.concatenate(impacts) if impacts else np.zeros((0, 3))
        m = self._max
        if len(points) > m:
            points = points[np.linspace(0, len(points) - 1, m).round().astype(int)]
        for i in range(m):
            path = f"{self._root}/impacts/{i}"
            if i < len(points):
                w.SetTransform(path, RigidTransform(points[i]), t)
            w.SetVisible(path, i < len(points), t)


class TargetHighlight:
    """On the target ("target"): a wire cylinder in the hand's colour
    ("target/cylinder"), the selected grip's zone as a band
    ("target/palmar", "target/pinch"), and a ring at the height the hand
    is heading for ("target/arrival"). Hidden when there is no target."""

    def __init__(
        self,
        root: str,
        colour: Rgba,
        models: Sequence[ObjectModel],
        cylinder_margin: float,
    ):
        """cylinder_margin: how far (m) outside the object's radius the
        cylinder stands (the two hands' cylinders around one target stay
        apart)."""
        self._root, self._colour, self._models = root, colour, models
        self._margin = cylinder_margin

    def Create(self, meshcat: Meshcat) -> None:
        m, root = meshcat, self._root
        start, end = WireCylinder()
        m.SetLineSegments(f"{root}/target/cylinder", start, end, 2.0, self._colour)
        for code, name in _GRIP_NAMES:
            m.SetObject(
                f"{root}/target/{name}/band",
                Cylinder(1.0, 1.0),
                _Faded(GRIP_COLOURS[code], 0.45),
            )
        start, end = Circle(48)
        m.SetLineSegments(f"{root}/target/arrival/ring", start, end, 2.0, self._colour)

    def Draw(
        self,
        w: MeshcatWriter,
        t: float,
        target: int,
        grip: int,
        X_WR: Sequence[RigidTransform],
        heights: np.ndarray,
    ) -> None:
        """target: the object's index, -1 for none; X_WR: every object's
        pose; heights: the hand's reference height in each R (m)."""
        root = self._root
        w.SetVisible(f"{root}/target", target >= 0, t)
        if target < 0:
            return
        model = self._models[target]
        r = model.radius + self._margin
        z_c = 0.5 * (model.z_min_R + model.z_max_R)
        X_WT = X_WR[target].multiply(RigidTransform([0.0, 0.0, z_c]))
        w.SetTransform(f"{root}/target", X_WT, t)
        w.SetScale(f"{root}/target/cylinder", [r, r, model.height], t)
        for code, name in _GRIP_NAMES:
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

    @staticmethod
    def _Band(model: ObjectModel, grip: int) -> tuple[float, float]:
        """The grip zone along z_R, within the object (pinch: a little above
        the top too, where the fingers close on a cap)."""
        zones = model.grip_zones
        low, high = zones.palmar if grip == PALMAR else zones.pinch
        top = model.z_max_R + (0.01 if grip == PINCH else 0.0)
        low, high = max(low, model.z_min_R), min(high, top)
        if high - low < 0.01:
            low = high - 0.01
        return low, high


class ConfidenceBars:
    """In front of each object, the hand's confidence as a bar ("bars/<j>",
    its level "bars/<j>/level" full height at confidence 1, in a grey wire
    frame), standing on the table."""

    _WIDTH = 0.01

    def __init__(
        self,
        root: str,
        colour: Rgba,
        models: Sequence[ObjectModel],
        height: float,
        side: float,
    ):
        """height: a bar's height at confidence 1; side: its offset along x
        from the object's axis (m), so that the two hands' bars stand side by
        side."""
        self._root, self._colour, self._models = root, colour, models
        self._height, self._side = height, side

    def Create(self, meshcat: Meshcat) -> None:
        m, width, height = meshcat, self._WIDTH, self._height
        frame = Rgba(0.35, 0.35, 0.35, 1.0)
        start, end = WireBox(width, height)
        for j in range(len(self._models)):
            path = f"{self._root}/bars/{j}"
            m.SetObject(f"{path}/level/box", Box(width, width, height), self._colour)
            m.SetTransform(f"{path}/level/box", RigidTransform([0, 0, 0.5 * height]))
            m.SetLineSegments(f"{path}/frame", start, end, 1.0, frame)

    def Draw(
        self,
        w: MeshcatWriter,
        t: float,
        X_WR: Sequence[RigidTransform],
        confidences: np.ndarray,
    ) -> None:
        for j, (model, X) in enumerate(zip(self._models, X_WR, strict=True)):
            path = f"{self._root}/bars/{j}"
            w.SetTransform(path, RigidTransform(self._Base(model, X)), t)
            c = float(np.clip(confidences[j], 0.0, 1.0))
            w.SetScale(f"{path}/level", [1.0, 1.0, max(c, 1e-3)], t)
            w.SetVisible(f"{path}/level", c >= 0.005, t)

    def _Base(self, model: ObjectModel, X_WR: RigidTransform) -> np.ndarray:
        """Where the bar stands: on the table, in front of the object (toward
        the participant, −y)."""
        p = X_WR.translation()
        return np.array([p[0] + self._side, p[1] - model.radius - 0.03, 0.0])
