"""The `igrip` command line.

Each subcommand is a handler taking the parsed arguments (`_Run`, ...),
whose docstring is the subcommand's help, and a function that adds its
parser (`_RunCommand`, ..., listed in SUBCOMMANDS) with AddCommand; the
options several subcommands share are defined once, in
`igrip_drake.app.arguments.OPTIONS`, and added by name (AddOptions).
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from igrip_drake.app.arguments import (
    SCENARIO_OPTIONS,
    VIEWING_OPTIONS,
    AddCommand,
    AddOptions,
    CheckCount,
    Commands,
    ScenarioFromArguments,
)
from igrip_drake.app.gate import CheckNumber, InputError
from igrip_drake.app.progress import ProgressBar
from igrip_drake.app.scenario import Recorded, ScenarioError, Simulated
from igrip_drake.inputs.models import ModelError
from igrip_drake.inputs.paths import (
    CheckArguments,
    InputFile,
    InputFolder,
    OutputFile,
    OutputFolder,
    PathError,
    PrepareOutputFile,
    RemoveCreatedFolders,
)
from igrip_drake.inputs.recording import RecordingError
from igrip_drake.visualization.replay import MAX_SCREENSHOT_SIDE, ReplayError

USER_ERRORS = (ScenarioError, RecordingError, ModelError, ReplayError, PathError)


def _Progress(
    args: argparse.Namespace, unit: str, decimals: int, log_step: float | None = None
):
    """The progress bar, unless --quiet: drawn on a terminal; off one, a
    plain line per `log_step` of the total (None: nothing)."""
    return None if args.quiet else ProgressBar(unit, decimals, log_step=log_step)


def _Run(args: argparse.Namespace) -> int:
    """run the estimator on a scenario or a recording

    Runs the estimator and prints, per hand, when target and grip were
    decided, against ground truth when the input has it. With no arguments:
    the default simulated scene.
    """
    from igrip_drake.app.runner import RUN_REPORT_OUTPUTS, RunScenario
    from igrip_drake.app.scenario import LoadScenarioInputs
    from igrip_drake.study.timeline import FormatTimeline

    scenario = ScenarioFromArguments(args)
    inputs = LoadScenarioInputs(scenario)
    if args.write_recording:
        from igrip_drake.inputs.recording import WriteRecording

        WriteRecording(inputs.recording, Path(args.write_recording))
    kind = "recording" if isinstance(scenario.source, Recorded) else "simulated"
    print(
        f"igrip: {kind} scene, {len(inputs.objects)} objects, hands"
        f" {', '.join(scenario.hands)}, {inputs.recording.duration:.1f} s"
        f" of data, {len(inputs.recording.trials)} ground-truth trial(s)"
    )
    log_file = Path(args.log_file) if args.log_file else None
    run = functools.partial(RunScenario, outputs=RUN_REPORT_OUTPUTS, log_file=log_file)
    _, meshcat = _RunViewed(args, run, scenario, inputs, FormatTimeline)
    if args.log_file:
        print(f"igrip: per-frame log written to {args.log_file}")
    if args.write_recording:
        print(f"igrip: input recording written to {args.write_recording}")
    if meshcat is not None:
        _FinishMeshcat(args, meshcat)
    return 0


def _RunViewed(args: argparse.Namespace, run, scenario, inputs, report):
    """Runs `run` (RunScenario, RunDeviceDemo) with the Meshcat and pace the
    arguments ask for; prints its `report` and speed. Returns (result,
    meshcat or None)."""
    meshcat = _StartMeshcat(args)
    realtime_rate = args.realtime_rate
    if realtime_rate is None:
        realtime_rate = 1.0 if args.meshcat else 0.0
    result = run(
        scenario,
        inputs=inputs,
        meshcat=meshcat,
        realtime_rate=realtime_rate,
        progress=_Progress(args, "s", 1),
    )
    print(report(result))
    print(
        f"igrip: {result.simulated_time:.1f} s simulated in {result.wall_time:.1f} s"
        f" (real-time factor {result.simulated_time / result.wall_time:.1f})"
    )
    return result, meshcat


def _StartMeshcat(args: argparse.Namespace):
    """The Meshcat of `run --meshcat` / `--html`, recording; None without."""
    if not (args.meshcat or args.html):
        return None
    from igrip_drake.visualization.replay import (
        StartLocalMeshcat,
        StartReplayRecording,
    )

    meshcat = StartLocalMeshcat(viewed=args.meshcat)
    if args.meshcat:
        print(f"igrip: Meshcat at {meshcat.web_url()}", flush=True)
        if sys.stdin.isatty():
            input("igrip: open it in a browser, then press Enter to start ")
    StartReplayRecording(meshcat, live=args.meshcat)
    return meshcat


def _FinishMeshcat(args: argparse.Namespace, meshcat) -> None:
    from igrip_drake.visualization.replay import ReplayHtml, WriteReplay

    # Both publish the recording to the browser.
    if args.html:
        size = WriteReplay(meshcat, Path(args.html))
        print(
            f"igrip: replay written to {args.html} ({size / 1e6:.1f} MB);"
            " open it in a browser, it plays offline"
        )
    else:
        ReplayHtml(meshcat)
    if args.meshcat and sys.stdin.isatty():
        input(
            "igrip: the run can be replayed from Meshcat's Animations controls;"
            " press Enter to quit "
        )


def _Screenshot(args: argparse.Namespace) -> int:
    """screenshot an HTML replay with a headless Chromium

    Opens a replay written by `igrip run --html` in a headless Chromium
    (Debian's `chromium`, or $IGRIP_CHROMIUM) and saves a PNG.
    """
    from igrip_drake.visualization.replay import CheckScreenshotSize, ScreenshotHtml

    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise ReplayError(f"--size: expected WIDTHxHEIGHT, got {args.size!r}") from None
    CheckScreenshotSize((width, height))
    CheckNumber(args.time, "--time", low=0, unit="s")
    # The replay itself is checked (CheckReplay) once a Chromium is found.
    ScreenshotHtml(
        Path(args.replay),
        Path(args.output),
        time=args.time,
        size=(width, height),
        hide_controls=not args.show_controls,
    )
    at = f" at {args.time:g} s" if args.time is not None else ""
    print(f"igrip: screenshot of {args.replay}{at} written to {args.output}")
    return 0


def _Simulate(args: argparse.Namespace) -> int:
    """write a simulated session as a recording

    Simulates the scenario's reaches and writes them, with ground truth, as
    a recording file.
    """
    from igrip_drake.app.scenario import LoadScenarioInputs
    from igrip_drake.inputs.recording import WriteRecording

    scenario = ScenarioFromArguments(args)
    if not isinstance(scenario.source, Simulated):
        raise ScenarioError("igrip simulate needs a scenario with a !Simulated source")
    inputs = LoadScenarioInputs(scenario)
    WriteRecording(inputs.recording, Path(args.output))
    print(
        f"igrip: wrote {args.output}: {len(inputs.recording.times)} frames,"
        f" {inputs.recording.duration:.1f} s, {len(inputs.recording.trials)} trial(s)"
    )
    return 0


def _DeviceDemo(args: argparse.Namespace) -> int:
    """i-GRIP driving a simulated assistive hand

    Runs the estimator composed with a Drake model of an assistive hand
    (models/assistive_hand.sdf) that pre-shapes for the decided grip, closes
    at contact and opens when the hand leaves; prints, per trial, when it
    pre-shaped and closed relative to contact. With no arguments: the
    embedded 'device_demo' scenario (reaches of both grips with both hands, a
    rest and reaches past the objects).
    """
    from igrip_drake.app.device_runner import FormatDeviceReport, RunDeviceDemo
    from igrip_drake.app.scenario import LoadScenarioInputs

    scenario = ScenarioFromArguments(args, default_name="device_demo")
    inputs = LoadScenarioInputs(scenario)
    print(
        f"igrip: device demo, {len(inputs.objects)} objects, an assistive hand on"
        f" the {' and '.join(scenario.hands)} hand(s), {inputs.recording.duration:.1f}"
        f" s of data, {len(inputs.recording.trials)} ground-truth trial(s)"
    )
    _, meshcat = _RunViewed(args, RunDeviceDemo, scenario, inputs, FormatDeviceReport)
    if meshcat is not None:
        _FinishMeshcat(args, meshcat)
    return 0


def _Evaluate(args: argparse.Namespace) -> int:
    """run the study (simulated cohort or recordings) and report

    Reproduces the paper's study: by default 11 simulated participants × 128
    reaches over hand × object × grip × executed/simulated × camera side,
    with idle segments; or every recording with ground truth in --recordings
    DIR. Reports the paper rule (both variants), the strict rule and the
    other metrics of BENCHMARK.md §3 for i-GRIP, the baselines and the
    ablations.
    """
    from igrip_drake.study.cohort import (
        CohortParams,
        CohortTasks,
        RecordingTasks,
        RunStudy,
        StudyScenario,
    )
    from igrip_drake.study.report import WriteStudy

    _CheckStudyArguments(args)
    base = StudyScenario(ScenarioFromArguments(args), args.ray_backend)
    if args.recordings:
        folder = Path(args.recordings)
        if args.scenario_file is None:  # the recordings' objects and hands
            base.objects, base.hands = [], []
        try:
            tasks = RecordingTasks(base, folder)
        except FileNotFoundError as e:
            raise ScenarioError(str(e)) from None
        source = f"{len(tasks)} recording(s) in {folder}"
    else:
        if not isinstance(base.source, Simulated):
            raise ScenarioError("igrip evaluate simulates: use --recordings DIR")
        cohort = {**COHORT_DEFAULTS, **_Given(args, COHORT_DEFAULTS)}
        params = CohortParams(
            participants=cohort["participants"],
            trials_per_participant=cohort["trials"],
            idle_per_participant=cohort["idle"],
            seed=cohort["seed"],
        )
        tasks = CohortTasks(base, params)
        source = (
            f"simulated cohort, {params.participants} participants ×"
            f" {params.trials_per_participant} reaches (+{params.idle_per_participant}"
            f" idle segments each), seed {params.seed}"
        )
    source += f"; rays cast by the {base.estimator.intent_metrics.ray_backend} backend"
    print(f"igrip: evaluating {source}: {len(tasks)} tasks")
    progress = _Progress(args, "tasks", 0, log_step=0.1)
    study = RunStudy(
        tasks,
        jobs=args.jobs,
        progress=progress,
        source=source,
        scheduler=args.scheduler,
    )
    out = Path(args.out)
    summary = WriteStudy(study, out, Path(args.json) if args.json else None)
    print(_StudySummary(summary["methods"]["igrip"]))
    print(
        f"igrip: wall time {study.wall_time:.0f} s on {study.jobs} process(es);"
        f" report in {out / 'report.md'}"
        + (f", JSON in {args.json}" if args.json else "")
    )
    return 0


COHORT_DEFAULTS = {"participants": 11, "trials": 128, "idle": 6, "seed": 0}
"""The simulated cohort of `igrip evaluate`, unless its options say
otherwise (they are None when not given: they do not apply to
--recordings)."""


def _Given(args: argparse.Namespace, names) -> dict:
    """The options of `names` given on the command line (not None)."""
    return {n: getattr(args, n) for n in names if getattr(args, n) is not None}


def _CheckStudyArguments(args: argparse.Namespace) -> None:
    """evaluate's numbers and the files it will write into --out, before the
    study runs (InputError naming the option)."""
    given = _Given(args, COHORT_DEFAULTS)
    if args.recordings and given:
        options = ", ".join(f"--{name}" for name in given)
        raise InputError(
            f"{options}: applies to the simulated cohort only, not to"
            " --recordings (each recording is evaluated as it is)"
        )
    CheckCount(given.get("participants"), "--participants")
    CheckCount(given.get("trials"), "--trials")
    CheckCount(given.get("idle"), "--idle", low=0)
    CheckCount(args.jobs, "--jobs")
    from igrip_drake.study.report import STUDY_FILES

    out = Path(args.out)
    for name in STUDY_FILES:
        PrepareOutputFile(out / name, "--out")


def _StudySummary(g: dict) -> str:
    """i-GRIP's figures of a study summary, beside the paper's (PAPER)."""
    from igrip_drake.study.report import PAPER, Figure

    # As the report writes them: "–" where nothing was scored (no reach, no
    # decided reach, no idle minute).
    def figure(key: str) -> str:
        return Figure(key, g[key])

    return (
        f"i-GRIP on {g['trials']} reaches ({g['idle_minutes']:.1f} min idle):\n"
        f"  paper rule (longest streak) target {figure('target_success_paper')}"
        f"  grip {figure('grip_success_paper')}"
        f"  (paper: {100 * PAPER['target_success_paper']:.1f} %"
        f" / {100 * PAPER['grip_success_paper']:.1f} %)\n"
        f"  mean delay   target {figure('mean_delay_target_s')}"
        f"  grip {figure('mean_delay_grip_s')}"
        f"  (paper: {PAPER['mean_delay_target_s']:.2f} s"
        f" / {PAPER['mean_delay_grip_s']:.2f} s)\n"
        f"  strict       {figure('strict_success')}"
        f"  joint strict {figure('joint_success_strict')}\n"
        f"  false activations {figure('false_activations_per_min')} per minute idle"
    )


def _Models(args: argparse.Namespace) -> int:
    """prepare the object models and show their cylinders, widths and grip zones"""
    from igrip_drake.inputs.models import LoadCatalogue, PrepareObjectModel

    names = args.names or list(LoadCatalogue())
    models = [PrepareObjectModel(name) for name in names]  # a bad one: no table
    print(
        f"{'object':22} {'height':>7} {'radius':>7} {'width/2':>7}"
        "  palmar z (m)     pinch z (m)"
    )
    for m in models:
        palmar = "[{:+.3f}, {:+.3f}]".format(*m.grip_zones.palmar)
        pinch = "[{:+.3f}, {:+.3f}]".format(*m.grip_zones.pinch)
        print(
            f"{m.name:22} {m.height:7.3f} {m.radius:7.3f} {m.half_width:7.3f}"
            f"  {palmar:16} {pinch}"
        )
    return 0


def _RunCommand(commands: Commands) -> None:
    run = AddCommand(commands, "run", _Run)
    AddOptions(run, *SCENARIO_OPTIONS, "--recording", "--log_file", "--write_recording")
    AddOptions(run, *VIEWING_OPTIONS, "--quiet")


def _SimulateCommand(commands: Commands) -> None:
    simulate = AddCommand(commands, "simulate", _Simulate)
    AddOptions(simulate, *SCENARIO_OPTIONS, "--seed")
    simulate.add_argument(
        "--output",
        "-o",
        type=OutputFile,
        required=True,
        metavar="PATH",
        help="recording to write",
    )


def _DeviceDemoCommand(commands: Commands) -> None:
    device = AddCommand(commands, "device-demo", _DeviceDemo)
    AddOptions(device, *SCENARIO_OPTIONS, *VIEWING_OPTIONS, "--quiet")


def _EvaluateCommand(commands: Commands) -> None:
    evaluate = AddCommand(commands, "evaluate", _Evaluate)
    AddOptions(evaluate, *SCENARIO_OPTIONS)
    evaluate.add_argument(
        "--recordings",
        type=InputFolder,
        metavar="DIR",
        help="evaluate these recordings (*.jsonl)",
    )
    cohort = COHORT_DEFAULTS
    evaluate.add_argument(
        "--participants",
        type=int,
        metavar="N",
        help=f"simulated participants (default {cohort['participants']})",
    )
    evaluate.add_argument(
        "--trials",
        type=int,
        metavar="N",
        help=f"reaches per participant (default {cohort['trials']})",
    )
    evaluate.add_argument(
        "--idle",
        type=int,
        metavar="N",
        help=f"idle segments per participant, 0 or more (default {cohort['idle']})",
    )
    AddOptions(evaluate, "--seed")
    evaluate.add_argument(
        "--ray_backend",
        metavar="{exact,render}",  # checked by cohort.StudyScenario
        help="how the study casts the cone rays, which the weighted sum and its"
        " ablations replay: exact (Embree: the same rays as the render, faster;"
        " the default unless the scenario sets another) or render (SceneGraph's"
        " label images, the estimator's default)",
    )
    evaluate.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="processes, 1 or more (default: the cores)",
    )
    evaluate.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the tasks on this Dask scheduler (tcp://host:8786)",
    )
    evaluate.add_argument(
        "--out",
        type=OutputFolder,
        default="out/evaluation",
        metavar="DIR",
        help="report.md, trials.csv, plots (default out/evaluation)",
    )
    evaluate.add_argument(
        "--json", type=OutputFile, metavar="PATH", help="also write the summary JSON"
    )
    AddOptions(evaluate, "--quiet")


def _ModelsCommand(commands: Commands) -> None:
    models = AddCommand(commands, "models", _Models)
    models.add_argument("names", nargs="*", help="catalogue names (default: all)")


def _ScreenshotCommand(commands: Commands) -> None:
    screenshot = AddCommand(commands, "screenshot", _Screenshot)
    screenshot.add_argument("replay", type=InputFile, metavar="HTML", help="the replay")
    screenshot.add_argument(
        "--output",
        "-o",
        type=OutputFile,
        required=True,
        metavar="PNG",
        help="screenshot to write",
    )
    screenshot.add_argument(
        "--time",
        type=float,
        metavar="S",
        help="the replay time to show (s, ≥ 0; default: where it stands after 8 s"
        " of play)",
    )
    screenshot.add_argument(
        "--size",
        default="1280x800",
        metavar="WxH",
        help="window size in pixels, each side 1 to"
        f" {MAX_SCREENSHOT_SIDE} (default 1280x800)",
    )
    screenshot.add_argument(
        "--show_controls", action="store_true", help="keep Meshcat's control panel"
    )


def _LiveCommands(commands: Commands) -> None:
    from igrip_drake.app.live import AddLiveCommands

    AddLiveCommands(commands)


def _ImportCommands(commands: Commands) -> None:
    from igrip_drake.inputs.importers.commands import AddImportCommands

    AddImportCommands(commands)


def _BenchCommands(commands: Commands) -> None:
    from igrip_drake.study.bench import AddBenchParser
    from igrip_drake.study.soak import AddSoakParser
    from igrip_drake.study.sweep_command import AddSweepParser

    AddBenchParser(commands)
    AddSweepParser(commands)
    AddSoakParser(commands)


SUBCOMMANDS: tuple[Callable[[Commands], None], ...] = (
    _RunCommand,
    _SimulateCommand,
    _DeviceDemoCommand,
    _EvaluateCommand,
    _ModelsCommand,
    _ScreenshotCommand,
    _LiveCommands,
    _ImportCommands,
    _BenchCommands,
)
"""The subcommands, in the order of `igrip --help`: each adds its parser,
with a `handler` default taking the parsed arguments and returning the exit
status."""


def _Parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="igrip",
        description="i-GRIP: which object a hand reaches for, and with which grip.",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    for add in SUBCOMMANDS:
        add(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `igrip`; returns the exit status."""
    args = _Parser().parse_args(argv)
    created: list[Path] = []  # output folders the gate made
    status = 2
    try:
        CheckArguments(args, created)  # the paths, before any work
        status = args.handler(args)
    except USER_ERRORS as e:
        print(f"igrip: error: {e}", file=sys.stderr)
    except OSError as e:  # a file named on the command line (or in a scenario)
        where = f"{e.filename}: " if e.filename else ""
        print(f"igrip: error: {where}{e.strerror or e}", file=sys.stderr)
    except KeyboardInterrupt as e:  # a study's says what it did not finish
        print(f"igrip: interrupted{f': {e}' if str(e) else ''}", file=sys.stderr)
        status = getattr(e, "exit_status", 130)
    finally:
        if status != 0:
            RemoveCreatedFolders(created)
    return status


if __name__ == "__main__":
    sys.exit(main())
