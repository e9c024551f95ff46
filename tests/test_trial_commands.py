"""The command lines of a graph trial's processes (trials.trial.bridge_command, graph_command,
recorder_command) and the recorder's must-listen topics, built without ROS: plain argv lists of this
interpreter, independent of the working directory."""

import sys
from pathlib import Path

import pytest

from msgs_py.tap import TAP_TOPICS
from msgs_py.topics import CLOCK, ODOM, PLAN, TAP, TRIAL_INFO, TRIAL_OBSERVED
from trials.trial import (
    CAN_LOCKSTEP_TIMEOUT_S,
    OBSERVER_NICE,
    STOP_TIMEOUT_S,
    GraphTrialConfig,
    bridge_command,
    graph_command,
    recorder_command,
    recorder_topics,
)

FILES = [Path("/p/robot.yaml"), Path("/p/gait.yaml"), Path("/p/swing.yaml")]


def cfg(**kw) -> GraphTrialConfig:
    return GraphTrialConfig(**{"speed": 0.3, "duration_s": 20.0, "params_files": FILES,
                               "sim_params": Path("/p/sim.yaml"), **kw})


def test_a_default_trial_runs_the_sim_bridge_paused_in_lockstep_and_the_separate_graph():
    c = cfg()
    assert bridge_command(c) == [sys.executable, "-m", "walker_ros.start", "sim_bridge.bridge_node",
                                 "--ros-args",
                                 "-p", "use_sim_time:=true", "--params-file", "/p/sim.yaml",
                                 "-p", "mode:=lockstep", "-p", "start_paused:=true", "-p", "pause_at_s:=20.0",
                                 "-p", "lockstep_observers:=walker_trial_monitor"]  # no bag: no recorder
    with_bag = bridge_command(cfg(record=Path("/o/bag")))
    assert with_bag[-1] == "lockstep_observers:=walker_trial_monitor,recorder"
    assert graph_command(c) == [sys.executable, "-m", "trials.cli", "graph", "--lockstep",
                                "--params-file", "/p/robot.yaml", "--params-file", "/p/gait.yaml",
                                "--params-file", "/p/swing.yaml",
                                "--ros-args", "-p", "use_sim_time:=true", "-p", "target_speed_mps:=0.3"]


def test_composed_realtime_with_a_floor_friction():
    """Composed, the sim bridge runs in the graph's process: its arguments come after the graph's."""
    c = cfg(composed=True, realtime=True, floor_friction=0.3, speed=0.25, params_files=FILES[:1])
    bridge_args = ["-p", "use_sim_time:=true", "--params-file", "/p/sim.yaml", "-p", "mode:=realtime",
                   "-p", "start_paused:=true", "-p", "pause_at_s:=20.0", "-p", "floor_friction:=0.3"]
    assert bridge_command(c)[4:] == ["--ros-args", *bridge_args]
    assert graph_command(c)[3:] == ["graph", "--composed", "--with-sim-bridge",
                                    "--params-file", "/p/robot.yaml",
                                    "--ros-args", "-p", "use_sim_time:=true", "-p", "target_speed_mps:=0.25",
                                    "-p", "friction_mu:=0.3", *bridge_args]
    assert c.bridge_composed and not cfg(composed=True, robot="can-emulated").bridge_composed


def test_the_can_emulated_robot_runs_the_hardware_bridge_without_the_sim_params():
    c = cfg(robot="can-emulated", bridge_args=("-p", "lockstep_timeout_s:=0.05"))
    assert bridge_command(c) == [sys.executable, "-m", "walker_ros.start", "hardware_bridge.bridge_node",
                                 "--ros-args",
                                 "-p", "use_sim_time:=true",
                                 "-p", "emulate:=true", "-p", "control_period_s:=0.001",  # can.yaml's ramp
                                 "-p", f"lockstep_timeout_s:={CAN_LOCKSTEP_TIMEOUT_S}",
                                 # the FPE stop at the duration, and up to STOP_TIMEOUT_S to stand
                                 "-p", "mode:=lockstep", "-p", "start_paused:=true",
                                 "-p", f"pause_at_s:={20.0 + STOP_TIMEOUT_S}",
                                 "-p", "lockstep_observers:=walker_trial_monitor",
                                 "-p", "lockstep_timeout_s:=0.05"]  # bridge_args after the defaults: they win
    assert c.bridge == ("hardware_bridge.bridge_node", "hardware_bridge")
    faulty = cfg(robot="can-emulated", emulate_faults="error:left_hip=0x20@2", can_config=Path("/p/can.yaml"))
    args = bridge_command(faulty)
    assert args[args.index("-p", 12):][:4] == ["-p", "can_config:=/p/can.yaml", "-p",
                                                "emulate_faults:=error:left_hip=0x20@2"]


def test_the_robot_runs_the_hardware_bridge_realtime_on_its_own_clock_and_the_graph_on_it():
    c = cfg(robot="can", realtime=True, can_config=Path("/lab/can.yaml"))
    assert bridge_command(c) == [sys.executable, "-m", "walker_ros.start", "hardware_bridge.bridge_node",
                                 "--ros-args",
                                 "-p", "use_sim_time:=false", "-p", "publish_clock:=true",
                                 "-p", "mode:=realtime", "-p", "can_config:=/lab/can.yaml"]
    graph = graph_command(c)
    assert "--lockstep" not in graph and "use_sim_time:=true" in graph  # the nodes follow the robot's /clock
    assert c.hardware and c.end_s == 20.0 + STOP_TIMEOUT_S and not c.bridge_composed


def test_a_wrapped_bridge_runs_on_its_own_under_its_command_and_at_the_period_given():
    """--bridge-wrap (the bridge on "the robot", README "Robot and workstation"): the bridge's command
    line under the wrap, in a process of its own even with the controllers composed."""
    wrap = ("ip", "netns", "exec", "robot", "env", "ROS_STATIC_PEERS=10.0.0.2")
    c = cfg(composed=True, realtime=True, bridge_wrap=wrap, control_period_s=0.002)
    assert bridge_command(c)[:len(wrap) + 3] == [*wrap, sys.executable, "-m", "walker_ros.start"]
    assert "control_period_s:=0.002" in bridge_command(c) and not c.bridge_composed
    assert "--with-sim-bridge" not in graph_command(c) and "--composed" in graph_command(c)
    emulated = bridge_command(cfg(robot="can-emulated", control_period_s=0.002))
    assert "control_period_s:=0.002" in emulated and "control_period_s:=0.001" not in emulated
    robot = bridge_command(cfg(robot="can", realtime=True, control_period_s=0.004))
    assert robot[-2:] == ["-p", "control_period_s:=0.004"]
    assert not any("control_period_s" in a for a in bridge_command(cfg()))  # the bridge's own default


def test_standing_start_and_terrain_reach_both_the_bridge_and_the_graph():
    c = cfg(start="standing", terrain="stairs:0.04:1", params_files=[])
    assert bridge_command(c)[-6:] == ["-p", "keyframe:=standing", "-p", "start_push_n:=0.0",
                                      "-p", "terrain:=stairs:0.04:1"]
    assert graph_command(c)[-4:] == ["-p", "start_standing:=true", "-p", "terrain:=stairs:0.04:1"]


def test_the_recorder_runs_ahead_of_a_lockstep_graph_and_yields_to_a_realtime_one():
    """In lockstep it also holds its first acknowledgement (so the plant) until it is matched to every
    publisher of the trial's topics and the plan."""
    assert recorder_command(cfg(record=Path("/o/bag"))) == [
        sys.executable, "-m", "walker_ros.start", "trials.recorder", "--ros-args", "-p", "out:=/o/bag",
        "-p", "sched_idle:=false", "-p", f"nice:={OBSERVER_NICE}",
        "-p", f"ack_after:={','.join(TRIAL_OBSERVED)},{PLAN}"]  # matched before its first acknowledgement
    assert recorder_command(cfg(record=Path("/o/bag"), realtime=True)) == [
        sys.executable, "-m", "walker_ros.start", "trials.recorder", "--ros-args", "-p", "out:=/o/bag"]
    with pytest.raises(ValueError, match="records no bag"):
        recorder_command(cfg())


def test_the_recorder_listens_to_the_observed_topics_or_to_the_composed_graphs_tap():
    assert recorder_topics(cfg()) == TRIAL_OBSERVED
    composed = recorder_topics(cfg(composed=True))  # the sim bridge in the graph: its /clock and /odom too
    assert TAP in composed and not set(composed) & (set(TAP_TOPICS) | {ODOM, CLOCK})
    assert TRIAL_INFO in composed
    beside = recorder_topics(cfg(composed=True, robot="can-emulated"))  # the hardware bridge on its own
    assert TAP in beside and not set(beside) & set(TAP_TOPICS)
    assert {ODOM, CLOCK, TRIAL_INFO} <= set(beside)


def test_the_commands_need_no_working_directory():
    """Every child is this interpreter running a module (``-m``), every path as given: nothing is
    relative to a checkout."""
    c = cfg(record=Path("/o/bag"))
    for cmd in (bridge_command(c), graph_command(c), recorder_command(c)):
        assert cmd[:2] == [sys.executable, "-m"]
        assert all(isinstance(a, str) for a in cmd)
