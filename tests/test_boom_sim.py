"""The radial boom in the simulator (sim_bridge.boom, WalkerSim(boom="radial")): the model, its mass, its
keyframes, the planar sensors and truth, set_state, and the slides left bit-identical; one slow trial
through the graph."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import run_json
from hypothesis import given, settings
from hypothesis import strategies as st

mujoco = pytest.importorskip("mujoco")
from gait.boom import BoomReading  # noqa: E402
from gait.terrain import Terrain  # noqa: E402
from sim_bridge.boom import BOOM_JOINTS, RadialBoom  # noqa: E402
from sim_bridge.sim import SCENE, SENSED_JOINTS, WalkerSim  # noqa: E402

LEGS = [j for j in SENSED_JOINTS if not j.startswith("boom_")]
BOOM_BODIES = ("boom_turret", "boom_arm", "boom_flex", "boom_counterweight", "boom_end", "boom_carriage")


@pytest.fixture(scope="module")
def radial():
    return WalkerSim(boom="radial", keyframe="ready")


def _q(sim, joint: str) -> int:
    return int(sim.model.jnt_qposadr[sim.model.joint(joint).id])


def _v(sim, joint: str) -> int:
    return int(sim.model.jnt_dofadr[sim.model.joint(joint).id])


def test_the_radial_model_has_the_boom_joints_and_the_robots_names(radial):
    m = radial.model
    joints = {m.joint(j).name for j in range(m.njnt)}
    assert joints == set(BOOM_JOINTS) | {"boom_pitch"} | set(LEGS)  # no boom_x, no boom_z
    slides = mujoco.MjModel.from_xml_path(str(SCENE))
    def names(model, kind, n):
        return [mujoco.mj_id2name(model, kind, i) for i in range(n)]

    act, sensor = mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_SENSOR
    assert names(m, act, m.nu) == names(slides, act, slides.nu)
    assert names(m, sensor, m.nsensor) == [n for n in names(slides, sensor, slides.nsensor)
                                           if not n.startswith(("boom_x", "boom_z"))]
    for a in range(m.nu):  # each actuator still drives its own joint
        assert m.joint(int(m.actuator_trnid[a, 0])).name == m.actuator(a).name
    # the robot's own joints kept their parameters
    for j in ["boom_pitch", *LEGS]:
        for field in ("jnt_stiffness", "jnt_range", "jnt_axis"):
            np.testing.assert_array_equal(getattr(m, field)[m.joint(j).id],
                                          getattr(slides, field)[slides.joint(j).id])


@pytest.mark.parametrize("boom", [RadialBoom(), RadialBoom(compliance=False, radial_mount=False)],
                         ids=["default", "rigid"])
def test_the_radial_model_steps_from_each_keyframe_without_warnings(boom):
    sim = WalkerSim(boom="radial", boom_model=boom, keyframe="ready")
    for key in ("ready", "standing"):
        sim.reset(key)
        sim.step(4000)  # 2 s standing
        assert not any(w.number for w in sim.data.warning)
        assert np.all(np.isfinite(sim.data.qpos)) and np.all(np.isfinite(sim.data.qvel))
        assert sim.torso_height() > 0.44  # still standing


def test_the_arms_mass_is_what_the_parameters_say(radial):
    m, boom = radial.model, radial.boom_model
    bodies = [m.body(b).id for b in BOOM_BODIES]
    assert sum(float(m.body_mass[b]) for b in bodies) == pytest.approx(boom.arm_kg, abs=1e-9)
    assert float(m.body_subtreemass[m.body("torso").id]) == pytest.approx(10.28, abs=1e-9)  # the robot's own
    # bars: 2 tubes of 32 x 2 mm 6061 over 1.8 m
    area = math.pi * (0.016 ** 2 - 0.014 ** 2)
    assert boom.bars_kg == pytest.approx(2 * 2700 * area * 1.8, rel=1e-12)
    # static moment and inertia about the elevation axis (the x axis through the pivot), legs down
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    pivot = data.xpos[m.body("boom_turret").id]
    s = i = 0.0
    for b in bodies[1:]:  # the turret only yaws
        r = data.xipos[b] - pivot
        s += float(m.body_mass[b]) * -r[1]
        i += float(m.body_inertia[b][0]) + float(m.body_mass[b]) * (r[1] ** 2 + r[2] ** 2)
    assert s == pytest.approx(boom.static_moment_kgm, abs=1e-9)
    # (+ the few 1e-4 kg m^2 the end link, carriage and counterweight have of their own)
    assert i == pytest.approx(boom.elevation_inertia_kgm2, abs=1e-3)
    # the default counterweight makes the boom the robot's dynamically equivalent point mass, W == J
    assert boom.weight_equivalent_kg == pytest.approx(boom.inertia_equivalent_kg, abs=1e-12)
    assert RadialBoom(counterweight_kg=boom.static_counterweight_kg()).static_moment_kgm == pytest.approx(0.0)


def test_the_bending_mode_is_the_pinned_beams():
    boom = RadialBoom()
    ei, rho_a = boom.tube_ei_nm2, boom.density_kg_m3 * boom.tube_area_m2
    want = math.pi / (2 * boom.radius_m ** 2) * math.sqrt(ei / rho_a)  # f1 of a pinned-pinned beam
    assert boom.bending_frequency_hz == pytest.approx(want, rel=1e-12)
    assert 20 < boom.bending_frequency_hz < 30


@pytest.mark.parametrize("key", ["ready", "standing"])
def test_the_keyframes_hold_the_slides_pose(key):
    slides, radial = WalkerSim(keyframe=key), WalkerSim(boom="radial", keyframe=key)
    a, b = slides.sensors(), radial.sensors()
    for j in LEGS:
        assert b.position[j] == a.position[j]
    assert abs(radial.torso_height() - slides.torso_height()) < 1e-3
    assert b.position["boom_z"] == pytest.approx(a.position["boom_z"], abs=1e-12)
    assert b.position["boom_x"] == 0.0 and b.position["boom_pitch"] == 0.0
    np.testing.assert_array_equal(radial.data.ctrl, slides.data.ctrl)
    q = radial.data.qpos
    theta = math.asin((a.position["boom_z"] - 0.47) / 1.8)
    assert q[_q(radial, "boom_elevation")] == pytest.approx(theta, abs=1e-12)
    assert q[_q(radial, "boom_level")] == -q[_q(radial, "boom_elevation")]  # the end link level


def test_the_sensors_are_planar_and_from_the_encoders(radial):
    """A known yaw and elevation (and rates) give boom_x = R psi, boom_z = H + R sin(theta): gait.boom."""
    sim = radial
    sim.reset("ready")
    d = sim.data
    psi, theta, pitch = 0.1, 0.01, 0.002
    d.qpos[_q(sim, "boom_yaw")], d.qpos[_q(sim, "boom_elevation")] = psi, theta
    d.qpos[_q(sim, "boom_level")], d.qpos[_q(sim, "boom_pitch")] = -theta, pitch
    d.qvel[_v(sim, "boom_yaw")], d.qvel[_v(sim, "boom_elevation")] = 0.2, -0.05
    mujoco.mj_forward(sim.model, d)
    s = sim.sensors()
    assert s.position["boom_x"] == pytest.approx(1.8 * psi, abs=1e-12)
    assert s.position["boom_z"] == pytest.approx(0.47 + 1.8 * math.sin(theta), abs=1e-12)
    assert s.position["boom_pitch"] == pytest.approx(pitch, abs=1e-15)
    assert s.velocity["boom_x"] == pytest.approx(1.8 * 0.2, abs=1e-12)
    assert s.velocity["boom_z"] == pytest.approx(1.8 * math.cos(theta) * -0.05, abs=1e-12)
    assert list(s.position) == list(SENSED_JOINTS) and list(s.velocity) == list(SENSED_JOINTS)
    r = sim.boom_reading()
    assert r == BoomReading(psi, theta, pitch, 0.2, -0.05, 0.0)
    assert sim.boom_geometry.planar(r) == ((s.position["boom_x"], s.position["boom_z"], pitch),
                                           (s.velocity["boom_x"], s.velocity["boom_z"], 0.0))
    # the unrolled truth: x the arc length, y 0, z the height; the pitch alone
    pos, vel = sim.torso_pose()
    assert pos[0] == pytest.approx(1.8 * psi, abs=1e-9) and pos[1] == 0.0
    assert pos[2] == pytest.approx(s.position["boom_z"], abs=1e-9) == sim.torso_height()
    assert vel[0] == pytest.approx(1.8 * 0.2, rel=1e-9) and vel[1] == 0.0
    assert vel[2] == pytest.approx(s.velocity["boom_z"], abs=1e-9)
    np.testing.assert_allclose(sim.torso_orientation(), [math.cos(pitch / 2), 0, -math.sin(pitch / 2), 0],
                               atol=1e-9)
    # the hip is in the world where the boom's geometry puts it
    hip = d.xpos[sim._torso]
    c = math.cos(theta)
    np.testing.assert_allclose(hip, [1.8 * c * math.sin(psi), 1.8 - 1.8 * c * math.cos(psi),
                                     0.47 + 1.8 * math.sin(theta)], atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-3.0, 3.0), z=st.floats(0.40, 0.52), pitch=st.floats(-0.05, 0.05),
       xd=st.floats(-1.0, 1.0), zd=st.floats(-0.5, 0.5), pd=st.floats(-1.0, 1.0))
def test_set_state_round_trips_the_planar_values(radial, x, z, pitch, xd, zd, pd):
    legs = {"left_hip": 0.2, "left_leg": 0.01, "left_spring": 0.004, "right_hip": -0.2, "right_leg": 0.0,
            "right_spring": 0.003}
    position = {"boom_x": x, "boom_z": z, "boom_pitch": pitch, **legs}
    velocity = {"boom_x": xd, "boom_z": zd, "boom_pitch": pd, **dict.fromkeys(legs, 0.1)}
    radial.set_state(position, velocity)
    s = radial.sensors()
    for j in SENSED_JOINTS:
        assert s.position[j] == pytest.approx(position[j], abs=1e-12), j
        assert s.velocity[j] == pytest.approx(velocity[j], abs=1e-12), j
    assert radial.data.qpos[_q(radial, "boom_level")] == -radial.data.qpos[_q(radial, "boom_elevation")]


def test_set_state_keeps_what_it_is_not_given_and_refuses_the_unreachable(radial):
    radial.reset("ready")
    radial.set_state({"boom_x": 0.9})
    s = radial.sensors()
    assert s.position["boom_x"] == pytest.approx(0.9) and s.position["boom_z"] == pytest.approx(0.465251)
    with pytest.raises(ValueError, match="out of reach"):
        radial.set_state({"boom_z": 3.0})
    with pytest.raises(ValueError, match="not a joint"):
        radial.set_state({"boom_yaw": 0.1})
    with pytest.raises(ValueError, match="nan"):
        radial.set_state({"boom_x": math.nan})


def test_a_push_acts_along_the_path(radial):
    """Far round the circle (psi = 1 rad), a forward push moves the hip along the tangent: boom_x grows,
    the hip stays on its circle."""
    radial.reset("ready")
    radial.set_state({"boom_x": 1.8})  # psi = 1 rad
    radial.push(40.0, 0.1)
    radial.step(200)
    s = radial.sensors()
    assert s.position["boom_x"] > 1.8 and s.velocity["boom_x"] > 0.05
    hip = radial.data.xpos[radial._torso]
    radius = math.hypot(hip[0], hip[1] - 1.8)
    assert abs(radius - 1.8 * math.cos(radial.boom_reading().elevation)) < 0.01  # the carriage's few mm


def test_the_radial_boom_refuses_what_it_cannot_be():
    with pytest.raises(ValueError, match="circle"):
        WalkerSim(boom="radial", terrain=Terrain.parse("stairs:0.02:3"))
    with pytest.raises(ValueError, match="one of slides, radial"):
        WalkerSim(boom="hoist")
    with pytest.raises(ValueError, match="slides have none"):
        WalkerSim(boom_model=RadialBoom())
    with pytest.raises(ValueError, match="radius_m"):
        RadialBoom(radius_m=0.0)
    with pytest.raises(ValueError, match="wall"):
        RadialBoom(tube_od_m=0.01, tube_wall_m=0.006)


def test_the_urdf_is_the_planar_robots(radial):
    """/joint_states stay planar (boom_x, boom_z), so /robot_description is the slides model's."""
    assert radial.urdf() == WalkerSim().urdf()


def test_the_slides_step_exactly_as_the_scene_xml():
    """boom="slides" is the model of scene.xml untouched: a stepped run equals raw MuJoCo's, bit for bit."""
    sim = WalkerSim(boom="slides", keyframe="ready")
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("ready").id)
    mujoco.mj_forward(model, data)
    sim.command(effort={"left_hip": 3.0, "right_hip": -2.0}, position={"left_leg": 0.01})
    data.ctrl[:] = sim.data.ctrl
    for _ in range(3):
        sim.step(500)
        for _ in range(500):
            mujoco.mj_step(model, data)
        np.testing.assert_array_equal(sim.data.qpos, data.qpos)
        np.testing.assert_array_equal(sim.data.qvel, data.qvel)
    assert WalkerSim().boom == "slides" and WalkerSim().boom_model is None


def test_the_slides_boom_reading_is_the_default_booms_encoders():
    sim = WalkerSim(keyframe="ready")
    sim.set_state({"boom_x": 0.36, "boom_z": 0.47}, {"boom_x": 0.3})
    r = sim.boom_reading()
    assert r.yaw == pytest.approx(0.2) and r.elevation == pytest.approx(0.0)
    assert r.yaw_rate == pytest.approx(1 / 6)


def test_the_controller_walks_the_radial_boom_in_a_batch_trial():
    """trials.batch on the radial boom: no fall, no contact event, the target speed within 0.03 m/s (the
    steady steps of 8 s; bench/bench_boom.py measures 30 s through the graph)."""
    from gait.params import ContactParams, GaitParams, RobotParams, SwingParams
    from gait.steps import mean_sd, steady_speeds
    from trials.batch import run_trial

    gait = dataclasses.replace(GaitParams(), target_speed_mps=0.3)
    result = run_trial(RobotParams(), gait, SwingParams(), duration_s=8.0, contact=ContactParams(),
                       boom="radial")
    assert not result.fell and not result.contact_events
    mean, _ = mean_sd(steady_speeds(result.steps))
    assert abs(mean - 0.3) < 0.03
    assert result.as_dict()["boom"] == "radial"


def test_walker_trial_passes_the_boom_to_the_simulated_plant_and_refuses_it_on_the_robot(tmp_path, capsys):
    from pathlib import Path

    from trials.cli import main
    from trials.trial import GraphTrialConfig, bridge_command, graph_command

    def cfg(**kw):
        return GraphTrialConfig(speed=0.3, duration_s=5.0, sim_params=Path("/p/sim.yaml"), **kw)

    assert bridge_command(cfg(boom="radial"))[-2:] == ["-p", "boom:=radial"]
    assert "boom:=radial" not in bridge_command(cfg()) and "boom:=slides" not in bridge_command(cfg())
    assert graph_command(cfg(boom="radial", composed=True))[-2:] == ["-p", "boom:=radial"]  # composed bridge
    # the emulated robot's plant (hardware_bridge.emulator.emulated_plant), not the sim bridge's parameter
    emulated = bridge_command(cfg(boom="radial", robot="can-emulated"))
    assert "emulate_boom:=radial" in emulated and "boom:=radial" not in emulated
    assert "emulate_boom:=slides" not in bridge_command(cfg(robot="can-emulated"))
    with pytest.raises(ValueError, match="the robot's boom is the one it is on"):
        cfg(boom="radial", robot="can")
    for extra, said in ((["--robot", "can"], "the robot's is the one it is on"),
                        (["--terrain", "stairs:0.03:2"], "radial robot walks on a circle")):
        argv = ["trial", "--boom", "radial", "--duration", "1", "--out", str(tmp_path / "t"), *extra]
        assert main(argv) == 2
        assert said in capsys.readouterr().err
    from sim_bridge.bridge_node import SimBridgeParams
    from walker_config import ParamError

    assert SimBridgeParams(boom="radial").boom == "radial"
    with pytest.raises(ParamError, match="not on the radial boom"):
        SimBridgeParams(boom="radial", terrain="stairs:0.03:2")


def test_the_replay_rebuilds_the_trials_boom():
    from trials.replay import sim_setup

    assert sim_setup({"boom": "radial"})["boom"] == "radial"
    assert sim_setup({})["boom"] == "slides"  # a trial recorded before the boom was


@pytest.mark.slow  # the bridge, the graph and the recorder as processes (as tests/test_trial_graph.py)
def test_a_radial_trial_walks_through_the_graph(repo_root, tmp_path):
    report = run_json(repo_root, "-m", "trials.cli", "trial", "--boom", "radial", "--speed", "0.3",
                      "--duration", "8", "--no-record", "--json", "--out", str(tmp_path / "t"), timeout_s=300)
    assert report["boom"] == "radial" and report["fell"] is False
    assert abs(report["steady_mean_speed"] - 0.3) < 0.03, report["steps"]
    assert report["diagnostics"]["/sim_bridge"]["boom"] == "radial"
