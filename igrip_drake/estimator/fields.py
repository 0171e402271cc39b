"""The params dataclasses' list-valued fields: one way to give a field a
list default (a fresh list per instance, as dataclasses require)."""

import dataclasses


def ListField(*values: float):
    """A dataclass field whose default is the list of `values`, e.g. a
    [min, max] range, a point [x, y, z] or one weight per metric."""
    return dataclasses.field(default_factory=lambda: list(values))
