"""CI's walking check: a short lockstep trial of the MuJoCo robot through the multi-process graph."""

import json
import subprocess
import sys

from conftest import stop_process


def trial(repo_root, duration_s):
    proc = subprocess.Popen([sys.executable, "-m", "trials.cli", "trial", "--robot", "sim", "--speed", "0.3",
                             "--duration", str(duration_s), "--json"], cwd=repo_root, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    try:
        out, _ = proc.communicate(timeout=400)
    finally:
        stop_process(proc, timeout=30)
    assert proc.returncode == 0
    return json.loads(out)  # stdout holds only the JSON


def test_the_robot_walks_through_the_multiprocess_graph(repo_root):
    report = trial(repo_root, 3)
    assert report["robot"] == "sim" and report["target_speed"] == 0.3 and report["fell"] is False
    assert report["sim_s"] >= 3.0 and report["mode"] == "separate lockstep"
    steps = [s for s in report["steps"] if s["midstance_speed"] is not None]
    assert len(steps) >= 3, report["steps"]
    assert all(0.2 < s["midstance_speed"] < 0.45 for s in steps)  # walking, near the target from the start
    assert all(abs(s["step_length"] - 0.3) < 0.03 for s in steps[1:])
    assert {"index", "t", "midstance_speed", "step_length", "period"} <= set(steps[0])
    assert report["unmatched_phase_samples"] == 0
    bridge = report["diagnostics"]["/sim_bridge"]
    assert bridge["lockstep timeouts"] == "0" and bridge["latency p99 periods"] == "1"


def test_lockstep_trials_through_the_graph_are_deterministic(repo_root):
    a, b = trial(repo_root, 1.2), trial(repo_root, 1.2)
    assert a["steps"] and a["steps"] == b["steps"]  # bit for bit, across six processes each
