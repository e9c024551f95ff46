"""A node restarted mid-stream recovers: the kick controller, killed and started again while the state
stream runs, gets the current plan at once (transient-local) and answers the next samples."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import stop_process
from sensor_msgs.msg import JointState

from gait.params import GaitParams, RobotParams
from gait.planner import StepPlanner
from msgs_py.joints import decode_joint_command
from msgs_py.records import WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import CONTROL_QOS, JOINT_COMMANDS, PHASE, PLAN, PLAN_QOS, STATE
from msgs_py.typed import message_class, to_msg
from nodes.energy_planner import plan_record


def _plan_record():
    plan = StepPlanner(RobotParams(), GaitParams()).plan(np.array([-0.15, 0.46]), np.array([-0.3, 0.0]), 0.3)
    return plan_record(plan)


def _start(repo_root):
    return subprocess.Popen([sys.executable, "-m", "nodes.kick_controller"], cwd=repo_root,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.slow  # starts the node process twice
def test_kick_controller_restart_recovers(repo_root, ros):
    probe = ros.node
    # transient local: for late joiners
    plan_pub = probe.create_publisher(message_class(WalkerPlan), PLAN, PLAN_QOS)
    phase_pub = probe.create_publisher(message_class(WalkerPhase), PHASE, CONTROL_QOS)
    state_pub = probe.create_publisher(message_class(WalkerState), STATE, CONTROL_QOS)
    cmds = []
    probe.create_subscription(JointState, JOINT_COMMANDS, lambda m: cmds.append(decode_joint_command(m)),
                              CONTROL_QOS)
    plan_pub.publish(to_msg(_plan_record()))
    t = [100.0]

    def stream_until(cond, timeout=30.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            t[0] += 0.01
            sec, nsec = int(t[0]), round((t[0] % 1) * 1e9)
            phase_pub.publish(to_msg(WalkerPhase(stamp_sec=sec, stamp_nanosec=nsec, phase=0)))
            state_pub.publish(to_msg(WalkerState(stamp_sec=sec, stamp_nanosec=nsec, x_p_m=-0.14, z_p_m=0.46,
                                                 dx_p_mps=0.5)))
            ros.executor.spin_once(timeout_sec=0.01)
        return cond()

    def answered_after(t_s: float) -> int:
        """Commands for states stamped after ``t_s``: from a kick controller running then."""
        return sum(c.stamp_sec + c.stamp_nanosec * 1e-9 > t_s + 1e-6 for c in cmds)

    proc = _start(repo_root)
    try:
        assert stream_until(lambda: len(cmds) >= 5), "no commands from the first kick_controller"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        dead_at = t[0]  # every state after this one was streamed with the first process gone
        proc = _start(repo_root)  # the plan is not published again
        assert stream_until(lambda: answered_after(dead_at) >= 5), \
            "the restarted kick_controller did not resume"
    finally:
        stop_process(proc)
