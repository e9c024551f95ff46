"""The step planner shared by the simulator and the energy_planner node."""

import numpy as np
import pytest

from gait.energy import conserved_energy, spring_energy
from gait.params import GaitParams, RobotParams
from gait.planner import StepPlanner, liftoff_pose


@pytest.fixture
def planner():
    return StepPlanner(RobotParams(), GaitParams())


def test_plan_meets_the_events_and_the_rear_foot(planner):
    rel = np.array([-0.15, 0.46])  # just after touchdown, behind the new stance foot
    rear = np.array([-0.30, 0.0])
    plan = planner.plan(rel, rear, 0.3)
    ev = planner.events(0.3)
    p_lift = liftoff_pose(rel, ev.theta_iii)
    assert np.allclose(plan.C[0] @ p_lift + plan.B[0], rear)  # swing starts at the rear foot
    assert np.allclose(plan.C[0] @ ev.pp_ii + plan.B[0], ev.pa_ii)
    assert np.allclose(plan.C[2] @ ev.pp_iv + plan.B[2], ev.pa_iv)
    assert plan.theta_iii_rad == pytest.approx(float(np.arctan2(ev.pp_iii[0], ev.pp_iii[1])))


def test_target_is_the_energy_of_the_desired_midstance(planner):
    plan = planner.plan(np.array([-0.15, 0.46]), np.array([-0.30, 0.0]), 0.35)
    r = planner.robot
    p_d, v_d = np.array([0.0, plan.support_length_m]), np.array([0.35, 0.0])
    expected = conserved_energy(p_d, v_d, plan.C[0], plan.B[0], r.m_p_kg, r.m_a_kg, r.g_mps2)
    expected += spring_energy(p_d, r.l0_m, r.k0_npm)
    assert plan.target_energy_j == pytest.approx(float(expected))
    faster = planner.plan(np.array([-0.15, 0.46]), np.array([-0.30, 0.0]), 0.45)
    assert faster.target_energy_j > plan.target_energy_j


def test_liftoff_pose_keeps_the_leg_length():
    p = liftoff_pose(np.array([-0.1, 0.47]), 0.26)
    assert np.hypot(*p) == pytest.approx(np.hypot(-0.1, 0.47))
    assert np.arctan2(p[0], p[1]) == pytest.approx(-0.26)
