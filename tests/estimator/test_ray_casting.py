"""The ray backends' broad phase: segments against bounding cylinders."""

from types import SimpleNamespace

import numpy as np

from igrip_drake.estimator.ray_casting import (
    BoundingCylinders,
    CylinderSpheres,
    SegmentsMeetCylinders,
)


def Inside(points, cylinder):
    r, z_low, z_high = cylinder
    return (np.hypot(points[..., 0], points[..., 1]) <= r) & (
        (points[..., 2] >= z_low) & (points[..., 2] <= z_high)
    )


def test_segments_meet_a_cylinder_exactly_where_sampled_points_fall_inside():
    rng = np.random.default_rng(3)
    P, n = 40, 50
    cylinders = np.column_stack(
        [
            rng.uniform(0.02, 0.08, P),
            rng.uniform(-0.1, -0.02, P),
            rng.uniform(0.02, 0.1, P),
        ]
    )
    p_RC = rng.uniform(-0.2, 0.2, (P, 3))
    rays_R = rng.normal(size=(P, 3, n))
    rays_R /= np.linalg.norm(rays_R, axis=1, keepdims=True)
    t = np.linspace(0.005, 0.5, 4001)
    points = (
        p_RC[:, None, None, :]
        + t[None, None, :, None] * rays_R.transpose(0, 2, 1)[:, :, None, :]
    )
    sampled = np.stack([Inside(points[p], cylinders[p]).any(axis=1) for p in range(P)])
    meets = SegmentsMeetCylinders(p_RC, rays_R, cylinders, (0.005, 0.5))
    assert sampled.sum() > 50 and (~sampled).sum() > 50
    assert np.all(meets[sampled])  # conservative: never drops a segment that enters
    assert np.mean(meets == sampled) > 0.995  # and tight: grazing rays aside


def test_degenerate_directions_are_kept_when_they_may_meet():
    cylinder = np.array([[0.05, -0.1, 0.1]])
    # Along the axis (inside, then outside the radius) and across it in the
    # plane of an end (inside, then outside the slab).
    cases = [
        ([0.01, 0.0, -0.3], [0.0, 0.0, 1.0], True),
        ([0.2, 0.0, -0.3], [0.0, 0.0, 1.0], False),
        ([-0.3, 0.0, 0.05], [1.0, 0.0, 0.0], True),
        ([-0.3, 0.0, 0.2], [1.0, 0.0, 0.0], False),
        ([-0.3, 0.0, 0.05], [-1.0, 0.0, 0.0], False),  # pointing away
    ]
    for origin, direction, expected in cases:
        meets = SegmentsMeetCylinders(
            np.array([origin]),
            np.array(direction, dtype=float).reshape(1, 3, 1),
            cylinder,
            (0.0, 0.5),
        )
        assert bool(meets[0, 0]) == expected, (origin, direction)


def test_cylinder_spheres_hold_the_cylinder():
    cylinders = np.array([[0.03, -0.1, 0.12], [0.05, -0.02, 0.03]])
    owners, z_R, radii = CylinderSpheres(cylinders)
    assert list(np.bincount(owners)) == [4, 1]
    rng = np.random.default_rng(0)
    for j, (r, z_low, z_high) in enumerate(cylinders):
        angle, rho = rng.uniform(0, 2 * np.pi, 500), r * np.sqrt(rng.uniform(size=500))
        z = rng.uniform(z_low, z_high, 500)
        points = np.column_stack([rho * np.cos(angle), rho * np.sin(angle), z])
        mine = owners == j
        centres = np.column_stack([np.zeros((mine.sum(), 2)), z_R[mine]])
        distance = np.linalg.norm(points[:, None, :] - centres[None], axis=2)
        assert np.all((distance <= radii[mine] + 1e-12).any(axis=1))


def test_bounding_cylinders_hold_the_visual_and_the_ray_mesh():
    def Tracked(ray_cylinder):
        model = SimpleNamespace(
            radius=0.05, z_min_R=-0.1, z_max_R=0.1, ray_cylinder=ray_cylinder
        )
        return SimpleNamespace(model=model)

    cylinders = BoundingCylinders(
        [Tracked(None), Tracked((0.051, -0.09, 0.1)), Tracked((0.04, -0.11, 0.12))]
    )
    np.testing.assert_array_equal(
        cylinders, [[0.05, -0.1, 0.1], [0.051, -0.1, 0.1], [0.05, -0.11, 0.12]]
    )
