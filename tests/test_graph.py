"""The five nodes as separate processes (`walker graph`), driven by a scripted fake bridge that plays the
joint states of one walking step: the phase sequence, the plans and the command stream come back."""

import math
import os
import signal
import subprocess
import sys

import pytest
from conftest import stop_process
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from gait.params import RobotParams
from gait.phase import Event
from msgs_py.joints import JointSample, decode_joint_command, encode_joint_state
from msgs_py.records import WalkerPhase, WalkerPlan, decode
from msgs_py.topics import (
    COMMAND_SOURCES,
    CONTROL_QOS,
    JOINT_COMMANDS,
    JOINT_STATES,
    OBSERVER_QOS,
    PHASE,
    PLAN,
    PLAN_QOS,
)
from trials.graph import NODES

L0 = RobotParams().l0_m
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
    got = {"phase": [], "plan": [], "cmd": []}
    # deep queues: a probe that a loaded machine runs late still sees every message
    probe.create_subscription(Float64MultiArray, PHASE,
                              lambda m: got["phase"].append(decode(WalkerPhase, m, PHASE)), OBSERVER_QOS)
    probe.create_subscription(Float64MultiArray, PLAN,
                              lambda m: got["plan"].append(decode(WalkerPlan, m, PLAN)), PLAN_QOS)
    probe.create_subscription(JointState, JOINT_COMMANDS,
                              lambda m: got["cmd"].append(decode_joint_command(m)), OBSERVER_QOS)
    pub = probe.create_publisher(JointState, JOINT_STATES, CONTROL_QOS)

    def spin_for(seconds, cond=lambda: False):
        return ros.spin_until(cond, timeout=seconds)

    try:
        ready = spin_for(60.0, lambda: set(NODES) <= set(probe.get_node_names())
                         and probe.count_publishers(JOINT_COMMANDS) >= 2 and pub.get_subscription_count())
        assert ready, f"graph did not come up: {probe.get_node_names()}"
        yield proc, pub, got, spin_for
    finally:
        stop_process(proc, timeout=30)


def test_a_step_through_the_multiprocess_graph(graph):
    proc, pub, got, spin_for = graph
    samples = step_samples()

    def answered(sample) -> bool:
        stamp = (sample.stamp_sec, sample.stamp_nanosec)
        sources = {c.source for c in got["cmd"] if (c.stamp_sec, c.stamp_nanosec) == stamp}
        return sources >= set(COMMAND_SOURCES)

    for k, sample in enumerate(samples):  # paced as the sim's lockstep: the next sample once both answered
        pub.publish(encode_joint_state(sample))
        assert spin_for(20.0, lambda sample=sample: answered(sample)), (
            f"sample {k} of {len(samples)}: no command from both of {COMMAND_SOURCES}")
    assert spin_for(20.0, lambda: len(got["plan"]) >= 2), "no touchdown plan"
    events = [Event(p.event) for p in got["phase"] if p.event]
    assert events == [Event.LIFT_OFF, Event.MIDSTANCE, Event.MOTION_FIX, Event.TOUCHDOWN]
    assert [p.step_index for p in got["plan"]][:2] == [0, 1]  # start-up plan, then the touchdown plan
    stamps = {(s.stamp_sec, s.stamp_nanosec) for s in samples}
    assert got["cmd"] and all((c.stamp_sec, c.stamp_nanosec) in stamps for c in got["cmd"])
    kick = [c for c in got["cmd"] if c.source == "kick_controller"]
    swing = [c for c in got["cmd"] if c.source == "swing_generator" and set(c.position) == {"right_leg"}
             and set(c.effort) == {"left_hip", "right_hip"}]
    assert kick and all(c.position.get("left_leg") == 0.0 for c in kick[:5]), "no stance hold from the kick"
    assert swing, "no swing-leg command in single support"
    assert proc.poll() is None


def test_the_graph_stops_when_a_node_dies(graph):
    proc, pub, got, spin_for = graph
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
