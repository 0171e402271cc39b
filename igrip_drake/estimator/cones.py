"""Geometry of a cone of rays cast as a small camera (plain numpy).

A cone of rays from a point along a direction is exactly a pinhole camera at
that point looking along the direction, whose field of view is the cone's
aperture; each pixel inside the inscribed circle is one ray. Drake's camera
frame C has +z along the optical axis, +x right and +y down in the image.
"""

from __future__ import annotations

import numpy as np


def ConeCameraRotation(direction_W: np.ndarray) -> np.ndarray:
    """R_WC (3×3) of a camera looking along `direction_W` (need not be unit).

    The roll is fixed, not random: the image's +y points as close to world
    −z (down) as possible, falling back to world −y for vertical directions,
    so the same motion always casts the same rays.

    Raises:
      ValueError: `direction_W` is zero or not finite (no axis to look along).
    """
    d = np.asarray(direction_W, dtype=float)
    norm = np.linalg.norm(d)
    if not 1e-100 <= norm < np.inf:
        # The squared norm of a tiny direction loses its digits or underflows
        # to 0: scale it first.
        largest = np.max(np.abs(d))
        if not 0 < largest < np.inf:
            raise ValueError(f"a cone needs a finite non-zero direction, got {d}")
        d = d / largest
        norm = np.linalg.norm(d)
    zx, zy, zz = d / norm
    if abs(zz) > 0.99:
        down = (0.0, -1.0, 0.0)
    else:
        down = (0.0, 0.0, -1.0)
    along = down[1] * zy + down[2] * zz
    y = np.array([-along * zx, down[1] - along * zy, down[2] - along * zz])
    yx, yy, yz = y / np.sqrt(y @ y)
    # x = y × z (written out: np.cross costs more than the rest together).
    return np.array(
        [
            [yy * zz - yz * zy, yx, zx],
            [yz * zx - yx * zz, yy, zy],
            [yx * zy - yy * zx, yz, zz],
        ]
    )


def ConeMask(width: int, height: int) -> np.ndarray:
    """(height, width) bool: the pixels whose centres lie in the inscribed
    circle of the image, i.e. the rays of the cone."""
    v, u = np.mgrid[0:height, 0:width]
    cu, cv = (width - 1) / 2.0, (height - 1) / 2.0
    radius = min(width, height) / 2.0
    return (u - cu) ** 2 + (v - cv) ** 2 <= radius**2


def PixelRays_C(width: int, height: int, fov_y: float) -> np.ndarray:
    """(height, width, 3) un-normalised ray directions in C with unit z, so
    that a depth image d gives the impact points d[..., None] * rays."""
    focal = (height / 2.0) / np.tan(fov_y / 2.0)
    v, u = np.mgrid[0:height, 0:width]
    # Drake's CameraInfo puts the principal point at (w/2 − 0.5, h/2 − 0.5)
    # and its VTK renderer samples pixel u at window coordinate u + 0.5: the
    # rendered ray of pixel u is (u + 1 − w/2)/f (measured against exact
    # ray casts: tests/inputs/test_exact_rays.py).
    x = (u + 1.0 - width / 2.0) / focal
    y = (v + 1.0 - height / 2.0) / focal
    return np.stack([x, y, np.ones_like(x)], axis=-1)
