import numpy as np
from numpy.testing import assert_allclose

from igrip_drake.estimator import confidence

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
        approach_sharpness=1.0,
        distance_scale=0.06,
        future_distance_scale=0.06,
    )
    assert_allclose(c[0], [0.0, 0.5, 1.0])
    assert_allclose(c[1], [0.0, 0.2, 1.0])
    assert_allclose(c[2], [1.0, np.exp(-1), np.exp(-1 / 0.06)])
    assert_allclose(c[3, :2], [1.0, np.exp(-1)])


def test_speed_weights_blend_from_slow_to_fast():
    fast, slow = np.array([0.5, 0.5, 0, 0]), np.array([0, 0, 0.5, 0.5])
    kw = dict(
        transport_speed=0.25,
        speed_width=0.05,
        close_distance=0.08,
        close_width=0.01,
        fast_weights=fast,
        slow_weights=slow,
    )
    far = 1.0
    assert_allclose(confidence.SpeedWeights(2.0, far, **kw), fast, atol=1e-12)
    assert_allclose(confidence.SpeedWeights(0.0, far, **kw), slow, atol=1e-2)
    assert_allclose(confidence.SpeedWeights(0.25, far, **kw), [0.25] * 4)
    # Close to an object the distances dominate even when fast.
    assert_allclose(confidence.SpeedWeights(2.0, 0.02, **kw), slow, atol=1e-2)
    # No object known (infinite distance): speed alone decides.
    assert_allclose(confidence.SpeedWeights(2.0, np.inf, **kw), fast, atol=1e-12)


def test_approach_sharpness_separates_headings():
    c = confidence.MetricConfidences(
        np.array([[0.0, 0.0], [-np.cos(0.3), -np.cos(0.7)], [1, 1], [1, 1]]),
        1.0,
        rays_saturation=0.5,
        approach_speed_floor=0.1,
        approach_sharpness=4.0,
        distance_scale=0.06,
        future_distance_scale=0.06,
    )
    assert_allclose(c[1], [np.cos(0.3) ** 4, np.cos(0.7) ** 4])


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


def test_commit_share_needs_dominance():
    kw = dict(HYSTERESIS, commit_share=0.5)
    # 0.5 of 0.5 + 0.35 + 0.3 = 43 %: convincing and clear, but not dominant.
    assert confidence.NextTarget(-1, np.array([0.5, 0.35, 0.3]), **kw) == -1
    assert confidence.NextTarget(-1, np.array([0.5, 0.3, 0.1]), **kw) == 0


def test_averaged_velocity_keeps_noise_out_of_the_transport_weights():
    params = confidence.TargetSelectorParams(speed_time_constant=0.2)
    state = confidence.SelectorState.Initial(2)
    metrics = np.array([[0.0, 0.0], [-0.3, 0.3], [0.3, 0.3], [0.3, 0.3]])
    rng = np.random.default_rng(0)
    for _ in range(30):  # zero-mean velocity noise of 0.3 m/s
        state, _ = confidence.SelectorStep(
            params, 1 / 30, state, metrics, rng.normal(0, 0.3, 3), True
        )
    assert np.linalg.norm(state.velocity) < 0.2
    assert state.target == -1
    for _ in range(30):  # a real movement toward object 0
        state, _ = confidence.SelectorStep(
            params, 1 / 30, state, metrics, np.array([0.6, 0.0, 0.0]), True
        )
    assert np.linalg.norm(state.velocity) > 0.5


def test_next_target_needs_an_approach_to_commit_or_switch():
    nt = confidence.NextTarget
    confidences = np.array([0.5, 0.2])
    assert nt(-1, confidences, **HYSTERESIS, approached=np.array([False, True])) == -1
    assert nt(-1, confidences, **HYSTERESIS, approached=np.array([True, False])) == 0
    switch = np.array([0.3, 0.6])
    assert nt(0, switch, **HYSTERESIS, approached=np.array([True, False])) == 0
    assert nt(0, switch, **HYSTERESIS, approached=np.array([False, True])) == 1
