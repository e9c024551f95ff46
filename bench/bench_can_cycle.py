"""Benchmark: the bridge's full CAN cycle (hardware_bridge.core.BridgeCore.cycle), paced by the wall clock.

The four motors (armed and commanded every period: MIT impedance frames, ODrive Set_Input_Pos + RTR) and
the sensor board's SYNC, on python-can's ``virtual`` bus against the emulator in bench mode (no plant, not
lockstep: every device answers at once), at each rate for ``--seconds``. Periods start on a
``time.perf_counter`` grid (sleep until the next deadline; after an overrun the loop goes on at the next
grid point and counts the periods it skipped). Per rate it reports:

- cycles run, periods skipped;
- missed cycles: late (not every reply arrived within the collect timeout, 80 % of the period:
  ``BridgeCore.late_cycles``), overruns (the cycle ended after the next deadline), and either;
- cycle time and start jitter (start - scheduled start), p50 / p99 / max in microseconds;
- the load of each bus: computed from the configuration (``hardware_bridge.cli.bus_load``: the worst-case
  bits of one cycle's frames) and measured (``BusStats.bits`` / elapsed / bitrate: what went out and came
  back, the ODrive heartbeats included). A virtual bus has no bit rate: a load above 100 % is what the
  real bus could not carry.

Figures, not pass/fail: this machine is shared and noisy.

    python bench/bench_can_cycle.py [--seconds 10] [--rates 500 1000] [--config params/can.yaml] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

# the repo root, for a checkout whose editable install predates hardware_bridge (as tests/conftest.py does)
sys.path.append(str(Path(__file__).resolve().parents[1]))

from hardware_bridge.cli import bus_load  # noqa: E402
from hardware_bridge.config import CanConfig, load_can_config  # noqa: E402
from hardware_bridge.core import BridgeCore  # noqa: E402
from hardware_bridge.emulator import RobotEmulator  # noqa: E402

WARMUP_S = 0.5  # armed and commanded before the measurement starts (the arm's one-off frames excluded)


def _log(msg: str, quiet: bool) -> None:
    if not quiet:
        print(f"[bench_can_cycle] {msg}", file=sys.stderr, flush=True)


def _us(values: list[float]) -> dict:
    a = np.asarray(values) * 1e6
    if not len(a):
        return {"p50": None, "p99": None, "max": None}
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


def run_rate(config: CanConfig, rate_hz: float, seconds: float, quiet: bool) -> dict:
    """One rate: open the emulator and core on virtual channels of their own, arm, then pace."""
    period_s = 1.0 / rate_hz
    buses = {n: dataclasses.replace(b, interface="virtual", channel=f"bench-can-cycle-{rate_hz:g}-{n}")
             for n, b in config.buses.items()}
    config = dataclasses.replace(config, buses=buses)
    emulator = RobotEmulator(config, period_s, sim=None)
    emulator.start()
    core = BridgeCore(config, period_s)
    try:
        core.open()
        for _ in range(10):
            core.cycle(0.1)
        ok, why = core.arm()
        if not ok:
            raise RuntimeError(f"arm refused: {why}")
        hold = {n: r.position for n, r in core.readings.items() if config.joints[n].mode == "position"}
        efforts = {n: 0.0 for n, j in config.joints.items() if j.mode == "torque"}

        def command() -> None:
            core.command(position=hold, effort=efforts)

        for _ in range(round(WARMUP_S * rate_hz)):
            command()
            core.cycle()
        gc.collect()
        bits0 = {n: st.bits for n, st in core.buses.stats.items()}
        late0, faults0 = core.late_cycles, core.safety.faults
        cycle_s, jitter_s = [], []
        late = overrun = missed = skipped = 0
        _log(f"{rate_hz:g} Hz for {seconds:g} s ...", quiet)
        t0 = time.perf_counter()
        end = t0 + seconds
        k = 0  # index of the period on the grid
        while True:
            scheduled = t0 + k * period_s
            if scheduled >= end:
                break
            now = time.perf_counter()
            if scheduled > now:
                time.sleep(scheduled - now)
            start = time.perf_counter()
            late_before = core.late_cycles
            command()
            core.cycle()
            stop = time.perf_counter()
            was_late = core.late_cycles > late_before
            was_overrun = stop > scheduled + period_s
            late += was_late
            overrun += was_overrun
            missed += was_late or was_overrun
            cycle_s.append(stop - start)
            jitter_s.append(start - scheduled)
            k += 1
            behind = int((stop - t0) / period_s) - k + 1  # grid points already past: skipped
            if behind > 0:
                skipped += behind
                k += behind
        elapsed = time.perf_counter() - t0
        measured = {n: (st.bits - bits0[n]) / elapsed / core.buses.bitrate(n)
                    for n, st in core.buses.stats.items()}
        return {
            "rate_hz": rate_hz,
            "seconds": elapsed,
            "cycles": len(cycle_s),
            "periods_skipped": skipped,
            "missed": missed,
            "late": late,
            "overruns": overrun,
            "late_cycles_total": core.late_cycles - late0,
            "cycle_us": _us(cycle_s),
            "start_jitter_us": _us(jitter_s),
            "bus_load_measured": measured,
            "state_end": core.state.value,
            "faults": core.safety.faults - faults0,
            "reason": core.safety.reason,
            "malformed": sum(core.malformed.values()),
        }
    finally:
        try:
            core.close()
        finally:
            emulator.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="measured seconds per rate (default: 10)")
    ap.add_argument("--rates", type=float, nargs="+", default=[500.0, 1000.0], help="Hz (default: 500 1000)")
    ap.add_argument("--config", type=Path, default=None, help="default: the installed params/can.yaml")
    ap.add_argument("--json", action="store_true", help="print only JSON on stdout")
    args = ap.parse_args()
    config = load_can_config(args.config)
    computed = bus_load(config, args.rates)
    runs = [run_rate(config, rate, args.seconds, args.json) for rate in args.rates]
    for r in runs:
        r["bus_load_computed"] = {bus: c["load"][f"{r['rate_hz']:g} Hz"] for bus, c in computed.items()}
    report = {
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "config": str(config.source),
        "buses": {bus: {"frames_per_cycle": c["frames_per_cycle"], "bits_per_cycle": c["bits_per_cycle"],
                        "bitrate": config.buses[bus].bitrate} for bus, c in computed.items()},
        "runs": runs,
    }
    if args.json:
        print(json.dumps(report, indent=1))
        return
    print(f"{'rate':>6s} {'cycles':>7s} {'skip':>5s} {'missed':>6s} {'late':>5s} {'overrun':>7s}   "
          f"{'cycle us p50/p99/max':>22s}   {'jitter us p50/p99/max':>22s}   state")
    for r in runs:
        c, j = r["cycle_us"], r["start_jitter_us"]
        print(f"{r['rate_hz']:6g} {r['cycles']:7d} {r['periods_skipped']:5d} {r['missed']:6d} {r['late']:5d} "
              f"{r['overruns']:7d}   {c['p50']:6.0f} {c['p99']:7.0f} {c['max']:7.0f}   "
              f"{j['p50']:6.0f} {j['p99']:7.0f} {j['max']:7.0f}   {r['state_end']}")
    print()
    heads = "".join(f" {str(round(r['rate_hz'])) + ' Hz computed':>17s} {'measured':>9s}" for r in runs)
    print(f"{'bus load':10s} {'bits/cycle':>10s}{heads}")
    for bus, b in report["buses"].items():
        print(f"{bus:10s} {b['bits_per_cycle']:10d}" + "".join(
            f" {100 * r['bus_load_computed'][bus]:16.1f}% {100 * r['bus_load_measured'][bus]:8.1f}%"
            for r in runs))


if __name__ == "__main__":
    main()
