import numpy as np
import pytest
from numpy.testing import assert_allclose

from igrip_drake.study import scoring as ev

T = np.round(np.arange(0, 2.0001, 0.1), 3)  # 21 frames, 0.1 s apart


def Flags(pattern: str) -> np.ndarray:
    return np.array([c == "1" for c in pattern])


def test_paper_rule_as_written():
    # window [0.0, 1.0]: 11 frames; right from 0.3 on → 8/11 = 73 % > 70 %.
    correct = Flags("000" + "1" * 8 + "0" * 10)
    rule = ev.PaperRuleAsWritten(T, correct, 0.0, 1.0)
    assert rule.success
    assert_allclose(rule.identification_time, 0.3)
    assert_allclose(rule.delay, 0.3)
    assert_allclose(rule.margin, 0.7)
    # right from 0.4: 7/11 = 64 % → failure, still identified at 0.4.
    rule = ev.PaperRuleAsWritten(T, Flags("0000" + "1" * 17), 0.0, 1.0)
    assert not rule.success and rule.identification_time == pytest.approx(0.4)


def test_paper_rule_wrong_at_the_end_uses_the_longest_run():
    correct = Flags("11111111100" + "0" * 10)  # 9/11 right, wrong at the end
    rule = ev.PaperRuleAsWritten(T, correct, 0.0, 1.0)
    assert rule.success and rule.identification_time == pytest.approx(0.0)
    never = ev.PaperRuleAsWritten(T, np.zeros(21, bool), 0.0, 1.0)
    assert not never.success and never.identification_time is None


def test_paper_rule_longest_streak_counts_from_its_start():
    # window [0, 1]: 1 1 0 0 0 1 1 1 1 1 0 → longest streak starts at 0.5;
    # from there 5/6 right = 83 % → success (the written rule: 7/11 = 64 %).
    correct = Flags("11000111110" + "0" * 10)
    streak = ev.PaperRuleLongestStreak(T, correct, 0.0, 1.0)
    assert streak.success and streak.identification_time == pytest.approx(0.5)
    assert not ev.PaperRuleAsWritten(T, correct, 0.0, 1.0).success


def test_speed_onset_and_end():
    # speed: rest, rise to a peak of 1.0 at t = 0.6, fall to 0.1, stay.
    speeds = np.array(
        [0.0, 0.05, 0.2, 0.5, 0.8, 0.9, 1.0, 0.7, 0.4, 0.2, 0.12, 0.1, 0.1] + [0.1] * 8
    )
    onset, end = ev.SpeedOnsetEnd(T, speeds, 0.0, 2.0)
    assert_allclose(onset, 0.2)  # rose through 10 % of the peak
    assert_allclose(end, 1.1)  # first ≤ 1.1 × post-peak minimum (0.1)
    # A noise spike at rest, before the movement, is not its onset.
    noisy = speeds.copy()
    noisy[0] = 0.3
    assert_allclose(ev.SpeedOnsetEnd(T, noisy, 0.0, 2.0)[0], 0.2)
    # Resting noise above 10 % of the peak: with the rest given, the onset
    # is where the speed rises above that noise floor.
    floored = speeds.copy()
    floored[:2] = [0.15, 0.12]
    assert_allclose(ev.SpeedOnsetEnd(T, floored, 0.0, 2.0)[0], 0.0)
    assert_allclose(ev.SpeedOnsetEnd(T, floored, 0.0, 2.0, rest_until=0.1)[0], 0.2)


def test_smoothed_speed_and_noise_floor():
    t = np.cumsum(np.full(40, 1 / 30)) + 0.003 * np.sin(np.arange(40))  # jitter
    p = np.outer(t, [0.3, -0.4, 0.0])  # 0.5 m/s
    p[10] = np.nan  # a lost frame
    speed = ev.SmoothedSpeed(t, p)
    assert_allclose(speed, 0.5, rtol=1e-9)
    assert np.isnan(ev.SmoothedSpeed(t[:2], p[:2])).all()  # too few frames
    rest = np.array([1.0, 2.0, 3.0, 4.0, 100.0])
    assert ev.NoiseFloor(rest, 0.0) == 3.0
    assert_allclose(ev.NoiseFloor(rest, 1.0), 3.0 + 1.4826)
    assert ev.NoiseFloor(np.zeros(0)) == 0.0
    outlier = np.zeros((9, 3))
    outlier[4] = 1.0
    assert_allclose(ev.MedianFiltered(outlier), 0.0)


def _MinimumJerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def test_movement_onset_on_a_noisy_slow_reach():
    """A tracker's noisy rest (3 mm per frame at 30 fps, and outliers) then
    a slow minimum-jerk reach (0.25 m in 1.4 s, peak 0.33 m/s): the old
    detector (10 % of the peak of the frame-to-frame speed, 5-frame average)
    finds the onset in the rest noise; MovementWindow finds it where 10 % of
    the peak falls (8.6 % of the duration after the true onset)."""
    from igrip_drake.inputs.recording import Trial

    rng = np.random.default_rng(3)
    times = np.arange(0.0, 3.5, 1 / 30)
    t0, duration = 0.8, 1.4
    x = 0.25 * _MinimumJerk((times - t0) / duration)
    positions = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    positions += 0.003 * rng.standard_normal(positions.shape)
    positions[[5, 40, 70]] += 0.05  # outliers
    trial = Trial("right", "a", "pinch", True, 0.0, t0, t0 + duration, 3.5)
    old_speed = np.concatenate(
        [[0.0], np.linalg.norm(np.diff(positions, axis=0), axis=1) * 30]
    )
    old_speed = np.convolve(old_speed, np.ones(5) / 5, mode="same")
    old = ev.SpeedOnsetEnd(times, old_speed, t0 - 0.3, t0 + duration + 0.3)
    assert old[0] - t0 < -0.25  # the old detector: in the rest's noise
    onset, end = ev.MovementWindow(times, positions, trial)
    assert 0.03 <= onset - t0 <= 0.2
    assert abs(end - (t0 + duration)) < 0.25


def test_commitments_strict_rule():
    # onset 0, contact 1.0: deadline = min(0.8, 0.85) = 0.8.
    none, a, b = -1, 0, 1
    good = np.array([none] * 5 + [a] * 16)  # committed to a at 0.5, held
    stats = ev.Commitments(T, good, a, 0.0, 1.0)
    assert stats.strict_success and stats.strict_time == pytest.approx(0.5)
    assert stats.first_object == a and stats.switches == 0
    late = np.array([none] * 9 + [a] * 12)  # at 0.9: too late
    assert not ev.Commitments(T, late, a, 0.0, 1.0).strict_success
    wrong_first = np.array([none] * 2 + [b] * 2 + [a] * 17)
    stats = ev.Commitments(T, wrong_first, a, 0.0, 1.0)
    assert not stats.strict_success and stats.wrong_commitment
    assert stats.switches == 1 and stats.first_object == b
    dropped = np.array([none] * 3 + [a] * 4 + [none] + [a] * 13)
    stats = ev.Commitments(T, dropped, a, 0.0, 1.0)
    assert not stats.strict_success and stats.switches == 0
    bridged = np.array([a] * 3 + [none] * 2 + [b] * 3 + [none] + [a] * 12)
    assert ev.Commitments(T, bridged, a, 0.0, 1.0).switches == 2


def test_tau_binning_and_accuracy_before_contact():
    correct = Flags("0" * 5 + "1" * 16)  # right from t = 0.5
    at = ev.TauTimes(0.0, 1.0)
    assert_allclose(at, ev.TAUS)
    accuracy = ev.AccuracyAt(T, correct, at)
    assert accuracy.tolist() == [False] * 4 + [True] * 6
    assert_allclose(ev.AreaUnderTau(accuracy.astype(float)), (0.5 + 0.05) / 0.9)
    before = ev.AccuracyAt(T, correct, 1.0 - np.array(ev.BEFORE_CONTACT))
    assert before.tolist() == [True, True, True, True]
    assert not ev.AccuracyAt(T, correct, np.array([-0.5]))[0]


def test_false_activations_count_commitments():
    committed = Flags("0011000111000000000011")
    assert ev.CountCommitments(T, committed[:21], 0.0, 2.0) == 3
    assert ev.CountCommitments(T, committed[:21], 0.25, 0.75) == 2  # held at 0.3


def test_probability_scores():
    p = np.array([[0.7, 0.2, 0.1], [0.1, 0.1, 0.8]])
    log_loss, brier, confidence, hit = ev.ProbabilityScores(p, truth=0)
    assert_allclose(log_loss, -(np.log(0.7) + np.log(0.1)) / 2)
    assert_allclose(brier, ((0.09 + 0.04 + 0.01) + (0.81 + 0.01 + 0.64)) / 2)
    assert hit.tolist() == [True, False]
    assert_allclose(ev.CalibrationError(confidence, hit), 0.5 * 0.3 + 0.5 * 0.8)
