"""Ground reaction forces from springs and hip torques, and the contact checks of seed 2 (App. A.5, A.9,
A.10): the leg model's algebra, the monitor's rules, and the estimate against MuJoCo's own contact forces
on the walking robot -- on the default floor and on slippery ones."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gait.contact import ContactKind, ContactMonitor, by_leg, leg_force, to_leg_frame, to_world
from gait.estimator import StateEstimator
from gait.kinematics import leg_com_distance
from gait.params import ContactParams, EstimatorParams, GaitParams, RobotParams
from gait.phase import Phase
from walker_config import ParamError, from_mapping, load_yaml

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
ROBOT = load_yaml(RobotParams, ROOT / "params" / "robot.yaml")
GAIT = load_yaml(GaitParams, ROOT / "params" / "gait.yaml")

angle = st.floats(-1.5, 1.5, allow_nan=False)
force = st.floats(-500.0, 500.0, allow_nan=False)


# --------------------------------------------------------------------------------------------- algebra
@given(angle, force, force)
def test_the_leg_frame_round_trips(phi, fx, fz):
    axial, normal = to_leg_frame(phi, np.array([fx, fz]))
    assert np.allclose(to_world(phi, axial, normal), [fx, fz], atol=1e-9)
    assert math.hypot(axial, normal) == pytest.approx(math.hypot(fx, fz), abs=1e-9)  # a rotation


@given(st.floats(-0.01, 0.05), st.floats(-1.0, 1.0), st.floats(0.33, 0.53))
def test_a_vertical_leg_without_hip_torque_carries_the_spring_force_straight_up(d, dd, length):
    fx, fz = leg_force(ROBOT, 0.0, length, d, dd, 0.0)
    assert fx == pytest.approx(0.0, abs=1e-9)
    assert fz == pytest.approx(ROBOT.k0_npm * d + ROBOT.c0_nspm * dd, abs=1e-9)
    _, fz_foot = leg_force(ROBOT, 0.0, length, d, dd, 0.0, unsprung_mass_kg=0.34)
    assert fz_foot - fz == pytest.approx(0.34 * ROBOT.g_mps2)  # the foot link's weight goes to the floor


@given(angle, st.floats(0.33, 0.53), st.floats(0.0, 0.03), st.floats(-0.5, 0.5), st.floats(-18.0, 18.0))
def test_the_hip_torque_is_balanced_by_the_force_normal_to_the_leg(phi, length, d, dd, tau):
    """The moment of the floor's force about the hip, plus the hip torque and the leg's weight, is zero."""
    f = leg_force(ROBOT, phi, length, d, dd, tau, unsprung_mass_kg=0.34)
    foot = length * np.array([math.sin(phi), -math.cos(phi)])  # hip -> foot
    moment = foot[0] * f[1] - foot[1] * f[0]  # counter-clockwise in the x-z plot, as the hip torque
    weight = -ROBOT.m_a_kg * ROBOT.g_mps2 * float(leg_com_distance(ROBOT, length)) * math.sin(phi)
    assert tau + moment + weight == pytest.approx(0.0, abs=1e-9)
    axial, _ = to_leg_frame(phi, f)
    assert axial == pytest.approx(ROBOT.k0_npm * d + ROBOT.c0_nspm * dd + 0.34 * ROBOT.g_mps2 * math.cos(phi))


def test_params_are_checked():
    with pytest.raises(ParamError, match="friction_mu: must be > 0"):
        from_mapping(ContactParams, {"friction_mu": 0.0})
    with pytest.raises(ParamError, match="violation_samples: must be >= 1"):
        from_mapping(ContactParams, {"violation_samples": 0})
    with pytest.raises(ParamError, match="unsprung_mass_kg: 0.9 kg below the spring is more than the whole"):
        from_mapping(EstimatorParams, {"unsprung_mass_kg": 0.9}).validate_against(ROBOT)


def test_the_estimator_reports_a_force_only_for_a_foot_on_the_ground():
    pos = {"boom_x": 0.0, "boom_z": 0.47, "boom_pitch": 0.0, "left_hip": 0.2, "right_hip": -0.2,
           "left_leg": 0.0, "right_leg": 0.0, "left_spring": 0.005, "right_spring": 0.0}
    s = StateEstimator(ROBOT).update(pos, {}, {"left_hip": -3.0, "right_hip": 5.0})
    assert s.stance_left and np.all(s.rear_grf == 0.0)
    assert np.allclose(s.stance_grf, leg_force(ROBOT, 0.2, 0.48, 0.005, 0.0, -3.0, 0.34))
    assert s.hip_z == 0.47


# --------------------------------------------------------------------------------------------- monitor
def _feed(monitor, samples, phase=Phase.SS_II, stance_left=True, hip_z=0.45, t0=0.0):
    """Feed ``(left, right)`` force pairs one per ms; the events reported, as (t, kind, leg)."""
    out = []
    for k, (left, right) in enumerate(samples):
        ev = monitor.update(t0 + k * 1e-3, phase, stance_left, {"left": left, "right": right}, hip_z).event
        if ev is not None:
            out.append((round(ev.t_s, 6), ev.kind, ev.leg))
    return out


def test_a_slip_is_an_event_once_it_has_lasted_and_is_raised_once():
    m = ContactMonitor(ContactParams(friction_mu=0.5, violation_samples=3))
    inside, outside = (10.0, 100.0), (60.0, 100.0)
    events = _feed(m, [(outside, (0.0, 0.0))] * 2 + [(inside, (0, 0))] + [(outside, (0, 0))] * 6
                   + [(inside, (0, 0))] + [(outside, (0, 0))] * 3)
    assert events == [(0.005, ContactKind.SLIP, "left"), (0.012, ContactKind.SLIP, "left")]
    assert m.counts[(ContactKind.SLIP, "left")] == 2 and m.last.as_dict() == {"t": 0.012, "kind": "slip",
                                                                               "leg": "left"}


def test_only_a_loaded_support_foot_can_slip():
    m = ContactMonitor(ContactParams(friction_mu=0.5, violation_samples=1, unloaded_below_n=10.0))
    # single support on the left: the right (swing) foot's value is not checked, nor an unloaded foot
    assert _feed(m, [((1.0, 50.0), (80.0, 100.0))] * 5) == []
    assert [e[1] for e in _feed(m, [((9.0, 9.0), (0.0, 0.0))] * 5)] == [ContactKind.EARLY_LIFTOFF]
    # double support: both feet are supports
    assert _feed(m, [((10.0, 100.0), (-80.0, 100.0))], phase=Phase.DS) == [(0.0, ContactKind.SLIP, "right")]


def test_an_unloaded_stance_foot_in_single_support_is_an_early_lift_off():
    m = ContactMonitor(ContactParams(violation_samples=4, unloaded_below_n=10.0))
    up = ((0.0, 2.0), (0.0, 0.0))
    assert _feed(m, [up] * 10, phase=Phase.DS) == []  # double support: the rear foot may leave
    swing = ((0.0, 2.0), (0.0, 80.0))
    assert _feed(m, [swing] * 10, phase=Phase.SS_I, stance_left=False) == []  # the left foot is swinging
    events = _feed(m, [up] * 10, phase=Phase.SS_I)
    assert events == [(0.003, ContactKind.EARLY_LIFTOFF, "left")]


def test_a_fall_is_raised_at_once_and_once_and_events_of_one_sample_follow_each_other():
    m = ContactMonitor(ContactParams(friction_mu=0.5, violation_samples=1, fall_height_m=0.35))
    slip = ((80.0, 100.0), (-80.0, 100.0))
    events = _feed(m, [slip] * 4, phase=Phase.DS, hip_z=0.3)
    assert events == [(0.0, ContactKind.FALL, "left"), (0.001, ContactKind.SLIP, "left"),
                      (0.002, ContactKind.SLIP, "right")]
    with pytest.raises(ValueError, match="left foot force"):
        m.update(0.0, Phase.DS, True, {"left": (math.nan, 1.0), "right": (0.0, 0.0)}, 0.45)


def test_by_leg_puts_the_stance_foot_on_its_side():
    assert by_leg(False, (1, 2), (3, 4)) == {"right": (1.0, 2.0), "left": (3.0, 4.0)}


# --------------------------------------------------------------------------------------------- MuJoCo
mujoco = pytest.importorskip("mujoco")
from sim_bridge.sim import WalkerSim  # noqa: E402
from trials.batch import run_trial  # noqa: E402


def test_the_feet_carry_the_robot_and_floor_friction_is_set():
    sim = WalkerSim()  # standing, feet 0.29 m apart
    sim.step(400)
    f = sim.foot_forces()
    assert f["left"][1] + f["right"][1] == pytest.approx(10.28 * 9.81, rel=2e-3)
    assert f["left"][0] + f["right"][0] == pytest.approx(0.0, abs=0.05)
    assert f["left"][0] < 0 < f["right"][0]  # the left foot is ahead: the floor pushes it back
    assert sim.floor_friction == 1.0
    sim.set_floor_friction(0.2)  # the feet have 1.0: the floor's priority makes its own value count
    sim.step(1)
    assert sim.floor_friction == 0.2 and all(sim.data.contact[i].friction[0] == 0.2 for i in range(2))
    with pytest.raises(ValueError, match="floor friction"):
        sim.set_floor_friction(-1.0)


def _walk(duration_s, mu=None, contact=None):
    """A batch trial at 0.3 m/s recording, per sample, the estimate beside the truth."""
    rows = []

    def on_tick(tick, sim):
        s, truth = tick.state, sim.foot_forces()
        st, rear = ("left", "right") if s.stance_left else ("right", "left")
        rows.append((sim.time_s, int(tick.phase), *s.stance_grf, *truth[st], *s.rear_grf, *truth[rear],
                     *(sim.foot_speed(x) for x in ("left", "right")), *truth["left"], *truth["right"]))

    result = run_trial(ROBOT, GAIT, duration_s=duration_s, floor_friction=mu, on_tick=on_tick,
                       contact=contact or (ContactParams(friction_mu=mu) if mu else None))
    return result, np.array(rows)


@pytest.fixture(scope="module")
def walk():
    return _walk(10.0)


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def test_the_estimate_tracks_mujocos_contact_forces(walk):
    """Measured (10 s at 0.3 m/s, dt 1 ms): SS stance foot 0.27 N RMS in fx, 0.21 N in fz (of 44-106 N);
    DS both feet 2.3 N / 6.1 N (touchdown impacts of up to 540 N, where the foot link's inertia, which the
    model neglects, matters for a few ms)."""
    result, a = walk
    assert not result.fell
    phase = a[:, 1]
    ss, ds = phase > 0, phase == 0
    assert ss.sum() > 8000 and ds.sum() > 1000
    assert _rms(a[ss, 2] - a[ss, 4]) < 0.6 and _rms(a[ss, 3] - a[ss, 5]) < 0.5
    err_x = np.concatenate([a[ds, 2] - a[ds, 4], a[ds, 6] - a[ds, 8]])
    err_z = np.concatenate([a[ds, 3] - a[ds, 5], a[ds, 7] - a[ds, 9]])
    assert _rms(err_x) < 4.5 and _rms(err_z) < 10.0
    assert a[ss, 5].min() > 40.0  # the stance foot carries the robot all through single support


def test_no_contact_event_on_the_default_floor(walk):
    result, _ = walk
    assert result.contact_events == []
    assert result.as_dict()["contact_events"] == []


def test_a_floor_too_slippery_to_stand_on_slips_both_feet_before_the_fall():
    """mu 0.15 < 0.30, what the ready pose (feet one stride apart) needs: the legs do the splits."""
    result, _ = _walk(1.0, mu=0.15)
    assert result.fell and "slipping" in result.fall_reason
    fall_t = float(result.fall_reason.split("t = ")[1].split(" s")[0])
    slips = [e for e in result.contact_events if e["kind"] == "slip"]
    assert {e["leg"] for e in slips} == {"left", "right"}
    assert all(e["t"] <= fall_t for e in slips)
    assert result.as_dict()["floor_friction"] == 0.15


def test_on_a_marginal_floor_the_slips_are_named_where_the_feet_slide():
    """mu 0.30: the robot keeps walking but a foot slides at most steps; each slip event names a foot that
    slides (faster than 5 cm/s within 30 ms), and every slide faster than 0.2 m/s has an event on that
    foot within 30 ms before it."""
    result, a = _walk(5.0, mu=0.3)
    assert not result.fell, result.fall_reason
    t = a[:, 0]
    speed = {"left": a[:, 10], "right": a[:, 11]}
    fz = {"left": a[:, 13], "right": a[:, 15]}
    slips = [e for e in result.contact_events if e["kind"] == "slip"]
    assert len(slips) >= 10 and {e["leg"] for e in slips} == {"left", "right"}
    named = [e for e in slips
             if speed[e["leg"]][(t >= e["t"] - 0.03) & (t <= e["t"] + 0.03)].max() > 0.05]
    assert len(named) >= 0.9 * len(slips)
    for leg in ("left", "right"):
        times = np.array([e["t"] for e in slips if e["leg"] == leg])
        for ts in t[(speed[leg] > 0.2) & (fz[leg] > 10.0)]:
            assert np.any((times <= ts + 1e-9) & (times >= ts - 0.03)), (leg, ts)


def test_a_hard_push_lifts_the_stance_foot_and_the_fall_is_named():
    from trials.batch import Push

    result = run_trial(ROBOT, GAIT, duration_s=3.0, pushes=[Push(-150.0, 0.3, t_s=1.5)])
    assert result.fell and "torso" in result.fall_reason
    kinds = [(e["kind"], e["leg"]) for e in result.contact_events]
    assert kinds[0] == ("early_liftoff", "left") and kinds[-1] == ("fall", "left")
    assert dataclasses.asdict(ContactParams())["fall_height_m"] == 0.35  # the sim's fall height
