"""A run's account: its decisions over time and its trials scored against
ground truth (what `igrip run` prints)."""

from igrip_drake.app.runner import RunResult
from igrip_drake.study.scoring import EvaluateTrial, TrialOutcome


def RunOutcomes(result: RunResult) -> list[TrialOutcome]:
    """The ground-truth trials of the hands that were estimated, scored."""
    names = result.object_names
    outcomes = []
    for trial in result.inputs.recording.trials:
        log = result.hands.get(trial.hand)
        if log is not None:
            outcomes.append(
                EvaluateTrial(
                    trial, log.times, log.target_names(names), log.grip_names()
                )
            )
    return outcomes


def FormatTimeline(result: RunResult) -> str:
    """A readable per-hand account: decisions over time, then each trial
    against ground truth, then how many were right."""
    names = result.object_names
    lines = []
    for hand, log in result.hands.items():
        lines.append(f"{hand} hand: decisions")
        targets, grips = log.target_names(names), log.grip_names()
        previous = (None, None)
        changes = 0
        for t, target, grip in zip(log.times, targets, grips, strict=True):
            grip = grip if target else None
            if (target, grip) != previous:
                what = f"target {target}, grip {grip}" if target else "no target"
                lines.append(f"  {t:7.2f} s  {what}")
                previous = (target, grip)
                changes += 1
        if changes == 0:
            lines.append("  (no decision)")
    outcomes = RunOutcomes(result)
    if not outcomes:
        return "\n".join(lines)
    lines.append("")
    lines.append("trials against ground truth (times relative to movement onset):")
    lines.append(
        f"  {'#':>2} {'hand':5} {'target':22} {'grip':7} {'exec':4}"
        f" {'contact':>7}  {'target decided':22} {'grip decided':22}"
    )
    for i, outcome in enumerate(outcomes, 1):
        lines.append(_TrialLine(i, outcome))
    reaches = [o for o in outcomes if o.is_reach]
    with_grip = [o for o in reaches if o.trial.grip is not None]
    idle = [o for o in outcomes if not o.is_reach]
    lines.append("")
    lines.append(
        f"identified before contact: target {sum(o.target_identified for o in reaches)}"
        f"/{len(reaches)} reaches, grip {sum(o.grip_identified for o in with_grip)}"
        f"/{len(with_grip)}"
        + (
            f"; false activations {sum(o.false_activations for o in idle)}"
            f" in {len(idle)} idle segment(s)"
            if idle
            else ""
        )
    )
    return "\n".join(lines)


def _TrialLine(i: int, outcome: TrialOutcome) -> str:
    trial = outcome.trial
    onset = trial.onset_time
    executed = {True: "yes", False: "sim", None: "?"}[trial.executed]

    def decided(t: float | None, identified: bool) -> str:
        if t is None:
            return "wrong at contact"
        lead = trial.contact_time - t
        mark = "ok" if identified else "late"
        return f"{mark} {t - onset:+.2f} s ({lead:.2f} s lead)"

    if trial.target is None:
        return (
            f"  {i:>2} {trial.hand:5} {'(idle: ' + trial.kind + ')':22} {'':7}"
            f" {'':4} {trial.contact_time - onset:7.2f}"
            f"  {outcome.false_activations} false activation(s)"
        )
    grip = trial.grip or "?"
    grip_text = (
        decided(outcome.grip_time, outcome.grip_identified) if trial.grip else ""
    )
    return (
        f"  {i:>2} {trial.hand:5} {trial.target:22} {grip:7} {executed:4}"
        f" {trial.contact_time - onset:7.2f}"
        f"  {decided(outcome.target_time, outcome.target_identified):22}"
        f" {grip_text:22}"
    )
