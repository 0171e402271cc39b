"""The small scenario the tests share: the mustard bottle and the tomato
soup can side by side on the table, reached for by a simulated hand.

Imported as `tests.scenes` (the tests run from the checkout's root)."""

from collections.abc import Sequence

MUSTARD = "006_mustard_bottle"
CAN = "005_tomato_soup_can"


def Reach(target: str = MUSTARD, grip: str = "pinch", hand: str = "right") -> str:
    """One reach of a simulated source's `trials`, in YAML flow style."""
    return f"{{hand: {hand}, target: {target}, grip: {grip}}}"


def Scene(
    *trials: str,
    hands: Sequence[str] = ("right",),
    duration: float | None = None,
    x: float = 0.0,
) -> str:
    """Scenario YAML: the mustard bottle at (x, 0.18) and the can 0.16 m to
    its right (W frame, m), the `hands` estimated, the scenario's `duration`
    (s, if given) and a simulated source playing `trials` (Reach's), in
    order."""
    lines = [
        "objects:",
        f"- {{name: {MUSTARD}, position: [{x}, 0.18, 0.0]}}",
        f"- {{name: {CAN}, position: [{round(x + 0.16, 6)}, 0.18, 0.0]}}",
        f"hands: [{', '.join(hands)}]",
        *([] if duration is None else [f"duration: {duration}"]),
        "source: !Simulated",
        "  trials:",
        *(f"  - {trial}" for trial in trials),
    ]
    return "\n".join(lines) + "\n"
