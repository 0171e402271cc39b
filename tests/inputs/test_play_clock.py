"""PlayClock: play time starts at the first event and skips long gaps."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from igrip_drake.inputs.play_clock import MAX_GAP, PlayClock


def test_play_time_starts_at_the_first_capture():
    for start in (0.0, -1.5, 1.7e9):
        times = start + np.arange(5) * 0.1
        clock = PlayClock.Of(times, times + 0.05)
        np.testing.assert_allclose(clock.Play(times), np.arange(5) * 0.1, atol=1e-6)
        assert clock.end == pytest.approx(0.45, abs=1e-6)
        assert clock.skipped == 0.0
    identity = PlayClock.Of([0.0, 0.1], [0.0, 0.1])
    assert identity.Play(0.1) == 0.1 and identity.Recorded(0.1) == 0.1


def test_with_a_period_play_time_starts_at_the_tick_before():
    """On the estimator's ticks, play time 0 is a tick of the recorded clock:
    a recording that starts within a tick of 0 plays on its own clock."""
    period = 1 / 30
    for start, origin in ((0.0029, 0.0), (-1.49, -1.5), (1.7e9 + 0.01, 1.7e9)):
        times = start + np.arange(5) * 0.1
        clock = PlayClock.Of(times, times + 0.05, update_period=period)
        assert clock.Recorded(0.0) == pytest.approx(origin, abs=1e-6)
    simulated = np.array([0.0029, 0.0315])
    clock = PlayClock.Of(simulated, simulated + 0.08, update_period=period)
    np.testing.assert_array_equal(clock.Play(simulated), simulated)


def test_a_long_gap_is_shortened_by_whole_ticks():
    period = 1 / 30
    times = np.array([0.0, 0.1, 3600.2, 3600.3])
    received = times + 0.05
    clock = PlayClock.Of(times, received, update_period=period)
    play = clock.Play(times)
    gap = play[2] - clock.Play(received[1])
    assert MAX_GAP <= gap < MAX_GAP + period
    assert clock.skipped == pytest.approx(round(clock.skipped / period) * period)
    # Frames keep their phase to the ticks, and their latency.
    np.testing.assert_allclose(clock.Play(received) - play, 0.05, atol=1e-9)
    np.testing.assert_allclose(clock.Recorded(play), times, atol=1e-9)
    assert clock.end == pytest.approx(play[-1] + 0.05)
    # A play time inside the shortened gap is that far into the gap.
    assert clock.Recorded(play[1] + 10.0) == pytest.approx(10.1)
    exact = PlayClock.Of(times, received)
    assert exact.Play(times[2]) - exact.Play(received[1]) == pytest.approx(MAX_GAP)
    assert PlayClock.Of(times, received, max_gap=np.inf).skipped == 0.0


def test_a_long_latency_is_a_gap_too():
    """A frame delivered an hour late ends the run about MAX_GAP later."""
    clock = PlayClock.Of([0.0, 0.1], [0.05, 3600.0])
    assert clock.end == pytest.approx(0.1 + MAX_GAP)


def test_non_finite_times_are_refused():
    with pytest.raises(ValueError, match="finite"):
        PlayClock.Of([0.0, np.inf], [0.0, np.inf])
    with pytest.raises(ValueError, match="max_gap"):
        PlayClock.Of([0.0], [0.0], max_gap=0.0)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    st.lists(st.floats(0.0, 100.0), min_size=1, max_size=30),
    st.lists(st.floats(0.0, 5.0), min_size=30, max_size=30),
    st.floats(-2e9, 2e9),
    st.floats(0.5, 20.0),
)
def test_the_map_keeps_the_order_of_events(steps, latencies, start, max_gap):
    """Events keep their order, no gap shrinks below max_gap, and the end is
    bounded by the data: at most max_gap (+ a tick) per event."""
    times = start + np.cumsum(np.asarray(steps) + 1e-3)
    received = times + np.asarray(latencies[: len(times)])
    clock = PlayClock.Of(times, received, max_gap=max_gap, update_period=1 / 30)
    events = np.sort(np.concatenate([times, received]))
    play = clock.Play(events)
    assert 0.0 <= play[0] < 1 / 30 + 1e-9 * max(1.0, abs(start))
    gaps, played = np.diff(events), np.diff(play)
    tolerance = 1e-6 * max(1.0, abs(start))
    assert np.all(played >= np.minimum(gaps, max_gap) - tolerance)
    assert np.all(played <= gaps + tolerance)
    assert clock.end <= len(events) * (max_gap + 1 / 30) + tolerance
    np.testing.assert_allclose(clock.Recorded(play), events, atol=tolerance)
