"""Kinematics of the simulated hand: smooth moves and their sum.

A hand's path is its initial point plus a list of displacements (`Move`: a
bowed minimum-jerk-like transport; `Stroke`: a burst of in-place strokes),
each active over its own time interval and complete afterwards.
`EvaluatePath` sums them at the capture times. Geometry helpers (the bow
directions, the distance to an object's bounding cylinder) live here too.
Plain numpy and scipy.special (the beta functions of the speed profile).
"""

import dataclasses

import numpy as np
from scipy.special import beta as beta_function
from scipy.special import betainc

from igrip_drake.estimator.objects import PlacedObject

_SIGMA_GRID = np.linspace(0.0, 1.0, 257)
"""Path-parameter samples of a Move's arc-length table (numerical only)."""


@dataclasses.dataclass
class Move:
    """A smooth displacement of a hand: from 0 to `delta` over [t0, t0 + T].

    The path is P(s) = delta s + bow 4 s (1 - s), s in [0, 1] (a parabola
    through both ends, bulging by `bow` at its middle). The speed along the
    path follows the beta profile v ~ tau^a (1 - tau)^b (minimum jerk for
    a = b = 2): the travelled arc-length fraction is the regularised
    incomplete beta function I_tau(a + 1, b + 1).
    """

    t0: float
    T: float
    delta: np.ndarray
    bow: np.ndarray
    a: float = 2.0
    b: float = 2.0

    def __post_init__(self):
        s = _SIGMA_GRID
        tangent = self.delta + np.outer(4.0 * (1.0 - 2.0 * s), self.bow)
        speed = np.linalg.norm(tangent, axis=1)
        arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]))])
        arc *= s[1] - s[0]
        self.length = float(arc[-1])
        self._arc_fraction = arc / self.length if self.length > 0 else s

    @property
    def t1(self) -> float:
        return self.t0 + self.T

    def Displacement(self, t: np.ndarray) -> np.ndarray:
        tau = np.clip((t - self.t0) / self.T, 0.0, 1.0)
        fraction = betainc(self.a + 1.0, self.b + 1.0, tau)
        s = np.interp(fraction, self._arc_fraction, _SIGMA_GRID)
        return np.outer(s, self.delta) + np.outer(4.0 * s * (1.0 - s), self.bow)


class Stroke:
    """A burst of in-place strokes about the hand's position: zero net
    displacement, over [t0, t0 + T].

    Displacement(t) = w(t) sum_k A_k sin(2 pi f_k (t - t0) + phi_k) per axis,
    with w a smooth fade in and out (so position and speed are continuous).
    """

    def __init__(
        self,
        t0: float,
        T: float,
        amplitudes: np.ndarray,
        frequencies: np.ndarray,
        phases: np.ndarray,
        fade: float,
    ):
        self.t0, self.T = t0, T
        self.amplitudes = amplitudes  # (K, 3)
        self.frequencies = frequencies  # (K, 3)
        self.phases = phases  # (K, 3)
        self.fade = min(fade, 0.5 * T)
        self.delta = np.zeros(3)

    @property
    def t1(self) -> float:
        return self.t0 + self.T

    def Displacement(self, t: np.ndarray) -> np.ndarray:
        u = np.asarray(t, dtype=float)[:, None, None] - self.t0
        waves = self.amplitudes * np.sin(
            2.0 * np.pi * self.frequencies * u + self.phases
        )
        r = np.clip(np.minimum(u[:, 0, 0], self.T - u[:, 0, 0]) / self.fade, 0, 1)
        fade = r * r * r * (10.0 - 15.0 * r + 6.0 * r * r)  # smootherstep
        return fade[:, None] * waves.sum(axis=1)


def PeakSpeedFactor(a: float, b: float) -> float:
    """max over tau of the beta profile, normalised to unit distance and time."""
    f = a / (a + b)
    return float(f**a * (1.0 - f) ** b / beta_function(a + 1.0, b + 1.0))


def EvaluatePath(p_initial: np.ndarray, moves: list[Move], t: np.ndarray):
    """p_WH at the sorted times t: the initial point plus all displacements."""
    p = np.tile(p_initial, (len(t), 1))
    steps = np.zeros((len(t) + 1, 3))
    for move in moves:
        i0 = np.searchsorted(t, move.t0, side="left")
        i1 = np.searchsorted(t, move.t1, side="left")
        if i1 > i0:
            p[i0:i1] += move.Displacement(t[i0:i1])
        steps[i1] += move.delta
    return p + np.cumsum(steps, axis=0)[:-1]


def HorizontalNormal(delta: np.ndarray) -> np.ndarray:
    """Unit horizontal vector to the left of the horizontal part of delta."""
    n = np.array([-delta[1], delta[0], 0.0])
    norm = np.linalg.norm(n)
    return n / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])


def VerticalBow(
    delta: np.ndarray, lift: float, rise_early: bool, rise_share: float
) -> float:
    """The vertical bow of a reach: a natural lift above the straight line.

    Reaching for a higher point from above (a pinch at a cap), the hand also
    rises early by `rise_share` of the height gained and comes down onto it:
    for 1/4, delta_z s + (delta_z / 4) 4 s (1 - s) is delta_z (1 - (1 - s)^2).
    """
    return lift + (rise_share * max(float(delta[2]), 0.0) if rise_early else 0.0)


def CylinderDistance(points: np.ndarray, placed: PlacedObject) -> np.ndarray:
    """Distance (m) of W points to an object's bounding cylinder (0 inside)."""
    X_WR = np.asarray(placed.X_WR)
    p_R = (np.atleast_2d(points) - X_WR[:3, 3]) @ X_WR[:3, :3]
    model = placed.model
    radial = np.maximum(np.hypot(p_R[:, 0], p_R[:, 1]) - model.radius, 0.0)
    axial = np.maximum(
        np.maximum(model.z_min_R - p_R[:, 2], p_R[:, 2] - model.z_max_R), 0.0
    )
    return np.hypot(radial, axial)
