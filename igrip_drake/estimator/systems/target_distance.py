"""How far a hand is from its target: the distances a device needs."""

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from igrip_drake.estimator.wires import METRIC_NAMES, NUM_METRICS

_DISTANCE_ROW = METRIC_NAMES.index("distance")


class TargetDistance(LeafSystem):
    """Picks the hand-to-object distances out of the metrics, and the target's.

    .. pydrake_system::

        name: TargetDistance
        input_ports:
        - target_object_index
        - last_intent_metrics
        output_ports:
        - target_distance
        - object_distances

    A device closing at contact needs how far the hand is from the object it
    is going for; the metrics hold it (the signed distance from the hand
    point to each object's mesh, IntentMetrics' third metric), but as one
    row of a (4, N) block. This system exposes it as its own outputs. It
    reads TargetSelector's state outputs, so its outputs change only at the
    estimator's ticks and never close an algebraic loop.

    Ports:
      target_object_index: from TargetSelector (-1 = none).
      last_intent_metrics: the (4, N) metrics held by TargetSelector,
        row-major.
      target_distance: the signed distance (m) from the hand point to the
        target's mesh; +inf when there is no target or the hand is not
        tracked.
      object_distances: the signed distance (m) to every object's mesh (N);
        +inf while the hand is not tracked.

    Args:
      num_objects: N.
    """

    def __init__(self, num_objects: int):
        super().__init__()
        self._n = num_objects
        self._target = self.DeclareVectorInputPort("target_object_index", 1)
        self._metrics = self.DeclareVectorInputPort(
            "last_intent_metrics", NUM_METRICS * num_objects
        )
        self._target_distance = self.DeclareVectorOutputPort(
            "target_distance",
            1,
            self.CalcTargetDistance,
            prerequisites_of_calc={self._target.ticket(), self._metrics.ticket()},
        )
        self._object_distances = self.DeclareVectorOutputPort(
            "object_distances",
            num_objects,
            self.CalcObjectDistances,
            prerequisites_of_calc={self._metrics.ticket()},
        )

    def get_target_object_index_input_port(self):
        return self._target

    def get_last_intent_metrics_input_port(self):
        return self._metrics

    def get_target_distance_output_port(self):
        return self._target_distance

    def get_object_distances_output_port(self):
        return self._object_distances

    def _Distances(self, context: Context) -> np.ndarray:
        return self._metrics.Eval(context).reshape(NUM_METRICS, self._n)[_DISTANCE_ROW]

    def CalcTargetDistance(self, context: Context, output: BasicVector) -> None:
        target = int(round(self._target.Eval(context)[0]))
        distance = self._Distances(context)[target] if 0 <= target < self._n else np.inf
        output.SetFromVector([distance])

    def CalcObjectDistances(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._Distances(context))
