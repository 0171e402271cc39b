"""Planning the movements of a session: a function per kind of movement.

A `Timeline` holds what is planned so far (each hand's moves and position,
the time) and the random stream every draw comes from, in a fixed order.
`PlanTrial` plans one trial with the planner of its kind (`PLANNERS`):
- `PlanReach`: rest, transport to the grasp point (or short of it: a
  simulated grasp, a wrist point), hold or pause, return to rest;
- `PlanEmptyReach`: the same toward empty table space, without a grasp;
- `PlanManipulation`: in-place work at a work point away from the objects;
- `PlanRest`: the hands still.
A transport (`Transport`) is a main sub-movement, sometimes followed by a
corrective one (`_Correction`). Parameters: `params.ReachSimulatorParams`.
"""

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from igrip_drake.estimator.objects import PlacedObject
from igrip_drake.inputs.recording import HANDS, Trial
from igrip_drake.simulation.kinematics import (
    CylinderDistance,
    EvaluatePath,
    HorizontalNormal,
    Move,
    PeakSpeedFactor,
    Stroke,
    VerticalBow,
)
from igrip_drake.simulation.params import (
    Participant,
    Point,
    Range,
    ReachSimulatorParams,
    TrialSpec,
)


@dataclasses.dataclass
class TrialTruth:
    """What the simulator did in one trial, beyond the Trial ground truth.

    Lengths in m, times in s; NaN where it does not apply (idle without a
    transport).

    Attributes:
      kind: the trial's kind.
      start_position: p_WH at movement onset.
      end_position: p_WH at the end of the transport (contact, or where a
        simulated grasp or an empty reach stops).
      grasp_point: p_WG the grasp would reach (NaN for idle segments).
      distance: |end_position - start_position|.
      path_length: length of the transport path.
      duration: transport time (onset to contact).
      peak_speed: largest hand speed during the transport.
      peak_time_fraction: when it happens, as a fraction of `duration`.
      corrected: whether a corrective sub-movement was added.
      bow_fraction: signed lateral bow of the path / distance (+ = to the
        left of the direction of motion).
      stop_short: distance of a simulated grasp's end from the grasp point
        (0 when executed).
    """

    kind: str
    start_position: np.ndarray
    end_position: np.ndarray
    grasp_point: np.ndarray
    distance: float
    path_length: float
    duration: float
    peak_speed: float
    peak_time_fraction: float
    corrected: bool
    bow_fraction: float
    stop_short: float


@dataclasses.dataclass
class Segment:
    """A planned trial: ground truth, the active hand's moves and truth."""

    spec: TrialSpec
    trial: Trial
    truth: TrialTruth
    grasp_window: tuple[float, float] | None  # times when the hand is at the object


class Timeline:
    """The session planned so far: each hand's moves and position, the time,
    and the random stream of the plan."""

    def __init__(
        self,
        objects: Sequence[PlacedObject],
        params: ReachSimulatorParams,
        participant: Participant,
        rng: np.random.Generator,
    ):
        self.objects = {o.name: o for o in objects}
        self.params = params
        self.participant = participant
        self.pace = params.regimes.Get(participant.regime)
        self.rng = rng
        self.rest = {
            "left": Point(params.rest_position_left, "rest_position_left"),
            "right": Point(params.rest_position_right, "rest_position_right"),
        }
        self.initial = {h: self.RestPoint(h) for h in HANDS}
        self.position = dict(self.initial)
        self.moves: dict[str, list[Move | Stroke]] = {h: [] for h in HANDS}
        self.time = 0.0

    def Uniform(self, values: Sequence[float], name: str) -> float:
        """A uniform draw in the range `values` (called `name` in errors)."""
        return float(self.rng.uniform(*Range(values, name)))

    def Draw(self, name: str) -> float:
        """A uniform draw in the range `params.<name>`."""
        return self.Uniform(getattr(self.params, name), name)

    def DrawWork(self, name: str) -> float:
        """A uniform draw in the range `params.manipulation.<name>`."""
        values = getattr(self.params.manipulation, name)
        return self.Uniform(values, f"manipulation.{name}")

    def RestPoint(self, hand: str) -> np.ndarray:
        """A rest point of the hand, jittered."""
        jitter = self.participant.start_jitter / math.sqrt(2.0)
        offset = self.rng.normal(0.0, [jitter, jitter, self.params.rest_height_jitter])
        return self.rest[hand] + offset

    def RestDuration(self) -> float:
        """The rest before a trial's movement."""
        low, high = Range(self.params.rest_duration_limits, "rest_duration_limits")
        v = self.params.rest_duration_variation
        mean = self.participant.rest_duration
        return max(low, min(high, mean + self.rng.uniform(-v, v)))

    def Add(self, hand: str, move: Move | Stroke) -> Move | Stroke:
        """Appends a move of the hand; returns it."""
        self.moves[hand].append(move)
        self.position[hand] = self.position[hand] + move.delta
        return move


# --- Transport: the main sub-movement and the correction. ---


@dataclasses.dataclass
class _CorrectionPlan:
    error: np.ndarray  # where the main sub-movement ends, off the target (m)
    duration: float = 0.0
    overlap: float = 0.0


def _Correction(
    timeline: Timeline, start: np.ndarray, end: np.ndarray
) -> _CorrectionPlan | None:
    """Whether a reach is corrected, and how (mostly an undershoot)."""
    params, rng = timeline.params, timeline.rng
    if not rng.random() < timeline.participant.correction_probability:
        return None
    amplitude = timeline.Draw("correction_amplitude")
    direction = (end - start) / np.linalg.norm(end - start)
    undershoot = rng.random() < params.correction_undershoot_probability
    sign = -1.0 if undershoot else 1.0
    along = timeline.Draw("correction_along")
    scatter = rng.normal(0.0, params.correction_scatter, 3)
    error = amplitude * (sign * along * direction + scatter)
    duration = timeline.Draw("correction_duration")
    return _CorrectionPlan(error, duration, timeline.Draw("correction_overlap"))


def _Bow(
    timeline: Timeline, delta: np.ndarray, lift: float, rise_early: bool
) -> tuple[float, np.ndarray]:
    """The signed lateral bow fraction of a transport, and its bow vector."""
    params, rng = timeline.params, timeline.rng
    bow_fraction = timeline.participant.bow_fraction * timeline.Draw("bow_scale")
    bow_fraction *= 1.0 if rng.random() < 0.5 else -1.0
    bow = bow_fraction * np.linalg.norm(delta) * HorizontalNormal(delta)
    bow[2] += VerticalBow(delta, lift, rise_early, params.pinch_rise_share)
    return bow_fraction, bow


def _TransportTime(timeline: Timeline, distance: float) -> tuple[float, float]:
    """Transport time (log-normal about the participant's median, longer for
    longer distances, within the regime's limits) and speed-peak fraction."""
    params, participant, rng = timeline.params, timeline.participant, timeline.rng
    low, high = Range(timeline.pace.duration_limits, "duration_limits")
    sigma = math.sqrt(math.log(1.0 + participant.duration_cv**2))
    total = (
        participant.duration_median
        * (distance / params.reference_distance) ** params.duration_distance_exponent
    )
    total = float(np.clip(total * math.exp(sigma * rng.standard_normal()), low, high))
    fraction = participant.peak_time_fraction + params.peak_time_jitter * (
        rng.standard_normal()
    )
    f_low, f_high = Range(params.peak_time_limits, "peak_time_limits")
    return total, float(np.clip(fraction, f_low, f_high))


def _Primary(
    timeline: Timeline,
    t0: float,
    delta: np.ndarray,
    bow: np.ndarray,
    total: float,
    fraction: float,
    extension: float,
) -> Move:
    """The main sub-movement: asymmetric so that the speed peak comes at
    `fraction` of the whole transport (`extension` more with a correction),
    within the regime's peak-speed limits, then its duration limits."""

    def Primary(T: float) -> Move:
        a = 4.0 * min(fraction * (T + extension) / T, 0.5)
        return Move(t0, T, delta, bow, a=a, b=4.0 - a)

    primary = Primary(total - extension)
    pace = timeline.pace
    low, high = Range(pace.duration_limits, "duration_limits")
    v_low, v_high = Range(pace.peak_speed_limits, "peak_speed_limits")
    factor = PeakSpeedFactor(primary.a, primary.b) * primary.length
    T = float(np.clip(primary.T, factor / v_high, factor / v_low))
    T = float(np.clip(T, low - extension, high - extension))
    return Primary(T) if T != primary.T else primary


def Transport(
    timeline: Timeline,
    hand: str,
    t0: float,
    end: np.ndarray,
    lift: float,
    rise_early: bool,
) -> tuple[float, list[Move], bool, float]:
    """Adds the reach from the hand's position to `end`, starting at t0.

    Returns the transport time, its moves, whether it was corrected and
    the signed bow fraction.
    """
    start = timeline.position[hand]
    correction = _Correction(timeline, start, end)
    error = np.zeros(3) if correction is None else correction.error
    delta = end + error - start
    distance = float(np.linalg.norm(end - start))
    bow_fraction, bow = _Bow(timeline, delta, lift, rise_early)
    total, fraction = _TransportTime(timeline, distance)
    extension = 0.0
    if correction is not None:
        # The correction overlaps the main sub-movement's end enough that the
        # speed peak stays at `fraction` of the whole transport.
        extension = min(
            correction.duration - correction.overlap, total * (1.0 - 2.0 * fraction)
        )
        correction.overlap = correction.duration - extension
    primary = _Primary(timeline, t0, delta, bow, total, fraction, extension)
    moves = [timeline.Add(hand, primary)]
    if correction is not None:
        t1 = primary.t1 - correction.overlap
        corrective = Move(t1, correction.duration, -error, np.zeros(3))
        moves.append(timeline.Add(hand, corrective))
    return moves[-1].t1 - t0, moves, correction is not None, bow_fraction


def Return(timeline: Timeline, hand: str, t0: float) -> float:
    """Adds the return to (a new jittered) rest; returns its end time."""
    params, rng = timeline.params, timeline.rng
    target = timeline.RestPoint(hand)
    delta = target - timeline.position[hand]
    bow = params.return_bow_share * timeline.participant.bow_fraction
    bow = bow * np.linalg.norm(delta)
    bow = bow * rng.choice([-1.0, 1.0]) * HorizontalNormal(delta)
    bow[2] += timeline.Draw("return_lift")
    duration = timeline.Uniform(timeline.pace.return_duration, "return_duration")
    return timeline.Add(hand, Move(t0, duration, delta, bow)).t1


# --- Ground truth. ---


def MovementTruth(
    timeline: Timeline,
    kind: str,
    hand: str,
    onset: float,
    duration: float,
    moves: list[Move],
    grasp_point: np.ndarray,
    corrected: bool,
    bow_fraction: float,
) -> TrialTruth:
    """The truth of a transport just added (the hand is at its end)."""
    t = np.linspace(onset, onset + duration, 601)
    p = EvaluatePath(np.zeros(3), moves, t)
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / (t[1] - t[0])
    k = int(np.argmax(speed))
    start = timeline.position[hand] - sum(m.delta for m in moves)
    end = timeline.position[hand].copy()
    return TrialTruth(
        kind=kind,
        start_position=start,
        end_position=end,
        grasp_point=grasp_point,
        distance=float(np.linalg.norm(end - start)),
        path_length=float(np.sum(speed) * (t[1] - t[0])),
        duration=duration,
        peak_speed=float(speed[k]),
        peak_time_fraction=float((0.5 * (t[k] + t[k + 1]) - onset) / duration),
        corrected=corrected,
        bow_fraction=bow_fraction,
        stop_short=float(np.linalg.norm(end - grasp_point))
        if np.all(np.isfinite(grasp_point))
        else math.nan,
    )


def IdleTruth(timeline: Timeline, kind: str, hand: str, duration: float) -> TrialTruth:
    """The truth of an idle segment (no transport)."""
    p = timeline.position[hand].copy()
    nan3 = np.full(3, np.nan)
    return TrialTruth(
        kind, p, p, nan3, 0.0, 0.0, duration, math.nan, math.nan, False, 0.0, math.nan
    )


# --- Reaches. ---


def GraspPoint(
    placed: PlacedObject,
    grip: str,
    p_start: np.ndarray,
    params: ReachSimulatorParams,
    rng: np.random.Generator,
) -> np.ndarray:
    """p_WG, the hand point of the grasp, on the side facing the start:
    toward the top/cap for a pinch, beside the body at mid-height for a
    palmar grasp."""
    X_WR = np.asarray(placed.X_WR)
    model = placed.model
    p_R = X_WR[:3, :3].T @ (p_start - X_WR[:3, 3])
    side = math.atan2(p_R[1], p_R[0]) if np.hypot(p_R[0], p_R[1]) > 1e-6 else 0.0
    clip = params.approach_angle_clip
    jitter = float(np.clip(rng.standard_normal(), -clip, clip))
    side += math.radians(params.approach_angle_jitter_deg) * jitter
    direction = np.array([math.cos(side), math.sin(side)])
    if grip == "palmar":
        u = rng.uniform(*Range(params.palmar_height_fraction, "palmar_height_fraction"))
        r = model.radius + rng.uniform(
            *Range(params.palmar_clearance, "palmar_clearance")
        )
    else:
        u = rng.uniform(*Range(params.pinch_height_fraction, "pinch_height_fraction"))
        r = rng.uniform(*Range(params.pinch_offset, "pinch_offset"))
    p_RG = np.array([*(r * direction), model.z_min_R + u * model.height])
    return X_WR[:3, :3] @ p_RG + X_WR[:3, 3]


@dataclasses.dataclass
class _Planned:
    """What a kind's planner did: its truth and times."""

    truth: TrialTruth
    onset: float
    contact: float
    end: float
    executed: bool | None = None
    grasp_window: tuple[float, float] | None = None


def PlanReach(
    timeline: Timeline, spec: TrialSpec, onset: float, lift: float
) -> _Planned:
    """A reach to grasp: transport to the grasp point (a simulated grasp and
    a wrist point stop short, along the final approach), hold or pause,
    return to rest."""
    hand = spec.hand
    p_start = timeline.position[hand]
    placed = timeline.objects[spec.target]
    grasp_point = GraspPoint(placed, spec.grip, p_start, timeline.params, timeline.rng)
    end = grasp_point
    rise_early = spec.grip == "pinch"
    short = timeline.Draw("hand_point_offset")
    if not spec.executed:
        short += timeline.Draw("simulated_stop_short")
    if short > 0.0:
        delta = grasp_point - p_start
        bow_z = VerticalBow(delta, lift, rise_early, timeline.params.pinch_rise_share)
        approach = delta - 4.0 * np.array([0.0, 0.0, bow_z])
        approach /= np.linalg.norm(approach)
        end = grasp_point - short * approach
    duration, moves, corrected, bow = Transport(
        timeline, hand, onset, end, lift, rise_early
    )
    contact = onset + duration
    truth = MovementTruth(
        timeline, "reach", hand, onset, duration, moves, grasp_point, corrected, bow
    )
    hold = timeline.Draw("hold_duration" if spec.executed else "pause_duration")
    window = timeline.params.measurement.grasp_window
    grasp_window = (contact - window, contact + max(window, hold))
    end_time = Return(timeline, hand, contact + hold)
    return _Planned(truth, onset, contact, end_time, spec.executed, grasp_window)


def EmptyLocation(timeline: Timeline, hand: str) -> np.ndarray:
    """A table location within reach whose straight way from the hand is
    clear of every object by `empty_reach_clearance`: the first such of the
    drawn candidates; when a crowded layout leaves none, the clearest one, if
    its way keeps at least half that clearance (still a reach to nothing, a
    harder negative).

    Raises:
      ValueError: when not even that candidate exists.
    """
    params = timeline.params
    ends, clearance = _EmptyReachCandidates(timeline, hand)
    ahead = ends[:, 1] > params.empty_reach_min_y
    ok = np.flatnonzero((clearance >= params.empty_reach_clearance) & ahead)
    if len(ok):
        return ends[ok[0]]
    clearance = np.where(ahead, clearance, -np.inf)
    best = int(np.argmax(clearance))
    if clearance[best] >= 0.5 * params.empty_reach_clearance:
        return ends[best]
    raise ValueError(
        f"no empty table location within reach of the {hand} hand at least"
        f" {0.5 * params.empty_reach_clearance} m from every object"
    )


def _EmptyReachCandidates(
    timeline: Timeline, hand: str
) -> tuple[np.ndarray, np.ndarray]:
    """`empty_reach_candidates` table locations within reach of `hand`, and
    the clearance of each one's straight way from the hand to the objects."""
    params, rng, start = timeline.params, timeline.rng, timeline.position[hand]
    outward = 1.0 if hand == "right" else -1.0
    n = params.empty_reach_candidates
    distance = rng.uniform(*Range(params.empty_reach_distance, "d"), n)
    bearing = Range(params.empty_reach_bearing_deg, "empty_reach_bearing_deg")
    angle = np.radians(rng.uniform(*bearing, n))
    height = Range(params.empty_reach_height, "empty_reach_height")
    ends = np.column_stack(
        [
            start[0] + outward * distance * np.sin(angle),
            start[1] + distance * np.cos(angle),
            rng.uniform(*height, n),
        ]
    )
    s = np.linspace(0.0, 1.0, 21)
    path = start + s[None, :, None] * (ends - start)[:, None, :]  # (n, 21, 3)
    clearance = np.full(n, np.inf)
    for placed in timeline.objects.values():
        d = CylinderDistance(path.reshape(-1, 3), placed).reshape(n, len(s))
        clearance = np.minimum(clearance, d.min(axis=1))
    return ends, clearance


def PlanEmptyReach(
    timeline: Timeline, spec: TrialSpec, onset: float, lift: float
) -> _Planned:
    """A reach toward empty table space, a hold there, and the return."""
    hand = spec.hand
    end = EmptyLocation(timeline, hand)
    duration, moves, corrected, bow = Transport(timeline, hand, onset, end, lift, False)
    nan3 = np.full(3, np.nan)
    truth = MovementTruth(
        timeline, "empty_reach", hand, onset, duration, moves, nan3, corrected, bow
    )
    hold = timeline.Draw("hold_duration")
    end_time = Return(timeline, hand, onset + duration + hold)
    return _Planned(truth, onset, end_time, end_time)


# --- In-place manipulation (ManipulationParams). ---


def _WorkPoints(timeline: Timeline, hand: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n candidate work points in front of the hand's rest point, and how
    far each is from the nearest object's bounding cylinder."""
    rng, m = timeline.rng, timeline.params.manipulation
    lateral, forward = Range(m.work_area, "manipulation.work_area")
    outward = 1.0 if hand == "right" else -1.0
    rest = timeline.rest[hand]
    points = np.column_stack(
        [
            rest[0] + outward * rng.uniform(-lateral, lateral, n),
            rest[1] + rng.uniform(0.0, forward, n),
            rng.uniform(*Range(m.work_height, "manipulation.work_height"), n),
        ]
    )
    distance = np.full(n, np.inf)
    for placed in timeline.objects.values():
        distance = np.minimum(distance, CylinderDistance(points, placed))
    return points, distance


def WorkPoint(
    timeline: Timeline, hand: str, near: np.ndarray | None = None
) -> np.ndarray:
    """A work point at the manipulation's distance from the objects (the
    one nearest that distance if none is in range); within the shift
    distance of `near` when given."""
    m = timeline.params.manipulation
    low, high = Range(m.object_distance, "manipulation.object_distance")
    points, distance = _WorkPoints(timeline, hand, m.candidates)
    miss = np.maximum(low - distance, 0.0) + np.maximum(distance - high, 0.0)
    if near is not None:
        shift = np.linalg.norm((points - near)[:, :2], axis=1)
        s_low, s_high = Range(m.shift_distance, "manipulation.shift_distance")
        miss += m.shift_weight * (
            np.maximum(s_low - shift, 0) + np.maximum(shift - s_high, 0)
        )
    return points[int(np.argmin(miss))]


def StrokeBurst(timeline: Timeline, t0: float) -> Stroke:
    """A burst of strokes starting at t0: a band-limited random walk about
    the hand's position, scaled to a drawn peak speed within a drawn extent
    (see ManipulationParams)."""
    rng, m = timeline.rng, timeline.params.manipulation
    k = int(m.components)
    T = timeline.DrawWork("burst_duration")
    frequencies = rng.uniform(*Range(m.frequency, "manipulation.frequency"), (k, 3))
    phases = rng.uniform(0.0, 2.0 * np.pi, (k, 3))
    weight = Range(m.component_weight, "manipulation.component_weight")
    weights = rng.uniform(*weight, (k, 2)) * np.array(
        [1.0, timeline.DrawWork("elongation")]
    )
    heading = rng.uniform(0.0, np.pi)
    c, s = math.cos(heading), math.sin(heading)
    # Along-stroke and across-stroke amplitudes, turned to the heading.
    horizontal = np.column_stack(
        [c * weights[:, 0] - s * weights[:, 1], s * weights[:, 0] + c * weights[:, 1]]
    )
    vertical = (
        m.vertical_share * np.abs(weights[:, :1]) * rng.choice([-1.0, 1.0], (k, 1))
    )
    unit = Stroke(t0, T, np.hstack([horizontal, vertical]), frequencies, phases, m.fade)
    t = np.linspace(t0, t0 + T, max(64, int(100 * T)))
    p = unit.Displacement(t)
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1).max() / (t[1] - t[0])
    scale = min(
        timeline.DrawWork("peak_speed") / speed,
        timeline.DrawWork("extent") / np.abs(p).max(),
    )
    unit.amplitudes = scale * unit.amplitudes
    return unit


def _MoveTo(
    timeline: Timeline,
    hand: str,
    t0: float,
    target: np.ndarray,
    duration: str = "approach_duration",
) -> Move:
    """Adds a plain, slightly bowed move of the hand to `target` from t0."""
    delta = target - timeline.position[hand]
    bow = timeline.params.manipulation.move_bow * np.linalg.norm(delta)
    bow = bow * timeline.rng.normal(size=3)
    return timeline.Add(hand, Move(t0, timeline.DrawWork(duration), delta, bow))


def _Pause(timeline: Timeline, hand: str, t0: float, duration: float) -> None:
    """Adds a pause between bursts: the hand drifts a little."""
    m = timeline.params.manipulation
    drift = timeline.rng.normal(size=3) * np.array([1.0, 1.0, m.pause_vertical_share])
    drift *= timeline.DrawWork("pause_drift") / max(np.linalg.norm(drift), 1e-9)
    timeline.Add(hand, Move(t0, duration, drift, np.zeros(3)))


def PlanManipulation(
    timeline: Timeline, spec: TrialSpec, onset: float, lift: float
) -> _Planned:
    """In-place work: to a work point, bursts of strokes and pauses (the
    work point sometimes shifts), back to rest."""
    hand, m = spec.hand, timeline.params.manipulation
    end = onset + timeline.DrawWork("duration")
    work = WorkPoint(timeline, hand)
    t = _MoveTo(timeline, hand, onset, work).t1
    return_time = 0.5 * sum(Range(m.approach_duration, "approach_duration"))
    while True:
        t = timeline.Add(hand, StrokeBurst(timeline, t)).t1
        pause = timeline.DrawWork("pause_duration")
        if t + pause + return_time >= end:
            break
        if timeline.rng.random() < m.shift_probability:
            work = WorkPoint(timeline, hand, near=timeline.position[hand])
            t = _MoveTo(timeline, hand, t, work, "shift_duration").t1
        _Pause(timeline, hand, t, pause)
        t += pause
    contact = _MoveTo(timeline, hand, t, timeline.RestPoint(hand)).t1
    truth = IdleTruth(timeline, "manipulation", hand, contact - onset)
    return _Planned(truth, onset, contact, contact)


def PlanRest(
    timeline: Timeline, spec: TrialSpec, onset: float, lift: float
) -> _Planned:
    """The hands still, from the trial's start."""
    start = timeline.time
    end = start + timeline.Draw("idle_duration")
    truth = IdleTruth(timeline, "rest", spec.hand, end - start)
    return _Planned(truth, start, end, end)


PLANNERS: dict[str, Callable[[Timeline, TrialSpec, float, float], _Planned]] = {
    "reach": PlanReach,
    "empty_reach": PlanEmptyReach,
    "manipulation": PlanManipulation,
    "rest": PlanRest,
}
"""The planner of each trial kind (recording.TRIAL_KINDS)."""


def PlanTrial(timeline: Timeline, spec: TrialSpec) -> Segment:
    """Plans one trial after the timeline's end, with its kind's planner."""
    start = timeline.time
    onset = start + timeline.RestDuration()
    lift = timeline.participant.lift * timeline.Draw("lift_scale")
    planned = PLANNERS[spec.kind](timeline, spec, onset, lift)
    timeline.time = planned.end
    reach = spec.kind == "reach"
    trial = Trial(
        hand=spec.hand,
        target=spec.target if reach else None,
        grip=spec.grip if reach else None,
        executed=planned.executed,
        start_time=start,
        onset_time=planned.onset,
        contact_time=planned.contact,
        end_time=planned.end,
        kind=spec.kind,
        camera_side=spec.camera_side,
        participant=timeline.participant.participant_id,
    )
    return Segment(spec, trial, planned.truth, planned.grasp_window)
