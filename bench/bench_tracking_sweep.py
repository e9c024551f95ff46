"""Benchmark: seed 1's 21-target tracking sweep (0.1-0.5 m/s step 0.02, 10 s each, dt 1e-4).

Prints what it measured (wall time, simulated walker-seconds per wall second); it is a figure, not a
pass/fail test. Goal from issue 2: <= 10 s wall on the 2-core machine.

    python bench/bench_tracking_sweep.py [--method condition_2] [--duration 10] [--json]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from gait.params import GaitParams, NumericalSimParams, RobotParams
from gait.twomass import TwoMassSim
from walker_config import load_yaml

PARAMS = Path(__file__).resolve().parents[1] / "params"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="condition_2")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    robot = load_yaml(RobotParams, PARAMS / "numerical_robot.yaml")
    gait = load_yaml(GaitParams, PARAMS / "numerical_gait.yaml")
    sim = load_yaml(NumericalSimParams, PARAMS / "numerical_sim.yaml")
    targets = np.round(np.arange(0.10, 0.5001, 0.02), 3)
    t0 = time.perf_counter()
    results = TwoMassSim(robot, gait, sim, targets, args.method).run(args.duration)
    wall = time.perf_counter() - t0
    n_steps = int(round(args.duration / sim.dt_s))
    out = {"benchmark": "tracking_sweep", "method": args.method, "targets": len(targets),
           "sim_s_each": args.duration, "dt_s": sim.dt_s, "wall_s": round(wall, 3),
           "us_per_euler_step_all_walkers": round(wall / n_steps * 1e6, 1),
           "walker_sim_s_per_wall_s": round(len(targets) * args.duration / wall, 2),
           "falls": int(sum(r.fell for r in results)), "python": platform.python_version()}
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:32s} {v}")


if __name__ == "__main__":
    main()
