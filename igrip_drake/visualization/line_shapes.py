"""Wire-frame shapes as Meshcat line segments: (3, n) starts and ends."""

import numpy as np
from pydrake.geometry import Rgba


def Mix(a: Rgba, b: Rgba, f: float) -> Rgba:
    """The colour a fraction `f` of the way from `a` to `b`."""
    return Rgba(*((1 - f) * np.array(a.rgba) + f * np.array(b.rgba)))


def Circle(segments: int, radius: float = 1.0, z: float = 0.0):
    """(3, n) starts and ends of a circle's segments in the plane z."""
    angles = np.linspace(0.0, 2 * np.pi, segments + 1)
    points = np.stack(
        [radius * np.cos(angles), radius * np.sin(angles), np.full_like(angles, z)]
    )
    return points[:, :-1], points[:, 1:]


def WireCylinder(segments: int = 40, verticals: int = 8):
    """A cylinder of radius 1 and height 1 about z, centred: two circles and
    vertical lines."""
    bottom, top = Circle(segments, z=-0.5), Circle(segments, z=0.5)
    angles = np.linspace(0.0, 2 * np.pi, verticals, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles)])
    v_start = np.vstack([ring, np.full(verticals, -0.5)])
    v_end = np.vstack([ring, np.full(verticals, 0.5)])
    start = np.hstack([bottom[0], top[0], v_start])
    end = np.hstack([bottom[1], top[1], v_end])
    return start, end


def ConeRays(aperture: float, length: float, rim_rays: int):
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


def WireBox(width: float, height: float):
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
