"""Tests of the study's report: groups, manipulation alone, the paper's figures."""

import dataclasses

import numpy as np

from igrip_drake.study import report
from igrip_drake.study import scoring as ev
from igrip_drake.study.cohort import METHODS, IdleScore, StudyResult, TrialScore


def _Reach(participant, regime, layout, method, strict, target="a") -> TrialScore:
    return TrialScore(
        participant=participant,
        trial=0,
        method=method,
        hand="right",
        target=target,
        grip="pinch",
        executed="executed",
        camera_side="left",
        regime=regime,
        layout=layout,
        duration=1.0,
        target_paper=True,
        target_delay=0.4,
        target_margin=0.5,
        target_paper_streak=True,
        target_delay_streak=0.3,
        target_margin_streak=0.6,
        grip_paper=True,
        grip_delay=0.4,
        grip_margin=0.5,
        grip_paper_streak=True,
        grip_delay_streak=0.35,
        grip_margin_streak=0.5,
        joint_paper=True,
        strict=strict,
        joint_strict=strict,
        stable_time=0.3,
        lead_time=0.7,
        first_commitment_right=True,
        committed=True,
        switches=0,
        wrong_commitment=False,
        accuracy_tau=np.array([float(strict)] * len(ev.TAUS)),
        accuracy_before_contact=np.ones(len(ev.BEFORE_CONTACT)),
    )


def _Study() -> StudyResult:
    reaches, idle = [], []
    people = [("P01", "slow", "row"), ("P02", "fast", "small_line")]
    for participant, regime, layout in people:
        for method in METHODS:
            for k in range(4):
                strict = regime == "fast" or k < 2
                reaches.append(_Reach(participant, regime, layout, method, strict))
            for kind, minutes, activations in (
                ("manipulation", 2.0, 1 if regime == "slow" else 0),
                ("rest", 1.0, 0),
                ("other_hand_rest", 1.0, 1),
            ):
                idle.append(
                    IdleScore(
                        participant,
                        method,
                        "right",
                        kind,
                        minutes,
                        activations,
                        regime,
                        layout,
                    )
                )
    calibration = (np.array([0.2, 0.9]), np.array([False, True]))
    return StudyResult(reaches, idle, calibration, 600.0, 100.0, 60.0, 2, "test")


def test_groups_and_manipulation_alone():
    summary = report.StudySummary(_Study())
    igrip = summary["methods"]["igrip"]
    assert igrip["manipulation_minutes"] == 4.0
    assert igrip["false_activations_manipulation"] == 1
    assert igrip["false_activations_per_min_manipulation"] == 0.25
    assert igrip["false_activations_per_min"] == 3 / 8
    regimes = summary["groups"]["regime"]
    assert set(regimes) == {"slow", "fast"}
    assert regimes["slow"]["methods"]["igrip"]["strict_success"] == 0.5
    assert regimes["fast"]["methods"]["igrip"]["strict_success"] == 1.0
    slow_idle = regimes["slow"]["idle_kinds"]["manipulation"]
    assert slow_idle["false_activations_per_min"] == 0.5
    assert set(summary["groups"]["layout"]) == {"row", "small_line"}
    assert set(summary["breakdown"]["regime"]) == {"slow", "fast"}

    headline = report.HeadlineJson(summary)
    assert headline["false_activations_per_min_manipulation"] == 0.25
    assert headline["by_regime"]["slow"]["igrip"]["strict_success"] == 0.5
    assert headline["by_layout"]["small_line"]["nearest_object"]["trials"] == 4
    assert set(headline["by_layout"]["row"]) == set(METHODS)


def test_markdown_tables():
    text = report.Markdown(report.StudySummary(_Study()))
    assert "## Headline by speed regime and by layout (i-GRIP)" in text
    assert "| metric | all | slow | fast | row | small_line |" in text
    assert "### Strict success per method, by speed regime and by layout" in text
    assert "| manipulation | 4.0 | 1 | 0.250 | 0.500 | 0.000 | 0.500 | 0.000 |" in text
    # The paper's figures come from PAPER, once.
    assert f"| {100 * report.PAPER['target_success_paper']:.1f} % |" in text
    assert f"| {report.PAPER['mean_margin_grip_s']:.2f} s |" in text
    # The group rows of the accuracy-versus-τ table.
    assert "| slow | 50.0 % |" in text and "| fast | 100.0 % |" in text


def test_recordings_have_no_groups():
    study = _Study()
    study.reaches = [
        dataclasses.replace(r, regime="", layout="") for r in study.reaches
    ]
    study.idle = [dataclasses.replace(i, regime="", layout="") for i in study.idle]
    summary = report.StudySummary(study)
    assert summary["groups"] == {"regime": {}, "layout": {}}
    text = report.Markdown(summary)
    assert "by speed regime" not in text
    assert report.HeadlineJson(summary)["by_regime"] == {}
