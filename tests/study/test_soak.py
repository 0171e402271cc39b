"""`igrip soak`: a few simulated minutes through the run path, in a fresh
process (its peak memory is the process's), with the flat-memory check."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import igrip_drake
from igrip_drake.app.scenario import DEFAULT_SCENARIO_FILE, LoadScenario
from igrip_drake.cli import main
from igrip_drake.study.soak import SoakMinute, SoakScenario, _Verdict

ROOT = Path(igrip_drake.__file__).parent.parent

CHEAP_RAYS = "{estimator: {intent_metrics: {ray_backend: exact, rays_across: 6}}}"
"""The exact ray backend with few rays: a few simulated minutes in about
30 s of CPU (the render backend's VTK costs most of a run's time)."""


def test_three_simulated_minutes_keep_memory_flat(tmp_path):
    command = [sys.executable, "-m", "igrip_drake.cli", "soak", "--minutes", "3"]
    command += ["--scenario_text", CHEAP_RAYS, "--log_file", str(tmp_path / "l.csv")]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    minutes = re.findall(r"minute (\d): peak RSS ([\d.]+) MB", done.stdout)
    assert [m for m, _ in minutes] == ["1", "2", "3"], done.stdout
    peaks = [float(p) for _, p in minutes]
    assert peaks[-1] <= 1.1 * peaks[0], done.stdout
    # The log was streamed: 3 minutes of both hands at 30 Hz, and a header.
    rows = (tmp_path / "l.csv").read_text().count("\n")
    assert abs(rows - (1 + 2 * 30 * 180)) <= 4


def test_the_verdict_fails_on_growth_beyond_the_tolerance(capsys):
    grown = [SoakMinute(1, 300.0, 290.0, 10.0), SoakMinute(5, 340.0, 330.0, 50.0)]
    assert _Verdict(grown, 0.1, 1.0) == 1
    assert "FAILED: memory grew 13.3 %" in capsys.readouterr().err
    assert _Verdict(grown, 0.15, 1.0) == 0


def test_the_soak_scenario_lasts_the_minutes_asked():
    base = LoadScenario(filename=DEFAULT_SCENARIO_FILE, scenario_name="mustard_pinch")
    scenario = SoakScenario(base, 2.0)
    assert scenario.duration == 120.0
    assert len(scenario.source.trials) > 120.0 / 10.0  # one pinch is < 10 s


@pytest.mark.parametrize("flags", [["--minutes", "0.5"], ["--tolerance", "nan"]])
def test_bad_soak_flags_are_one_line_errors(flags, capsys):
    assert main(["soak", *flags]) == 2
    assert capsys.readouterr().err.count("\n") == 1
