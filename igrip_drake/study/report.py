"""Tables, plots and files of a study (StudyResult → Markdown, CSV, PNG, JSON)."""

import csv
import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from igrip_drake.estimator.systems.intent_metrics import METRIC_NAMES
from igrip_drake.study import scoring as ev
from igrip_drake.study.cohort import METHODS, IdleScore, StudyResult, TrialScore

PAPER = {
    "target_success_paper": 0.899,
    "grip_success_paper": 0.948,
    "mean_delay_target_s": 0.52,
    "mean_delay_grip_s": 0.39,
}
"""The paper's reported figures (11 participants × 128 reaches)."""

FACTORS = ("hand", "target", "grip", "executed", "camera_side", "regime", "layout")

PAPER_VARIANT = (
    "longest streak: onset at 10 % of peak speed, end at 10 % above the"
    " post-peak minimum, success when right on more than 70 % of the frames"
    " from the start of the longest correct streak to the end; delay = that"
    " start − onset, margin = end − that start"
)
"""The variant behind the un-suffixed paper-rule keys. The rule as the
paper's text states it (70 % of all frames from onset to contact, keys
"_written") cannot give the paper's own figures: a trial identified at the
reported mean delay (0.52 s) with the reported margin (0.67 s) is right on
0.67 / 1.19 = 56 % of its movement."""


def _Mean(values) -> float:
    values = np.asarray(list(values), dtype=float)
    values = values[np.isfinite(values)]
    return float(values.mean()) if len(values) else float("nan")


def Summarize(reaches: Sequence[TrialScore], idle: Sequence[IdleScore]) -> dict:
    """The headline figures of one method over some reaches and idle windows."""
    with_grip = [r for r in reaches if r.grip]
    ok = [r for r in reaches if r.target_paper]
    ok_grip = [r for r in with_grip if r.grip_paper]
    ok_streak = [r for r in reaches if r.target_paper_streak]
    ok_grip_streak = [r for r in with_grip if r.grip_paper_streak]
    committed = [r for r in reaches if r.committed]
    tau = (
        np.mean([r.accuracy_tau for r in reaches], axis=0)
        if reaches
        else np.full(len(ev.TAUS), np.nan)
    )
    before = (
        np.mean([r.accuracy_before_contact for r in reaches], axis=0)
        if reaches
        else np.full(len(ev.BEFORE_CONTACT), np.nan)
    )
    cues = [r.cue_accuracy_tau for r in reaches if r.cue_accuracy_tau is not None]
    minutes = sum(i.minutes for i in idle)
    activations = sum(i.activations for i in idle)
    return {
        "trials": len(reaches),
        # The paper rule as the authors' evaluation code applied it (see
        # PAPER_VARIANT), then as the paper's text states it ("_written").
        "target_success_paper": _Mean(r.target_paper_streak for r in reaches),
        "grip_success_paper": _Mean(r.grip_paper_streak for r in with_grip),
        "mean_delay_target_s": _Mean(r.target_delay_streak for r in ok_streak),
        "mean_delay_grip_s": _Mean(r.grip_delay_streak for r in ok_grip_streak),
        "mean_margin_target_s": _Mean(r.target_margin_streak for r in ok_streak),
        "mean_margin_grip_s": _Mean(r.grip_margin_streak for r in ok_grip_streak),
        "target_success_paper_written": _Mean(r.target_paper for r in reaches),
        "grip_success_paper_written": _Mean(r.grip_paper for r in with_grip),
        "mean_delay_target_written_s": _Mean(r.target_delay for r in ok),
        "mean_delay_grip_written_s": _Mean(r.grip_delay for r in ok_grip),
        "mean_margin_target_written_s": _Mean(r.target_margin for r in ok),
        "mean_margin_grip_written_s": _Mean(r.grip_margin for r in ok_grip),
        "strict_success": _Mean(r.strict for r in reaches),
        "joint_success_paper": _Mean(r.joint_paper for r in with_grip),
        "joint_success_strict": _Mean(r.joint_strict for r in reaches),
        "accuracy_tau": tau.tolist(),
        "accuracy_tau_area": ev.AreaUnderTau(tau) if reaches else float("nan"),
        "accuracy_before_contact": before.tolist(),
        "cue_accuracy_tau": np.mean(cues, axis=0).tolist() if cues else [],
        "stable_decision_time_s": _Mean(r.stable_time for r in reaches),
        "stable_decision_lead_s": _Mean(r.lead_time for r in reaches),
        "first_commitment_accuracy": _Mean(r.first_commitment_right for r in committed),
        "commitment_rate": _Mean(r.committed for r in reaches),
        "switches_per_trial": _Mean(r.switches for r in reaches),
        "wrong_commitment_rate": _Mean(r.wrong_commitment for r in reaches),
        "log_loss": _Mean(r.log_loss for r in reaches),
        "brier": _Mean(r.brier for r in reaches),
        "idle_minutes": minutes,
        "false_activations": activations,
        "false_activations_per_min": activations / minutes if minutes else float("nan"),
    }


def _Of(items, method):
    return [x for x in items if x.method == method]


def StudySummary(study: StudyResult) -> dict:
    """Per method, the summary; for i-GRIP also the breakdowns, the spread
    over participants, false activations per idle kind and calibration."""
    methods = {m: Summarize(_Of(study.reaches, m), _Of(study.idle, m)) for m in METHODS}
    reaches, idle = _Of(study.reaches, "igrip"), _Of(study.idle, "igrip")
    breakdown = {
        factor: {
            value: Summarize([r for r in reaches if getattr(r, factor) == value], [])
            for value in sorted({getattr(r, factor) for r in reaches})
        }
        for factor in FACTORS
    }
    participants = sorted({r.participant for r in reaches})
    per_participant = {
        p: Summarize(
            [r for r in reaches if r.participant == p],
            [i for i in idle if i.participant == p],
        )
        for p in participants
    }
    idle_kinds = {
        kind: Summarize([], [i for i in idle if i.kind == kind])
        for kind in sorted({i.kind for i in idle})
    }
    return {
        "source": study.source,
        "methods": methods,
        "breakdown": breakdown,
        "participants": per_participant,
        "idle_kinds": idle_kinds,
        "calibration_error": ev.CalibrationError(*study.calibration),
        "wall_time_s": study.wall_time,
        "cpu_time_s": study.cpu_time,
        "simulated_time_s": study.simulated_time,
        "jobs": study.jobs,
    }


def HeadlineJson(summary: dict) -> dict:
    """The --json file: i-GRIP's figures at the top level (the keys the
    issue names), the other methods under "methods"."""
    igrip = summary["methods"]["igrip"]
    out = {k: v for k, v in igrip.items()}
    out["paper_variant"] = PAPER_VARIANT
    out["calibration_error"] = summary["calibration_error"]
    out["wall_time_s"] = summary["wall_time_s"]
    out["methods"] = summary["methods"]
    out["idle_kinds"] = {
        k: v["false_activations_per_min"] for k, v in summary["idle_kinds"].items()
    }
    manipulation = summary["idle_kinds"].get("manipulation", Summarize([], []))
    out["manipulation_minutes"] = manipulation["idle_minutes"]
    out["false_activations_manipulation"] = manipulation["false_activations"]
    out["false_activations_per_min_manipulation"] = manipulation[
        "false_activations_per_min"
    ]
    return out


def _Pct(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{100 * x:.1f} %"


def _Sec(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{x:.2f} s"


def _Spread(summary: dict, key: str) -> str:
    values = np.array([p[key] for p in summary["participants"].values()], float)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return "–"
    return (
        f"{100 * values.mean():.1f} ± {100 * values.std():.1f} %"
        f" (min {100 * values.min():.1f} %)"
    )


def Markdown(summary: dict) -> str:
    """The report."""
    m = summary["methods"]
    g = m["igrip"]
    lines = [
        "# i-GRIP evaluation",
        "",
        f"Source: {summary['source']}. {g['trials']} reaches, "
        f"{g['idle_minutes']:.1f} min of idle windows; wall time "
        f"{summary['wall_time_s']:.0f} s on {summary['jobs']} process(es).",
        "",
        "## Headline (i-GRIP)",
        "",
        "| metric | this run | paper | goal |",
        "|---|---|---|---|",
        f"| target success, paper rule (longest streak) |"
        f" {_Pct(g['target_success_paper'])} | 89.9 % | ≥ 97 % |",
        f"| grip success, paper rule (longest streak) |"
        f" {_Pct(g['grip_success_paper'])} | 94.8 % | ≥ 97 % |",
        f"| mean target delay (successes) | {_Sec(g['mean_delay_target_s'])}"
        " | 0.52 s | ≤ 0.30 s |",
        f"| mean grip delay (successes) | {_Sec(g['mean_delay_grip_s'])}"
        " | 0.39 s | ≤ 0.25 s |",
        f"| mean target margin | {_Sec(g['mean_margin_target_s'])} | 0.67 s | |",
        f"| mean grip margin | {_Sec(g['mean_margin_grip_s'])} | 0.80 s | |",
        f"| target success, paper rule (as written) |"
        f" {_Pct(g['target_success_paper_written'])} | | |",
        f"| grip success, paper rule (as written) |"
        f" {_Pct(g['grip_success_paper_written'])} | | |",
        f"| **strict success** | {_Pct(g['strict_success'])} | – | ≥ 90 % |",
        f"| joint target + grip (strict) | {_Pct(g['joint_success_strict'])} | – | |",
        f"| false activations per minute idle |"
        f" {g['false_activations_per_min']:.3f} | – | < 0.2 |",
        "",
        f"Paper rule, *longest streak* (the authors' evaluation code): {PAPER_VARIANT}."
        " *As written* (the paper's text): right on more than 70 % of the frames"
        " from movement onset t0 to contact tc; delay = when the output became"
        " right for good − t0. Strict rule: the first commitment is right, made"
        " by τ = 0.8 and ≥ 150 ms before contact, and held until contact.",
        "",
        "## Methods (baselines and ablations on the same frames)",
        "",
        "| method | target (paper) | grip (paper) | delay T | delay G |"
        " target (written) | strict | joint strict | AUC τ | first commit |"
        " switches | wrong commits | FA / min |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, s in m.items():
        lines.append(
            f"| {name} | {_Pct(s['target_success_paper'])} |"
            f" {_Pct(s['grip_success_paper'])} | {_Sec(s['mean_delay_target_s'])} |"
            f" {_Sec(s['mean_delay_grip_s'])} |"
            f" {_Pct(s['target_success_paper_written'])} |"
            f" {_Pct(s['strict_success'])} |"
            f" {_Pct(s['joint_success_strict'])} | {s['accuracy_tau_area']:.3f} |"
            f" {_Pct(s['first_commitment_accuracy'])} |"
            f" {s['switches_per_trial']:.2f} | {_Pct(s['wrong_commitment_rate'])} |"
            f" {s['false_activations_per_min']:.3f} |"
        )
    lines += [
        "",
        "## Accuracy versus normalised time τ (i-GRIP)",
        "",
        "| τ | " + " | ".join(f"{t:.1f}" for t in ev.TAUS) + " |",
        "|---|" + "---|" * len(ev.TAUS),
        "| accuracy | " + " | ".join(_Pct(a) for a in g["accuracy_tau"]) + " |",
        "",
        "What each metric alone knows, frame by frame (the share of reaches"
        " whose target it ranks first at τ; no selector, no integration):",
        "",
        "| metric | " + " | ".join(f"{t:.1f}" for t in ev.TAUS) + " |",
        "|---|" + "---|" * len(ev.TAUS),
        *[
            f"| {name} | " + " | ".join(_Pct(a) for a in row) + " |"
            for name, row in zip(METRIC_NAMES, g["cue_accuracy_tau"], strict=False)
        ],
        "",
        "Accuracy before contact: "
        + ", ".join(
            f"{int(1000 * dt)} ms: {_Pct(a)}"
            for dt, a in zip(
                ev.BEFORE_CONTACT, g["accuracy_before_contact"], strict=True
            )
        )
        + ".",
        "",
        f"Time to the stable correct decision: {_Sec(g['stable_decision_time_s'])}"
        f" after onset, {_Sec(g['stable_decision_lead_s'])} before contact."
        f" Probabilities: log-loss {g['log_loss']:.3f}, Brier {g['brier']:.3f},"
        f" calibration error {summary['calibration_error']:.3f}.",
        "",
        "## Breakdown (i-GRIP)",
        "",
        "| factor | value | trials | target (paper) | grip (paper) | delay T |"
        " delay G | strict |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for factor, values in summary["breakdown"].items():
        for value, s in values.items():
            lines.append(
                f"| {factor} | {value} | {s['trials']} |"
                f" {_Pct(s['target_success_paper'])} |"
                f" {_Pct(s['grip_success_paper'])} |"
                f" {_Sec(s['mean_delay_target_s'])} | {_Sec(s['mean_delay_grip_s'])}"
                f" | {_Pct(s['strict_success'])} |"
            )
    lines += [
        "",
        "## Spread over participants (i-GRIP, mean ± sd)",
        "",
        f"- target success (paper): {_Spread(summary, 'target_success_paper')}",
        f"- grip success (paper): {_Spread(summary, 'grip_success_paper')}",
        f"- strict success: {_Spread(summary, 'strict_success')}",
        "",
        "## False activations (i-GRIP)",
        "",
        "| idle window | minutes | activations | per minute |",
        "|---|---|---|---|",
    ]
    for kind, s in summary["idle_kinds"].items():
        lines.append(
            f"| {kind} | {s['idle_minutes']:.1f} | {s['false_activations']} |"
            f" {s['false_activations_per_min']:.3f} |"
        )
    lines += [
        "",
        "Idle windows: rest, in-place manipulation and reaches toward empty"
        " table space; `other_hand_rest` is the hand that does not reach,"
        " during every reach of the other.",
        "",
        "Plots: `accuracy_vs_tau.png`, `delays.png`. Per trial: `trials.csv`.",
    ]
    return "\n".join(lines) + "\n"


def WriteTrialsCsv(study: StudyResult, path: Path) -> None:
    fields = [f.name for f in dataclasses.fields(TrialScore)]
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        scalar = [
            n
            for n in fields
            if n not in ("accuracy_tau", "accuracy_before_contact", "cue_accuracy_tau")
        ]
        writer.writerow(
            scalar
            + [f"right_at_tau_{t:.1f}" for t in ev.TAUS]
            + [f"right_{int(1000 * dt)}ms_before_contact" for dt in ev.BEFORE_CONTACT]
        )
        for r in study.reaches:
            row = []
            for name in scalar:
                v = getattr(r, name)
                row.append(f"{v:.4f}" if isinstance(v, float) else v)
            row += [int(x) for x in r.accuracy_tau]
            row += [int(x) for x in r.accuracy_before_contact]
            writer.writerow(row)


def WritePlots(study: StudyResult, summary: dict, folder: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, s in summary["methods"].items():
        style = dict(lw=2.5, color="k") if name == "igrip" else dict(lw=1, alpha=0.8)
        ax.plot(
            ev.TAUS,
            100 * np.array(s["accuracy_tau"]),
            marker="o",
            ms=3,
            label=name,
            **style,
        )
    ax.set_xlabel("normalised time τ = (t − t0) / (tc − t0)")
    ax.set_ylabel("target accuracy (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("Accuracy versus normalised time")
    fig.tight_layout()
    fig.savefig(folder / "accuracy_vs_tau.png", dpi=120)
    plt.close(fig)

    reaches = _Of(study.reaches, "igrip")
    target = [r.target_delay_streak for r in reaches if r.target_paper_streak]
    grip = [r.grip_delay_streak for r in reaches if r.grip_paper_streak]
    fig, ax = plt.subplots(figsize=(7, 4))
    bins = np.linspace(0.0, 1.6, 33)
    ax.hist(target, bins=bins, alpha=0.6, label=f"target (mean {_Mean(target):.2f} s)")
    ax.hist(grip, bins=bins, alpha=0.6, label=f"grip (mean {_Mean(grip):.2f} s)")
    ax.axvline(0.52, color="C0", ls="--", lw=1, label="paper target 0.52 s")
    ax.axvline(0.39, color="C1", ls="--", lw=1, label="paper grip 0.39 s")
    ax.set_xlabel(
        "delay after movement onset (s), trials successful under the paper rule"
    )
    ax.set_ylabel("trials")
    ax.legend(fontsize=8)
    ax.set_title("i-GRIP decision delays")
    fig.tight_layout()
    fig.savefig(folder / "delays.png", dpi=120)
    plt.close(fig)


def WriteStudy(study: StudyResult, folder: Path, json_path: Path | None) -> dict:
    """Writes report.md, trials.csv, the plots and the JSON; returns the
    summary."""
    folder.mkdir(parents=True, exist_ok=True)
    summary = StudySummary(study)
    (folder / "report.md").write_text(Markdown(summary))
    WriteTrialsCsv(study, folder / "trials.csv")
    WritePlots(study, summary, folder)
    headline = HeadlineJson(summary)
    for path in [folder / "summary.json", json_path]:
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(headline, indent=2, default=float) + "\n")
    return summary
