"""swing_generator in-process: position+velocity targets for the swing hip and leg in SS, silence in DS."""


import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from gait.params import RobotParams
from gait.phase import Phase
from gait.swing import swing_target
from msgs_py.joints import decode_joint_command
from msgs_py.records import WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import CONTROL_QOS, JOINT_COMMANDS, PHASE, PLAN, PLAN_QOS, STATE
from msgs_py.typed import message_class, to_msg
from nodes.swing_generator import SwingGenerator

TABLE_IV = {"m_p_kg": 10.0, "m_a_kg": 1.0, "l0_m": 0.5, "leg_min_m": 0.3, "leg_max_m": 0.6,
            "leg_com_at_l0_m": 0.25, "swing_mass_at_foot": True}


@pytest.fixture
def graph(ros):
    node = ros.add(SwingGenerator(context=ros.context,
                                  parameter_overrides=[Parameter(k, value=v) for k, v in TABLE_IV.items()]))
    cmds = []
    ros.node.create_subscription(JointState, JOINT_COMMANDS, lambda m: cmds.append(decode_joint_command(m)),
                                 CONTROL_QOS)
    pubs = {t: ros.node.create_publisher(message_class(cls), t, q)
            for t, cls, q in ((STATE, WalkerState, CONTROL_QOS), (PHASE, WalkerPhase, CONTROL_QOS),
                              (PLAN, WalkerPlan, PLAN_QOS))}
    assert ros.spin_until(lambda: all(p.get_subscription_count() for p in pubs.values()))
    return node, pubs, cmds, ros.spin_until


PLAN_MSG = WalkerPlan(c2_xx=2.0, c2_xz=0.0, c2_zx=0.0, c2_zz=0.2, b2_x=0.0, b2_z=0.0)
STATE_MSG = WalkerState(stamp_sec=9, stamp_nanosec=5, stance_left=True, x_p_m=0.05, z_p_m=0.48, dx_p_mps=0.3)


def test_single_support_commands_the_swing_leg(graph):
    node, pubs, cmds, spin_until = graph
    pubs[PLAN].publish(to_msg(PLAN_MSG))
    assert spin_until(lambda: node.plan is not None)
    pubs[STATE].publish(to_msg(STATE_MSG))
    pubs[PHASE].publish(to_msg(WalkerPhase(stamp_sec=9, stamp_nanosec=5, phase=int(Phase.SS_II))))
    assert spin_until(lambda: cmds)
    assert node.phase == Phase.SS_II
    cmd = cmds[-1]
    assert set(cmd.position) == {"right_leg"} == set(cmd.velocity)
    assert set(cmd.effort) == {"left_hip", "right_hip"}
    assert (cmd.stamp_sec, cmd.stamp_nanosec, cmd.source) == (9, 5, "swing_generator")
    robot = node.config[RobotParams]
    C, B = (np.array(m) for m in PLAN_MSG.constraint(2))
    t = swing_target(robot, C, B, np.array([0.05, 0.48]), np.array([0.3, 0.0]))
    assert cmd.position["right_leg"] == pytest.approx(t.length_m - robot.l0_m)
    # STATE_MSG puts the swing mass at the stance foot (p_a = 0), far behind the target: the swing hip
    # drives it forward and the stance hip takes the opposite torque
    assert cmd.effort["right_hip"] > 0.0
    assert cmd.effort["left_hip"] == pytest.approx(-cmd.effort["right_hip"])


def test_double_support_hips_are_limp(graph):
    node, pubs, cmds, spin_until = graph
    pubs[PLAN].publish(to_msg(PLAN_MSG))
    assert spin_until(lambda: node.plan is not None)
    pubs[PHASE].publish(to_msg(WalkerPhase(stamp_sec=9, stamp_nanosec=5, phase=int(Phase.DS))))
    pubs[STATE].publish(to_msg(STATE_MSG))  # the other order: the pair still meets
    assert spin_until(lambda: cmds)
    assert node.phase == Phase.DS
    assert cmds[-1].effort == {"left_hip": 0.0, "right_hip": 0.0} and not cmds[-1].position
