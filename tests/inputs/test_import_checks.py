"""The importers' and the models' input checks: `igrip import` checks its
paths (--output first) before parsing anything, names the input that holds
no frames and a repeated --object; an unreadable mesh, a folder or an empty
name says what is wrong with it, in one line."""

from pathlib import Path

import pytest

from igrip_drake.cli import main
from igrip_drake.inputs.importers.mediapipe import ReadBopScene
from igrip_drake.inputs.models import ModelError, PrepareObjectModel
from igrip_drake.inputs.recording import RecordingError

MAPPING = ["--time", "t", "--right", "x,y,z"]


def Fails(capsys, argv) -> str:
    """The one error line of `igrip argv` (exit status 2, no traceback)."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("igrip: error: "), err
    return err.removeprefix("igrip: error: ")


@pytest.fixture
def bad_csv(tmp_path) -> Path:
    """A CSV whose third line is wrong: an error there would mean that the
    input was parsed before the paths were checked."""
    path = tmp_path / "m.csv"
    path.write_text("t,x,y,z\n0,1,2,3\n0.1,1,abc,3\n")
    return path


def Csv(source, output, *more) -> list[str]:
    return ["import", "csv", str(source), "-o", str(output), *MAPPING, *more]


def test_the_output_is_checked_before_parsing(bad_csv, tmp_path, capsys):
    error = Fails(capsys, Csv(bad_csv, tmp_path))
    assert error == f"--output: {tmp_path}: is a folder; expected a file name"
    regular = tmp_path / "regular"
    regular.write_text("")
    error = Fails(capsys, Csv(bad_csv, regular / "x.jsonl"))
    assert error == (
        f"--output: {regular / 'x.jsonl'}: cannot create the folder (a file is in"
        " the way)"
    )
    if Path("/proc/self").is_dir():  # a folder that takes no new file
        error = Fails(capsys, Csv(bad_csv, "/proc/o.jsonl"))
        assert error.startswith("--output: /proc/o.jsonl: cannot write (")
        assert "No such file" not in error


def test_the_inputs_are_checked_first(bad_csv, tmp_path, capsys):
    out = tmp_path / "new" / "o.jsonl"
    error = Fails(capsys, Csv(tmp_path / "none.csv", out))
    assert error == f"input: {tmp_path / 'none.csv'}: no such file"
    assert Fails(capsys, Csv(tmp_path, out)).endswith("is a folder, not a file")
    error = Fails(capsys, Csv(bad_csv, out, "--trials", str(tmp_path / "none")))
    assert error == f"--trials: {tmp_path / 'none'}: no such file"
    assert not (tmp_path / "new").exists()  # the folder made for --output: removed


def test_an_input_without_frames_is_named(tmp_path, capsys):
    header = tmp_path / "h.csv"
    header.write_text("t,x,y,z\n")
    out = tmp_path / "o.jsonl"
    assert (
        Fails(capsys, Csv(header, out)) == f"{header}: no frames: only the header row"
    )
    landmarks = tmp_path / "hands.jsonl"
    landmarks.write_text("\n")
    argv = ["import", "mediapipe", str(landmarks), "-o", str(out)]
    argv += ["--intrinsics", "600,600,320,240", "--image_size", "640,480"]
    assert Fails(capsys, argv) == f"{landmarks}: no frames: no result lines"
    assert not out.exists()


def test_a_repeated_object_is_refused(tmp_path, capsys):
    source = tmp_path / "m.csv"
    source.write_text("t,x,y,z\n0,1,2,3\n")
    out = tmp_path / "o.jsonl"
    objects = ["--object", "a=1,2,3", "--object", "a=1,2,3"]
    error = Fails(capsys, Csv(source, out, *objects))
    assert error == "--object: expected each object once, got 'a' twice"
    assert main(Csv(source, out, "--object", "a=1,2,3", "--object", "b=1,2,3")) == 0


def test_a_bop_scene_is_checked_first(tmp_path, capsys):
    landmarks = tmp_path / "hands.jsonl"
    landmarks.write_text("{not json\n")
    argv = ["import", "mediapipe", str(landmarks), "-o", str(tmp_path / "o.jsonl")]
    argv += ["--image_size", "640,480", "--bop_scene"]
    error = Fails(capsys, [*argv, "/nonexist"])
    assert error == "--bop_scene: /nonexist: no such folder"
    error = Fails(capsys, [*argv, str(tmp_path)])
    assert error.startswith(f"--bop_scene: {tmp_path}: no scene_gt.json")
    with pytest.raises(RecordingError, match="no scene_gt.json"):
        ReadBopScene(tmp_path, {})


@pytest.mark.parametrize(
    "name, data, error",
    [
        ("rand.stl", bytes(range(156, 256)), "not a valid STL mesh: neither a binary"),
        ("rand.obj", b"\xff\xfe\x00" * 30, "not a valid OBJ mesh: not text"),
        ("empty.stl", b"", "not a valid STL mesh: the file is empty"),
    ],
)
def test_an_unreadable_mesh_says_what_is_wrong(tmp_path, name, data, error):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(ModelError) as e:
        PrepareObjectModel(str(path), cache_dir=tmp_path / "cache")
    assert str(e.value).startswith(f"{path}: {error}")
    assert "module" not in str(e.value).lower()


def test_models_names_a_folder_and_an_empty_name(tmp_path, capsys):
    error = Fails(capsys, ["models", str(tmp_path)])
    assert error == f"{tmp_path}: expected a mesh file (OBJ/STL/PLY), got a folder"
    error = Fails(capsys, ["models", ""])
    assert error == "expected a mesh path or a catalogue name, got an empty string"
