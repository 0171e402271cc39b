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
    largest = np.max(np.abs(d))
    if not 0 < largest < np.inf:
        raise ValueError(f"a cone needs a finite non-zero direction, got {d}")
    return ConeCameraRotations(d[None, :])[0]


def ConeCameraRotations(directions_W: np.ndarray) -> np.ndarray:
    """(K, 3, 3) R_WC of K cameras, each looking along its row of
    `directions_W` (K, 3), with ConeCameraRotation's fixed roll. The rows
    must be finite and non-zero (not checked: the caller casts only along
    velocities it has found fast enough)."""
    d = np.asarray(directions_W, dtype=float).reshape(-1, 3)
    # Scaled by the largest component first, so that a tiny direction's
    # squared norm neither loses its digits nor underflows to 0.
    d = d / np.abs(d).max(axis=1, keepdims=True)
    R = np.empty((len(d), 3, 3))
    z = R[:, :, 2]
    np.divide(d, np.sqrt(np.einsum("ki,ki->k", d, d))[:, None], out=z)
    # Image down (+y): world −z off the axis, or world −y for a vertical
    # axis (down·z is −z_z or −z_y).
    vertical = np.abs(z[:, 2]) > 0.99
    y = R[:, :, 1]
    np.multiply(z, np.where(vertical, z[:, 1], z[:, 2])[:, None], out=y)
    y[vertical, 1] -= 1.0
    y[~vertical, 2] -= 1.0
    y /= np.sqrt(np.einsum("ki,ki->k", y, y))[:, None]
    # x = y × z (written out: np.cross costs more than the rest together).
    yx, yy, yz = y.T
    zx, zy, zz = z.T
    R[:, 0, 0] = yy * zz - yz * zy
    R[:, 1, 0] = yz * zx - yx * zz
    R[:, 2, 0] = yx * zy - yy * zx
    return R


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
