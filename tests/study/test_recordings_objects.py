"""Regression tests: one-hand recordings run and evaluate; `evaluate
--recordings` takes the objects from a scenario (user meshes) and checks the
recordings before running anything."""

import dataclasses

import pytest
import trimesh

from igrip_drake.cli import main
from igrip_drake.inputs.recording import ReadRecording, WriteRecording
from tests.scenes import Reach, Scene


def RightOnly(path) -> None:
    """Rewrites the recording at `path` with its right hand only."""
    r = ReadRecording(path)
    r = dataclasses.replace(
        r,
        hands={"right": r.hands["right"]},
        hand_confidence={"right": r.hand_confidence["right"]},
    )
    WriteRecording(r, path)


SCENE = """\
objects:
- {{name: my_cup, mesh: cup.obj, position: [0.05, 0.2, 0.0]}}
- {{name: 005_tomato_soup_can, position: [0.25, 0.2, 0.0]}}
hands: [right]
source: !Simulated
  seed: 3
  trials:
  - {{hand: right, target: {target}, grip: palmar, executed: true}}
"""


@pytest.fixture(scope="module")
def user_scene(tmp_path_factory):
    """A scenario with a user mesh and the right hand only, and its
    simulated session written as a recording."""
    folder = tmp_path_factory.mktemp("user_scene")
    trimesh.creation.cylinder(radius=0.04, height=0.1).export(folder / "cup.obj")
    scenario = folder / "scene.yaml"
    scenario.write_text(SCENE.format(target="my_cup"))
    recordings = folder / "recordings"
    recordings.mkdir()
    recording = recordings / "cup.jsonl"
    status = main(["simulate", "--scenario_file", str(scenario), "-o", str(recording)])
    assert status == 0
    RightOnly(recording)
    return folder, scenario, recording


def test_one_hand_recording_runs(tmp_path, capsys):
    """A right-hand-only recording runs with the default scenario (it used to
    end in a traceback from RecordingSource)."""
    scenario = tmp_path / "right.yaml"
    scenario.write_text(Scene(Reach(), x=0.08))
    recording = tmp_path / "right.jsonl"
    assert (
        main(["simulate", "--scenario_file", str(scenario), "-o", str(recording)]) == 0
    )
    RightOnly(recording)
    capsys.readouterr()
    assert main(["run", "--recording", str(recording), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "hands right," in out
    # A scenario that names a hand the recording lacks: one line, no traceback.
    both = tmp_path / "both.yaml"
    both.write_text(f"hands: [left, right]\nsource: !Recorded {{file: {recording}}}\n")
    assert main(["run", "--scenario_file", str(both), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "no stream for the scenario's hand(s) ['left']" in err
    assert len(err.strip().splitlines()) == 1


def test_evaluate_user_mesh_recordings(user_scene, tmp_path, capsys):
    folder, scenario, recording = user_scene
    out = tmp_path / "out"
    args = ["evaluate", "--recordings", str(recording.parent), "--quiet"]
    # Without the scenario, the user's object is not in the catalogue: one
    # line before anything runs (it used to fail at scoring, after the run).
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "object 'my_cup' is not in the catalogue" in err
    assert not out.exists()
    assert main([*args, "--out", str(out), "--scenario_file", str(scenario)]) == 0
    assert "i-GRIP on 1 reaches" in capsys.readouterr().out
    assert (out / "trials.csv").read_text().count("my_cup") >= 1


def test_evaluate_checks_objects_first(user_scene, tmp_path, capsys):
    folder, _, recording = user_scene
    other = tmp_path / "other.yaml"
    other.write_text(
        "objects:\n- {name: 006_mustard_bottle}\n- {name: 005_tomato_soup_can}\n"
        "source: !Recorded {file: any.jsonl}\n"
    )
    out = tmp_path / "out"
    status = main(
        [
            "evaluate",
            "--recordings",
            str(recording.parent),
            "--scenario_file",
            str(other),
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert status == 2
    err = capsys.readouterr().err
    assert "cup.jsonl: objects ['005_tomato_soup_can', 'my_cup'] differ" in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()
