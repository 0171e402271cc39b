"""The exact ray backend: the cone rays cast against the objects' meshes
with Embree (embreex; trimesh loads the meshes).

It implements igrip_drake.estimator.ray_casting.RayCaster, so IntentMetrics
uses it when ``intent_metrics.ray_backend: exact`` (the app layer injects
it: the estimator imports pydrake, numpy and filterpy only). It lives with
the object models because it reads their meshes.

Each object's mesh (in its frame R) gets one Embree scene, built once; each
tick the rays are moved into each nearby object's frame R (X_WR from
QueryObject), cast from the near clipping plane to the far one (the render
camera's planes, along z_C), and the nearest hit over objects kept. A
broad phase skips, per cone, the objects whose bounding sphere (about R's
origin) lies outside the cone's depth range and aperture, so objects away
from the cones cost nothing. (The render's near plane also hides what lies
within NEAR_CLIP = 5 mm of the origin; so does this.)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh
from pydrake.geometry import QueryObject
from pydrake.math import RigidTransform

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
        self._scenes = []
        radii = []
        for o in objects:
            path = o.model.visual_mesh if mesh == "visual" else o.model.proximity_mesh
            m = trimesh.load(str(path), force="mesh", process=False)
            scene = rtcore_scene.EmbreeScene()
            TriangleMesh(
                scene=scene,
                vertices=np.asarray(m.vertices, dtype=np.float32),
                indices=np.asarray(m.faces, dtype=np.int32),
            )
            self._scenes.append(scene)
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

    def _RaysNear(self, cones, origins, directions, p_WR, j):
        """(cone, ray) indices of the rays of `cones` (bool, K) whose line
        passes within object j's bounding sphere."""
        k = np.flatnonzero(cones)
        d = directions[k]  # (k, n, 3)
        c = (p_WR - origins[k])[:, None, :]
        t = np.sum(c * d, axis=2) / np.sum(d * d, axis=2)
        miss = np.sum((c - t[..., None] * d) ** 2, axis=2)
        kk, i = np.nonzero(miss <= self._radii[j] ** 2)
        return k[kk], i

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
            k, i = self._RaysNear(near[j], origins, directions, p_WR[j], j)
            if len(k) == 0:
                continue
            R_RW = poses[j].rotation().matrix().T
            directions_R = directions[k, i] @ R_RW.T
            # Rays start on the near clipping plane (depth NEAR_CLIP); with
            # unit-z directions the ray parameter is the depth along z_C.
            starts_R = (origins[k] - p_WR[j]) @ R_RW.T + NEAR_CLIP * directions_R
            found = self._scenes[j].run(
                starts_R.astype(np.float32),
                directions_R.astype(np.float32),
                dists=np.full(len(k), self._max_range - NEAR_CLIP, np.float32),
                output=1,
            )
            depth = found["tfar"].astype(float) + NEAR_CLIP
            closer = (found["geomID"] >= 0) & (depth < best[k, i])
            best[k[closer], i[closer]] = depth[closer]
            objects[k[closer], i[closer]] = j
        return objects, (best if ranges else None)
