"""``walker replay BAG`` (trials.replay): a bag's recorded /joint_commands drive the MuJoCo robot again, from
the bag's initial state, through the recording's own path -- and a lockstep trial's replay is bitwise the
recording."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import pytest
from test_trial_graph import trial  # a trial through the graph, its JSON

from gait.controller import WalkerController
from gait.params import GaitParams, RobotParams, SwingParams
from msgs_py.joints import JointCommand, JointSample, joint_command_cdr, joint_sample_cdr
from msgs_py.odom import ground_truth
from msgs_py.topics import DIAGNOSTICS, JOINT_COMMANDS, JOINT_STATES, KICK_CONTROLLER, ODOM, SWING_GENERATOR
from sim_bridge.sim import WalkerSim
from trials import replay as R
from trials.bag import TRIAL_INFO_KEY, BagWriter
from trials.cli import main
from walker_ros.lockstep import ns

STEPS_KEYS = {"index", "recorded_midstance_speed", "replayed_midstance_speed", "recorded_t", "replayed_t"}
JOINT_KEYS = {"position_max_abs", "position_rms", "velocity_max_abs", "velocity_rms"}


def synthetic_bag(path, duration_s=0.4, robot="sim", perturb_at=None, commands=True, timeout_at=None):
    """A sim trial's bag made without ROS: gait.controller.WalkerController on the sim bridge's plant in
    its lockstep order (sample k published; the commands answering sample k - 1 applied; the start push
    from the first physics step; one 1 ms period), each sample, its /odom and both controllers' commands
    written as the graph would send them. ``perturb_at``: the swing generator's command answering that
    sample goes into the bag with 0.5 N*m more on the left hip than the plant got. ``timeout_at``: the
    period after that sample waited out the lockstep timeout for the swing generator's answer to the
    sample before, which the recorder has and the bridge never got: the period runs without it, the
    samples pause 0.6 s, and the bridge's status says so."""
    robot_params = RobotParams()
    info = {"robot": robot, "target_speed": 0.3, "duration_s": duration_s, "start": "push", "terrain": "flat",
            "floor_friction": None, "pushes": [], "params": {"robot": dataclasses.asdict(robot_params)}}
    writer = BagWriter(path, custom_data={TRIAL_INFO_KEY: json.dumps(info)})
    writer.add_topic(JOINT_STATES, "sensor_msgs/msg/JointState")
    writer.add_topic(ODOM, "nav_msgs/msg/Odometry")
    if commands:
        writer.add_topic(JOINT_COMMANDS, "sensor_msgs/msg/JointState")
    if timeout_at is not None:
        writer.add_topic(DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray")
    sim = WalkerSim(keyframe="ready")
    ctl = WalkerController(robot_params, GaitParams(), SwingParams())
    pending: list[JointCommand] = []
    for k in range(round(duration_s / 0.001) + 1):
        stamp = ns(sim.time_s)
        sec, nanosec = divmod(stamp, 1_000_000_000)
        s = sim.measure()
        effort = {j: s.effort.get(j, 0.0) for j in s.position}  # as the sim bridge publishes it
        at = 10 * k + (600_000_000 if timeout_at is not None and k > timeout_at else 0)  # the recorder's
        writer.write(JOINT_STATES, at, joint_sample_cdr(JointSample(sec, nanosec, s.position, s.velocity,
                                                                    effort)))
        writer.write(ODOM, at + 1, ground_truth(sim, stamp)[1])
        tick = ctl.update(s.time_s, s.position, s.velocity, effort)
        answers = []
        for source, out in ((KICK_CONTROLLER, tick.kick), (SWING_GENERATOR, tick.swing)):
            if out is not None:
                c = out.commands
                answers.append(JointCommand(sec, nanosec, dict(c.position), dict(c.velocity), dict(c.effort),
                                            source))
        for j, cmd in enumerate(answers):
            if commands:
                sent = cmd
                if k == perturb_at and cmd.source == SWING_GENERATOR:
                    sent = dataclasses.replace(cmd, effort={**cmd.effort,
                                                            "left_hip": cmd.effort["left_hip"] + 0.5})
                writer.write(JOINT_COMMANDS, at + 2 + j, joint_command_cdr(sent))
        if k == timeout_at:
            writer.write(DIAGNOSTICS, at + 300_000_000, _bridge_status(writer.typestore, swing_waited=True))
            pending = [c for c in pending if c.source != SWING_GENERATOR]
        for cmd in pending:
            sim.command(cmd.position, cmd.velocity, cmd.effort)
        if k == 0:
            sim.push(60.0, 0.2)
        pending = answers
        sim.step(2)
    writer.close()
    return path


def _bridge_status(store, swing_waited: bool) -> bytes:
    """The sim bridge's /diagnostics while its lockstep waits for the swing generator, timed out once."""
    t = store.types
    values = [t["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in (
        ("lockstep timeouts", "1"), ("waiting now for", SWING_GENERATOR if swing_waited else ""))]
    status = t["diagnostic_msgs/msg/DiagnosticStatus"](level=1, name="/sim_bridge", message="waiting",
                                                       hardware_id="", values=values)
    header = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    msg = t["diagnostic_msgs/msg/DiagnosticArray"](header=header, status=[status])
    return bytes(store.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray"))


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory):
    return synthetic_bag(tmp_path_factory.mktemp("replay") / "bag")


def test_a_lockstep_sim_bag_replays_bitwise(sim_bag):
    doc, data = R.replay(sim_bag)
    assert doc["path"] == "sim" and doc["robot"] == "sim"
    assert doc["identical"] is True and doc["first_difference"] is None
    assert doc["samples"] == doc["recorded_samples"] == 401 and doc["unmatched_samples"] == 0
    assert all(r["position_max_abs"] == 0.0 and r["velocity_max_abs"] == 0.0 for r in doc["joints"].values())
    assert doc["commands"]["missing"] == {} and doc["commands"]["rejected"] == 0
    assert {"t", "position:left_hip", "velocity:boom_x"} <= set(data["series"])


def test_a_command_that_differs_shows_one_period_later(tmp_path):
    """The lockstep's one-period actuation delay: the command answering sample k acts from sample k + 1 to
    k + 2, so sample k + 2 is the first to differ -- on the hip it was for."""
    doc, _ = R.replay(synthetic_bag(tmp_path / "bag", perturb_at=200))
    assert doc["identical"] is False
    first = doc["first_difference"]
    assert first["t"] == pytest.approx(0.202) and first["joint"] == "left_hip"
    assert doc["joints"]["left_hip"]["velocity_max_abs"] > 0


def test_a_timed_out_lockstep_wait_is_replayed_as_the_bridge_ran_it(tmp_path):
    """The recorder has a command the bridge never got (its lockstep wait timed out): the samples pause
    for the timeout and the bridge's status names whom it waited for; the replay runs that period without
    the command, and is the recording again."""
    bag = synthetic_bag(tmp_path / "bag", duration_s=0.32, timeout_at=300)  # in single support
    doc, _ = R.replay(bag)
    assert doc["identical"] is True, doc["first_difference"]
    assert doc["commands"]["timeouts"] == [{"t": pytest.approx(0.300), "sources": [SWING_GENERATOR],
                                            "lost": {SWING_GENERATOR: 1}}]
    assert doc["commands"]["missing"] == {SWING_GENERATOR: 1}
    # without the bridge's word the replay would take the command, in that very period: the sample it
    # makes is the first to differ
    rec = R.load(bag)
    rec.bridge_status.clear()
    rec.status_times.clear()
    assert R.compare(rec.samples, R.run(rec).samples)["first_difference"]["t"] == pytest.approx(0.301)


def test_the_steps_are_found_alike_in_both_streams(tmp_path):
    doc, _ = R.replay(synthetic_bag(tmp_path / "bag", duration_s=1.2))
    assert doc["identical"] and doc["steps"], doc["steps"]
    assert all(set(s) >= STEPS_KEYS for s in doc["steps"])
    first = doc["steps"][0]
    assert first["recorded_t"] == first["replayed_t"] and 0.3 < first["recorded_t"] < 0.8
    assert first["recorded_midstance_speed"] == first["replayed_midstance_speed"] > 0.1


def test_the_robots_bag_replays_through_the_can_path_without_a_claim(tmp_path):
    """robot ``can``: the model-error report -- the emulated CAN path from the bag's first sample, on the
    bag's period grid; it runs and measures, nothing more is claimed."""
    doc, _ = R.replay(synthetic_bag(tmp_path / "bag", duration_s=0.2, robot="can"))
    assert doc["path"] == "hardware" and doc["identical"] is False
    assert doc["samples"] == doc["recorded_samples"] == 201
    assert all(math.isfinite(r["position_max_abs"]) for r in doc["joints"].values())
    assert doc["plant"]["bridge"] == "hardware_bridge (emulated)"


def test_walker_replay_writes_its_files_and_prints_only_the_json(sim_bag, tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["replay", str(sim_bag), "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"bag", "robot", "path", "samples", "joints", "steps", "identical"} <= set(doc)
    assert all(set(r) >= JOINT_KEYS for r in doc["joints"].values())
    assert set(doc["joints"]) == {"boom_x", "boom_z", "boom_pitch", "left_hip", "left_leg", "left_spring",
                                  "right_hip", "right_leg", "right_spring"}
    for name in ("replay.json", "summary.md", "position_error.png", "velocity_error.png"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "replay.json").read_text())["identical"] is True


def test_a_bag_that_cannot_be_replayed_exits_1_naming_why(tmp_path, capsys):
    assert main(["replay", str(synthetic_bag(tmp_path / "a", 0.01, commands=False)), "--json"]) == 1
    out = capsys.readouterr()
    assert out.out == "" and "no /joint_commands" in out.err
    assert main(["replay", str(synthetic_bag(tmp_path / "b", 0.01, robot="moon")), "--json"]) == 1
    assert "unknown robot 'moon'" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "none"), "--json"]) == 2  # no bag there: as walker report


def test_the_replays_plant_is_the_bridges():
    """What trials.replay mirrors of the bridges' parameters (kept ROS-free there) is still theirs."""
    from hardware_bridge.bridge_node import HardwareBridgeParams
    from sim_bridge.bridge_node import SimBridgeParams
    from trials.trial import GraphTrialConfig, bridge_ros_args
    from walker_config import param_specs
    from walker_ros.bridge import BridgeParams

    defaults = {k: v["default"] for cls in (BridgeParams, SimBridgeParams, HardwareBridgeParams)
                for k, v in param_specs(cls).items()}
    assert {k: defaults[k] for k in R.EMULATED_PLANT} == R.EMULATED_PLANT
    assert {k: defaults[k] for k in R.SIM_DEFAULTS if k != "control_period_s"} == {
        k: v for k, v in R.SIM_DEFAULTS.items() if k != "control_period_s"}
    assert param_specs(SimBridgeParams)["control_period_s"]["default"] == R.SIM_DEFAULTS["control_period_s"]
    args = bridge_ros_args(GraphTrialConfig(0.3, 1.0, robot="can-emulated"))
    assert f"control_period_s:={R.EMULATED_PERIOD_S}" in args
    assert not any(a.startswith(("keyframe", "start_push")) for a in args)  # the defaults above, then
    setup = R.sim_setup({"start": "standing", "floor_friction": 0.6, "terrain": "stairs:0.02:2"})
    assert (setup["keyframe"], setup["start_push_n"], setup["floor_friction"], setup["terrain"]) == (
        "standing", 0.0, 0.6, "stairs:0.02:2")


def test_the_bridges_services_come_from_its_state_changes():
    status = [{"state": "inactive", "cycles": "1"}, {"state": "armed", "cycles": "2"},
              {"state": "active", "cycles": "1001"},
              {"state": "damping", "reason": "~/damp", "cycles": "3000"},
              {"state": "inactive", "cycles": "5001"}, {"state": "estop", "cycles": "6000"}]
    assert R._events(status, 1) == {1: ["arm"], 2999: ["damp"], 5999: ["estop"]}
    listed = [{"emulated faults": "error:left_hip=32@2.5 (at 2.500 s), silent:right_leg@0 (at 0.000 s)"}]
    assert R._faults_listed(listed) == "error:left_hip=32@2.5,silent:right_leg@0"


def test_a_disarm_lands_after_the_last_period_the_recorded_plant_stepped_in():
    """A periodic /diagnostics may report the disarm with the period count before the call: when the
    recorded plant still stepped in the period after, the replay disarms one period later -- and the
    emulated plant then stands still, as the recorded one did."""
    from hardware_bridge.config import load_can_config

    config = load_can_config().with_interface("virtual")
    last_step = {"ns": ns(0.030)}  # the recorded plant stepped up to 30 ms
    bridge = R.CanReplay(config, 0.001, WalkerSim(keyframe="ready"), events={1: ["arm"], 30: ["disarm"]},
                         stepped=lambda t: t + ns(0.001) <= last_step["ns"])
    try:
        for _ in range(40):
            bridge.between(bridge.cycles)
            bridge.advance()
    finally:
        bridge.close()
    assert [(d["after_cycle"], d["action"], d["ok"]) for d in bridge.done] == [(1, "arm", True),
                                                                               (31, "disarm", True)]
    assert bridge.gate.cur_ns == ns(0.030)  # stepped in periods 2 .. 31, then disabled: standing still


def test_set_state_puts_the_sensed_joints_where_asked():
    sim = WalkerSim(keyframe="ready")
    sim.set_state({"boom_x": 0.25, "left_hip": 0.1}, {"boom_x": 0.3})
    s = sim.sensors()
    assert (s.position["boom_x"], s.position["left_hip"], s.velocity["boom_x"]) == (0.25, 0.1, 0.3)
    assert sim.torso_pose()[0][0] == pytest.approx(0.25)
    with pytest.raises(ValueError, match="'knee'"):
        sim.set_state({"knee": 0.0})
    with pytest.raises(ValueError, match="nan"):
        sim.set_state({"boom_x": math.nan})


# -- recorded trials -----------------------------------------------------------------------------------
def _walker_replay(repo_root, bag, out):
    cmd = [sys.executable, "-m", "trials.cli", "replay", str(bag), "--out", str(out), "--json"]
    proc = subprocess.run(cmd, cwd=repo_root, capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["can-emulated", "sim"])
def test_a_recorded_lockstep_trial_replays_bitwise(repo_root, tmp_path, robot):
    """The determinism check: a trial through the graph, recorded, replayed through its own path (the CAN
    code and the emulator; the sim bridge's plant) is the recording, sample for sample, bit for bit."""
    # the CAN path's controllers composed, for the CI's time (the replay is of the bridge's plant and
    # codec; the separate processes' determinism is test_trial_graph's, and the sim case's here)
    extra = ("--composed",) if robot == "can-emulated" else ()
    report = trial(repo_root, 2.0, "--out", str(tmp_path / "t"), *extra, robot=robot)
    assert not report["fell"]
    doc = _walker_replay(repo_root, tmp_path / "t" / "bag", tmp_path / "r")
    assert doc["robot"] == robot and doc["path"] == robot
    assert doc["identical"] is True, (doc["first_difference"], doc["notes"])
    assert doc["samples"] == doc["recorded_samples"] >= 2000 and doc["unmatched_samples"] == 0
    assert doc["max_abs"] == {"position": 0.0, "velocity": 0.0, "effort": 0.0}
    # a period whose lockstep wait timed out (a controller's first answers sent before the bridge heard it:
    # the recorder has them, the bridge never got them) is replayed so. The bag holds an answer of every
    # source to sample 0, which the first period applies: the recorder's first acknowledgement, which the
    # bridge waits for, waits for them (it once could come before them: the replay then differed from the
    # first periods on, seen twice in fresh-clone CI runs)
    commands = doc["commands"]
    assert len(commands["timeouts"]) == int(doc["recorded_bridge"]["lockstep timeouts"])
    assert all(n <= len(commands["timeouts"]) for n in commands["missing"].values()), commands
    assert commands["overlapping"] == 0
    steps = [s for s in doc["steps"] if s["recorded_midstance_speed"] is not None]
    assert len(steps) >= 2 and all(set(s) >= STEPS_KEYS for s in doc["steps"])
    assert all(s["replayed_t"] == s["recorded_t"] for s in doc["steps"])
    assert all(s["replayed_midstance_speed"] == s["recorded_midstance_speed"] for s in steps)
    if robot == "can-emulated":
        assert doc["plant"]["services"][0]["action"] == "arm" and doc["plant"]["services"][0]["ok"]
    for name in ("position_error.png", "velocity_error.png", "midstance_speed.png", "step_timing.png"):
        assert (tmp_path / "r" / name).stat().st_size > 0
