"""State estimation: stance from spring contact (with hysteresis), model state over the stance foot."""

import numpy as np
import pytest

from gait.estimator import StateEstimator
from gait.kinematics import forward, leg_length
from gait.params import RobotParams

R = RobotParams()


def sample(left_hip=0.2, right_hip=-0.2, left_spring=0.0, right_spring=0.0, left_leg=0.0, right_leg=0.0):
    pos = {"boom_x": 1.0, "boom_z": 0.45, "boom_pitch": 0.0, "left_hip": left_hip, "right_hip": right_hip,
           "left_leg": left_leg, "right_leg": right_leg, "left_spring": left_spring,
           "right_spring": right_spring}
    return pos, {}


def test_single_support_frames_the_state_on_the_loaded_foot():
    est = StateEstimator(R)
    pos, vel = sample(right_spring=0.01)
    s = est.update(pos, vel)
    assert not s.stance_left and s.contact_right and not s.contact_left
    pose = forward(R, 1.0, 0.45, 0.0, -0.2, leg_length(R, 0.0, 0.01), 0.2, leg_length(R, 0.0, 0.0))
    assert np.allclose(s.p_p, pose.p_p) and np.allclose(s.p_a, pose.p_a)
    assert s.stance_foot_x == pytest.approx(1.0 + leg_length(R, 0.0, 0.01) * np.sin(-0.2))
    assert s.rear_foot_x > s.stance_foot_x  # the left (swing) foot is ahead here


def test_double_support_stands_on_the_front_foot():
    est = StateEstimator(R)
    s = est.update(*sample(left_hip=0.25, right_hip=-0.25, left_spring=0.01, right_spring=0.01))
    assert s.double_support and s.stance_left  # left foot forward
    assert s.p_p[0] < 0  # the pendulum is behind its new stance foot


def test_contact_hysteresis_and_airborne():
    est = StateEstimator(R, contact_on_m=0.002, contact_off_m=0.001)
    est.update(*sample(left_spring=0.003))
    s = est.update(*sample(left_spring=0.0015))  # between off and on: still down
    assert s.contact_left and s.stance_left
    s = est.update(*sample(left_spring=0.0005))
    assert not s.contact_left and s.airborne and s.stance_left  # keeps the last stance leg


def test_missing_joint_is_named():
    pos, vel = sample()
    del pos["right_leg"]
    with pytest.raises(ValueError, match="'right_leg': no position"):
        StateEstimator(R).update(pos, vel)
    with pytest.raises(ValueError, match="contact_off_m"):
        StateEstimator(R, contact_on_m=0.001, contact_off_m=0.002)


NONE, RIGHT = (False, False), (False, True)  # (left, right) contact


@pytest.mark.parametrize("missing, contact, stance", [
    ("left_spring", NONE, "left"), ("right_spring", NONE, "left"), ("left_leg", RIGHT, "left"),
    ("right_leg", RIGHT, "left"), ("boom_x", RIGHT, "left"), ("left_hip", RIGHT, "left"),
    ("right_hip", RIGHT, "left"), ("boom_z", RIGHT, "right"), ("boom_pitch", RIGHT, "right"),
    (None, RIGHT, "right")])
def test_a_missing_joint_leaves_what_the_sample_had_up_to_it(missing, contact, stance):
    """The hysteresis and the stance leg take what a sample had up to the missing joint: the springs
    (left, right), then legs, hips, boom_z; a missing boom_pitch counts as 0."""
    pos, vel = sample(right_spring=0.01)
    pos.pop(missing, None)
    est = StateEstimator(R)
    if missing in (None, "boom_pitch"):
        est.update(pos, vel)
    else:
        with pytest.raises(ValueError, match=f"'{missing}': no position"):
            est.update(pos, vel)
    assert (est.contact["left"], est.contact["right"]) == contact and est.stance == stance
