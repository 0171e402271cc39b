"""The study of BENCHMARK.md §1, run on a simulated cohort or on recordings.

Each participant (or recording) runs through the estimator diagram once;
the baselines and ablations are replayed on the same logged metrics (they
differ only in how metrics become a target), so every method sees the same
frames.
"""

import dataclasses
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from igrip_drake.app.runner import HandLog, ReusedDiagrams
from igrip_drake.app.scenario import (
    LoadScenarioInputs,
    PrepareObject,
    Recorded,
    Scenario,
    ScenarioInputs,
    Simulated,
)
from igrip_drake.estimator.confidence import (
    ReplaySelector,
    TargetSelectorParams,
    VelocityStd,
)
from igrip_drake.estimator.objects import GRIPS, PlacedObject
from igrip_drake.estimator.systems.intent_metrics import NUM_METRICS
from igrip_drake.inputs.recording import Recording, Trial
from igrip_drake.simulation.simulator import DrawParticipant, SimulateSession, TrialSpec
from igrip_drake.study import scoring as ev
from igrip_drake.study.engine import MapTasks

HANDS = ("left", "right")
CAMERA_SIDES = ("left", "right")
IDLE_KINDS = ("rest", "manipulation", "empty_reach")

METHODS = (
    "igrip",
    "nearest_object",
    "direction_cosine",
    "rays_only",
    "distance_derivative_only",
    "distance_only",
    "future_distance_only",
    "no_velocity_weighting",
)
"""i-GRIP, the two baselines, and the ablations (BENCHMARK.md §4)."""


@dataclasses.dataclass
class CohortParams:
    """The simulated study.

    Attributes:
      participants: simulated participants.
      trials_per_participant: reaches each; conditions cycle through hand ×
        object × grip × executed/simulated × camera side (64), shuffled.
      idle_per_participant: idle segments each (rest, in-place manipulation,
        reach toward empty table space, in turn).
      trials_per_chunk: reaches simulated per task (the unit of parallel
        work and of progress).
      seed: the cohort's seed; the same seed gives the same cohort.
    """

    participants: int = 11
    trials_per_participant: int = 128
    idle_per_participant: int = 6
    trials_per_chunk: int = 32
    seed: int = 0


@dataclasses.dataclass
class _Task:
    """One unit of work: a simulated chunk or a recording file."""

    scenario: Scenario
    participant: str
    label: str
    trials: list[TrialSpec] | None = None  # simulated chunks
    participant_seed: int = 0
    session_seed: int = 0
    recording: str | None = None  # recording files


def ParticipantTrials(
    object_names: Sequence[str], params: CohortParams, rng: np.random.Generator
) -> list[TrialSpec]:
    """One participant's trials: balanced conditions, shuffled, with the idle
    segments at random places."""
    conditions = [
        TrialSpec(hand, target, grip, executed, "reach", side)
        for hand in HANDS
        for target in object_names
        for grip in GRIPS
        for executed in (True, False)
        for side in CAMERA_SIDES
    ]
    repeats = -(-params.trials_per_participant // len(conditions))
    reaches = [dataclasses.replace(c) for c in conditions * repeats]
    order = rng.permutation(len(reaches))[: params.trials_per_participant]
    trials = [reaches[i] for i in order]
    for k in range(params.idle_per_participant):
        idle = TrialSpec(
            hand=HANDS[k % 2],
            kind=IDLE_KINDS[k % len(IDLE_KINDS)],
            camera_side=CAMERA_SIDES[(k // 2) % 2],
        )
        trials.insert(int(rng.integers(0, len(trials) + 1)), idle)
    return trials


def CohortTasks(base: Scenario, params: CohortParams) -> list[_Task]:
    """The simulated study split into chunks (deterministic for the seed)."""
    if not isinstance(base.source, Simulated):
        raise ValueError("the cohort simulates: the base scenario's source is unused")
    names = [o.name for o in base.objects]
    seeds = np.random.SeedSequence(params.seed).spawn(params.participants)
    tasks = []
    for p, seed_sequence in enumerate(seeds):
        participant_seed, trial_seed, session_seed = (
            int(s.generate_state(1)[0]) for s in seed_sequence.spawn(3)
        )
        trials = ParticipantTrials(names, params, np.random.default_rng(trial_seed))
        size = params.trials_per_chunk
        for c, start in enumerate(range(0, len(trials), size)):
            tasks.append(
                _Task(
                    scenario=base,
                    participant=f"P{p + 1:02d}",
                    label=f"P{p + 1:02d}/{c + 1}",
                    trials=trials[start : start + size],
                    participant_seed=participant_seed,
                    session_seed=session_seed + c,
                )
            )
    return tasks


def RecordingTasks(base: Scenario, folder: Path) -> list[_Task]:
    """One task per recording (*.jsonl) in `folder`."""
    files = sorted(folder.glob("*.jsonl"))
    if not files:
        raise FileNotFoundError(f"{folder}: no recordings (*.jsonl) there")
    return [
        _Task(
            scenario=base, participant=f.stem, label=f.name, recording=str(f.resolve())
        )
        for f in files
    ]


def _Inputs(task: _Task) -> ScenarioInputs:
    scenario = task.scenario
    if task.recording is not None:
        scenario = dataclasses.replace(
            scenario, source=Recorded(file=task.recording), objects=[]
        )
        return LoadScenarioInputs(scenario)
    source = scenario.source
    placed = [
        PlacedObject(model, placement.X_WR(model))
        for placement in scenario.objects
        for model in [PrepareObject(scenario, placement)]
    ]
    participant = DrawParticipant(
        source.simulator,
        np.random.default_rng(task.participant_seed),
        participant_id=task.participant,
    )
    recording = SimulateSession(
        placed,
        task.trials,
        source.simulator,
        seed=task.session_seed,
        participant=participant,
    )
    return ScenarioInputs(recording, placed)


# --- Methods: how logged metrics become targets ------------------------------


def _ReplayParams(base: TargetSelectorParams, method: str) -> TargetSelectorParams:
    if method == "_replay_check":  # i-GRIP's own parameters, replayed
        return base
    if method == "no_velocity_weighting":
        mean = (np.array(base.fast_weights) + np.array(base.slow_weights)) / 2
        return dataclasses.replace(
            base, fast_weights=list(mean), slow_weights=list(mean)
        )
    index = [
        "rays_only",
        "distance_derivative_only",
        "distance_only",
        "future_distance_only",
    ].index(method)
    one_hot = [float(i == index) for i in range(NUM_METRICS)]
    return dataclasses.replace(base, fast_weights=one_hot, slow_weights=one_hot)


def MethodTargets(
    log: HandLog, method: str, params: TargetSelectorParams, period: float
) -> np.ndarray:
    """Per-frame target indices (-1 none) of `method` on one hand's log."""
    o = log.outputs
    if method == "igrip":
        return o["target_object_index"][:, 0].astype(int)
    n = o["object_confidences"].shape[1]
    metrics = o["last_intent_metrics"].reshape(-1, NUM_METRICS, n)
    # A selector update reads the estimator's state of the tick before.
    state = np.vstack([np.zeros((1, 9)), o["estimated_hand_state"][:-1]])
    speeds = np.linalg.norm(state[:, 3:6], axis=1)
    tracked = np.concatenate([[0.0], o["hand_tracking"][:-1, 0]]) > 0.5
    if method == "nearest_object":
        targets = np.argmin(metrics[:, 2], axis=1)
        return np.where(tracked & np.isfinite(metrics[:, 2].min(axis=1)), targets, -1)
    if method == "direction_cosine":
        horizontal = np.hypot(state[:, 3], state[:, 4])
        cosine = -metrics[:, 1] / np.maximum(horizontal, 1e-9)[:, None]
        moving = tracked & (speeds >= 0.05)
        return np.where(moving, np.argmax(cosine, axis=1), -1)
    covariance = np.vstack([np.zeros((1, 81)), o["hand_state_covariance"][:-1]])
    targets, _ = ReplaySelector(
        _ReplayParams(params, method),
        period,
        metrics,
        state[:, 3:6],
        tracked,
        VelocityStd(covariance),
    )
    return targets


def _GripCodes(log: HandLog, targets: np.ndarray) -> np.ndarray:
    """The grip of each frame's target (0 none), from the per-object grips."""
    grips = log.outputs["object_grips"].astype(int)
    rows = np.arange(len(targets))
    return np.where(targets >= 0, grips[rows, np.maximum(targets, 0)], 0)


# --- Scoring ------------------------------------------------------------------


@dataclasses.dataclass
class TrialScore:
    """One reach scored for one method (see evaluation.py for the rules)."""

    participant: str
    trial: int
    method: str
    hand: str
    target: str
    grip: str  # "" when unknown
    executed: str  # "executed", "simulated" or "unknown"
    camera_side: str
    duration: float  # onset to contact (s)
    target_paper: bool
    target_delay: float  # NaN when never identified
    target_margin: float
    target_paper_streak: bool
    target_delay_streak: float
    target_margin_streak: float
    grip_paper: bool
    grip_delay: float
    grip_margin: float
    grip_paper_streak: bool
    grip_delay_streak: float
    grip_margin_streak: float
    joint_paper: bool
    strict: bool
    joint_strict: bool
    stable_time: float  # stable correct decision, relative to onset (s)
    lead_time: float  # contact minus that time (s)
    first_commitment_right: bool
    committed: bool
    switches: int
    wrong_commitment: bool
    accuracy_tau: np.ndarray
    accuracy_before_contact: np.ndarray
    log_loss: float = float("nan")
    brier: float = float("nan")
    cue_accuracy_tau: np.ndarray | None = None  # (4, len(TAUS)), i-GRIP rows


@dataclasses.dataclass
class IdleScore:
    """Commitments of one method during one idle window."""

    participant: str
    method: str
    hand: str
    kind: str  # rest, manipulation, empty_reach, or other_hand_rest
    minutes: float
    activations: int


@dataclasses.dataclass
class TaskResult:
    reaches: list[TrialScore]
    idle: list[IdleScore]
    calibration: tuple[np.ndarray, np.ndarray]  # i-GRIP (confidence, hit)
    simulated_time: float
    wall_time: float


def _Nan(x: float | None) -> float:
    return float("nan") if x is None else float(x)


def ScoreReach(
    participant: str,
    index: int,
    trial: Trial,
    method: str,
    log: HandLog,
    names: list[str],
    targets: np.ndarray,
    grips: np.ndarray,
) -> TrialScore:
    """All the per-reach metrics of one method."""
    times = log.times
    truth = names.index(trial.target)
    t0, tc = trial.onset_time, trial.contact_time
    right = targets == truth
    grip_code = 1 + GRIPS.index(trial.grip) if trial.grip else -1
    right_grip = grips == grip_code
    speeds = np.linalg.norm(log.outputs["estimated_hand_state"][:, 3:6], axis=1)
    window = ev.SpeedOnsetEnd(times, speeds, t0 - 0.3, tc + 0.3, smoothing=5)
    window = window or (t0, tc)
    paper = ev.PaperRuleAsWritten(times, right, t0, tc)
    streak = ev.PaperRuleLongestStreak(times, right, *window)
    grip_paper = ev.PaperRuleAsWritten(times, right_grip, t0, tc)
    grip_streak = ev.PaperRuleLongestStreak(times, right_grip, *window)
    joint = ev.PaperRuleAsWritten(times, right & right_grip, t0, tc)
    stats = ev.Commitments(times, targets, truth, t0, tc)
    stable = ev.StableDecisionTime(times, right, t0, tc)
    strict_grip = (
        stats.strict_success
        and bool(np.all(right_grip[(times >= stats.strict_time) & (times <= tc)]))
        if trial.grip
        else stats.strict_success
    )
    executed = {True: "executed", False: "simulated", None: "unknown"}[trial.executed]
    return TrialScore(
        participant=participant,
        trial=index,
        method=method,
        hand=trial.hand,
        target=trial.target,
        grip=trial.grip or "",
        executed=executed,
        camera_side=trial.camera_side or "",
        duration=tc - t0,
        target_paper=paper.success,
        target_delay=_Nan(paper.delay),
        target_margin=_Nan(paper.margin),
        target_paper_streak=streak.success,
        target_delay_streak=_Nan(streak.delay),
        target_margin_streak=_Nan(streak.margin),
        grip_paper=grip_paper.success if trial.grip else False,
        grip_delay=_Nan(grip_paper.delay) if trial.grip else float("nan"),
        grip_margin=_Nan(grip_paper.margin) if trial.grip else float("nan"),
        grip_paper_streak=grip_streak.success if trial.grip else False,
        grip_delay_streak=_Nan(grip_streak.delay) if trial.grip else float("nan"),
        grip_margin_streak=_Nan(grip_streak.margin) if trial.grip else float("nan"),
        joint_paper=joint.success if trial.grip else False,
        strict=stats.strict_success,
        joint_strict=bool(strict_grip),
        stable_time=_Nan(None if stable is None else stable - t0),
        lead_time=_Nan(None if stable is None else tc - stable),
        first_commitment_right=stats.first_object == truth,
        committed=stats.first_object >= 0,
        switches=stats.switches,
        wrong_commitment=stats.wrong_commitment,
        accuracy_tau=ev.AccuracyAt(times, right, ev.TauTimes(t0, tc)),
        accuracy_before_contact=ev.AccuracyAt(
            times, right, tc - np.array(ev.BEFORE_CONTACT)
        ),
    )


def CueAccuracy(log: HandLog, trial: Trial, names: list[str]) -> np.ndarray:
    """(4, len(TAUS)): whether each metric alone, frame by frame, ranks the
    target first at each τ (most rays, fastest approach, nearest, nearest in
    the future): how much each cue knows, before any selector logic."""
    n = len(names)
    metrics = log.outputs["last_intent_metrics"].reshape(-1, NUM_METRICS, n)
    index = np.searchsorted(
        log.times, ev.TauTimes(trial.onset_time, trial.contact_time), "right"
    )
    frames = metrics[np.clip(index - 1, 0, len(metrics) - 1)]
    truth = names.index(trial.target)
    best = np.stack(
        [
            np.where(frames[:, 0].max(axis=1) > 0, frames[:, 0].argmax(axis=1), -1),
            frames[:, 1].argmin(axis=1),
            frames[:, 2].argmin(axis=1),
            frames[:, 3].argmin(axis=1),
        ]
    )
    return (best == truth) & (index > 0)


def _IdleWindows(recording: Recording, hands: Sequence[str]):
    """(hand, kind, start, end) of every idle window: idle segments, and the
    other hand during each reach."""
    for trial in recording.trials:
        if trial.target is None:
            yield trial.hand, trial.kind, trial.onset_time, trial.contact_time
        else:
            for hand in hands:
                if hand != trial.hand:
                    yield hand, "other_hand_rest", trial.start_time, trial.end_time


_LOCAL = threading.local()
"""Per worker thread: `diagrams`, its ReusedDiagrams (Dask may run tasks
in threads)."""


def _Diagrams() -> ReusedDiagrams:
    if not hasattr(_LOCAL, "diagrams"):
        _LOCAL.diagrams = ReusedDiagrams()
    return _LOCAL.diagrams


def RunTask(task: _Task) -> TaskResult:
    """Runs one task through the estimator and scores every method."""
    start = time.perf_counter()
    inputs = _Inputs(task)
    result = _Diagrams().Run(task.scenario, inputs)
    names = result.object_names
    params = task.scenario.estimator.target_selector
    period = task.scenario.estimator.update_period
    targets = {
        (hand, method): MethodTargets(log, method, params, period)
        for hand, log in result.hands.items()
        for method in METHODS
    }
    reaches, idle, confidence, hits = [], [], [], []
    recording = inputs.recording
    for index, trial in enumerate(recording.trials):
        log = result.hands.get(trial.hand)
        if trial.target is None or log is None:
            continue
        participant = trial.participant or task.participant
        for method in METHODS:
            chosen = targets[(trial.hand, method)]
            score = ScoreReach(
                participant,
                index,
                trial,
                method,
                log,
                names,
                chosen,
                _GripCodes(log, chosen),
            )
            if method == "igrip":
                score.cue_accuracy_tau = CueAccuracy(log, trial, names)
                window = (log.times >= trial.onset_time) & (
                    log.times <= trial.contact_time
                )
                p = log.outputs["target_probabilities"][window]
                score.log_loss, score.brier, c, h = ev.ProbabilityScores(
                    p, names.index(trial.target)
                )
                confidence.append(c)
                hits.append(h)
            reaches.append(score)
    for hand, kind, t_start, t_end in _IdleWindows(recording, list(result.hands)):
        log = result.hands[hand]
        for method in METHODS:
            committed = targets[(hand, method)] >= 0
            idle.append(
                IdleScore(
                    task.participant,
                    method,
                    hand,
                    kind,
                    (t_end - t_start) / 60.0,
                    ev.CountCommitments(log.times, committed, t_start, t_end),
                )
            )
    calibration = (
        np.concatenate(confidence) if confidence else np.zeros(0),
        np.concatenate(hits) if hits else np.zeros(0, dtype=bool),
    )
    return TaskResult(
        reaches,
        idle,
        calibration,
        result.simulated_time,
        time.perf_counter() - start,
    )


@dataclasses.dataclass
class StudyResult:
    """Everything the study measured."""

    reaches: list[TrialScore]
    idle: list[IdleScore]
    calibration: tuple[np.ndarray, np.ndarray]
    simulated_time: float
    cpu_time: float
    wall_time: float
    jobs: int
    source: str


def RunStudy(
    tasks: Sequence[_Task],
    *,
    jobs: int | None = None,
    progress: Callable[[int, int, float], None] | None = None,
    source: str = "",
    scheduler=None,
) -> StudyResult:
    """Runs the tasks, in parallel over `jobs` processes (default: the
    cores) or on a Dask `scheduler` (study/engine.py), and gathers their
    scores in a deterministic order."""
    PrepareModels(tasks)
    start = time.perf_counter()

    def report(done: int, total: int) -> None:
        if progress:
            progress(done, total, time.perf_counter() - start)

    results, workers = MapTasks(
        RunTask, tasks, jobs=jobs, scheduler=scheduler, progress=report
    )
    return GatherStudy(results, time.perf_counter() - start, workers, source)


def PrepareModels(tasks: Sequence[_Task]) -> None:
    """Prepares (and caches) the tasks' models once, before workers need
    them."""
    for scenario in {id(t.scenario): t.scenario for t in tasks}.values():
        for placement in scenario.objects:
            PrepareObject(scenario, placement)


def GatherStudy(
    results: Sequence[TaskResult], wall: float, jobs: int, source: str
) -> StudyResult:
    """The study of some tasks' results, in their order."""
    reaches = [s for r in results for s in r.reaches]
    idle = [s for r in results for s in r.idle]
    calibration = (
        np.concatenate([r.calibration[0] for r in results]),
        np.concatenate([r.calibration[1] for r in results]),
    )
    return StudyResult(
        reaches,
        idle,
        calibration,
        sum(r.simulated_time for r in results),
        sum(r.wall_time for r in results),
        wall,
        jobs,
        source,
    )


def ProgressBar(stream=sys.stderr) -> Callable[[int, int, float], None]:
    """A one-line progress bar with an estimate of the time left."""

    def report(done: int, total: int, elapsed: float) -> None:
        width = 30
        filled = int(width * done / total)
        eta = elapsed / done * (total - done) if done else 0.0
        stream.write(
            f"\r  [{'#' * filled}{'.' * (width - filled)}] {done}/{total} tasks,"
            f" {elapsed:5.0f} s elapsed, ~{eta:4.0f} s left"
        )
        if done == total:
            stream.write("\n")
        stream.flush()

    return report
