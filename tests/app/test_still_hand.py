"""A still hand next to an object is not a reach (issue 12, defect 3).

On main 7bdab27 a right hand held still 4 cm in front of the mustard bottle
committed to it (the weighted sum at 0.27–0.33 s: its slow weights give the
distances alone the commit threshold; the evidence selector after 5 s with
1 cm of correlated position noise: arrival kept and amplified what a noise
excursion toward the bottle gave), and `igrip device-demo` on it
pre-shaped and closed. Both selectors now need a movement toward the object
beyond the position noise; these run the whole estimator on recordings
through the CLI and the device demo.
"""

import csv

import numpy as np
import pytest

from igrip_drake.app.device_runner import DeviceRunEvents, RunDeviceDemo
from igrip_drake.app.scenario import LoadScenario
from igrip_drake.cli import main
from igrip_drake.inputs.recording import Recording, Trial, WriteRecording

PERIOD = 1 / 30
# The default scene's objects, by their mesh frames' positions (upright).
OBJECTS = {
    "003_cracker_box": [-0.24, 0.18, 0.0],
    "021_bleach_cleanser": [-0.08, 0.18, 0.0],
    "006_mustard_bottle": [0.08, 0.18, 0.0],
    "005_tomato_soup_can": [0.24, 0.18, 0.0],
}
# In front of the mustard bottle, 10 cm up: its mesh is 4.0 cm away here,
# and 0.5 cm away at the contact point.
BESIDE = np.array([0.08, 0.085, 0.10])
CONTACT = np.array([0.08, 0.12, 0.10])
SELECTORS = ("evidence", "weighted_sum")


def HandRecording(
    path, *, rest, noise=0.0, seed=0, reach_from=None, reach_duration=0.9
):
    """Writes a one-hand recording: the right hand still at BESIDE for
    `rest` seconds (a rest trial), then, with `reach_from`, a minimum-jerk
    reach from there to CONTACT and a 1 s hold (a reach trial). `noise`:
    the σ (m, per axis) of AR(1) position noise with a 0.1 s correlation
    time, what a depth camera adds."""
    start = BESIDE if reach_from is None else np.asarray(reach_from)
    duration = rest + (0.0 if reach_from is None else reach_duration + 1.0)
    times = np.arange(0.0, duration + 0.5 * PERIOD, PERIOD)
    s = np.clip((times - rest) / reach_duration, 0.0, 1.0)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    positions = start + shape[:, None] * (CONTACT - start)
    rng = np.random.default_rng(seed)
    a = np.exp(-PERIOD / 0.1)
    error = np.zeros(3)
    for k in range(len(times)):
        error = a * error + np.sqrt(1 - a * a) * rng.normal(0.0, noise, 3)
        positions[k] += error
    n, m = len(times), len(OBJECTS)
    trials = [Trial("right", None, None, None, 0.0, 0.0, rest, rest, kind="rest")]
    if reach_from is not None:
        contact = rest + reach_duration
        trials.append(
            Trial(
                "right",
                "006_mustard_bottle",
                "palmar",
                True,
                rest,
                rest,
                contact,
                duration,
            )
        )
    WriteRecording(
        Recording(
            times=times,
            received_times=times.copy(),
            hands={"right": positions},
            hand_confidence={"right": np.ones(n)},
            object_names=list(OBJECTS),
            object_positions=np.tile(np.array(list(OBJECTS.values())), (n, 1, 1)),
            object_quaternions=np.tile([1.0, 0.0, 0.0, 0.0], (n, m, 1)),
            object_detected=np.ones((n, m), dtype=bool),
            trials=trials,
        ),
        path,
    )
    return path


@pytest.fixture(scope="module")
def still_hands(tmp_path_factory):
    """20 s still beside the bottle: without noise (as in the issue), and
    with 1 cm of correlated noise."""
    folder = tmp_path_factory.mktemp("still")
    return {
        "zero noise": HandRecording(folder / "still.jsonl", rest=20.0),
        "1 cm noise": HandRecording(
            folder / "noisy.jsonl", rest=20.0, noise=0.01, seed=0
        ),
    }


@pytest.mark.parametrize("noise", ["zero noise", "1 cm noise"])
@pytest.mark.parametrize("selector", SELECTORS)
def test_a_still_hand_beside_an_object_commits_nothing(
    still_hands, tmp_path, capsys, selector, noise
):
    log = tmp_path / "log.csv"
    argv = ["run", "--recording", str(still_hands[noise]), "--selector", selector]
    assert main([*argv, "--log_file", str(log), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "(no decision)" in out
    assert "false activations 0 in 1 idle segment(s)" in out
    with open(log) as f:
        rows = [r for r in csv.DictReader(f) if r["tracked"] == "1"]
    distance = np.array([float(r["distance:006_mustard_bottle"]) for r in rows])
    assert float(rows[-1]["time"]) > 19.9
    assert 0.03 < np.median(distance) < 0.05  # the fixture: 4 cm from it
    assert all(r["target"] == "" for r in rows)


@pytest.mark.parametrize("selector", SELECTORS)
def test_the_device_neither_preshapes_nor_closes_beside_a_still_hand(
    tmp_path, capsys, selector
):
    """8 s of the noisy still hand (both selectors committed within 6 s on
    7bdab27): through the CLI, and the device's own events."""
    HandRecording(tmp_path / "still.jsonl", rest=8.0, noise=0.01, seed=0)
    scenario_file = tmp_path / "still.yaml"
    scenario_file.write_text("source: !Recorded {file: still.jsonl}\n")
    argv = ["device-demo", "--scenario_file", str(scenario_file)]
    assert main([*argv, "--selector", selector, "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "0 closure(s) and 0 pre-shape(s) in 1 idle segment(s)" in out
    scenario = LoadScenario(
        data=f"{{source: !Recorded {{file: {tmp_path / 'still.jsonl'}}},"
        f" estimator: {{target_selector: {{method: {selector}}}}}}}"
    )
    (rest,) = DeviceRunEvents(RunDeviceDemo(scenario))
    assert (rest.preshapes, rest.closures, rest.closed_time) == (0, 0, None)


@pytest.mark.parametrize("selector", SELECTORS)
def test_a_still_hand_that_starts_to_reach_is_still_detected(
    tmp_path, capsys, selector
):
    """Still for 5 s 10 cm in front of the bottle, then a 0.9 s reach to
    it: nothing during the rest, the bottle before contact."""
    path = HandRecording(
        tmp_path / "reach.jsonl", rest=5.0, reach_from=[0.08, 0.025, 0.10]
    )
    argv = ["run", "--recording", str(path), "--selector", selector, "--quiet"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "false activations 0 in 1 idle segment(s)" in out
    assert "identified before contact: target 1/1" in out
