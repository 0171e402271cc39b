"""From metrics to confidences: the math of TargetSelector (plain numpy)."""

from __future__ import annotations

import numpy as np


def MetricConfidences(
    metrics: np.ndarray,
    speed: float,
    *,
    rays_saturation: float,
    approach_speed_floor: float,
    distance_scale: float,
    future_distance_scale: float,
) -> np.ndarray:
    """Maps the (4, N) metrics to (4, N) confidences in [0, 1].

    - rays: the hit fraction, saturating at `rays_saturation` (a cone that
      puts that share of its rays on an object is as sure as it gets);
    - distance derivative: the approach rate −ḋ relative to the hand's speed
      (1 when heading straight at the object's centre), clipped to [0, 1];
      the speed floor keeps a hand at rest from pointing anywhere;
    - distance and future distance: exp(−d / scale), 1 at contact.
    """
    rays, ddot, distance, future = metrics
    out = np.empty_like(metrics, dtype=float)
    out[0] = np.clip(rays / rays_saturation, 0.0, 1.0)
    out[1] = np.clip(-ddot / max(speed, approach_speed_floor), 0.0, 1.0)
    out[2] = np.exp(-np.maximum(distance, 0.0) / distance_scale)
    out[3] = np.exp(-np.maximum(future, 0.0) / future_distance_scale)
    return out


def SpeedWeights(
    speed: float,
    *,
    transport_speed: float,
    speed_width: float,
    fast_weights: np.ndarray,
    slow_weights: np.ndarray,
) -> np.ndarray:
    """The velocity-dependent weights of the four metrics, summing to 1.

    A smooth blend (logistic in speed, centred on `transport_speed` with
    width `speed_width`) from `slow_weights` (close, slow: distances) to
    `fast_weights` (transport: rays and distance derivative), instead of a
    hard switch that would make the confidences jump.
    """
    fast = 1.0 / (1.0 + np.exp(-(speed - transport_speed) / speed_width))
    weights = fast * np.asarray(fast_weights) + (1.0 - fast) * np.asarray(slow_weights)
    return weights / weights.sum()


def TargetProbabilities(confidences: np.ndarray, none_confidence: float) -> np.ndarray:
    """(N + 1) probabilities: the objects' confidences and, last, "no target",
    whose pseudo-confidence is `none_confidence`; they sum to 1."""
    scores = np.append(np.clip(confidences, 0.0, None), none_confidence)
    return scores / scores.sum()


def NextTarget(
    current: int,
    confidences: np.ndarray,
    *,
    commit_threshold: float,
    release_threshold: float,
    commit_margin: float,
    switch_margin: float,
) -> int:
    """Hysteresis on the argmax: the target index, or -1 for no target.

    No target → commit to the best object once its confidence reaches
    `commit_threshold` with `commit_margin` over the runner-up. A target is
    released below `release_threshold`, and replaced only by an object ahead
    of it by `switch_margin`.
    """
    if len(confidences) == 0:
        return -1
    order = np.argsort(confidences)[::-1]
    best = int(order[0])
    runner_up = confidences[order[1]] if len(order) > 1 else 0.0
    if current < 0:
        convincing = confidences[best] >= commit_threshold
        clear = confidences[best] - runner_up >= commit_margin
        return best if convincing and clear else -1
    if confidences[current] < release_threshold:
        return -1
    if best != current and confidences[best] >= confidences[current] + switch_margin:
        return best
    return current
