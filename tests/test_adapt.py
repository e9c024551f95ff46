"""gait.adapt: the step-to-step offset of the kick's target (docs/errata.md E17).

The claim: the kick's double support leaves single support with an energy that misses the target (14) by
a shortfall the model does not know; measured at each walking midstance and fed back, the offset removes
the speed bias within a few steps -- and learns nothing from starts, stops, pushes or the steps on stairs
whose stance leg changes length (it does learn from a step onto a higher tread: errata E21)."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gait.adapt import EnergyAdapter, hip_speed
from gait.estimator import ModelState
from gait.kinematics import pendulum_distance
from gait.params import GaitParams, RobotParams
from gait.planner import GaitMode, StepPlanner
from walker_config import load_yaml, params_file


@pytest.fixture(scope="module")
def planner():
    return StepPlanner(load_yaml(RobotParams, params_file("robot.yaml")),
                       load_yaml(GaitParams, params_file("gait.yaml")))


def midstance(planner, hip_mps: float) -> ModelState:
    """The state at event ii with the hip moving at ``hip_mps`` (the pendulum mass at lam(l) / l of it)."""
    r = planner.robot
    l_s = float(planner.support_length(0.3))
    lam = float(pendulum_distance(r, l_s))
    return ModelState(stance_left=True, contact_left=True, contact_right=False, airborne=False,
                      p_p=np.array([0.0, lam]), dp_p=np.array([hip_mps * lam / l_s, 0.0]),
                      p_a=np.array([0.05, 0.25]), dp_a=np.zeros(2), stance_foot_x=0.0, rear_foot_x=-0.1,
                      stance_spring=0.0097, rear_spring=0.0)


def walking_plan(planner, speed, offset_j=0.0):
    return planner.plan(np.array([-0.12, 0.45]), np.array([-0.3, 0.0]), speed, learned_offset_j=offset_j)


@given(st.floats(0.05, 0.6), st.floats(0.3, 0.55))
def test_the_hip_speed_is_the_pendulum_speed_over_lam(speed, leg):
    r = RobotParams()
    lam = float(pendulum_distance(r, leg))
    s = dataclasses.replace(midstance(StepPlanner(r, GaitParams()), 0.0), p_p=np.array([0.0, lam]),
                            dp_p=np.array([speed * lam / leg, 0.0]))
    assert hip_speed(StepPlanner(r, GaitParams()), s) == pytest.approx(speed, rel=1e-9)


def test_the_energy_gap_is_the_targets_difference(planner):
    plan = walking_plan(planner, 0.3)
    assert planner.midstance_energy_gap(plan, 0.3) == pytest.approx(0.0, abs=1e-12)
    r = planner.robot
    ratio = float(pendulum_distance(r, plan.support_length_m)) / plan.support_length_m  # E15
    kinetic_mass = r.m_p_kg + r.m_a_kg * float(np.linalg.det(plan.C[0]))  # (12a)
    for u in (0.0, 0.28, 0.32):
        want = 0.5 * kinetic_mass * ratio**2 * (0.3**2 - u**2)
        assert planner.midstance_energy_gap(plan, u) == pytest.approx(want, rel=1e-9)
    assert walking_plan(planner, 0.3, 0.07).target_energy_j == pytest.approx(plan.target_energy_j + 0.07)


def plant_speed(planner, plan, offset_j: float, shortfall_j: float) -> float:
    """A plant whose single support keeps the target (14) plus the offset, less ``shortfall_j``: the
    midstance hip speed whose model energy that is."""
    v = plan.target_speed_mps
    a = 2.0 * planner.midstance_energy_gap(plan, 0.0) / v**2  # the gap is a (v^2 - u^2) / 2
    return math.sqrt(max(v * v - 2.0 * (shortfall_j - offset_j) / a, 0.0))


@settings(deadline=None, max_examples=40)
@given(st.floats(0.1, 0.5), st.floats(-0.12, 0.12))
def test_an_unknown_shortfall_is_learned_within_ten_steps(planner, speed, shortfall_j):
    adapter = EnergyAdapter(gain=0.8, window_mps=0.08, settle_steps=3)
    errors = []
    for _ in range(3 + 10):
        plan = walking_plan(planner, speed, adapter.offset_j)
        v = plant_speed(planner, plan, adapter.offset_j, shortfall_j)
        adapter.midstance(planner, plan, midstance(planner, v))
        errors.append(v - speed)
    if abs(errors[3]) <= 0.08:  # a bias the window takes for one
        assert abs(errors[-1]) < 1e-3, errors
        assert adapter.offset_j == pytest.approx(shortfall_j, abs=0.01)
    assert errors[:4] == [errors[0]] * 4  # nothing learned while the start settles


def test_no_learning_from_a_start_a_stop_a_stairs_transition_or_a_push(planner):
    adapter = EnergyAdapter(gain=0.8, window_mps=0.08, settle_steps=0)
    plan = walking_plan(planner, 0.3)
    slow = midstance(planner, 0.27)
    for mode in (GaitMode.START, GaitMode.LAST_STEP, GaitMode.STAND):
        assert not adapter.midstance(planner, dataclasses.replace(plan, mode=mode), slow)
    for lf in ((-0.03, 0.0), (0.0, -0.03)):  # the stance leg extends after a rise, shortens before a drop
        transition = dataclasses.replace(plan, stance_lf_start_m=lf[0], stance_lf_end_m=lf[1])
        assert not adapter.midstance(planner, transition, slow)
    assert not adapter.midstance(planner, plan, midstance(planner, 0.18))  # a push: 0.12 m/s off
    assert adapter.offset_j == 0.0 and adapter.skipped == 1
    assert adapter.midstance(planner, plan, slow) and adapter.offset_j > 0  # too slow: a larger target
    assert not EnergyAdapter(gain=0.0).midstance(planner, plan, slow)  # off


def test_a_step_onto_a_higher_tread_is_learned_from(planner):
    """Its stance leg keeps its length (only the landing leg is short), so its single support conserves
    (12) + (A5) as on the flat: climbing, every other step teaches the offset (errata E21)."""
    adapter = EnergyAdapter(gain=0.8, window_mps=0.08, settle_steps=0)
    rise = dataclasses.replace(walking_plan(planner, 0.3), rise_m=0.03)
    assert adapter.midstance(planner, rise, midstance(planner, 0.27)) and adapter.offset_j > 0


def test_a_new_target_settles_before_it_is_learned_from(planner):
    adapter = EnergyAdapter(gain=0.8, window_mps=0.08, settle_steps=2)
    for speed in (0.3, 0.3, 0.3, 0.4, 0.4, 0.4):
        adapter.midstance(planner, walking_plan(planner, speed), midstance(planner, speed - 0.02))
    assert adapter.learned == 2  # the third at each target


def test_the_offset_is_clamped():
    a = EnergyAdapter(limit_j=0.5, offset_j=0.4)
    a.configure(dataclasses.replace(GaitParams(), adapt_limit_j=0.1, adapt_gain=0.3))
    assert a.offset_j == 0.1 and a.gain == 0.3
