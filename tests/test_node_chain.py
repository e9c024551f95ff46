"""phase_detector + energy_planner in one process, fed a synthetic step of /walker/state samples:
the phase sequence DS -> SS I -> II -> III -> DS, and a plan for the next step at touchdown."""

import math

import pytest
from rclpy.time import Time

from gait.phase import Event, Phase
from msgs_py.records import WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import CONTROL_QOS, PHASE, PLAN, PLAN_QOS, STATE
from msgs_py.typed import from_msg, message_class, to_msg
from nodes.energy_planner import EnergyPlanner
from nodes.phase_detector import PhaseDetector

L = 0.47


def synthetic_step():
    """States of one step at 100 Hz: DS behind the front foot, SS over it, then the next touchdown."""
    out = []
    for k, lean in enumerate(x / 100 for x in range(-30, 31)):
        both_down = lean < -0.25 or lean >= 0.30
        stance_left = lean < 0.30  # the right foot lands at the end and becomes the stance foot
        if lean >= 0.30:
            lean -= 0.60  # seen from the new stance foot
        t = 10.0 + 0.01 * k
        out.append(WalkerState(stamp_sec=int(t), stamp_nanosec=round((t % 1) * 1e9), stance_left=stance_left,
                               x_p_m=L * math.sin(lean), z_p_m=L * math.cos(lean), dx_p_mps=0.3,
                               stance_foot_x_m=1.0, rear_foot_x_m=0.7, contact_left=True,
                               contact_right=both_down))
    return out


@pytest.fixture
def graph(ros):
    ros.add(PhaseDetector(context=ros.context), EnergyPlanner(context=ros.context))
    phases, plans = [], []
    ros.node.create_subscription(message_class(WalkerPhase), PHASE,
                                 lambda m: phases.append(from_msg(WalkerPhase, m, PHASE)), CONTROL_QOS)
    ros.node.create_subscription(message_class(WalkerPlan), PLAN,
                                 lambda m: plans.append(from_msg(WalkerPlan, m, PLAN)), PLAN_QOS)
    pub = ros.node.create_publisher(message_class(WalkerState), STATE, CONTROL_QOS)
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 2 and ros.node.count_publishers(PHASE))
    return pub, phases, plans, ros.spin_until


def test_phase_sequence_and_plan_at_touchdown(graph):
    pub, phases, plans, spin_until = graph
    for state in synthetic_step():
        n = len(phases)
        pub.publish(to_msg(state))
        assert spin_until(lambda n=n: len(phases) > n)  # one phase message per state, in order
    events = [(Phase(p.phase), Event(p.event)) for p in phases if p.event]
    assert events == [(Phase.SS_I, Event.LIFT_OFF), (Phase.SS_II, Event.MIDSTANCE),
                      (Phase.SS_III, Event.MOTION_FIX), (Phase.DS, Event.TOUCHDOWN)]
    assert phases[-1].step_index == 1
    assert spin_until(lambda: len(plans) == 2)
    assert plans[0].step_index == 0 and plans[0].stance_left  # planned at start-up, standing in DS
    touchdown = next(p for p in phases if p.event == Event.TOUCHDOWN)
    assert (plans[1].stamp_sec, plans[1].stamp_nanosec) == (touchdown.stamp_sec, touchdown.stamp_nanosec)
    assert plans[1].step_index == 1 and not plans[1].stance_left


def test_the_chain_takes_sim_time_from_its_samples_not_from_clock(ros):
    """With ``use_sim_time`` every node of the per-sample chain reads the stamp of the newest sample it
    handled as its time, without a ``/clock`` subscription of its own (one delivery per sample fewer in
    each process: bench/RESULTS.md, issue 21): a ``/clock`` of another time changes none of them."""
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from msgs_py.joints import JointSample, encode_joint_state
    from msgs_py.topics import CLOCK, JOINT_STATES, TOPIC_QOS
    from nodes.kick_controller import KickController
    from nodes.state_estimator import StateEstimatorNode
    from nodes.swing_generator import SwingGenerator

    sim_time = [Parameter("use_sim_time", value=True)]
    estimator, *chain = nodes = ros.add(*(cls(context=ros.context, parameter_overrides=sim_time) for cls in (
        StateEstimatorNode, PhaseDetector, EnergyPlanner, KickController, SwingGenerator)))
    for node in nodes:
        assert not [s for s in node.subscriptions if s.topic_name == CLOCK], node.get_name()
    clock = ros.node.create_publisher(Clock, CLOCK, TOPIC_QOS[CLOCK])
    js = ros.node.create_publisher(JointState, JOINT_STATES, CONTROL_QOS)
    states = ros.node.create_publisher(message_class(WalkerState), STATE, CONTROL_QOS)
    assert ros.spin_until(lambda: js.get_subscription_count() and states.get_subscription_count() >= 4)
    for state in synthetic_step()[:3]:
        clock.publish(Clock(clock=Time(seconds=99).to_msg()))  # another time: not theirs
        states.publish(to_msg(state))
        assert ros.spin_until(lambda t=state.stamp_ns: all(_now_ns(n) == t for n in chain))
    standing = {"boom_x": 1.0, "boom_z": 0.45, "boom_pitch": 0.0, "left_hip": 0.2, "right_hip": -0.2,
                "left_leg": 0.0, "right_leg": 0.0, "left_spring": 0.0, "right_spring": 0.01}
    js.publish(encode_joint_state(JointSample(7, 123, standing, dict.fromkeys(standing, 0.0))))
    assert ros.spin_until(lambda: _now_ns(estimator) == 7_000_000_123)


def _now_ns(node) -> int:
    return node.get_clock().now().nanoseconds
