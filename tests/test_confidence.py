import numpy as np
from numpy.testing import assert_allclose

from igrip_drake import confidence

HYSTERESIS = dict(
    commit_threshold=0.4, release_threshold=0.25, commit_margin=0.1, switch_margin=0.1
)


def test_metric_confidences_ranges():
    metrics = np.array(
        [[0.0, 0.25, 0.9], [0.2, -0.1, -0.6], [0.0, 0.06, 1.0], [-0.01, 0.06, 2.0]]
    )
    c = confidence.MetricConfidences(
        metrics,
        0.5,
        rays_saturation=0.5,
        approach_speed_floor=0.1,
        distance_scale=0.06,
        future_distance_scale=0.06,
    )
    assert_allclose(c[0], [0.0, 0.5, 1.0])
    assert_allclose(c[1], [0.0, 0.2, 1.0])
    assert_allclose(c[2], [1.0, np.exp(-1), np.exp(-1 / 0.06)])
    assert_allclose(c[3, :2], [1.0, np.exp(-1)])


def test_speed_weights_blend_from_slow_to_fast():
    fast, slow = np.array([0.5, 0.5, 0, 0]), np.array([0, 0, 0.5, 0.5])
    kw = dict(transport_speed=0.25, speed_width=0.05, fast_weights=fast)
    assert_allclose(
        confidence.SpeedWeights(2.0, slow_weights=slow, **kw), fast, atol=1e-12
    )
    assert_allclose(
        confidence.SpeedWeights(0.0, slow_weights=slow, **kw), slow, atol=1e-2
    )
    middle = confidence.SpeedWeights(0.25, slow_weights=slow, **kw)
    assert_allclose(middle, [0.25] * 4)


def test_probabilities_sum_to_one():
    p = confidence.TargetProbabilities(np.array([0.2, 0.6]), 0.2)
    assert_allclose(p, [0.2, 0.6, 0.2])


def test_next_target_hysteresis():
    nt = confidence.NextTarget
    assert nt(-1, np.array([0.3, 0.2]), **HYSTERESIS) == -1  # not convincing
    assert nt(-1, np.array([0.5, 0.45]), **HYSTERESIS) == -1  # not clear
    assert nt(-1, np.array([0.5, 0.3]), **HYSTERESIS) == 0
    assert nt(0, np.array([0.5, 0.55]), **HYSTERESIS) == 0  # small lead
    assert nt(0, np.array([0.5, 0.65]), **HYSTERESIS) == 1  # clear lead
    assert nt(0, np.array([0.2, 0.1]), **HYSTERESIS) == -1  # released
    assert nt(-1, np.array([]), **HYSTERESIS) == -1
