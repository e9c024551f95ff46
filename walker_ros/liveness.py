"""Which controllers have gone silent: every walker node publishes ``/diagnostics`` once a second of wall
time (walker_ros.node), which is its heartbeat. A node heard once and then not for ``silent_after_s`` is
hung (stopped, deadlocked, starved) or gone; the bridges watch the controllers this way and name the
silent ones on ``/diagnostics`` (a controller's death already ends ``walker graph``; a hang did not: a
Fast DDS deadlock once left the state estimator alive, silent, with the sim stepping on held commands).

:class:`Liveness` is the bookkeeping, on a clock it is given, so it tests without waiting."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

__all__ = ["Liveness"]


class Liveness:
    """Heartbeats of ``names`` (fully qualified node names); :meth:`check` says who fell silent or came
    back since the last check."""

    def __init__(self, names: Iterable[str], silent_after_s: float,
                 now: Callable[[], float] = time.monotonic):
        self.names = frozenset(names)
        self.silent_after_s = silent_after_s
        self.now = now
        self.last: dict[str, float] = {}  # name -> when it was last heard
        self._silent: set[str] = set()

    def heard(self, name: str) -> None:
        if name in self.names:
            self.last[name] = self.now()

    def silent(self) -> dict[str, float]:
        """Name -> seconds since it was last heard, for each node heard once and silent since."""
        now = self.now()
        return {n: now - t for n, t in sorted(self.last.items()) if now - t >= self.silent_after_s}

    def check(self) -> tuple[dict[str, float], list[str]]:
        """(newly silent: name -> seconds, back: names heard again since they fell silent)."""
        silent = self.silent()
        new = {n: s for n, s in silent.items() if n not in self._silent}
        back = sorted(self._silent - set(silent))
        self._silent = set(silent)
        return new, back
