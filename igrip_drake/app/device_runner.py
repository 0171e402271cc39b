"""Runs the device demo (i-GRIP driving an assistive hand) and reports, per
trial, when the device pre-shaped and closed relative to contact."""

import dataclasses

import numpy as np

from igrip_drake.app.diagrams.device_demo import DEVICE_OUTPUTS, MakeDeviceDemoDiagram
from igrip_drake.app.runner import LOGGED_OUTPUTS, HandLog, RunResult, RunScenario
from igrip_drake.app.scenario import Scenario
from igrip_drake.device.systems.device_intent import DEVICE_STATES
from igrip_drake.estimator.objects import GRIPS
from igrip_drake.inputs.recording import Trial

DEVICE_LOGGED_OUTPUTS = LOGGED_OUTPUTS + DEVICE_OUTPUTS
"""Per-hand outputs of the device demo logged at each estimator tick: a
run's, and the device's."""


def RunDeviceDemo(scenario: Scenario, **options) -> RunResult:
    """RunScenario on the device demo's diagram (MakeDeviceDemoDiagram),
    logging DEVICE_LOGGED_OUTPUTS; `options` are RunScenario's (inputs,
    meshcat, realtime_rate, progress)."""
    return RunScenario(
        scenario,
        make_diagram=MakeDeviceDemoDiagram,
        outputs=DEVICE_LOGGED_OUTPUTS,
        **options,
    )


@dataclasses.dataclass
class DeviceEvents:
    """What the device did during one trial (absolute times, s).

    Attributes:
      trial: the ground truth.
      preshape_time: when the device first pre-shaped in the trial, or None.
      preshape_grip: that pre-shape's grip ("palmar", "pinch"), or None.
      preshape_object: the object it pre-shaped for (index), or -1.
      state_at_contact: the device's state at contact time (a name of
        DEVICE_STATES).
      grip_at_contact: the pre-shape's (or closure's) grip at contact
        time, or None when the device was open then.
      object_at_contact: the object it was pre-shaped for (or closed on)
        at contact time, or -1.
      closed_time: when it first closed, or None.
      closed_grip: the grip it closed with, or None.
      closed_object: the object it closed on (index), or -1.
      opened_time: when it opened again after closing, or None.
      preshapes: how many times it went from open to a pre-shape.
      closures: how many times it closed.
    """

    trial: Trial
    preshape_time: float | None
    preshape_grip: str | None
    preshape_object: int
    state_at_contact: str
    grip_at_contact: str | None
    object_at_contact: int
    closed_time: float | None
    closed_grip: str | None
    closed_object: int
    opened_time: float | None
    preshapes: int
    closures: int

    @property
    def is_reach(self) -> bool:
        return self.trial.target is not None


def _Grip(code: int) -> str | None:
    """The grip of a device_state code (None when open)."""
    return GRIPS[(code - 1) % 2] if code > 0 else None


def DeviceTrialEvents(log: HandLog, trial: Trial) -> DeviceEvents:
    """The device's transitions within the trial's segment
    [start_time, end_time]."""
    window = (log.times >= trial.start_time) & (log.times <= trial.end_time)
    t = log.times[window]
    codes = log.outputs["device_state"][window, 0].astype(int)
    objects = log.outputs["device_object"][window, 0].astype(int)
    previous = np.concatenate([[0], codes[:-1]])
    preshaped = np.flatnonzero((previous == 0) & np.isin(codes, (1, 2)))
    closed = np.flatnonzero(np.isin(previous, (0, 1, 2)) & np.isin(codes, (3, 4)))
    opened = np.flatnonzero(np.isin(previous, (3, 4)) & (codes == 0))
    at_contact = np.flatnonzero(t <= trial.contact_time)
    code_at_contact = int(codes[at_contact[-1]]) if len(at_contact) else 0
    object_at_contact = int(objects[at_contact[-1]]) if len(at_contact) else -1
    first_pre = preshaped[0] if len(preshaped) else None
    first_closed = closed[0] if len(closed) else None
    after = opened[opened > first_closed] if first_closed is not None else []
    return DeviceEvents(
        trial=trial,
        preshape_time=None if first_pre is None else float(t[first_pre]),
        preshape_grip=None if first_pre is None else _Grip(codes[first_pre]),
        preshape_object=-1 if first_pre is None else int(objects[first_pre]),
        state_at_contact=DEVICE_STATES[code_at_contact],
        grip_at_contact=_Grip(code_at_contact),
        object_at_contact=object_at_contact,
        closed_time=None if first_closed is None else float(t[first_closed]),
        closed_grip=None if first_closed is None else _Grip(codes[first_closed]),
        closed_object=-1 if first_closed is None else int(objects[first_closed]),
        opened_time=float(t[after[0]]) if len(after) else None,
        preshapes=len(preshaped),
        closures=len(closed),
    )


def DeviceRunEvents(result: RunResult) -> list[DeviceEvents]:
    """The device's events in each ground-truth trial of a device hand that
    was simulated up to its contact (or the end of its idle)."""
    return [
        DeviceTrialEvents(result.hands[trial.hand], trial)
        for trial in result.inputs.recording.trials
        if trial.hand in result.hands and trial.contact_time <= result.end_time
    ]


def _Relative(t: float | None, contact: float) -> str:
    return "—" if t is None else f"{t - contact:+.2f} s"


def _Mark(right: bool, in_time: bool) -> str:
    return "WRONG" if not right else "ok" if in_time else "late"


def FormatDeviceReport(result: RunResult) -> str:
    """Per trial: when the device pre-shaped (and for which grip) and when
    it closed and opened, relative to contact; then a summary."""
    names = result.object_names
    lines = [
        "device events per trial (times relative to contact, − before it;"
        " ok = right object and grip, late = right but after contact):",
        f"  {'#':>2} {'hand':5} {'trial':22} {'grip':6}  {'first pre-shape':22}"
        f" {'at contact':17} {'closed':18} {'opened':8}",
    ]
    events = DeviceRunEvents(result)
    for i, e in enumerate(events, 1):
        lines.append(_EventLine(i, e, names))
    lines.append("")
    lines.append(_Summary(events, names))
    return "\n".join(line.rstrip() for line in lines)


def _EventLine(i: int, e: DeviceEvents, names: list[str]) -> str:
    """One trial's line of FormatDeviceReport."""
    trial = e.trial
    contact = trial.contact_time
    if not e.is_reach:
        what = f"(idle: {trial.kind})"
        pre = f"{e.preshapes} pre-shape(s)"
        closed = f"{e.closures} closure(s)"
        return f"  {i:>2} {trial.hand:5} {what:22} {'':6}  {pre:22} {'':17} {closed}"
    if e.preshape_time is None:
        pre = "none"
    else:
        right = e.preshape_grip == trial.grip and (
            names[e.preshape_object] == trial.target
        )
        pre = (
            f"{e.preshape_grip} {_Relative(e.preshape_time, contact)}"
            f" {_Mark(right, e.preshape_time < contact)}"
        )
    if e.closed_time is None:
        closed = "never"
    else:
        right = e.closed_grip == trial.grip and names[e.closed_object] == (trial.target)
        closed = (
            f"{e.closed_grip} {_Relative(e.closed_time, contact)}"
            f" {'ok' if right else 'WRONG'}"
        )
    at_contact = e.state_at_contact.replace("_", " ").replace("preshape", "pre-shape")
    return (
        f"  {i:>2} {trial.hand:5} {trial.target:22} {trial.grip or '?':6}"
        f"  {pre:22} {at_contact:17} {closed:18}"
        f" {_Relative(e.opened_time, contact):8}"
    )


def _Summary(events: list[DeviceEvents], names: list[str]) -> str:
    """The last line of FormatDeviceReport: readiness and closures."""
    reaches = [e for e in events if e.is_reach]
    idle = [e for e in events if not e.is_reach]
    early = [
        e
        for e in reaches
        if e.preshape_time is not None
        and e.preshape_time < e.trial.contact_time
        and e.grip_at_contact == e.trial.grip
        and names[e.object_at_contact] == e.trial.target
    ]
    closed = [
        e
        for e in reaches
        if e.closed_time is not None
        and e.closed_grip == e.trial.grip
        and names[e.closed_object] == e.trial.target
    ]
    summary = (
        f"device: ready (right object and grip) at contact in {len(early)}"
        f"/{len(reaches)} reaches, closed on the right object with the right grip"
        f" in {len(closed)}/{len(reaches)}"
    )
    if idle:
        summary += (
            f"; {sum(e.closures for e in idle)} closure(s) and"
            f" {sum(e.preshapes for e in idle)} pre-shape(s) in {len(idle)} idle"
            " segment(s)"
        )
    return summary
