"""The params dataclasses' fields: one way to give a field a list default
(a fresh list per instance, as dataclasses require), and one way to check
fields that must be finite and non-negative (or positive)."""

import dataclasses
import math


def ListField(*values: float):
    """A dataclass field whose default is the list of `values`, e.g. a
    [min, max] range, a point [x, y, z] or one weight per metric."""
    return dataclasses.field(default_factory=lambda: list(values))


def CheckFiniteNonNegative(params, section: str, names) -> None:
    """Raises ValueError naming `section.name` for the first of `names`
    whose value in `params` is negative or not finite."""
    for name in names:
        value = getattr(params, name)
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(
                f"{section}.{name}: expected a finite value ≥ 0, got {value}"
            )


def CheckFinitePositive(params, section: str, names) -> None:
    """Raises ValueError naming `section.name` for the first of `names`
    whose value in `params` is not positive or not finite (a divisor, a
    time constant, a rate)."""
    for name in names:
        value = getattr(params, name)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(
                f"{section}.{name}: expected a positive value, got {value}"
            )
