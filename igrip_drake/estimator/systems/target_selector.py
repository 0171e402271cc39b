"""One hand's target object: confidences, weighted sum, integration, hysteresis."""

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from igrip_drake.estimator import confidence
from igrip_drake.estimator.confidence import NO_TARGET, TargetSelectorParams
from igrip_drake.estimator.motion_model import STATE_SIZE
from igrip_drake.estimator.systems.intent_metrics import NUM_METRICS

__all__ = ["NO_TARGET", "TargetSelector", "TargetSelectorParams"]


class TargetSelector(LeafSystem):
    """Chooses the object a hand is going for, or none.

    .. pydrake_system::

        name: TargetSelector
        input_ports:
        - intent_metrics
        - estimated_hand_state
        - hand_tracking
        - hand_state_covariance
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
      hand_state_covariance: the estimate's 9×9 covariance, row-major (81).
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
        self._covariance = self.DeclareVectorInputPort(
            "hand_state_covariance", STATE_SIZE * STATE_SIZE
        )
        # State: [integrated confidences (N), target (1), averaged velocity
        # (3), metric confidences (4N), metrics (4N)].
        initial = np.zeros(num_objects + 4 + 2 * NUM_METRICS * num_objects)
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
            lambda c, o: o.SetFromVector(self._State(c)[n + 4 : 5 * n + 4]),
            prerequisites_of_calc=state_ticket,
        )
        self._last_metrics = self.DeclareVectorOutputPort(
            "last_intent_metrics",
            NUM_METRICS * n,
            lambda c, o: o.SetFromVector(self._State(c)[5 * n + 4 :]),
            prerequisites_of_calc=state_ticket,
        )

    def get_intent_metrics_input_port(self):
        return self._metrics

    def get_estimated_hand_state_input_port(self):
        return self._state_input

    def get_hand_tracking_input_port(self):
        return self._tracking

    def get_hand_state_covariance_input_port(self):
        return self._covariance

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
        n = self._n
        s = self._State(context)
        tracked = self._tracking.Eval(context)[0] > 0.5
        metrics = self._metrics.Eval(context).reshape(NUM_METRICS, n)
        state, per_metric = confidence.SelectorStep(
            self._params,
            self._update_period,
            confidence.SelectorState(s[:n], int(s[n]), s[n + 1 : n + 4]),
            metrics,
            self._state_input.Eval(context)[3:6],
            tracked,
            float(confidence.VelocityStd(self._covariance.Eval(context))),
        )
        if not tracked:
            metrics = np.zeros((NUM_METRICS, n))
            metrics[2:] = np.inf
        discrete_state.set_value(
            self._state,
            np.concatenate(
                [
                    state.confidences,
                    [state.target],
                    state.velocity,
                    per_metric.ravel(),
                    metrics.ravel(),
                ]
            ),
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
