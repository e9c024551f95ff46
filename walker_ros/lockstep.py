"""The bridges' side of the lockstep (DESIGN §4), ROS-free: what the sim bridge and the emulated hardware
bridge share.

Each period the bridge publishes sample ``k`` (stamp ``t_k``, :meth:`CommandGate.published`) and may
advance once every source has sent a command stamped ``>= t_{k-1}`` -- the command computed from sample
``k - 1`` acts during the next period, a fixed one-period actuation delay -- or once ``timeout_s`` (wall)
has passed without one (counted). Commands wait in arrival order until taken for the period they answer
(:meth:`CommandGate.take`); one stamped after the latest sample answers nothing published and is dropped.
Every command adds its sensor->command latency, in periods, to a histogram.

Observers (a recorder, a trial monitor: ``observers``) are waited for too: each acknowledges the sample up
to which it has read every control stream (:meth:`CommandGate.observed`, from ``/walker/observed``), and
the plant may run at most ``lead`` periods past the slowest -- so what an observer has not read yet is
still in the publishers' histories (msgs_py.topics.STREAM_DEPTH), and a reliable reader loses nothing
however long the machine keeps it from running. One that has not caught up within the observer timeout
(it died, or it never started) is counted and no longer waited for, until it catches up again.

A source the bridge knows to be silent (``silent``: its heartbeat has stopped, walker_ros.liveness -- it
died or hangs) is not waited for until it sends a command again. Without that, a dead controller made
every later period wait the whole timeout: the hardware bridge's 2 s of damping took 2000 timeouts, and
the sim robot fell in slow motion. A source that is only slow is still waited for: the heartbeat's 2.5 s is
far longer than any wait of a busy machine.
"""

from __future__ import annotations

import math
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable
from typing import Any

__all__ = ["CommandGate", "ns"]

LATENCY_BINS = 1000  # latency histogram: 0 .. LATENCY_BINS - 1 periods, and ">= LATENCY_BINS"
QUEUE_MAX = 1000  # commands held for a later period


class CommandGate:
    """Stamps, sources, observers and held commands of one bridge; ``now`` is its wall clock (seconds,
    ``time.monotonic``)."""

    def __init__(self, sources: Iterable[str], period_ns: int, first_ns: int = 0, *,
                 observers: Iterable[str] = (), lead: int = 0, now: Callable[[], float] = time.monotonic):
        self.now = now
        self.sources = tuple(sources)
        self.observers = tuple(observers)
        self.lead = lead  # periods the plant may run past the slowest observer's acknowledgement
        self.acked: dict[str, int] = {}  # observer -> the sample (ns) up to which it has read everything
        self.unwatched: set[str] = set()  # observers that timed out, not waited for until they catch up
        self.behind: tuple[str, ...] = ()  # the observers the last due() waited for
        self.observer_timeouts = 0
        self.observers_timed_out: tuple[str, ...] = ()  # who the last due() stopped waiting for
        self.period_ns = period_ns
        self.latest: dict[str, int] = {}  # source -> newest command stamp (ns)
        self.prev_ns: int | None = None  # stamp of sample k-1 (None: k = 0)
        self.cur_ns = first_ns  # stamp of sample k, the latest published
        self.published_at = self.now()
        self.timeouts = 0
        self.silent: set[str] = set()  # sources not waited for (the bridge's liveness) until they send again
        self.timed_out = False  # the last due() returned 0 because the wait timed out
        self.missing: tuple[str, ...] = ()
        self.dropped = 0  # stamped after the latest sample, or beyond QUEUE_MAX
        self.latency: Counter[int] = Counter()
        self.skipped: Counter[str] = Counter()  # source -> samples it answered none of (a newer one instead)
        self._held: deque[tuple[int, Any]] = deque()
        self._timeout_of: int | None = None  # the sample whose command wait timed out

    # -- samples ---------------------------------------------------------------------------------------
    def stepped(self) -> None:
        """The period ended: the latest sample becomes sample k-1 (call before publishing the new one)."""
        self.prev_ns = self.cur_ns

    def published(self, ns: int) -> None:
        """Sample ``ns`` went out now (also a republished one: the timeout counts from it)."""
        self.cur_ns = ns
        self.published_at = self.now()

    # -- commands --------------------------------------------------------------------------------------
    def receive(self, source: str, stamp_ns: int) -> bool:
        """Count one command of ``source``; False (dropped, counted) if it is stamped after the latest
        sample. The caller then :meth:`hold` s it, or ignores it."""
        self.silent.discard(source)
        if stamp_ns > self.cur_ns:
            self.dropped += 1
            return False
        self.latency[min(round((self.cur_ns - stamp_ns) / self.period_ns), LATENCY_BINS)] += 1
        last = self.latest.get(source)
        if last is None or stamp_ns > last:
            if last is not None and stamp_ns - last > self.period_ns * 3 // 2:  # no sample in between
                self.skipped[source] += round((stamp_ns - last) / self.period_ns) - 1
            self.latest[source] = stamp_ns
        return True

    def hold(self, stamp_ns: int, command: Any) -> None:
        if len(self._held) >= QUEUE_MAX:
            self._held.popleft()
            self.dropped += 1
        self._held.append((stamp_ns, command))

    def take(self, upto_ns: float) -> list[Any]:
        """The held commands stamped ``<= upto_ns`` (all for ``math.inf``), in arrival order."""
        out = [command for stamp, command in self._held if stamp <= upto_ns]
        self._held = deque((stamp, command) for stamp, command in self._held if stamp > upto_ns)
        return out

    def clear(self) -> None:
        self._held.clear()

    # -- observers -------------------------------------------------------------------------------------
    def observed(self, observer: str, stamp_ns: int) -> None:
        """``observer`` has read every control stream up to the sample stamped ``stamp_ns`` (another
        name: ignored)."""
        if observer not in self.observers:
            return
        if stamp_ns > self.acked.get(observer, -1):
            self.acked[observer] = stamp_ns
        if observer in self.unwatched and not self._behind(observer):
            self.unwatched.discard(observer)

    def _behind(self, observer: str) -> bool:
        acked = self.acked.get(observer)
        return acked is None or acked < self.cur_ns - self.lead * self.period_ns

    # -- the wait --------------------------------------------------------------------------------------
    def absent(self) -> list[str]:
        """Sources that have sent nothing yet."""
        return [s for s in self.sources if s not in self.latest]

    def due(self, timeout_s: float, observer_timeout_s: float = math.inf, *, commands: bool = True) -> float:
        """Seconds to wait before the next step; 0: step now -- every source answered sample k-1 (or the
        wait timed out: counted, ``timed_out`` set, ``missing`` names who; a ``silent`` source is named there
        but not waited for) and every observer is within
        ``lead`` periods of sample k (or ``observer_timeout_s`` passed: counted,
        ``observers_timed_out`` names who). ``commands`` False: the bridge takes no command now (the hardware
        bridge while not armed: every command would be ignored), so none is waited for."""
        self.timed_out = False
        self.observers_timed_out = ()
        self.missing = () if self.prev_ns is None else tuple(
            s for s in self.sources if self.latest.get(s, -1) < self.prev_ns)
        waited = [s for s in self.missing if s not in self.silent] if commands else []
        if waited:
            left = self.published_at + timeout_s - self.now()
            if left > 0:
                return left
            if self._timeout_of != self.cur_ns:  # counted once per sample, also while observers hold it
                self.timeouts += 1
                self._timeout_of = self.cur_ns
            self.timed_out = True
        self.behind = tuple(o for o in self.observers if o not in self.unwatched and self._behind(o))
        if not self.behind:
            return 0.0
        left = self.published_at + observer_timeout_s - self.now()
        if left > 0:
            return left
        self.observer_timeouts += len(self.behind)
        self.observers_timed_out, self.behind = self.behind, ()
        self.unwatched.update(self.observers_timed_out)
        return 0.0

    def quantile(self, q: float) -> int | None:
        """The ``q`` quantile of the latency histogram, in periods (None before any command)."""
        total = sum(self.latency.values())
        if not total:
            return None
        seen = 0
        for value in sorted(self.latency):
            seen += self.latency[value]
            if seen >= q * total:
                return value
        return max(self.latency)

    def values(self) -> dict[str, str]:
        """For ``/diagnostics``."""
        p50, p99 = self.quantile(0.5), self.quantile(0.99)
        return {"lockstep timeouts": str(self.timeouts), "waiting now for": ", ".join(self.missing),
                "sources not waited for": ", ".join(sorted(self.silent)),
                "commands heard from": ", ".join(s for s in self.sources if s in self.latest),
                "commands dropped": str(self.dropped),
                "samples skipped": ", ".join(f"{k} {v}" for k, v in sorted(self.skipped.items())),
                "latency p50 periods": "" if p50 is None else str(p50),
                "latency p99 periods": "" if p99 is None else str(p99),
                **({"observers": ", ".join(self.observers), "observer timeouts": str(self.observer_timeouts),
                    "waiting now for observers": ", ".join(self.behind),
                    "observers not waited for": ", ".join(sorted(self.unwatched))} if self.observers else {})}


def ns(t_s: float) -> int:
    """Seconds -> integer nanoseconds (a stamp)."""
    return round(t_s * 1e9)
