"""One hand's target object: confidences, weighted sum, integration, hysteresis."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from igrip_drake import confidence
from igrip_drake.motion_model import STATE_SIZE
from igrip_drake.systems.intent_metrics import NUM_METRICS

NO_TARGET = -1


@dataclasses.dataclass
class TargetSelectorParams:
    """Parameters of TargetSelector.

    Attributes:
      rays_saturation: ray-hit fraction that counts as full confidence.
      approach_speed_floor: speed (m/s) below which the approach rate is
        measured against this floor instead (a still hand approaches nothing).
      distance_scale: distance (m) at which the distance confidence is 1/e.
      future_distance_scale: the same for the future distance (m).
      transport_speed: speed (m/s) at which rays and distance derivative
        start to dominate (the blend's centre).
      speed_width: width of the blend (m/s).
      fast_weights, slow_weights: weights of [rays, distance derivative,
        distance, future distance] in transport and when slow or close.
      time_constant: of the confidences' exponential integration (s).
      commit_threshold, release_threshold, commit_margin, switch_margin:
        the hysteresis on the argmax (see confidence.NextTarget).
      none_confidence: pseudo-confidence of "no target" in the probabilities.
    """

    rays_saturation: float = 0.5
    approach_speed_floor: float = 0.15
    distance_scale: float = 0.06
    future_distance_scale: float = 0.06
    transport_speed: float = 0.25
    speed_width: float = 0.06
    fast_weights: list[float] = dataclasses.field(
        default_factory=lambda: [0.5, 0.3, 0.05, 0.15]
    )
    slow_weights: list[float] = dataclasses.field(
        default_factory=lambda: [0.1, 0.1, 0.5, 0.3]
    )
    time_constant: float = 0.1
    commit_threshold: float = 0.4
    release_threshold: float = 0.25
    commit_margin: float = 0.1
    switch_margin: float = 0.1
    none_confidence: float = 0.3


class TargetSelector(LeafSystem):
    """Chooses the object a hand is going for, or none.

    .. pydrake_system::

        name: TargetSelector
        input_ports:
        - intent_metrics
        - estimated_hand_state
        - hand_tracking
        output_ports:
        - target_object_index
        - target_confidence
        - object_confidences
        - target_probabilities
        - metric_confidences
        - last_intent_metrics

    Each tick: every metric becomes a confidence in [0, 1] per object
    (confidence.MetricConfidences); a velocity-dependent weighted sum of them
    (confidence.SpeedWeights) is the global confidence c_glob(h|o^j),
    integrated over time (first-order, ``time_constant``); target =
    argmax_j c_glob under hysteresis, with an explicit no-target state
    (confidence.NextTarget). While the hand is not tracked the confidences
    decay and there is no target.

    Ports:
      intent_metrics: (4, N) metrics row-major, from IntentMetrics.
      estimated_hand_state: [p_WH, v_WH, a_WH] (9).
      hand_tracking: [tracked, estimate time] (2).
      target_object_index: the target's index in the object list, -1 none.
      target_confidence: the target's integrated confidence (0 when none).
      object_confidences: integrated c_glob per object, in [0, 1] (N).
      target_probabilities: N + 1 probabilities, the last for no target.
      metric_confidences: the (4, N) per-metric confidences, row-major.
      last_intent_metrics: the (4, N) metrics of the last update, as held in
        the state (logging them costs no new ray casts).

    Args:
      num_objects: N.
      params: TargetSelectorParams.
      update_period: the tick (s).
    """

    def __init__(
        self, num_objects: int, params: TargetSelectorParams, update_period: float
    ):
        super().__init__()
        self._params = params
        self._update_period = update_period
        self._n = num_objects
        self._metrics = self.DeclareVectorInputPort(
            "intent_metrics", NUM_METRICS * num_objects
        )
        self._state_input = self.DeclareVectorInputPort(
            "estimated_hand_state", STATE_SIZE
        )
        self._tracking = self.DeclareVectorInputPort("hand_tracking", 2)
        # State: [integrated confidences (N), target (1), metric confidences
        # (4N), metrics (4N)].
        initial = np.zeros(num_objects + 1 + 2 * NUM_METRICS * num_objects)
        initial[num_objects] = NO_TARGET
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=update_period, offset_sec=0.0, update=self.DoUpdate
        )
        state_ticket = {self.discrete_state_ticket(self._state)}
        n = num_objects
        self._target = self.DeclareVectorOutputPort(
            "target_object_index",
            1,
            lambda c, o: o.SetFromVector(self._State(c)[n : n + 1]),
            prerequisites_of_calc=state_ticket,
        )
        self._target_confidence = self.DeclareVectorOutputPort(
            "target_confidence",
            1,
            self.CalcTargetConfidence,
            prerequisites_of_calc=state_ticket,
        )
        self._confidences = self.DeclareVectorOutputPort(
            "object_confidences",
            n,
            lambda c, o: o.SetFromVector(self._State(c)[:n]),
            prerequisites_of_calc=state_ticket,
        )
        self._probabilities = self.DeclareVectorOutputPort(
            "target_probabilities",
            n + 1,
            self.CalcTargetProbabilities,
            prerequisites_of_calc=state_ticket,
        )
        self._metric_confidences = self.DeclareVectorOutputPort(
            "metric_confidences",
            NUM_METRICS * n,
            lambda c, o: o.SetFromVector(self._State(c)[n + 1 : 5 * n + 1]),
            prerequisites_of_calc=state_ticket,
        )
        self._last_metrics = self.DeclareVectorOutputPort(
            "last_intent_metrics",
            NUM_METRICS * n,
            lambda c, o: o.SetFromVector(self._State(c)[5 * n + 1 :]),
            prerequisites_of_calc=state_ticket,
        )

    def get_intent_metrics_input_port(self):
        return self._metrics

    def get_estimated_hand_state_input_port(self):
        return self._state_input

    def get_hand_tracking_input_port(self):
        return self._tracking

    def get_target_object_index_output_port(self):
        return self._target

    def get_target_confidence_output_port(self):
        return self._target_confidence

    def get_object_confidences_output_port(self):
        return self._confidences

    def get_target_probabilities_output_port(self):
        return self._probabilities

    def get_metric_confidences_output_port(self):
        return self._metric_confidences

    def get_last_intent_metrics_output_port(self):
        return self._last_metrics

    def _State(self, context: Context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value()

    def DoUpdate(self, context: Context, discrete_state: DiscreteValues) -> None:
        p, n = self._params, self._n
        s = self._State(context)
        smoothed, target = s[:n].copy(), int(s[n])
        alpha = 1.0 - np.exp(-self._update_period / p.time_constant)
        if self._tracking.Eval(context)[0] < 0.5:
            per_metric = np.zeros((NUM_METRICS, n))
            metrics = np.zeros((NUM_METRICS, n))
            metrics[2:] = np.inf
            smoothed *= 1.0 - alpha
            target = NO_TARGET
        else:
            speed = float(np.linalg.norm(self._state_input.Eval(context)[3:6]))
            metrics = self._metrics.Eval(context).reshape(NUM_METRICS, n)
            per_metric = confidence.MetricConfidences(
                metrics,
                speed,
                rays_saturation=p.rays_saturation,
                approach_speed_floor=p.approach_speed_floor,
                distance_scale=p.distance_scale,
                future_distance_scale=p.future_distance_scale,
            )
            weights = confidence.SpeedWeights(
                speed,
                transport_speed=p.transport_speed,
                speed_width=p.speed_width,
                fast_weights=np.array(p.fast_weights),
                slow_weights=np.array(p.slow_weights),
            )
            smoothed += alpha * (weights @ per_metric - smoothed)
            target = confidence.NextTarget(
                target,
                smoothed,
                commit_threshold=p.commit_threshold,
                release_threshold=p.release_threshold,
                commit_margin=p.commit_margin,
                switch_margin=p.switch_margin,
            )
        discrete_state.set_value(
            self._state,
            np.concatenate([smoothed, [target], per_metric.ravel(), metrics.ravel()]),
        )

    def CalcTargetConfidence(self, context: Context, output: BasicVector) -> None:
        s = self._State(context)
        target = int(s[self._n])
        output.SetFromVector([s[target] if target != NO_TARGET else 0.0])

    def CalcTargetProbabilities(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(
            confidence.TargetProbabilities(
                self._State(context)[: self._n], self._params.none_confidence
            )
        )
