"""Bench (issue 20 item 2, the motor and sensor faults): a motor falling silent, a motor error code, a
bus-off, the sensor board falling silent, and a motor's encoder reading NaN, inf or beyond its joint's
stop, each mid-walk, through the whole graph on the emulated robot (``walker trial --robot can-emulated
--emulate-fault ...``), ``--runs`` times each at different phases of the gait, recorded.

Per run it reads the trial's JSON (the bridge's last ``/diagnostics``) and its bag, and prints one row:
the abort's cause, how many control periods after the fault the first motor began damping, and each
motor (the emulated drives' own record: ``emulated damping from``), whether every emulated motor was
disabled at the end,
commands clamped, whether the bag reads with the steps before the fault, and whether the five controllers
were still reporting. Then the worst case of each fault. A benchmark of behaviour, not of speed.

    python bench/fault_matrix_can.py --runs 10 [--faults "motor silent" "position nan" ...] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from msgs_py.topics import CONTROLLERS  # noqa: E402

PERIOD_S = 0.001  # the emulated robot's control period (trials.trial: control_period_s:=0.001)
FAULTS = {  # kind -> the --emulate-fault text at time T
    "motor silent": "silent:left_hip@{t}",
    "motor error": "error:right_leg=0x20@{t}",
    "bus-off": "bus-off:can1=0.5@{t}",
    "sensors stale": "sensors-silent@{t}",  # the sensor board stops answering: a stale boom/spring stream
    # sensor faults: an ODrive's float32 estimates carry NaN and inf; an MIT reply clamps to its frame
    "position nan": "reads:left_leg=nan@{t}",
    "velocity inf": "reads-velocity:right_leg=inf@{t}",
    "position out of range": "reads:right_hip=1.5@{t}",  # beyond its stop, 1.2 rad (+- limit_margin)
}


def run(fault: str, t: float, out: Path, domain: int) -> dict:
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(domain)}
    proc = subprocess.run([sys.executable, "-m", "trials.cli", "trial", "--robot", "can-emulated", "--speed",
                           "0.3", "--duration", f"{t + 2.0:.3f}", "--emulate-fault", fault, "--json",
                           "--out", str(out)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    try:
        report = json.loads(proc.stdout)
    except json.JSONDecodeError:
        return {"fault": fault, "error": (proc.stderr or "no JSON")[-500:]}
    bridge = report["diagnostics"].get("/hardware_bridge", {})
    damping = {j: float(x) for j, x in
               re.findall(r"(\w+) ([0-9.]+) s", bridge.get("emulated damping from", ""))}
    applied = re.search(r"\(at ([0-9.]+) s\)", bridge.get("emulated faults", ""))
    from trials.report import summarize

    try:
        summary, _ = summarize(out / "bag")
        bag = {"readable": True, "steps": summary["step_count"],
               "steps_before_fault": sum(1 for s in summary["steps"] if s["t"] < t)}
    except Exception as err:  # noqa: BLE001 - the figure is whether it reads at all
        bag = {"readable": False, "error": str(err)[:200]}
    controllers = {n: report["diagnostics"].get(f"/{n}", {}).get("level") for n in CONTROLLERS}
    delays = ({j: round((at - float(applied.group(1))) / PERIOD_S) for j, at in damping.items()}
              if applied else {})
    return {"fault": fault, "exit": proc.returncode, "aborted": report.get("aborted"),
            "damped_after_periods": min(delays.values()) if delays else None,
            "damped_per_motor": delays,  # a motor on a bus that is off gets its frames once the bus is back
            "disabled_at_end": bridge.get("emulated motors enabled") == "none",
            "clamped": bridge.get("commands clamped", ""), "state": bridge.get("state"),
            "bag": bag, "controllers_reporting": all(v is not None for v in controllers.values())}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=10, help="runs per fault (default 10)")
    p.add_argument("--faults", nargs="+", choices=list(FAULTS), default=list(FAULTS),
                   help="which faults (default: all)")
    p.add_argument("--json", action="store_true", help="only the JSON on stdout")
    args = p.parse_args()
    rows: dict[str, list[dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k, kind in enumerate(args.faults):
            text = FAULTS[kind]
            for i in range(args.runs):
                t = 1.5 + 0.067 * i  # ten phases across one step (~0.67 s)
                row = run(text.format(t=f"{t:.3f}"), t, Path(tmp) / f"{k}_{i}", 90 + (i % 5))
                rows.setdefault(kind, []).append(row)
                print(f"[fault_matrix] {kind} at {t:.3f} s: {json.dumps(row)}", file=sys.stderr, flush=True)
    worst = {}
    for kind, rs in rows.items():
        delays = [r.get("damped_after_periods") for r in rs]
        worst[kind] = {"runs": len(rs), "aborted": sorted({(r.get("aborted") or "").split(" for ")[0]
                                                           for r in rs}),
                       "damped_after_periods_max": max((d for d in delays if d is not None), default=None),
                       "every_motor_damped_after_periods_max": max(
                           (max(r["damped_per_motor"].values()) for r in rs if r.get("damped_per_motor")),
                           default=None),
                       "undamped_runs": sum(d is None for d in delays),
                       "all_disabled_at_end": all(r.get("disabled_at_end") for r in rs),
                       "all_bags_readable": all(r.get("bag", {}).get("readable") for r in rs),
                       "controllers_reporting": all(r.get("controllers_reporting") for r in rs),
                       "clamped": sorted({r.get("clamped") for r in rs} - {""})}
    if args.json:
        json.dump({"runs": rows, "worst": worst}, sys.stdout, indent=1)
    else:
        for kind, w in worst.items():
            print(f"{kind:13s} {json.dumps(w)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
