"""igrip live / igrip publish: the live loop on Drake's LCM reproduces `igrip
run --recording`'s decisions, in-process (memq://) and across two processes
on the loopback multicast URL; what it writes replays exactly."""

import csv
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from drake import lcmt_drake_signal, lcmt_viewer_draw

from igrip_drake.cli import main
from igrip_drake.inputs.recording import ReadRecording

UDPM = "udpm://239.255.76.67:7667?ttl=0"
PERIOD = 1 / 30


def Decisions(log_csv, shift=0.0) -> dict[str, list[tuple[float, str, str]]]:
    """Per hand, each change of (target, grip) in a per-frame log, at its
    tick time less `shift`."""
    changes, previous = {}, {}
    with open(log_csv) as f:
        for row in csv.DictReader(f):
            hand, target = row["hand"], row["target"]
            decision = (target, row["grip"] if target else "")
            if previous.get(hand) != decision:
                previous[hand] = decision
                changes.setdefault(hand, []).append(
                    (float(row["time"]) - shift, *decision)
                )
    return changes


def AssertSameDecisions(live, run, tolerance):
    assert set(live) == set(run)
    for hand in run:
        # The first row is the live loop's start (before any frame).
        got, expected = live[hand][1:], run[hand][1:]
        assert [d[1:] for d in got] == [d[1:] for d in expected], hand
        for (t_live, *_), (t_run, *_) in zip(got, expected, strict=True):
            assert abs(t_live - t_run) <= tolerance, (hand, t_live, t_run)


@pytest.fixture(scope="module")
def reaches(tmp_path_factory):
    """A short simulated recording (one right-hand pinch; both hands
    streamed, 4 objects) and `igrip run`'s log of it."""
    folder = tmp_path_factory.mktemp("live")
    recording = folder / "reach.jsonl"
    assert (
        main(["simulate", "--scenario_name", "mustard_pinch", "-o", str(recording)])
        == 0
    )
    log = folder / "run.csv"
    assert (
        main(["run", "--recording", str(recording), "--log_file", str(log), "--quiet"])
        == 0
    )
    return folder, recording, log


def Shift(live_recording, recording) -> float:
    """The live clock less the recording's (from the first capture times of
    the right hand, to the millisecond the poses messages carry)."""

    def first(path):
        r = ReadRecording(path)
        return r.times[np.flatnonzero(np.isfinite(r.hands["right"][:, 0]))[0]]

    return first(live_recording) - first(recording)


def LiveInProcess(recording, *more: str) -> int:
    """`igrip live` with the mustard_pinch scenario, playing `recording` on
    an in-process LCM (memq://), with the arguments `more`."""
    live = ["live", "--lcm_url", "memq://", "--scenario_name", "mustard_pinch"]
    return main([*live, "--play", str(recording), *more])


def test_live_in_process_reproduces_run(reaches, capsys):
    folder, recording, run_log = reaches
    live_log, written = folder / "live.csv", folder / "live.jsonl"
    writes = ["--log_file", str(live_log), "--write_recording", str(written)]
    status = LiveInProcess(recording, *writes, "--report_latency")
    assert status == 0
    out = capsys.readouterr().out
    assert "99 frames in" in out, out
    assert "latency (message receive → intent publish)" in out
    live = Decisions(live_log, Shift(written, recording))
    AssertSameDecisions(live, Decisions(run_log), PERIOD + 0.002)
    assert any(target for _, target, _ in live["right"])
    # What came in replays exactly: the same decisions at the same ticks.
    replay_log = folder / "replay.csv"
    assert (
        main(["run", "--recording", str(written), "--log_file", str(replay_log)]) == 0
    )
    AssertSameDecisions(Decisions(live_log), Decisions(replay_log), 1e-6)


def _MulticastWorks() -> bool:
    from pydrake.lcm import DrakeLcm

    try:
        a, b = DrakeLcm(UDPM), DrakeLcm(UDPM)
    except RuntimeError:
        return False
    got = []
    b.Subscribe("IGRIP_PROBE", got.append)
    a.Publish("IGRIP_PROBE", b"probe")
    deadline = time.monotonic() + 2.0
    while not got and time.monotonic() < deadline:
        b.HandleSubscriptions(50)
    return bool(got)


def _Igrip(*args) -> list[str]:
    return [sys.executable, "-m", "igrip_drake.cli", *args]


def _Line(text: str, word: str) -> str:
    return next(line for line in text.splitlines() if word in line)


def _Junk(lcm) -> None:
    """A message that does not decode and one with an unknown link, each
    twice: each kind must be reported once."""
    m = lcmt_viewer_draw()
    m.timestamp = round(1000 * time.time())  # on this machine's clock
    m.num_links, m.link_name = 1, ["teapot"]
    m.robot_num, m.position, m.quaternion = [0], [[0.0, 0.0, 0.0]], [[1.0, 0, 0, 0]]
    for _ in range(2):
        lcm.Publish("IGRIP_POSES", b"junk, not lcm")
        time.sleep(0.05)
        lcm.Publish("IGRIP_POSES", m.encode())
        time.sleep(0.05)
        m.timestamp += 1


def test_publish_and_live_across_processes(reaches, tmp_path):
    """`igrip publish` in one process, `igrip live` in another, on the
    loopback multicast URL; Ctrl-C ends live cleanly (exit 0, log and
    recording written). Skipped only if multicast does not work here."""
    if not _MulticastWorks():
        pytest.skip(
            f"LCM multicast ({UDPM}) does not reach this host's loopback"
            " (e.g. `ip route add 224.0.0.0/4 dev lo` enables it)"
        )
    from pydrake.lcm import DrakeLcm

    folder, recording, _ = reaches
    # The right hand only: half the work per tick, for a loaded machine.
    scenario = tmp_path / "right.yaml"
    scenario.write_text(
        f"hands: [right]\nsource: !Recorded {{file: {recording}}}\nobjects:\n"
        + "".join(f"- {{name: {n}}}\n" for n in ReadRecording(recording).object_names)
    )
    run_log = tmp_path / "run.csv"
    run = ["run", "--recording", str(recording), "--scenario_file", str(scenario)]
    assert main([*run, "--log_file", str(run_log), "--quiet"]) == 0
    live_log, written = tmp_path / "live.csv", tmp_path / "live.jsonl"
    env = {**os.environ, "PYTHONWARNINGS": "error"}
    live = subprocess.Popen(
        _Igrip(
            "live",
            "--lcm_url",
            UDPM,
            "--scenario_file",
            str(scenario),
            "--log_file",
            str(live_log),
            "--write_recording",
            str(written),
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert "igrip: live on IGRIP_POSES" in live.stdout.readline()
        lcm = DrakeLcm(UDPM)
        intents = []
        lcm.Subscribe("IGRIP_INTENT_RIGHT", intents.append)
        _Junk(lcm)
        publish = subprocess.run(
            _Igrip("publish", "--recording", str(recording), "--lcm_url", UDPM),
            capture_output=True,
            text=True,
            env=env,
            timeout=60,
        )
        assert publish.returncode == 0, publish.stderr
        lcm.HandleSubscriptions(200)
        live.send_signal(signal.SIGINT)
        out, err = live.communicate(timeout=60)
    finally:
        if live.poll() is None:
            live.kill()
    assert live.returncode == 0, err
    assert out.count("does not decode") == 2  # reported once, then summed up
    assert "2 × malformed" in out and "2 × unknown_link:teapot" in out
    assert out.count("link 'teapot' is neither") == 2
    frames_in = int(_Line(out, "frames in").split()[2])
    if "superseded" in out or frames_in < 101:
        # LcmSubscriberSystem holds the newest message only, and the kernel
        # drops datagrams once the socket's buffer is full: a loop that falls
        # behind real time loses frames (and says so, or shows a gap). The
        # comparison with `igrip run` is then meaningless; the in-process
        # test still makes it.
        pytest.skip(
            "igrip live fell behind real time on this machine (load average"
            f" {os.getloadavg()[0]:.1f}): {frames_in} of 101 frames taken in"
        )
    AssertSameDecisions(
        Decisions(live_log, Shift(written, recording)),
        Decisions(run_log),
        PERIOD + 0.005,
    )
    signal_message = lcmt_drake_signal.decode(intents[-1])
    assert signal_message.coord[:4] == [
        "target_index",
        "target_confidence",
        "grip",
        "target_distance",
    ]
    assert signal_message.dim == 4 + 4 + 1


def test_sigint_ends_live_cleanly(reaches, tmp_path, capsys):
    """Ctrl-C in the middle of a stream: exit 0, the log and the frames that
    came in written (in-process, so that it runs wherever multicast does
    not)."""
    import threading

    _, recording, _ = reaches
    log, written = tmp_path / "live.csv", tmp_path / "live.jsonl"
    default = signal.getsignal(signal.SIGINT)

    def interrupt():  # 1.5 s after the loop has taken SIGINT over
        while signal.getsignal(signal.SIGINT) is default:
            time.sleep(0.01)
        time.sleep(1.5)
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Thread(target=interrupt, daemon=True)
    timer.start()
    try:
        status = LiveInProcess(
            recording, "--log_file", str(log), "--write_recording", str(written)
        )
    finally:
        timer.join(timeout=30)
    assert status == 0
    frames = ReadRecording(written).num_frames
    assert 0 < frames < 99  # stopped mid-stream
    assert f"{frames} frames in" in capsys.readouterr().out
    assert log.stat().st_size > 0
