"""One hand's grip (palmar or pinch) from its height in each object's frame."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from igrip_drake.motion_model import STATE_SIZE
from igrip_drake.objects import GRIPS, TrackedObject

NO_GRIP = 0
PALMAR = 1 + GRIPS.index("palmar")
PINCH = 1 + GRIPS.index("pinch")

REFERENCE_POINTS = ("hand", "future_mean", "future_end")


@dataclasses.dataclass
class GripSelectorParams:
    """Parameters of GripSelector.

    Attributes:
      reference_point: which point's height decides: "hand" (the estimate),
        "future_mean" (barycentre of the future points) or "future_end" (the
        farthest future point: the grip shows early as the hand rises).
    """

    reference_point: str = "future_end"


def ClassifyGrip(z: float, previous: int, palmar, pinch) -> int:
    """The grip for a hand at height z (m, in R) given the zones (lo, hi).

    In the pinch band → pinch; in the palmar band or below it → palmar;
    elsewhere (the gap between the bands, or above the pinch band's top)
    the previous grip stays, or the nearest band's grip if there is none.
    """
    if pinch[0] <= z <= pinch[1]:
        return PINCH
    if z <= palmar[1]:
        return PALMAR
    if previous != NO_GRIP:
        return previous
    return PINCH if abs(z - pinch[0]) < abs(z - palmar[1]) else PALMAR


class GripSelector(LeafSystem):
    """Decides the grip for every object, and outputs the target's.

    .. pydrake_system::

        name: GripSelector
        input_ports:
        - target_object_index
        - future_trajectory
        - estimated_hand_state
        - hand_tracking
        - query_object
        output_ports:
        - grip
        - object_grips
        - hand_heights

    For each object o^j, the reference point's position in o^j's cylinder
    frame R^j (from SceneGraph's pose of R^j); its z against the object's
    grip zones (ClassifyGrip) gives grip(h|o^j). grip(h) = grip(h|target).

    Ports:
      target_object_index: from TargetSelector (-1 = none).
      future_trajectory: K × [p_WF, v_WF] from TrajectoryPredictor.
      estimated_hand_state: [p_WH, v_WH, a_WH] (9).
      hand_tracking: [tracked, estimate time] (2).
      query_object: SceneGraph's QueryObject.
      grip: the target's grip: 0 none, 1 palmar, 2 pinch.
      object_grips: grip(h|o^j) per object (N), same codes.
      hand_heights: z of the reference point in each R^j (m, N).

    Args:
      objects: the tracked objects, in the order of the target indices.
      num_future_points: K, as in TrajectoryPredictorParams.
      params: GripSelectorParams.
      update_period: the tick (s).
    """

    def __init__(
        self,
        objects: Sequence[TrackedObject],
        num_future_points: int,
        params: GripSelectorParams,
        update_period: float,
    ):
        super().__init__()
        if params.reference_point not in REFERENCE_POINTS:
            raise ValueError(
                f"grip_selector.reference_point: expected one of {REFERENCE_POINTS},"
                f" got {params.reference_point!r}"
            )
        self._params = params
        self._n = len(objects)
        self._num_points = num_future_points
        self._frame_ids = [o.frame_id for o in objects]
        self._zones = [o.model.grip_zones for o in objects]
        self._target = self.DeclareVectorInputPort("target_object_index", 1)
        self._trajectory = self.DeclareVectorInputPort(
            "future_trajectory", 6 * num_future_points
        )
        self._state_input = self.DeclareVectorInputPort(
            "estimated_hand_state", STATE_SIZE
        )
        self._tracking = self.DeclareVectorInputPort("hand_tracking", 2)
        self._query = self.DeclareAbstractInputPort(
            "query_object", AbstractValue.Make(QueryObject())
        )
        # State: [grip (1), object grips (N), hand heights (N)].
        self._state = self.DeclareDiscreteState(np.zeros(1 + 2 * self._n))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=update_period, offset_sec=0.0, update=self.DoUpdate
        )
        ticket = {self.discrete_state_ticket(self._state)}
        n = self._n
        self._grip = self.DeclareVectorOutputPort(
            "grip",
            1,
            lambda c, o: o.SetFromVector(self._State(c)[:1]),
            prerequisites_of_calc=ticket,
        )
        self._object_grips = self.DeclareVectorOutputPort(
            "object_grips",
            n,
            lambda c, o: o.SetFromVector(self._State(c)[1 : 1 + n]),
            prerequisites_of_calc=ticket,
        )
        self._heights = self.DeclareVectorOutputPort(
            "hand_heights",
            n,
            lambda c, o: o.SetFromVector(self._State(c)[1 + n :]),
            prerequisites_of_calc=ticket,
        )

    def get_target_object_index_input_port(self):
        return self._target

    def get_future_trajectory_input_port(self):
        return self._trajectory

    def get_estimated_hand_state_input_port(self):
        return self._state_input

    def get_hand_tracking_input_port(self):
        return self._tracking

    def get_query_object_input_port(self):
        return self._query

    def get_grip_output_port(self):
        return self._grip

    def get_object_grips_output_port(self):
        return self._object_grips

    def get_hand_heights_output_port(self):
        return self._heights

    def _State(self, context: Context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value()

    def _ReferencePoint(self, context: Context) -> np.ndarray:
        reference = self._params.reference_point
        if reference == "hand":
            return self._state_input.Eval(context)[:3]
        future = self._trajectory.Eval(context).reshape(self._num_points, 6)[:, :3]
        return future[-1] if reference == "future_end" else future.mean(axis=0)

    def DoUpdate(self, context: Context, discrete_state: DiscreteValues) -> None:
        n = self._n
        s = self._State(context)
        previous = s[1 : 1 + n].astype(int)
        if self._tracking.Eval(context)[0] < 0.5:
            discrete_state.set_value(self._state, np.zeros(1 + 2 * n))
            return
        query: QueryObject = self._query.Eval(context)
        p_WQ = self._ReferencePoint(context)
        heights = np.array(
            [
                query.GetPoseInWorld(frame_id).inverse().multiply(p_WQ)[2]
                for frame_id in self._frame_ids
            ]
        )
        grips = np.array(
            [
                ClassifyGrip(z, g, zones.palmar, zones.pinch)
                for z, g, zones in zip(heights, previous, self._zones, strict=True)
            ]
        )
        target = int(self._target.Eval(context)[0])
        grip = grips[target] if 0 <= target < n else NO_GRIP
        discrete_state.set_value(self._state, np.concatenate([[grip], grips, heights]))
