"""Object models shared by the models pipeline, the simulator and the systems.

Frames (monogram notation):
  O  the source mesh's own frame (the YCB/Google-16k frame, or a user mesh's
     frame); object poses in recordings are X_WO.
  R  the object frame of i-GRIP: origin at the centre of mass, z along the
     object's long (revolution) axis, i.e. the axis of its bounding cylinder.
     Prepared meshes are expressed in R.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

GRIPS = ("palmar", "pinch")
"""Grip names; the integer code of a grip is its index + 1 (0 = no grip)."""


@dataclasses.dataclass(frozen=True)
class GripZones:
    """Bands of the hand's height z (m, in the object frame R) per grip.

    A hand at z inside `palmar` asks for a palmar grip, inside `pinch` for a
    pinch grip; below the palmar band counts as palmar, and the gap between
    the bands keeps the previous grip (hysteresis).
    """

    palmar: tuple[float, float]
    pinch: tuple[float, float]


@dataclasses.dataclass(frozen=True)
class ObjectModel:
    """A prepared object: meshes in R and the data i-GRIP needs about it.

    Attributes:
      name: catalogue name (e.g. "006_mustard_bottle") or a user mesh's stem.
      visual_mesh: OBJ with normals, decimated, in R (illustration).
      proximity_mesh: watertight OBJ with normals, in R (signed distances).
      X_OR: 4x4 homogeneous pose of R in O.
      radius: the bounding cylinder's radius about the z_R axis (m).
      half_width: the mean half-width of the horizontal section (m): over all
        horizontal directions, half the visual mesh's extent across them
        (its convex hull's perimeter / 2π, Cauchy's formula); how wide the
        object looks, on average, from the side (a cylinder: its radius).
      z_min_R, z_max_R: the bounding cylinder's ends along z_R (m); z_min_R
        is negative (the base lies below the centre of mass).
      grip_zones: the grip bands of the hand's z in R.
      rgba: display colour.
      ray_mesh: OBJ with normals in R, the visual mesh decimated to the rays'
        resolution (perception: what the cones' label images draw); None:
        the visual mesh.
      ray_cylinder: [radius, z_min_R, z_max_R] of the cylinder about z_R
        holding ray_mesh (decimation moves vertices by up to a few
        millimetres, some outward); None: the bounding cylinder's.
    """

    name: str
    visual_mesh: Path
    proximity_mesh: Path
    X_OR: np.ndarray = dataclasses.field(compare=False)
    radius: float
    z_min_R: float
    z_max_R: float
    grip_zones: GripZones
    half_width: float
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    ray_mesh: Path | None = None
    ray_cylinder: tuple[float, float, float] | None = None

    @property
    def height(self) -> float:
        return self.z_max_R - self.z_min_R

    @property
    def perception_mesh(self) -> Path:
        """The mesh the ray cones' label images draw (ray_mesh, or the
        visual mesh)."""
        return self.ray_mesh if self.ray_mesh is not None else self.visual_mesh


@dataclasses.dataclass(frozen=True)
class PlacedObject:
    """An object model at a pose in the world: X_WR (4x4) of its frame R."""

    model: ObjectModel
    X_WR: np.ndarray

    @property
    def name(self) -> str:
        return self.model.name

    @property
    def X_WO(self) -> np.ndarray:
        """The pose of the source mesh frame O, as recordings store it."""
        return self.X_WR @ np.linalg.inv(self.model.X_OR)


@dataclasses.dataclass(frozen=True)
class TrackedObject:
    """An object as registered in a SceneGraph, for the systems that query it.

    Attributes:
      model: the ObjectModel (grip zones, cylinder).
      frame_id: the GeometryFrame of the object's frame R.
      proximity_geometry_ids: geometries with the proximity role (distances).
      render_label: the integer value of its RenderLabel (ray cones).
    """

    model: ObjectModel
    frame_id: object
    proximity_geometry_ids: tuple
    render_label: int

    @property
    def name(self) -> str:
        return self.model.name


def WorldPoses(query, frame_ids) -> np.ndarray:
    """(N, 3, 4) the poses X_WF = [R_WF | p_WF] of the frames `frame_ids`
    in a SceneGraph QueryObject `query`, in order (one call per frame, the
    least pydrake offers; the callers then work on all objects at once)."""
    return np.array(
        [query.GetPoseInWorld(f).GetAsMatrix34() for f in frame_ids], dtype=float
    ).reshape(-1, 3, 4)
