"""The `igrip` command line."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from pathlib import Path

from igrip_drake.app.scenario import (
    DEFAULT_SCENARIO_FILE,
    LoadScenario,
    Recorded,
    Scenario,
    ScenarioError,
    Simulated,
)
from igrip_drake.inputs.models import ModelError
from igrip_drake.inputs.recording import RecordingError
from igrip_drake.visualization.replay import ReplayError

USER_ERRORS = (ScenarioError, RecordingError, ModelError, ReplayError)


def _Scenario(args: argparse.Namespace, default_name: str = "default") -> Scenario:
    """The scenario named by the arguments (`default_name` of the embedded
    file if none)."""
    if args.scenario_file is None:
        scenario = LoadScenario(
            filename=DEFAULT_SCENARIO_FILE,
            scenario_name=args.scenario_name or default_name,
        )
    else:
        scenario = LoadScenario(
            filename=args.scenario_file, scenario_name=args.scenario_name
        )
    if getattr(args, "recording", None):
        scenario.source = Recorded(file=str(Path(args.recording).resolve()))
        if args.scenario_file is None:
            scenario.objects = []  # take the recording's objects
    if getattr(args, "seed", None) is not None:
        if not isinstance(scenario.source, Simulated):
            raise ScenarioError("--seed applies to simulated sources only")
        scenario.source = dataclasses.replace(scenario.source, seed=args.seed)
    if getattr(args, "duration", None) is not None:
        scenario.duration = args.duration
    return scenario


def _Progress(enabled: bool):
    if not enabled or not sys.stderr.isatty():
        return None

    def report(t: float, end: float) -> None:
        done = int(30 * t / end)
        sys.stderr.write(f"\r  [{'#' * done}{'.' * (30 - done)}] {t:6.1f}/{end:.1f} s")
        if t >= end:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return report


def _Run(args: argparse.Namespace) -> int:
    from igrip_drake.app.runner import RunScenario, WriteLog
    from igrip_drake.app.scenario import LoadScenarioInputs
    from igrip_drake.study.timeline import FormatTimeline

    scenario = _Scenario(args)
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
    result, meshcat = _RunViewed(args, RunScenario, scenario, inputs, FormatTimeline)
    if args.log_file:
        WriteLog(result, Path(args.log_file))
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
        progress=_Progress(not args.quiet),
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
    import logging

    from pydrake.geometry import StartMeshcat

    from igrip_drake.visualization.replay import StartReplayRecording

    # Drake announces every Meshcat server; we print the URL only when it is
    # meant to be opened.
    logger = logging.getLogger("drake")
    previous = logger.level
    logger.setLevel(logging.WARNING)
    try:
        meshcat = StartMeshcat()
    finally:
        logger.setLevel(previous)
    if args.meshcat:
        print(f"igrip: Meshcat at {meshcat.web_url()}", flush=True)
        if sys.stdin.isatty():
            input("igrip: open it in a browser, then press Enter to start ")
    StartReplayRecording(meshcat, live=args.meshcat)
    return meshcat


def _FinishMeshcat(args: argparse.Namespace, meshcat) -> None:
    from igrip_drake.visualization.replay import ReplayHtml

    html = ReplayHtml(meshcat)  # also publishes the recording to the browser
    if args.html:
        path = Path(args.html)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(html, encoding="utf-8")
        print(
            f"igrip: replay written to {path} ({path.stat().st_size / 1e6:.1f} MB);"
            " open it in a browser, it plays offline"
        )
    if args.meshcat and sys.stdin.isatty():
        input(
            "igrip: the run can be replayed from Meshcat's Animations controls;"
            " press Enter to quit "
        )


def _Screenshot(args: argparse.Namespace) -> int:
    from igrip_drake.visualization.replay import ScreenshotHtml

    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise ReplayError(f"--size: expected WIDTHxHEIGHT, got {args.size!r}") from None
    ScreenshotHtml(
        Path(args.html),
        Path(args.output),
        time=args.time,
        size=(width, height),
        hide_controls=not args.show_controls,
    )
    at = f" at {args.time:g} s" if args.time is not None else ""
    print(f"igrip: screenshot of {args.html}{at} written to {args.output}")
    return 0


def _Simulate(args: argparse.Namespace) -> int:
    from igrip_drake.app.scenario import LoadScenarioInputs
    from igrip_drake.inputs.recording import WriteRecording

    scenario = _Scenario(args)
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
    from igrip_drake.app.device_runner import FormatDeviceReport, RunDeviceDemo
    from igrip_drake.app.scenario import LoadScenarioInputs

    scenario = _Scenario(args, default_name="device_demo")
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
    from igrip_drake.study.cohort import (
        CohortParams,
        CohortTasks,
        ProgressBar,
        RecordingTasks,
        RunStudy,
    )
    from igrip_drake.study.report import WriteStudy

    base = _Scenario(args)
    if args.recordings:
        folder = Path(args.recordings)
        if not folder.is_dir():
            raise ScenarioError(f"{folder}: no such folder of recordings")
        try:
            tasks = RecordingTasks(base, folder)
        except FileNotFoundError as e:
            raise ScenarioError(str(e)) from None
        source = f"{len(tasks)} recording(s) in {folder}"
    else:
        if not isinstance(base.source, Simulated):
            raise ScenarioError("igrip evaluate simulates: use --recordings DIR")
        params = CohortParams(
            participants=args.participants,
            trials_per_participant=args.trials,
            idle_per_participant=args.idle,
            seed=args.seed if args.seed is not None else 0,
        )
        for name in ("participants", "trials", "idle"):
            if getattr(args, name) < (0 if name == "idle" else 1):
                raise ScenarioError(f"--{name}: expected a positive count")
        tasks = CohortTasks(base, params)
        source = (
            f"simulated cohort, {params.participants} participants ×"
            f" {params.trials_per_participant} reaches (+{params.idle_per_participant}"
            f" idle segments each), seed {params.seed}"
        )
    print(f"igrip: evaluating {source}: {len(tasks)} tasks")
    progress = None if args.quiet else ProgressBar()
    study = RunStudy(
        tasks,
        jobs=args.jobs,
        progress=progress,
        source=source,
        scheduler=args.scheduler,
    )
    out = Path(args.out)
    summary = WriteStudy(study, out, Path(args.json) if args.json else None)
    g = summary["methods"]["igrip"]

    def pct(x):
        return f"{100 * x:5.1f} %"

    print(
        f"i-GRIP on {g['trials']} reaches ({g['idle_minutes']:.1f} min idle):\n"
        f"  paper rule (longest streak) target {pct(g['target_success_paper'])}"
        f"  grip {pct(g['grip_success_paper'])}"
        f"  (paper: 89.9 % / 94.8 %)\n"
        f"  mean delay   target {g['mean_delay_target_s']:.2f} s"
        f"  grip {g['mean_delay_grip_s']:.2f} s  (paper: 0.52 s / 0.39 s)\n"
        f"  strict       {pct(g['strict_success'])}"
        f"  joint strict {pct(g['joint_success_strict'])}\n"
        f"  false activations {g['false_activations_per_min']:.3f} per minute idle"
    )
    print(
        f"igrip: wall time {study.wall_time:.0f} s on {study.jobs} process(es);"
        f" report in {out / 'report.md'}"
        + (f", JSON in {args.json}" if args.json else "")
    )
    return 0


def _Models(args: argparse.Namespace) -> int:
    from igrip_drake.inputs.models import LoadCatalogue, PrepareObjectModel

    names = args.names or list(LoadCatalogue())
    print(f"{'object':22} {'height':>7} {'radius':>7}  palmar z (m)     pinch z (m)")
    for name in names:
        m = PrepareObjectModel(name)
        palmar = "[{:+.3f}, {:+.3f}]".format(*m.grip_zones.palmar)
        pinch = "[{:+.3f}, {:+.3f}]".format(*m.grip_zones.pinch)
        print(f"{m.name:22} {m.height:7.3f} {m.radius:7.3f}  {palmar:16} {pinch}")
    return 0


def _Parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="igrip",
        description="i-GRIP: which object a hand reaches for, and with which grip.",
    )
    commands = parser.add_subparsers(dest="command", required=True)

    def scenario_options(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--scenario_file",
            metavar="PATH",
            help="scenario YAML (default: the embedded simulated scene)",
        )
        p.add_argument(
            "--scenario_name",
            metavar="NAME",
            help="top-level key of the scenario in the file"
            " (the embedded file has 'default', 'mustard_pinch' and 'device_demo')",
        )

    def viewing_options(p: argparse.ArgumentParser) -> None:
        """What a simulated run takes: seed, duration, Meshcat, replay, pace."""
        p.add_argument("--seed", type=int, help="seed of a simulated source")
        p.add_argument(
            "--duration", type=float, metavar="S", help="stop after S seconds"
        )
        p.add_argument(
            "--meshcat",
            action="store_true",
            help="watch it live in Meshcat (prints the URL; real time by default)",
        )
        p.add_argument(
            "--html",
            metavar="PATH",
            help="write the run as a self-contained HTML replay (plays offline)",
        )
        p.add_argument(
            "--realtime_rate",
            type=float,
            metavar="R",
            help="pace the run at R times real time (default: 1 with --meshcat,"
            " otherwise as fast as possible)",
        )
        p.add_argument("--quiet", action="store_true", help="no progress bar")

    run = commands.add_parser(
        "run",
        help="run the estimator on a scenario or a recording",
        description="Runs the estimator and prints, per hand, when target and grip"
        " were decided, against ground truth when the input has it. With no"
        " arguments: the default simulated scene.",
    )
    scenario_options(run)
    run.add_argument(
        "--recording",
        metavar="PATH",
        help="play this recording (JSON Lines, see README) instead of the"
        " scenario's source",
    )
    run.add_argument(
        "--log_file", metavar="PATH", help="write a per-frame CSV log here"
    )
    run.add_argument(
        "--write_recording",
        metavar="PATH",
        help="also write the input streams (e.g. the simulated ones) as a recording",
    )
    viewing_options(run)
    run.set_defaults(handler=_Run)

    simulate = commands.add_parser(
        "simulate",
        help="write a simulated session as a recording",
        description="Simulates the scenario's reaches and writes them, with ground"
        " truth, as a recording file.",
    )
    scenario_options(simulate)
    simulate.add_argument("--seed", type=int, help="seed of the simulation")
    simulate.add_argument(
        "--output", "-o", required=True, metavar="PATH", help="recording to write"
    )
    simulate.set_defaults(handler=_Simulate)

    device = commands.add_parser(
        "device-demo",
        help="i-GRIP driving a simulated assistive hand",
        description="Runs the estimator composed with a Drake model of an assistive"
        " hand (models/assistive_hand.sdf) that pre-shapes for the decided grip,"
        " closes at contact and opens when the hand leaves; prints, per trial, when"
        " it pre-shaped and closed relative to contact. With no arguments: the"
        " embedded 'device_demo' scenario (reaches of both grips with both hands,"
        " a rest and reaches past the objects).",
    )
    scenario_options(device)
    viewing_options(device)
    device.set_defaults(handler=_DeviceDemo)

    evaluate = commands.add_parser(
        "evaluate",
        help="run the study (simulated cohort or recordings) and report",
        description="Reproduces the paper's study: by default 11 simulated"
        " participants × 128 reaches over hand × object × grip ×"
        " executed/simulated × camera side, with idle segments; or every"
        " recording with ground truth in --recordings DIR. Reports the paper"
        " rule (both variants), the strict rule and the other metrics of"
        " BENCHMARK.md §3 for i-GRIP, the baselines and the ablations.",
    )
    scenario_options(evaluate)
    evaluate.add_argument(
        "--recordings", metavar="DIR", help="evaluate these recordings (*.jsonl)"
    )
    evaluate.add_argument("--participants", type=int, default=11, metavar="N")
    evaluate.add_argument(
        "--trials", type=int, default=128, metavar="N", help="reaches per participant"
    )
    evaluate.add_argument(
        "--idle", type=int, default=6, metavar="N", help="idle segments per participant"
    )
    evaluate.add_argument("--seed", type=int, help="seed of the cohort (default 0)")
    evaluate.add_argument(
        "--jobs", type=int, metavar="N", help="processes (default: the cores)"
    )
    evaluate.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the tasks on this Dask scheduler (tcp://host:8786)",
    )
    evaluate.add_argument(
        "--out",
        default="out/evaluation",
        metavar="DIR",
        help="report.md, trials.csv, plots (default out/evaluation)",
    )
    evaluate.add_argument("--json", metavar="PATH", help="also write the summary JSON")
    evaluate.add_argument("--quiet", action="store_true", help="no progress bar")
    evaluate.set_defaults(handler=_Evaluate)

    models = commands.add_parser(
        "models",
        help="prepare the object models and show their cylinders and grip zones",
    )
    models.add_argument("names", nargs="*", help="catalogue names (default: all)")
    models.set_defaults(handler=_Models)

    screenshot = commands.add_parser(
        "screenshot",
        help="screenshot an HTML replay with a headless Chromium",
        description="Opens a replay written by `igrip run --html` in a headless"
        " Chromium (Debian's `chromium`, or $IGRIP_CHROMIUM) and saves a PNG.",
    )
    screenshot.add_argument("html", metavar="HTML", help="the replay")
    screenshot.add_argument(
        "--output", "-o", required=True, metavar="PNG", help="screenshot to write"
    )
    screenshot.add_argument(
        "--time",
        type=float,
        metavar="S",
        help="the replay time to show (default: where it stands after 8 s of play)",
    )
    screenshot.add_argument(
        "--size", default="1280x800", metavar="WxH", help="window size in pixels"
    )
    screenshot.add_argument(
        "--show_controls", action="store_true", help="keep Meshcat's control panel"
    )
    screenshot.set_defaults(handler=_Screenshot)

    from igrip_drake.study.bench import AddBenchParser
    from igrip_drake.study.sweep_command import AddSweepParser

    AddBenchParser(commands)
    AddSweepParser(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `igrip`; returns the exit status."""
    args = _Parser().parse_args(argv)
    try:
        return args.handler(args)
    except USER_ERRORS as e:
        print(f"igrip: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("igrip: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
