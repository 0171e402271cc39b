"""Where a device worn on the hand should be: the tracked hand's point."""

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from igrip_drake.estimator.wires import (
    DeclareHandEstimateInputPorts,
    HandState,
    Tracked,
)


class HandFollower(LeafSystem):
    """The desired position and velocity of a device carried by the hand.

    .. pydrake_system::

        name: HandFollower
        input_ports:
        - estimated_hand_state
        - hand_tracking
        output_ports:
        - desired_state

    While the hand is tracked, the desired state is the estimate's
    [p_WH, v_WH]; while it is not (before the first measurement, after a
    long loss), it holds the last tracked position (at first,
    `initial_position`) with zero velocity, so the device neither flies
    to the estimator's initial zeros nor drifts. The output reads the
    estimator's state outputs directly (no extra tick of delay); only the
    held position is state.

    Ports:
      estimated_hand_state: [p_WH, v_WH, a_WH] (9), from HandStateEstimator.
      hand_tracking: wires.HandTracking (3).
      desired_state: [p (3, m), v (3, m/s)] in W, e.g. for three PD-driven
        prismatic joints along W's axes.

    Args:
      initial_position: held until the hand is first tracked (m, W).
      update_period: the tick (s), the estimator's.
    """

    def __init__(self, initial_position: Sequence[float], update_period: float):
        super().__init__()
        self._hand_state, self._tracking = DeclareHandEstimateInputPorts(self)
        self._held = self.DeclareDiscreteState(np.asarray(initial_position, float))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=update_period, offset_sec=0.0, update=self.DoUpdate
        )
        self._desired = self.DeclareVectorOutputPort(
            "desired_state", 6, self.CalcDesiredState
        )

    def get_estimated_hand_state_input_port(self):
        return self._hand_state

    def get_hand_tracking_input_port(self):
        return self._tracking

    def get_desired_state_output_port(self):
        return self._desired

    def DoUpdate(self, context: Context, discrete_state: DiscreteValues) -> None:
        if Tracked(self._tracking.Eval(context)):
            hand = HandState(self._hand_state.Eval(context))
            discrete_state.set_value(self._held, hand.position.copy())

    def CalcDesiredState(self, context: Context, output: BasicVector) -> None:
        if Tracked(self._tracking.Eval(context)):
            hand = HandState(self._hand_state.Eval(context))
            output.SetFromVector(np.concatenate([hand.position, hand.velocity]))
        else:
            held = context.get_discrete_state(self._held).get_value()
            output.SetFromVector(np.concatenate([held, np.zeros(3)]))
