"""Per-step summaries from the walker's topics: each ``/walker/phase`` record matched with its own
sample's ``/walker/state``, ``/odom`` and ``/walker/energy`` (by stamp) and fed to gait.steps.StepLog.

Used live by the trial monitor (trials.trial) and afterwards by the report on a bag (trials.report), so
a trial's JSON and the report of its bag give the same steps. The contact events the phase records carry
(gait.contact) are collected in :attr:`StepMatcher.contact_events`, as ``walker trial --batch`` lists
them.
"""

from __future__ import annotations

import math
from collections import deque

from gait.contact import ContactEvent, ContactKind
from gait.phase import Phase
from gait.steps import StepLog
from msgs_py.records import stamp_ns

__all__ = ["StepMatcher"]

KEEP_SAMPLES = 5000  # per topic, by stamp: a live monitor may lag the lockstep by seconds of samples
MATCH_WINDOW_NS = 2_000_000_000  # sim time a sample's records may trail each other


class StepMatcher:
    """Feed records as they come (any order between topics, in order within one); read :attr:`log`."""

    def __init__(self, target_speed: float = math.nan, keep: int | None = KEEP_SAMPLES,
                 until_s: float | None = None, terrain=None):
        self.log = StepLog(terrain)
        self.until_ns = None if until_s is None else round(until_s * 1e9)  # samples after it are ignored
        self.target_speed = target_speed
        self.unmatched = 0
        self.keep = keep
        self._recent: dict[str, dict[int, object]] = {"state": {}, "energy": {}, "odom": {}}
        self._waiting: deque = deque()
        self.energy_seen = False
        self.contact_events: list[dict] = []  # ContactEvent.as_dict() of each phase record that has one

    def _keep(self, kind: str, ns: int, record) -> None:
        store = self._recent[kind]
        store[ns] = record
        while self.keep and len(store) > self.keep:
            store.pop(next(iter(store)))

    def state(self, s) -> None:
        """A msgs_py WalkerState."""
        self._keep("state", s.stamp_ns, s)

    def energy(self, e) -> None:
        """A msgs_py EnergyStatus."""
        self.energy_seen = True
        self._keep("energy", e.stamp_ns, e)

    def odom(self, sec: int, nanosec: int, vx: float) -> None:
        """The torso's ground-truth horizontal speed at that sample (nav_msgs/Odometry)."""
        self._keep("odom", stamp_ns(sec, nanosec), vx)

    def phase(self, ph) -> None:
        """A msgs_py WalkerPhase."""
        ns = ph.stamp_ns
        if self.until_ns is not None and ns >= self.until_ns:
            return  # past the trial's duration: the sim ran on while it was being stopped
        if ph.contact_event:
            leg = "left" if ph.contact_event_left else "right"
            self.contact_events.append(ContactEvent(ns * 1e-9, ContactKind(ph.contact_event), leg).as_dict())
        self._waiting.append((ns, ph))
        self.drain()

    def drain(self, final: bool = False) -> None:
        """Feed the step log in sample order; a sample whose state or odometry has not come after
        ``MATCH_WINDOW_NS`` of newer odometry (or at all, with ``final``) is counted and skipped -- with
        ``final``, samples newer than the last one that has both were in flight at the stop and are not
        counted; a missing energy (the kick publishes none before its first plan) is NaN."""
        odom, states, energy = self._recent["odom"], self._recent["state"], self._recent["energy"]
        newest = next(reversed(odom)) if odom else 0
        complete = min(newest, next(reversed(states)) if states else 0)  # newest sample with both
        while self._waiting:
            ns, ph = self._waiting[0]
            s, vx, e = states.get(ns), odom.get(ns), energy.get(ns)
            if s is None or vx is None or (e is None and self.energy_seen):
                if not final and newest - ns < MATCH_WINDOW_NS:
                    return
                if not (final and ns > complete):  # at the end, samples still in flight are not missing
                    self.unmatched += 1
                if s is None or vx is None:
                    self._waiting.popleft()
                    continue
            self._waiting.popleft()
            self.log.sample(ns * 1e-9, Phase(ph.phase), s.stance_foot_x_m, vx,
                            e.energy_j if e is not None else math.nan, self.target_speed)
