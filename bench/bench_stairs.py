"""Stairs (issue 22 item 3, errata E21): 5 steps up, the landing, 5 down (``--terrain stairs:H:5``), ROS-free,
at each height and speed. Prints every step's midstance speed against the target from the first step on the
stairs to the first back on the floor: the worst step going up (to the landing) and going down, and the
falls -- with the shipped stairs trim, and in the same run without it (``stairs_energy_gain_nm_per_j`` 0:
seed 2's open transition, the kick's target alone), the baseline.

    python bench/bench_stairs.py [--heights 0.02,0.03,0.04,0.05] [--speeds 0.2,0.3,0.4] [--duration 24]
                                 [--workers 2] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

MODES = ("trim", "open")  # the shipped stairs trim; without it (the baseline)


def _one(job) -> dict:
    from trials.batch import run_trial
    from trials.commands.common import walking_params

    mode, height, speed, duration_s = job
    _, robot, gait, swing, contact = walking_params()
    gait = dataclasses.replace(gait, terrain=f"stairs:{height}:5", target_speed_mps=speed)
    if mode == "open":
        swing = dataclasses.replace(swing, stairs_energy_gain_nm_per_j=0.0)
    r = run_trial(robot, gait, swing, duration_s=duration_s, contact=contact)
    steps = [s for s in r.steps if math.isfinite(s.midstance_speed)]
    heights = [s.terrain_height for s in steps]
    row = {"mode": mode, "height_m": height, "speed_mps": speed, "fell": r.fell,
           "fall_reason": r.fall_reason or None, "worst_up": None, "worst_down": None, "steps": 0}
    if not heights or max(heights) <= 0.0:
        return row
    first = next(i for i, h in enumerate(heights) if h > 0.0)
    top = heights.index(max(heights))
    last = max(i for i, h in enumerate(heights) if h > 0.0) + 1  # the first step back on the floor
    up = [s.midstance_speed - speed for s in steps[first:top + 1]]
    down = [s.midstance_speed - speed for s in steps[top + 1:last + 1]]
    row["steps"] = len(up) + len(down)
    row["worst_up"] = max(up, key=abs) if up else None
    row["worst_down"] = max(down, key=abs) if down else None
    return row


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",")]


def _fmt(v) -> str:
    return "   -  " if v is None else f"{v:+.3f}"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--heights", type=_floats, default=[0.02, 0.03, 0.04, 0.05])
    p.add_argument("--speeds", type=_floats, default=[0.2, 0.3, 0.4])
    p.add_argument("--duration", type=float, default=24.0, help="s per trial (default 24: up, down, a "
                   "few steps on the floor at 0.2 m/s)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--json", action="store_true", help="print only the JSON document")
    args = p.parse_args()
    jobs = [(m, h, v, args.duration) for m in MODES for v in args.speeds for h in args.heights]
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        rows = list(pool.map(_one, jobs))
    doc = {"duration_s": args.duration, "rows": rows}
    if args.json:
        json.dump(doc, sys.stdout, indent=1)
        print()
        return 0
    by = {(r["mode"], r["height_m"], r["speed_mps"]): r for r in rows}
    print("midstance speed - target, worst step (m/s): with the trim | without it (baseline)")
    half = f"{'up':>7s} {'down':>7s} {'falls':>5s}"
    print(f"{'speed':>5s} {'H m':>5s} {half} | {half}")
    summary = {}
    for v in args.speeds:
        for h in args.heights:
            cells = []
            for m in MODES:
                r = by[(m, h, v)]
                fell = "fell" if r["fell"] else ""
                cells.append(f"{_fmt(r['worst_up']):>7s} {_fmt(r['worst_down']):>7s} {fell:>5s}")
                worst = [abs(x) for x in (r["worst_up"], r["worst_down"]) if x is not None]
                ok = not r["fell"] and r["steps"] > 0 and max(worst, default=math.inf) <= 0.03
                summary.setdefault(m, []).append(ok)
            print(f"{v:5.2f} {h:5.2f} {cells[0]} | {cells[1]}")
    for m in MODES:
        print(f"{m}: {sum(summary[m])} of {len(summary[m])} conditions with no fall and every step within "
              "0.03 m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
