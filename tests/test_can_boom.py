"""The radial boom on the CAN side (issue 19, item 4): the sensor board sends the encoders' angles, the bridge
turns each period's into the planar boom_x, boom_z, boom_pitch (gait.boom.BoomGeometry.planar, can.yaml
``sensors: boom:``), the emulator makes them from the plant's planar state (BoomGeometry.reading), and
``walker can calibrate boom`` measures the geometry from three poses.

The in-process runs use virtual channels of their own (python-can's virtual buses are shared by channel name
within a process); each is synchronous, bounded by deadlines, never by a sleep.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import json
import math
import re
import sys
from pathlib import Path

import pytest
import test_can_core
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from test_can_core import BOUND_S, can_config

from gait.boom import BoomGeometry
from hardware_bridge import cli
from hardware_bridge.bridge_node import BoomOdometry
from hardware_bridge.config import BoomConfig, from_dict, load_can_config
from hardware_bridge.core import SENSOR, BridgeCore
from hardware_bridge.emulator import Fault, RobotEmulator, emulated_plant
from hardware_bridge.protocols.sensors import SensorBoard
from hardware_bridge.safety import State
from sim_bridge.sim import WalkerSim
from walker_config import ParamError, from_mapping, param_specs
from walker_config import can_config as shipped_can_yaml

rig = test_can_core.rig  # the emulator and an opened core, closed after each test

URAD = 1e-6  # one LSB of the board's angles and rates
#: a boom unlike the defaults in every field but torso_sign (which calibrate keeps as configured)
TRUE_BOOM = BoomGeometry(radius_m=1.6, pivot_height_m=0.52, yaw_zero=0.3, elevation_zero=0.2,
                         torso_zero=0.05, yaw_sign=-1, elevation_sign=-1, torso_sign=1)
ODD_BOOM = dataclasses.replace(TRUE_BOOM, torso_sign=-1, yaw_zero=-2.5)


def with_boom(cfg, boom: BoomGeometry):
    return dataclasses.replace(cfg, sensors=dataclasses.replace(cfg.sensors, boom=boom))


def board_frames(boom: BoomGeometry, position, velocity, springs=(0.0, 0.0)):
    """The board's answer to a SYNC with the hip at the planar ``position`` moving at ``velocity``."""
    r = boom.reading(position, velocity)
    board = SensorBoard()
    angles = {"boom_yaw": r.yaw, "boom_elevation": r.elevation, "torso_pitch": r.torso,
              "left_spring": springs[0], "right_spring": springs[1]}
    rates = {"boom_yaw": r.yaw_rate, "boom_elevation": r.elevation_rate, "torso_pitch": r.torso_rate,
             "left_spring": 0.0, "right_spring": 0.0}
    return board, board.encode(angles, rates)


def half_lsb(boom: BoomGeometry, z: float) -> tuple[float, float, float]:
    """Half an LSB of x, z, pitch at the height ``z``: a decoded angle is within URAD / 2 of the true one."""
    theta = math.asin((z - boom.pivot_height_m) / boom.radius_m)
    tiny = 1e-12
    return (boom.radius_m * URAD / 2 + tiny, boom.radius_m * math.cos(theta) * URAD / 2 + 1e-12 + tiny,
            URAD / 2 + tiny)


# -- the conversion ----------------------------------------------------------------------------------------
geometries = st.builds(
    BoomGeometry, radius_m=st.floats(0.8, 3.0), pivot_height_m=st.floats(0.3, 0.8),
    yaw_zero=st.floats(-3.0, 3.0), elevation_zero=st.floats(-0.5, 0.5), torso_zero=st.floats(-0.5, 0.5),
    yaw_sign=st.sampled_from([1, -1]), elevation_sign=st.sampled_from([1, -1]),
    torso_sign=st.sampled_from([1, -1]))


SHIPPED = can_config("test_can_boom")  # never opened: the frames are handed over as the collect would


@settings(max_examples=200, deadline=None)
@given(geometries, st.floats(-30.0, 30.0), st.floats(0.1, 0.8), st.floats(-0.5, 0.5),
       st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-5.0, 5.0)))
def test_the_bridge_turns_a_periods_angles_into_the_planar_boom_within_the_lsb(boom, x, z, pitch, rates):
    """Planar -> the encoders (BoomGeometry.reading, as the emulator sends them) -> the board's frames -> the
    bridge's planar joints: within half an LSB of the angles (R x 0.5 um in x and z at 1 urad)."""
    core = BridgeCore(with_boom(SHIPPED, boom), 0.002)
    board, frames = board_frames(boom, (x, z, pitch), rates)
    answered = core._take_all([(SENSOR, board.decode(f)) for f in frames])
    assert answered[SENSOR] == 4 and core.board_fault == ""
    tol = half_lsb(boom, z)
    for name, truth, t in zip(("boom_x", "boom_z", "boom_pitch"), (x, z, pitch), tol, strict=True):
        assert abs(core.sensor_position[name] - truth) <= t, name
    # rates: half an LSB of each rate, and z_dot = R cos(theta) theta_dot through the angle's LSB too
    xd, zd, pd = rates
    assert abs(core.sensor_velocity["boom_x"] - xd) <= boom.radius_m * URAD / 2 + 1e-9
    assert abs(core.sensor_velocity["boom_z"] - zd) <= boom.radius_m * URAD / 2 + abs(zd) * URAD + 1e-9
    assert abs(core.sensor_velocity["boom_pitch"] - pd) <= URAD / 2 + 1e-12
    assert dataclasses.astuple(core.boom_reading) == pytest.approx(
        dataclasses.astuple(boom.reading((x, z, pitch), rates)), abs=URAD / 2 + 1e-12)
    # /odom (the robot bridge's BoomOdometry) reads the planar joints, not the angles
    (px, py, pz), (vx, _, vz) = BoomOdometry(core).torso_pose()
    assert (px, py, pz, vx, vz) == (core.sensor_position["boom_x"], 0.0, core.sensor_position["boom_z"],
                                    core.sensor_velocity["boom_x"], core.sensor_velocity["boom_z"])
    assert BoomOdometry(core).torso_orientation()[2] == pytest.approx(math.sin(0.5 * pitch), abs=URAD)


def test_the_emulator_sends_the_plants_boom_and_the_bridge_decodes_it_back(rig, request):
    """The lockstep path over the virtual buses, both sides with one non-default geometry: the board sends
    BoomGeometry.reading of the plant's planar boom, the bridge's sample is the plant's within the LSB."""
    cfg = with_boom(can_config(request.node.name), ODD_BOOM)
    sim = WalkerSim(keyframe="ready")
    r = rig(config=cfg, sim=sim)
    for pose, rate in (((0.0, 0.47, 0.0), (0.0, 0.0, 0.0)), ((1.25, 0.43, 0.05), (0.4, -0.2, 0.3)),
                       ((-0.8, 0.55, -0.1), (-0.3, 0.5, -1.0))):
        r.emulator.set_boom(pose, rate)
        truth = sim.sensors()  # the plant as the emulator read it (the plant is in its harness: disarmed)
        r.run(2)
        sample = r.core.sample()
        tol = half_lsb(ODD_BOOM, truth.position["boom_z"])
        for name, t in zip(("boom_x", "boom_z", "boom_pitch"), tol, strict=True):
            assert abs(sample.position[name] - truth.position[name]) <= t, (name, pose)
            assert sample.velocity[name] == pytest.approx(truth.velocity[name], abs=ODD_BOOM.radius_m * URAD)
        expected = ODD_BOOM.reading(tuple(truth.position[n] for n in ("boom_x", "boom_z", "boom_pitch")))
        sent = r.emulator.board.positions
        assert (sent["boom_yaw"], sent["boom_elevation"], sent["torso_pitch"]) == (
            expected.yaw, expected.elevation, expected.torso)
    assert r.core.sensor_age == 0 and not r.core.malformed


def test_on_the_radial_plant_the_board_sends_the_arms_own_joint_angles(rig, request):
    """``--robot can-emulated --boom radial`` (emulated_plant): a lab boom's arm of can.yaml's radius and
    pivot height behind the emulator. The board's angles, made from the plant's planar pose with can.yaml's
    geometry, are the arm's own joint angles (its encoders), and the bridge's sample is the plant's pose."""
    cfg = can_config(request.node.name)
    g = cfg.sensors.boom
    sim = emulated_plant(cfg, boom="radial")
    assert sim.boom == "radial" and (sim.boom_model.radius_m, sim.boom_model.pivot_height_m) == (
        g.radius_m, g.pivot_height_m)
    r = rig(config=cfg, sim=sim)
    for pose, rate in (((0.0, 0.47, 0.0), (0.0, 0.0, 0.0)), ((1.25, 0.43, 0.02), (0.4, -0.2, 0.3)),
                       ((-0.8, 0.50, -0.02), (-0.3, 0.5, -1.0))):
        r.emulator.set_boom(pose, rate)
        truth, joints = sim.sensors(), sim.boom_reading()
        r.run(2)
        sent = r.emulator.board.positions
        for name, angle in (("boom_yaw", joints.yaw), ("boom_elevation", joints.elevation),
                            ("torso_pitch", joints.torso)):
            assert sent[name] == pytest.approx(angle, abs=1e-9), (name, pose)
        sample = r.core.sample()
        tol = half_lsb(g, truth.position["boom_z"])
        for name, t in zip(("boom_x", "boom_z", "boom_pitch"), tol, strict=True):
            assert abs(sample.position[name] - truth.position[name]) <= t, (name, pose)
    with pytest.raises(ValueError, match="boom 'hoop'"):
        emulated_plant(cfg, boom="hoop")


def test_the_emulated_boom_is_for_the_emulated_robot_only():
    from hardware_bridge.bridge_node import HardwareBridgeParams

    assert HardwareBridgeParams(emulate=True, emulate_boom="radial").emulate_boom == "radial"
    with pytest.raises(ParamError, match="emulate_boom"):
        HardwareBridgeParams(emulate_boom="radial")
    with pytest.raises(ParamError, match="emulate_boom.*one of slides, radial"):
        from_mapping(HardwareBridgeParams, {"emulate": True, "emulate_boom": "hoop"})


def test_a_boom_the_bridge_reads_with_another_geometry_reads_elsewhere(rig, request):
    """The geometry is the bridge's to know: the emulated robot's true boom read with can.yaml's defaults
    puts the hip where it is not -- what ``walker can calibrate boom`` is for."""
    truth = with_boom(can_config(request.node.name), TRUE_BOOM)
    emu = RobotEmulator(truth, 0.002, sim=None)
    emu.set_boom((0.5, 0.6, 0.0))
    emu.start()
    core = BridgeCore(can_config(request.node.name), 0.002)
    try:
        core.open()
        for _ in range(3):
            core.cycle(BOUND_S)
        assert core.sensor_age == 0
        assert abs(core.sensor_position["boom_x"] - 0.5) > 0.1  # yaw_zero 0.3 rad, the sign flipped
    finally:
        core.close()
        emu.stop()


def test_a_missing_doubled_or_impossible_boom_frame_changes_no_planar_value(request):
    """Only a complete set converts; anything else leaves boom_x, boom_z, boom_pitch as they were, the board
    not answered for the period, and the frame at fault named."""
    cfg = can_config(request.node.name)
    core = BridgeCore(cfg, 0.002)
    boom = cfg.sensors.boom
    board, good = board_frames(boom, (0.3, 0.45, 0.02), (0.1, 0.0, 0.0), springs=(0.001, 0.002))
    core._take_all([(SENSOR, board.decode(f)) for f in good])
    before = (dict(core.sensor_position), dict(core.sensor_velocity))
    _, moved = board_frames(boom, (0.9, 0.5, 0.1), (0.5, 0.1, 0.2), springs=(0.003, 0.004))
    named = dict(zip(board.frames, moved, strict=True))
    planar = ("boom_x", "boom_z", "boom_pitch")

    def take(frames):
        return core._take_all([(SENSOR, board.decode(f)) for f in frames])

    cases = [([named["BoomAngles"], named["Springs"], named["TorsoPitch"]], "BoomRates missing"),
             ([named["BoomRates"], named["Springs"]], "BoomAngles, TorsoPitch missing"),
             ([good[0], *moved], "BoomAngles twice (one of another period)")]
    for frames, fault in cases:
        assert SENSOR not in take(frames)
        assert core.board_fault == fault
        assert {n: core.sensor_position[n] for n in planar} == {n: before[0][n] for n in planar}
        assert {n: core.sensor_velocity[n] for n in planar} == {n: before[1][n] for n in planar}
    assert core.sensor_position["left_spring"] == pytest.approx(0.003)  # the springs are taken as they come
    # an elevation no arm can have (beyond 90 deg of level): a garbled frame, counted, named
    bad = board.encode({"boom_yaw": 0.0, "boom_elevation": 1.6, "torso_pitch": 0.0, "left_spring": 0.0,
                        "right_spring": 0.0}, dict.fromkeys(board.channels, 0.0))
    assert SENSOR not in take(bad)
    assert core.board_fault.startswith("BoomAngles: elevation 1.600000 rad is 1.600 rad from level")
    assert list(core.malformed) == ["can2: BoomAngles: an elevation beyond +-90 deg of level"]
    assert {n: core.sensor_position[n] for n in planar} == {n: before[0][n] for n in planar}
    # a complete set again: taken
    assert take(moved)[SENSOR] == 4 and core.board_fault == ""
    assert core.sensor_position["boom_x"] == pytest.approx(0.9, abs=1e-5)


def test_a_board_that_stops_sending_one_boom_frame_is_the_staleness_fault_naming_it(rig):
    r = rig(plant=False)
    r.run(3)
    r.arm()
    assert r.core.sensor_age == 0
    answer = r.emulator.board.handle

    def without_rates(frame):
        return [f for f in answer(frame) if f.arbitration_id != r.config.sensors.base_id + 2]

    r.emulator.board.handle = without_rates
    x = r.core.sensor_position["boom_x"]
    stale = r.config.safety.stale_reply_periods
    assert r.run_until(lambda: r.core.state is State.FAULT, stale + 5, timeout=0.2)
    assert f"sensor board on can2: no answer for {stale} periods (last: BoomRates missing)" in \
        r.core.safety.reason
    assert r.core.sensor_position["boom_x"] == x


# -- can.yaml ----------------------------------------------------------------------------------------------
def test_the_boom_section_is_the_geometry_with_its_defaults():
    shipped = load_can_config()
    assert shipped.sensors.boom == BoomGeometry()  # params/can.yaml states BoomGeometry's defaults
    specs = param_specs(BoomConfig)
    geometry_fields = {f.name: f.default for f in dataclasses.fields(BoomGeometry)}
    assert {k: v["default"] for k, v in specs.items()} == geometry_fields
    assert all(v["doc"] for v in specs.values())
    assert {k for k, v in specs.items() if v["unit"]} == {"radius_m", "pivot_height_m", "yaw_zero",
                                                          "elevation_zero", "torso_zero"}
    text = shipped_can_yaml().read_text()
    for name in geometry_fields:  # each key in the shipped file, with its comment
        assert re.search(rf"^    {name}: \S+ +# .+", text, re.M), name
    raw = yaml.safe_load(text)
    raw["sensors"]["boom"] = dataclasses.asdict(TRUE_BOOM)
    assert from_dict(raw, "can.yaml").sensors.boom == TRUE_BOOM
    del raw["sensors"]["boom"]
    assert from_dict(raw, "can.yaml").sensors.boom == BoomGeometry()  # no section: the defaults


@pytest.mark.parametrize(("key", "value", "words"), [
    ("radius_m", 0.0, "sensors.boom: radius_m: must be > 0"),
    ("radius_m", "long", "sensors.boom: radius_m: must be a number (m)"),
    ("pivot_height_m", math.inf, "sensors.boom: pivot_height_m: must be finite"),
    ("elevation_zero", math.nan, "sensors.boom: elevation_zero: must be finite"),
    ("yaw_sign", 0, "sensors.boom: yaw_sign: must be +1 or -1, got 0"),
    ("torso_sign", 2, "sensors.boom: torso_sign: must be <= 1"),
    ("elevation_sign", 1.0, "sensors.boom: elevation_sign: must be an integer"),
    ("radius", 1.8, "sensors.boom: unknown key 'radius' for BoomConfig (did you mean radius_m?)"),
])
def test_a_wrong_boom_value_names_the_file_and_the_field(tmp_path, key, value, words):
    raw = yaml.safe_load(shipped_can_yaml().read_text())
    raw["sensors"]["boom"][key] = value
    path = tmp_path / "can.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ParamError) as err:
        load_can_config(path)
    assert str(err.value).startswith(f"{path}: sensors.boom: ") and words in str(err.value), str(err.value)


def test_a_boom_that_is_not_a_mapping_is_named(tmp_path):
    raw = yaml.safe_load(shipped_can_yaml().read_text())
    raw["sensors"]["boom"] = 1.8
    with pytest.raises(ParamError, match=r"can.yaml: sensors: boom: expected a mapping .*got float"):
        from_dict(raw, "can.yaml")


# -- walker can calibrate boom -----------------------------------------------------------------------------
def yaml_copy(repo_root: Path, folder: Path, channels: str, name: str = "can.yaml") -> Path:
    """params/can.yaml, its comments kept, on virtual channels of this test only."""
    text = (repo_root / "params" / "can.yaml").read_text()
    text = re.sub(r"channel: (can\d)", rf"channel: {channels}\1", text)
    path = folder / name
    path.write_text(text)
    return path


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    cli.add_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(["can", *argv])


def run_can(capsys, *argv: str, robot: cli.EmulatedRobot | None = None):
    """``walker can --json ARGV`` in this process; (exit status, the JSON or None, stderr)."""
    args = _args("--json", *argv)
    if robot is not None:
        args.emulated_robot = robot
    rc = cli.run(args)
    captured = capsys.readouterr()
    return rc, (json.loads(captured.out) if captured.out.strip() else None), captured.err


POSES = ("--level-height", "0.52", "--raised-height", "0.62", "--distance", "0.5")


def comment_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if "#" in line]


def test_calibrate_boom_recovers_the_emulated_robots_geometry_and_writes_it(repo_root, tmp_path, capsys):
    """The emulated robot's boom is TRUE_BOOM (radius 1.6 m, pivot 0.52 m, elevation zero 0.2, yaw and
    elevation signs flipped, ...); the can.yaml the command reads has the defaults. After ``--write`` the
    file holds the robot's geometry, its comments and every other line kept, the old file as a backup."""
    path = yaml_copy(repo_root, tmp_path, "boom-cal-")
    original = path.read_text()
    truth = with_boom(load_can_config(path), TRUE_BOOM)
    rc, out, err = run_can(capsys, "--config", str(path), "--emulate", "calibrate", "boom", *POSES, "--write",
                           robot=cli.EmulatedRobot(config=truth))
    assert rc == 0, err
    assert out["result"] == "success" and out["previous"] == dataclasses.asdict(BoomGeometry())
    got = out["geometry"]
    assert set(got) == {f.name for f in dataclasses.fields(BoomGeometry)}
    # the angles read to 1 urad: the zeros to that, the radius from a 0.1 m lift to ~1e-5 of it
    for k in ("yaw_zero", "elevation_zero", "torso_zero"):
        assert got[k] == pytest.approx(getattr(TRUE_BOOM, k), abs=1e-6), k
    assert got["radius_m"] == pytest.approx(1.6, rel=1e-4) and got["pivot_height_m"] == 0.52
    assert (got["yaw_sign"], got["elevation_sign"], got["torso_sign"]) == (-1, -1, 1)
    check = out["check"]
    assert check["radius_from_distance_m"] == pytest.approx(1.6, rel=1e-4)
    assert abs(check["radius_difference"]) < 1e-4 and check["tolerance"] == 0.05
    assert [p for p in out["poses"]] == ["level", "raised", "forward"]
    assert out["poses"]["level"]["samples"] == cli.BOOM_SAMPLES
    assert out["poses"]["forward"]["distance_m"] == 0.5
    for name in ("LEVEL pose", "RAISED pose", "FORWARD pose", "the emulated robot is put at the raised pose"):
        assert name in err
    # the file: the robot's geometry, comments and the other lines kept, a backup of the old one
    written = load_can_config(path).sensors.boom
    assert dataclasses.asdict(written) == pytest.approx(dataclasses.asdict(TRUE_BOOM), abs=2e-4)
    assert dataclasses.asdict(written) == {k: round(v, 6) if isinstance(v, float) else v
                                           for k, v in got.items()}
    backup = Path(out["backup"])
    assert out["written"] == str(path.resolve()) and backup.read_text() == original
    assert re.fullmatch(r"can\.yaml\.\d{4}-\d\d-\d\dT\d{6}\.bak", backup.name)
    new = path.read_text()
    assert [line.partition("#")[2] for line in comment_lines(new)] == \
        [line.partition("#")[2] for line in comment_lines(original)]
    changed = [(a, b) for a, b in zip(original.splitlines(), new.splitlines(), strict=True) if a != b]
    assert {b.split(":")[0].strip() for _, b in changed} == {"radius_m", "pivot_height_m", "yaw_zero",
                                                             "elevation_zero", "torso_zero", "yaw_sign",
                                                             "elevation_sign"}  # torso_sign stays 1
    old_data, new_data = yaml.safe_load(original), yaml.safe_load(new)
    old_data["sensors"]["boom"] = new_data["sensors"]["boom"]
    assert new_data == old_data  # nothing else changed
    # read back through the calibrated file, the emulated robot's boom is where the emulator put it
    cfg = with_boom(can_config("boom-cal-check"), written)
    core = BridgeCore(cfg, 0.002)
    board, frames = board_frames(TRUE_BOOM, (0.7, 0.5, 0.0), (0.0, 0.0, 0.0))
    core._take_all([(SENSOR, board.decode(f)) for f in frames])
    assert core.sensor_position["boom_x"] == pytest.approx(0.7, abs=1e-4)
    assert core.sensor_position["boom_z"] == pytest.approx(0.5, abs=1e-5)


def test_calibrate_boom_without_write_prints_the_geometry_and_changes_nothing(repo_root, tmp_path, capsys):
    path = yaml_copy(repo_root, tmp_path, "boom-print-")
    text = path.read_text()
    truth = with_boom(load_can_config(path), TRUE_BOOM)
    args = _args("--config", str(path), "--emulate", "calibrate", "boom", *POSES)
    args.emulated_robot = cli.EmulatedRobot(config=truth)
    assert cli.run(args) == 0
    captured = capsys.readouterr()
    radius = re.search(r"^  radius_m: +([-+.\d]+) +\(was 1\.8\)$", captured.out, re.M)
    assert radius and float(radius.group(1)) == pytest.approx(1.6, rel=1e-4), captured.out
    assert "from the distance" in captured.out and "put these into sensors.boom" in captured.err
    assert path.read_text() == text and list(tmp_path.iterdir()) == [path]


def test_a_pose_calibrate_cannot_use_is_shown_as_gait_boom_says_and_writes_nothing(repo_root, tmp_path,
                                                                                    capsys):
    """The operator forgot to lift the robot: the raised pose reads as the level one."""
    path = yaml_copy(repo_root, tmp_path, "boom-unraised-")
    text = path.read_text()

    def not_raised(emulator, pose):
        emulator.set_boom((pose.planar[0], 0.47, 0.0))

    rc, out, err = run_can(capsys, "--config", str(path), "--emulate", "calibrate", "boom", "--level-height",
                           "0.47", "--raised-height", "0.57", "--distance", "0.5", "--write",
                           robot=cli.EmulatedRobot(place=not_raised))
    assert rc == 1 and out["result"] == "failed"
    assert out["error"].startswith("raised pose: the elevation encoder moved 0.00e+00 rad between the level "
                                   "and raised poses; is it connected?")
    assert out["error"] in err and out["geometry"] is None and set(out["poses"]) == {"level", "raised",
                                                                                       "forward"}
    assert path.read_text() == text and list(tmp_path.iterdir()) == [path]


def test_a_silent_board_is_named_at_the_first_pose(repo_root, tmp_path, capsys):
    path = yaml_copy(repo_root, tmp_path, "boom-silent-")
    rc, _, err = run_can(capsys, "--config", str(path), "--emulate", "calibrate", "boom", *POSES, "--samples",
                         "5", robot=cli.EmulatedRobot(faults=(Fault("sensors-silent"),)))
    assert rc == 1
    assert "walker can calibrate: level pose: the sensor board on can2 answered 0 of 20 SYNCs with every " \
           "frame, 5 needed (last: no answer)" in err


class Terminal:
    """An operator at a terminal: each Enter comes once they have put the (emulated) robot at the pose the
    prompt asked for, as the lines on stderr say."""

    def __init__(self, emulator: RobotEmulator, prompts: io.StringIO, poses: dict[str, tuple]):
        self.emulator, self.prompts, self.poses = emulator, prompts, poses
        self.entered: list[str] = []

    def isatty(self) -> bool:
        return True

    def readline(self) -> str:
        asked = re.findall(r"(LEVEL|RAISED|FORWARD) pose", self.prompts.getvalue())[-1].lower()
        self.emulator.set_boom(self.poses[asked])
        self.entered.append(asked)
        return "\n"


def test_the_operators_path_prompts_waits_for_enter_then_reads(repo_root, tmp_path, monkeypatch, capsys):
    """Not emulated (``--interface virtual``, the emulated robot started here as the real one would be
    powered): the command prompts on stderr, waits for the Enter on stdin, then reads the board."""
    path = yaml_copy(repo_root, tmp_path, "boom-tty-")
    truth = with_boom(load_can_config(path).with_interface("virtual"), TRUE_BOOM)
    robot = RobotEmulator(truth, 0.002, sim=None)
    robot.set_boom((3.0, 0.3, 0.1))  # somewhere else before the operator has done anything
    prompts = io.StringIO()
    terminal = Terminal(robot, prompts, {p.name: p.planar for p in cli.boom_poses(0.52, 0.62, 0.5)})
    monkeypatch.setattr(sys, "stdin", terminal)
    monkeypatch.setattr(sys, "stderr", prompts)
    robot.start()
    try:
        rc = cli.run(_args("--config", str(path), "--interface", "virtual", "--json", "calibrate", "boom",
                           *POSES))
    finally:
        robot.stop()
    assert rc == 0, prompts.getvalue()
    assert terminal.entered == ["level", "raised", "forward"]
    out = json.loads(capsys.readouterr().out)
    assert out["geometry"]["radius_m"] == pytest.approx(1.6, rel=1e-4)
    assert out["geometry"]["elevation_zero"] == pytest.approx(0.2, abs=1e-6)
    assert "Hold it still there and press Enter" in prompts.getvalue()
    assert "--emulate" not in prompts.getvalue()


def test_stdin_that_ends_before_the_enter_stops_it(repo_root, tmp_path, monkeypatch, capsys):
    path = yaml_copy(repo_root, tmp_path, "boom-eof-")
    robot = RobotEmulator(load_can_config(path).with_interface("virtual"), 0.002, sim=None)

    class Closed(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr(sys, "stdin", Closed(""))
    robot.start()
    try:
        rc, _, err = run_can(capsys, "--config", str(path), "--interface", "virtual", "calibrate", "boom",
                             *POSES)
    finally:
        robot.stop()
    assert rc == 1 and "level pose: stdin ended before Enter: nothing calibrated" in err


@pytest.mark.parametrize(("argv", "words"), [
    (POSES, "needs a terminal on stdin (stdin is not one)"),
    (POSES[:4], "--distance missing"),
    ((*POSES, "--keep-closed-loop"), "--keep-closed-loop: only for an ODrive joint's calibration"),
])
def test_calibrate_boom_refuses_before_opening_a_bus(repo_root, tmp_path, monkeypatch, capsys, argv, words):
    path = yaml_copy(repo_root, tmp_path, "boom-refuse-")
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n\n\n"))  # lines, but no terminal: nobody at the poses
    monkeypatch.setattr(cli, "_Session", lambda args: pytest.fail("a bus was opened"))
    rc, out, err = run_can(capsys, "--config", str(path), "--interface", "virtual", "calibrate", "boom",
                           *argv)
    assert rc == 2 and out is None and words in err, err


def test_the_boom_options_are_refused_for_an_odrive_joint(repo_root, tmp_path, monkeypatch, capsys):
    path = yaml_copy(repo_root, tmp_path, "boom-odrive-")
    monkeypatch.setattr(cli, "_Session", lambda args: pytest.fail("a bus was opened"))
    rc, _, err = run_can(capsys, "--config", str(path), "--emulate", "calibrate", "left_leg", "--distance",
                         "0.5")
    assert rc == 2 and "--distance: only for `walker can calibrate boom`" in err


def test_calibrate_boom_write_refuses_an_unwritable_config_before_reading(repo_root, tmp_path, monkeypatch,
                                                                          capsys):
    import os

    path = yaml_copy(repo_root, tmp_path, "boom-ro-")
    access = os.access
    monkeypatch.setattr(os, "access",
                        lambda p, mode: False if Path(p) in (path, path.parent) else access(p, mode))
    monkeypatch.setattr(cli, "_Session", lambda args: pytest.fail("a bus was opened"))
    rc, _, err = run_can(capsys, "--config", str(path), "--emulate", "calibrate", "boom", *POSES, "--write")
    assert rc == 2 and "not writable, so calibrate boom --write cannot update it" in err
    assert "nothing was read" in err


def test_the_writer_adds_a_missing_boom_section_and_keeps_the_rest(repo_root, tmp_path):
    """A can.yaml from before the boom section (sensors without ``boom:``): the values go into a new block."""
    text = (repo_root / "params" / "can.yaml").read_text()
    start = text.index("  # The radial boom")
    end = text.index("\nsafety:")
    old = text[:start] + text[end:]
    path = tmp_path / "can.yaml"
    path.write_text(old)
    assert load_can_config(path).sensors.boom == BoomGeometry()
    values = {("sensors", "boom", k): v for k, v in dataclasses.asdict(TRUE_BOOM).items()}
    backup = cli.write_config_values(path, values, create=True)
    assert backup.read_text() == old
    assert load_can_config(path).sensors.boom == TRUE_BOOM
    assert comment_lines(path.read_text()) == comment_lines(old)
    data_old, data_new = yaml.safe_load(old), yaml.safe_load(path.read_text())
    data_old["sensors"]["boom"] = dataclasses.asdict(TRUE_BOOM)
    assert data_new == data_old
    assert "  boom:\n    radius_m: 1.600000\n" in path.read_text()
    # without ``create`` (zero --write: the joint must be there) a missing mapping is refused, unwritten
    again = tmp_path / "old.yaml"
    again.write_text(old)
    with pytest.raises(RuntimeError, match="no sensors.boom mapping to write radius_m into"):
        cli.write_config_values(again, {("sensors", "boom", "radius_m"): 1.7})
    assert again.read_text() == old
