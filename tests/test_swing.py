"""Swing-leg targets on the constraint (10): the commanded joints put the swing mass where (10) says."""

import numpy as np
import pytest

from gait.kinematics import forward, stance_leg_from_pendulum
from gait.params import GaitParams, RobotParams
from gait.planner import StepPlanner
from gait.swing import swing_target

# The Table IV model (swing mass at the foot); the Table V robot (swing mass = leg CoM) is the last test.
ROBOT = RobotParams(m_p_kg=10.0, m_a_kg=1.0, l0_m=0.5, leg_min_m=0.3, leg_max_m=0.6, leg_com_at_l0_m=0.25,
                    swing_mass_at_foot=True)
GAIT = GaitParams(la_ii_m=0.0, ha_ii_m=0.09, ha_iii_m=0.0122, la_iv_m=0.30)
PLAN = StepPlanner(ROBOT, GAIT).plan(np.array([-0.15, 0.47]), np.array([-0.30, 0.0]), 0.3)


@pytest.mark.parametrize("lean", [0.02, 0.1, 0.2])
def test_forward_kinematics_of_the_targets_meets_the_constraint(lean):
    C, B = PLAN.C[1], PLAN.B[1]  # swing phase II
    p_p = 0.48 * np.array([np.sin(lean), np.cos(lean)])
    t = swing_target(ROBOT, C, B, p_p, np.array([0.3, -0.02]))
    assert not t.clamped
    phi, l_stance = stance_leg_from_pendulum(ROBOT, p_p)
    pose = forward(ROBOT, 0.0, 1.0, 0.0, phi, l_stance, t.hip_rad, t.length_m)
    assert np.allclose(pose.p_p, p_p, atol=1e-9)
    assert np.allclose(pose.p_a, C @ p_p + B, atol=1e-9)


def test_rates_match_the_motion_at_constant_leg_length():
    C, B = PLAN.C[1], PLAN.B[1]
    omega, dt = 0.6, 1e-6
    p_of = lambda th: 0.48 * np.array([np.sin(th), np.cos(th)])  # noqa: E731
    th = 0.1
    dp = 0.48 * omega * np.array([np.cos(th), -np.sin(th)])
    t0 = swing_target(ROBOT, C, B, p_of(th), dp)
    t1 = swing_target(ROBOT, C, B, p_of(th + omega * dt), dp)
    assert t0.hip_rate_radps == pytest.approx((t1.hip_rad - t0.hip_rad) / dt, rel=1e-4)
    assert t0.length_rate_mps == pytest.approx((t1.length_m - t0.length_m) / dt, rel=1e-4, abs=1e-6)


def test_unreachable_targets_are_clamped():
    C, B = np.eye(2) * 3.0, np.zeros(2)  # asks for the swing mass 1.35 m away
    t = swing_target(ROBOT, C, B, np.array([0.0, 0.45]), np.zeros(2), side="left")
    assert t.clamped and ROBOT.leg_min_m <= t.length_m <= ROBOT.leg_max_m and t.length_rate_mps == 0.0


def test_table_v_robot_reaches_its_foot_events():
    """The pitfall of issue 4: events iii/iv as printed ask the leg CoM to touch the ground. Mapped to the
    foot (gait.planner.robot_events, errata E13), the targets are reachable and put the foot on the floor
    a stride ahead at iv."""
    robot, gait = RobotParams(), GaitParams()
    planner = StepPlanner(robot, gait)
    plan = planner.plan(np.array([-0.15, 0.46]), np.array([-0.30, 0.0]), 0.3)
    p_iv = planner.events(0.3).pp_iv
    t = swing_target(robot, plan.C[2], plan.B[2], p_iv, np.zeros(2))
    assert not t.clamped
    phi, l_stance = stance_leg_from_pendulum(robot, p_iv)
    pose = forward(robot, 0.0, 1.0, 0.0, phi, l_stance, t.hip_rad, t.length_m)
    assert np.allclose(pose.swing_foot_rel, [gait.la_iv_m, 0.0], atol=1e-9)
