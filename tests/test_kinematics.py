"""Tests of gait.kinematics: round trips, analytic velocities, a hand-computed pose, limits, broadcasting."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gait.kinematics import (
    KinematicsError,
    forward,
    forward_velocity,
    leg_com_distance,
    leg_direction,
    leg_length,
    pendulum_distance,
    stance_leg_from_pendulum,
    swing_leg_ik,
    swing_leg_ik_velocity,
)
from gait.params import RobotParams

TABLE_V = RobotParams()
TABLE_IV = RobotParams(swing_mass_at_foot=True, m_a_kg=1.0, m_p_kg=10.0, l0_m=0.5, leg_min_m=0.3,
                       leg_max_m=0.55, leg_com_at_l0_m=0.2)
RIGID_COM = RobotParams(leg_com_length_ratio=0.0)  # the leg CoM does not move with the prismatic joint
ROBOTS = {"table_v": TABLE_V, "table_iv_mass_at_foot": TABLE_IV,
          "ratio_1": RobotParams(leg_com_length_ratio=1.0)}
ATOL = 1e-9


def _f(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def joint_states(draw, robot: RobotParams) -> dict[str, float]:
    """A joint state (positions) in the tested ranges; the boom anywhere."""
    legs = _f(robot.leg_min_m, robot.leg_max_m)
    return {"boom_x": draw(_f(-1e3, 1e3)), "boom_z": draw(_f(-10.0, 10.0)), "pitch": draw(_f(-0.2, 0.2)),
            "hip_stance": draw(_f(-0.8, 0.8)), "len_stance": draw(legs),
            "hip_swing": draw(_f(-0.8, 0.8)), "len_swing": draw(legs)}


def rates() -> st.SearchStrategy[dict[str, float]]:
    r = _f(-3.0, 3.0)
    return st.fixed_dictionaries({"d_pitch": r, "d_hip_stance": r, "d_len_stance": r, "d_hip_swing": r,
                                  "d_len_swing": r})


def _pose(robot: RobotParams, q: dict[str, float]):
    return forward(robot, **q)


# ------------------------------------------------------------------------------------------------ round trips
@pytest.mark.parametrize("name", ROBOTS)
@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_forward_then_ik_recovers_the_joints(name: str, data) -> None:
    robot = ROBOTS[name]
    q = data.draw(joint_states(robot))
    pose = _pose(robot, q)
    ik = swing_leg_ik(robot, pose.hip - pose.stance_foot, pose.p_a, q["pitch"])
    np.testing.assert_allclose(ik.hip_rad, q["hip_swing"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(ik.length_m, q["len_swing"], rtol=0, atol=ATOL)
    assert not ik.clamped
    phi, length = stance_leg_from_pendulum(robot, pose.p_p)
    np.testing.assert_allclose(phi, q["pitch"] + q["hip_stance"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(length, q["len_stance"], rtol=0, atol=ATOL)
    # consistency of the world and relative outputs
    np.testing.assert_allclose(pose.swing_foot - pose.stance_foot, pose.swing_foot_rel, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(pose.hip - pose.stance_foot), q["len_stance"], atol=1e-9)


def test_mass_at_foot_puts_p_a_on_the_swing_foot_and_p_p_on_the_hip() -> None:
    pose = forward(TABLE_IV, 0.3, 0.5, 0.1, 0.2, 0.45, -0.3, 0.4)
    np.testing.assert_allclose(pose.p_a, pose.swing_foot_rel, atol=1e-15)
    np.testing.assert_allclose(pose.p_p, pose.hip - pose.stance_foot, atol=1e-15)


# ------------------------------------------------------------------------------------------------ velocities
def _fixed_foot_path(robot: RobotParams, q: dict[str, float], dq: dict[str, float], t: float):
    """Joint state at time t along a straight joint-space path whose boom keeps the stance foot fixed."""
    qt = {k: q[k] + t * dq["d_" + k] for k in ("pitch", "hip_stance", "len_stance", "hip_swing", "len_swing")}
    foot0 = _pose(robot, q).stance_foot
    hip = foot0 - qt["len_stance"] * leg_direction(qt["pitch"] + qt["hip_stance"])
    return {"boom_x": hip[0], "boom_z": hip[1], **qt}


@pytest.mark.parametrize("name", ROBOTS)
@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_forward_velocity_matches_central_difference(name: str, data) -> None:
    robot = ROBOTS[name]
    q, dq = data.draw(joint_states(robot)), data.draw(rates())
    h = 1e-6
    plus, minus = (_fixed_foot_path(robot, q, dq, s * h) for s in (1.0, -1.0))
    d_boom = (np.array([plus["boom_x"], plus["boom_z"]]) - [minus["boom_x"], minus["boom_z"]]) / (2 * h)
    args = {k: q[k] for k in ("pitch", "hip_stance", "len_stance", "hip_swing", "len_swing")}
    dp_p, dp_a = forward_velocity(robot, **args, d_boom_x=d_boom[0], d_boom_z=d_boom[1], **dq)
    pp, pm = _pose(robot, plus), _pose(robot, minus)
    np.testing.assert_allclose(dp_p, (pp.p_p - pm.p_p) / (2 * h), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(dp_a, (pp.p_a - pm.p_a) / (2 * h), rtol=1e-6, atol=1e-7)

    # swing_leg_ik_velocity inverts dp_a (the hip moves at the boom velocity relative to the fixed foot)
    pose = _pose(robot, q)
    d_hip, d_len = swing_leg_ik_velocity(robot, pose.hip - pose.stance_foot, pose.p_a, d_boom, dp_a,
                                         q["pitch"], dq["d_pitch"])
    np.testing.assert_allclose(d_hip, dq["d_hip_swing"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(d_len, dq["d_len_swing"], rtol=1e-9, atol=1e-9)


def test_pendulum_velocity_uses_the_boom_velocity() -> None:
    """The pendulum mass moves with the hip plus the small stance-leg CoM term (m_a / m_p) d(r u)."""
    dp_p, dp_a = forward_velocity(TABLE_V, 0.0, 0.0, 0.485, 0.0, 0.485, 0.4, -0.1, 0.0, 0.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(dp_p, [0.4, -0.1])
    np.testing.assert_allclose(dp_a, [0.4, -0.1])
    dp_p, _ = forward_velocity(TABLE_V, 0.0, 0.0, 0.485, 0.0, 0.485, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(dp_p, [TABLE_V.m_a_kg / TABLE_V.m_p_kg * TABLE_V.leg_com_at_l0_m, 0.0])
    dp_p, _ = forward_velocity(TABLE_IV, 0.0, 0.0, 0.5, 0.0, 0.5, 0.4, -0.1, 0.0, 1.0, 1.0, 0.0, 0.0)
    np.testing.assert_allclose(dp_p, [0.4, -0.1])  # mass at the foot: p_p is the hip


# -------------------------------------------------------------------------------------------- hand-computed
def test_standing_straight() -> None:
    r = TABLE_V
    lam = (8.88 * 0.485 + 0.70 * (0.485 - 0.24)) / 9.58  # m_t = 9.58 - 0.70, r(l0) = leg_com_at_l0_m
    assert lam == pytest.approx(4.4783 / 9.58, abs=1e-12)
    pose = forward(r, 1.0, 0.485, 0.0, 0.0, r.l0_m, 0.0, r.l0_m)
    np.testing.assert_allclose(pose.p_p, [0.0, lam], atol=1e-15)
    np.testing.assert_allclose(pose.p_a, [0.0, 0.485 - 0.24], atol=1e-15)
    np.testing.assert_allclose(pose.hip, [1.0, 0.485])
    np.testing.assert_allclose(pose.stance_foot, [1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(pose.swing_foot, [1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(pose.swing_foot_rel, [0.0, 0.0], atol=1e-15)
    assert pendulum_distance(r, r.l0_m) == pytest.approx(lam)
    assert leg_com_distance(r, 0.5) == pytest.approx(0.24 + 0.5 * 0.015)


def test_torso_only_pendulum_sits_at_the_hip() -> None:
    r = RobotParams(m_a_kg=1e-9)
    pose = forward(r, 0.0, 0.4, 0.05, 0.3, 0.45, -0.2, 0.4)
    np.testing.assert_allclose(pose.p_p, pose.hip - pose.stance_foot, atol=1e-9)


def test_leg_direction_and_length() -> None:
    np.testing.assert_allclose(leg_direction(0.0), [0.0, -1.0])
    np.testing.assert_allclose(leg_direction(np.pi / 2), [1.0, 0.0], atol=1e-15)  # foot forward
    assert leg_length(TABLE_V, 0.02, 0.03) == pytest.approx(0.475)


# ------------------------------------------------------------------------------------------------ limits
def test_out_of_range_ik_raises_naming_the_joint() -> None:
    hip_rel, far = np.array([0.0, 0.485]), np.array([0.0, 0.0])  # CoM at the stance foot: r = 0.485
    with pytest.raises(KinematicsError, match=r"left_leg: required leg length 0\.975 m .*\[0\.33, 0\.53\]"):
        swing_leg_ik(TABLE_V, hip_rel, far, side="left")
    with pytest.raises(KinematicsError, match="swing_leg"):
        swing_leg_ik(TABLE_V, hip_rel, [0.0, 0.485 - 0.1])  # r = 0.1 -> l = 0.205 < leg_min_m
    with pytest.raises(KinematicsError, match=r"right_leg: .*\(1 of 2 samples\)"):
        swing_leg_ik(TABLE_V, hip_rel, [[0.0, 0.25], far], side="right")


def test_clamp() -> None:
    hip_rel = np.array([0.0, 0.485])
    ik = swing_leg_ik(TABLE_V, hip_rel, [[0.1, 0.0], [0.0, 0.25], [0.0, 0.485 - 0.1]], clamp=True)
    np.testing.assert_allclose(ik.length_m, [0.53, 0.475, 0.33])
    np.testing.assert_array_equal(ik.clamped, [True, False, True])
    assert ik.hip_rad[0] == pytest.approx(np.arctan2(0.1, 0.485))


def test_rigid_com_ik() -> None:
    r = RIGID_COM
    pose = forward(r, 0.0, 0.485, 0.1, 0.0, r.l0_m, 0.3, 0.4)
    ik = swing_leg_ik(r, pose.hip - pose.stance_foot, pose.p_a, 0.1)
    assert ik.hip_rad == pytest.approx(0.3) and ik.length_m == r.l0_m  # length undetermined -> l0
    with pytest.raises(KinematicsError, match=r"swing_leg: .*leg_com_at_l0_m = 0\.24"):
        swing_leg_ik(r, [0.0, 0.485], [0.0, 0.0])
    assert swing_leg_ik(r, [0.0, 0.485], [0.0, 0.0], clamp=True).clamped


# ------------------------------------------------------------------------------------------------ batches
def test_batches_broadcast() -> None:
    r = TABLE_V
    hips = np.linspace(-0.5, 0.5, 5)
    pose = forward(r, 0.0, 0.45, 0.0, hips, 0.45, -hips, 0.4)
    for v in vars(pose).values():
        assert v.shape == (5, 2)
    ik = swing_leg_ik(r, pose.hip - pose.stance_foot, pose.p_a)
    np.testing.assert_allclose(ik.hip_rad, -hips, atol=ATOL)
    assert ik.length_m.shape == ik.clamped.shape == (5,)

    grid = np.linspace(-0.3, 0.3, 12).reshape(3, 4)
    lens = np.linspace(0.35, 0.5, 4)  # (4,) broadcasts against (3, 4)
    pose = forward(r, grid, 0.45, 0.05, grid, lens, 0.2, lens)
    assert pose.p_p.shape == pose.hip.shape == (3, 4, 2)
    phi, length = stance_leg_from_pendulum(r, pose.p_p)
    np.testing.assert_allclose(phi, grid + 0.05, atol=ATOL)
    np.testing.assert_allclose(length, np.broadcast_to(lens, (3, 4)), atol=ATOL)
    ik = swing_leg_ik(r, pose.hip - pose.stance_foot, pose.p_a, 0.05)
    np.testing.assert_allclose(ik.length_m, np.broadcast_to(lens, (3, 4)), atol=ATOL)
    dp_p, dp_a = forward_velocity(r, 0.05, grid, lens, 0.2, lens, 0.1, 0.0, 0.0, grid, 0.0, 1.0, 0.1)
    assert dp_p.shape == dp_a.shape == (3, 4, 2)
    d_hip, d_len = swing_leg_ik_velocity(r, pose.hip - pose.stance_foot, pose.p_a, [0.1, 0.0], dp_a,
                                         0.05, 0.0)
    assert d_hip.shape == d_len.shape == (3, 4)
    np.testing.assert_allclose(d_hip, 1.0)
    np.testing.assert_allclose(d_len, 0.1)


def test_scalars() -> None:
    pose = forward(TABLE_V, 0.0, 0.485, 0.0, 0.1, 0.45, -0.1, 0.45)
    assert pose.p_a.shape == (2,)
    ik = swing_leg_ik(TABLE_V, pose.hip - pose.stance_foot, pose.p_a)
    assert np.ndim(ik.hip_rad) == 0 and np.ndim(ik.clamped) == 0
