"""sim_bridge.urdf: the URDF on /robot_description is the MuJoCo model's robot -- the same links, masses,
inertias, joint frames ("link lengths"), axes and limits."""

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from sim_bridge.sim import WalkerSim
from sim_bridge.urdf import BOOM_LIMIT_M


@pytest.fixture(scope="module")
def model_and_urdf():
    sim = WalkerSim()
    return sim.model, ET.fromstring(sim.urdf().split("?>", 1)[1])


def name(model, kind, i):
    return mujoco.mj_id2name(model, kind, i)


def floats(text):
    return np.array([float(v) for v in text.split()])


def test_every_body_is_a_link_with_its_mass_centre_and_inertia(model_and_urdf):
    model, robot = model_and_urdf
    links = {link.get("name"): link for link in robot.findall("link")}
    for b in range(1, model.nbody):
        link = links[name(model, mujoco.mjtObj.mjOBJ_BODY, b)]
        inertial = link.find("inertial")
        assert float(inertial.find("mass").get("value")) == pytest.approx(model.body_mass[b], rel=1e-8)
        assert floats(inertial.find("origin").get("xyz")) == pytest.approx(model.body_ipos[b], abs=1e-9)
        inertia = inertial.find("inertia")
        assert [float(inertia.get(k)) for k in ("ixx", "iyy", "izz")] == pytest.approx(model.body_inertia[b])
    total = sum(float(m.get("value")) for m in robot.iter("mass"))
    assert total == pytest.approx(float(model.body_mass[1:].sum()))  # the massless frames add nothing
    assert set(links) == {"world", "torso__boom_x", "torso__boom_z"} | {
        name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, model.nbody)}


def test_every_joint_has_the_models_frame_axis_and_limits(model_and_urdf):
    model, robot = model_and_urdf
    joints = {j.get("name"): j for j in robot.findall("joint")}
    assert set(joints) == {name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)}
    parent_of = {j.find("child").get("link"): j.find("parent").get("link") for j in joints.values()}
    for j in range(model.njnt):
        urdf = joints[name(model, mujoco.mjtObj.mjOBJ_JOINT, j)]
        body = model.jnt_bodyid[j]
        assert floats(urdf.find("axis").get("xyz")) == pytest.approx(model.jnt_axis[j])
        kind = {int(mujoco.mjtJoint.mjJNT_HINGE): ("revolute", "continuous"),
                int(mujoco.mjtJoint.mjJNT_SLIDE): ("prismatic",)}[int(model.jnt_type[j])]
        assert urdf.get("type") in kind
        first = j == min(k for k in range(model.njnt) if model.jnt_bodyid[k] == body)
        # the body's frame in its parent's: the link lengths (the shin's 0.485 m, the hips' 0.06 m)
        want = model.body_pos[body] if first else np.zeros(3)
        assert floats(urdf.find("origin").get("xyz")) == pytest.approx(want, abs=1e-9)
        limit = urdf.find("limit")
        if model.jnt_limited[j]:
            assert [float(limit.get("lower")), float(limit.get("upper"))] == pytest.approx(model.jnt_range[j])
        elif urdf.get("type") == "prismatic":
            assert float(limit.get("upper")) == BOOM_LIMIT_M
    # one tree from the world: every link but the world has one parent, and following them ends there
    for link in parent_of:
        seen = {link}
        while link != "world":
            link = parent_of[link]
            assert link not in seen
            seen.add(link)
    assert floats(joints["left_spring"].find("origin").get("xyz"))[2] == pytest.approx(-0.485)
