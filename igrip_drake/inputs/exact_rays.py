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
        reach = params.max_range * float(np.linalg.norm(self._rays_C, axis=1).max())
        self._frame_ids = [o.frame_id for o in objects]
        self._intersectors = []
        self._reach = []
        for o in objects:
            path = o.model.visual_mesh if mesh == "visual" else o.model.proximity_mesh
            m = trimesh.load(str(path), force="mesh", process=False)
            self._intersectors.append(RayMeshIntersector(m))
            self._reach.append(reach + float(np.linalg.norm(m.vertices, axis=1).max()))

    def Cast(
        self, query: QueryObject, X_WC: Sequence[RigidTransform], ranges: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        K, n = len(X_WC), len(self._rays_C)
        origins = np.array([X.translation() for X in X_WC])  # (K, 3)
        directions = np.concatenate(
            [self._rays_C @ X.rotation().matrix().T for X in X_WC]
        )  # (K·n, 3), unit z_C
        starts = np.repeat(origins, n, axis=0)
        best = np.full(K * n, np.inf)
        objects = np.full(K * n, -1, dtype=int)
        for j, frame_id in enumerate(self._frame_ids):
            X_WR = query.GetPoseInWorld(frame_id)
            p_WR = X_WR.translation()
            if np.min(np.linalg.norm(origins - p_WR, axis=1)) > self._reach[j]:
                continue
            R_RW = X_WR.rotation().matrix().T
            starts_R = (starts - p_WR) @ R_RW.T
            directions_R = directions @ R_RW.T
            hits, rays, _ = self._intersectors[j].intersects_location(
                starts_R, directions_R, multiple_hits=False
            )
            if len(rays) == 0:
                continue
            # Depth along z_C: the ray parameter of the unit-z direction.
            depth = np.linalg.norm(hits - starts_R[rays], axis=1) / np.linalg.norm(
                directions_R[rays], axis=1
            )
            closer = (depth >= NEAR_CLIP) & (depth <= self._max_range)
            closer &= depth < best[rays]
            best[rays[closer]] = depth[closer]
            objects[rays[closer]] = j
        depths = best.reshape(K, n) if ranges else None
        return objects.reshape(K, n), depths
