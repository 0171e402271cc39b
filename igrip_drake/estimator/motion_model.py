"""The hand's motion model: constant acceleration driven by white-noise jerk.

State x = [p_WH (3), v_WH (3), a_WH (3)] in W (m, m/s, m/s²). Plain numpy,
used by HandStateEstimator (filtering) and TrajectoryPredictor (prediction).
"""

from __future__ import annotations

import numpy as np
from filterpy.common import Q_continuous_white_noise

from igrip_drake.estimator.wires import STATE_SIZE, HandState

H_POSITION = np.eye(3, STATE_SIZE)
"""Measurement matrix: the camera sees the hand's position only."""


def TransitionMatrix(dt: float) -> np.ndarray:
    """F(dt) of the constant-acceleration model (9×9)."""
    # np.kron(block, I3), written out: it runs several times per hand and tick.
    F = np.eye(STATE_SIZE)
    i = np.arange(3)
    F[i, i + 3] = F[i + 3, i + 6] = dt
    F[i, i + 6] = 0.5 * dt * dt
    return F


def ProcessNoise(dt: float, jerk_psd: float) -> np.ndarray:
    """Q(dt) for white-noise jerk of spectral density `jerk_psd` (m²/s⁵),
    laid out as the state [p (3), v (3), a (3)]."""
    return Q_continuous_white_noise(
        dim=3, dt=dt, spectral_density=jerk_psd, block_size=3, order_by_dim=False
    )


def ExtrapolateMotion(
    x: np.ndarray, times: np.ndarray, acceleration_decay: float
) -> tuple[np.ndarray, np.ndarray]:
    """Propagates the state to future `times` (s, ≥ 0, increasing).

    The acceleration decays exponentially with time constant
    `acceleration_decay` (s): a constant-acceleration extrapolation of a
    decelerating hand would turn it around, which hands reaching for an
    object do not do. For the same reason each point stops where its velocity
    would turn against the current velocity.

    Returns:
      (p, v): arrays (len(times), 3), the future positions and velocities.
    """
    state = HandState(x)
    p0, v0, a0 = state.position, state.velocity, state.acceleration
    tau = acceleration_decay
    t = np.asarray(times, dtype=float)[:, None]
    decay = np.exp(-t / tau)
    v = v0 + a0 * tau * (1.0 - decay)
    p = p0 + v0 * t + a0 * tau * (t - tau * (1.0 - decay))
    # Stop at the first time the velocity turns against the initial one.
    turned = (v @ v0) <= 0.0
    if np.dot(v0, v0) > 0.0 and turned.any():
        t_stop = _StopTime(v0, a0, tau, float(t[-1, 0]))
        p_stop = (
            p0 + v0 * t_stop + a0 * tau * (t_stop - tau * (1.0 - np.exp(-t_stop / tau)))
        )
        p[turned] = p_stop
        v[turned] = 0.0
    return p, v


def _StopTime(v0: np.ndarray, a0: np.ndarray, tau: float, t_max: float) -> float:
    """The time at which v(t)·v0 = 0 (closed form), at most t_max."""
    speed0 = float(v0 @ v0)
    along = float(a0 @ v0) * tau  # v(t)·v0 = speed0 + along·(1 − e^{−t/τ})
    ratio = -speed0 / along  # 1 − e^{−t/τ} at the stop; along < 0 here
    if ratio >= 1.0:
        return t_max
    return min(t_max, -tau * np.log(1.0 - ratio))
