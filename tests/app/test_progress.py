import io

from igrip_drake.app.progress import ProgressBar


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_bar_draws_in_place_and_ends_the_line():
    stream = _Terminal()
    bar = ProgressBar("s", decimals=1, stream=stream)
    bar(1.0, 4.0, elapsed=2.0)
    bar(4.0, 4.0, elapsed=8.0)
    first, last = stream.getvalue().split("\r")[1:]
    bar_text = "  [" + "#" * 7 + "." * 23 + "]"
    assert first == bar_text + " 1.0/4.0 s,    2 s elapsed, ~   6 s left"
    assert last.startswith("  [" + "#" * 30 + "] 4.0/4.0 s") and last.endswith("\n")


def test_bar_counts_tasks_and_measures_its_own_time():
    stream = _Terminal()
    ProgressBar("tasks", stream=stream)(3, 10)
    assert "3/10 tasks" in stream.getvalue()
    assert "s elapsed" in stream.getvalue()


def test_bar_draws_nothing_off_a_terminal():
    stream = io.StringIO()
    ProgressBar("s", stream=stream)(1, 2)
    assert stream.getvalue() == ""


def test_off_a_terminal_a_log_step_writes_plain_lines():
    stream = io.StringIO()
    bar = ProgressBar("tasks", stream=stream, log_step=0.25)
    for done in range(11):
        bar(done, 10, elapsed=float(done))
    lines = stream.getvalue().splitlines()
    # At 3, 5, 8 and 10 of 10: each time another quarter is done.
    assert [line.split("]")[1].split(",")[0] for line in lines] == [
        " 3/10 tasks",
        " 5/10 tasks",
        " 8/10 tasks",
        " 10/10 tasks",
    ]
    assert "\r" not in stream.getvalue()
