"""Real-time options: applied at start-up, each refusal one named warning, the node runs on."""

import gc
import os
import subprocess
import sys
import time

import pytest
from conftest import run_python_json, stop_process

from walker_config import ParamError, from_mapping
from walker_ros.realtime import RealtimeParams, apply_realtime


def test_refusals_are_named_and_harmless():
    warnings = []
    applied = apply_realtime(RealtimeParams(cpu_affinity="4095"), warnings.append)
    assert applied == [] and len(warnings) == 1 and "cpu_affinity '4095' refused" in warnings[0]


@pytest.mark.slow  # a fresh interpreter / a node process
def test_affinity_reaches_threads_started_before_it():
    """The DDS threads exist before the options are applied: every thread of the process is pinned."""
    code = """
import json, os, threading
from walker_ros.realtime import RealtimeParams, apply_realtime
stop = threading.Event()
worker = threading.Thread(target=stop.wait)
worker.start()
cpu = min(os.sched_getaffinity(0))
applied = apply_realtime(RealtimeParams(cpu_affinity=str(cpu)), print)
masks = sorted({tuple(os.sched_getaffinity(int(t))) for t in os.listdir('/proc/self/task')})
stop.set()
worker.join()
print(json.dumps({"applied": applied, "masks": masks, "cpu": cpu}))
"""
    got = run_python_json(code)
    assert got["applied"] == [f"cpu_affinity={got['cpu']}"] and got["masks"] == [[got["cpu"]]], got


@pytest.mark.slow  # a fresh interpreter / a node process
def test_niceness_reaches_every_thread():
    """The recorder's niceness: Linux keeps one per thread, and the DDS threads run before it is set."""
    code = """
import json, os, threading
from walker_ros.realtime import set_niceness
stop = threading.Event()
worker = threading.Thread(target=stop.wait)
worker.start()
before = os.getpriority(os.PRIO_PROCESS, 0)
set_niceness(before + 3)
nices = sorted({os.getpriority(os.PRIO_PROCESS, int(t)) for t in os.listdir('/proc/self/task')})
stop.set()
worker.join()
print(json.dumps({"before": before, "nices": nices}))
"""
    got = run_python_json(code)
    assert got["nices"] == [got["before"] + 3], got


@pytest.mark.slow  # a fresh interpreter / a node process
def test_sched_idle_reaches_every_thread():
    """The recorder's SCHED_IDLE: Linux keeps a policy per thread, and the DDS threads run before it is
    set; a thread made later inherits it."""
    code = """
import json, os, threading
from walker_ros.realtime import set_sched_idle
stop = threading.Event()
worker = threading.Thread(target=stop.wait)
worker.start()
before = os.sched_getscheduler(0)
set_sched_idle()
policies = sorted({os.sched_getscheduler(int(t)) for t in os.listdir('/proc/self/task')})
later = threading.Thread(target=lambda: policies.append(os.sched_getscheduler(0)))
later.start()
later.join()
stop.set()
worker.join()
print(json.dumps({"before": before, "policies": policies}))
"""
    got = run_python_json(code)
    assert got["before"] != os.SCHED_IDLE and got["policies"] == [os.SCHED_IDLE] * 2, got


def test_gc_freeze():
    before = gc.get_freeze_count()
    try:
        assert apply_realtime(RealtimeParams(gc_freeze=True), pytest.fail) == ["gc_freeze"]
        assert gc.get_freeze_count() >= before
    finally:
        gc.unfreeze()


def test_bad_affinity_is_a_parameter_error():
    with pytest.raises(ParamError, match="cpu_affinity: expected comma-separated CPU ids"):
        from_mapping(RealtimeParams, {"cpu_affinity": "a,b"})
    with pytest.raises(ParamError, match="rt_priority: must be <= 99"):
        from_mapping(RealtimeParams, {"rt_priority": 120})


@pytest.mark.slow  # a fresh interpreter / a node process
def test_a_node_starts_with_realtime_options(repo_root):
    """SCHED_FIFO takes effect where allowed (root here) or is refused with a warning; either way the node
    is up and says which."""
    cmd = [sys.executable, "-m", "nodes.kick_controller", "--ros-args", "-p", "rt_priority:=5",
           "-p", "cpu_affinity:=4095", "-p", "gc_freeze:=true"]
    proc = subprocess.Popen(cmd, cwd=repo_root, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not any("real-time options" in ln for ln in lines):
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
        text = "".join(lines)
        assert "cpu_affinity '4095' refused" in text
        assert "SCHED_FIFO 5" in text or "rt_priority 5 refused" in text
        assert "gc_freeze" in text
    finally:
        stop_process(proc)
