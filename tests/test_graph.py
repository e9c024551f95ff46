"""The five nodes as separate processes (`walker graph`), driven by a scripted fake bridge that plays the
joint states of one walking step: the phase sequence, the plans and the command stream come back."""

import math
import os
import signal
import subprocess
import sys

import pytest
from conftest import stop_process
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from gait.params import RobotParams
from gait.phase import Event
from msgs_py.joints import JointSample, decode_joint_command, encode_joint_state
from msgs_py.records import WalkerPhase, WalkerPlan
from msgs_py.topics import (
    CONTROL_QOS,
    DIAGNOSTICS,
    DIAGNOSTICS_QOS,
    JOINT_COMMANDS,
    JOINT_STATES,
    PHASE,
    PLAN,
    PLAN_QOS,
)
from msgs_py.typed import from_msg, message_class
from trials.graph import NODES

L0 = RobotParams().l0_m
DEEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
SPRING = 0.01  # a loaded leg's compression, m


def step_samples(rate_hz=50.0):
    """One step over the left foot at x = 1: double support, single support, the right foot lands ahead."""
    out = []
    leans = [x / 100 for x in range(-30, 33, 2)]
    for k, lean in enumerate(leans):
        l_st = L0 - SPRING
        right_down = lean < -0.26 or lean >= 0.28
        swing_phi = -0.35 + 0.70 * k / (len(leans) - 1)
        pos = {"boom_x": 1.0 + l_st * math.sin(lean), "boom_z": l_st * math.cos(lean), "boom_pitch": 0.0,
               "left_hip": -lean, "left_leg": 0.0, "left_spring": SPRING,
               "right_hip": swing_phi, "right_leg": 0.0 if right_down else -0.06,
               "right_spring": SPRING if right_down else 0.0}
        vel = {"boom_x": 0.3, "boom_z": 0.0}
        t = 20.0 + k / rate_hz
        out.append(JointSample(int(t), round((t % 1) * 1e9), pos, vel))
    return out


@pytest.fixture
def graph(repo_root, ros):
    proc = subprocess.Popen([sys.executable, "-m", "trials.cli", "graph"], cwd=repo_root,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    probe = ros.node
    got = {"phase": [], "plan": [], "cmd": [], "diag": {}}
    probe.create_subscription(message_class(WalkerPhase), PHASE,
                              lambda m: got["phase"].append(from_msg(WalkerPhase, m, PHASE)), DEEP)
    probe.create_subscription(message_class(WalkerPlan), PLAN,
                              lambda m: got["plan"].append(from_msg(WalkerPlan, m, PLAN)), PLAN_QOS)
    probe.create_subscription(JointState, JOINT_COMMANDS,  # two publishers at once: deep, none overwritten
                              lambda m: got["cmd"].append(decode_joint_command(m)), DEEP)
    probe.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: got["diag"].update(
        {s.name: {kv.key: kv.value for kv in s.values} for s in m.status}), DIAGNOSTICS_QOS)
    pub = probe.create_publisher(JointState, JOINT_STATES, CONTROL_QOS)

    try:
        ready = ros.spin_until(lambda: set(NODES) <= set(probe.get_node_names())
                               and probe.count_publishers(JOINT_COMMANDS) >= 2
                               and pub.get_subscription_count(), timeout=60.0)
        assert ready, f"graph did not come up: {probe.get_node_names()}"
        yield proc, pub, got, ros
    finally:
        stop_process(proc, timeout=30)


@pytest.mark.slow  # walker graph: six processes
def test_a_step_through_the_multiprocess_graph(graph):
    """Each sample goes in once the graph has answered the one before (best effort, depth 1: none is
    overwritten unseen): its phase record and, once the start-up plan is in, the kick's command."""
    proc, pub, got, ros = graph
    samples = step_samples()

    def stamps(records):
        return {(r.stamp_sec, r.stamp_nanosec) for r in records}

    def answered(stamp, kick: bool) -> bool:
        return stamp in stamps(got["phase"]) and (not kick or stamp in stamps(
            c for c in got["cmd"] if c.source == "kick_controller"))

    for k, s in enumerate(samples):
        pub.publish(encode_joint_state(s))
        stamp = (s.stamp_sec, s.stamp_nanosec)
        assert ros.spin_until(lambda stamp=stamp, k=k: answered(stamp, kick=k > 0), timeout=20.0), \
            f"sample {k}: no answer from the graph"
        if k == 0:  # the start-up plan, planned from this sample, has reached the kick controller
            assert ros.spin_until(lambda: got["diag"].get("/kick_controller", {}).get("have plan") == "True",
                                  timeout=20.0), got["diag"]
    assert ros.spin_until(lambda: len(got["plan"]) >= 2, timeout=10.0), "no touchdown plan"
    events = [Event(p.event) for p in got["phase"] if p.event]
    assert events == [Event.LIFT_OFF, Event.MIDSTANCE, Event.MOTION_FIX, Event.TOUCHDOWN]
    assert [p.step_index for p in got["plan"]][:2] == [0, 1]  # start-up plan, then the touchdown plan
    sent = stamps(samples)
    assert got["cmd"] and all((c.stamp_sec, c.stamp_nanosec) in sent for c in got["cmd"])
    kick = [c for c in got["cmd"] if c.source == "kick_controller"]
    swing = [c for c in got["cmd"] if c.source == "swing_generator" and set(c.position) == {"right_leg"}
             and set(c.effort) == {"left_hip", "right_hip"}]
    assert kick and all(c.position.get("left_leg") == 0.0 for c in kick[:5]), "no stance hold from the kick"
    assert swing, "no swing-leg command in single support"
    assert proc.poll() is None


@pytest.mark.slow  # walker graph: six processes
def test_the_graph_stops_when_a_node_dies(graph):
    proc, pub, got, ros = graph
    children = [int(p) for p in subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True,
                                               text=True).stdout.split()]
    assert len(children) == len(NODES)
    os.kill(children[0], signal.SIGKILL)
    assert proc.wait(timeout=30) == 1
    for pid in children:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_walker_graph_passes_ros_args_to_the_nodes(monkeypatch):
    import trials.graph
    from trials.cli import main

    seen = {}

    def fake_run(files, extra):
        seen.update(files=files, extra=extra)
        return 0

    monkeypatch.setattr(trials.graph, "run_separate", fake_run)
    assert main(["graph", "--ros-args", "-p", "rt_priority:=20", "-p", "use_sim_time:=true"]) == 0
    assert seen["extra"] == ["-p", "rt_priority:=20", "-p", "use_sim_time:=true"]
    assert [f.name for f in seen["files"]] == ["robot.yaml", "gait.yaml", "swing.yaml"]
