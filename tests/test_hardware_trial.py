"""Issue 19: the hardware trial (``walker trial --robot can``), rehearsed on the emulated robot: the
preflight's refusals (one per cause, ROS-free against the emulator), then whole trials through the graph --
preflight, arm with the ramp, record, the FPE stop, disarm, report -- and each abort: a fault, a fall, an
e-stop, Ctrl-C. Every trial ends with every emulated motor disabled and a readable bag."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import stop_process

from hardware_bridge.config import load_can_config
from hardware_bridge.core import BridgeCore
from hardware_bridge.emulator import Fault, RobotEmulator, parse_faults
from hardware_bridge.preflight import Link, parse_link, preflight
from hardware_bridge.safety import SafetyMachine, State
from sim_bridge.sim import WalkerSim

PERIOD_S = 0.001
CONFIG = load_can_config().with_interface("virtual")


def _preflight(*faults: str, link=None, config=CONFIG, reads_as=None):
    """The preflight of the emulated robot, hanging in its harness (the ready keyframe), with ``faults``
    in place from the start, after a few bus cycles; ``reads_as``: the configuration the preflight reads
    (the buses run on ``config``'s)."""
    emulator = RobotEmulator(config, PERIOD_S, WalkerSim(keyframe="ready"),
                             faults=parse_faults(",".join(faults), config))
    emulator.start()
    core = BridgeCore(config, PERIOD_S)
    try:
        core.open()
        for _ in range(config.safety.stale_reply_periods + 2):
            core.cycle(0.2)
        core.config = reads_as or config
        return preflight(core, link) if link else preflight(core)
    finally:
        core.close()
        emulator.stop()


def test_the_emulated_robot_in_its_harness_passes():
    result = _preflight()
    assert result.ok, result.problems
    assert result.message().startswith("preflight passed")


@pytest.mark.parametrize(("fault", "named"), [
    ("silent:right_leg", "right_leg (motor 4 on can1): no answer"),
    ("sensors-silent", "sensor board on can2: no answer"),
    ("error:left_hip=0x20", "left_hip (motor 1 on can0): reports error code 0x20"),
    ("hot:right_hip=71", "right_hip (motor 2 on can1): 71 degC, at or above preflight.temperature_max_c 60"),
    ("offset:left_leg=0.2", "left_leg (motor 3 on can0): position 0.19"),  # [-0.155, 0.045]
    ("offset:right_hip=0.5", "right_hip (motor 2 on can1): position 0.18"),
    # sensor faults: an ODrive's float32 estimates carry NaN and inf; an MIT reply clamps to its frame
    ("reads:left_leg=nan", "left_leg: motor 3 on can0 sent an unreadable value (pos_estimate: non-finite "
                           "estimate (nan, "),
    ("reads-velocity:right_leg=inf", "right_leg: motor 4 on can1 sent an unreadable value (pos_estimate: "
                                     "non-finite estimate (0"),
    ("reads:left_hip=inf", "left_hip (motor 1 on can0): position 12.5"),  # AK80-9's P_MAX
])
def test_each_cause_refuses_the_trial_naming_the_joint_or_bus(fault, named):
    result = _preflight(fault)
    assert not result.ok
    (problem,) = result.problems
    assert problem.startswith(named), problem
    if fault.startswith("offset:left_leg"):
        assert "outside its limits [-0.155, 0.045]" in problem
    if fault.startswith("offset:right_hip"):
        assert "not the harness pose -0.318 +- 0.2: hang the robot in its harness" in problem
    assert problem in result.message()


@pytest.mark.parametrize(("link", "named"), [
    (Link(False, None), "can0 (can0): the link is down (ip link set can0 up type can bitrate 1000000"),
    (Link(True, 500_000), "can0 (can0): bit rate 500000, the configuration says 1000000"),
    (Link(True, 1_000_000, "BUS-OFF"), "can0 (can0): controller BUS-OFF"),
    ("no such interface (Device \"can0\" does not exist.)", "can0 (can0): no such interface"),
])
def test_a_socketcan_bus_down_or_at_another_bit_rate_refuses(link, named):
    """The buses' links are read with ``ip`` (a SocketCAN machine); here the emulator's virtual buses carry
    the frames and one bus's link is given."""
    buses = {**CONFIG.buses, "can0": dataclasses.replace(CONFIG.buses["can0"], interface="socketcan")}
    config = dataclasses.replace(CONFIG, buses=buses)
    fine = Link(True, 1_000_000, "ERROR-ACTIVE")

    def links(channel):
        return link if channel == "can0" else fine

    # the core on virtual buses (the emulator's), the preflight reading can0's link as a SocketCAN one
    result = _preflight(link=links, reads_as=config)
    assert [p for p in result.problems if named in p], result.problems
    assert len(result.problems) == 1, result.problems


def test_ip_link_json_is_read():
    up = ('[{"ifname":"can0","flags":["NOARP","UP","LOWER_UP","ECHO"],"operstate":"UP","linkinfo":'
          '{"info_kind":"can","info_data":{"ctrlmode":[],"state":"ERROR-ACTIVE","restart_ms":100,'
          '"bittiming":{"bitrate":1000000,"sample_point":"0.875"}}}}]')
    assert parse_link(up) == Link(True, 1_000_000, "ERROR-ACTIVE")
    down = '[{"ifname":"can1","flags":["NOARP","ECHO"],"operstate":"DOWN","linkinfo":{"info_kind":"can"}}]'
    assert parse_link(down) == Link(False, None, "")


def test_faults_parse_and_refuse_nonsense():
    assert parse_faults("error:left_hip=0x20@2.5, hot:right_hip=95,sensors-silent", CONFIG) == (
        Fault("hot", "right_hip", 95.0, 0.0), Fault("sensors-silent"), Fault("error", "left_hip", 32.0, 2.5))
    (nan,) = parse_faults("reads-velocity:left_leg=nan@1", CONFIG)
    assert (nan.kind, nan.target, nan.at_s) == ("reads-velocity", "left_leg", 1.0) and math.isnan(nan.value)
    for bad, why in (("melt:left_hip", "unknown kind"), ("error:knee=1", "'knee' is not one of"),
                     ("error:left_hip", "needs =VALUE"), ("silent:left_hip=3", "takes no value"),
                     ("bus-off:can9=1", "'can9' is not one of"), ("hot:left_hip=x", "not a number"),
                     ("silent:left_hip@-1", ">= 0"), ("sensors-silent:can2", "takes no target"),
                     ("reads:left_hip=nan", "never NaN"), ("reads:left_leg=1@nan", "time must be finite")):
        with pytest.raises(ValueError, match=why):
            parse_faults(bad, CONFIG)


def test_damp_is_damping_then_disabled_and_only_when_energized():
    cfg = CONFIG.safety
    sm = SafetyMachine(CONFIG.joints, cfg, PERIOD_S)
    sm.configure()
    assert sm.energized  # until the disable frames of configure have gone out, with the first period
    readings = {n: dataclasses.replace(r, age_periods=0, position=0.0) for n, r in sm._readings.items()}
    first = sm.tick(readings)
    assert sm.damp("test") == (False, "not armed (inactive): nothing to damp") and not sm.energized
    assert sm.arm(readings)[0] and sm.energized
    ok, _ = sm.damp("Ctrl-C")
    assert ok and sm.state is State.DAMPING and sm.reason == "Ctrl-C"
    plans = [sm.tick(readings) for _ in range(round(cfg.damping_s / PERIOD_S) + 2)]
    assert all(a.kind == "damping" for a in plans[0].actions.values())
    assert sm.state is State.INACTIVE and not sm.energized
    once = [w for p in (first, *plans) for _, w in p.once]
    assert once[::4] == ["disable", "enable", "enter_damping", "disable"]  # configure, arm, damp, the end


# ------------------------------------------------------------------------------------ through the graph
def _start(repo_root, tmp_path, *extra, duration=3.0):
    return subprocess.Popen(
        [sys.executable, "-m", "trials.cli", "trial", "--robot", "can-emulated", "--speed", "0.3",
         "--duration", str(duration), "--json", "--out", str(tmp_path / "t"), *extra],
        cwd=repo_root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


class _Lines:
    """A child's stderr, read by a thread: the lines so far, and a wait for one that contains a text."""

    def __init__(self, proc):
        self.lines: list[str] = []
        self._new = threading.Condition()
        self._thread = threading.Thread(target=self._read, args=(proc.stderr,), daemon=True)
        self._thread.start()

    def _read(self, stream):
        for line in stream:
            with self._new:
                self.lines.append(line)
                self._new.notify_all()

    def wait_for(self, text: str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        with self._new:
            while not any(text in line for line in self.lines):
                left = deadline - time.monotonic()
                if left <= 0 or not self._thread.is_alive():
                    return False
                self._new.wait(min(left, 1.0))
        return True

    def tail(self) -> str:
        self._thread.join(timeout=30)
        said = (line for line in self.lines if "[walker]" in line or line.startswith("walker "))
        return "".join(said)[-3000:]


def _finish(proc, lines, timeout_s=400):
    try:
        out = proc.communicate(timeout=timeout_s)[0] if proc.stderr is None else _stdout(proc, timeout_s)
    finally:
        stop_process(proc, timeout=30)
    return out, lines.tail()


def _stdout(proc, timeout_s):
    out = proc.stdout.read()
    proc.wait(timeout=timeout_s)
    return out


def _check_ended_safely(tmp_path, report, tail, min_steps=1):
    """Every emulated motor disabled at the end, and the bag readable with the trial's steps."""
    from trials.report import summarize

    bridge = report["diagnostics"]["/hardware_bridge"]
    assert bridge["emulated motors enabled"] == "none", (bridge, tail)
    assert bridge["energized"] == "no", bridge
    summary, _ = summarize(tmp_path / "t" / "bag")
    assert summary["step_count"] >= min_steps and not summary["missing_topics"], summary["missing_topics"]
    return summary


@pytest.mark.slow
def test_the_hardware_trial_rehearsed_end_to_end(repo_root, tmp_path):
    """Preflight, arm with the ramp, record, walk, the FPE stop at the end, disarm, report."""
    proc = _start(repo_root, tmp_path)
    lines = _Lines(proc)
    out, tail = _finish(proc, lines)
    assert proc.returncode == 0, tail
    report = json.loads(out)
    for said in ("preflight passed", "armed: ramping in over 1.0 s", "/energy_planner/stop",
                 "/hardware_bridge/disarm: disarmed: motors disabled"):
        assert said in tail, tail
    assert report["aborted"] is None and report["fell"] is False
    assert report["stopped"] is True and report["stop"]["requested_at"] >= 3.0, report["stop"]
    walking = [s for s in report["steps"] if s["midstance_speed"] is not None and s["t"] < 3.0]
    assert len(walking) >= 3 and all(0.2 < s["midstance_speed"] < 0.5 for s in walking[1:]), walking
    assert report["diagnostics"]["/hardware_bridge"]["state"] == "inactive"
    summary = _check_ended_safely(tmp_path, report, tail)
    assert summary["aborted"] is None
    assert summary["trial"]["robot"] == "can-emulated" and summary["trial"]["stop_at"] == 3.0


@pytest.mark.slow
def test_the_hardware_trial_rehearsed_on_the_radial_boom(repo_root, tmp_path):
    """``--boom radial``: the emulated robot on a lab boom's arm (hardware_bridge.emulator.emulated_plant),
    its encoders' angles through the sensor board and the bridge's conversion: it walks, stops, disarms.
    Composed (the radial plant is the slower one: 104 s of CI separate)."""
    proc = _start(repo_root, tmp_path, "--boom", "radial", "--composed")
    lines = _Lines(proc)
    out, tail = _finish(proc, lines)
    assert proc.returncode == 0, tail
    report = json.loads(out)
    assert report["boom"] == "radial" and report["aborted"] is None and report["fell"] is False
    assert report["stopped"] is True, report["stop"]
    walking = [s for s in report["steps"] if s["midstance_speed"] is not None and s["t"] < 3.0]
    assert len(walking) >= 3 and all(0.2 < s["midstance_speed"] < 0.5 for s in walking[1:]), walking
    assert report["diagnostics"]["/hardware_bridge"]["emulated boom"] == "radial"
    _check_ended_safely(tmp_path, report, tail)


@pytest.mark.slow
def test_a_preflight_refusal_arms_nothing(repo_root, tmp_path):
    proc = _start(repo_root, tmp_path, "--emulate-fault", "hot:left_hip=75")
    lines = _Lines(proc)
    _, tail = _finish(proc, lines)
    assert proc.returncode == 1, tail
    assert "preflight refused: left_hip (motor 1 on can0): 75 degC" in tail and "nothing was armed" in tail
    assert "armed: ramping" not in tail


@pytest.mark.slow
@pytest.mark.parametrize(("extra", "cause"), [
    (("--emulate-fault", "error:right_hip=0x20@1.5"), "fault: right_hip: motor error code 0x20"),
    (("--emulate-fault", "reads:left_leg=nan@1.5"),  # a sensor fault: the ODrive's estimate NaN
     "fault: left_leg: motor 3 on can0 sent an unreadable value (pos_estimate: non-finite estimate (nan, "),
    (("--floor-friction", "0.2"), "fall: t = "),  # the feet slide apart at once: a fall, no fault first
])
def test_a_fault_or_a_fall_aborts_damped_and_disabled(repo_root, tmp_path, extra, cause):
    # the controllers composed, for the CI's time: the abort is the monitor's and the hardware bridge's
    # (a process of its own either way); the separate graph runs the whole trial above
    proc = _start(repo_root, tmp_path, *extra, "--composed")
    lines = _Lines(proc)
    out, tail = _finish(proc, lines)
    assert proc.returncode == 1, tail  # aborted: the JSON is written, the status says so
    report = json.loads(out)
    assert report["aborted"].startswith(cause), (report["aborted"], tail)
    summary = _check_ended_safely(tmp_path, report, tail, min_steps=0 if cause.startswith("fall") else 1)
    assert summary["aborted"] == report["aborted"]  # in the bag, and so in the report
    if cause.startswith("fall"):
        assert "/hardware_bridge/damp: damping (~/damp)" in tail, tail


def _estop():
    """Press the e-stop: ``true`` on /walker/estop (reliable, from a node of this test)."""
    import rclpy
    from rclpy.duration import Duration
    from std_msgs.msg import Bool

    from msgs_py.topics import ESTOP, USER_QOS

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("test_estop_button", context=context)
        pub = node.create_publisher(Bool, ESTOP, USER_QOS)
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert pub.get_subscription_count() > 0, "no one listens on /walker/estop"
        pub.publish(Bool(data=True))
        # reliable, but a writer destroyed at once can take its sample with it: wait for the bridge's ack
        assert pub.wait_for_all_acked(Duration(seconds=30)), "the e-stop was not acknowledged"
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.slow
@pytest.mark.parametrize("how", ["estop", "ctrl-c"])
def test_an_estop_or_ctrl_c_mid_walk_aborts(repo_root, tmp_path, how):
    # composed: as above; long, so that the walk outlasts an e-stop slowed by a loaded machine
    proc = _start(repo_root, tmp_path, "--composed", duration=30.0)
    lines = _Lines(proc)
    try:
        assert lines.wait_for("step   2", 300), "".join(lines.lines)[-3000:]
        if how == "estop":
            _estop()
        else:
            proc.send_signal(signal.SIGINT)  # the terminal's Ctrl-C: the trial alone (its children have
            # sessions of their own, walker_ros.processes)
    finally:
        out, tail = _finish(proc, lines)
    assert proc.returncode == 1, tail
    report = json.loads(out)
    want = "e-stop: e-stop on /walker/estop" if how == "estop" else "Ctrl-C"
    assert report["aborted"] == want, (report["aborted"], tail)
    if how == "ctrl-c":
        assert "/hardware_bridge/damp: damping (~/damp)" in tail, tail
    _check_ended_safely(tmp_path, report, tail)


# ------------------------------------------------------------------- the robot's bridge (not emulated)
def test_the_robot_bridge_gives_its_time_odometry_and_preflight(ros, tmp_path):
    """``--robot can``'s bridge: not emulated, realtime, ``publish_clock`` -- the robot's time (its bus
    cycles) on /clock and in the samples' stamps, /odom from the boom encoders, and ~/preflight -- against
    bench motors (a free-shaft emulator in this process) on virtual buses."""
    from nav_msgs.msg import Odometry
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    from hardware_bridge.bridge_node import HardwareBridge
    from msgs_py.topics import CLOCK, CONTROL_QOS, JOINT_STATES, ODOM, TOPIC_QOS

    yaml_text = tmp_path / "can.yaml"
    yaml_text.write_text(Path(load_can_config().source).read_text().replace("interface: socketcan",
                                                                            "interface: virtual"))
    config = load_can_config(yaml_text)
    bench = RobotEmulator(config, PERIOD_S, sim=None)  # free shafts at joint zero: the hips off the harness
    bench.set_boom((1.25, 0.47, 0.1), (0.3, 0.0, 0.0))  # the board sends its angles (sensors.boom)
    bench.start()
    try:
        # 100 Hz: the probe's one executor takes every message of three streams, behind the bridge's loop
        params = {"can_config": str(yaml_text), "publish_clock": True, "control_period_s": 0.01,
                  "use_sim_time": False}
        bridge = HardwareBridge(context=ros.context,
                                parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        ros.add(bridge)
        # made first: the DDS match of the client's reply reader with the service takes a while after
        # wait_for_service says the service is there, and a request sent before it loses its reply
        client = ros.node.create_client(Trigger, "/hardware_bridge/preflight")
        clocks, odoms, stamps = [], [], []
        subs = [ros.node.create_subscription(Clock, CLOCK, clocks.append, TOPIC_QOS[CLOCK]),
                ros.node.create_subscription(Odometry, ODOM, odoms.append, CONTROL_QOS),
                ros.node.create_subscription(JointState, JOINT_STATES,
                                             lambda m: stamps.append(m.header.stamp), CONTROL_QOS)]
        heard = ros.spin_until(lambda: len(clocks) >= 20 and odoms and len(stamps) >= 20, 60.0, bridge=bridge)
        assert heard, (len(clocks), len(odoms), len(stamps), bridge.core.cycles)
        for s in subs:  # the probe's one executor would serve the service's reply after the samples
            ros.node.destroy_subscription(s)
        times = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
        assert times[0] < 5.0 and all(b > a for a, b in zip(times, times[1:], strict=False))
        assert all(round(t / 0.01, 6).is_integer() for t in times)  # the period grid
        assert {(s.sec, s.nanosec) for s in stamps} & {(c.clock.sec, c.clock.nanosec) for c in clocks}
        pose, twist = odoms[-1].pose.pose, odoms[-1].twist.twist
        assert (pose.position.x, pose.position.z) == pytest.approx((1.25, 0.47), abs=1e-3)
        assert pose.orientation.y == pytest.approx(math.sin(0.05), abs=1e-3)
        assert twist.linear.x == pytest.approx(0.3, abs=1e-2)
        assert client.wait_for_service(timeout_sec=10.0)
        fut = client.call_async(Trigger.Request())
        assert ros.spin_until(fut.done, bridge=bridge)
        answer = fut.result()
        assert not answer.success
        hips = r"left_hip \(motor 1 on can0\): position -?0\.000\d, not the harness pose 0\.318 \+- 0\.2"
        assert re.search(hips, answer.message), answer.message
        assert bridge.core.state is State.INACTIVE  # a preflight arms nothing
    finally:
        bench.stop()
