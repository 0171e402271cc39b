"""A study stops cleanly: SIGTERM to `igrip evaluate` (or Ctrl-C to its
process group, as a terminal sends it) stops its pool workers within
seconds, leaves no process behind and says what it did not finish."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import igrip_drake

ROOT = Path(igrip_drake.__file__).parent.parent


def _Session(sid: int) -> list[int]:
    """The processes of session `sid` (from /proc/<pid>/stat)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rpartition(")")[2].split()  # after "pid (comm)"
        if int(fields[3]) == sid and fields[0] != "Z":
            found.append(int(entry.name))
    return found


def _Children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(c) for c in text.split()]


def _WaitFor(condition, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux /proc")
@pytest.mark.parametrize(
    "signum, to_group", [(signal.SIGTERM, False), (signal.SIGINT, True)]
)
def test_a_signal_stops_the_workers_and_leaves_no_process(tmp_path, signum, to_group):
    command = [sys.executable, "-m", "igrip_drake.cli", "evaluate", "--quiet"]
    command += ["--participants", "2", "--trials", "24", "--idle", "0"]
    command += ["--jobs", "2", "--out", str(tmp_path / "out")]
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore")
    study = subprocess.Popen(
        command,
        env=env,
        start_new_session=True,  # its own session and process group
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        workers = lambda: len(_Children(study.pid)) >= 2  # noqa: E731
        assert _WaitFor(workers, 60), "the pool's workers never started"
        time.sleep(1.0)  # into their first tasks
        sent = time.monotonic()
        if to_group:
            os.killpg(study.pid, signum)
        else:
            os.kill(study.pid, signum)
        assert _WaitFor(lambda: not _Session(study.pid), 10), _Session(study.pid)
        stopped = time.monotonic() - sent
        out, err = study.communicate(timeout=5)
    finally:
        if study.poll() is None:
            os.killpg(study.pid, signal.SIGKILL)
            study.wait()
    assert study.returncode == 128 + signum, err
    assert "0 of 2 task(s); 2 not run, no report written" in err, err
    assert "Traceback" not in err, err
    assert not (tmp_path / "out" / "report.md").exists()
    assert stopped < 10
