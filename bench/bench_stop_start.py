"""Stops and starts through the multi-process graph (issue 7's acceptance): ``walker trial --stop-at T`` at
several stop times, and ``walker trial --start standing``, each a separate trial of the MuJoCo robot.

    python bench/bench_stop_start.py [--stops 5.0,5.3,...] [--starts 3] [--speed 0.3] [--json]

For a stop it prints the stride foot-placement estimation planned, the touchdowns from the request to
standing, the torso speed at the end (``final_speed``, 5 s after the request) and when the torso last
moved faster than 0.02 m/s; for a start, the midstance speed of each step from standing and the first
step within 0.03 m/s of the target. Measured figures, no pass/fail: the tests check the behaviour.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from gait.steps import REST_SPEED_MPS

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_STOPS = "5.0,5.3,5.6,5.9,6.2,6.5,6.8,7.1,7.4,7.7"
AFTER_STOP_S = 5.0


def trial(args: list[str]) -> dict:
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    with tempfile.TemporaryDirectory() as out:
        run = subprocess.run([sys.executable, "-m", "trials.cli", "trial", "--json", "--no-record", "--out",
                              str(Path(out) / "t"), *args], cwd=ROOT, env=env, capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"walker trial {' '.join(args)} failed ({run.returncode}):\n{run.stderr[-2000:]}")
    return json.loads(run.stdout)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stops", default=DEFAULT_STOPS, help=f"stop times, s (default: {DEFAULT_STOPS})")
    ap.add_argument("--starts", type=int, default=3, help="trials from standing (default: 3)")
    ap.add_argument("--speed", type=float, default=0.3, help="target speed, m/s (default: 0.3)")
    ap.add_argument("--json", action="store_true", help="print only the JSON result on stdout")
    a = ap.parse_args()
    say = (lambda *x: print(*x, file=sys.stderr)) if a.json else print
    stops, starts = [], []
    for t in [float(x) for x in a.stops.split(",") if x]:
        d = trial(["--speed", str(a.speed), "--stop-at", str(t), "--duration", str(t + AFTER_STOP_S)])
        row = {"stop_at": t, "fell": d["fell"], "stopped": d["stopped"], "final_speed": d["final_speed"],
               **d["stop"]}
        stops.append(row)
        say(f"stop at {t:5.2f} s: stride {row['stride_m']} m, {row['touchdowns']} touchdowns, standing "
            f"after {row['standing_after_s']} s, at rest (< {REST_SPEED_MPS} m/s) after "
            f"{row['at_rest_after_s']} s, "
            f"final speed {row['final_speed']:+.4f} m/s, fell {row['fell']}, stopped {row['stopped']}")
    for i in range(a.starts):
        d = trial(["--speed", str(a.speed), "--start", "standing", "--duration", str(6.0 + i)])
        speeds = [s["midstance_speed"] for s in d["steps"]]
        near = next((k for k, v in enumerate(speeds) if v is not None and abs(v - a.speed) <= 0.03), None)
        starts.append({"duration": 6.0 + i, "fell": d["fell"], "midstance_speeds": speeds,
                       "first_step_within_0.03": near})
        say(f"start {i}: fell {d['fell']}, midstance speeds {[round(v, 3) for v in speeds if v]}, first step "
            f"within 0.03 m/s: {near}")
    n_ok = sum(r["stopped"] and not r["fell"] and abs(r["final_speed"]) < REST_SPEED_MPS
               and r["touchdowns"] <= 3 for r in stops)
    say(f"stops: {n_ok} of {len(stops)} standing, < {REST_SPEED_MPS} m/s, within 3 touchdowns")
    if a.json:
        print(json.dumps({"stops": stops, "starts": starts, "stops_ok": n_ok}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
