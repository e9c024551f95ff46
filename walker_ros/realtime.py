"""Real-time options for the nodes on the per-tick path, as ros2_control offers for its loop.

Each is a parameter, applied once at start-up; where the OS refuses one, the node logs one warning that
names the parameter and the reason, and runs on without it. Priority and affinity go to every thread of
the process: by start-up the DDS middleware has its receive threads, which take each sample off the
transport before the executor sees it (Linux sets both per thread; a thread made later inherits them).

* ``rt_priority`` (0 = off): SCHED_FIFO at this priority (needs CAP_SYS_NICE or an rtprio limit).
* ``cpu_affinity`` ("" = any): CPUs to pin to, e.g. ``"1"`` or ``"0,1"``.
* ``mlockall``: lock current and future memory (no page faults on the hot path; needs a memlock limit).
* ``gc_freeze``: after start-up, collect once and move every object made so far out of the collector's
  generations (``gc.freeze()``), so a collection on the hot path has only new objects to walk.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
from collections.abc import Callable
from dataclasses import dataclass

from walker_config import ParamError, spec

__all__ = ["RealtimeParams", "apply_realtime", "set_niceness", "set_sched_idle"]

_MCL_CURRENT, _MCL_FUTURE = 1, 2


@dataclass(frozen=True)
class RealtimeParams:
    rt_priority: int = spec(0, "", "SCHED_FIFO priority for this node's process; 0 = normal scheduling",
                            lo=0, hi=99)
    cpu_affinity: str = spec("", "", "comma-separated CPU ids to pin the process to; empty = any CPU")
    mlockall: bool = spec(False, "", "lock the process memory (mlockall MCL_CURRENT|MCL_FUTURE)")
    gc_freeze: bool = spec(False, "", "gc.collect() + gc.freeze() once start-up is done")

    def __post_init__(self) -> None:
        if self.cpu_affinity.strip():
            try:
                cpus = [int(c) for c in self.cpu_affinity.split(",")]
            except ValueError:
                raise ParamError(f"cpu_affinity: expected comma-separated CPU ids, got "
                                 f"{self.cpu_affinity!r}") from None
            if any(c < 0 for c in cpus):
                raise ParamError(f"cpu_affinity: CPU ids are >= 0, got {self.cpu_affinity!r}")

    @property
    def cpus(self) -> set[int]:
        return {int(c) for c in self.cpu_affinity.split(",")} if self.cpu_affinity.strip() else set()


def _threads() -> list[int]:
    """This process's thread ids (Linux: /proc/self/task); just this thread where that is not there."""
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return [0]


def set_niceness(nice: int) -> None:
    """Set the niceness of every thread of the process (Linux keeps one per thread: the DDS threads, which
    take every message off the transport, would keep their own); raises OSError (below 0 needs
    CAP_SYS_NICE)."""
    for tid in _threads():
        os.setpriority(os.PRIO_PROCESS, tid, nice)


def set_sched_idle() -> None:
    """Put every thread of the process under Linux SCHED_IDLE: it runs only on a CPU that nothing else
    wants, and any other thread that wakes takes the CPU from it at once (a nice-19 thread still gets
    its time slices beside a busy one); threads made later inherit it. Raises OSError where the OS
    refuses it."""
    for tid in _threads():
        os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))


def leave_sched_idle() -> None:
    """Put every SCHED_IDLE thread of the process back under SCHED_OTHER (at its niceness). Linux lets a
    thread leave SCHED_IDLE within its RLIMIT_NICE; raises OSError where it refuses."""
    for tid in _threads():
        if os.sched_getscheduler(tid) == os.SCHED_IDLE:
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))


def apply_realtime(rt: RealtimeParams, warn: Callable[[str], None]) -> list[str]:
    """Apply ``rt`` to this process; return what took effect. Each refusal is one ``warn`` call."""
    applied = []
    if rt.cpus:
        try:
            for tid in _threads():
                os.sched_setaffinity(tid, rt.cpus)
            applied.append(f"cpu_affinity={rt.cpu_affinity}")
        except OSError as err:
            warn(f"cpu_affinity {rt.cpu_affinity!r} refused by the OS ({err.strerror}); running on any CPU")
    if rt.rt_priority:
        try:
            for tid in _threads():
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(rt.rt_priority))
            applied.append(f"SCHED_FIFO {rt.rt_priority}")
        except OSError as err:
            warn(f"rt_priority {rt.rt_priority} refused by the OS ({err.strerror}); running SCHED_OTHER")
    if rt.mlockall:
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            warn(f"mlockall refused by the OS ({os.strerror(ctypes.get_errno())}); memory stays pageable")
        else:
            applied.append("mlockall")
    if rt.gc_freeze:
        gc.collect()
        gc.freeze()
        applied.append("gc_freeze")
    return applied
