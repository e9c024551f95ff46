"""/walker/markers (issue 18 item 5): the robot drawn where the MuJoCo model has it, the swing path on the
plan's constraint (seed 1 eq 10), and the viz node publishing frames from a running stream."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from gait.params import RobotParams
from msgs_py.joints import JointSample, encode_joint_state
from msgs_py.records import StepSummary, WalkerPlan, WalkerState
from msgs_py.topics import JOINT_STATES, MARKERS, MARKERS_QOS, PLAN, PLAN_QOS, STATE, STEPS, STEPS_QOS
from msgs_py.typed import message_class, to_msg
from nodes._convert import step_plan
from sim_bridge.sim import WalkerSim
from viz.markers import marker_array
from viz.scene import foot, scene, swing_path
from walker_config import load_yaml, params_file

ROBOT = load_yaml(RobotParams, params_file("robot.yaml"))
JOINTS = ("boom_x", "boom_z", "boom_pitch", "left_hip", "left_leg", "left_spring", "right_hip", "right_leg",
          "right_spring")


@pytest.fixture(scope="module")
def sim():
    return WalkerSim()


@settings(max_examples=40, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-0.1, 0.1), st.floats(-0.6, 0.6), st.floats(-0.6, 0.6),
       st.floats(-0.1, 0.04), st.floats(0.0, 0.07))
def test_the_feet_are_drawn_where_the_model_has_them(sim, x, pitch, hip_l, hip_r, leg, spring):
    q = {"boom_x": x, "boom_z": 0.45, "boom_pitch": pitch, "left_hip": hip_l, "right_hip": hip_r,
         "left_leg": leg, "right_leg": -leg / 2, "left_spring": spring, "right_spring": spring / 3}
    for j, v in q.items():
        sim.data.qpos[sim._qadr[j]] = v
    mujoco.mj_kinematics(sim.model, sim.data)
    for side in ("left", "right"):
        want = sim.data.site_xpos[sim._foot_site[side]]
        assert foot(ROBOT, q, side) == pytest.approx((want[0], want[2]), abs=1e-9), side


def _plan(**kw) -> WalkerPlan:
    return WalkerPlan(stamp_sec=1, step_index=3, stance_left=True, target_speed_mps=0.3, theta_iii_rad=0.2,
                      c1_xx=0.5, c1_xz=0.1, b1_x=-0.1, c1_zz=0.0, b1_z=0.2,
                      c2_xx=0.7, c2_zx=0.05, b2_x=0.02, c2_zz=0.0, b2_z=0.22,
                      c3_xx=1.2, c3_xz=-0.1, b3_x=0.1, c3_zz=0.0, b3_z=0.18, liftoff_lean_rad=0.15,
                      stride_m=0.3, **kw)


def test_the_swing_path_is_the_constraint_of_each_swing_phase():
    plan = _plan()
    sp = step_plan(plan)
    path = swing_path(plan, 0.45, -0.15, 0.3, n=31)
    for k, (x, z) in enumerate(path):
        lean = -0.15 + 0.45 * k / 30
        p_p = np.array([0.45 * math.sin(lean), 0.45 * math.cos(lean)])
        phase = 0 if lean < 0 else 1 if lean < 0.2 else 2
        want = sp.C[phase] @ p_p + sp.B[phase]  # eq (10), as the swing generator applies it
        assert (x, z) == pytest.approx(tuple(want), abs=1e-12)


def test_a_frame_has_every_part_and_the_spring_colour_follows_its_load():
    q = dict.fromkeys(JOINTS, 0.0) | {"boom_z": 0.47, "left_spring": 0.08}
    state = WalkerState(stance_left=True, x_p_m=-0.05, z_p_m=0.44)
    shapes = {s.ns: s for s in scene(ROBOT, q, state=state, plan=_plan(), speed_mps=0.31,
                                     last_step=StepSummary(index=4, midstance_speed_mps=0.305))}
    assert set(shapes) == {"torso", "legs", "springs/left", "springs/right", "feet", "footholds",
                           "swing_path", "speed"}
    assert shapes["springs/left"].colour[:3] == (1.0, 0.0, 0.0)  # fully compressed: red
    assert shapes["springs/right"].colour[:3] == (0.0, 1.0, 0.0)  # unloaded: green
    (stance, planned) = shapes["footholds"].points
    assert planned[0] - stance[0] == pytest.approx(0.3)  # the plan's stride ahead
    assert shapes["speed"].text == "target 0.300 m/s\nnow 0.310 m/s\nstep 4: 0.305 m/s"
    msg = marker_array(list(shapes.values()), "world", to_msg(state).stamp)
    assert len(msg.markers) == 8 and all(m.header.frame_id == "world" for m in msg.markers)
    assert {m.type for m in msg.markers} >= {Marker.CUBE, Marker.LINE_LIST, Marker.SPHERE_LIST,
                                            Marker.TEXT_VIEW_FACING}


def test_without_a_state_or_plan_only_the_robot_is_drawn():
    q = dict.fromkeys(JOINTS, 0.0) | {"boom_z": 0.47}
    assert {s.ns for s in scene(ROBOT, q)} == {"torso", "legs", "springs/left", "springs/right", "feet"}


def test_the_viz_node_draws_frames_from_the_streams(ros):
    from viz.node import Viz

    viz = ros.add(Viz(context=ros.context))
    frames = []
    ros.node.create_subscription(MarkerArray, MARKERS, frames.append, MARKERS_QOS)
    js = ros.node.create_publisher(JointState, JOINT_STATES, 10)
    state = ros.node.create_publisher(message_class(WalkerState), STATE, 10)
    plan = ros.node.create_publisher(message_class(WalkerPlan), PLAN, PLAN_QOS)
    steps = ros.node.create_publisher(message_class(StepSummary), STEPS, STEPS_QOS)
    plan.publish(to_msg(_plan()))  # transient local: the node gets it whenever it joins
    q = dict.fromkeys(JOINTS, 0.0) | {"boom_z": 0.47, "boom_x": 1.25}
    assert ros.spin_until(lambda: js.get_subscription_count() and state.get_subscription_count())

    def fed():
        steps.publish(to_msg(StepSummary(index=2, midstance_speed_mps=0.29)))  # volatile: until heard
        js.publish(encode_joint_state(JointSample(5, 0, q, dict.fromkeys(q, 0.0))))
        state.publish(to_msg(WalkerState(stamp_sec=5, stance_left=True, x_p_m=-0.05, z_p_m=0.44,
                                         dx_p_mps=0.27)))
        return viz.last_step is not None and any(len(f.markers) == 8 for f in frames)

    assert ros.spin_until(fed, timeout=30), (viz.frames, [len(f.markers) for f in frames[-3:]])
    frames.clear()
    assert ros.spin_until(lambda: frames)  # a frame drawn with the step summary in
    full = frames[-1]
    torso = next(m for m in full.markers if m.ns == "torso")
    assert torso.pose.position.x == pytest.approx(1.25)
    text = next(m for m in full.markers if m.ns == "speed").text
    assert text == "target 0.300 m/s\nnow 0.270 m/s\nstep 2: 0.290 m/s"  # no /odom: the estimated speed
    assert viz.rejected == {}
