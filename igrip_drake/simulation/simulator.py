"""Seeded simulation of human reach-to-grasp sessions (BENCHMARK.md §2).

A session is a sequence of trials on one timeline. Each trial starts with the
hands at rest; the trial's hand rests, reaches for the target (asymmetric
minimum-jerk transport along a bowed, lifted path, sometimes with a corrective
sub-movement), holds at contact (executed grasp) or stops 1-3 cm short and
pauses (simulated grasp), and returns to rest. Idle segments (rest, in-place
manipulation, reaches to empty table space) carry no target. The other hand
rests all along. The hand point is measured as a stereo camera would: 30 fps
with timestamp jitter and latency, range-dependent depth noise, correlated
noise, outliers and dropout bursts (worse for the hand on the far side of the
camera and near the grasp); object poses at a lower rate, noisy, sometimes
missed.

World frame W: the table surface is z = 0, the participant sits at -y facing
+y, x points to the participant's right. Everything is SI (m, s); angles in
parameters are in degrees where the name says so.

The same seed gives the same session, bit for bit: every random draw comes
from sub-streams of `np.random.SeedSequence(seed)`, in a fixed order.
"""

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from scipy.signal import lfilter
from scipy.spatial.transform import Rotation
from scipy.special import beta as beta_function
from scipy.special import betainc

from igrip_drake.estimator.objects import GRIPS, PlacedObject
from igrip_drake.inputs.recording import (
    CAMERA_SIDES,
    HANDS,
    TRIAL_KINDS,
    Recording,
    Trial,
)


def _Pair(low: float, high: float):
    return dataclasses.field(default_factory=lambda: [low, high])


def _Vector3(x: float, y: float, z: float):
    return dataclasses.field(default_factory=lambda: [x, y, z])


@dataclasses.dataclass
class TrialSpec:
    """One trial of a session.

    Attributes:
      hand: "left" or "right".
      target: the target object's name; empty for an idle segment.
      grip: "palmar" or "pinch"; empty for an idle segment.
      executed: True when the grasp is executed (the hand goes to contact),
        False for a simulated grasp (the hand approaches as if to grasp and
        stops short, no contact). Ignored for idle segments.
      kind: "reach", or an idle segment: "rest" (hands still), "manipulation"
        (small in-place hand motions), "empty_reach" (a reach to empty table
        space).
      camera_side: which stereo camera films the trial, "left" or "right";
        the hand on the other side is seen worse.
    """

    hand: str = "right"
    target: str = ""
    grip: str = ""
    executed: bool = True
    kind: str = "reach"
    camera_side: str = "right"


@dataclasses.dataclass
class ParticipantParams:
    """Ranges [low, high] from which a participant's characteristics are drawn.

    Each participant draws every characteristic once, uniformly in its range
    (see `Participant` for the meaning of each). Defaults follow BENCHMARK.md
    §2; the fractions are kept a little inside the published ranges so that
    the realised, random fractions of a session fall inside them. The pace
    (median duration, speed and duration limits) comes from the
    participant's speed regime (`SpeedRegimes`).
    """

    duration_cv: list[float] = _Pair(0.14, 0.18)
    peak_time_fraction: list[float] = _Pair(0.37, 0.43)
    bow_fraction: list[float] = _Pair(0.05, 0.10)
    lift: list[float] = _Pair(0.02, 0.05)
    correction_probability: list[float] = _Pair(0.15, 0.25)
    start_jitter: list[float] = _Pair(0.01, 0.02)
    rest_duration: list[float] = _Pair(0.45, 0.85)
    lateral_noise: list[float] = _Pair(0.003, 0.008)
    depth_noise_fraction: list[float] = _Pair(0.01, 0.02)
    noise_correlation_time: list[float] = _Pair(0.05, 0.2)
    outlier_fraction: list[float] = _Pair(0.025, 0.045)
    dropout_fraction: list[float] = _Pair(0.015, 0.04)
    latency: list[float] = _Pair(0.045, 0.085)
    object_position_noise: list[float] = _Pair(0.01, 0.02)
    object_rotation_noise_deg: list[float] = _Pair(2.0, 5.0)
    object_miss_probability: list[float] = _Pair(0.02, 0.08)


@dataclasses.dataclass
class Participant:
    """One simulated participant's characteristics (drawn by DrawParticipant).

    Attributes:
      participant_id: identifier written into the trials' ground truth.
      regime: the speed regime ("slow", "ordinary" or "fast"; see
        `SpeedRegimes`) the pace is drawn from.
      duration_median: median transport time (s) of a reach of
        `ReachSimulatorParams.reference_distance`, drawn from the regime.
      duration_cv: spread of transport times (the log-normal's CV).
      peak_time_fraction: mean time of the speed peak, as a fraction of the
        movement time.
      bow_fraction: largest lateral bow of the path, as a fraction of the
        distance (each trial: 60-100 % of it, random side).
      lift: typical rise of the path above the straight line (m).
      correction_probability: share of reaches with a corrective sub-movement.
      start_jitter: RMS horizontal offset of the start from the rest point (m).
      rest_duration: mean rest before a reach (s); trials vary by +-0.15 s.
      lateral_noise: sigma of the hand-point noise across the line of sight (m).
      depth_noise_fraction: sigma along the line of sight, fraction of range.
      noise_correlation_time: time constant of the AR(1) noise (s).
      outlier_fraction: share of hand frames that are outliers.
      dropout_fraction: share of hand frames that are missing (bursts).
      latency: capture-to-availability delay (s), before jitter.
      object_position_noise: RMS of the object position error (m).
      object_rotation_noise_deg: RMS of the object rotation error (deg).
      object_miss_probability: chance that a detection misses an object.
    """

    participant_id: str = "P01"
    regime: str = "ordinary"
    duration_median: float = 0.9
    duration_cv: float = 0.15
    peak_time_fraction: float = 0.4
    bow_fraction: float = 0.075
    lift: float = 0.035
    correction_probability: float = 0.2
    start_jitter: float = 0.015
    rest_duration: float = 0.65
    lateral_noise: float = 0.005
    depth_noise_fraction: float = 0.015
    noise_correlation_time: float = 0.1
    outlier_fraction: float = 0.035
    dropout_fraction: float = 0.03
    latency: float = 0.065
    object_position_noise: float = 0.015
    object_rotation_noise_deg: float = 3.5
    object_miss_probability: float = 0.05


SPEED_REGIMES = ("slow", "ordinary", "fast")
"""The participants' paces (BENCHMARK.md §2), slowest first."""


@dataclasses.dataclass
class SpeedRegime:
    """The pace of one kind of mover.

    Attributes:
      duration_median: [low, high] of a participant's median transport time
        (s) at `ReachSimulatorParams.reference_distance`.
      peak_speed_limits: [min, max] peak speed (m/s) of the main
        sub-movement; its duration is stretched or shortened to stay inside.
      duration_limits: [min, max] transport time (s); applied after the peak
        speed limits, so a very long reach of a slow mover may peak a little
        above its speed limit rather than last longer.
      return_duration: [min, max] duration (s) of the return to rest.
    """

    duration_median: list[float] = _Pair(0.85, 1.05)
    peak_speed_limits: list[float] = _Pair(0.5, 1.0)
    duration_limits: list[float] = _Pair(0.6, 1.5)
    return_duration: list[float] = _Pair(0.7, 1.0)


def _Slow() -> SpeedRegime:
    return SpeedRegime(
        duration_median=[1.15, 1.45],
        peak_speed_limits=[0.3, 0.5],
        duration_limits=[0.9, 1.8],
        return_duration=[1.0, 1.4],
    )


def _Fast() -> SpeedRegime:
    return SpeedRegime(
        duration_median=[0.55, 0.65],
        peak_speed_limits=[1.0, 1.3],
        duration_limits=[0.6, 1.0],
        return_duration=[0.55, 0.75],
    )


@dataclasses.dataclass
class SpeedRegimes:
    """Slow, ordinary and fast movers (BENCHMARK.md §2).

    Unhurried and impaired people reach slowly (peak speeds 0.3-0.5 m/s,
    0.9-1.8 s for 0.2-0.3 m), others at 1 m/s and more; the ordinary pace
    lies between.

    Attributes:
      slow: peak speeds 0.3-0.5 m/s, 0.9-1.8 s.
      ordinary: peak speeds 0.5-1.0 m/s, 0.6-1.5 s.
      fast: peak speeds 1.0-1.3 m/s, 0.6-1.0 s.
    """

    slow: SpeedRegime = dataclasses.field(default_factory=_Slow)
    ordinary: SpeedRegime = dataclasses.field(default_factory=SpeedRegime)
    fast: SpeedRegime = dataclasses.field(default_factory=_Fast)

    def Get(self, name: str) -> SpeedRegime:
        """The regime called `name` (one of SPEED_REGIMES)."""
        if name not in SPEED_REGIMES:
            raise ValueError(
                f"unknown speed regime {name!r} (expected one of {SPEED_REGIMES})"
            )
        return getattr(self, name)


@dataclasses.dataclass
class ManipulationParams:
    """In-place work at the table (writing, cutting, drawing): the idle kind
    "manipulation".

    The hand moves from rest to a work point on the table some way from the
    objects, works there in bursts of strokes separated by pauses, sometimes
    shifts the work point a little (moving the paper), and returns to rest.
    A stroke burst is a band-limited random walk: per horizontal axis, a sum
    of sinusoids of random frequencies, amplitudes and phases (a
    Lissajous-like figure whose heading keeps changing), along a random main
    direction (elongated for cutting-like strokes), with a small vertical
    part, faded in and out; it is scaled to the burst's peak speed, within
    its extent.

    Attributes:
      duration: [min, max] duration (s) of a manipulation segment.
      object_distance: [min, max] distance (m) of the work point from the
        nearest object's bounding cylinder.
      work_height: [min, max] height (m) of the hand point above the table.
      work_area: [lateral, forward] half-width and depth (m) of the region,
        in front of the hand's rest point, where work points are drawn.
      approach_duration: [min, max] duration (s) of the moves from rest to the
        work point and back.
      burst_duration: [min, max] duration (s) of a burst of strokes.
      pause_duration: [min, max] duration (s) of a pause between bursts.
      pause_drift: [min, max] drift (m) of the hand during a pause.
      peak_speed: [min, max] peak speed (m/s) of a burst.
      extent: [min, max] largest excursion (m) of a burst from the work point,
        per axis.
      frequency: [min, max] frequencies (Hz) of the strokes' components.
      components: sinusoids per axis.
      elongation: [min, max] ratio of the across- to the along-stroke
        amplitude (small: back-and-forth cutting; 1: round drawing).
      vertical_share: vertical amplitude relative to the horizontal one.
      fade: time (s) over which a burst fades in and out.
      shift_probability: chance that the work point shifts after a burst.
      shift_distance: [min, max] length (m) of such a shift.
      shift_duration: [min, max] duration (s) of a shift.
    """

    duration: list[float] = _Pair(50.0, 70.0)
    object_distance: list[float] = _Pair(0.15, 0.25)
    work_height: list[float] = _Pair(0.02, 0.06)
    work_area: list[float] = _Pair(0.2, 0.3)
    approach_duration: list[float] = _Pair(0.8, 1.4)
    burst_duration: list[float] = _Pair(1.5, 5.0)
    pause_duration: list[float] = _Pair(0.3, 1.5)
    pause_drift: list[float] = _Pair(0.0, 0.01)
    peak_speed: list[float] = _Pair(0.2, 0.4)
    extent: list[float] = _Pair(0.015, 0.04)
    frequency: list[float] = _Pair(0.5, 2.5)
    components: int = 3
    elongation: list[float] = _Pair(0.15, 1.0)
    vertical_share: float = 0.15
    fade: float = 0.25
    shift_probability: float = 0.2
    shift_distance: list[float] = _Pair(0.02, 0.06)
    shift_duration: list[float] = _Pair(0.4, 0.8)


@dataclasses.dataclass
class MeasurementParams:
    """How the hand point and the object poses are measured.

    Attributes:
      frame_rate: nominal camera rate (Hz).
      timestamp_jitter: sigma of the capture-time jitter (s), clipped to
        +-30 % of the frame period.
      latency_jitter: sigma of the half-normal latency jitter (s), clipped
        to 3 sigma; received times are kept monotone.
      field_of_view_deg: full cone angle of each camera; a hand outside it is
        missing.
      far_side_noise_factor: noise multiplier for the hand on the far side of
        the trial's camera.
      far_side_dropout_factor: dropout-rate multiplier for that hand.
      grasp_dropout_factor: dropout-rate multiplier near the grasp
        (occlusion), within `grasp_window` of contact.
      grasp_window: half-width (s) of the window around contact.
      dropout_burst_length: [min, max] frames of one dropout burst.
      outlier_magnitude: [min, max] size (m) of an outlier's error.
      outlier_lateral_share: how much of an outlier's error direction lies
        across the line of sight (0 = pure depth).
      confidence_near, confidence_far: mean tracker confidence of the hand on
        the camera's side and of the other one; `confidence_noise` is its
        sigma (uninformative of outliers, as real trackers often are).
      object_rate: object pose detection rate (Hz).
      object_noise_correlation: correlation of the object pose error from one
        detection to the next.
      object_occlusion_factor: miss-probability multiplier of the target
        while the hand is at it.
    """

    frame_rate: float = 30.0
    timestamp_jitter: float = 0.002
    latency_jitter: float = 0.005
    field_of_view_deg: float = 100.0
    far_side_noise_factor: float = 1.5
    far_side_dropout_factor: float = 2.0
    grasp_dropout_factor: float = 3.0
    grasp_window: float = 0.3
    dropout_burst_length: list[int] = dataclasses.field(default_factory=lambda: [2, 10])
    outlier_magnitude: list[float] = _Pair(0.03, 0.10)
    outlier_lateral_share: float = 0.3
    confidence_near: float = 0.9
    confidence_far: float = 0.75
    confidence_noise: float = 0.05
    object_rate: float = 10.0
    object_noise_correlation: float = 0.5
    object_occlusion_factor: float = 3.0


@dataclasses.dataclass
class ReachSimulatorParams:
    """The simulated scene, task timing and measurement (W frame, SI).

    Attributes:
      participant: ranges of the participants' characteristics.
      regimes: the paces of slow, ordinary and fast movers.
      regime: the regime of a participant drawn without one being named.
      manipulation: the in-place work of a "manipulation" idle segment.
      measurement: the measurement model.
      rest_position_left, rest_position_right: the hand point (palm centre)
        at rest (m).
      camera_position_left, camera_position_right: the stereo cameras (m),
        at shoulder level left and right of the participant.
      camera_target: the point both cameras look at (m).
      reference_distance: reach distance (m) of the participant's median
        duration.
      duration_distance_exponent: transport time grows as distance^this.
      peak_time_jitter: sigma of a trial's speed-peak fraction about the
        participant's; clipped to [0.35, 0.45].
      correction_amplitude: [min, max] error (m) of the main sub-movement in
        a corrected reach (mostly undershoot).
      correction_duration: [min, max] duration (s) of the corrective
        sub-movement.
      correction_overlap: [min, max] time (s) the correction starts before
        the main sub-movement ends.
      palmar_height_fraction: [min, max] height of a palmar grasp point as a
        fraction u of the object's height (0 = base, 1 = top).
      palmar_clearance: [min, max] horizontal distance (m) of the palmar grasp
        point beyond the object's radius.
      pinch_height_fraction: [min, max] u of a pinch grasp point.
      pinch_offset: [min, max] horizontal distance (m) of a pinch grasp point
        from the object's axis, toward the hand.
      approach_angle_jitter_deg: sigma of the approach side about the
        direction from the object to the hand's start (clipped to 2.5 sigma).
      simulated_stop_short: [min, max] distance (m) a simulated grasp stops
        before the grasp point.
      hand_point_offset: [min, max] distance (m) the tracked hand point ends
        short of the grasp point, along the final approach: 0 for a palm
        centre, several centimetres for a wrist point.
      hold_duration: [min, max] hold at contact (s).
      pause_duration: [min, max] pause of a simulated grasp (s).
      return_lift: [min, max] lift (m) of the return path.
      idle_duration: [min, max] duration (s) of a rest.
      empty_reach_distance: [min, max] distance (m) of an empty reach.
      empty_reach_clearance: least distance (m) of an empty reach's path to
        any object's bounding cylinder.
    """

    participant: ParticipantParams = dataclasses.field(
        default_factory=ParticipantParams
    )
    regimes: SpeedRegimes = dataclasses.field(default_factory=SpeedRegimes)
    regime: str = "ordinary"
    manipulation: ManipulationParams = dataclasses.field(
        default_factory=ManipulationParams
    )
    measurement: MeasurementParams = dataclasses.field(
        default_factory=MeasurementParams
    )
    rest_position_left: list[float] = _Vector3(-0.15, -0.12, 0.04)
    rest_position_right: list[float] = _Vector3(0.15, -0.12, 0.04)
    camera_position_left: list[float] = _Vector3(-0.45, -0.35, 0.45)
    camera_position_right: list[float] = _Vector3(0.45, -0.35, 0.45)
    camera_target: list[float] = _Vector3(0.0, 0.1, 0.0)
    reference_distance: float = 0.35
    duration_distance_exponent: float = 0.3
    peak_time_jitter: float = 0.015
    correction_amplitude: list[float] = _Pair(0.01, 0.03)
    correction_duration: list[float] = _Pair(0.15, 0.3)
    correction_overlap: list[float] = _Pair(0.03, 0.1)
    palmar_height_fraction: list[float] = _Pair(0.35, 0.55)
    palmar_clearance: list[float] = _Pair(0.03, 0.05)
    pinch_height_fraction: list[float] = _Pair(0.9, 1.1)
    pinch_offset: list[float] = _Pair(0.02, 0.05)
    approach_angle_jitter_deg: float = 15.0
    simulated_stop_short: list[float] = _Pair(0.01, 0.03)
    hand_point_offset: list[float] = _Pair(0.0, 0.0)
    hold_duration: list[float] = _Pair(0.3, 0.6)
    pause_duration: list[float] = _Pair(0.3, 0.6)
    return_lift: list[float] = _Pair(0.01, 0.03)
    idle_duration: list[float] = _Pair(3.0, 6.0)
    empty_reach_distance: list[float] = _Pair(0.2, 0.4)
    empty_reach_clearance: float = 0.15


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
class SimulatedSession:
    """A simulated recording with what the measurement hides.

    Attributes:
      recording: what a tracker would have written (measured streams and the
        ground-truth trials).
      participant: the participant's characteristics.
      true_hands: hand -> (N, 3) noise-free p_WH at the capture times.
      outliers: hand -> (N,) bool, frames whose measurement is an outlier.
      dropouts: hand -> (N,) bool, frames where the hand is missing.
      trials: one TrialTruth per trial.
    """

    recording: Recording
    participant: Participant
    true_hands: dict[str, np.ndarray]
    outliers: dict[str, np.ndarray]
    dropouts: dict[str, np.ndarray]
    trials: list[TrialTruth]


def DefaultSessionTrials() -> list[TrialSpec]:
    """The demo session: 8 executed reaches and one rest (about 30 s).

    Every object once with each grip; hands alternate so that each hand does
    both grips.
    """
    reaches = [
        ("right", "006_mustard_bottle", "pinch"),
        ("left", "003_cracker_box", "palmar"),
        ("right", "005_tomato_soup_can", "palmar"),
        ("left", "021_bleach_cleanser", "pinch"),
        ("right", "021_bleach_cleanser", "palmar"),
        ("left", "005_tomato_soup_can", "pinch"),
        ("right", "003_cracker_box", "pinch"),
        ("left", "006_mustard_bottle", "palmar"),
    ]
    trials = [TrialSpec(hand=h, target=o, grip=g) for h, o, g in reaches]
    trials.insert(4, TrialSpec(hand="right", kind="rest"))
    return trials


# --- Parameter checks. ---


def _Range(values: Sequence[float], name: str) -> tuple[float, float]:
    if len(values) != 2 or not values[0] <= values[1]:
        raise ValueError(f"{name} must be a range [low, high], got {list(values)}")
    return float(values[0]), float(values[1])


def _Point(values: Sequence[float], name: str) -> np.ndarray:
    if len(values) != 3:
        raise ValueError(f"{name} must be [x, y, z], got {list(values)}")
    return np.array(values, dtype=float)


def _CheckTrialSpec(spec: TrialSpec, index: int, names: Sequence[str]) -> None:
    where = f"trial {index} ({spec.kind} {spec.hand} {spec.target or '-'})"
    if spec.hand not in HANDS:
        raise ValueError(f"{where}: unknown hand {spec.hand!r} (expected left/right)")
    if spec.kind not in TRIAL_KINDS:
        raise ValueError(
            f"{where}: unknown kind {spec.kind!r} (expected one of {TRIAL_KINDS})"
        )
    if spec.camera_side not in CAMERA_SIDES:
        raise ValueError(
            f"{where}: unknown camera_side {spec.camera_side!r} (expected left/right)"
        )
    if spec.kind == "reach":
        if spec.target not in names:
            raise ValueError(
                f"{where}: unknown target {spec.target!r} (objects: {', '.join(names)})"
            )
        if spec.grip not in GRIPS:
            raise ValueError(
                f"{where}: unknown grip {spec.grip!r} (expected palmar or pinch)"
            )
    elif spec.target or spec.grip:
        raise ValueError(
            f"{where}: an idle segment ({spec.kind}) takes no target and no grip"
        )


def DrawParticipant(
    params: ReachSimulatorParams,
    rng: np.random.Generator,
    participant_id: str = "P01",
    regime: str | None = None,
) -> Participant:
    """Draws a participant's characteristics, uniformly in params' ranges.

    Args:
      regime: the speed regime to draw the pace from (default:
        `params.regime`).
    """
    regime = params.regime if regime is None else regime
    pace = params.regimes.Get(regime)
    values = {}
    for field in dataclasses.fields(ParticipantParams):
        low, high = _Range(getattr(params.participant, field.name), field.name)
        values[field.name] = float(rng.uniform(low, high))
    median = float(rng.uniform(*_Range(pace.duration_median, "duration_median")))
    return Participant(
        participant_id=participant_id,
        regime=regime,
        duration_median=median,
        **values,
    )


# --- Kinematics. ---

_SIGMA_GRID = np.linspace(0.0, 1.0, 257)


@dataclasses.dataclass
class _Move:
    """A smooth displacement of a hand: from 0 to `delta` over [t0, t0 + T].

    The path is P(s) = delta s + bow 4 s (1 - s), s in [0, 1] (a parabola
    through both ends, bulging by `bow` at its middle). The speed along the
    path follows the beta profile v ~ tau^a (1 - tau)^b (minimum jerk for
    a = b = 2): the travelled arc-length fraction is the regularised
    incomplete beta function I_tau(a + 1, b + 1).
    """

    t0: float
    T: float
    delta: np.ndarray
    bow: np.ndarray
    a: float = 2.0
    b: float = 2.0

    def __post_init__(self):
        s = _SIGMA_GRID
        tangent = self.delta + np.outer(4.0 * (1.0 - 2.0 * s), self.bow)
        speed = np.linalg.norm(tangent, axis=1)
        arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]))])
        arc *= s[1] - s[0]
        self.length = float(arc[-1])
        self._arc_fraction = arc / self.length if self.length > 0 else s

    @property
    def t1(self) -> float:
        return self.t0 + self.T

    def Displacement(self, t: np.ndarray) -> np.ndarray:
        tau = np.clip((t - self.t0) / self.T, 0.0, 1.0)
        fraction = betainc(self.a + 1.0, self.b + 1.0, tau)
        s = np.interp(fraction, self._arc_fraction, _SIGMA_GRID)
        return np.outer(s, self.delta) + np.outer(4.0 * s * (1.0 - s), self.bow)


class _Stroke:
    """A burst of in-place strokes about the hand's position: zero net
    displacement, over [t0, t0 + T].

    Displacement(t) = w(t) sum_k A_k sin(2 pi f_k (t - t0) + phi_k) per axis,
    with w a smooth fade in and out (so position and speed are continuous).
    """

    def __init__(
        self,
        t0: float,
        T: float,
        amplitudes: np.ndarray,
        frequencies: np.ndarray,
        phases: np.ndarray,
        fade: float,
    ):
        self.t0, self.T = t0, T
        self.amplitudes = amplitudes  # (K, 3)
        self.frequencies = frequencies  # (K, 3)
        self.phases = phases  # (K, 3)
        self.fade = min(fade, 0.5 * T)
        self.delta = np.zeros(3)

    @property
    def t1(self) -> float:
        return self.t0 + self.T

    def Displacement(self, t: np.ndarray) -> np.ndarray:
        u = np.asarray(t, dtype=float)[:, None, None] - self.t0
        waves = self.amplitudes * np.sin(
            2.0 * np.pi * self.frequencies * u + self.phases
        )
        r = np.clip(np.minimum(u[:, 0, 0], self.T - u[:, 0, 0]) / self.fade, 0, 1)
        fade = r * r * r * (10.0 - 15.0 * r + 6.0 * r * r)  # smootherstep
        return fade[:, None] * waves.sum(axis=1)


def _PeakSpeedFactor(a: float, b: float) -> float:
    """max over tau of the beta profile, normalised to unit distance and time."""
    f = a / (a + b)
    return float(f**a * (1.0 - f) ** b / beta_function(a + 1.0, b + 1.0))


def _EvaluatePath(p_initial: np.ndarray, moves: list[_Move], t: np.ndarray):
    """p_WH at the sorted times t: the initial point plus all displacements."""
    p = np.tile(p_initial, (len(t), 1))
    steps = np.zeros((len(t) + 1, 3))
    for move in moves:
        i0 = np.searchsorted(t, move.t0, side="left")
        i1 = np.searchsorted(t, move.t1, side="left")
        if i1 > i0:
            p[i0:i1] += move.Displacement(t[i0:i1])
        steps[i1] += move.delta
    return p + np.cumsum(steps, axis=0)[:-1]


def _HorizontalNormal(delta: np.ndarray) -> np.ndarray:
    """Unit horizontal vector to the left of the horizontal part of delta."""
    n = np.array([-delta[1], delta[0], 0.0])
    norm = np.linalg.norm(n)
    return n / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])


def _VerticalBow(delta: np.ndarray, lift: float, rise_early: bool) -> float:
    """The vertical bow of a reach: a natural lift above the straight line.

    Reaching for a higher point from above (a pinch at a cap), the hand also
    rises early and comes down onto it: delta_z s + (delta_z / 4) 4 s (1 - s)
    is delta_z (1 - (1 - s)^2).
    """
    return lift + (0.25 * max(float(delta[2]), 0.0) if rise_early else 0.0)


def _CylinderDistance(points: np.ndarray, placed: PlacedObject) -> np.ndarray:
    """Distance (m) of W points to an object's bounding cylinder (0 inside)."""
    X_WR = np.asarray(placed.X_WR)
    p_R = (np.atleast_2d(points) - X_WR[:3, 3]) @ X_WR[:3, :3]
    model = placed.model
    radial = np.maximum(np.hypot(p_R[:, 0], p_R[:, 1]) - model.radius, 0.0)
    axial = np.maximum(
        np.maximum(model.z_min_R - p_R[:, 2], p_R[:, 2] - model.z_max_R), 0.0
    )
    return np.hypot(radial, axial)


def _GraspPoint(
    placed: PlacedObject,
    grip: str,
    p_start: np.ndarray,
    params: ReachSimulatorParams,
    rng: np.random.Generator,
) -> np.ndarray:
    """p_WG, the hand point of the grasp, on the side facing the start."""
    X_WR = np.asarray(placed.X_WR)
    model = placed.model
    p_R = X_WR[:3, :3].T @ (p_start - X_WR[:3, 3])
    side = math.atan2(p_R[1], p_R[0]) if np.hypot(p_R[0], p_R[1]) > 1e-6 else 0.0
    jitter = float(np.clip(rng.standard_normal(), -2.5, 2.5))
    side += math.radians(params.approach_angle_jitter_deg) * jitter
    direction = np.array([math.cos(side), math.sin(side)])
    if grip == "palmar":
        u = rng.uniform(
            *_Range(params.palmar_height_fraction, "palmar_height_fraction")
        )
        r = model.radius + rng.uniform(
            *_Range(params.palmar_clearance, "palmar_clearance")
        )
    else:
        u = rng.uniform(*_Range(params.pinch_height_fraction, "pinch_height_fraction"))
        r = rng.uniform(*_Range(params.pinch_offset, "pinch_offset"))
    p_RG = np.array([*(r * direction), model.z_min_R + u * model.height])
    return X_WR[:3, :3] @ p_RG + X_WR[:3, 3]


@dataclasses.dataclass
class _Segment:
    """A planned trial: ground truth, the active hand's moves and truth."""

    spec: TrialSpec
    trial: Trial
    truth: TrialTruth
    grasp_window: tuple[float, float] | None  # times when the hand is at the object


class _Planner:
    """Plans the trials of a session, one after another, on one timeline."""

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
        self.rng = rng
        self.rest = {
            "left": _Point(params.rest_position_left, "rest_position_left"),
            "right": _Point(params.rest_position_right, "rest_position_right"),
        }
        self.initial = {h: self._RestPoint(h) for h in HANDS}
        self.position = dict(self.initial)
        self.moves: dict[str, list[_Move]] = {h: [] for h in HANDS}
        self.time = 0.0

    def _Uniform(self, name: str) -> float:
        return float(self.rng.uniform(*_Range(getattr(self.params, name), name)))

    def _RestPoint(self, hand: str) -> np.ndarray:
        jitter = self.participant.start_jitter / math.sqrt(2.0)
        offset = self.rng.normal(0.0, [jitter, jitter, 0.002])
        return self.rest[hand] + offset

    def _RestDuration(self) -> float:
        mean = self.participant.rest_duration
        return max(0.3, min(1.0, mean + self.rng.uniform(-0.15, 0.15)))

    def _Add(self, hand: str, move: _Move) -> _Move:
        self.moves[hand].append(move)
        self.position[hand] = self.position[hand] + move.delta
        return move

    def _Transport(
        self, hand: str, t0: float, end: np.ndarray, lift: float, rise_early: bool
    ) -> tuple[float, list[_Move], bool, float]:
        """Adds the reach from the hand's position to `end`, starting at t0.

        Returns the transport time, its moves, whether it was corrected and
        the signed bow fraction.
        """
        params, participant, rng = self.params, self.participant, self.rng
        start = self.position[hand]
        corrected = rng.random() < participant.correction_probability
        error = np.zeros(3)
        extension = 0.0
        if corrected:
            amplitude = self._Uniform("correction_amplitude")
            direction = (end - start) / np.linalg.norm(end - start)
            sign = -1.0 if rng.random() < 0.75 else 1.0  # mostly undershoot
            error = amplitude * (
                sign * rng.uniform(0.6, 1.0) * direction + rng.normal(0.0, 0.3, 3)
            )
            correction_duration = self._Uniform("correction_duration")
            overlap = self._Uniform("correction_overlap")
            extension = correction_duration - overlap
        primary_end = end + error
        delta = primary_end - start
        distance = float(np.linalg.norm(end - start))

        bow_fraction = participant.bow_fraction * rng.uniform(0.6, 1.0)
        bow_fraction *= 1.0 if rng.random() < 0.5 else -1.0
        bow = bow_fraction * np.linalg.norm(delta) * _HorizontalNormal(delta)
        bow[2] += _VerticalBow(delta, lift, rise_early)

        # Transport time: log-normal about the participant's median, longer for
        # longer distances.
        pace = params.regimes.Get(participant.regime)
        low, high = _Range(pace.duration_limits, "duration_limits")
        sigma = math.sqrt(math.log(1.0 + participant.duration_cv**2))
        total = (
            participant.duration_median
            * (distance / params.reference_distance)
            ** params.duration_distance_exponent
        )
        total = float(
            np.clip(total * math.exp(sigma * rng.standard_normal()), low, high)
        )
        fraction = participant.peak_time_fraction + params.peak_time_jitter * (
            rng.standard_normal()
        )
        fraction = float(np.clip(fraction, 0.355, 0.445))
        if corrected:
            # The correction overlaps the main sub-movement's end enough that
            # the speed peak stays at `fraction` of the whole transport.
            extension = min(
                correction_duration - overlap, total * (1.0 - 2.0 * fraction)
            )
            overlap = correction_duration - extension

        def Primary(T: float) -> _Move:
            a = 4.0 * min(fraction * (T + extension) / T, 0.5)
            return _Move(t0, T, delta, bow, a=a, b=4.0 - a)

        primary = Primary(total - extension)
        # Keep the peak speed of the main sub-movement within limits, then the
        # transport time.
        v_low, v_high = _Range(pace.peak_speed_limits, "peak_speed_limits")
        factor = _PeakSpeedFactor(primary.a, primary.b) * primary.length
        T = float(np.clip(primary.T, factor / v_high, factor / v_low))
        T = float(np.clip(T, low - extension, high - extension))
        if T != primary.T:
            primary = Primary(T)
        moves = [self._Add(hand, primary)]
        if corrected:
            moves.append(
                self._Add(
                    hand,
                    _Move(
                        primary.t1 - overlap, correction_duration, -error, np.zeros(3)
                    ),
                )
            )
        return moves[-1].t1 - t0, moves, corrected, bow_fraction

    def _Return(self, hand: str, t0: float) -> float:
        """Adds the return to (a new jittered) rest; returns its end time."""
        target = self._RestPoint(hand)
        delta = target - self.position[hand]
        bow = 0.3 * self.participant.bow_fraction * np.linalg.norm(delta)
        bow = bow * self.rng.choice([-1.0, 1.0]) * _HorizontalNormal(delta)
        bow[2] += self._Uniform("return_lift")
        pace = self.params.regimes.Get(self.participant.regime)
        duration = float(
            self.rng.uniform(*_Range(pace.return_duration, "return_duration"))
        )
        move = self._Add(hand, _Move(t0, duration, delta, bow))
        return move.t1

    def _Truth(
        self,
        kind: str,
        hand: str,
        onset: float,
        duration: float,
        moves: list[_Move],
        grasp_point: np.ndarray,
        corrected: bool,
        bow_fraction: float,
    ) -> TrialTruth:
        t = np.linspace(onset, onset + duration, 601)
        p = _EvaluatePath(np.zeros(3), moves, t)
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / (t[1] - t[0])
        k = int(np.argmax(speed))
        start = self.position[hand] - sum(m.delta for m in moves)
        end = self.position[hand].copy()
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

    def _IdleTruth(self, kind: str, hand: str, duration: float) -> TrialTruth:
        nan3 = np.full(3, np.nan)
        p = self.position[hand].copy()
        return TrialTruth(
            kind,
            p,
            p,
            nan3,
            0.0,
            0.0,
            duration,
            math.nan,
            math.nan,
            False,
            0.0,
            math.nan,
        )

    def Plan(self, spec: TrialSpec) -> _Segment:
        hand, start = spec.hand, self.time
        onset = start + self._RestDuration()
        grasp_window = None
        lift = self.participant.lift * self.rng.uniform(0.7, 1.3)
        if spec.kind == "reach":
            placed = self.objects[spec.target]
            grasp_point = _GraspPoint(
                placed, spec.grip, self.position[hand], self.params, self.rng
            )
            end = grasp_point
            rise_early = spec.grip == "pinch"
            short = self._Uniform("hand_point_offset")
            if not spec.executed:
                short += self._Uniform("simulated_stop_short")
            if short > 0.0:
                # Stop short along the final approach direction.
                delta = grasp_point - self.position[hand]
                bow_z = _VerticalBow(delta, lift, rise_early)
                approach = delta - 4.0 * np.array([0.0, 0.0, bow_z])
                approach /= np.linalg.norm(approach)
                end = grasp_point - short * approach
            duration, moves, corrected, bow = self._Transport(
                hand, onset, end, lift, rise_early
            )
            contact = onset + duration
            truth = self._Truth(
                "reach", hand, onset, duration, moves, grasp_point, corrected, bow
            )
            hold = self._Uniform("hold_duration" if spec.executed else "pause_duration")
            window = self.params.measurement.grasp_window
            grasp_window = (contact - window, contact + max(window, hold))
            end_time = self._Return(hand, contact + hold)
            executed = spec.executed
        elif spec.kind == "empty_reach":
            end = self._EmptyLocation(hand)
            duration, moves, corrected, bow = self._Transport(
                hand, onset, end, lift, False
            )
            truth = self._Truth(
                "empty_reach",
                hand,
                onset,
                duration,
                moves,
                np.full(3, np.nan),
                corrected,
                bow,
            )
            end_time = self._Return(
                hand, onset + duration + self._Uniform("hold_duration")
            )
            contact = end_time
            executed = None
        elif spec.kind == "manipulation":
            contact = self._Manipulation(hand, onset)
            truth = self._IdleTruth("manipulation", hand, contact - onset)
            end_time = contact
            executed = None
        else:  # rest
            onset = start
            contact = end_time = start + self._Uniform("idle_duration")
            truth = self._IdleTruth("rest", hand, contact - onset)
            executed = None
        self.time = end_time
        trial = Trial(
            hand=hand,
            target=spec.target if spec.kind == "reach" else None,
            grip=spec.grip if spec.kind == "reach" else None,
            executed=executed,
            start_time=start,
            onset_time=onset,
            contact_time=contact,
            end_time=end_time,
            kind=spec.kind,
            camera_side=spec.camera_side,
            participant=self.participant.participant_id,
        )
        return _Segment(spec, trial, truth, grasp_window)

    def _EmptyLocation(self, hand: str) -> np.ndarray:
        """A table location within reach, clear of every object."""
        rng, start = self.rng, self.position[hand]
        outward = 1.0 if hand == "right" else -1.0
        n = 128
        distance = rng.uniform(*_Range(self.params.empty_reach_distance, "d"), n)
        angle = np.radians(rng.uniform(-60.0, 100.0, n))
        ends = np.column_stack(
            [
                start[0] + outward * distance * np.sin(angle),
                start[1] + distance * np.cos(angle),
                rng.uniform(0.03, 0.06, n),
            ]
        )
        s = np.linspace(0.0, 1.0, 21)
        path = start + s[None, :, None] * (ends - start)[:, None, :]  # (n, 21, 3)
        clearance = np.full(n, np.inf)
        for placed in self.objects.values():
            d = _CylinderDistance(path.reshape(-1, 3), placed).reshape(n, len(s))
            clearance = np.minimum(clearance, d.min(axis=1))
        ok = np.flatnonzero(
            (clearance >= self.params.empty_reach_clearance) & (ends[:, 1] > -0.3)
        )
        if len(ok) == 0:
            raise ValueError(
                f"no empty table location within reach of the {hand} hand at least"
                f" {self.params.empty_reach_clearance} m from every object"
            )
        return ends[ok[0]]

    def _Pick(self, name: str) -> float:
        """A uniform draw in a range of the manipulation parameters."""
        values = getattr(self.params.manipulation, name)
        return float(self.rng.uniform(*_Range(values, f"manipulation.{name}")))

    def _WorkPoints(self, hand: str, n: int) -> tuple[np.ndarray, np.ndarray]:
        """n candidate work points in front of the hand's rest point, and how
        far each is from the nearest object's bounding cylinder."""
        rng, m = self.rng, self.params.manipulation
        lateral, forward = _Range(m.work_area, "manipulation.work_area")
        outward = 1.0 if hand == "right" else -1.0
        rest = self.rest[hand]
        points = np.column_stack(
            [
                rest[0] + outward * rng.uniform(-lateral, lateral, n),
                rest[1] + rng.uniform(0.0, forward, n),
                rng.uniform(*_Range(m.work_height, "manipulation.work_height"), n),
            ]
        )
        distance = np.full(n, np.inf)
        for placed in self.objects.values():
            distance = np.minimum(distance, _CylinderDistance(points, placed))
        return points, distance

    def _WorkPoint(self, hand: str, near: np.ndarray | None = None) -> np.ndarray:
        """A work point at the manipulation's distance from the objects (the
        one nearest that distance if none is in range); within the shift
        distance of `near` when given."""
        m = self.params.manipulation
        low, high = _Range(m.object_distance, "manipulation.object_distance")
        points, distance = self._WorkPoints(hand, 256)
        miss = np.maximum(low - distance, 0.0) + np.maximum(distance - high, 0.0)
        if near is not None:
            shift = np.linalg.norm((points - near)[:, :2], axis=1)
            s_low, s_high = _Range(m.shift_distance, "manipulation.shift_distance")
            miss += 10.0 * (
                np.maximum(s_low - shift, 0) + np.maximum(shift - s_high, 0)
            )
        return points[int(np.argmin(miss))]

    def _Burst(self, t0: float) -> _Stroke:
        """A burst of strokes starting at t0 (see ManipulationParams)."""
        rng, m = self.rng, self.params.manipulation
        k = int(m.components)
        T = self._Pick("burst_duration")
        frequencies = rng.uniform(
            *_Range(m.frequency, "manipulation.frequency"), (k, 3)
        )
        phases = rng.uniform(0.0, 2.0 * np.pi, (k, 3))
        weights = rng.uniform(0.3, 1.0, (k, 2)) * np.array(
            [1.0, self._Pick("elongation")]
        )
        heading = rng.uniform(0.0, np.pi)
        c, s = math.cos(heading), math.sin(heading)
        # Along-stroke and across-stroke amplitudes, turned to the heading.
        horizontal = np.column_stack(
            [
                c * weights[:, 0] - s * weights[:, 1],
                s * weights[:, 0] + c * weights[:, 1],
            ]
        )
        vertical = (
            m.vertical_share * np.abs(weights[:, :1]) * rng.choice([-1.0, 1.0], (k, 1))
        )
        unit = _Stroke(
            t0, T, np.hstack([horizontal, vertical]), frequencies, phases, m.fade
        )
        t = np.linspace(t0, t0 + T, max(64, int(100 * T)))
        p = unit.Displacement(t)
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1).max() / (t[1] - t[0])
        scale = min(
            self._Pick("peak_speed") / speed, self._Pick("extent") / np.abs(p).max()
        )
        unit.amplitudes = scale * unit.amplitudes
        return unit

    def _Manipulation(self, hand: str, onset: float) -> float:
        """In-place work at a work point (see ManipulationParams); returns the
        time the hand is back at rest."""
        rng, m = self.rng, self.params.manipulation
        end = onset + self._Pick("duration")
        work = self._WorkPoint(hand)
        move = self._Add(hand, self._Approach(hand, onset, work))
        t = move.t1
        return_time = 0.5 * sum(_Range(m.approach_duration, "approach_duration"))
        while True:
            burst = self._Add(hand, self._Burst(t))
            t = burst.t1
            pause = self._Pick("pause_duration")
            if t + pause + return_time >= end:
                break
            if rng.random() < m.shift_probability:
                work = self._WorkPoint(hand, near=self.position[hand])
                move = self._Add(hand, self._Approach(hand, t, work, "shift_duration"))
                t = move.t1
            drift = rng.normal(size=3) * np.array([1.0, 1.0, 0.3])
            drift *= self._Pick("pause_drift") / max(np.linalg.norm(drift), 1e-9)
            self._Add(hand, _Move(t, pause, drift, np.zeros(3)))
            t += pause
        move = self._Add(hand, self._Approach(hand, t, self._RestPoint(hand)))
        return move.t1

    def _Approach(
        self, hand: str, t0: float, target: np.ndarray, duration="approach_duration"
    ) -> _Move:
        """A plain, slightly bowed move of the hand to `target` from t0."""
        delta = target - self.position[hand]
        bow = 0.1 * np.linalg.norm(delta) * self.rng.normal(size=3)
        return _Move(t0, self._Pick(duration), delta, bow)


# --- Measurement. ---


def _AR1(rng: np.random.Generator, n: int, dims: int, rho: float) -> np.ndarray:
    """n samples of a stationary unit-variance AR(1) process per dimension."""
    w = rng.standard_normal((n, dims))
    if n <= 1:
        return w
    tail = lfilter(
        [math.sqrt(1.0 - rho * rho)], [1.0, -rho], w[1:], axis=0, zi=rho * w[:1]
    )[0]
    return np.concatenate([w[:1], tail])


def _Bursts(rng: np.random.Generator, rate: np.ndarray, lengths: tuple[int, int]):
    """Bool mask of bursts that start at frame k with probability rate[k]."""
    n = len(rate)
    starts = np.flatnonzero(rng.random(n) < rate)
    length = rng.integers(lengths[0], lengths[1] + 1, len(starts))
    counts = np.zeros(n + 1)
    np.add.at(counts, starts, 1.0)
    np.add.at(counts, np.minimum(starts + length, n), -1.0)
    return np.cumsum(counts)[:-1] > 0


def _MeasureHands(
    true_hands: dict[str, np.ndarray],
    times: np.ndarray,
    segments: list[_Segment],
    params: ReachSimulatorParams,
    participant: Participant,
    rngs: dict[str, np.random.Generator],
):
    measurement = params.measurement
    n = len(times)
    starts = np.array([s.trial.start_time for s in segments])
    segment_of_frame = np.clip(
        np.searchsorted(starts, times, side="right") - 1, 0, None
    )
    camera_sides = np.array([s.spec.camera_side for s in segments])[segment_of_frame]
    cameras = {
        "left": _Point(params.camera_position_left, "camera_position_left"),
        "right": _Point(params.camera_position_right, "camera_position_right"),
    }
    camera = np.where(
        (camera_sides == "left")[:, None], cameras["left"], cameras["right"]
    )
    target = _Point(params.camera_target, "camera_target")
    axis = target - camera
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    cos_half_fov = math.cos(math.radians(0.5 * measurement.field_of_view_deg))

    # Dropout rate weights: far side, and near the grasp for the active hand.
    far = {h: camera_sides != h for h in HANDS}
    weights = {}
    for hand in HANDS:
        w = np.where(far[hand], measurement.far_side_dropout_factor, 1.0)
        for segment in segments:
            if segment.spec.hand == hand and segment.grasp_window is not None:
                i0, i1 = np.searchsorted(times, segment.grasp_window)
                w[i0:i1] *= measurement.grasp_dropout_factor
        weights[hand] = w
    mean_weight = np.mean(np.concatenate(list(weights.values())))
    burst = tuple(int(b) for b in measurement.dropout_burst_length)
    _Range(burst, "dropout_burst_length")
    mean_length = 0.5 * (burst[0] + burst[1])
    base_rate = -math.log(1.0 - participant.dropout_fraction) / mean_length
    rho = math.exp(-1.0 / (measurement.frame_rate * participant.noise_correlation_time))

    measured, confidence, outliers, dropouts = {}, {}, {}, {}
    for hand in HANDS:
        rng = rngs[hand]
        p = true_hands[hand]
        line = p - camera
        distance = np.linalg.norm(line, axis=1)
        depth_axis = line / distance[:, None]
        lateral_1 = np.cross(depth_axis, [0.0, 0.0, 1.0])
        lateral_1 /= np.linalg.norm(lateral_1, axis=1, keepdims=True)
        lateral_2 = np.cross(depth_axis, lateral_1)
        factor = np.where(far[hand], measurement.far_side_noise_factor, 1.0)
        sigma_depth = factor * participant.depth_noise_fraction * distance
        sigma_lateral = factor * participant.lateral_noise
        e = _AR1(rng, n, 3, rho)
        noise = (
            (e[:, 0] * sigma_depth)[:, None] * depth_axis
            + (e[:, 1] * sigma_lateral)[:, None] * lateral_1
            + (e[:, 2] * sigma_lateral)[:, None] * lateral_2
        )
        # Outliers: 3-10 cm, mostly along the line of sight, either way.
        is_outlier = rng.random(n) < participant.outlier_fraction
        magnitude = rng.uniform(*_Range(measurement.outlier_magnitude, "outlier"), n)
        sign = rng.choice([-1.0, 1.0], n)
        g = rng.standard_normal((n, 2)) * measurement.outlier_lateral_share
        direction = (
            sign[:, None] * depth_axis + g[:, :1] * lateral_1 + g[:, 1:] * lateral_2
        )
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        noise += (is_outlier * magnitude)[:, None] * direction
        # Dropout bursts, and a hand outside the camera's field of view.
        rate = base_rate * weights[hand] / mean_weight
        missing = _Bursts(rng, rate, burst)
        missing |= np.sum(depth_axis * axis, axis=1) < cos_half_fov
        c = np.where(far[hand], measurement.confidence_far, measurement.confidence_near)
        c = np.clip(
            c + measurement.confidence_noise * rng.standard_normal(n), 0.05, 1.0
        )

        m = p + noise
        m[missing] = np.nan
        c[missing] = np.nan
        measured[hand] = m
        confidence[hand] = c
        outliers[hand] = is_outlier & ~missing
        dropouts[hand] = missing
    return measured, confidence, outliers, dropouts


def _MeasureObjects(
    objects: Sequence[PlacedObject],
    times: np.ndarray,
    segments: list[_Segment],
    params: ReachSimulatorParams,
    participant: Participant,
    rng: np.random.Generator,
):
    measurement = params.measurement
    n, m = len(times), len(objects)
    period = max(1, round(measurement.frame_rate / measurement.object_rate))
    detection_frames = np.arange(int(rng.integers(period)), n, period)
    d = len(detection_frames)
    miss = np.full((d, m), participant.object_miss_probability)
    detection_times = times[detection_frames]
    names = [o.name for o in objects]
    for segment in segments:
        if segment.grasp_window is None:
            continue
        j = names.index(segment.spec.target)
        i0, i1 = np.searchsorted(detection_times, segment.grasp_window)
        miss[i0:i1, j] *= measurement.object_occlusion_factor
    detected_at = rng.random((d, m)) >= np.minimum(miss, 0.9)

    rho = measurement.object_noise_correlation
    position_sigma = participant.object_position_noise / math.sqrt(3.0)
    rotation_sigma = math.radians(participant.object_rotation_noise_deg) / math.sqrt(
        3.0
    )
    positions = np.full((n, m, 3), np.nan)
    quaternions = np.full((n, m, 4), np.nan)
    detected = np.zeros((n, m), dtype=bool)
    for j, placed in enumerate(objects if d else ()):
        X_WO = np.asarray(placed.X_WO)
        dp = position_sigma * _AR1(rng, d, 3, rho)
        dr = rotation_sigma * _AR1(rng, d, 3, rho)
        R = Rotation.from_rotvec(dr) * Rotation.from_matrix(X_WO[:3, :3])
        q = R.as_quat(canonical=True, scalar_first=True)
        rows = detection_frames[detected_at[:, j]]
        positions[rows, j] = (X_WO[:3, 3] + dp)[detected_at[:, j]]
        quaternions[rows, j] = q[detected_at[:, j]]
        detected[rows, j] = True
    return positions, quaternions, detected


def _FrameTimes(
    rng: np.random.Generator, duration: float, measurement: MeasurementParams
) -> np.ndarray:
    period = 1.0 / measurement.frame_rate
    n = int(math.floor(duration / period)) + 1
    jitter = np.clip(
        measurement.timestamp_jitter * rng.standard_normal(n),
        -0.3 * period,
        0.3 * period,
    )
    return np.maximum(np.arange(n) * period + jitter, 0.0)


def SimulateSessionWithTruth(
    objects: Sequence[PlacedObject],
    trials: Sequence[TrialSpec],
    params: ReachSimulatorParams | None = None,
    seed: int = 0,
    participant: Participant | None = None,
) -> SimulatedSession:
    """Simulates a session and returns it with its hidden truth.

    Args:
      objects: the objects on the table (static; poses from X_WO).
      trials: the trials, played one after another.
      params: scene, timing and measurement (defaults when None).
      seed: seeds every random draw; same seed, same session, bit for bit.
      participant: the participant; drawn from params (with the seed) when
        None.

    Raises:
      ValueError: for an unknown hand, target, grip, kind or camera side, an
        empty trial list, duplicate object names or malformed parameters.
    """
    params = ReachSimulatorParams() if params is None else params
    names = [o.name for o in objects]
    if len(set(names)) != len(names):
        raise ValueError(f"object names must be unique, got {names}")
    if not trials:
        raise ValueError("a session needs at least one trial")
    for i, spec in enumerate(trials):
        _CheckTrialSpec(spec, i, names)
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(6)]
    participant_rng, plan_rng, frame_rng, object_rng, left_rng, right_rng = streams
    if participant is None:
        participant = DrawParticipant(params, participant_rng)

    planner = _Planner(objects, params, participant, plan_rng)
    segments = [planner.Plan(spec) for spec in trials]
    duration = planner.time + 0.1
    times = _FrameTimes(frame_rng, duration, params.measurement)
    latency = participant.latency + np.minimum(
        np.abs(
            params.measurement.latency_jitter * frame_rng.standard_normal(len(times))
        ),
        3.0 * params.measurement.latency_jitter,
    )
    received = np.maximum.accumulate(times + latency)

    true_hands = {
        h: _EvaluatePath(planner.initial[h], planner.moves[h], times) for h in HANDS
    }
    measured, confidence, outliers, dropouts = _MeasureHands(
        true_hands,
        times,
        segments,
        params,
        participant,
        {"left": left_rng, "right": right_rng},
    )
    positions, quaternions, detected = _MeasureObjects(
        objects, times, segments, params, participant, object_rng
    )
    recording = Recording(
        times=times,
        received_times=received,
        hands=measured,
        hand_confidence=confidence,
        object_names=names,
        object_positions=positions,
        object_quaternions=quaternions,
        object_detected=detected,
        trials=[s.trial for s in segments],
        metadata={
            "source": "igrip_drake.simulation.simulator",
            "seed": int(seed),
            "participant": dataclasses.asdict(participant),
        },
    )
    return SimulatedSession(
        recording=recording,
        participant=participant,
        true_hands=true_hands,
        outliers=outliers,
        dropouts=dropouts,
        trials=[s.truth for s in segments],
    )


def SimulateSession(
    objects: Sequence[PlacedObject],
    trials: Sequence[TrialSpec],
    params: ReachSimulatorParams | None = None,
    seed: int = 0,
    participant: Participant | None = None,
) -> Recording:
    """Simulates a session of trials and returns its recording.

    See SimulateSessionWithTruth for the arguments; this returns only what a
    tracker would have written (with the ground-truth trials).
    """
    return SimulateSessionWithTruth(
        objects, trials, params, seed, participant
    ).recording
