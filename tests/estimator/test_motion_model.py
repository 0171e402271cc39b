import numpy as np
import pytest
from numpy.testing import assert_allclose

from igrip_drake.estimator.motion_model import (
    H_POSITION,
    ExtrapolateMotion,
    ProcessNoise,
    TransitionMatrix,
)
from igrip_drake.estimator.wires import STATE_SIZE


def ClosedFormProcessNoise(dt: float, jerk_psd: float) -> np.ndarray:
    """Q(dt) of white-noise jerk written out (the integral over one step of
    F(s)·G·Gᵀ·F(s)ᵀ·q, G = [0, 0, 1]ᵀ per axis), as the project computed it
    before it used filterpy's, on [p (3), v (3), a (3)]."""
    dt2, dt3 = dt * dt, dt * dt * dt
    block = np.array(
        [
            [dt3 * dt2 / 20.0, dt2 * dt2 / 8.0, dt3 / 6.0],
            [dt2 * dt2 / 8.0, dt3 / 3.0, dt2 / 2.0],
            [dt3 / 6.0, dt2 / 2.0, dt],
        ]
    )
    return jerk_psd * np.kron(block, np.eye(3))


@pytest.mark.parametrize("dt", [1 / 30, 0.001, 0.2, 2 / 30])
def test_process_noise_is_white_noise_jerk_on_the_state_layout(dt):
    Q = ProcessNoise(dt, 30.0)
    assert Q.shape == (STATE_SIZE, STATE_SIZE)
    assert_allclose(Q, ClosedFormProcessNoise(dt, 30.0), rtol=1e-14, atol=0.0)
    # p_x and p_y are independent: the layout is per derivative, not per axis.
    assert Q[0, 1] == 0.0 and Q[0, 3] > 0.0


def test_transition_matrix_integrates_constant_acceleration():
    x = np.array([0.1, 0.2, 0.3, 1.0, 0.0, -1.0, 2.0, 0.0, 0.0])
    dt = 0.1
    x1 = TransitionMatrix(dt) @ x
    assert_allclose(x1[:3], [0.1 + 0.1 + 0.01, 0.2, 0.3 - 0.1])
    assert_allclose(x1[3:6], [1.2, 0.0, -1.0])
    assert_allclose(H_POSITION @ x, x[:3])


def test_extrapolation_stops_where_the_hand_would_turn_back():
    # Decelerating hard: without the stop, the hand would come back.
    x = np.array([0, 0, 0, 1.0, 0, 0, -20.0, 0, 0])
    p, v = ExtrapolateMotion(x, np.linspace(0.05, 0.4, 8), acceleration_decay=1.0)
    assert np.all(np.diff(p[:, 0]) >= -1e-12)
    assert_allclose(v[-1], 0.0)
    assert 0.0 < p[-1, 0] < 0.1


def test_transition_matrix_is_the_kronecker_product_of_the_1d_block():
    for dt in (0.0, 1 / 30, 0.123, 2.0):
        block = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        np.testing.assert_array_equal(TransitionMatrix(dt), np.kron(block, np.eye(3)))
