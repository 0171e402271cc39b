"""`igrip live` and `igrip publish`: the estimator at real time on an LCM
stream, with Drake's LCM systems and message types.

In: Drake's `lcmt_viewer_draw` on IGRIP_POSES (LcmPoseSource says how it is
read). Out: per hand, an `lcmt_drake_signal` on IGRIP_INTENT_<HAND> at every
estimator tick (IntentSignal says what it holds).
"""

from __future__ import annotations

import array
import contextlib
import dataclasses
import math
import os
import signal
import time
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path
from typing import TextIO

import numpy as np
from drake import lcmt_drake_signal, lcmt_viewer_draw
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat, SceneGraph
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem
from pydrake.systems.lcm import (
    LcmInterfaceSystem,
    LcmPublisherSystem,
    LcmSubscriberSystem,
)

from igrip_drake.app.arguments import (
    SCENARIO_OPTIONS,
    AddCommand,
    AddOptions,
    Commands,
    ScenarioFromArguments,
)
from igrip_drake.app.diagrams.igrip_diagram import AddScenarioEstimator
from igrip_drake.app.gate import CheckNumber, InputError
from igrip_drake.app.runner import (
    RUN_REPORT_OUTPUTS,
    AddHandLoggers,
    HandLogs,
    RunResult,
)
from igrip_drake.app.scenario import (
    PrepareObject,
    Scenario,
    ScenarioHands,
    ScenarioInputs,
)
from igrip_drake.app.systems.hand_log_writer import AddHandLogWriter
from igrip_drake.app.systems.intent_signal import IntentSignal
from igrip_drake.estimator.objects import PlacedObject
from igrip_drake.estimator.params import EstimatorParams
from igrip_drake.inputs.paths import CheckInputFile, InputFile
from igrip_drake.inputs.recording import Recording
from igrip_drake.inputs.systems.lcm_pose_source import (
    HAND_LINKS,
    LcmPoseSource,
    LcmPoseSourceParams,
    LiveFrame,
    RawSerializer,
)

POSES_CHANNEL = "IGRIP_POSES"
PUBLISH_OFFSET = 1e-4
"""The loop's monitor times tick T from T − PUBLISH_OFFSET to T +
PUBLISH_OFFSET (s), around all of the tick's work. The intent messages of
tick T are published at T itself, with the logs: Drake publishes the events
at T before the updates at T, and the estimator's outputs at T are already
that tick's step (the frames delivered by T); published after the updates,
the selectors would show their next tick's step on this tick's inputs."""


def IntentChannel(hand: str) -> str:
    """The output channel of one hand: IGRIP_INTENT_LEFT / _RIGHT."""
    return f"IGRIP_INTENT_{hand.upper()}"


@dataclasses.dataclass
class LiveOptions:
    """How `igrip live` runs.

    Attributes:
      channel: the input channel.
      duration: stop after this long (s); 0 runs until SIGINT.
      stall: no message for this long (s, the live clock: a loop slowed
        down by the machine does not see its own slowness as a stall) is
        reported as a stall.
      source: LcmPoseSourceParams.
      keep_frames: keep every delivered frame (LiveResult.frames and its
        recording): memory grows with the session (a few hundred bytes a
        frame). Without, only their count is kept and a session's memory
        stays flat (`igrip live` keeps them only for --write_recording).
    """

    channel: str = POSES_CHANNEL
    duration: float = 0.0
    stall: float = 1.0
    keep_frames: bool = True
    source: LcmPoseSourceParams = dataclasses.field(default_factory=LcmPoseSourceParams)


@dataclasses.dataclass
class LiveResult:
    """What a live run saw and did.

    Attributes:
      run: the decisions logged at each tick (RUN_REPORT_OUTPUTS), as a
        RunResult (the per-frame log is streamed to RunLive's `log_file`);
        its recording is what came in (empty of frames if nothing did).
      frames: the delivered frames, in order (empty unless
        LiveOptions.keep_frames).
      latencies: per frame, message receive → publish of the first intent
        messages computed from it (s, wall clock).
      compute: per tick, from just before its real-time instant to just
        after its intent messages are out and its updates done (s, wall
        clock): the estimator's time per tick (NaN for the first tick).
      cpu: per tick, the CPU time of the same (s, the loop's thread): what
        it costs, whatever else the machine runs.
      problems: kind -> (count, first description), from LcmPoseSource.
      clock_origin_ms: Unix time (ms) of the live clock's 0 (the intent
        messages' timestamps are on it).
    """

    run: RunResult
    frames: list[LiveFrame]
    latencies: np.ndarray
    compute: np.ndarray
    cpu: np.ndarray
    problems: dict[str, tuple[int, str]]
    clock_origin_ms: int = 0
    num_frames: int = 0


class _LiveMonitor(LeafSystem):
    """Keeps what came in and times the loop (side effects only: it writes
    to this Python object, as a file writer would).

    At every poll (as LcmPoseSource's) it counts the newly delivered frames
    and, with `keep_frames`, copies them; just after every tick (its intent
    messages published, its updates done) it notes the wall time for the
    frames the tick used, and the tick's compute time (from just before the
    tick), as packed doubles (8 bytes each: 2.6 MB an hour at 30 Hz).
    """

    def __init__(self, poll: float, period: float, keep_frames: bool = True):
        super().__init__()
        self._delivered = self.DeclareAbstractInputPort(
            "delivered_frames", AbstractValue.Make((0, ()))
        )
        self._keep_frames = keep_frames
        self.num_frames = 0
        self.frames: list[LiveFrame] = []
        self.latencies = array.array("d")
        self.compute = array.array("d")
        self.cpu = array.array("d")
        self.last_delivery_time = -math.inf  # s, the diagram's clock
        self._unused: list[float] = []  # receive walls, not yet published
        self.DeclarePeriodicPublishEvent(poll, poll / 2, self._Poll)
        self.DeclarePeriodicPublishEvent(
            period, period - PUBLISH_OFFSET, self._TickStart
        )
        self.DeclarePeriodicPublishEvent(period, PUBLISH_OFFSET, self._Tick)
        self._tick_start = (math.nan, math.nan)

    def _Poll(self, context: Context) -> None:
        count, delivered = self._delivered.Eval(context)
        new = count - self.num_frames
        if new > 0:
            self.num_frames = count
            if self._keep_frames:
                self.frames += [dataclasses.replace(f) for f in delivered[-new:]]
            self._unused += [f.wall_received for f in delivered[-new:]]
            self.last_delivery_time = context.get_time()

    def _TickStart(self, context: Context) -> None:
        # Just before the next tick's work: wall and this thread's CPU time.
        self._tick_start = (time.perf_counter(), time.thread_time())

    def _Tick(self, context: Context) -> None:
        now = time.perf_counter()
        self._Poll(context)  # the frames of the poll just before this tick
        # NaN for the first tick: it has no start (it also sets VTK up).
        self.compute.append(now - self._tick_start[0])
        self.cpu.append(time.thread_time() - self._tick_start[1])
        self.latencies.extend(now - wall for wall in self._unused)
        self._unused = []


def PlaceObjects(scenario: Scenario) -> list[PlacedObject]:
    """The scenario's objects at their placements (the prior of a live
    scene, before the first detections)."""
    return [
        PlacedObject(model, placement.X_WR(model))
        for placement in scenario.objects
        for model in [PrepareObject(scenario, placement)]
    ]


@dataclasses.dataclass
class _LiveDiagram:
    diagram: object
    source: LcmPoseSource
    monitor: _LiveMonitor
    loggers: dict
    end_time: float = math.inf  # s, the live clock: a player's end


def _BuildLiveDiagram(
    scenario: Scenario,
    objects: list[PlacedObject],
    lcm: DrakeLcm,
    options: LiveOptions,
    origin_ms: int,
    meshcat: Meshcat | None,
    add_systems=None,
    start: float = 0.0,
    log_stream: TextIO | None = None,
) -> _LiveDiagram:
    """LcmInterfaceSystem → LcmSubscriberSystem → LcmPoseSource → the
    scenario's estimator → per hand IntentSignal → LcmPublisherSystem; the
    decisions logged (RUN_REPORT_OUTPUTS), and the per-frame CSV streamed to
    `log_stream` if given (HandLogWriter)."""
    # The placements are only a prior: adopt each object's first detection,
    # as `igrip run` on the recording written here starts from it.
    estimator = scenario.estimator
    poses = dataclasses.replace(
        estimator.object_pose_source, adopt_first_detection=True
    )
    scenario = dataclasses.replace(
        scenario,
        estimator=dataclasses.replace(estimator, object_pose_source=poses),
    )
    builder = DiagramBuilder()
    builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    subscriber = builder.AddNamedSystem(
        "poses_subscriber",
        LcmSubscriberSystem(options.channel, RawSerializer(), lcm),
    )
    names = [o.model.name for o in objects]
    source = builder.AddNamedSystem(
        "lcm_pose_source",
        LcmPoseSource(scenario.hands, names, options.source, origin_ms),
    )
    builder.Connect(subscriber.get_output_port(), source.get_poses_message_input_port())
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    inputs = ScenarioInputs(recording=None, objects=objects)
    added = AddScenarioEstimator(
        builder, scene_graph, scenario, inputs, meshcat, source=source
    )
    period = scenario.estimator.update_period
    _AddIntentPublishers(builder, added.estimator.hands, names, lcm, period, origin_ms)
    hands = added.estimator.hands
    port = lambda hand, name: hands[hand].outputs[name]  # noqa: E731
    loggers = AddHandLoggers(builder, port, list(hands), RUN_REPORT_OUTPUTS, period)
    if log_stream is not None:
        AddHandLogWriter(builder, port, list(hands), names, period, log_stream)
    monitor = builder.AddNamedSystem(
        "live_monitor",
        _LiveMonitor(options.source.poll_period, period, options.keep_frames),
    )
    builder.Connect(source.get_delivered_frames_output_port(), monitor.get_input_port())
    end_time = add_systems(builder, origin_ms, start) if add_systems else None
    diagram = builder.Build()
    diagram.set_name("igrip_live")
    return _LiveDiagram(
        diagram, source, monitor, loggers, math.inf if end_time is None else end_time
    )


def _AddIntentPublishers(builder, hands, names, lcm, period, origin_ms) -> None:
    """Per hand: its outputs → IntentSignal → LcmPublisherSystem on
    IGRIP_INTENT_<HAND>, every tick (at the tick, with the logs)."""
    for hand, ports in hands.items():
        signal_system = builder.AddNamedSystem(
            f"{hand}/intent_signal", IntentSignal(names, origin_ms)
        )
        for i in range(signal_system.num_input_ports()):
            port = signal_system.get_input_port(i)
            builder.Connect(ports.outputs[port.get_name()], port)
        publisher = builder.AddNamedSystem(
            f"{hand}/intent_publisher",
            LcmPublisherSystem.Make(
                IntentChannel(hand),
                lcmt_drake_signal,
                lcm,
                publish_period=period,
                publish_offset=0.0,
            ),
        )
        builder.Connect(
            signal_system.get_signal_output_port(), publisher.get_input_port()
        )


def RunLive(
    scenario: Scenario,
    lcm: DrakeLcm,
    options: LiveOptions | None = None,
    *,
    meshcat: Meshcat | None = None,
    say: Callable[[str], None] = print,
    add_systems: Callable[[DiagramBuilder, int, float], float | None] | None = None,
    log_file: Path | None = None,
) -> LiveResult:
    """Runs the live loop at real time until SIGINT (or `options.duration`),
    reporting each kind of problem once through `say`, and writing the
    per-frame CSV to `log_file` (if given) as it goes. `add_systems`
    (builder, clock origin (Unix ms), start time (s)) may add systems to the
    diagram, e.g. a RecordingPublisher on an in-process ``memq://`` LCM
    (PlayLive), and return when the loop ends (s, the live clock) or None.

    The diagram's clock is this machine's Unix time less a whole second
    taken at the start, so that timestamps on this machine's clock (ms, as
    `igrip publish` writes them) give true latencies. With `add_systems`,
    the clock starts at the start time given to it, however long the
    diagram took to build, so that what it added sees the same times
    whatever the machine's load.
    """
    options = options or LiveOptions()
    with contextlib.ExitStack() as files:
        stream = None
        if log_file is not None:
            log_file.parent.mkdir(parents=True, exist_ok=True)
            stream = files.enter_context(open(log_file, "w", newline=""))
        return _RunLive(scenario, lcm, options, meshcat, say, add_systems, stream)


def _RunLive(scenario, lcm, options, meshcat, say, add_systems, log_stream):
    objects = PlaceObjects(scenario)
    origin_ms = 1000 * math.floor(time.time())
    t_start = time.time() - origin_ms / 1000.0 + 0.05  # once built
    live = _BuildLiveDiagram(
        scenario,
        objects,
        lcm,
        options,
        origin_ms,
        meshcat,
        add_systems,
        t_start,
        log_stream,
    )
    simulator = Simulator(live.diagram)
    simulator.set_target_realtime_rate(1.0)
    context = simulator.get_mutable_context()
    now = time.time() - origin_ms / 1000.0
    context.SetTime(t_start if add_systems else max(t_start, now))
    simulator.Initialize()
    simulator.AdvanceTo(context.get_time() + 0.2)  # the renderer's set-up
    t0, wall0 = context.get_time(), time.perf_counter()
    stop = _StopOnSigint()
    say(
        f"igrip: live on {options.channel}: {len(objects)} objects, hands"
        f" {', '.join(scenario.hands)}; Ctrl-C ends it"
    )
    end = t0 + options.duration if options.duration > 0 else math.inf
    end = min(end, live.end_time)
    watch = _Watch(live, options, say)
    try:
        t = t0
        while t < end and not stop.requested:
            t = min(end, t + 0.1)
            simulator.AdvanceTo(t)
            watch.Check(simulator.get_context())
    finally:
        stop.Restore()
    wall = time.perf_counter() - wall0
    source_context = live.source.GetMyContextFromRoot(simulator.get_context())
    problems = live.source.Problems(source_context)
    return _Result(
        scenario, objects, live, simulator, t - t0, wall, problems, origin_ms
    )


class _StopOnSigint:
    """SIGINT asks the loop to stop (between steps) instead of raising
    inside a Drake callback."""

    def __init__(self):
        self.requested = False
        self._previous = signal.signal(signal.SIGINT, self._Handle)

    def _Handle(self, signum, frame) -> None:
        self.requested = True

    def Restore(self) -> None:
        signal.signal(signal.SIGINT, self._previous)


class _Watch:
    """Reports each new kind of problem once, and stalls as they start and
    end."""

    def __init__(self, live: _LiveDiagram, options: LiveOptions, say):
        self._live, self._options, self._say = live, options, say
        self._reported: set[str] = set()
        self._stalled_since: float | None = None

    def Check(self, context: Context) -> None:
        source = self._live.source
        problems = source.Problems(source.GetMyContextFromRoot(context))
        for kind, (_, first) in problems.items():
            if kind not in self._reported:
                self._reported.add(kind)
                self._say(f"igrip: live: {first} (reported once; counted)")
        last = self._live.monitor.last_delivery_time
        if not math.isfinite(last):
            return
        silent = context.get_time() - last
        if self._stalled_since is None and silent > self._options.stall:
            self._stalled_since = last
            self._say(
                f"igrip: live: stalled: no message on {self._options.channel}"
                f" for {self._options.stall:g} s"
            )
        elif self._stalled_since is not None and silent < self._options.stall:
            self._say(
                f"igrip: live: messages again after {last - self._stalled_since:.1f} s"
            )
            self._stalled_since = None


def _Result(scenario, objects, live, simulator, simulated, wall, problems, origin_ms):
    hands = HandLogs(live.loggers, simulator.get_context())
    names = [o.model.name for o in objects]
    recording = LiveRecording(live.monitor.frames, scenario.hands, names, origin_ms)
    run = RunResult(
        scenario, ScenarioInputs(recording, objects), hands, simulated, wall
    )
    return LiveResult(
        run,
        live.monitor.frames,
        np.array(live.monitor.latencies),
        np.array(live.monitor.compute),
        np.array(live.monitor.cpu),
        problems,
        origin_ms,
        live.monitor.num_frames,
    )


def LiveRecording(frames, hands, object_names, clock_origin_ms=0) -> Recording:
    """The delivered frames as a Recording (capture and delivery times on
    the live clock, whose 0 is Unix time `clock_origin_ms`, kept in its
    metadata): `igrip run --recording` of it replays the live run."""
    n, m = len(frames), len(object_names)
    hand_p = {h: np.full((n, 3), np.nan) for h in hands}
    positions = np.full((n, m, 3), np.nan)
    quaternions = np.full((n, m, 4), np.nan)
    detected = np.zeros((n, m), dtype=bool)
    for i, frame in enumerate(frames):
        for hand, p in frame.hands.items():
            hand_p[hand][i] = p
        for j, pose in frame.objects.items():
            positions[i, j], quaternions[i, j] = pose[:3], pose[3:7]
            detected[i, j] = True
    confidence = {
        h: np.where(np.isnan(p[:, 0]), np.nan, 1.0) for h, p in hand_p.items()
    }
    return Recording(
        times=np.array([f.t for f in frames]),
        received_times=np.array([f.received for f in frames]),
        hands=hand_p,
        hand_confidence=confidence,
        object_names=list(object_names),
        object_positions=positions,
        object_quaternions=quaternions,
        object_detected=detected,
        metadata={"source": "igrip live", "clock_origin_ms": int(clock_origin_ms)},
    )


def DrawMessage(recording: Recording, i: int, stamp_ms: int) -> lcmt_viewer_draw:
    """Frame `i` of a recording as the poses message `igrip live` reads."""
    names, positions, quaternions = [], [], []
    for hand, p in recording.hands.items():
        if np.all(np.isfinite(p[i])):
            names.append(HAND_LINKS[hand])
            positions.append(list(p[i]))
            quaternions.append([1.0, 0.0, 0.0, 0.0])
    for j, name in enumerate(recording.object_names):
        if recording.object_detected[i, j]:
            names.append(name)
            positions.append(list(recording.object_positions[i, j]))
            quaternions.append(list(recording.object_quaternions[i, j]))
    message = lcmt_viewer_draw()
    message.timestamp = int(stamp_ms)
    message.num_links = len(names)
    message.link_name = names
    message.robot_num = [0] * len(names)
    message.position = positions
    message.quaternion = quaternions
    return message


class RecordingPublisher(LeafSystem):
    """Plays a recording onto the poses channel, as a camera pipeline would.

    Frame i is published (one `lcmt_viewer_draw`, DrawMessage) at the first
    `period` event at or after ``shift + received_i / rate`` (diagram time)
    and after the previous frame's event: one frame per event at most. It
    is stamped with its capture time ``shift + t_i / rate`` on the clock
    that `clock_origin_ms` anchors (ms). The events are pure functions of
    time (no state). It publishes through `lcm` itself (LcmPublisherSystem
    publishes one message per event and cannot skip events).

    With the default `period`, LcmPoseSource's poll period, the events fall
    between its polls (which are offset by half a period): in one diagram
    on ``memq://`` (PlayLive), each poll takes in the one frame published
    just before it, so no frame can be lost whatever the machine's load.
    """

    def __init__(
        self,
        recording: Recording,
        lcm: DrakeLcm,
        channel: str = POSES_CHANNEL,
        *,
        shift: float = 0.0,
        realtime_rate: float = 1.0,
        clock_origin_ms: int = 0,
        period: float = LcmPoseSourceParams().poll_period,
    ):
        super().__init__()
        if not realtime_rate > 0:
            raise ValueError("realtime_rate must be positive")
        self._recording, self._lcm, self._channel = recording, lcm, channel
        due = shift + recording.received_times / realtime_rate
        events = np.ceil(due / period - 1e-6).astype(int)
        self._event = _Spread(events)
        capture = shift + recording.times / realtime_rate
        self._stamps = int(clock_origin_ms) + np.round(1000.0 * capture).astype(int)
        self._period = period
        self.end_time = float(self._event[-1] * period) if len(due) else shift
        self.DeclarePeriodicPublishEvent(period, 0.0, self._Publish)

    def _Publish(self, context: Context) -> None:
        k = round(context.get_time() / self._period)
        first, last = np.searchsorted(self._event, [k, k + 1])
        for i in range(first, last):
            message = DrawMessage(self._recording, i, int(self._stamps[i]))
            self._lcm.Publish(self._channel, message.encode())


def _Spread(events: np.ndarray) -> np.ndarray:
    """Non-decreasing event indices made increasing: each moved to at least
    one after the previous one."""
    spread = events.copy()
    for i in range(1, len(spread)):
        spread[i] = max(spread[i], spread[i - 1] + 1)
    return spread


def AlignedShift(now: float, recording: Recording, realtime_rate: float = 1.0):
    """The first shift (s) that puts a recording's start after `now` + 0.5 s
    on a whole number of default estimator ticks (1/30 s) that is also a
    whole number of LcmPoseSource's poll periods (so every 0.1 s): live then
    sees each frame at the tick and poll phases it has in `igrip run`, and
    the same ones every time (with a clock whose whole seconds are ticks,
    as `igrip live`'s)."""
    grid = _TickAndPollGrid()
    first = now + 0.5 - recording.received_times[0] / realtime_rate
    return math.ceil(first / grid) * grid


def _TickAndPollGrid() -> float:
    """The least common multiple (s) of the default estimator tick and the
    default poll period: 0.1 s for 1/30 s and 2 ms."""
    tick = Fraction(EstimatorParams().update_period).limit_denominator(10**4)
    poll = Fraction(LcmPoseSourceParams().poll_period).limit_denominator(10**4)
    numerator = math.lcm(tick.numerator, poll.numerator)
    return numerator / math.gcd(tick.denominator, poll.denominator)


def PlayLive(
    scenario: Scenario,
    recording: Recording,
    lcm: DrakeLcm,
    options: LiveOptions | None = None,
    *,
    meshcat: Meshcat | None = None,
    say: Callable[[str], None] = print,
    add_systems: Callable[[DiagramBuilder, int, float], None] | None = None,
    log_file: Path | None = None,
) -> LiveResult:
    """`igrip live --play`: the live loop with `recording` played onto its
    channel from within its own diagram (a RecordingPublisher), at real
    time, until the recording's end plus one tick (as `igrip run
    --recording` stops; or `options.duration`, or SIGINT).

    The player and the loop step in lockstep: frame i is published at its
    event, handled by LcmInterfaceSystem and LcmSubscriberSystem and taken
    in by LcmPoseSource's next poll before the simulator reaches frame
    i + 1's event, all on the diagram's clock. So, on ``memq://``, nothing
    depends on the machine's load: a loaded machine runs slower than real
    time, never differently; every frame comes in, at the same tick as in
    `igrip run --recording`, within one (the poll after its received time).
    `add_systems` may add systems besides the player, as RunLive's (e.g.
    a device controller's LcmSubscriberSystem on the intents).
    """
    options = options or LiveOptions()
    period = scenario.estimator.update_period

    def add_player(builder: DiagramBuilder, origin_ms: int, start: float) -> float:
        if add_systems is not None:
            add_systems(builder, origin_ms, start)
        shift = AlignedShift(start, recording)
        player = builder.AddNamedSystem(
            "recording_publisher",
            RecordingPublisher(
                recording,
                lcm,
                options.channel,
                shift=shift,
                clock_origin_ms=origin_ms,
                period=options.source.poll_period,
            ),
        )
        run_end = shift + float(recording.received_times[-1]) + period
        return max(run_end, player.end_time + 2 * options.source.poll_period)

    return RunLive(
        scenario,
        lcm,
        options,
        meshcat=meshcat,
        say=say,
        add_systems=add_player,
        log_file=log_file,
    )


def PublishRecording(
    recording: Recording,
    lcm: DrakeLcm,
    channel: str = POSES_CHANNEL,
    realtime_rate: float = 1.0,
) -> float:
    """Plays `recording` onto `channel` at real time (scaled by
    realtime_rate) from about half a second from now (AlignedShift), stamped
    on this machine's clock (Unix ms); SIGINT stops it. Returns the wall time
    it took (s)."""
    origin_ms = 1000 * math.floor(time.time())
    builder = DiagramBuilder()
    now = time.time() - origin_ms / 1000.0
    publisher = builder.AddSystem(
        RecordingPublisher(
            recording,
            lcm,
            channel,
            shift=AlignedShift(now, recording, realtime_rate),
            realtime_rate=realtime_rate,
            clock_origin_ms=origin_ms,
        )
    )
    simulator = Simulator(builder.Build())
    simulator.set_target_realtime_rate(1.0)
    simulator.get_mutable_context().SetTime(time.time() - origin_ms / 1000.0)
    simulator.Initialize()
    wall = time.perf_counter()
    stop = _StopOnSigint()
    try:
        t = simulator.get_context().get_time()
        while t < publisher.end_time + 0.002 and not stop.requested:
            t = min(publisher.end_time + 0.002, t + 0.1)
            simulator.AdvanceTo(t)
    finally:
        stop.Restore()
    return time.perf_counter() - wall


# --- The command line: `igrip live` and `igrip publish` ----------------------


def AddLiveCommands(commands: Commands) -> None:
    """Adds `live` and `publish` to the `igrip` subparsers `commands`."""
    live = AddCommand(commands, "live", _Live)
    _LcmOptions(live)
    AddOptions(
        live,
        *SCENARIO_OPTIONS,
        "--duration",
        "--meshcat",
        "--log_file",
        "--write_recording",
    )
    live.add_argument(
        "--report_latency",
        action="store_true",
        help="print receive → publish latency and per-tick compute figures",
    )
    live.add_argument(
        "--play",
        type=InputFile,
        metavar="RECORDING",
        help="also play this recording onto --channel from within the loop's own"
        " diagram, in lockstep with it (with --lcm_url memq://, every frame comes"
        " in whatever the machine's load: a self-contained trial); stops after it",
    )
    publish = AddCommand(commands, "publish", _Publish)
    _LcmOptions(publish)
    publish.add_argument("--recording", type=InputFile, required=True, metavar="PATH")
    publish.add_argument(
        "--realtime_rate", type=float, default=1.0, metavar="R", help="default 1"
    )


def _LcmOptions(parser) -> None:
    parser.add_argument(
        "--lcm_url",
        metavar="URL",
        help="LCM URL, PROVIDER://NETWORK?OPTIONS with PROVIDER one of"
        f" {', '.join(LCM_PROVIDERS)} (default: Drake's, $LCM_DEFAULT_URL or"
        " udpm://239.255.76.67:7667)",
    )
    parser.add_argument(
        "--channel",
        default=POSES_CHANNEL,
        help=f"poses channel ({POSES_CHANNEL}; 1 to {MAX_CHANNEL_LENGTH} characters)",
    )


LCM_PROVIDERS = ("udpm", "mpudpm", "memq", "file", "tcpq")
"""The LCM providers Drake's LCM has (an unknown one only prints an error on
stderr and leaves DrakeLcm unusable)."""

MAX_CHANNEL_LENGTH = 63
"""LCM's longest channel name (LCM_MAX_CHANNEL_NAME_LENGTH)."""

_UDPM_OPTIONS = {
    "ttl": (0, 255),
    "recv_buf_size": (1, 2**31 - 1),
}
"""The integer options of a udpm:// URL and their bounds."""


def CheckChannel(channel: str, what: str = "--channel") -> str:
    """`channel`, if LCM can use it as a channel name; else InputError (an
    empty one fails a Drake assertion when subscribed or published)."""
    if not channel:
        raise InputError(f"{what}: expected a channel name, got an empty one")
    if len(channel) > MAX_CHANNEL_LENGTH:
        raise InputError(
            f"{what}: expected at most {MAX_CHANNEL_LENGTH} characters (LCM's"
            f" limit), got {len(channel)}"
        )
    return channel


def CheckLcmUrl(url: str, what: str = "--lcm_url", *, publishes: bool = False) -> str:
    """`url`, if it is an LCM URL DrakeLcm can open: PROVIDER://NETWORK?OPTIONS
    with a provider of LCM_PROVIDERS; for udpm (and mpudpm) a multicast IPv4
    address (224.0.0.0 to 239.255.255.255) and a port from 1 to 65535; for
    file a log file, which must exist unless its mode is w or a (which
    `publishes` requires). Else InputError: DrakeLcm does not raise on most
    bad URLs, it prints an error and the command would run on nothing."""

    def bad(expected: str) -> InputError:
        return InputError(f"{what}: expected {expected}, got {url!r}")

    provider, sep, rest = url.partition("://")
    if not sep or provider not in LCM_PROVIDERS:
        raise bad(
            "PROVIDER://NETWORK?OPTIONS with PROVIDER one of"
            f" {', '.join(LCM_PROVIDERS)} (e.g. udpm://239.255.76.67:7667, memq://)"
        )
    network, _, query = rest.partition("?")
    options = {}
    for item in query.split("&") if query else []:
        key, eq, value = item.partition("=")
        if not key or not eq:
            raise bad(f"options as KEY=VALUE separated by '&' (not {item!r})")
        options[key] = value
    if provider in ("udpm", "mpudpm"):
        _CheckMulticast(network, options, bad)
    elif provider == "file":
        _CheckLogFile(network, options, bad, what, publishes)
    elif provider == "tcpq":
        _, colon, port = network.rpartition(":")
        if colon and not _IsPort(port):
            raise bad("tcpq://HOST:PORT with a port from 1 to 65535")
    return url


def _CheckLogFile(path: str, options: dict, bad, what: str, publishes: bool):
    """A file:// URL: a log file path; read (mode r, the default: it must
    exist), or written (mode w or a, which publishing needs)."""
    mode = options.get("mode", "r")
    if mode not in ("r", "w", "a"):
        raise bad("a file:// mode of r, w or a")
    if not path:
        raise bad("file://PATH (a log file)")
    if publishes and mode == "r":
        raise bad("file://PATH?mode=w to publish into a log file (mode r reads)")
    if mode == "r":
        CheckInputFile(path, what)


def _IsPort(text: str) -> bool:
    return text.isdigit() and 1 <= int(text) <= 65535


def _CheckMulticast(network: str, options: dict, bad) -> None:
    """A udpm network: empty (LCM's default), ADDRESS or ADDRESS:PORT; and
    its options' values."""
    for key, (low, high) in _UDPM_OPTIONS.items():
        value = options.get(key)
        if value is not None and not (value.isdigit() and low <= int(value) <= high):
            raise bad(f"{key}=N with N an integer from {low} to {high}")
    if options.get("transmit_only", "true") not in ("true", "false"):
        raise bad("transmit_only=true or transmit_only=false")
    if not network:
        return
    address, colon, port = network.partition(":")
    octets = address.split(".")
    if not (
        len(octets) == 4
        and all(o.isdigit() and int(o) <= 255 for o in octets)
        and 224 <= int(octets[0]) <= 239
    ):
        raise bad(
            "a multicast IPv4 address from 224.0.0.0 to 239.255.255.255"
            " (udpm://ADDRESS:PORT)"
        )
    if colon and not _IsPort(port):
        raise bad("a port from 1 to 65535 (udpm://ADDRESS:PORT)")


def _CheckLcmOptions(args, *, publishes: bool) -> None:
    """--lcm_url (or $LCM_DEFAULT_URL, which DrakeLcm takes without it) and
    --channel, before anything is read or built."""
    if args.lcm_url is not None:
        CheckLcmUrl(args.lcm_url, publishes=publishes)
    elif os.environ.get("LCM_DEFAULT_URL"):
        url = os.environ["LCM_DEFAULT_URL"]
        CheckLcmUrl(url, "--lcm_url (default: $LCM_DEFAULT_URL)", publishes=publishes)
    CheckChannel(args.channel)


def _Lcm(url: str | None) -> DrakeLcm:
    from igrip_drake.app.scenario import ScenarioError

    try:
        return DrakeLcm(url) if url else DrakeLcm()
    except RuntimeError as e:
        message = str(e).strip().splitlines()[0] if str(e).strip() else "failed"
        raise ScenarioError(f"--lcm_url {url or '(default)'}: {message}") from None


def _Live(args) -> int:
    """run the estimator at real time on an LCM stream

    Reads hand points and object poses (Drake's lcmt_viewer_draw: links
    left_hand, right_hand and the scenario's objects; timestamp = capture
    time in ms) on --channel and publishes, per hand at every tick, an
    lcmt_drake_signal on IGRIP_INTENT_<HAND> (target index, target
    confidence, grip, target distance, the N + 1 probabilities). The
    scenario gives the objects (catalogue names or meshes), the hands and the
    estimator's parameters. Runs until Ctrl-C (or --duration).
    """
    from igrip_drake.inputs.recording import ReadRecording, WriteRecording
    from igrip_drake.visualization.replay import StartLocalMeshcat

    _CheckLcmOptions(args, publishes=False)
    scenario = ScenarioFromArguments(args)
    scenario.hands = ScenarioHands(scenario)
    played = ReadRecording(args.play) if args.play else None
    lcm = _Lcm(args.lcm_url)
    options = LiveOptions(
        channel=args.channel,
        duration=args.duration or 0.0,
        keep_frames=bool(args.write_recording),
    )
    meshcat = StartLocalMeshcat(viewed=True) if args.meshcat else None
    if meshcat is not None:
        print(f"igrip: Meshcat at {meshcat.web_url()}", flush=True)
    say = lambda line: print(line, flush=True)  # noqa: E731
    log_file = Path(args.log_file) if args.log_file else None
    viewed = dict(meshcat=meshcat, say=say, log_file=log_file)
    if played is None:
        result = RunLive(scenario, lcm, options, **viewed)
    else:
        result = PlayLive(scenario, played, lcm, options, **viewed)
    _PrintSummary(result, args.report_latency)
    if args.log_file:
        print(f"igrip: per-frame log written to {args.log_file}")
    if args.write_recording:
        if result.frames:
            WriteRecording(result.run.inputs.recording, Path(args.write_recording))
            print(f"igrip: input recording written to {args.write_recording}")
        else:
            print("igrip: no frame came in: no recording written")
    return 0


def _PrintSummary(result: LiveResult, latency: bool) -> None:
    run = result.run
    ticks = len(result.compute)
    print(
        f"igrip: live: {result.num_frames} frames in, {ticks} ticks out, over"
        f" {run.simulated_time:.1f} s (wall {run.wall_time:.1f} s)"
    )
    for kind, (count, first) in sorted(result.problems.items()):
        print(f"igrip: live: {count} × {kind}: first: {first}")
    for hand, log in run.hands.items():
        targets = log.target_names(run.object_names)
        changes = int(np.sum(targets[1:] != targets[:-1])) if len(targets) else 0
        print(f"igrip: live: {hand} hand: {changes} target change(s)")
    if latency and len(result.latencies) and ticks:
        ms = 1000.0 * result.latencies
        compute = 1000.0 * result.compute[1:]  # the first tick sets up VTK
        cpu = 1000.0 * result.cpu[1:]
        period = 1000.0 * run.scenario.estimator.update_period
        load = os.getloadavg()[0]
        print(
            f"igrip: latency (message receive → intent publish) over"
            f" {len(ms)} frames: median {np.median(ms):.1f} ms, p95"
            f" {np.percentile(ms, 95):.1f} ms, max {ms.max():.1f} ms\n"
            f"igrip: compute per tick (both hands) over {len(compute)} ticks:"
            f" median {np.median(compute):.1f} ms, p95"
            f" {np.percentile(compute, 95):.1f} ms, max {compute.max():.1f} ms;"
            f" {int(np.sum(compute > period))} tick(s) over the {period:.1f} ms"
            f" period\nigrip: CPU per tick (this thread): median {np.median(cpu):.1f}"
            f" ms, p95 {np.percentile(cpu, 95):.1f} ms; real-time factor"
            f" {run.simulated_time / run.wall_time:.2f}; load average {load:.1f}"
        )


def _Publish(args) -> int:
    """play a recording onto the LCM poses channel at real time

    Publishes each frame of a recording at its received time as the
    lcmt_viewer_draw `igrip live` reads, stamped with its capture time on
    this machine's clock (ms).
    """
    from igrip_drake.inputs.recording import ReadRecording

    _CheckLcmOptions(args, publishes=True)
    # As `run --realtime_rate` is checked, but 0 (unpaced) is no pace here.
    CheckNumber(args.realtime_rate, "--realtime_rate", low=0, low_open=True)
    recording = ReadRecording(args.recording)
    lcm = _Lcm(args.lcm_url)
    print(
        f"igrip: publishing {recording.num_frames} frames of {args.recording} on"
        f" {args.channel}",
        flush=True,
    )
    wall = PublishRecording(recording, lcm, args.channel, args.realtime_rate)
    print(f"igrip: published in {wall:.1f} s")
    return 0
