"""Ray casters: how IntentMetrics finds the first object each cone ray hits.

A caster takes the cone camera poses X_WC of one tick and returns, per
pose and per ray of the cone (the pixels of ConeMask, in row-major order,
directions PixelRays_C), the index of the first tracked object hit (-1 for
none or something else) and, on demand, the hit's depth along the cone's
axis z_C (m; inf for none). Rays stop at the depth range
[NEAR_CLIP, max_range] of IntentMetricsParams, as the render camera's
clipping planes do.

RayCaster is the backends' base: its Cast takes the poses, and before a
backend looks at a ray, a broad phase (RayCaster.Candidates, shared by all
backends) keeps only the rays whose segment [NEAR_CLIP, max_range] meets
some object's bounding cylinder (grown by CULL_MARGIN): first the (cone,
object) pairs whose cone may meet the spheres covering the cylinder, then,
ray by ray, the segment against the cylinder itself. A ray it drops cannot
hit the object, so every backend returns what it would without it.

RenderRayCaster renders each cone as a small label image (SceneGraph's
renderer); it is the default and needs nothing beyond Drake. Another
backend (IntentMetricsParams.ray_backend) is injected into IntentMetrics as
any RayCaster — the exact Embree caster lives outside the estimator
(igrip_drake.inputs.exact_rays) because the estimator imports pydrake,
numpy and filterpy only.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    QueryObject,
    RenderCameraCore,
)
from pydrake.math import RigidTransform
from pydrake.systems.sensors import CameraInfo

from igrip_drake.estimator.cones import ConeMask, PixelRays_C
from igrip_drake.estimator.objects import TrackedObject, WorldPoses

NEAR_CLIP = 0.005
"""Rays start this far (m, along z_C) from their origin."""

RAY_BACKENDS = ("render", "exact", "none")
"""IntentMetricsParams.ray_backend: SceneGraph's renderer, an injected exact
caster, or no rays at all (the evidence selector does not read them)."""

CULL_MARGIN = 1e-3
"""(m) How much the broad phase grows the bounding cylinders: the render
rasterises, and Embree casts, in float32 (errors of about 1e-6 m), and the
cylinders come from the meshes' vertices as the model files round them."""


def ConeRays_C(params) -> np.ndarray:
    """(n, 3) the cone's ray directions in C, unit z (so a depth d along
    z_C is the point d·ray), for IntentMetricsParams `params`."""
    n = params.rays_across
    return PixelRays_C(n, n, np.radians(params.cone_angle_deg))[ConeMask(n, n)]


def WidestRay(rays_C: np.ndarray) -> tuple[float, float]:
    """(tan, sec) of the widest angle between the axis z_C and the rays
    `rays_C` (n, 3, unit z): the cone's corner pixel."""
    tan = float(np.linalg.norm(rays_C[:, :2], axis=1).max())
    return tan, float(np.hypot(1.0, tan))


def ConesMeetSpheres(
    origins: np.ndarray,
    axes: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray,
    widest: tuple[float, float],
    max_range: float,
) -> np.ndarray:
    """(N, K) bool: whether sphere j (centres (N, 3), radii (N)) may meet
    cone k's rays (origins (K, 3), unit axes (K, 3), the widest ray's (tan,
    sec) from WidestRay, depth up to max_range along the axis).

    Conservative, for a broad phase: the sphere's centre must lie within r
    of the depth range [0, max_range] along the axis, and no farther from
    the axis than the widest ray's lateral reach at its depth plus r·sec (a
    sphere beyond that misses every ray).
    """
    tan_widest, sec_widest = widest
    c = centres[:, None, :] - origins[None, :, :]  # (N, K, 3)
    along = np.einsum("nki,ki->nk", c, axes)
    lateral = np.linalg.norm(c - along[..., None] * axes, axis=2)
    r = radii[:, None]
    reach = np.maximum(along, 0.0) * tan_widest + r * sec_widest
    return (along >= -r) & (along <= max_range + r) & (lateral <= reach)


def BoundingCylinders(objects: Sequence[TrackedObject]) -> np.ndarray:
    """(N, 3) [radius, z_min, z_max] in R of the cylinder about z_R holding
    each object's visual mesh (the model's bounding cylinder) and its ray
    mesh (ObjectModel.ray_cylinder), whichever a renderer draws."""
    rows = []
    for o in objects:
        m = o.model
        radius, z_min, z_max = m.radius, m.z_min_R, m.z_max_R
        if m.ray_cylinder is not None:
            r, low, high = m.ray_cylinder
            radius, z_min, z_max = max(radius, r), min(z_min, low), max(z_max, high)
        rows.append((radius, z_min, z_max))
    return np.array(rows, dtype=float).reshape(-1, 3)


def VertexCylinders(vertices: Sequence[np.ndarray]) -> np.ndarray:
    """(N, 3) [radius, z_min, z_max] of the tightest cylinder about z_R
    holding each array of vertices (n, 3), in R."""
    return np.array(
        [
            (np.hypot(v[:, 0], v[:, 1]).max(), v[:, 2].min(), v[:, 2].max())
            for v in vertices
        ],
        dtype=float,
    ).reshape(-1, 3)


def CylinderSpheres(cylinders: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spheres whose union holds each cylinder of `cylinders` ((N, 3)
    [radius, z_min, z_max] about z_R): (owner object index, centre's z on
    the axis z_R, radius) per sphere.

    Cylinder j (radius r, height h) is cut into m = ⌈h / 2r⌉ slabs of
    height h/m, each inside the sphere of radius √(r² + (h/2m)²) about its
    centre: tall objects get several spheres, tighter than one.
    """
    owners, z_R, radii = [], [], []
    for j, (r, z_min, z_max) in enumerate(cylinders):
        m = max(1, int(np.ceil((z_max - z_min) / (2.0 * max(r, 1e-3)))))
        slab = (z_max - z_min) / m
        owners += [j] * m
        z_R += [z_min + slab * (i + 0.5) for i in range(m)]
        radii += [float(np.hypot(r, slab / 2.0))] * m
    return np.array(owners, dtype=int), np.array(z_R), np.array(radii)


def SegmentsMeetCylinders(
    p_RC: np.ndarray, rays_R: np.ndarray, cylinders: np.ndarray, t_range
) -> np.ndarray:
    """(P, n) bool: whether the segment p_RC[p] + t·rays_R[p, :, i], t in
    t_range = (t0, t1), meets cylinder p ((P, 3) [radius, z_min, z_max]
    about z_R), all in that cylinder's frame R (p_RC (P, 3), rays_R
    (P, 3, n)).

    Within the slab z_min ≤ z ≤ z_max the segment spans t in [s, e]; its
    squared distance to the axis minus r², f(t) = a·t² + 2b·t + c, is
    convex, so the segment enters the cylinder iff s ≤ e and f ≤ 0 where
    f is least on [s, e]: at −b/a clipped to it. A ray parallel to the ends
    (dz = 0) gets ±inf slab bounds, or NaN from 0/0, and one along the axis
    (a = 0) a NaN minimum: fmin/fmax ignore NaN, leaving those sides open
    (conservative).
    """
    r, z_low, z_high = cylinders[:, 0:1], cylinders[:, 1:2], cylinders[:, 2:3]
    ox, oy, oz = p_RC[:, 0:1], p_RC[:, 1:2], p_RC[:, 2:3]
    dx, dy, dz = rays_R[:, 0], rays_R[:, 1], rays_R[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = 1.0 / dz
        ta, tb = (z_low - oz) * inverse, (z_high - oz) * inverse
        start = np.fmax(np.fmin(ta, tb), t_range[0])
        end = np.fmin(np.fmax(ta, tb), t_range[1])
        a = dx * dx + dy * dy
        b = ox * dx + oy * dy
        t = np.fmin(np.fmax(-b / a, start), end)
    f = (a * t + 2.0 * b) * t + (ox * ox + oy * oy - r * r)
    return (start <= end) & (f <= 0.0)


def PoseMatrices(X_WC) -> np.ndarray:
    """(K, 3, 4) [R_WC | p_WC] of poses given as RigidTransforms or as such
    an array already."""
    if isinstance(X_WC, np.ndarray):
        return X_WC.reshape(-1, 3, 4)
    return np.array([X.GetAsMatrix34() for X in X_WC], dtype=float).reshape(-1, 3, 4)


@dataclasses.dataclass
class CandidateRays:
    """The rays of a cast that may hit an object (RayCaster.Candidates).

    Attributes:
      objects, cones: (P,) the (object j, cone k) of each pair that may meet.
      p_RC: (P, 3) the cone's origin in the object's frame R.
      rays_R: (P, 3, n) the cone's rays in R (depth along z_C per unit t).
      meets: (P, n) whether the ray's segment meets the object's cylinder.
    """

    objects: np.ndarray
    cones: np.ndarray
    p_RC: np.ndarray
    rays_R: np.ndarray
    meets: np.ndarray


class RayCaster(abc.ABC):
    """The base of the ray backends: what IntentMetrics needs of one.

    A backend implements _CastInto; Cast reads the poses and hands it the
    outputs to fill. Candidates is the broad phase every backend may use
    (the module's docstring).

    Args:
      objects: the tracked objects, in the order of the object indices.
      params: IntentMetricsParams (cone_angle_deg, rays_across, max_range).
      cylinders: (N, 3) [radius, z_min, z_max] bounding what the backend
        casts against (default: BoundingCylinders, the visual and ray
        meshes').
    """

    def __init__(
        self,
        objects: Sequence[TrackedObject],
        params,
        cylinders: np.ndarray | None = None,
    ):
        if cylinders is None:
            cylinders = BoundingCylinders(objects)
        self._rays_C = ConeRays_C(params)
        self._max_range = params.max_range
        self._widest = WidestRay(self._rays_C)
        self._frame_ids = [o.frame_id for o in objects]
        self._cylinders = np.asarray(cylinders, dtype=float) + [
            CULL_MARGIN,
            -CULL_MARGIN,
            CULL_MARGIN,
        ]
        self._spheres = CylinderSpheres(self._cylinders)
        self._first_spheres = np.searchsorted(
            self._spheres[0], np.arange(len(self._cylinders))
        )

    def Cast(
        self,
        query: QueryObject,
        X_WC,
        ranges: bool,
        X_WR: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(objects (K, n) int: the first tracked object each ray hits, -1
        for none or something else; depths (K, n) along z_C, inf for none,
        with `ranges`, else None) for the K cone poses X_WC
        (RigidTransforms, or an array (K, 3, 4) of [R_WC | p_WC]).

        X_WR: the objects' poses (N, 3, 4) as `query` has them (objects.
        WorldPoses), when the caller has read them already; None reads
        them from `query`.
        """
        X = PoseMatrices(X_WC)
        if X_WR is None:
            X_WR = WorldPoses(query, self._frame_ids)
        objects = np.full((len(X), len(self._rays_C)), -1, dtype=int)
        depths = np.full(objects.shape, np.inf) if ranges else None
        if len(X):
            self._CastInto(query, X, X_WR, objects, depths)
        return objects, depths

    @abc.abstractmethod
    def _CastInto(
        self,
        query: QueryObject,
        X: np.ndarray,
        X_WR: np.ndarray,
        objects: np.ndarray,
        depths: np.ndarray | None,
    ) -> None:
        """Fills `objects` (and `depths`, unless None) for the cones at X
        (K, 3, 4); they arrive as -1 and inf."""

    def Candidates(self, X: np.ndarray, X_WR: np.ndarray) -> CandidateRays:
        """The broad phase for the cones at X (K, 3, 4) and the objects at
        X_WR (N, 3, 4): the (object, cone) pairs whose cone may meet one of
        the object's spheres (ConesMeetSpheres), and, per pair, which rays'
        segments meet its cylinder (SegmentsMeetCylinders)."""
        owners, z_R, radii = self._spheres
        if len(owners) == 0 or len(X) == 0:
            empty = np.zeros(0, dtype=int)
            n = len(self._rays_C)
            return CandidateRays(
                empty,
                empty,
                np.zeros((0, 3)),
                np.zeros((0, 3, n)),
                np.zeros((0, n), bool),
            )
        centres = X_WR[owners, :, 3] + X_WR[owners, :, 2] * z_R[:, None]
        meet = ConesMeetSpheres(
            X[:, :, 3], X[:, :, 2], centres, radii, self._widest, self._max_range
        )
        # Per object, any of its spheres (an object's spheres are contiguous).
        j, k = np.nonzero(np.logical_or.reduceat(meet, self._first_spheres, axis=0))
        R_RW = X_WR[j, :, :3].transpose(0, 2, 1)
        R_RC = R_RW @ X[k, :, :3]
        p_RC = (R_RW @ (X[k, :, 3] - X_WR[j, :, 3])[:, :, None])[:, :, 0]
        rays_R = R_RC @ self._rays_C.T
        meets = SegmentsMeetCylinders(
            p_RC, rays_R, self._cylinders[j], (NEAR_CLIP, self._max_range)
        )
        return CandidateRays(j, k, p_RC, rays_R, meets)


class RenderRayCaster(RayCaster):
    """Casts the cones as label (and depth) images rendered by SceneGraph.

    The camera at X_WC has the cone's aperture as field of view and
    rays_across pixels across; a pixel inside the inscribed circle is a ray,
    its label the first object it hits (far clip: max_range).

    Without ranges, a cone none of whose rays the broad phase keeps
    (RayCaster.Candidates: their segments miss every object's bounding
    cylinder, which holds its visual and ray meshes) sees no object: it is not
    rendered, and all its rays are "none" (-1), as its image would say.
    With ranges every cone is, for the depth of whatever else it sees.

    Args:
      objects: the tracked objects, in the order of the object indices.
      params: IntentMetricsParams (cone_angle_deg, rays_across, max_range,
        renderer_name).
    """

    def __init__(self, objects: Sequence[TrackedObject], params):
        super().__init__(objects, params)
        n = params.rays_across
        core = RenderCameraCore(
            params.renderer_name,
            CameraInfo(n, n, np.radians(params.cone_angle_deg)),
            ClippingRange(NEAR_CLIP, params.max_range),
            RigidTransform(),
        )
        self._label_camera = ColorRenderCamera(core, False)
        self._depth_camera = DepthRenderCamera(
            core, DepthRange(NEAR_CLIP, params.max_range)
        )
        self._mask = ConeMask(n, n)
        labels = [o.render_label for o in objects]
        # Object index per label value (+1, so that index 0 is "other").
        self._object_of_label = np.full(max(labels, default=0) + 2, -1, dtype=int)
        self._object_of_label[labels] = np.arange(len(objects))

    def _CastInto(self, query, X, X_WR, objects, depths) -> None:
        """RayCaster._CastInto, by rendering (the renderer poses the
        objects itself; X_WR only serves the broad phase)."""
        world = query.inspector().world_frame_id()
        last = len(self._object_of_label) - 1
        for k in self.Seen(X, X_WR, depths is not None):
            X_k = RigidTransform(X[k])
            image = query.RenderLabelImage(self._label_camera, world, X_k)
            labels = np.asarray(image.data)[..., 0][self._mask]
            # Empty, unlabelled and unknown labels all fall on "last" (-1).
            objects[k] = self._object_of_label[np.clip(labels, 0, last)]
            objects[k, labels < 0] = -1
            if depths is not None:
                depth = query.RenderDepthImage(self._depth_camera, world, X_k)
                d = np.asarray(depth.data)[..., 0][self._mask].astype(float)
                d[~(np.isfinite(d) & (d <= self._max_range))] = np.inf
                depths[k] = d

    def Seen(self, X: np.ndarray, X_WR: np.ndarray, ranges: bool) -> np.ndarray:
        """The indices of the cones at X (K, 3, 4) to render: all with
        ranges, else those with a ray the broad phase keeps."""
        if ranges:
            return np.arange(len(X))
        candidates = self.Candidates(X, X_WR)
        return np.unique(candidates.cones[candidates.meets.any(axis=1)])
