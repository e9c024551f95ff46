"""state_estimator in-process: one stamped /walker/state per /joint_states sample; bad samples counted."""

import pytest
from sensor_msgs.msg import JointState

from gait.contact import leg_force
from gait.params import EstimatorParams, RobotParams
from msgs_py.joints import JointSample, encode_joint_state
from msgs_py.records import WalkerState
from msgs_py.topics import CONTROL_QOS, JOINT_STATES, STATE
from msgs_py.typed import from_msg, message_class
from nodes.state_estimator import StateEstimatorNode

POS = {"boom_x": 1.0, "boom_z": 0.45, "boom_pitch": 0.0, "left_hip": 0.2, "right_hip": -0.2, "left_leg": 0.0,
       "right_leg": 0.0, "left_spring": 0.0, "right_spring": 0.01}


@pytest.fixture
def graph(ros):
    node = ros.add(StateEstimatorNode(context=ros.context))
    states = []
    ros.node.create_subscription(message_class(WalkerState), STATE,
                                 lambda m: states.append(from_msg(WalkerState, m, STATE)), CONTROL_QOS)
    pub = ros.node.create_publisher(JointState, JOINT_STATES, CONTROL_QOS)
    assert ros.spin_until(lambda: pub.get_subscription_count() and node.count_subscribers(STATE))
    return node, pub, states, ros.spin_until


def test_state_per_sample_with_its_stamp(graph):
    node, pub, states, spin_until = graph
    pub.publish(encode_joint_state(JointSample(7, 123, POS, {k: 0.0 for k in POS})))
    assert spin_until(lambda: states)
    s = states[-1]
    assert (s.stamp_sec, s.stamp_nanosec, s.stance_left) == (7, 123, False)
    assert s.z_p_m > 0.3 and s.contact_right and not s.contact_left


def test_state_carries_the_ground_reaction_forces_and_the_hip_height(graph):
    node, pub, states, spin_until = graph
    effort = {**dict.fromkeys(POS, 0.0), "left_hip": 2.0, "right_hip": -4.0}
    pub.publish(encode_joint_state(JointSample(8, 0, POS, {k: 0.0 for k in POS}, effort)))
    assert spin_until(lambda: states)
    s = states[-1]
    fx, fz = leg_force(RobotParams(), -0.2, 0.475, 0.01, 0.0, -4.0, EstimatorParams().unsprung_mass_kg)
    assert (s.grf_stance_x_n, s.grf_stance_z_n) == pytest.approx((fx, fz))
    assert fz > 95.0 and fx > 0.0  # the stance foot is behind the hip: the floor pushes it forward
    assert (s.grf_rear_x_n, s.grf_rear_z_n) == (0.0, 0.0)  # in the air
    assert s.hip_z_m == 0.45


def test_bad_samples_are_rejected_and_counted(graph):
    node, pub, states, spin_until = graph
    bad = dict(POS, left_hip=float("nan"))
    pub.publish(encode_joint_state(JointSample(1, 0, bad, {})))
    assert spin_until(lambda: node.rejected[JOINT_STATES] == 1)  # depth 1: one message at a time
    missing = {k: v for k, v in POS.items() if k != "right_leg"}
    pub.publish(encode_joint_state(JointSample(2, 0, missing, {})))
    assert spin_until(lambda: node.rejected[JOINT_STATES] == 2)
    pub.publish(encode_joint_state(JointSample(3, 0, POS, {})))  # a good one: the stream goes on
    assert spin_until(lambda: states)
    assert node.published == 1 and [(s.stamp_sec, s.stamp_nanosec) for s in states] == [(3, 0)]
