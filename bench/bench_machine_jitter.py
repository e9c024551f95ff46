"""Benchmark: what this machine lets a periodic loop do, before any ROS, DDS or node code runs.

Two measurements, each a figure, not a pass/fail test:

* ``sleeper``: one thread wakes on a fixed grid at ``--rate`` (absolute deadlines, ``time.sleep`` to the
  next grid point; Linux: clock_nanosleep) for ``--duration`` seconds, at normal scheduling and, where
  the OS allows it, at SCHED_FIFO ``--rt-priority``; wake-up lateness p50 / p99 / max, and the share of
  wake-ups more than one period late. A control loop at that rate cannot be late on fewer cycles than its
  own timer wakes late on: issue 3's goal for the composed graph is < 0.1 % late at 1 kHz.
* ``stalls``: one thread per CPU (pinned) reads the monotonic clock in a busy loop for ``--duration``
  seconds and counts the gaps over 0.2, 0.5 and 1 ms -- time the CPU ran something else (another
  thread, the kernel) or, in a VM, the hypervisor did not run it (``steal`` in /proc/stat counts only
  what the hypervisor reports). The share of time inside gaps of over one period bounds from below the
  late cycles of any loop on that CPU; with two CPUs, ``both_cpus_stalled_pct`` is the share in which
  both were (the machine stood still: no process could run, wherever it was placed).

    python bench/bench_machine_jitter.py [--rate 1000] [--duration 30] [--rt-priority 20] [--json]

The loops are Python (a clock read is some 0.1 us, a wake-up some 50 us of interpreter and kernel), as the
nodes are: the figures are for the machine as the walker's processes meet it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import threading
import time

import numpy as np

GAPS_MS = (0.2, 0.5, 1.0)


def _stat_cpu() -> list[int]:
    """The aggregate ``cpu`` line of /proc/stat (user nice system idle iowait irq softirq steal ...)."""
    with open("/proc/stat") as f:
        return [int(v) for v in f.readline().split()[1:]]


def sleeper(rate_hz: float, duration_s: float, rt_priority: int = 0) -> dict:
    """Wake on a grid of ``1 / rate_hz``; lateness of each wake-up against its grid point."""
    period_ns = round(1e9 / rate_hz)
    row: dict = {"case": "sleeper", "rate_hz": rate_hz, "rt_priority": rt_priority}
    late_ns: list[int] = []

    def run() -> None:
        if rt_priority:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
            except (OSError, AttributeError) as err:  # AttributeError: no SCHED_FIFO on this OS
                row["rt_refused"] = str(err)
                return
        clock = time.monotonic_ns
        start = clock() + period_ns
        n = int(duration_s * rate_hz)
        for k in range(n):
            due = start + k * period_ns
            wait = due - clock()
            if wait > 0:
                time.sleep(wait * 1e-9)
            late_ns.append(clock() - due)

    t = threading.Thread(target=run, name="sleeper")  # its own thread: SCHED_FIFO for it alone
    t.start()
    t.join()
    if "rt_refused" in row:
        return row
    late = np.asarray(late_ns) * 1e-6
    row.update(wakeups=len(late), p50_ms=round(float(np.percentile(late, 50)), 3),
               p99_ms=round(float(np.percentile(late, 99)), 3), max_ms=round(float(late.max()), 3),
               late_pct=round(100.0 * float(np.mean(late > 1e3 / rate_hz)), 3))
    return row


def stalls(cpu: int, duration_s: float, period_ms: float) -> dict:
    """Busy-read the clock on ``cpu``; the gaps between two reads over GAPS_MS."""
    os.sched_setaffinity(0, {cpu})
    clock = time.perf_counter_ns
    gaps: list[int] = []
    end = clock() + int(duration_s * 1e9)
    floor_ns = int(min(GAPS_MS) * 1e6)
    prev = clock()
    while prev < end:
        now = clock()
        if now - prev > floor_ns:
            gaps.append((prev, now))
        prev = now
    spans = np.asarray(gaps, dtype=np.int64).reshape(-1, 2)
    g = (spans[:, 1] - spans[:, 0]) * 1e-6
    row = {"case": "stalls", "cpu": cpu, "duration_s": duration_s,
           "max_ms": round(float(g.max()), 3) if len(g) else 0.0}
    for ms in GAPS_MS:
        row[f"gaps_over_{ms}ms"] = int(np.sum(g > ms))
    long = g > period_ms
    row["stalled_pct_over_period"] = round(100.0 * float(g[long].sum()) * 1e-3 / duration_s, 3)
    row["_spans"] = spans[long].tolist()  # (from, to) ns of the gaps over a period, for the overlap
    return row


def _overlap_ns(a: list[list[int]], b: list[list[int]]) -> int:
    """Total time two lists of (from, to) spans, each sorted and disjoint, overlap."""
    total, i, j = 0, 0, 0
    while i < len(a) and j < len(b):
        lo, hi = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
        total += max(0, hi - lo)
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return total


def run_stalls(duration_s: float, period_ms: float) -> list[dict]:
    """``stalls`` on every CPU at once, one process each (a spinning Python thread holds the GIL, so two
    threads of one process would take turns, which would read as stalls)."""
    import multiprocessing as mp

    cpus = sorted(os.sched_getaffinity(0))
    before = _stat_cpu()
    with mp.get_context("fork").Pool(len(cpus)) as pool:
        rows = pool.starmap(stalls, [(c, duration_s, period_ms) for c in cpus])
    after = _stat_cpu()
    total = sum(after[:8]) - sum(before[:8])
    steal_pct = round(100.0 * (after[7] - before[7]) / total, 3) if total and len(after) > 7 else None
    spans = [row.pop("_spans") for row in rows]
    both_ns = _overlap_ns(spans[0], spans[1]) if len(spans) == 2 else None
    for row in rows:
        row["steal_pct_all_cpus"] = steal_pct
        if both_ns is not None:  # two CPUs: the share of the time both were in a gap over a period at once
            row["both_cpus_stalled_pct"] = round(100.0 * both_ns * 1e-9 / duration_s, 3)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=1000.0, help="the sleeper's rate, Hz (default 1000)")
    ap.add_argument("--duration", type=float, default=30.0, help="seconds per measurement (default 30)")
    ap.add_argument("--rt-priority", type=int, default=20,
                    help="the sleeper again at this SCHED_FIFO priority; 0 = not (default 20)")
    ap.add_argument("--json", action="store_true", help="print only the JSON on stdout")
    args = ap.parse_args(argv)
    if args.rate <= 0 or args.duration <= 0:
        ap.error("--rate and --duration must be > 0")
    period_ms = 1e3 / args.rate
    rows = [sleeper(args.rate, args.duration)]
    if args.rt_priority:
        rows.append(sleeper(args.rate, args.duration, args.rt_priority))
    rows += run_stalls(args.duration, period_ms)
    result = {"benchmark": "machine_jitter", "machine": platform.platform(), "cpus": os.cpu_count(),
              "duration_s": args.duration, "results": rows}
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    for r in rows:
        if r["case"] == "sleeper":
            if "rt_refused" in r:
                print(f"sleeper {r['rate_hz']:.0f} Hz, SCHED_FIFO {r['rt_priority']}: refused "
                      f"({r['rt_refused']})")
                continue
            how = f"SCHED_FIFO {r['rt_priority']}" if r["rt_priority"] else "normal"
            print(f"sleeper {r['rate_hz']:.0f} Hz ({how}): wake-up late p50 {r['p50_ms']} ms, p99 "
                  f"{r['p99_ms']} ms, max {r['max_ms']} ms; {r['late_pct']} % more than a period late")
        else:
            print(f"stalls cpu {r['cpu']}: " + ", ".join(f"{r[f'gaps_over_{ms}ms']} over {ms} ms"
                                                         for ms in GAPS_MS)
                  + f"; max {r['max_ms']} ms; {r['stalled_pct_over_period']} % of the time in gaps over "
                    f"a period; steal {r['steal_pct_all_cpus']} %"
                  + (f"; both CPUs at once {r['both_cpus_stalled_pct']} %" if "both_cpus_stalled_pct" in r
                     else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
