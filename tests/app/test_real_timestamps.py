"""Real timestamps: a recording on any clock (Unix-epoch seconds, before 0)
plays from its first frame, and a long gap costs no more than MaxGap of
simulated time, with the decisions of the run that plays all of it.

Run as a script, it prints the wall times of the same data with and
without an epoch offset or a 1 h gap (a benchmark, not a test):

    PYTHONPATH=. python tests/app/test_real_timestamps.py [--seconds S]
"""

import argparse
import dataclasses
import math

import numpy as np
import pytest
from pydrake.geometry import SceneGraph
from pydrake.systems.framework import DiagramBuilder

from igrip_drake.app.diagrams.igrip_diagram import AddScenarioEstimator
from igrip_drake.app.runner import ReusedDiagrams, RunResult, RunScenario
from igrip_drake.app.scenario import (
    LoadScenario,
    LoadScenarioInputs,
    ScenarioHands,
    ScenarioInputs,
)
from igrip_drake.inputs.play_clock import MAX_GAP
from igrip_drake.inputs.recording import Recording
from igrip_drake.inputs.systems.recording_source import RecordingSource

SCENARIO = """
objects:
- {name: 006_mustard_bottle, position: [0.0, 0.18, 0.0]}
- {name: 005_tomato_soup_can, position: [0.16, 0.18, 0.0]}
hands: [right]
source: !Simulated
  trials:
  - {hand: right, target: 006_mustard_bottle, grip: pinch}
  - {hand: right, target: 005_tomato_soup_can, grip: palmar}
"""
PERIOD = 1 / 30
EPOCH = 1_765_000_000.0  # a Unix time, a whole number of ticks
DECISIONS = ("target_object_index", "grip")


def Delayed(recording: Recording, after: float, by: float) -> Recording:
    """`recording` with every time from `after` on `by` later (a gap, or
    with after = -inf a clock offset); the trials' times too."""

    def Shift(times):
        times = np.asarray(times, dtype=float)
        return times + np.where(times >= after, by, 0.0)

    def Trial(trial):
        fields = ("start_time", "onset_time", "contact_time", "end_time")
        moved = {f: float(Shift(getattr(trial, f))) for f in fields}
        return dataclasses.replace(trial, **moved)

    return dataclasses.replace(
        recording,
        times=Shift(recording.times),
        received_times=recording.received_times
        + np.where(recording.times >= after, by, 0.0),
        trials=[Trial(t) for t in recording.trials],
    )


def PlaysEveryGap(scenario, meshcat, inputs):
    """MakeIgripDiagram, with a source that shortens no gap."""
    builder = DiagramBuilder()
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    source = RecordingSource(
        inputs.recording, scenario.hands, update_period=PERIOD, max_gap=np.inf
    )
    builder.AddNamedSystem("recording_source", source)
    AddScenarioEstimator(builder, scene_graph, scenario, inputs, meshcat, source)
    return builder.Build()


def AssertSameRun(run: RunResult, reference: RunResult, rtol_time=0.0):
    """Every tick of `run` is a tick of `reference` at the same recorded
    time (within float rounding), with the same decisions and outputs (the
    posterior to what decayed evidence may leave after a shortened gap)."""
    for hand, log in run.hands.items():
        ref = reference.hands[hand]
        k = np.searchsorted(ref.times, log.times - 1e-6)
        tolerance = 1e-6 + rtol_time * np.abs(log.times)
        np.testing.assert_array_less(np.abs(ref.times[k] - log.times), tolerance)
        for name, values in log.outputs.items():
            expected = ref.outputs[name][k]
            if name == "hand_tracking":  # [tracked, estimate time (play)]
                np.testing.assert_array_equal(values[:, 0], expected[:, 0])
                continue
            atol = 5e-3 if "probabilit" in name or "confidence" in name else 1e-6
            if name in DECISIONS:
                atol = 0.0
            np.testing.assert_allclose(values, expected, atol=atol, err_msg=name)


def Prepared():
    scenario = LoadScenario(data=SCENARIO)
    inputs = LoadScenarioInputs(scenario)
    scenario.hands = ScenarioHands(scenario, inputs.recording.hands)
    return scenario, inputs


def test_a_recording_on_any_clock_plays_from_its_first_frame():
    """Epoch seconds, a start before 0, a recording wholly before 0: the
    same decisions at the same ticks of the recording's clock, the same
    simulated time, as the recording starting at 0."""
    scenario, inputs = Prepared()
    reused = ReusedDiagrams()
    reference = reused.Run(scenario, inputs)
    assert any((reference.hands["right"].outputs["target_object_index"] >= 0).flat)
    for offset in (EPOCH, -1.5, -100.0):
        moved = Delayed(inputs.recording, -np.inf, offset)
        run = reused.Run(scenario, ScenarioInputs(moved, inputs.objects))
        assert math.isclose(run.simulated_time, reference.simulated_time, abs_tol=1e-6)
        log = run.hands["right"]
        assert log.times[0] == offset  # the recording's clock
        shifted = dataclasses.replace(
            run, hands={"right": dataclasses.replace(log, times=log.times - offset)}
        )
        AssertSameRun(shifted, reference, rtol_time=1e-15)


def test_a_long_gap_is_jumped_over_with_the_full_runs_decisions():
    """A 25 s gap in mid-reach, after the target is chosen: the run plays
    MAX_GAP of it, with the decisions and outputs, at every tick, of the
    run that plays all of it (the estimator restarts after the gap in
    both); the log is on the recording's clock."""
    scenario, inputs = Prepared()
    plain = RunScenario(scenario, inputs=inputs)
    targets = plain.hands["right"].outputs["target_object_index"][:, 0]
    chosen = plain.hands["right"].times[np.argmax(targets >= 0)]
    gap = 25.0
    gapped = ScenarioInputs(
        Delayed(inputs.recording, chosen + 0.2, gap), inputs.objects
    )
    run = RunScenario(scenario, inputs=gapped)
    full = RunScenario(scenario, inputs=gapped, make_diagram=PlaysEveryGap)
    assert full.simulated_time == plain.simulated_time + gap
    # The gap between events (the last delivery, the next capture) is
    # shortened to MAX_GAP by whole ticks.
    assert gap - MAX_GAP - 0.3 < run.clock.skipped <= gap - MAX_GAP
    assert math.isclose(round(run.clock.skipped / PERIOD) * PERIOD, run.clock.skipped)
    assert math.isclose(run.simulated_time, full.simulated_time - run.clock.skipped)
    assert full.clock.skipped == 0.0
    AssertSameRun(run, full)
    # The filter restarts at the first frame after the gap, from its
    # initial covariance (not from a 25 s prediction's).
    log = run.hands["right"]
    estimate_time = log.outputs["hand_tracking"][:, 1]  # play time
    before = estimate_time[np.searchsorted(log.times, chosen + 0.2)]
    first = np.argmax(estimate_time > before + 1.0)
    velocity_variance = log.outputs["hand_state_covariance"][first, 3 * 9 + 3]
    initial = scenario.estimator.hand_state_estimator.initial_velocity_std**2
    assert 0.2 * initial < velocity_variance <= initial
    assert log.times[-1] > chosen + gap  # and the reach after it is played


def test_a_run_never_spins_forever():
    """A time of inf (which the reader refuses) or an infinite duration
    stops before any simulation: the end is finite and bounded by the data."""
    scenario, inputs = Prepared()
    times = inputs.recording.times.copy()
    times[-1] = np.inf
    endless = dataclasses.replace(inputs.recording, times=times)
    with pytest.raises(ValueError, match="finite"):
        RunScenario(scenario, inputs=ScenarioInputs(endless, inputs.objects))
    forever = dataclasses.replace(scenario, duration=np.inf)
    with pytest.raises(ValueError, match="finite"):
        RunScenario(forever, inputs=inputs)


def Bench(seconds: float) -> None:
    """Prints the wall time of one simulated session (the default
    scenario's, cut to `seconds`) as is, in epoch seconds, and with a 1 h
    gap in the middle (and both), each on a fresh diagram."""
    scenario = LoadScenario(data="source: !Simulated {seed: 0}")
    inputs = LoadScenarioInputs(scenario)
    recording = inputs.recording
    keep = recording.times <= seconds
    recording = dataclasses.replace(
        recording,
        times=recording.times[keep],
        received_times=recording.received_times[keep],
        hands={h: v[keep] for h, v in recording.hands.items()},
        hand_confidence={h: v[keep] for h, v in recording.hand_confidence.items()},
        object_positions=recording.object_positions[keep],
        object_quaternions=recording.object_quaternions[keep],
        object_detected=recording.object_detected[keep],
        trials=[t for t in recording.trials if t.end_time <= seconds],
    )
    middle = float(recording.times[len(recording.times) // 2])
    variants = {
        "as recorded": recording,
        "epoch seconds": Delayed(recording, -np.inf, EPOCH),
        "1 h gap": Delayed(recording, middle, 3600.0),
        "epoch + 1 h gap": Delayed(Delayed(recording, middle, 3600.0), -np.inf, EPOCH),
    }
    print(f"{recording.num_frames} frames, hands {list(recording.hands)}")
    print(f"{'variant':<16} {'span (s)':>10} {'simulated':>10} {'wall (s)':>9}")
    for name, variant in variants.items():
        run = RunScenario(scenario, inputs=ScenarioInputs(variant, inputs.objects))
        span = variant.times[-1] - variant.times[0]
        print(
            f"{name:<16} {span:>10.1f} {run.simulated_time:>10.1f}"
            f" {run.wall_time:>9.2f}",
            flush=True,
        )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=Bench.__doc__)
    parser.add_argument("--seconds", type=float, default=30.0)
    Bench(parser.parse_args().seconds)
