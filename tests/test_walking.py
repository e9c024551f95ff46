"""The controller walks the MuJoCo biped (ROS-free batch runner), and the pieces it is made of."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gait.energy import catch_up_velocity
from gait.params import GaitParams, RobotParams, SwingParams
from gait.phase import Phase
from gait.planar import cross
from gait.steps import StepLog
from trials.batch import Push, TrialSchedule, parse_push, run_trial
from walker_config import load_yaml

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
ROBOT = load_yaml(RobotParams, ROOT / "params" / "robot.yaml")
GAIT = load_yaml(GaitParams, ROOT / "params" / "gait.yaml")
SWING = load_yaml(SwingParams, ROOT / "params" / "swing.yaml")

finite = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(finite, finite, finite, finite, finite, finite)
def test_catch_up_conserves_angular_momentum_about_the_foot(dx, dz, ax, az, c01, c10):
    p = np.array([-0.1, 0.45])
    p_a = np.array([-0.2 + 0.1 * ax, 0.25 + 0.1 * az])
    dp = np.array([0.5 + 0.3 * dx, 0.1 * dz])
    C = np.array([[1.5, 0.3 * c01], [0.3 * c10, 0.8]])
    dp_a = np.array([0.3 * ax, 0.2 * az])
    m_p, m_a = 9.58, 0.7
    after = catch_up_velocity(p, dp, p_a, dp_a, C, m_p, m_a)
    h_before = m_p * cross(p, dp) + m_a * cross(p_a, dp_a)
    h_after = m_p * cross(p, after) + m_a * cross(p_a, C @ after)
    assert h_after == pytest.approx(h_before, abs=1e-9)
    radial = p / np.linalg.norm(p)
    assert after @ radial == pytest.approx(dp @ radial, abs=1e-12)  # the spring passes no impulse


def test_catch_up_is_the_identity_when_the_swing_mass_is_on_the_constraint():
    p, dp, C = np.array([-0.1, 0.45]), np.array([0.6, 0.1]), np.array([[1.4, 0.2], [-0.1, 0.7]])
    assert np.allclose(catch_up_velocity(p, dp, C @ p, C @ dp, C, 9.58, 0.7), dp)


def test_catch_up_slows_the_pendulum_when_the_leg_starts_at_rest():
    p, dp, C = np.array([-0.1, 0.45]), np.array([0.6, 0.1]), np.array([[1.6, 0.0], [0.0, 0.6]])
    after = catch_up_velocity(p, dp, np.array([-0.25, 0.24]), np.zeros(2), C, 9.58, 0.7)
    assert np.linalg.norm(after) < np.linalg.norm(dp)


def test_step_log_measures_steps_from_phase_changes():
    log = StepLog()
    seq = [(0.0, Phase.DS, 0.0, 0.5, 10.0), (0.05, Phase.SS_I, 0.0, 0.6, 10.4),
           (0.2, Phase.SS_II, 0.0, 0.31, 10.4), (0.3, Phase.SS_III, 0.0, 0.5, 10.4),
           (0.4, Phase.DS, 0.3, 0.7, 9.9), (0.45, Phase.SS_I, 0.3, 0.6, 10.5),
           (0.6, Phase.SS_II, 0.3, 0.29, 10.5), (0.8, Phase.DS, 0.61, 0.7, 9.9)]
    for t, ph, foot, vx, e in seq:
        log.sample(t, ph, foot, vx, e)
        log.sample(t + 0.001, ph, foot, vx + 1.0, e + 1.0)  # repeated phase: no change
    # the first touchdown is at t = 0.4: samples before it are the start
    assert [s.index for s in log.steps] == [0, 1]
    first = log.steps[0]
    assert first.midstance_speed == 0.29 and first.kick_work_j == pytest.approx(0.6)
    assert first.period == pytest.approx(0.4) and log.steps[1].step_length == pytest.approx(0.31)
    assert first.energy == {"DS": 9.9, "SS_I": 10.5, "SS_II": 10.5}
    assert [s.index for s in log.complete()] == [0]


@pytest.mark.parametrize("text, push", [
    ("12:10", Push(10.0, 0.15, t_s=12.0)),
    ("12:-10:0.3", Push(-10.0, 0.3, t_s=12.0)),
    ("@7:-10", Push(-10.0, 0.15, at_step=7)),
])
def test_parse_push(text, push):
    assert parse_push(text) == push


@pytest.mark.parametrize("text", ["12", "a:1", "@x:1", "@-1:3", "1:2:3:4", "1:nan", "1:2:-1"])
def test_parse_push_refuses_nonsense(text):
    with pytest.raises(ValueError, match="--push"):
        parse_push(text)


def test_schedule_next_due_is_the_earliest_thing_due():
    """The batch loop asks the schedule only once ``next_due_s`` has come: the earliest of every kind."""
    s = TrialSchedule([Push(5.0, t_s=2.5), Push(-5.0, at_step=3)], speed_schedule=[(4.0, 0.4)],
                      stride_schedule=[(3.0, 0.28)], start="standing", start_at_s=0.5, stop_at_s=6.0)
    seen = []
    while math.isfinite(t := s.next_due_s):
        pushes = [p.force_n for p in s.pushes_due(t)]
        seen.append((t, s.requests_due(t), s.speeds_due(t), s.strides_due(t), pushes))
    assert seen == [(0.5, ["start"], [], [], []), (2.5, [], [], [], [5.0]), (3.0, [], [], [0.28], []),
                    (4.0, [], [0.4], [], []), (6.0, ["stop"], [], [], [])]
    assert s.pushes_due(9.0, midstance_of=3)[0].force_n == -5.0  # a push at a step's midstance: not timed
    assert TrialSchedule().next_due_s == math.inf


@pytest.fixture(scope="module")
def walk():
    return run_trial(ROBOT, GAIT, duration_s=8.0)


def test_walks_at_the_target_speed_in_mujoco(walk):
    """Seed 1's claim on the robot: no fall, and the midstance speed settles at the target."""
    assert not walk.fell, walk.fall_reason
    steady = [s.midstance_speed for s in walk.complete()[3:]]
    assert len(steady) >= 6
    assert abs(np.mean(steady) - GAIT.target_speed_mps) <= 0.03
    assert np.std(steady) <= 0.02
    assert all(abs(s.step_length - GAIT.la_iv_m) < 0.03 for s in walk.complete()[1:])


def test_single_support_is_nearly_conservative_and_tracks_the_constraint(walk):
    for s in walk.complete()[3:]:
        assert abs(s.energy["SS_III"] - s.energy["SS_I"]) < 0.2  # J, of ~53 J: zero input in SS
        assert s.kick_work_j > 0.0  # the kick replaces what touchdown took
    assert walk.swing_rms_m <= 0.005


def test_a_faster_target_walks_faster():
    fast = run_trial(ROBOT, GAIT, duration_s=6.0, speed_schedule=[(0.0, 0.45)])
    assert not fast.fell, fast.fall_reason
    v = [s.midstance_speed for s in fast.complete()[3:]]
    assert abs(np.mean(v) - 0.45) <= 0.03


@pytest.mark.slow
@pytest.mark.parametrize("target", [0.1, 0.3, 0.5])
def test_the_adapted_kick_tracks_the_target_without_bias(target):
    """Issue 22 item 1 (errata E15-E17): once the step-to-step offset has learned the kick's shortfall
    (its first ten steps), the midstance speed is the target within 0.005 m/s, SD <= 0.002; without the
    adaptation the same robot walks 0.02 m/s or more off at the ends of the speed range."""
    import dataclasses

    adapted = run_trial(ROBOT, dataclasses.replace(GAIT, target_speed_mps=target), duration_s=25.0)
    assert not adapted.fell, adapted.fall_reason
    steady = [s.midstance_speed for s in adapted.complete()[10:]]
    assert len(steady) >= 8
    assert abs(np.mean(steady) - target) <= 0.005 and np.std(steady) <= 0.002, steady
    fixed = run_trial(ROBOT, dataclasses.replace(GAIT, target_speed_mps=target, adapt_gain=0.0),
                      duration_s=12.0)
    assert abs(np.mean([s.midstance_speed for s in fixed.complete()[5:]]) - target) > 0.02


@pytest.mark.slow
def test_a_controller_model_off_from_the_plant_walks_without_bias():
    """Issue 22 item 4, one case (bench/bench_model_error.py has them all): the controller's swing-leg mass
    20 % low -- the case with the largest bias unadapted -- with 0.2 mm / 2 mm/s of sensor noise and one
    sample of delay: no fall, and once the offset has learned (from step 10) the bias is within the issue's
    0.02 m/s; without the adaptation the same trial is beyond it."""
    import dataclasses

    from gait.steps import mean_sd, steady_speeds
    from sim_bridge.sim import SensorModel, WalkerSim

    wrong = dataclasses.replace(ROBOT, m_a_kg=0.8 * ROBOT.m_a_kg)
    bias = {}
    for gain in (GAIT.adapt_gain, 0.0):
        sim = WalkerSim(keyframe="ready", sensor_model=SensorModel(2e-4, 2e-3, delay_samples=1, seed=1))
        r = run_trial(wrong, dataclasses.replace(GAIT, adapt_gain=gain), SWING, duration_s=22.0, sim=sim)
        assert not r.fell, r.fall_reason
        mean, _ = mean_sd(steady_speeds(r.steps, skip=10))
        bias[gain] = mean - GAIT.target_speed_mps
    assert abs(bias[GAIT.adapt_gain]) <= 0.02 < abs(bias[0.0]), bias


def _pushed_early(swing, force_n: float = -10.0, fraction: float = 0.1):
    """A 0.3 m/s walk pushed for 0.15 s at ``fraction`` of the step after 4 s (from its touchdown), and the
    midstance speeds from the pushed step on."""
    calm = run_trial(ROBOT, GAIT, SWING, duration_s=6.0)
    step = next(s for s in calm.steps if s.t > 4.0)
    period = calm.steps[calm.steps.index(step) + 1].t - step.t
    at = step.t + fraction * period
    assists = []
    r = run_trial(ROBOT, GAIT, swing, duration_s=9.0, pushes=[Push(force_n, 0.15, t_s=at)],
                  on_tick=lambda tick, sim: assists.append(bool(tick.swing and tick.swing.assist_nm)))
    after = [x.midstance_speed for x in r.steps if x.t >= step.t and math.isfinite(x.midstance_speed)]
    return r, after, sum(assists)


@pytest.mark.parametrize("fraction", [0.0, 0.1])  # in double support, early single support
def test_a_backward_push_early_in_the_step_is_answered_by_the_stance_hip(fraction):
    """Issue 22 item 5 (errata E18): seed 1's zero input in single support cannot answer a backward push
    that leaves too little energy to get over the stance foot: the robot rolls back and falls. The stance
    hip's assist (the boom holds the torso level) carries it over, and the speed is back within 0.02 m/s
    of the target within three steps; undisturbed, it never acts."""
    import dataclasses

    r, after, assists = _pushed_early(SWING, fraction=fraction)
    assert not r.fell, r.fall_reason
    assert assists > 0 and all(abs(v - 0.3) <= 0.02 for v in after[3:]), after
    zero_input = dataclasses.replace(SWING, ss_assist_torque_nm=0.0)
    assert _pushed_early(zero_input, fraction=fraction)[0].fell  # the seed's limitation
    quiet = []
    run_trial(ROBOT, GAIT, SWING, duration_s=6.0,
              on_tick=lambda tick, sim: quiet.append(bool(tick.swing and tick.swing.assist_nm)))
    assert not any(quiet)  # zero input in single support while nothing pushes


def test_batch_runs_are_deterministic():
    a, b = (run_trial(ROBOT, GAIT, duration_s=2.0) for _ in range(2))
    assert [s.as_dict() for s in a.steps] == [s.as_dict() for s in b.steps]


def test_a_fall_is_detected_and_named():
    hard = run_trial(ROBOT, GAIT, duration_s=4.0, pushes=[Push(-150.0, 0.3, t_s=1.5)])
    assert hard.fell and ("torso" in hard.fall_reason or "slipping" in hard.fall_reason)
    assert hard.sim_s < 4.0 and math.isfinite(hard.sim_s)


@pytest.mark.parametrize("stride", [0.25, 0.35])
def test_step_length_commands_are_followed_without_a_fall(stride):
    """Seed 2's step-to-step control (issue 7): at 0.3 m/s, a stride command at 4 s is followed from the
    next step on (the swing trajectory re-solved for it), and the robot walks on."""
    result = run_trial(ROBOT, GAIT, duration_s=9.0, stride_schedule=[(4.0, stride)])
    assert not result.fell, result.fall_reason
    after = [s for s in result.steps if s.t > 5.0 and math.isfinite(s.step_length)]
    assert len(after) >= 4
    assert all(abs(s.step_length - stride) < 0.015 for s in after), [s.step_length for s in after]


@pytest.mark.parametrize("stride", [0.34, 0.38])
def test_a_longer_stride_commanded_mid_walk_lifts_off_where_the_landed_step_does(stride):
    """Errata E20: a stride command longer than the step that just landed. Its plan's theta_iii is larger,
    and the pendulum already leaned further back than -theta_iii at touchdown: the rear foot lifted at
    once, under the landing's peak load, was swept forward on the ground and the robot fell within 0.15 s
    ("foot slipping"). The first double support after the command lasts as the others do, and the robot
    walks on at the new stride."""
    from gait.phase import LIFT_OFF, TOUCHDOWN

    ds = []
    at = {"td": None}

    def on_tick(tick, sim):
        if tick.event == TOUCHDOWN:
            at["td"] = sim.time_s
        elif tick.event == LIFT_OFF and at["td"] is not None:
            ds.append((at["td"], sim.time_s - at["td"]))

    result = run_trial(ROBOT, GAIT, SWING, duration_s=10.0, stride_schedule=[(5.0, stride)], on_tick=on_tick)
    assert not result.fell, result.fall_reason
    before = [d for t, d in ds if 2.0 < t < 5.0]
    first_after = next(d for t, d in ds if t > 5.0)
    assert first_after > 0.5 * min(before), (first_after, before)
    after = [s for s in result.steps if s.t > 6.5 and math.isfinite(s.step_length)]
    assert len(after) >= 3 and all(abs(s.step_length - stride) < 0.02 for s in after), after


@pytest.mark.parametrize("stop_at", [4.1, 4.45, 4.8])
def test_stop_comes_to_rest_standing_within_three_steps(stop_at):
    """Seed 2 FPE (issue 7): from 0.3 m/s a stop request leads to at most 3 touchdowns, then the robot
    stands in double support; 4 s after the request the torso moves slower than 0.02 m/s."""
    result = run_trial(ROBOT, GAIT, duration_s=stop_at + 4.0, stop_at_s=stop_at)
    assert not result.fell, result.fall_reason
    assert result.stopped and result.stop["touchdowns"] <= 3, result.stop
    assert abs(result.final_speed) < 0.02
    assert result.stop["at_rest_after_s"] is not None and result.stop["at_rest_after_s"] < 4.0
    last = result.steps[-1]
    assert last.step_length == pytest.approx(result.stop["stride_m"], abs=0.02)  # the FPE stride was taken


def test_start_from_standing_reaches_the_target_within_eight_steps():
    """Issue 7: from the standing pose, the start request (the rear leg turns the hip over the front foot,
    then the robot falls into the gait) reaches 0.3 m/s +- 0.03 within 8 steps, and walks on."""
    result = run_trial(ROBOT, GAIT, duration_s=6.0, start="standing")
    assert not result.fell, result.fall_reason
    speeds = [s.midstance_speed for s in result.complete()]
    assert len(speeds) >= 6
    first = next(i for i, v in enumerate(speeds) if abs(v - 0.3) <= 0.03)
    assert first < 8 and all(abs(v - 0.3) <= 0.03 for v in speeds[first:]), speeds


def test_standing_waits_for_the_start():
    result = run_trial(ROBOT, GAIT, duration_s=1.5, start="standing", start_at_s=10.0)
    assert not result.fell and result.steps == [] and abs(result.final_speed) < 1e-3
