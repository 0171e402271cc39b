"""The exact ray backend: the cone rays cast against the objects' meshes
with Embree (embreex, through trimesh's ray interface).

It implements igrip_drake.estimator.ray_casting.RayCaster, so IntentMetrics
uses it when ``intent_metrics.ray_backend: exact`` (the app layer injects
it: the estimator imports pydrake, numpy and filterpy only). It lives with
the object models because it reads their meshes.

Each object's mesh (in its frame R) gets one Embree scene, built once; each
tick the rays are moved into each nearby object's frame R (X_WR from
QueryObject), cast, and the nearest hit over objects kept. A broad phase
skips the objects whose bounding sphere no ray can reach (farther than the
longest ray, max_range/cos of the cone's corner angle, from every origin),
so objects away from the hand cost nothing.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh
from pydrake.geometry import QueryObject
from pydrake.math import RigidTransform
from trimesh.ray.ray_pyembree import RayMeshIntersector

from igrip_drake.estimator.objects import TrackedObject
from igrip_drake.estimator.ray_casting import NEAR_CLIP, ConeRays_C

MESHES = ("visual", "proximity")


class ExactRayCaster:
    """Casts the cone rays against the objects' meshes (Embree).

    Args:
      objects: the tracked objects, in the order of the object indices.
      params: IntentMetricsParams (cone_angle_deg, rays_across, max_range).
      mesh: which of the model's meshes: "visual" (what the render sees) or
        "proximity" (the watertight mesh of the signed distances).
    """

    def __init__(self, objects: Sequence[TrackedObject], params, mesh: str = "visual"):
        if mesh not in MESHES:
            raise ValueError(f"mesh: expected one of {MESHES}, got {mesh!r}")
        self._rays_C = ConeRays_C(params)
        self._max_range = params.max_range
        # The widest ray's angle from the axis (the cone's corner pixel).
        widest = float(np.linalg.norm(self._rays_C[:, :2], axis=1).max())
        self._tan_widest, self._sec_widest = widest, float(np.hypot(1.0, widest))
        self._frame_ids = [o.frame_id for o in objects]
        self._intersectors = []
        radii = []
        for o in objects:
            path = o.model.visual_mesh if mesh == "visual" else o.model.proximity_mesh
            m = trimesh.load(str(path), force="mesh", process=False)
            self._intersectors.append(RayMeshIntersector(m))
            radii.append(float(np.linalg.norm(m.vertices, axis=1).max()))
        self._radii = np.array(radii)

    def _InCones(
        self, origins: np.ndarray, axes: np.ndarray, p_WR: np.ndarray
    ) -> np.ndarray:
        """(N, K) bool: whether object j's bounding sphere (about R's origin)
        may meet cone k (a conservative test: depth range and aperture)."""
        c = p_WR[:, None, :] - origins[None, :, :]  # (N, K, 3)
        along = np.einsum("nki,ki->nk", c, axes)
        lateral = np.linalg.norm(c - along[..., None] * axes, axis=2)
        r = self._radii[:, None]
        reach = np.maximum(along, 0.0) * self._tan_widest + r * self._sec_widest
        return (along >= -r) & (along <= self._max_range + r) & (lateral <= reach)

    def Cast(
        self, query: QueryObject, X_WC: Sequence[RigidTransform], ranges: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        K, n = len(X_WC), len(self._rays_C)
        origins = np.array([X.translation() for X in X_WC]).reshape(-1, 3)
        R_WC = np.array([X.rotation().matrix() for X in X_WC]).reshape(-1, 3, 3)
        directions = np.einsum("kij,nj->kni", R_WC, self._rays_C)  # unit z_C
        poses = [query.GetPoseInWorld(f) for f in self._frame_ids]
        p_WR = np.array([X.translation() for X in poses]).reshape(-1, 3)
        near = self._InCones(origins, R_WC[:, :, 2], p_WR)
        best = np.full((K, n), np.inf)
        objects = np.full((K, n), -1, dtype=int)
        for j in np.flatnonzero(near.any(axis=1)):
            cones = np.flatnonzero(near[j])
            R_RW = poses[j].rotation().matrix().T
            starts_R = np.repeat((origins[cones] - p_WR[j]) @ R_RW.T, n, axis=0)
            directions_R = directions[cones].reshape(-1, 3) @ R_RW.T
            hits, rays, _ = self._intersectors[j].intersects_location(
                starts_R, directions_R, multiple_hits=False
            )
            if len(rays) == 0:
                continue
            # Depth along z_C: the parameter of the unit-z direction.
            depth = np.linalg.norm(hits - starts_R[rays], axis=1) / np.linalg.norm(
                directions_R[rays], axis=1
            )
            k, i = cones[rays // n], rays % n
            closer = (depth >= NEAR_CLIP) & (depth <= self._max_range)
            closer &= depth < best[k, i]
            best[k[closer], i[closer]] = depth[closer]
            objects[k[closer], i[closer]] = j
        return objects, (best if ranges else None)
