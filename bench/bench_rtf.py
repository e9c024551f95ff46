"""Benchmark: real-time factor of the MuJoCo walker (issue 4 goals), one figure per mode.

* ``raw``: ``mj_step`` alone on the walker model, 2 steps per 1 ms control period (the ceiling);
* ``batch``: the ROS-free batch runner (gait.controller against the simulator; goal >= 0.5 x raw);
* ``separate`` / ``composed``: ``walker trial`` through the node graph in lockstep at 1 kHz control
  (goal >= 1.0); ``--graph-duration`` of sim time each.

Prints what it measured: sim seconds per wall second, and the controller's share per tick in batch mode.
A figure, not a pass/fail test: this machine is shared and noisy.

    python bench/bench_rtf.py [--duration 10] [--graph-duration 4] [--modes raw batch separate composed]
                              [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import mujoco

ROOT = Path(__file__).resolve().parents[1]
MODES = ("raw", "batch", "separate", "composed")


def raw(duration_s: float) -> dict:
    from sim_bridge.sim import WalkerSim

    sim = WalkerSim(keyframe="ready")
    n = round(duration_s / sim.dt_s)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(sim.model, sim.data)
    wall = time.perf_counter() - t0
    return {"sim_s": duration_s, "wall_s": wall, "rtf": duration_s / wall, "steps_per_s": n / wall}


def batch(duration_s: float) -> dict:
    from gait.params import GaitParams, RobotParams, SwingParams
    from trials.batch import run_trial
    from walker_config import load_yaml

    robot = load_yaml(RobotParams, ROOT / "params" / "robot.yaml")
    gait = load_yaml(GaitParams, ROOT / "params" / "gait.yaml")
    swing = load_yaml(SwingParams, ROOT / "params" / "swing.yaml")
    r = run_trial(robot, gait, swing, duration_s=duration_s)
    ticks = r.sim_s / 0.001
    return {"sim_s": r.sim_s, "wall_s": r.wall_s, "rtf": r.sim_s / r.wall_s, "fell": r.fell,
            "us_per_tick": 1e6 * r.wall_s / ticks}


def graph(duration_s: float, composed: bool) -> dict:
    cmd = [sys.executable, "-m", "trials.cli", "trial", "--duration", str(duration_s), "--json",
           "--no-record"]  # the control graph alone; recording costs extra (bench_graph_latency --record)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run(cmd + (["--composed"] if composed else []), cwd=ROOT, env=env, text=True,
                         capture_output=True, timeout=1800)
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1:]}
    r = json.loads(out.stdout)
    return {"sim_s": r["sim_s"], "wall_s": r["wall_s"], "rtf": r["real_time_factor"], "fell": r["fell"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="sim seconds for raw and batch")
    ap.add_argument("--graph-duration", type=float, default=4.0, help="sim seconds through the graph")
    ap.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    results = {}
    for mode in args.modes:
        print(f"[bench_rtf] {mode} ...", file=sys.stderr, flush=True)
        if mode == "raw":
            results[mode] = raw(args.duration)
        elif mode == "batch":
            results[mode] = batch(args.duration)
        else:
            results[mode] = graph(args.graph_duration, mode == "composed")
    if "raw" in results and "batch" in results:
        results["batch"]["fraction_of_raw"] = results["batch"]["rtf"] / results["raw"]["rtf"]
    report = {"machine": platform.machine(), "cpus": os.cpu_count(), "results": results}
    if args.json:
        print(json.dumps(report, indent=1))
        return
    for mode, r in results.items():
        if "error" in r:
            print(f"{mode:9s} error: {r['error']}")
            continue
        extra = ""
        if "us_per_tick" in r:
            extra = f"  {r['us_per_tick']:.0f} us/tick, {r.get('fraction_of_raw', float('nan')):.3f} x raw"
        print(f"{mode:9s} RTF {r['rtf']:8.2f}  ({r['sim_s']:.1f} s sim in {r['wall_s']:.2f} s wall){extra}")


if __name__ == "__main__":
    main()
