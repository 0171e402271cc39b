"""The exact ray backend: the cone rays cast against the objects' meshes
with Embree (embreex; trimesh loads the meshes).

It implements igrip_drake.estimator.ray_casting.RayCaster, so IntentMetrics
uses it when ``intent_metrics.ray_backend: exact`` (the app layer injects
it: the estimator imports pydrake, numpy and filterpy only). It lives with
the object models because it reads their meshes.

The objects' meshes (each in its frame R, shifted apart) make one Embree
scene, built once. Each tick a broad phase, on all objects and cones at
once, keeps the (object, ray) pairs whose ray may meet the object's
bounding sphere (about R's origin): the cone's depth range and aperture,
then the ray's line and reach. Those rays are moved into their object's
(shifted) frame R (X_WR from QueryObject), cast in one Embree call from
the near clipping plane to the far one (the render camera's planes, along
z_C), and the nearest hit over objects kept, so objects away from the
cones cost nothing and near ones no call of their own. (The render's near
plane also hides what lies within NEAR_CLIP = 5 mm of the origin; so does
this.)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh
from pydrake.geometry import QueryObject
from pydrake.math import RigidTransform

from igrip_drake.estimator.objects import TrackedObject, WorldPoses
from igrip_drake.estimator.ray_casting import (
    NEAR_CLIP,
    ConeRays_C,
    ConesMeetSpheres,
    WidestRay,
)

MESHES = ("visual", "proximity")


class ExactRayCaster:
    """Casts the cone rays against the objects' meshes (Embree).

    All the meshes share one Embree scene, each in its own frame R shifted
    by a fixed offset (a grid `spacing` apart, wide enough that a ray moved
    into one object's shifted frame can reach no other mesh), so one call
    casts every ray that may hit any object. The shift costs float32
    precision: coordinates of a few metres, about 1e-6 m (against about
    1e-7 m within 1 m of R's origin).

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
        self._squared_lengths = np.sum(self._rays_C**2, axis=1)  # |d|²
        self._max_range = params.max_range
        self._widest = WidestRay(self._rays_C)
        # The farthest (m) a ray reaches from its cone's origin.
        self._length = self._max_range * self._widest[1]
        self._frame_ids = [o.frame_id for o in objects]
        meshes = []
        for o in objects:
            path = o.model.visual_mesh if mesh == "visual" else o.model.proximity_mesh
            meshes.append(trimesh.load(str(path), force="mesh", process=False))
        self._radii = np.array(
            [np.linalg.norm(m.vertices, axis=1).max() for m in meshes]
        ).reshape(-1)
        self._offsets = self._Offsets(len(meshes))
        self._scene = rtcore_scene.EmbreeScene()
        for m, offset in zip(meshes, self._offsets, strict=True):
            TriangleMesh(
                scene=self._scene,
                vertices=np.asarray(m.vertices + offset, dtype=np.float32),
                indices=np.asarray(m.faces, dtype=np.int32),
            )

    def _Offsets(self, count: int) -> np.ndarray:
        """(count, 3) the meshes' shifts, on a grid centred on 0. A ray kept
        for object j leaves from within length + r_j of R_j's origin (from
        farther it cannot reach the bounding sphere, _RaysNear), so it stays
        within 2·length + r_j of it: a spacing over 2·length + 2·max r keeps
        it off every other mesh."""
        r = float(self._radii.max(initial=0.0))
        spacing = 2.0 * self._length + 2.0 * r + 0.1
        side = max(1, int(np.ceil(count ** (1.0 / 3.0))))
        grid = np.stack(np.unravel_index(np.arange(count), (side,) * 3), axis=1)
        return (grid - (side - 1) / 2.0) * spacing

    def _RaysNear(
        self, origins: np.ndarray, R_WC: np.ndarray, X_WR: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """The rays that may hit an object: (j, k) of the (object, cone)
        pairs that may meet (ConesMeetSpheres), and (pair, ray) index
        arrays of the pairs' rays whose line passes within the object's
        bounding sphere, from within reach of it.

        With c = p_WR − p_WC in C and a ray's direction d (unit z), the
        line's squared miss distance is |c|² − (c·d)²/|d|²: one product of
        the pairs' c with every ray's direction."""
        p_WR = X_WR[:, :, 3]
        j, k = np.nonzero(
            ConesMeetSpheres(
                origins,
                R_WC[:, :, 2],
                p_WR,
                self._radii,
                self._widest,
                self._max_range,
            )
        )
        c_C = np.einsum("pji,pj->pi", R_WC[k], p_WR[j] - origins[k])
        along = c_C @ self._rays_C.T  # (P, n)
        squared = np.einsum("pi,pi->p", c_C, c_C)[:, None]
        miss = squared - along**2 / self._squared_lengths
        r = self._radii[j][:, None]
        pair, i = np.nonzero((miss <= r**2) & (squared <= (self._length + r) ** 2))
        return j, k, pair, i

    def Cast(
        self,
        query: QueryObject,
        X_WC: Sequence[RigidTransform],
        ranges: bool,
        X_WR: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """RayCaster.Cast."""
        K, n = len(X_WC), len(self._rays_C)
        X = np.array([X.GetAsMatrix34() for X in X_WC]).reshape(-1, 3, 4)
        origins, R_WC = X[:, :, 3], X[:, :, :3]
        if X_WR is None:
            X_WR = WorldPoses(query, self._frame_ids)
        best = np.full((K, n), np.inf)
        objects = np.full((K, n), -1, dtype=int)
        j, k, pair, i = self._RaysNear(origins, R_WC, X_WR)
        if len(pair) == 0:
            return objects, (best if ranges else None)
        # Per pair, C and the cone's origin in the object's frame R.
        R_WR, p_WR = X_WR[j, :, :3], X_WR[j, :, 3]
        R_RC = np.matmul(R_WR.transpose(0, 2, 1), R_WC[k])
        p_RC = np.einsum("pji,pj->pi", R_WR, origins[k] - p_WR)
        directions_R = np.einsum("mab,mb->ma", R_RC[pair], self._rays_C[i])
        # Rays start on the near clipping plane (depth NEAR_CLIP); with
        # unit-z directions the ray parameter is the depth along z_C.
        starts_R = p_RC[pair] + NEAR_CLIP * directions_R + self._offsets[j[pair]]
        found = self._scene.run(
            starts_R.astype(np.float32),
            directions_R.astype(np.float32),
            dists=np.full(len(pair), self._max_range - NEAR_CLIP, np.float32),
            output=1,
        )
        hit = found["geomID"] >= 0
        depth = found["tfar"][hit].astype(float) + NEAR_CLIP
        j, k, i = j[pair[hit]], k[pair[hit]], i[hit]
        # The nearest hit of each ray (the lower object index on a tie).
        order = np.lexsort((j, depth))
        _, first = np.unique(k[order] * n + i[order], return_index=True)
        nearest = order[first]
        best[k[nearest], i[nearest]] = depth[nearest]
        objects[k[nearest], i[nearest]] = j[nearest]
        return objects, (best if ranges else None)
