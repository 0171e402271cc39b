"""What an assistive hand should do, from i-GRIP's decisions: open, pre-shape
for a grip, close at contact, open again."""

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from igrip_drake.estimator.motion_model import STATE_SIZE

OPEN, PRESHAPE, CLOSED = 0, 1, 2
"""The device's modes."""

DEVICE_STATES = (
    "open",
    "palmar_preshape",
    "pinch_preshape",
    "palmar_closed",
    "pinch_closed",
)
"""Names of the `device_state` codes, by code: 0 open, 1 palmar pre-shape,
2 pinch pre-shape, 3 palmar closed, 4 pinch closed (grip codes as in
GripSelector: 1 palmar, 2 pinch)."""


def DeviceStateCode(mode: int, grip: int) -> int:
    """The `device_state` code of a mode and a grip (1 palmar, 2 pinch)."""
    if mode == OPEN:
        return 0
    return grip if mode == PRESHAPE else 2 + grip


@dataclasses.dataclass
class DeviceIntentParams:
    """Parameters of DeviceIntent.

    The postures are desired joint positions (rad) of the device's digits,
    in the order of its actuators; the defaults fit
    models/assistive_hand.sdf (thumb_cmc, thumb_ip, index_mcp, index_pip,
    middle_mcp, middle_pip).

    Attributes:
      confidence_threshold: least target confidence for a decision to count.
      dwell_time: how long (s) the same target and grip must be decided
        before the device pre-shapes (or changes its pre-shape's grip); the
        default, one tick at 30 Hz, asks for the same decision on two
        consecutive ticks (the selector's hysteresis does the rest: every
        tick waited is lead lost before contact).
      loss_time: how long (s) the pre-shaped object may stop being the
        target before the device opens again (a flicker is not a loss).
        Both durations are rounded to the nearest tick.
      contact_distance: the device closes when the hand point is this close
        (m) to the pre-shaped object's mesh...
      contact_speed: ...and the hand slower than this (m/s): it has arrived.
      release_distance: a closed device opens once the hand point is this
        far (m) from the object: the hand has left it.
      open_posture: the resting hand, digits extended.
      palmar_preshape: wide aperture, digits curved, ready to wrap.
      palmar_closed: digits wrapped around the object.
      pinch_preshape: thumb opposed to the index, aperture of a few cm, the
        other finger flexed out of the way.
      pinch_closed: thumb and index tips together.
    """

    confidence_threshold: float = 0.4
    dwell_time: float = 0.033
    loss_time: float = 0.2
    contact_distance: float = 0.08
    contact_speed: float = 0.3
    release_distance: float = 0.12
    open_posture: list[float] = dataclasses.field(
        default_factory=lambda: [0.5, 0.1, 0.1, 0.1, 0.1, 0.1]
    )
    palmar_preshape: list[float] = dataclasses.field(
        default_factory=lambda: [1.3, 0.2, 0.5, 0.4, 0.5, 0.4]
    )
    palmar_closed: list[float] = dataclasses.field(
        default_factory=lambda: [1.6, 0.5, 1.1, 0.9, 1.1, 0.9]
    )
    pinch_preshape: list[float] = dataclasses.field(
        default_factory=lambda: [1.9, 0.4, 1.0, 0.6, 1.5, 1.6]
    )
    pinch_closed: list[float] = dataclasses.field(
        default_factory=lambda: [2.1, 0.6, 1.2, 0.8, 1.5, 1.6]
    )

    def Postures(self) -> np.ndarray:
        """The postures by `device_state` code, (len(DEVICE_STATES), k)."""
        self.Check()
        return np.array([getattr(self, n) for n in _POSTURES], dtype=float)

    def Check(self) -> None:
        """Raises ValueError naming the first inconsistent parameter."""
        sizes = [len(getattr(self, n)) for n in _POSTURES]
        if min(sizes) == 0 or len(set(sizes)) != 1:
            raise ValueError(
                f"{', '.join(_POSTURES)}: expected postures of one, non-zero"
                f" size (one position per digit joint), got sizes {sizes}"
            )
        for name in ("dwell_time", "loss_time", "contact_speed"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name}: expected a non-negative value")
        if not self.release_distance > self.contact_distance:
            raise ValueError(
                "release_distance: expected more than contact_distance"
                f" ({self.contact_distance} m), got {self.release_distance} m"
            )


_POSTURES = (
    "open_posture",
    "palmar_preshape",
    "pinch_preshape",
    "palmar_closed",
    "pinch_closed",
)
"""DeviceIntentParams' postures, in the order of the `device_state` codes."""

# Layout of the discrete state.
_MODE, _GRIP, _OBJECT = 0, 1, 2  # mode, its grip (0 when open), object (-1)
_CANDIDATE_OBJECT, _CANDIDATE_GRIP = 3, 4  # the decision being timed
_CANDIDATE_SINCE = 5  # when it was first seen (s)
_LOST_SINCE = 6  # when the pre-shaped object stopped being the target (nan)
_RELEASED = 7  # the object just let go of, until it stops being the target
_STATE_SIZE = 8


class DeviceIntent(LeafSystem):
    """Turns one hand's i-GRIP decisions into an assistive hand's command.

    .. pydrake_system::

        name: DeviceIntent
        input_ports:
        - target_object_index
        - grip
        - target_confidence
        - object_distances
        - estimated_hand_state
        output_ports:
        - digit_command
        - device_state
        - device_object

    A state machine, updated at the estimator's tick:

    - OPEN → PRESHAPE(grip), on object j: the same target j and grip have
      been decided (target confidence ≥ confidence_threshold) for
      dwell_time.
    - PRESHAPE → CLOSED: the hand point is within contact_distance of j's
      mesh and slower than contact_speed. It closes with the grip decided
      for j at that moment (the grip is surest at arrival), else with the
      pre-shape's.
    - PRESHAPE → OPEN: j has not been the target for loss_time (the target
      was lost, or changed, before contact). A grip decided stably for j
      changes the pre-shape's grip.
    - CLOSED → OPEN: the hand is release_distance from j (it left). The
      device ignores the estimator while closed, and holds on when the hand
      is not tracked (infinite distances). The hand leaving j is often
      still going for it for a while: j can be pre-shaped for again only
      once it has stopped being the target.

    The command is the posture of the current state; a controller (e.g.
    the plant's PD-controlled actuators) tracks it. Every output depends
    on the state only, so the device can sit in a feedback loop with the
    estimator.

    Ports:
      target_object_index: from the estimator (-1 = none).
      grip: the target's grip from the estimator (0 none, 1 palmar,
        2 pinch).
      target_confidence: the target's confidence, in [0, 1].
      object_distances: signed distance (m) from the hand point to each
        object's mesh (N), e.g. the estimator's `object_distances`.
      estimated_hand_state: [p_WH, v_WH, a_WH] (9), for the hand's speed.
      digit_command: desired digit joint positions (rad), the posture of
        `device_state` (k, see DeviceIntentParams).
      device_state: the code of the state (DEVICE_STATES): 0 open,
        1 palmar pre-shape, 2 pinch pre-shape, 3 palmar closed, 4 pinch
        closed.
      device_object: the object pre-shaped for or held (-1 when open).

    Args:
      num_objects: N.
      params: DeviceIntentParams.
      update_period: the tick (s), the estimator's.
    """

    def __init__(
        self, num_objects: int, params: DeviceIntentParams, update_period: float
    ):
        super().__init__()
        params.Check()
        self._params = params
        self._n = num_objects
        # Durations are counted in ticks, to the nearest one.
        self._slack = 0.5 * update_period
        self._postures = params.Postures()
        self._target = self.DeclareVectorInputPort("target_object_index", 1)
        self._grip = self.DeclareVectorInputPort("grip", 1)
        self._confidence = self.DeclareVectorInputPort("target_confidence", 1)
        self._distances = self.DeclareVectorInputPort("object_distances", num_objects)
        self._hand_state = self.DeclareVectorInputPort(
            "estimated_hand_state", STATE_SIZE
        )
        initial = np.zeros(_STATE_SIZE)
        initial[[_OBJECT, _CANDIDATE_OBJECT, _RELEASED]] = -1.0
        initial[[_CANDIDATE_SINCE, _LOST_SINCE]] = np.nan
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=update_period, offset_sec=0.0, update=self.DoUpdate
        )
        state_ticket = {self.discrete_state_ticket(self._state)}
        self._command = self.DeclareVectorOutputPort(
            "digit_command",
            self._postures.shape[1],
            self.CalcDigitCommand,
            prerequisites_of_calc=state_ticket,
        )
        self._device_state = self.DeclareVectorOutputPort(
            "device_state",
            1,
            lambda c, o: o.SetFromVector([self._Code(c)]),
            prerequisites_of_calc=state_ticket,
        )
        self._device_object = self.DeclareVectorOutputPort(
            "device_object",
            1,
            lambda c, o: o.SetFromVector(self._State(c)[_OBJECT : _OBJECT + 1]),
            prerequisites_of_calc=state_ticket,
        )

    def get_target_object_index_input_port(self):
        return self._target

    def get_grip_input_port(self):
        return self._grip

    def get_target_confidence_input_port(self):
        return self._confidence

    def get_object_distances_input_port(self):
        return self._distances

    def get_estimated_hand_state_input_port(self):
        return self._hand_state

    def get_digit_command_output_port(self):
        return self._command

    def get_device_state_output_port(self):
        return self._device_state

    def get_device_object_output_port(self):
        return self._device_object

    @property
    def num_digit_joints(self) -> int:
        return self._postures.shape[1]

    def _State(self, context: Context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value()

    def _Code(self, context: Context) -> int:
        s = self._State(context)
        return DeviceStateCode(int(s[_MODE]), int(s[_GRIP]))

    def DoUpdate(self, context: Context, discrete_state: DiscreteValues) -> None:
        p = self._params
        s = self._State(context).copy()
        t = context.get_time()
        target = int(round(self._target.Eval(context)[0]))
        grip = int(round(self._grip.Eval(context)[0]))
        confidence = float(self._confidence.Eval(context)[0])

        # The decision being timed: a target, its grip, confidently.
        decided = 0 <= target < self._n and grip in (1, 2)
        decided = decided and confidence >= p.confidence_threshold
        candidate = (target, grip) if decided else (-1, 0)
        if candidate != (int(s[_CANDIDATE_OBJECT]), int(s[_CANDIDATE_GRIP])):
            s[_CANDIDATE_OBJECT], s[_CANDIDATE_GRIP] = candidate
            s[_CANDIDATE_SINCE] = t
        stable = decided and t - s[_CANDIDATE_SINCE] >= p.dwell_time - self._slack

        if target != int(s[_RELEASED]):
            s[_RELEASED] = -1.0

        mode, obj = int(s[_MODE]), int(s[_OBJECT])
        if mode == OPEN:
            if stable and target != int(s[_RELEASED]):
                s[_MODE], s[_OBJECT], s[_GRIP] = PRESHAPE, target, grip
                s[_LOST_SINCE] = np.nan
        elif mode == PRESHAPE:
            distance = self._distances.Eval(context)[obj]
            speed = float(np.linalg.norm(self._hand_state.Eval(context)[3:6]))
            if distance <= p.contact_distance and speed <= p.contact_speed:
                s[_MODE] = CLOSED
                if target == obj and grip in (1, 2):
                    s[_GRIP] = grip  # the grip decided at arrival is the surest
            elif target != obj:
                if np.isnan(s[_LOST_SINCE]):
                    s[_LOST_SINCE] = t
                if t - s[_LOST_SINCE] >= p.loss_time - self._slack:
                    s[_MODE], s[_OBJECT], s[_GRIP] = OPEN, -1, 0
            else:
                s[_LOST_SINCE] = np.nan
                if stable:
                    s[_GRIP] = grip
        else:  # CLOSED
            distance = self._distances.Eval(context)[obj]
            if np.isfinite(distance) and distance >= p.release_distance:
                s[_MODE], s[_OBJECT], s[_GRIP] = OPEN, -1, 0
                s[_RELEASED] = obj
        discrete_state.set_value(self._state, s)

    def CalcDigitCommand(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._postures[self._Code(context)])
