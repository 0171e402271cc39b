"""Ray casters: how IntentMetrics finds the first object each cone ray hits.

A caster takes the cone camera poses X_WC of one tick and returns, per
pose and per ray of the cone (the pixels of ConeMask, in row-major order,
directions PixelRays_C), the index of the first tracked object hit (-1 for
none or something else) and, on demand, the hit's depth along the cone's
axis z_C (m; inf for none). Rays stop at the depth range
[NEAR_CLIP, max_range] of IntentMetricsParams, as the render camera's
clipping planes do.

RenderRayCaster renders each cone as a small label image (SceneGraph's
renderer); it is the default and needs nothing beyond Drake. Another
backend (IntentMetricsParams.ray_backend) is injected into IntentMetrics as
any object with this module's RayCaster interface — the exact Embree
caster lives outside the estimator (igrip_drake.inputs.exact_rays) because
the estimator imports pydrake, numpy and filterpy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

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

RAY_BACKENDS = ("render", "exact")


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


def CylinderSpheres(
    objects: Sequence[TrackedObject],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spheres whose union holds each object's bounding cylinder (hence its
    visual mesh, whose vertices define the cylinder): (owner object index,
    centre's z on the axis z_R, radius) per sphere.

    Object j's cylinder (radius r, height h) is cut into m = ⌈h / 2r⌉
    slabs of height h/m, each inside the sphere of radius √(r² + (h/2m)²)
    about its centre: tall objects get several spheres, tighter than one.
    """
    owners, z_R, radii = [], [], []
    for j, o in enumerate(objects):
        r, z_min, z_max = o.model.radius, o.model.z_min_R, o.model.z_max_R
        m = max(1, int(np.ceil((z_max - z_min) / (2.0 * max(r, 1e-3)))))
        slab = (z_max - z_min) / m
        owners += [j] * m
        z_R += [z_min + slab * (i + 0.5) for i in range(m)]
        radii += [float(np.hypot(r, slab / 2.0))] * m
    return np.array(owners, dtype=int), np.array(z_R), np.array(radii)


class RayCaster(Protocol):
    """What IntentMetrics needs of a ray backend."""

    def Cast(
        self,
        query: QueryObject,
        X_WC: Sequence[RigidTransform],
        ranges: bool,
        X_WR: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(objects (K, n) int, depths (K, n) or None) for the K poses.

        X_WR: the objects' poses (N, 3, 4) as `query` has them (objects.
        WorldPoses), when the caller has read them already; None reads
        them from `query` if needed.
        """


class RenderRayCaster:
    """Casts the cones as label (and depth) images rendered by SceneGraph.

    The camera at X_WC has the cone's aperture as field of view and
    rays_across pixels across; a pixel inside the inscribed circle is a ray,
    its label the first object it hits (far clip: max_range).

    Without ranges, a cone that none of the spheres covering the objects'
    bounding cylinders (CylinderSpheres; they hold the visual meshes) meets
    (ConesMeetSpheres) sees no object: it is not rendered, and all its rays
    are "none" (-1), as its image would say. With ranges it is, for the
    depth of whatever else it sees.

    Args:
      objects: the tracked objects, in the order of the object indices.
      params: IntentMetricsParams (cone_angle_deg, rays_across, max_range,
        renderer_name).
    """

    def __init__(self, objects: Sequence[TrackedObject], params):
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
        self._max_range = params.max_range
        self._widest = WidestRay(ConeRays_C(params))
        self._frame_ids = [o.frame_id for o in objects]
        self._owners, self._z_R, self._radii = CylinderSpheres(objects)
        labels = [o.render_label for o in objects]
        # Object index per label value (+1, so that index 0 is "other").
        self._object_of_label = np.full(max(labels, default=0) + 2, -1, dtype=int)
        self._object_of_label[labels] = np.arange(len(objects))

    def Cast(
        self,
        query: QueryObject,
        X_WC: Sequence[RigidTransform],
        ranges: bool,
        X_WR: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """RayCaster.Cast (the renderer poses the objects itself; X_WR only
        serves the skip)."""
        world = query.inspector().world_frame_id()
        objects = np.full((len(X_WC), int(self._mask.sum())), -1, dtype=int)
        depths = np.empty(objects.shape) if ranges else None
        last = len(self._object_of_label) - 1
        for k in self._Seen(query, X_WC, ranges, X_WR):
            X = X_WC[k]
            image = query.RenderLabelImage(self._label_camera, world, X)
            labels = np.asarray(image.data)[..., 0][self._mask]
            # Empty, unlabelled and unknown labels all fall on "last" (-1).
            objects[k] = self._object_of_label[np.clip(labels, 0, last)]
            objects[k, labels < 0] = -1
            if ranges:
                depth = query.RenderDepthImage(self._depth_camera, world, X)
                d = np.asarray(depth.data)[..., 0][self._mask].astype(float)
                d[~(np.isfinite(d) & (d <= self._max_range))] = np.inf
                depths[k] = d
        return objects, depths

    def _Seen(self, query, X_WC, ranges: bool, X_WR) -> np.ndarray:
        """The indices of the cones to render: all with ranges, else those
        that some sphere of CylinderSpheres meets."""
        if ranges or not self._frame_ids:
            return np.arange(len(X_WC) if ranges else 0)
        if X_WR is None:
            X_WR = WorldPoses(query, self._frame_ids)
        X = np.array([X.GetAsMatrix34() for X in X_WC]).reshape(-1, 3, 4)
        owners = X_WR[self._owners]
        centres = owners[:, :, 3] + owners[:, :, 2] * self._z_R[:, None]
        meets = ConesMeetSpheres(
            X[:, :, 3], X[:, :, 2], centres, self._radii, self._widest, self._max_range
        )
        return np.flatnonzero(meets.any(axis=0))
