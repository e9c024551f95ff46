"""Benchmark: real-time factor of the MuJoCo walker (issues 4 and 21), one figure per mode, each beside
its comparison figure of the same run.

* ``raw``: ``mj_step`` alone on the walker model, 2 steps per 1 ms control period: the ceiling, and the
  comparison figure of every other mode (``x_raw``);
* ``batch``: the ROS-free batch runner (gait.controller against the simulator; issue 21 goal >= 0.4 x raw);
* ``separate`` / ``composed``: ``walker trial`` through the node graph in lockstep at 1 kHz control, not
  recorded, ``--graph-duration`` of sim time each: ``walk_rtf`` is sim time over the walk's wall time
  (from the unpause to the end: the graph's own speed; issue 21 goals >= 0.8 separate, >= 2.0 composed),
  ``rtf`` over the whole trial's (start-up and wind-down included; the figure the first versions quoted);
* ``trial``: ``make trial``'s command (``walker trial --robot sim --speed 0.3 --duration 20 --composed``:
  recorded, the report written), ``--trial-duration`` of sim time, timed from outside from the command's
  start to its exit: ``wall_s`` (issue 21 goal < 20 s), and ``report_s``, the report stage alone (the
  report of the trial's bag written again in the worker, by the same tree's code).

``--baseline DIR`` (a checkout of an older commit, e.g. ``git worktree add /tmp/base <rev>``) measures
every mode but ``raw`` again on that tree's code in the same run, in turn with this one (``--repeat``
rounds), and prints each figure beside its baseline: the before and after of one machine in one run.
Every mode runs in a fresh subprocess (``--worker``), so the trees' modules never mix; the graph modes
time the walk with the same wrapper around trials.trial.TrialMonitor.walk for both trees.

A figure, not a pass/fail test: this machine is shared and noisy (each figure is the median of its rounds).

    python bench/bench_rtf.py [--duration 10] [--graph-duration 10] [--trial-duration 20]
                              [--modes raw batch separate composed trial] [--baseline DIR] [--repeat 1]
                              [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODES = ("raw", "batch", "separate", "composed", "trial")
GOALS = {"batch": ("x_raw", 0.4), "separate": ("walk_rtf", 0.8), "composed": ("walk_rtf", 2.0)}
TRIAL_GOAL_S = 20.0  # make trial's wall time, s (less is better)

#: run in a tree's own interpreter context (cwd and PYTHONPATH the tree): its ``walker trial`` with the
#: walk timed from outside, so that a tree older than walk_wall_s is measured as this one is
_TRIAL_DRIVER = """
import json, sys, time
import trials.trial as trial
walk = trial.TrialMonitor.walk
def timed(self, *args, **kwargs):
    t0 = time.monotonic()
    try:
        return walk(self, *args, **kwargs)
    finally:
        print("BENCH_WALK " + json.dumps({"walk_wall_s": time.monotonic() - t0, "sim_t": self.sim_t}),
              file=sys.stderr, flush=True)
trial.TrialMonitor.walk = timed
from trials.cli import main
sys.exit(main(sys.argv[1:]))
"""


def raw(duration_s: float) -> dict:
    import mujoco

    from sim_bridge.sim import WalkerSim

    sim = WalkerSim(keyframe="ready")
    n = round(duration_s / sim.dt_s)
    model, data = sim.model, sim.data
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    wall = time.perf_counter() - t0
    return {"sim_s": duration_s, "wall_s": wall, "rtf": duration_s / wall, "us_per_tick": 2e6 * wall / n}


def batch(duration_s: float) -> dict:
    from gait.params import GaitParams, RobotParams, SwingParams
    from trials.batch import run_trial
    from walker_config import load_yaml

    here = Path.cwd() / "params"
    robot = load_yaml(RobotParams, here / "robot.yaml")
    gait = load_yaml(GaitParams, here / "gait.yaml")
    swing = load_yaml(SwingParams, here / "swing.yaml")
    r = run_trial(robot, gait, swing, duration_s=duration_s)
    return {"sim_s": r.sim_s, "wall_s": r.wall_s, "rtf": r.sim_s / r.wall_s, "fell": r.fell,
            "us_per_tick": 1e6 * r.wall_s / (r.sim_s / 0.001),
            "midstance_speeds": [s.midstance_speed for s in r.steps]}


def graph(tree: Path, duration_s: float, composed: bool) -> dict:
    cmd = [sys.executable, "-c", _TRIAL_DRIVER, "trial", "--duration", str(duration_s), "--json",
           "--no-record"]  # the control graph alone; recording costs extra (bench_graph_latency --record)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(tree))
    out = subprocess.run(cmd + (["--composed"] if composed else []), cwd=tree, env=env, text=True,
                         capture_output=True, timeout=1800)
    walks = [json.loads(line.split(" ", 1)[1]) for line in out.stderr.splitlines()
             if line.startswith("BENCH_WALK ")]
    if out.returncode != 0 or not walks:
        return {"error": out.stderr.strip().splitlines()[-1:]}
    r = json.loads(out.stdout)
    walk_s = walks[-1]["walk_wall_s"]
    return {"sim_s": r["sim_s"], "wall_s": r["wall_s"], "rtf": r["sim_s"] / r["wall_s"],
            "walk_wall_s": walk_s, "walk_rtf": r["sim_s"] / walk_s, "fell": r["fell"],
            "midstance_speeds": [s["midstance_speed"] for s in r["steps"]]}


def make_trial(tree: Path, duration_s: float) -> dict:
    """``make trial``'s walker command on ``tree``'s code, recorded and reported, timed from outside; then
    its report written again alone (``report_s``)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="bench_rtf_trial_") as out:
        cmd = [sys.executable, "-m", "trials.cli", "trial", "--robot", "sim", "--speed", "0.3", "--duration",
               str(duration_s), "--composed", "--json", "--out", str(Path(out) / "t")]
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(tree))
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=tree, env=env, text=True, capture_output=True, timeout=1800)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            return {"error": proc.stderr.strip().splitlines()[-1:]}
        r = json.loads(proc.stdout)
        from trials.report import report

        t0 = time.perf_counter()
        report(Path(out) / "t" / "bag", Path(out) / "again")
        report_s = time.perf_counter() - t0
    return {"sim_s": r["sim_s"], "wall_s": wall, "rtf": r["sim_s"] / wall, "report_s": report_s,
            "walk_wall_s": r.get("walk_wall_s"), "fell": r["fell"],
            "midstance_speeds": [s["midstance_speed"] for s in r["steps"]]}


def worker(mode: str, duration_s: float, graph_duration_s: float, trial_duration_s: float) -> dict:
    """One mode on the code of the tree this process imports from (its cwd)."""
    if mode == "raw":
        return raw(duration_s)
    if mode == "batch":
        return batch(duration_s)
    if mode == "trial":
        return make_trial(Path.cwd(), trial_duration_s)
    return graph(Path.cwd(), graph_duration_s, mode == "composed")


def measure(tree: Path, mode: str, args) -> dict:
    """:func:`worker` in a subprocess on ``tree``'s code."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(tree))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", mode, "--duration", str(args.duration),
           "--graph-duration", str(args.graph_duration), "--trial-duration", str(args.trial_duration)]
    out = subprocess.run(cmd, cwd=tree, env=env, text=True, capture_output=True, timeout=3600)
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-3:]}
    return json.loads(out.stdout)


def _median(runs: list[dict]) -> dict:
    """The rounds of one mode: the median of each figure, the runs' spread of the main one."""
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return runs[-1]
    out = dict(ok[len(ok) // 2])
    for key in ("rtf", "walk_rtf", "us_per_tick", "wall_s", "walk_wall_s", "report_s"):
        if key in ok[0]:
            out[key] = statistics.median(r[key] for r in ok)
    key = _key(out)
    out["rounds"] = [round(r[key], 3) for r in ok]
    return out


def _key(r: dict) -> str:
    """A mode's main figure: make trial's wall time, the walk's RTF through the graph, else the RTF."""
    if "report_s" in r:
        return "wall_s"
    return "walk_rtf" if r.get("walk_rtf") is not None else "rtf"


def _same_steps(r: dict, b: dict) -> str:
    """Whether a mode's midstance speeds equal its baseline's (behaviour unchanged), to 1e-9."""
    mine, theirs = r.get("midstance_speeds", []), b.get("midstance_speeds", [])
    if len(mine) != len(theirs):
        return f"differ ({len(mine)} against {len(theirs)})"
    def known(v) -> bool:  # a step without a midstance: NaN, or null in a trial's JSON
        return v is not None and v == v

    if any(known(x) != known(y) for x, y in zip(mine, theirs, strict=True)):
        return "differ (a midstance speed missing on one side)"
    worst = max((abs(x - y) for x, y in zip(mine, theirs, strict=True) if known(x)), default=0.0)
    return f"equal (max |diff| {worst:.1e})" if worst <= 1e-9 else f"differ (max |diff| {worst:.1e})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="sim seconds for raw and batch")
    ap.add_argument("--graph-duration", type=float, default=10.0, help="sim seconds through the graph")
    ap.add_argument("--trial-duration", type=float, default=20.0, help="sim seconds of the trial mode "
                    "(make trial's 20)")
    ap.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    ap.add_argument("--baseline", type=Path, metavar="DIR",
                    help="an older checkout to measure in the same run")
    ap.add_argument("--repeat", type=int, default=1, help="rounds per mode and tree (median; default 1)")
    ap.add_argument("--worker", choices=MODES, help=argparse.SUPPRESS)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.worker:
        print(json.dumps(worker(args.worker, args.duration, args.graph_duration, args.trial_duration)))
        return
    if args.baseline is not None and not (args.baseline / "trials" / "trial.py").is_file():
        ap.error(f"--baseline {args.baseline}: not a checkout of this project (no trials/trial.py)")
    modes = ["raw", *(m for m in args.modes if m != "raw")]  # raw always: every figure's comparison
    trees = {"this": ROOT, **({"baseline": args.baseline.resolve()} if args.baseline else {})}
    runs: dict[str, dict[str, list]] = {name: {m: [] for m in modes} for name in trees}
    for k in range(args.repeat):
        for mode in modes:
            for name, tree in trees.items():
                if mode == "raw" and name != "this":
                    continue  # the same MuJoCo for both trees
                print(f"[bench_rtf] round {k + 1}/{args.repeat}: {mode} on {name} ...", file=sys.stderr,
                      flush=True)
                runs[name][mode].append(measure(tree, mode, args))
    results = {name: {m: _median(r) for m, r in per.items() if r} for name, per in runs.items()}
    raw_rtf = results["this"]["raw"].get("rtf")
    for per in results.values():
        for mode, r in per.items():
            if mode not in ("raw", "trial") and raw_rtf and "rtf" in r:
                r["x_raw"] = r.get("walk_rtf", r["rtf"]) / raw_rtf
    report = {"benchmark": "rtf", "machine": platform.machine(), "cpus": os.cpu_count(),
              "load_avg_1min": os.getloadavg()[0], "results": results["this"],
              **({"baseline": {"tree": str(trees["baseline"]), "results": results["baseline"],
                               "steps": {m: _same_steps(results["this"][m], r)
                                         for m, r in results["baseline"].items()}}}
                 if "baseline" in results else {})}
    if args.json:
        print(json.dumps(report, indent=1))
        return
    base = results.get("baseline", {})
    for mode in modes:
        r = results["this"][mode]
        if "error" in r:
            print(f"{mode:9s} error: {r['error']}")
            continue
        line = f"{mode:9s} RTF {r['rtf']:7.2f}"
        if mode == "trial":
            line += f"  wall {r['wall_s']:6.1f} s  report {r['report_s']:5.2f} s"
            line += f"  (goal wall < {TRIAL_GOAL_S} s)"
        elif "walk_rtf" in r:
            line += f"  walking {r['walk_rtf']:6.2f}"
        if "us_per_tick" in r:
            line += f"  {r['us_per_tick']:6.1f} us/tick"
        if "x_raw" in r:
            line += f"  {r['x_raw']:.3f} x raw"
            if mode in GOALS:
                key, goal = GOALS[mode]
                line += f"  (goal {key} >= {goal})"
        b = base.get(mode)
        if b and "error" not in b:
            key = _key(r)
            line += f"  | baseline {b[key]:6.2f}: x{r[key] / b[key]:.2f}"
            if mode == "trial":
                line += f" (report {b['report_s']:.2f} s: x{r['report_s'] / b['report_s']:.2f})"
            line += f", steps {_same_steps(r, b)}"
        elif b:
            line += f"  | baseline error: {b['error']}"
        print(line)


if __name__ == "__main__":
    main()
