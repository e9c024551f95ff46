"""Foot-placement estimation to stop (seed 2 B.1-B.10, gait.fpe) and the gait sequence around it."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gait.controller import GaitSequencer
from gait.energy import midstance_leg_length
from gait.fpe import StopEstimator, point_mass_energy, rigid_margin
from gait.params import GaitParams, RobotParams
from gait.phase import Event, Phase, PhaseTracker
from gait.planner import GaitMode, StepPlanner
from walker_config import load_yaml

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
ROBOT = load_yaml(RobotParams, ROOT / "params" / "robot.yaml")
GAIT = load_yaml(GaitParams, ROOT / "params" / "gait.yaml")
EST = StopEstimator(ROBOT)


def _energy(speed):
    r = ROBOT
    l_s = float(midstance_leg_length(r.l0_m, r.k0_npm, r.m_p_kg, r.m_a_kg, r.g_mps2, speed))
    return point_mass_energy(ROBOT, speed, l_s), l_s


@settings(max_examples=15, deadline=None)
@given(st.floats(0.15, 0.45), st.floats(0.18, 0.40))
def test_the_margin_grows_with_the_stride(speed, stride):
    """A longer last step turns more of the velocity into the landing leg: less energy is left to rise
    over the new foot (what makes B.10 a bisection)."""
    e, l_s = _energy(speed)
    assert EST.margin(e, stride + 0.03, l_s)[0] > EST.margin(e, stride, l_s)[0]


def test_faster_walking_needs_a_longer_stop_step():
    strides = [EST.stride(*_energy(v), energy_margin_j=0.0).stride_m for v in (0.2, 0.3, 0.4)]
    assert strides == sorted(strides) and strides[0] < strides[-1] - 0.05


def test_b10_holds_at_the_stop_stride():
    e, l_s = _energy(0.3)
    r = EST.stride(e, l_s, energy_margin_j=0.3)
    assert r.converged and r.margin_j == pytest.approx(0.3, abs=0.01)
    assert 0.2 < r.stride_m < 0.45 and r.touchdown_speed_mps > 0.3  # the fall onto the new foot speeds it up


def test_without_springs_the_touchdown_is_the_compass_gait_impact():
    """The rigid-leg reference: A.20 for a point mass keeps only the velocity across the new leg, so the
    energy after touchdown is (B.1 energy) - 1/2 M (v . e)^2 exactly."""
    e, l_s = _energy(0.3)
    stride = 0.3
    m = ROBOT.m_p_kg + ROBOT.m_a_kg
    z = math.sqrt(l_s**2 - stride**2 / 4)
    c_rear = ROBOT.l0_m - l_s
    v = math.sqrt(2 * (e - m * ROBOT.g_mps2 * z - 0.5 * ROBOT.k0_npm * c_rear**2) / m)
    # the velocity is perpendicular to the rear leg; the new leg is its mirror: (v . e) = v sin(2 alpha)
    alpha = math.asin(stride / 2 / l_s)
    te = 0.5 * m * (v * math.cos(2 * alpha)) ** 2 + m * ROBOT.g_mps2 * z
    c = m * ROBOT.g_mps2 / ROBOT.k0_npm
    u_max = m * ROBOT.g_mps2 * (l_s - c) + 0.5 * ROBOT.k0_npm * c**2
    assert rigid_margin(ROBOT, e, stride, l_s) == pytest.approx(u_max - te, rel=1e-9)


def test_out_of_range_says_so():
    e, l_s = _energy(0.3)
    r = EST.stride(e, l_s, energy_margin_j=0.3, lo_m=0.40, hi_m=0.45)  # every stride here stops short
    assert not r.converged and r.stride_m == 0.40


def test_the_planner_plans_the_stop_step_with_the_fpe_stride():
    planner = StepPlanner(ROBOT, GAIT)
    rel_p, rear = np.array([-0.14, 0.455]), np.array([-0.3, 0.0])
    last = planner.plan(rel_p, rear, 0.3, mode=GaitMode.LAST_STEP)
    walk = planner.plan(rel_p, rear, 0.3)
    assert last.mode == GaitMode.LAST_STEP and walk.mode == GaitMode.WALK
    assert last.stride_m == pytest.approx(planner.stop_stride(0.3).stride_m)
    assert walk.stride_m == GAIT.la_iv_m and last.stride_m != walk.stride_m
    assert planner.plan(rel_p, rear, 0.3, mode=GaitMode.START).liftoff_lean_rad == GAIT.start_liftoff_lean_rad


# ------------------------------------------------------------------------------------------ sequence
def test_stop_then_stand_then_start():
    seq = GaitSequencer()
    assert seq.due(Phase.DS, Event.NONE) == GaitMode.WALK  # the first plan, at start-up
    assert seq.due(Phase.SS_I, Event.TOUCHDOWN) is None and seq.due(Phase.DS, Event.NONE) is None
    assert seq.request_start() == (False, "already walking")
    ok, why = seq.request_stop()
    assert ok and "next touchdown" in why
    assert seq.due(Phase.DS, Event.TOUCHDOWN) == GaitMode.LAST_STEP
    assert seq.request_stop()[0] and "already stopping" in seq.request_stop()[1]
    assert seq.due(Phase.DS, Event.TOUCHDOWN) == GaitMode.STAND
    assert seq.request_stop() == (False, "already standing")
    assert seq.due(Phase.DS, Event.NONE) is None  # standing waits
    assert seq.request_start()[0]
    assert seq.due(Phase.DS, Event.NONE) == GaitMode.START
    assert seq.due(Phase.DS, Event.TOUCHDOWN) == GaitMode.WALK


def test_a_start_during_the_stop_waits_for_standing():
    seq = GaitSequencer()
    seq.due(Phase.DS, Event.NONE)
    seq.request_stop()
    seq.due(Phase.DS, Event.TOUCHDOWN)  # the last step
    ok, why = seq.request_start()
    assert ok and "once standing" in why
    assert seq.due(Phase.DS, Event.TOUCHDOWN) == GaitMode.STAND
    assert seq.due(Phase.DS, Event.NONE) == GaitMode.START


def test_a_start_cancels_a_stop_not_yet_planned():
    seq = GaitSequencer()
    seq.due(Phase.DS, Event.NONE)
    seq.request_stop()
    assert seq.request_start()[0]
    assert seq.due(Phase.DS, Event.TOUCHDOWN) == GaitMode.WALK


def test_standing_from_the_first_plan():
    seq = GaitSequencer(standing=True)
    assert seq.due(Phase.DS, Event.NONE) == GaitMode.STAND


# ------------------------------------------------------------------------------------------ tracker
def test_the_tracker_holds_until_its_first_plan_and_while_standing():
    tr = PhaseTracker(theta_iii=0.2, hold=True)
    assert tr.update(0.0, -0.1, True) == (Phase.DS, Event.NONE)  # leaning past -theta_iii, no plan yet
    assert tr.update(1.0, -0.1, True) == (Phase.DS, Event.NONE)  # nor by timeout
    tr.follow(0.2, None, stand=True)
    assert tr.update(2.0, -0.1, True) == (Phase.DS, Event.NONE)
    tr.follow(0.2, 0.04, stand=False)  # a start: lift off at lean -0.04
    assert tr.update(2.1, -0.1, True) == (Phase.DS, Event.NONE)
    assert tr.update(2.2, -0.03, True) == (Phase.SS_I, Event.LIFT_OFF)


def test_touchdown_needs_a_foot_that_lifted():
    """From standing the rear foot may still bear load past midstance: that is not a touchdown."""
    tr = PhaseTracker(theta_iii=0.2)
    tr.update(0.0, -0.19, True)  # lift-off
    assert tr.update(0.1, 0.01, True) == (Phase.SS_II, Event.MIDSTANCE)
    assert tr.update(0.2, 0.05, True) == (Phase.SS_II, Event.NONE)  # still down: never lifted
    assert tr.update(0.3, 0.10, False) == (Phase.SS_II, Event.NONE)  # now in the air
    assert tr.update(0.4, 0.15, True) == (Phase.DS, Event.TOUCHDOWN)


def test_the_last_steps_touchdown_holds_before_the_standing_plan_comes():
    tr = PhaseTracker(theta_iii=0.2)
    tr.follow(0.2, None, stand=False, last_step=True)
    tr.update(0.0, -0.19, True)  # lift-off
    tr.update(0.1, 0.01, False)  # midstance, the swing foot in the air
    assert tr.update(0.3, 0.2, True) == (Phase.DS, Event.TOUCHDOWN)
    assert tr.update(0.4, -0.1, True) == (Phase.DS, Event.NONE)  # rocking forward: no lift-off
    assert tr.update(1.5, -0.1, True) == (Phase.DS, Event.NONE)  # nor by timeout


def test_the_schedule_hands_out_the_start_and_the_stop_once_in_order():
    from trials.batch import TrialSchedule

    s = TrialSchedule(start="standing", start_at_s=0.5, stop_at_s=3.0)
    assert s.requests_due(0.4) == [] and s.requests_due(0.5) == ["start"] and s.requests_due(10.0) == ["stop"]
    assert s.requests_due(11.0) == [] and TrialSchedule(stop_at_s=1.0).requests_due(2.0) == ["stop"]
