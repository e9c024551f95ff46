"""kick_controller in-process: the kick (15) on the energy error (14) in DS, zero input in SS, live gains."""

import dataclasses

import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from gait.params import GaitParams, RobotParams
from gait.phase import Event, Phase
from gait.planner import StepPlanner
from msgs_py.joints import decode_joint_command
from msgs_py.records import EnergyStatus, WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import CONTROL_QOS, ENERGY, JOINT_COMMANDS, PHASE, PLAN, PLAN_QOS, STATE
from msgs_py.typed import from_msg, message_class, to_msg
from nodes.energy_planner import plan_record
from nodes.kick_controller import KickController


def make_plan(target_offset_j):
    plan = StepPlanner(RobotParams(), GaitParams()).plan(np.array([-0.15, 0.46]), np.array([-0.30, 0.0]), 0.3)
    return dataclasses.replace(plan_record(plan, step_index=2),
                               target_energy_j=plan.target_energy_j + target_offset_j)


@pytest.fixture
def graph(ros):
    node = ros.add(KickController(context=ros.context))
    cmds, energies = [], []
    ros.node.create_subscription(JointState, JOINT_COMMANDS, lambda m: cmds.append(decode_joint_command(m)),
                                 CONTROL_QOS)
    ros.node.create_subscription(message_class(EnergyStatus), ENERGY,
                                 lambda m: energies.append(from_msg(EnergyStatus, m, ENERGY)), CONTROL_QOS)
    pubs = {t: ros.node.create_publisher(message_class(cls), t, q)
            for t, cls, q in ((STATE, WalkerState, CONTROL_QOS), (PHASE, WalkerPhase, CONTROL_QOS),
                              (PLAN, WalkerPlan, PLAN_QOS))}
    assert ros.spin_until(lambda: all(p.get_subscription_count() for p in pubs.values()))
    return node, pubs, cmds, energies, ros.spin_until


def sample(pubs, t, phase=Phase.DS, event=Event.NONE, step_index=2):
    """A state and the phase computed from it (same stamp): the node acts on the pair."""
    st = state(t)
    pubs[STATE].publish(to_msg(st))
    pubs[PHASE].publish(to_msg(WalkerPhase(stamp_sec=st.stamp_sec, stamp_nanosec=st.stamp_nanosec,
                                           phase=int(phase), event=int(event), step_index=step_index)))


def state(t, stance_left=True):
    return WalkerState(stamp_sec=int(t), stamp_nanosec=round((t % 1) * 1e9), stance_left=stance_left,
                       x_p_m=-0.14, z_p_m=0.46, dx_p_mps=0.5, stance_spring_m=0.01)


def test_kick_pushes_the_rear_leg_by_the_energy_error(graph):
    node, pubs, cmds, energies, spin_until = graph
    pubs[PLAN].publish(to_msg(make_plan(target_offset_j=3.0)))
    assert spin_until(lambda: node.plan is not None)
    sample(pubs, 3.000, event=Event.TOUCHDOWN)  # the first sample only sets the clock (dt unknown)
    assert spin_until(lambda: node._last_t == 3.0 and node.step_index == 2)
    sample(pubs, 3.002)
    assert spin_until(lambda: cmds and cmds[-1].stamp_nanosec == 2_000_000 and energies
                      and energies[-1].stamp_nanosec == 2_000_000)
    e = energies[-1]
    assert e.energy_error_j == pytest.approx(e.target_energy_j - node.energy_now(state(3.002)))
    gains = node.law.gains
    assert e.kick_rate_mps == pytest.approx(np.clip(gains.kp * e.energy_error_j, -gains.rate_max_mps,
                                                    gains.rate_max_mps) if e.kick_displacement_m > 0 else 0.0)
    cmd = cmds[-1]
    # stance left: the right (rear) leg kicks, the left (front) leg's spring base holds at l_f = 0
    assert cmd.velocity == {"left_leg": 0.0, "right_leg": e.kick_rate_mps} and e.kick_rate_mps > 0
    assert cmd.position == {"left_leg": 0.0}
    assert (cmd.stamp_sec, cmd.stamp_nanosec, cmd.source) == (3, 2_000_000, "kick_controller")


def test_no_kick_in_the_double_support_of_the_start(graph):
    """Step 0 is launched by the start push (kick_from_step = 1)."""
    node, pubs, cmds, energies, spin_until = graph
    pubs[PLAN].publish(to_msg(make_plan(target_offset_j=5.0)))
    assert spin_until(lambda: node.plan is not None)
    sample(pubs, 3.000, step_index=0)
    assert spin_until(lambda: node._last_t == 3.0)
    sample(pubs, 3.002, step_index=0)
    assert spin_until(lambda: energies and cmds)
    assert energies[-1].energy_error_j > 1.0 and cmds[-1].velocity == {"left_leg": 0.0}


def test_zero_input_in_single_support(graph):
    node, pubs, cmds, energies, spin_until = graph
    pubs[PLAN].publish(to_msg(make_plan(target_offset_j=5.0)))  # large error: would kick hard in DS
    assert spin_until(lambda: node.plan is not None)
    sample(pubs, 4.0, Phase.SS_I, Event.LIFT_OFF)
    assert spin_until(lambda: node._last_t == 4.0 and node.phase == Phase.SS_I)
    sample(pubs, 4.002, Phase.SS_I)
    assert spin_until(lambda: cmds)
    assert cmds[-1].velocity == {"left_leg": 0.0}  # the stance leg holds
    assert cmds[-1].position == {"left_leg": 0.0}


def test_gains_change_live_and_bad_gains_are_refused(graph):
    node, *_ = graph
    assert node.set_parameters([Parameter("kp", value=0.8)])[0].successful
    assert node.law.gains.kp == 0.8
    res = node.set_parameters([Parameter("kp", value=-1.0)])[0]
    assert not res.successful and "kp" in res.reason and node.law.gains.kp == 0.8
