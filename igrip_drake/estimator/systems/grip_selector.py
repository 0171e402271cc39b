"""One hand's grip (palmar or pinch) from its height in each object's frame."""

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem, ValueProducer

from igrip_drake.estimator.objects import TrackedObject, WorldPoses
from igrip_drake.estimator.wires import (
    FUTURE_POINT_SIZE,
    NO_GRIP,
    PALMAR,
    PINCH,
    DeclareHandEstimateInputPorts,
    FuturePositions,
    HandState,
    Tracked,
)

REFERENCE_POINTS = ("heading", "hand", "future_mean", "future_end")


@dataclasses.dataclass
class GripSelectorParams:
    """Parameters of GripSelector.

    Attributes:
      reference_point: whose height decides: "heading" (where the hand's
        current heading meets each object's cylinder, see ArrivalHeight: the
        grip shows early, as the hand starts rising toward a cap), "hand"
        (the estimate), "future_mean" (barycentre of the future points) or
        "future_end" (the farthest future point).
      approach_clearance: for "heading", how far outside the cylinder (m)
        the tracked hand point stops (the palm is not the fingertips).
      max_lookahead: for "heading", the farthest ahead (s) it extrapolates.
      time_constant: of the first-order smoothing of the heights (s).
    """

    reference_point: str = "heading"
    approach_clearance: float = 0.04
    max_lookahead: float = 0.4
    time_constant: float = 0.1


def ArrivalHeights(
    p_RH: np.ndarray,
    v_RH: np.ndarray,
    radius,
    clearance: float,
    max_lookahead: float,
) -> np.ndarray:
    """ArrivalHeight for many objects at once: the hand's position p_RH and
    velocity v_RH (…, 3) in each object's frame R, the radii (…); (…).

    ArrivalHeight's rule, its tests for keeping the height gathered into
    `keep`: a NaN fails them all and extrapolates (to NaN), as in the rule.
    """
    p, v = np.asarray(p_RH, dtype=float), np.asarray(v_RH, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    horizontal = np.hypot(x, y)
    # Centred hands divide by zero; `keep` discards what that gives.
    with np.errstate(divide="ignore", invalid="ignore"):
        approach_speed = -(x * v[..., 0] + y * v[..., 1]) / horizontal
        gap = horizontal - (np.asarray(radius, dtype=float) + clearance)
        keep = (horizontal < 1e-9) | (approach_speed <= 1e-3) | (gap <= 0.0)
        ahead = z + v[..., 2] * np.minimum(gap / approach_speed, max_lookahead)
    return np.where(keep, z, ahead)


def ArrivalHeight(
    p_RH: np.ndarray,
    v_RH: np.ndarray,
    radius: float,
    clearance: float,
    max_lookahead: float,
) -> float:
    """The height z (in R) at which the hand, keeping its current velocity,
    comes within radius + clearance of the object's axis.

    Reaching paths are close to straight from start to grasp, so the heading
    tells early where the hand will meet the object: above its top for a
    pinch, at its body for a palmar grasp. Extrapolates at most
    `max_lookahead` seconds; a hand not approaching the axis keeps its height.
    (One object of ArrivalHeights, the kernel GripSelector runs.)
    """
    return float(ArrivalHeights(p_RH, v_RH, radius, clearance, max_lookahead))


def ClassifyGrips(z, previous, palmar, pinch) -> np.ndarray:
    """ClassifyGrip for many objects at once: heights z (…), previous grips
    (…), zones palmar and pinch as (…, 2) [lo, hi]; the grips (…, int)."""
    z = np.asarray(z, dtype=float)
    palmar, pinch = np.asarray(palmar, dtype=float), np.asarray(pinch, dtype=float)
    previous = np.asarray(previous).astype(int)
    nearest = np.where(
        np.abs(z - pinch[..., 0]) < np.abs(z - palmar[..., 1]), PINCH, PALMAR
    )
    between = np.where(previous != NO_GRIP, previous, nearest)
    in_pinch = (pinch[..., 0] <= z) & (z <= pinch[..., 1])
    return np.where(in_pinch, PINCH, np.where(z <= palmar[..., 1], PALMAR, between))


def ClassifyGrip(z: float, previous: int, palmar, pinch) -> int:
    """The grip for a hand at height z (m, in R) given the zones (lo, hi).

    In the pinch band → pinch; in the palmar band or below it → palmar;
    elsewhere (the gap between the bands, or above the pinch band's top)
    the previous grip stays, or the nearest band's grip if there is none.
    (One object of ClassifyGrips, the kernel GripSelector runs.)
    """
    return int(ClassifyGrips(z, previous, palmar, pinch))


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

    For each object o^j, the reference height in o^j's cylinder frame R^j
    (from SceneGraph's pose of R^j; by default ArrivalHeight, where the
    hand's heading meets the cylinder), smoothed over time; against the
    object's grip zones (ClassifyGrip) it gives grip(h|o^j). The output
    grip(h) = grip(h|target) follows the target input at once.

    Ports:
      target_object_index: from TargetSelector (-1 = none).
      future_trajectory: K × [p_WF, v_WF] from TrajectoryPredictor.
      estimated_hand_state: [p_WH, v_WH, a_WH] (9).
      hand_tracking: [tracked, estimate time] (2).
      query_object: SceneGraph's QueryObject.
      grip: the target's grip: 0 none, 1 palmar, 2 pinch.
      object_grips: grip(h|o^j) per object (N), same codes.
      hand_heights: the smoothed reference height in each R^j (m, N).

    State (discrete groups; zeros while the hand is not tracked), as of the
    tick before; the outputs show this tick's step from it and the inputs as
    they stand (a cache entry the update then stores), so the grip at t_k
    follows the estimate of t_k's frames, with no tick of delay:
      object grips: grip(h|o^j), output (stepped) as object_grips.
      heights: the smoothed heights, output (stepped) as hand_heights.
      heights valid: 1 once the heights hold a value to smooth from.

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
        self._frame_ids = [o.frame_id for o in objects]
        zones = [o.model.grip_zones for o in objects]
        self._palmar = np.array([z.palmar for z in zones], dtype=float).reshape(-1, 2)
        self._pinch = np.array([z.pinch for z in zones], dtype=float).reshape(-1, 2)
        self._radii = np.array([o.model.radius for o in objects], dtype=float)
        self._update_period = update_period
        self._target = self.DeclareVectorInputPort("target_object_index", 1)
        self._trajectory = self.DeclareVectorInputPort(
            "future_trajectory", FUTURE_POINT_SIZE * num_future_points
        )
        self._state_input, self._tracking = DeclareHandEstimateInputPorts(self)
        self._query = self.DeclareAbstractInputPort(
            "query_object", AbstractValue.Make(QueryObject())
        )
        self._grips_group = self.DeclareDiscreteState(self._n)
        self._heights_group = self.DeclareDiscreteState(self._n)
        self._heights_valid = self.DeclareDiscreteState(1)
        self._step = self.DeclareCacheEntry(
            "step",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(dict()), calc=self._CalcStep
            ),
            {
                self.all_state_ticket(),
                self._trajectory.ticket(),
                self._state_input.ticket(),
                self._tracking.ticket(),
                self._query.ticket(),
            },
        )
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=update_period, offset_sec=0.0, update=self.DoUpdate
        )
        step = {self._step.ticket()}
        self._grip = self.DeclareVectorOutputPort(
            "grip", 1, self.CalcGrip, {self._step.ticket(), self._target.ticket()}
        )
        self._object_grips = self.DeclareVectorOutputPort(
            "object_grips", self._n, self._Shows(self._grips_group), step
        )
        self._heights = self.DeclareVectorOutputPort(
            "hand_heights", self._n, self._Shows(self._heights_group), step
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

    def _Group(self, context: Context, group) -> np.ndarray:
        return context.get_discrete_state(group).get_value()

    def _Heights(self, context: Context) -> np.ndarray:
        """The reference height in every object frame (unsmoothed), for all
        objects at once: p_R = R_WRᵀ(p_W − p_WR), v_R = R_WRᵀ v_W."""
        X_WR = WorldPoses(self._query.Eval(context), self._frame_ids)
        R_WR, p_WR = X_WR[:, :, :3], X_WR[:, :, 3]
        x = HandState(self._state_input.Eval(context))
        p = self._params
        if p.reference_point == "heading":
            p_RH = np.einsum("nji,nj->ni", R_WR, x.position - p_WR)
            v_RH = np.einsum("nji,j->ni", R_WR, x.velocity)
            return ArrivalHeights(
                p_RH, v_RH, self._radii, p.approach_clearance, p.max_lookahead
            )
        if p.reference_point == "hand":
            p_WQ = x.position
        else:
            future = FuturePositions(self._trajectory.Eval(context))
            last = p.reference_point == "future_end"
            p_WQ = future[-1] if last else future.mean(axis=0)
        return np.einsum("nj,nj->n", R_WR[:, :, 2], p_WQ - p_WR)

    def DoUpdate(self, context: Context, discrete_state: DiscreteValues) -> None:
        """Stores this tick's step (what the outputs show) as the state."""
        for group, value in self._step.Eval(context).items():
            discrete_state.set_value(group, value)

    def _Shows(self, group):
        """The calc of an output that shows this tick's step of `group`."""

        def Calc(context: Context, output) -> None:
            output.SetFromVector(self._step.Eval(context)[group])

        return Calc

    def _CalcStep(self, context: Context, value: AbstractValue) -> None:
        """The next value of every state group from the state and the inputs
        in `context`: the outputs show it (no tick of delay behind the hand
        estimate), the update stores it."""
        value.set_value(self._Step(context))

    def _Step(self, context: Context) -> dict:
        if not Tracked(self._tracking.Eval(context)):
            zeros = np.zeros(self._n)
            return {
                self._grips_group: zeros,
                self._heights_group: zeros,
                self._heights_valid: np.zeros(1),
            }
        previous = self._Group(context, self._grips_group).astype(int)
        smoothed = self._Group(context, self._heights_group)
        heights = self._Heights(context)
        if self._Group(context, self._heights_valid)[0] > 0.5:
            alpha = 1.0 - np.exp(-self._update_period / self._params.time_constant)
            heights = smoothed + alpha * (heights - smoothed)
        grips = ClassifyGrips(heights, previous, self._palmar, self._pinch)
        return {
            self._grips_group: grips.astype(float),
            self._heights_group: np.asarray(heights, dtype=float),
            self._heights_valid: np.ones(1),
        }

    def CalcGrip(self, context: Context, output) -> None:
        target = int(self._target.Eval(context)[0])
        grips = self._step.Eval(context)[self._grips_group]
        output.SetFromVector([grips[target] if 0 <= target < self._n else NO_GRIP])
