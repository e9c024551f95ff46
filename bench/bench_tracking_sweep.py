"""Benchmark: seed 1's 21-target tracking sweep (0.1-0.5 m/s step 0.02, 10 s each, dt 1e-4).

Prints what it measured; it is a figure, not a pass/fail test. Goal from issue 21: <= 2 s wall on the
2-core machine (issue 2's was 10 s).

* ``import_s``: importing gait.twomass (numba with it);
* ``first_run_s``: the process's first simulation (one sample): the compiled kernel is loaded from numba's
  cache (``jit: cache``) or compiled (``jit: compiled``); ``--cold-jit`` points numba at an empty cache
  directory, so that it compiles;
* ``wall_s``: the sweep itself, after that.

``--baseline DIR`` then runs DIR's own copy of this benchmark (a checkout of an older commit, e.g. made
with ``git worktree add DIR COMMIT``) with ``PYTHONPATH=DIR`` in a subprocess and reports its figures and
the speed-up. With ``--json`` stdout holds only the JSON; progress goes to stderr.

    python bench/bench_tracking_sweep.py [--method condition_2] [--duration 10] [--json] [--cold-jit]
                                         [--baseline DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PARAMS = Path(__file__).resolve().parents[1] / "params"


def _log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


def _jit_source(simulate) -> str:
    """Where the kernel came from: numba's cache, a compilation, or no JIT at all (NUMBA_DISABLE_JIT)."""
    stats = getattr(simulate, "stats", None)
    if stats is None:
        return "disabled"
    return "cache" if sum(stats.cache_hits.values()) else "compiled"


def sweep(method: str, duration: float) -> dict:
    t0 = time.perf_counter()
    from gait import twomass_kernel
    from gait.params import GaitParams, NumericalSimParams, RobotParams
    from gait.twomass import TwoMassSim
    from walker_config import load_yaml
    import_s = time.perf_counter() - t0

    robot = load_yaml(RobotParams, PARAMS / "numerical_robot.yaml")
    gait = load_yaml(GaitParams, PARAMS / "numerical_gait.yaml")
    sim = load_yaml(NumericalSimParams, PARAMS / "numerical_sim.yaml")
    targets = np.round(np.arange(0.10, 0.5001, 0.02), 3)
    t0 = time.perf_counter()
    TwoMassSim(robot, gait, sim, targets[:1], method).step()
    first = time.perf_counter() - t0
    jit = _jit_source(twomass_kernel.simulate)
    _log(f"first run (kernel {jit}): {first:.2f} s; sweeping {len(targets)} targets x {duration:g} s")

    t0 = time.perf_counter()
    results = TwoMassSim(robot, gait, sim, targets, method).run(duration)
    wall = time.perf_counter() - t0
    n_steps = int(round(duration / sim.dt_s))
    return {"benchmark": "tracking_sweep", "method": method, "targets": len(targets), "sim_s_each": duration,
            "dt_s": sim.dt_s, "wall_s": round(wall, 3),
            "us_per_euler_step_all_walkers": round(wall / n_steps * 1e6, 1),
            "walker_sim_s_per_wall_s": round(len(targets) * duration / wall, 2),
            "falls": int(sum(r.fell for r in results)), "python": platform.python_version(),
            "import_s": round(import_s, 3), "first_run_s": round(first, 3), "jit": jit,
            "numba": _version("numba")}


def _version(dist: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def baseline(tree: Path, method: str, duration: float) -> dict:
    """``tree``'s own bench_tracking_sweep.py --json, run on ``tree``'s code."""
    script = tree / "bench" / "bench_tracking_sweep.py"
    if not script.is_file():
        raise SystemExit(f"--baseline: no {script}")
    env = {**os.environ, "PYTHONPATH": str(tree)}
    _log(f"baseline: {script} (PYTHONPATH={tree})")
    argv = [sys.executable, str(script), "--json", "--method", method, "--duration", str(duration)]
    proc = subprocess.run(argv, cwd=tree, env=env, stdout=subprocess.PIPE, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"--baseline: {script} exited {proc.returncode}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    commit = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, check=False).stdout.strip()
    return {"dir": str(tree), "commit": commit or None, **out}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="condition_2")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--json", action="store_true", help="print only the JSON (progress to stderr)")
    ap.add_argument("--cold-jit", action="store_true",
                    help="compile the kernel afresh (an empty NUMBA_CACHE_DIR) to time the JIT compile")
    ap.add_argument("--baseline", type=Path, metavar="DIR",
                    help="also run DIR's own bench (an older checkout) and report the speed-up")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        if args.cold_jit:
            os.environ["NUMBA_CACHE_DIR"] = cache  # read when numba is imported: before the sweep's imports
        out = sweep(args.method, args.duration)
    if args.baseline is not None:
        base = baseline(args.baseline.resolve(), args.method, args.duration)
        out["baseline"] = base
        out["speedup"] = round(base["wall_s"] / out["wall_s"], 1)
        if base["falls"] != out["falls"]:
            _log(f"WARNING: {out['falls']} falls here, {base['falls']} in the baseline")
    if args.json:
        print(json.dumps(out))
        return
    for k, v in out.items():
        if k not in ("baseline", "speedup"):
            print(f"{k:32s} {v}")
    if "baseline" in out:
        b = out["baseline"]
        print(f"{'baseline':32s} {b['dir']} ({b['commit']}): wall_s {b['wall_s']}, falls {b['falls']}")
        print(f"{'speed-up (baseline / this)':32s} {out['speedup']}x")


if __name__ == "__main__":
    main()
