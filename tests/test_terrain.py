"""Stairs (seed 2 §4): the terrain hint, the step events onto higher or lower ground, the planner's energy
account, and the MuJoCo robot walking up and down."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gait.params import GaitParams, RobotParams, SwingParams
from gait.planner import StepPlanner, TerrainStep, robot_events, stair_events
from gait.terrain import Terrain
from walker_config import ParamError, load_yaml

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
ROBOT = load_yaml(RobotParams, ROOT / "params" / "robot.yaml")
GAIT = load_yaml(GaitParams, ROOT / "params" / "gait.yaml")
SWING = load_yaml(SwingParams, ROOT / "params" / "swing.yaml")  # the shipped trim (E21) and assist (E18)


def test_stairs_go_up_then_down():
    t = Terrain.parse("stairs:0.03:5")
    heights = [t.height(x) for x in np.arange(0.0, 10.0, 0.05)]
    top = heights.index(max(heights))
    assert max(heights) == pytest.approx(0.15) and heights[0] == 0.0 and heights[-1] == 0.0
    assert all(b >= a for a, b in zip(heights[:top], heights[1:top + 1], strict=True))  # up ...
    assert all(b <= a for a, b in zip(heights[top:-1], heights[top + 1:], strict=True))  # ... then down
    assert sorted({round(b - a, 6) for a, b in zip(heights, heights[1:], strict=False)}) == [-0.03, 0.0, 0.03]
    assert len(t.treads()) == 9 and Terrain.parse("flat").flat


@pytest.mark.parametrize("text", ["stairs:0.03", "stairs:x:5", "stairs:0.3:5", "stairs:0.03:0", "hills:1:2"])
def test_a_malformed_terrain_is_named(text):
    with pytest.raises(ParamError, match="terrain|stairs"):
        Terrain.parse(text)


def test_footholds_keep_off_the_edges_and_further_off_a_riser_ahead():
    t = Terrain((1.0, 2.0), (0.05, 0.0))  # a riser at 1.0, a drop at 2.0
    assert not t.foothold_ok(0.9, 0.08, 0.15)  # 0.10 before a riser: that foot swings up over it next
    assert t.foothold_ok(0.84, 0.08, 0.15)
    assert not t.foothold_ok(1.05, 0.08, 0.15) and t.foothold_ok(1.10, 0.08, 0.15)
    assert t.foothold_ok(1.90, 0.08, 0.15) and not t.foothold_ok(1.95, 0.08, 0.15)  # a drop: the plain margin


def test_on_the_flat_the_stair_events_are_the_robot_events():
    ev0 = robot_events(ROBOT, 0.085, 0.28, 0.032, 0.30, 0.475)
    ev1 = stair_events(ROBOT, 0.085, 0.28, 0.032, 0.30, 0.475, 0.0, 0.0)
    for name in ("pp_ii", "pa_ii", "pp_iii", "pa_iii", "pp_iv", "pa_iv"):
        np.testing.assert_allclose(getattr(ev1, name), getattr(ev0, name), atol=1e-12, err_msg=name)


@settings(max_examples=30, deadline=None)
@given(st.floats(-0.05, 0.05), st.floats(0.22, 0.36))
def test_at_touchdown_the_foot_is_on_the_step_with_the_legs_seed_2_gives(rise, stride):
    """Going up the landing leg is short by the rise, going down the stance leg is (it shortened during
    the step); the landing foot is at (stride, rise) over the stance foot."""
    l_s = 0.475
    stance_lf = -max(-rise, 0.0)
    ev = stair_events(ROBOT, 0.085, 0.28, 0.032, stride, l_s, rise, stance_lf)
    from gait.kinematics import stance_leg_from_pendulum

    _, l_st = stance_leg_from_pendulum(ROBOT, ev.pp_iv)
    hip = ev.pp_iv * float(l_st / np.hypot(*ev.pp_iv))
    assert float(l_st) == pytest.approx(l_s + stance_lf, abs=1e-9)
    # the foot at (stride, rise), l_s - max(rise, 0) from the hip; the swing CoM on the segment between
    foot = np.array([stride, rise])
    assert float(np.hypot(*(foot - hip))) == pytest.approx(l_s - max(rise, 0.0), abs=1e-9)
    d = ev.pa_iv - hip
    assert abs(d[0] * (foot - hip)[1] - d[1] * (foot - hip)[0]) < 1e-9


def test_the_kick_target_leaves_out_the_stance_legs_work():
    """Seed 2 §4 / Fig 4: while the stance leg changes length single support is not conservative; the kick
    aims lower by what the leg will put in (M g dl) -- the same midstance state at the end."""
    planner = StepPlanner(ROBOT, GAIT)
    rel_p, rear = np.array([-0.14, 0.455]), np.array([-0.3, -0.03])
    flat = planner.plan(rel_p, rear, 0.3)
    up = planner.plan(rel_p, rear, 0.3, terrain=TerrainStep(None, 0.0, -0.03, 0.0))  # after a step up
    m_g = (ROBOT.m_p_kg + ROBOT.m_a_kg) * ROBOT.g_mps2
    assert up.target_energy_j == pytest.approx(flat.target_energy_j - m_g * 0.03, abs=0.05)
    assert (up.stance_lf_start_m, up.stance_lf_end_m) == (-0.03, 0.0)
    assert up.midstance_energy_j(ROBOT) == pytest.approx(up.target_energy_j + m_g * 0.03)
    assert up.stairs and not flat.stairs and flat.midstance_energy_j(ROBOT) == flat.target_energy_j


@settings(max_examples=60, deadline=None)
@given(lf=st.sampled_from([(-0.05, 0.0), (0.0, -0.05), (-0.02, 0.0), (0.0, -0.03)]),
       u=st.floats(0.0, 1.0))
def test_the_stance_leg_moves_with_the_lean_from_lift_off_to_midstance(lf, u):
    """Errata E21: the transition is a quintic in the lean -- the start value at the planned lift-off, the
    end value at midstance (event ii, where the constraint puts the pendulum), at rest at both ends, in
    between monotone, and its slope the derivative of its value."""
    plan = StepPlanner(ROBOT, GAIT).plan(np.array([-0.14, 0.455]), np.array([-0.3, -0.03]), 0.3,
                                         terrain=TerrainStep(None, 0.0, *lf))
    start = -plan.liftoff_lean_rad
    a, b = lf
    assert plan.stance_transition(start) == (a, 0.0, 0.0)
    assert plan.stance_transition(start - 0.1) == (a, 0.0, 0.0)  # double support, behind the lift-off lean
    assert plan.stance_transition(0.0) == (b, 0.0, 1.0)
    assert plan.stance_transition(0.1) == (b, 0.0, 1.0)  # past midstance
    lean = start * (1.0 - u)
    value, slope, done = plan.stance_transition(lean)
    assert 0.0 <= done <= 1.0 and value == pytest.approx(a + (b - a) * done)
    h = 1e-6
    numeric = (plan.stance_transition(lean + h)[0] - plan.stance_transition(lean - h)[0]) / (2 * h)
    if 1e-4 < u < 1 - 1e-4:
        assert slope == pytest.approx(numeric, rel=1e-4, abs=1e-7)
        assert (slope > 0) == (b > a)  # monotone towards the end value


def test_the_stride_moves_a_foothold_off_an_edge():
    gait = GAIT.__class__(**{**GAIT.__dict__, "terrain": "stairs:0.03:5"})
    planner = StepPlanner(ROBOT, gait)
    step = planner.terrain_step(1.2 - 0.30, 1.2 - 0.6, None)  # the nominal landing is right on the riser
    assert step.stride_m != GAIT.la_iv_m
    assert planner.terrain.foothold_ok(0.9 + step.stride_m, gait.foothold_margin_m, gait.riser_margin_m)
    assert step.rise_m == pytest.approx(0.03 if 0.9 + step.stride_m > 1.2 else 0.0)


@pytest.mark.parametrize("height", [0.03, 0.05])
def test_the_robot_walks_up_and_down_five_steps_at_the_target_speed(height):
    """Issue 7 item 5 and issue 22 item 3 (ROS-free, the nodes' code): 5 steps up, the landing, 5 down, no
    fall, and every step from the first on the stairs within 0.03 m/s of the target (errata E21). The stance
    hip's trim acts in the steps whose stance leg changes length, and only there."""
    from trials.batch import run_trial

    gait = GAIT.__class__(**{**GAIT.__dict__, "terrain": f"stairs:{height}:5"})
    trimmed: dict[bool, list[bool]] = {True: [], False: []}  # by plan.stairs: samples with a trim

    def on_tick(tick, sim):
        if tick.swing is not None and tick.plan is not None:
            trimmed[tick.plan.stairs].append(tick.swing.trim_nm != 0.0)

    result = run_trial(ROBOT, gait, SWING, duration_s=17.0, on_tick=on_tick)
    assert not result.fell, result.fall_reason
    heights = [s.terrain_height for s in result.steps]
    assert max(heights) == pytest.approx(5 * height) and heights[-1] == 0.0, heights
    first = next(i for i, h in enumerate(heights) if h > 0)
    errors = [s.midstance_speed - s.target_speed for s in result.steps[first:]
              if math.isfinite(s.midstance_speed)]
    assert len(errors) >= 15 and max(map(abs, errors)) <= 0.03, errors
    assert any(trimmed[True]) and not any(trimmed[False])


def test_the_flat_floor_has_no_treads():
    flat = Terrain()
    assert flat.treads() == [] and flat.height(3.0) == 0.0 and flat.edge_distance(1.0) == math.inf


def test_a_stop_on_the_stairs_stands_with_the_feet_on_two_treads():
    """A stop while climbing: the last step lands on the higher tread with its leg short by the rise, and
    standing keeps it so (extending it would push the robot back down the stairs)."""
    from trials.batch import run_trial

    gait = GaitParams(**{**GAIT.__dict__, "terrain": "stairs:0.03:5"})
    result = run_trial(ROBOT, gait, duration_s=8.0, stop_at_s=4.0)
    assert not result.fell, result.fall_reason
    assert result.stopped and abs(result.final_speed) < 0.02
    assert result.steps[-1].terrain_height > result.steps[-2].terrain_height  # the feet on two treads
