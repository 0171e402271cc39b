"""Sends only what changed to a Meshcat, keyed for its recording."""

from collections.abc import Callable, Sequence

from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform


class MeshcatWriter:
    """Sends transforms and properties to a Meshcat, and to its recording at
    `time_in_recording`, only when they change.

    A recording holds key frames, and its replay interpolates linearly
    between them; so before a changed value, the previous one is keyed again
    one tick earlier: the replay jumps where the live view jumped instead of
    sliding from a key seconds old. Booleans are stepwise in a replay, and
    need no such key.

    What it remembers is what the Meshcat shows, not data of the system:
    Reset() forgets it, and the next writes send everything again.
    """

    def __init__(self, meshcat: Meshcat, period: float):
        self._meshcat = meshcat
        self._period = period
        # (path, property) -> (compared numbers, value sent, time sent).
        self._last: dict[tuple[str, str], tuple[tuple, object, float]] = {}
        self.shapes_created = False

    def Reset(self) -> None:
        """Forgets what the Meshcat shows: shapes and values are sent anew."""
        self._last.clear()
        self.shapes_created = False

    def SetTransform(self, path: str, X: RigidTransform, time: float) -> None:
        q = X.rotation().ToQuaternion()
        sign = 1.0 if q.w() >= 0 else -1.0  # q and -q are the same rotation
        p = X.translation()
        compared = (p[0], p[1], p[2], sign * q.x(), sign * q.y(), sign * q.z())
        self._Write(
            (path, "transform"),
            compared,
            X,
            1e-4,
            time,
            lambda X, t: self._meshcat.SetTransform(path, X, t),
        )

    def SetScale(self, path: str, scale: Sequence[float], time: float) -> None:
        value = [float(s) for s in scale]
        self._Write(
            (path, "scale"),
            tuple(value),
            value,
            1e-3,
            time,
            lambda v, t: self._meshcat.SetProperty(path, "scale", v, t),
        )

    def SetVisible(self, path: str, visible: bool, time: float) -> None:
        visible = bool(visible)
        last = self._last.get((path, "visible"))
        if last is None or last[1] != visible:
            self._meshcat.SetProperty(path, "visible", visible, time)
            self._last[path, "visible"] = ((), visible, time)

    def _Write(
        self,
        key: tuple[str, str],
        compared: tuple,
        value: object,
        tolerance: float,
        time: float,
        send: Callable[[object, float], None],
    ) -> None:
        last = self._last.get(key)
        if last is not None:
            last_compared, last_value, last_time = last
            if all(
                abs(a - b) <= tolerance
                for a, b in zip(compared, last_compared, strict=True)
            ):
                return
            hold_time = time - self._period
            if last_time < hold_time - 1e-9:
                send(last_value, hold_time)
        send(value, time)
        self._last[key] = (compared, value, time)
