import numpy as np
import pytest
from numpy.testing import assert_allclose

from igrip_drake.estimator.cones import (
    ConeCameraRotation,
    ConeCameraRotations,
    ConeMask,
    PixelRays_C,
)


@pytest.mark.parametrize(
    "direction", [[1, 0, 0], [0.3, 0.5, -0.2], [0, 0, 1], [0.01, 0, -1], [-1, 2, 3]]
)
def test_camera_rotation_looks_along_the_direction(direction):
    R = ConeCameraRotation(np.array(direction, float))
    assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert_allclose(np.linalg.det(R), 1.0)
    assert_allclose(R[:, 2], np.array(direction) / np.linalg.norm(direction))


def test_camera_roll_is_fixed_image_down_is_world_down():
    R = ConeCameraRotation(np.array([0.0, 1.0, 0.0]))
    assert_allclose(R[:, 1], [0, 0, -1], atol=1e-12)  # image +y = world down
    assert_allclose(R, ConeCameraRotation(np.array([0.0, 2.0, 0.0])))


def test_cone_mask_and_rays():
    mask = ConeMask(16, 16)
    assert mask.sum() == pytest.approx(np.pi * 8**2, rel=0.1)
    assert not mask[0, 0] and mask[8, 8]
    rays = PixelRays_C(16, 16, np.radians(40))
    assert_allclose(rays[..., 2], 1.0)
    angles = np.degrees(np.arctan(np.hypot(rays[..., 0], rays[..., 1])))[mask]
    assert angles.max() < 20.0 + 2.5  # within the half-aperture (+ a pixel)


def test_rotations_of_a_batch_are_each_directions_camera():
    directions = np.array(
        [[1, 0, 0], [0.3, 0.5, -0.2], [0, 0, 1], [0.01, 0, -1], [1e-230, 0, 3e-230]]
    )
    R = ConeCameraRotations(directions)
    assert R.shape == (5, 3, 3)
    for d, R_k in zip(directions, R, strict=True):
        assert_allclose(R_k.T @ R_k, np.eye(3), atol=1e-12)
        assert_allclose(np.linalg.det(R_k), 1.0)
        unit = d / np.max(np.abs(d))
        assert_allclose(R_k[:, 2], unit / np.linalg.norm(unit), atol=1e-12)
        # The fixed roll: image +y as close to world down as the axis allows
        # (world −y for a near-vertical axis).
        down = [0, -1, 0] if abs(R_k[2, 2]) > 0.99 else [0, 0, -1]
        expected = down - (R_k[:, 2] @ down) * R_k[:, 2]
        assert_allclose(R_k[:, 1], expected / np.linalg.norm(expected), atol=1e-12)
    assert ConeCameraRotations(np.zeros((0, 3))).shape == (0, 3, 3)
