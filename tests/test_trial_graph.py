"""CI's walking check: a short lockstep trial of the MuJoCo robot through the multi-process graph."""

import json
import subprocess
import sys

from conftest import stop_process


def test_the_robot_walks_through_the_multiprocess_graph(repo_root):
    proc = subprocess.Popen([sys.executable, "-m", "trials.cli", "trial", "--robot", "sim", "--speed", "0.3",
                             "--duration", "3", "--json"], cwd=repo_root, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    try:
        out, _ = proc.communicate(timeout=400)
    finally:
        stop_process(proc, timeout=30)
    assert proc.returncode == 0
    report = json.loads(out)  # stdout holds only the JSON
    assert report["robot"] == "sim" and report["target_speed"] == 0.3 and report["fell"] is False
    assert report["sim_s"] >= 3.0 and report["mode"] == "separate lockstep"
    steps = [s for s in report["steps"] if s["midstance_speed"] is not None]
    assert len(steps) >= 3, report["steps"]
    assert all(0.2 < s["midstance_speed"] < 0.45 for s in steps)  # walking, near the target from the start
    assert all(abs(s["step_length"] - 0.3) < 0.03 for s in steps[1:])
    assert {"index", "t", "midstance_speed", "step_length", "period"} <= set(steps[0])
