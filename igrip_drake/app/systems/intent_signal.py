"""One hand's decisions as Drake's `lcmt_drake_signal`, for LcmPublisherSystem."""

from collections.abc import Sequence

from drake import lcmt_drake_signal
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, LeafSystem

SIGNAL_INPUTS = (
    "target_object_index",
    "target_confidence",
    "grip",
    "target_distance",
)
"""The scalar hand outputs a signal carries, in its coordinate order (then
the N + 1 target probabilities)."""


def SignalCoordinates(object_names: Sequence[str]) -> list[str]:
    """The signal's coordinate names: target_index (-1: none),
    target_confidence, grip (0 none, 1 palmar, 2 pinch), target_distance
    (m), then p:<object> per object and p:none."""
    return [
        "target_index",
        "target_confidence",
        "grip",
        "target_distance",
        *(f"p:{name}" for name in object_names),
        "p:none",
    ]


class IntentSignal(LeafSystem):
    """Packs one hand's decisions into an `lcmt_drake_signal`.

    .. pydrake_system::

        name: IntentSignal
        input_ports:
        - target_object_index
        - target_confidence
        - grip
        - target_distance
        - target_probabilities
        output_ports:
        - signal

    The inputs are the estimator's hand outputs of the same names; the
    output's coordinates are SignalCoordinates(object_names) and its
    timestamp is ``clock_origin_ms + 1000 t`` (ms: with the live loop's
    origin, this machine's Unix time).

    Args:
      object_names: the objects, in the estimator's order.
      clock_origin_ms: Unix time (ms) of the diagram's time 0.
    """

    def __init__(self, object_names: Sequence[str], clock_origin_ms: int = 0):
        super().__init__()
        self._coordinates = SignalCoordinates(object_names)
        self._origin_ms = int(clock_origin_ms)
        self._inputs = [self.DeclareVectorInputPort(n, 1) for n in SIGNAL_INPUTS]
        self._probabilities = self.DeclareVectorInputPort(
            "target_probabilities", len(object_names) + 1
        )
        self.DeclareAbstractOutputPort(
            "signal", lambda: AbstractValue.Make(lcmt_drake_signal()), self.CalcSignal
        )

    def get_signal_output_port(self):
        return self.GetOutputPort("signal")

    def CalcSignal(self, context: Context, value: AbstractValue) -> None:
        message = lcmt_drake_signal()
        message.val = [float(p.Eval(context)[0]) for p in self._inputs]
        message.val += [float(v) for v in self._probabilities.Eval(context)]
        message.coord = list(self._coordinates)
        message.dim = len(message.val)
        message.timestamp = self._origin_ms + round(1000.0 * context.get_time())
        value.set_value(message)
