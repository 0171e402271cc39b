"""The input gate: every path and number a user gives is checked before any
simulation or estimation starts, and a bad one is one InputError line
naming the option (or the scenario field) and the file.

A command-line path option declares what it names with its argparse
`type`: `InputFile`, `InputFolder`, `OutputFile` or `OutputFolder` (str
subclasses; parsing has no side effect). `CheckArguments`, which `igrip`'s
main calls on the parsed arguments before the subcommand's handler, checks
each of them: an input must exist, be a file (a folder) and be readable;
an output must not be a folder (a file), its folder is created if missing
(for every output alike) and it must be writable there, which is tried by
creating it (and removing it again if it did not exist). The paths inside a
scenario (a `!Recorded` file, object meshes) and its catalogue names are
checked by `CheckScenarioFiles`, the numbers of the options by
`CheckNumber`. A command that fails removes the (empty) folders the
gate created (RemoveCreatedFolders).
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

from igrip_drake.app.scenario import Recorded, Scenario, ScenarioError
from igrip_drake.inputs.models import MESH_SUFFIXES, LoadCatalogue, ModelError


class InputError(ScenarioError):
    """A path or number given by the user that cannot be used; the message
    names the option or field and the file."""


class InputFile(str):
    """An option's value naming a file to read."""


class InputFolder(str):
    """An option's value naming a folder to read."""


class OutputFile(str):
    """An option's value naming a file to write."""


class OutputFolder(str):
    """An option's value naming a folder to write into."""


def CheckInputFile(path: str | Path, what: str) -> Path:
    """`path`, if it is a readable file; else InputError "`what`: PATH: ..."."""
    path = Path(path).expanduser()
    if not path.exists():
        raise InputError(f"{what}: {path}: no such file")
    if path.is_dir():
        raise InputError(f"{what}: {path}: is a folder, not a file")
    if not os.access(path, os.R_OK):
        raise InputError(f"{what}: {path}: not readable")
    return path


def CheckInputFolder(path: str | Path, what: str) -> Path:
    """`path`, if it is a readable folder; else InputError."""
    path = Path(path).expanduser()
    if not path.exists():
        raise InputError(f"{what}: {path}: no such folder")
    if not path.is_dir():
        raise InputError(f"{what}: {path}: is a file, not a folder")
    if not os.access(path, os.R_OK | os.X_OK):
        raise InputError(f"{what}: {path}: not readable")
    return path


def _MakeFolder(folder: Path, what: str, path: Path, created: list[Path]) -> None:
    """Creates `folder` and its missing parents, appending them to `created`
    (the outermost first)."""
    missing = [f for f in (folder, *folder.parents) if not f.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        created.extend(reversed(missing))
    except OSError as e:
        reason = e.strerror or str(e)
        if isinstance(e, (FileExistsError, NotADirectoryError)):
            reason = "a file is in the way"
        raise InputError(
            f"{what}: {path}: cannot create the folder ({reason})"
        ) from None


def PrepareOutputFile(
    path: str | Path, what: str, created: list[Path] | None = None
) -> Path:
    """`path`, once its folder exists (the folders it creates are appended to
    `created`) and a file can be written there (tried: created and removed
    again if it was not there, opened for appending if it was, so nothing is
    lost); else InputError "`what`: PATH: ..."."""
    path = Path(path).expanduser()
    if path.is_dir():
        raise InputError(f"{what}: {path}: is a folder; expected a file name")
    _MakeFolder(path.parent, what, path, created if created is not None else [])
    existed = path.exists()
    try:
        with open(path, "a"):
            pass
    except OSError as e:
        raise InputError(f"{what}: {path}: cannot write ({e.strerror or e})") from None
    if not existed:
        path.unlink(missing_ok=True)
    return path


def PrepareOutputFolder(
    path: str | Path, what: str, created: list[Path] | None = None
) -> Path:
    """`path`, created if missing (with its parents, appended to `created`),
    once a file can be written in it; else InputError."""
    path = Path(path).expanduser()
    if path.exists() and not path.is_dir():
        raise InputError(f"{what}: {path}: is a file; expected a folder")
    _MakeFolder(path, what, path, created if created is not None else [])
    try:
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as e:
        raise InputError(f"{what}: {path}: cannot write ({e.strerror or e})") from None
    return path


def CheckArguments(args: argparse.Namespace, created: list[Path]) -> None:
    """Checks every path option of the parsed `args` (those of an InputFile,
    InputFolder, OutputFile or OutputFolder type), in the order given;
    raises the first problem as one InputError naming the option. The
    folders it creates for outputs are appended to `created`, for
    RemoveCreatedFolders if the command then fails."""
    for dest, value in vars(args).items():
        what = _OptionName(dest)
        if isinstance(value, InputFile):
            CheckInputFile(value, what)
        elif isinstance(value, InputFolder):
            CheckInputFolder(value, what)
        elif isinstance(value, OutputFile):
            PrepareOutputFile(value, what, created)
        elif isinstance(value, OutputFolder):
            PrepareOutputFolder(value, what, created)


def RemoveCreatedFolders(created: list[Path]) -> None:
    """Removes the folders CheckArguments created that are still empty (a
    failed command leaves nothing behind)."""
    for folder in reversed(created):
        try:
            folder.rmdir()
        except OSError:
            pass  # not empty (written into), or gone


POSITIONAL_ARGUMENTS = ("grid", "replay")
"""The path arguments that are positional (named so in messages); every
other is the option --<dest>."""


def _OptionName(dest: str) -> str:
    return dest if dest in POSITIONAL_ARGUMENTS else f"--{dest}"


def CheckNumber(
    value: float | None,
    what: str,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    unit: str = "",
) -> None:
    """Raises InputError "`what`: expected ..., got VALUE" unless `value` is
    None or a finite number in [low, high] (`low` excluded if `low_open`)."""
    if value is None:
        return
    too_low = value <= low if low_open else value < low
    if math.isfinite(value) and not too_low and value <= high:
        return
    bounds = []
    if low > -math.inf:
        bounds.append(f"{'>' if low_open else '≥'} {low:g}")
    if high < math.inf:
        bounds.append(f"≤ {high:g}")
    where = f" {' and '.join(bounds)}" if bounds else ""
    unit = f" ({unit})" if unit else ""
    raise InputError(f"{what}: expected a finite number{where}{unit}, got {value:g}")


def CheckScenarioFiles(scenario: Scenario, where: str, source: bool = True) -> None:
    """Checks the files a scenario names (its `!Recorded` file unless not
    `source`, its objects' meshes) and its catalogue names, before anything
    is read or simulated; InputError "`where`: FIELD: ..." otherwise."""
    if source and isinstance(scenario.source, Recorded) and scenario.source.file:
        CheckInputFile(scenario.Resolve(scenario.source.file), f"{where}: source.file")
    catalogue = None
    for i, placement in enumerate(scenario.objects):
        field = f"{where}: objects[{i}]"
        if placement.mesh:
            path = CheckInputFile(scenario.Resolve(placement.mesh), f"{field}.mesh")
            if path.suffix.lower() not in MESH_SUFFIXES:
                raise InputError(
                    f"{field}.mesh: {path}: expected an OBJ, STL or PLY file"
                )
            continue
        if catalogue is None:
            try:
                catalogue = LoadCatalogue()
            except ModelError as e:
                raise InputError(str(e)) from None
        if placement.name not in catalogue:
            raise InputError(
                f"{field}.name: {placement.name!r} is not a catalogue object"
                f" (known: {', '.join(catalogue)}); give a mesh for another"
            )
