"""BridgeCore + RobotEmulator on python-can's ``virtual`` bus, ROS-free (DESIGN §5: safety on hardware, bad
input).

Every test opens its own emulator and core, on virtual channels named after the test (python-can's virtual
channels are process-global), and closes both even when it fails. They check behaviour: what the device
models latched, what the safety machine did, what was counted. Timeouts are only bounds: ``BOUND_S`` when
every reply is due (a cycle returns as soon as they are in), ``SHORT_S`` when one is known to be missing.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import can
import mujoco
import pytest

from hardware_bridge.config import CanConfig, load_can_config
from hardware_bridge.core import BridgeCore
from hardware_bridge.emulator import HEARTBEAT_S, RobotEmulator
from hardware_bridge.protocols import odrive
from hardware_bridge.protocols.base import Frame
from hardware_bridge.protocols.emulated import MitMotorModel
from hardware_bridge.protocols.mit import EXIT_MOTOR_MODE, MIT_MODELS, MitCodec, MitDriver
from hardware_bridge.safety import State
from sim_bridge.sim import WalkerSim

PERIOD_S = 0.002
BOUND_S = 0.5
SHORT_S = 0.01
HIPS = ("left_hip", "right_hip")
LEGS = ("left_leg", "right_leg")
JOINTS = HIPS + LEGS
M_PER_RAD = 0.0031830989  # params/can.yaml: the legs' screw, 20 mm lead / 2 pi

# One code step of each MIT field (AK80-9): a decoded value is within one step of what was encoded.
AK = MIT_MODELS["AK80-9"]
P_STEP, V_STEP = 2 * AK.p_max / 65535, 2 * AK.v_max / 4095
KP_STEP, KD_STEP, T_STEP = AK.kp_max / 4095, AK.kd_max / 4095, 2 * AK.t_max / 4095
CODEC = MitCodec(AK)
LIMP = MitDriver("AK80-9").poll(1)[0].data  # the zero-gain, zero-torque poll of a disabled MIT motor
TURN_STEP_RAD = 2 * math.pi * 0.001  # ODrive Set_Input_Pos vel_ff / torque_ff: int16 x 0.001


def can_config(tag: str, joints=None, **safety) -> CanConfig:
    """The shipped params/can.yaml on virtual channels of this test only; no arm ramp unless asked."""
    cfg = load_can_config().with_interface("virtual")
    buses = {n: dataclasses.replace(b, channel=f"{tag}/{n}") for n, b in cfg.buses.items()}
    return dataclasses.replace(cfg, buses=buses, joints={**cfg.joints, **(joints or {})},
                               safety=dataclasses.replace(cfg.safety, **{"arm_ramp_s": 0.0, **safety}))


@dataclass
class Rig:
    config: CanConfig
    sim: WalkerSim | None
    emulator: RobotEmulator
    core: BridgeCore

    def run(self, n: int, timeout: float = BOUND_S, command: dict | None = None) -> None:
        for _ in range(n):
            if command is not None:
                self.core.command(**command)
            self.core.cycle(timeout)

    def run_until(self, done: Callable[[], bool], max_cycles: int, timeout: float = BOUND_S) -> bool:
        for _ in range(max_cycles):
            if done():
                return True
            self.core.cycle(timeout)
        return done()

    def model(self, joint: str):
        return self.emulator.devices[joint].model

    def energized(self, joint: str) -> bool:
        m = self.model(joint)
        return m.enabled if isinstance(m, MitMotorModel) else m.output().mode != "idle"

    def fresh(self) -> bool:
        return all(r.age_periods == 0 for r in self.core.readings.values())

    def arm(self) -> None:
        ok, why = self.core.arm()
        assert ok, why


@pytest.fixture
def rig(request):
    """``rig(plant=True, config=None, sim=None, emulator=None, **safety) -> Rig``: emulator (lockstep with a
    WalkerSim plant, or bench mode with ``plant=False``; ``emulator``: more RobotEmulator keywords) and an
    opened core; everything is closed after the test."""
    closers = []

    def make(*, plant: bool = True, config: CanConfig | None = None, sim: WalkerSim | None = None,
             period_s: float = PERIOD_S, start_push=(0.0, 0.0), record: bool = False,
             emulator: dict | None = None, **safety) -> Rig:
        cfg = config or can_config(request.node.name, **safety)
        if plant and sim is None:
            sim = WalkerSim(keyframe="ready")
        emu = RobotEmulator(cfg, period_s, sim if plant else None, start_push=start_push, **(emulator or {}))
        emu.record_frames = record
        emu.start()
        closers.append(emu.stop)
        core = BridgeCore(cfg, period_s)
        try:
            core.open()
        except Exception:
            core.buses.close()
            raise
        closers.append(core.close)
        return Rig(cfg, sim, emu, core)

    try:
        yield make
    finally:
        errors = []
        for close in reversed(closers):  # the core first (it disables the motors), then the emulator
            try:
                close()
            except Exception as err:  # noqa: BLE001 -- close the rest, then report the first
                errors.append(err)
        if errors:
            raise errors[0]


def _message(frame: Frame) -> can.Message:
    return can.Message(arbitration_id=frame.arbitration_id, data=frame.data, is_extended_id=False,
                       is_remote_frame=frame.is_remote, dlc=frame.length)


def _bus_ids(cfg: CanConfig, bus: str) -> tuple[set[int], set[int], bool]:
    """The MIT motor ids, the ODrive node ids on ``bus``, and whether the sensor board is on it."""
    on = cfg.joints_on(bus).values()
    mit = {j.motor_id for j in on if j.protocol == "mit"}
    return mit, {j.motor_id for j in on if j.protocol == "odrive"}, cfg.sensors.bus == bus


def _queued(r: Rig, n: int, timeout_s: float = 10.0) -> bool:
    """Wait until ``n`` frames have come in to the core and wait in its receive queue, not yet taken."""
    end = time.monotonic() + timeout_s
    while r.core.buses._queue.qsize() < n and time.monotonic() < end:
        time.sleep(0.0005)
    return r.core.buses._queue.qsize() >= n


def _odrive_name(frame: Frame) -> str:
    return odrive.MESSAGES["0.6"][frame.arbitration_id & odrive.CMD_ID_MASK].name


# ---------------------------------------------------------------------------------------------------------
def test_nothing_is_energized_before_arm(rig):
    r = rig(record=True)
    for _ in range(50):
        assert not r.core.command(position={"left_leg": 0.01}, effort={"left_hip": 5.0})
        r.core.cycle(BOUND_S)
    assert r.core.state is State.INACTIVE and r.core.safety.ignored == 50
    assert r.fresh()  # the motors were polled and answered
    assert not any(r.energized(j) for j in JOINTS)
    assert r.emulator.cycles >= 50 and r.emulator.steps == 0  # the plant hangs in its harness
    seen = [(j, f) for _, j, f in r.emulator.frames_seen]
    assert {j for j, _ in seen} == set(JOINTS)
    for joint, frame in seen:  # on the wire: disable, then read-only polls; never an enable or a setpoint
        if joint in HIPS:
            assert frame.data in (EXIT_MOTOR_MODE, LIMP), frame
        elif frame.is_remote:  # the state, and now and then the temperatures (core.STATUS_POLL_S)
            assert _odrive_name(frame) in ("Get_Encoder_Estimates", "Get_Temperature")
        else:
            assert _odrive_name(frame) == "Set_Axis_State", frame
            assert odrive.message("0.6", "Set_Axis_State").unpack(frame.data)["axis_requested_state"] == \
                odrive.AXIS_STATE_IDLE


@pytest.mark.parametrize("joint", ["left_hip", "right_leg"])
def test_arm_is_refused_while_a_motor_is_silent_and_names_it(rig, joint):
    r = rig()
    r.emulator.silence(joint)
    r.run(r.config.safety.stale_reply_periods + 2, timeout=SHORT_S)
    ok, why = r.core.arm()
    assert not ok and joint in why and "no reply" in why
    assert all(other not in why for other in JOINTS if other != joint)
    r.run(3, timeout=SHORT_S)
    assert r.core.state is State.INACTIVE
    assert not any(r.energized(j) for j in JOINTS) and r.emulator.steps == 0

    r.emulator.silence(joint, False)
    assert r.run_until(r.fresh, 20)
    r.arm()
    r.run(3)
    assert r.core.state is State.ACTIVE
    assert all(r.model(j).enabled for j in HIPS)
    assert all(r.model(j).output().mode == "position" for j in LEGS)
    assert r.emulator.steps > 0  # out of the harness: the plant moves


def test_commands_and_readings_go_through_the_transmission(rig, request):
    shipped = load_can_config()
    assert shipped.joints["left_leg"].m_per_rad == pytest.approx(M_PER_RAD)
    joints = {"right_hip": dataclasses.replace(shipped.joints["right_hip"], gear_ratio=3.0,
                                               zero_offset_rad=0.2),
              "left_leg": dataclasses.replace(shipped.joints["left_leg"], zero_offset_rad=2.0)}
    cfg = can_config(request.node.name, joints=joints)
    # by hand, not through JointConfig: motor = zero + direction * gear * q (rotary),
    # zero + direction * q / m_per_rad (linear); slope = d joint / d motor
    to_motor = {"left_hip": lambda q: q, "right_hip": lambda q: 0.2 - 3.0 * q,
                "left_leg": lambda q: 2.0 + q / M_PER_RAD, "right_leg": lambda q: -q / M_PER_RAD}
    slope = {"left_hip": 1.0, "right_hip": -1.0 / 3.0, "left_leg": M_PER_RAD, "right_leg": -M_PER_RAD}

    sim = WalkerSim(keyframe="ready")
    state = {"left_hip": (0.3, 1.5), "right_hip": (-0.25, -0.8), "left_leg": (-0.03, 0.05),
             "right_leg": (0.02, -0.04)}
    for j, (q, qd) in state.items():
        sim.data.joint(j).qpos[0], sim.data.joint(j).qvel[0] = q, qd
    mujoco.mj_forward(sim.model, sim.data)
    r = rig(config=cfg, sim=sim)
    r.run(3)
    truth = sim.sensors()

    # plant -> motors (the emulator's side) -> replies -> joints (the bridge's side), within the codec steps
    for j in HIPS:
        q, qd = state[j]
        assert r.model(j).position_rad == pytest.approx(to_motor[j](q), abs=1e-12)
        assert r.model(j).velocity_rad_s == pytest.approx(qd / slope[j], abs=1e-12)
    for j, (q, qd) in state.items():
        reading = r.core.readings[j]
        p_tol, v_tol = (P_STEP * abs(slope[j]), V_STEP * abs(slope[j])) if j in HIPS else (1e-6, 1e-6)
        assert reading.position == pytest.approx(q, abs=p_tol), j
        assert reading.velocity == pytest.approx(qd, abs=v_tol), j
    sample = r.core.sample()
    # the springs' 10 um; the boom's 1 urad angles: R um of x and z (tests/test_can_boom.py: within half)
    boom_lsb = cfg.sensors.boom.radius_m * 1e-6
    for name in ("boom_x", "boom_z", "boom_pitch", "left_spring", "right_spring"):
        lsb = 1e-5 if name.endswith("spring") else boom_lsb if name in ("boom_x", "boom_z") else 1e-6
        assert sample.position[name] == pytest.approx(truth.position[name], abs=lsb), name
        assert sample.velocity[name] == pytest.approx(truth.velocity[name], abs=1e-3), name

    # armed, nothing commanded: hips hold the arm position with hold_kp, at the motor kp * slope**2
    hold = {j: r.core.readings[j].position for j in JOINTS}
    r.arm()
    r.run(1)
    for j in HIPS:
        p, v, kp, kd, t = r.model(j).command
        assert p == pytest.approx(to_motor[j](hold[j]), abs=P_STEP)
        assert kp == pytest.approx(cfg.joints[j].hold_kp * slope[j] ** 2, abs=KP_STEP)
        assert kd == 0.0 and abs(t) <= T_STEP
    for j in LEGS:
        out = r.model(j).output()
        assert out.mode == "position" and out.position_rad == pytest.approx(to_motor[j](hold[j]), abs=1e-5)

    # efforts (N*m at the joint) -> motor torque = effort * slope; positions and velocities -> motor rad
    def command(periods: int, **kw) -> None:  # a leg's position moves at most velocity_max a period
        for _ in range(periods):
            r.core.command(**kw)
            r.run(1)

    # the legs' targets 1 cm from their readings: reached within 2 periods at 2.5 m/s
    command(3, effort={"left_hip": 2.0, "right_hip": 1.5}, position={"left_leg": -0.02, "right_leg": 0.01},
            velocity={"right_leg": 0.05})
    for j, effort in (("left_hip", 2.0), ("right_hip", 1.5)):
        p, v, kp, kd, t = r.model(j).command
        assert t == pytest.approx(effort * slope[j], abs=T_STEP), j
        assert kp == 0.0 and kd == 0.0 and p == pytest.approx(to_motor[j](hold[j]), abs=P_STEP)
    left, right = r.model("left_leg").output(), r.model("right_leg").output()
    assert left.mode == right.mode == "position"
    assert left.position_rad == pytest.approx(to_motor["left_leg"](-0.02), abs=1e-5)
    assert abs(left.velocity_rad_s) <= TURN_STEP_RAD
    assert right.position_rad == pytest.approx(to_motor["right_leg"](0.01), abs=1e-5)
    assert right.velocity_rad_s == pytest.approx(0.05 / slope["right_leg"], abs=TURN_STEP_RAD)

    # beyond the joint limits: clamped (and counted) before the transmission
    command(1, effort={"left_hip": 25.0, "right_hip": -25.0}, position={"left_leg": 0.09, "right_leg": -0.2},
            velocity={"right_leg": 0.0})  # beyond, within safety.command_margin
    assert r.model("left_hip").command[4] == pytest.approx(18.0 * slope["left_hip"], abs=T_STEP)
    assert r.model("right_hip").command[4] == pytest.approx(-18.0 * slope["right_hip"], abs=T_STEP)
    command(40, effort={"left_hip": 0.0, "right_hip": 0.0}, position={"left_leg": 0.09, "right_leg": -0.2},
            velocity={"right_leg": 0.0})
    for j, limit in (("left_leg", 0.045), ("right_leg", -0.155)):
        assert r.model(j).output().position_rad == pytest.approx(to_motor[j](limit), abs=1e-5)
    assert all(r.core.safety.clamped[j] >= 1 for j in JOINTS)


def test_watchdog_damps_every_motor_then_disables(rig):
    damping_s = 0.02
    r = rig(damping_s=damping_s, record=True)
    r.run(3)
    r.arm()
    hold = {j: r.core.readings[j].position for j in LEGS}
    r.run(5, command={"effort": {"left_hip": 0.0, "right_hip": 0.0}, "position": hold})
    assert r.core.state is State.ACTIVE
    mark = len(r.emulator.frames_seen)
    r.run(2)  # the commands stop
    assert r.core.state is State.DAMPING and "watchdog" in r.core.safety.reason
    for j in HIPS:  # kd-only frames: kp 0, kd = damping_kd * slope**2, no torque
        m = r.model(j)
        p, v, kp, kd, t = m.command
        assert m.enabled and kp == 0.0 and abs(t) <= T_STEP and abs(p) <= P_STEP and abs(v) <= V_STEP
        assert kd == pytest.approx(r.config.joints[j].damping_kd, abs=KD_STEP) and kd > 0
        frames = [CODEC.unpack_cmd(f.data) for _, jj, f in r.emulator.frames_seen[mark:] if jj == j]
        assert frames and frames[-1][2] == 0.0 and frames[-1][3] > 0.0
    for j in LEGS:  # velocity control towards 0, the velocity gain set to the damping
        out = r.model(j).output()
        assert out.mode == "velocity" and out.velocity_rad_s == 0.0 and out.torque_nm == 0.0
        assert out.vel_gain == pytest.approx(r.config.joints[j].damping_kd * M_PER_RAD**2, rel=1e-6)
        names = [_odrive_name(f) for _, jj, f in r.emulator.frames_seen[mark:] if jj == j]
        assert {"Set_Vel_Gains", "Set_Controller_Mode", "Set_Input_Vel"} <= set(names)

    damping_periods = math.ceil(damping_s / PERIOD_S)
    r.run(damping_periods)  # damping lasts damping_s (counted in periods) ...
    assert r.core.state is State.DAMPING and all(r.energized(j) for j in JOINTS)
    r.run(1)  # ... then every motor is disabled
    assert r.core.state is State.INACTIVE
    assert not any(r.energized(j) for j in JOINTS)
    steps = r.emulator.steps
    assert not r.core.command(effort={"left_hip": 1.0})
    r.run(5)
    assert r.emulator.steps == steps and not any(r.energized(j) for j in JOINTS)


def test_estop_disables_every_motor_at_once_and_arm_waits_for_clear(rig):
    r = rig()
    r.run(3)
    r.arm()
    r.run(5, command={"effort": {"left_hip": 0.5, "right_hip": -0.5}})
    assert all(r.energized(j) for j in JOINTS)
    r.core.safety.estop()
    r.run(1)
    assert r.core.state is State.ESTOP
    assert not any(r.energized(j) for j in JOINTS)
    assert all(r.model(j).axis_error & odrive.ESTOP_REQUESTED["0.6"] for j in LEGS)
    assert not r.core.command(effort={"left_hip": 0.5})
    for _ in range(3):
        ok, why = r.core.arm()
        assert not ok and "estop" in why
        r.run(2)
        assert not any(r.energized(j) for j in JOINTS)

    ok, why = r.core.safety.clear()
    assert ok, why
    r.run(3)
    assert r.core.state is State.INACTIVE and all(r.model(j).axis_error == 0 for j in LEGS)
    r.arm()
    r.run(2)
    assert r.core.state is State.ACTIVE and all(r.energized(j) for j in JOINTS)


def test_bus_off_faults_naming_the_bus_then_recovers(rig):
    r = rig(damping_s=0.02)
    r.run(3)
    r.arm()
    r.run(3)
    bus = r.config.joints["left_hip"].bus  # can0 in params/can.yaml
    stats = r.core.buses.stats[bus]
    r.emulator.bus_off(bus, 0.05)
    assert r.run_until(lambda: r.core.state is State.FAULT, 100, timeout=SHORT_S)
    assert stats.bus_off == 1 and stats.error_frames >= 1
    assert bus in r.core.safety.reason  # "bus can0: bus-off" (or its motors, silent on can0)
    assert r.run_until(lambda: stats.down_since is None and r.fresh(), 300, timeout=SHORT_S)
    assert r.core.state is State.FAULT and stats.bus_off == 1 and stats.reopened == 0  # latched
    assert not r.core.arm()[0]
    ok, why = r.core.safety.clear()
    assert ok, why
    r.run(3)
    assert r.core.state is State.INACTIVE and r.fresh()
    r.arm()
    r.run(3)
    assert r.core.state is State.ACTIVE and all(r.energized(j) for j in JOINTS)


def test_a_damping_entry_lost_to_a_bus_off_is_sent_again_once_the_bus_is_back(rig):
    """An ODrive enters damping by two one-off frames (its velocity gain, then velocity control); each
    period after only asks it for velocity 0, which an axis still in position control ignores. A bus-off
    that loses those frames left that leg holding its last position stiffly through the whole damping
    (found by bench/fault_matrix_can.py: right_leg never damped). They go out again when the bus is back."""
    r = rig(damping_s=2.0)
    r.run(3)
    r.arm()
    r.run(3)
    bus = r.config.joints["left_leg"].bus
    stats = r.core.buses.stats[bus]
    r.emulator.bus_off(bus, 0.05)
    assert r.run_until(lambda: r.core.state is State.FAULT, 100, timeout=SHORT_S)
    assert r.run_until(lambda: stats.down_since is None and r.fresh(), 300, timeout=SHORT_S)
    r.run(3)
    assert r.core.safety.energized  # still damping (2 s)
    out = r.model("left_leg").output()
    assert out.mode == "velocity" and out.velocity_rad_s == 0.0, out
    assert "left_leg" in r.emulator.damping_cycle


def test_dropped_replies_are_late_then_stale_and_named(rig):
    r = rig()
    r.run(3)
    r.arm()
    r.run(2)
    r.emulator.drop_replies("right_hip", 0.3)
    late = r.core.late_cycles
    ages = []
    for _ in range(200):
        r.core.cycle(SHORT_S)
        ages.append(r.core.readings["right_hip"].age_periods)
    assert r.core.late_cycles - late >= 20
    assert ages.count(0) >= 100  # it keeps answering: the reading keeps being refreshed
    assert max(ages) < r.config.safety.stale_reply_periods and r.core.state is State.ACTIVE

    r.emulator.drop_replies("right_hip", 1.0)
    assert r.run_until(lambda: r.core.state is State.FAULT, 3 * r.config.safety.stale_reply_periods,
                       timeout=SHORT_S)
    j = r.config.joints["right_hip"]
    assert f"right_hip: no reply from motor {j.motor_id} on {j.bus}" in r.core.safety.reason


def test_malformed_frames_are_counted_never_raised(rig):
    r = rig(plant=False)
    r.run(3)
    rng = random.Random(20261207)
    base = r.config.sensors.base_id
    board_ids = set(range(base + 1, base + 5))
    layout = {b: _bus_ids(r.config, b) for b in r.config.buses}

    def ours(bus: str, i: int) -> bool:  # the bridge listens to the MIT master id 0, ODrive nodes, the board
        mit, nodes, board = layout[bus]
        return (bool(mit) and i == 0) or i >> 5 in nodes or (board and i in board_ids)

    interesting = {b: [*([0, *mit] if mit else []), *(n << 5 | c for n in nodes for c in range(32)),
                       *([r.config.sensors.sync_id, *board_ids] if board else [])]
                   for b, (mit, nodes, board) in layout.items()}
    frames: list[tuple[str, can.Message]] = []
    passed = dict.fromkeys(layout, 0)  # well-formed frames the filters pass: at most this many are malformed
    certain = dict.fromkeys(layout, 0)  # ... of which these cannot be any reply
    broken = dict.fromkeys(layout, 0)  # frames whose DLC disagrees with their data (no Frame can hold them)
    filtered = dict.fromkeys(layout, 0)
    for _ in range(10_000):
        bus = rng.choice(list(layout))
        i = rng.choice(interesting[bus]) if rng.random() < 0.5 else rng.randrange(0x800)
        dlc = rng.randrange(9)
        remote = rng.random() < 0.1
        bad = not remote and rng.random() < 0.02
        if remote:
            msg = can.Message(arbitration_id=i, is_extended_id=False, is_remote_frame=True, dlc=dlc)
        elif bad:
            msg = can.Message(arbitration_id=i, is_extended_id=False, data=rng.randbytes(dlc),
                              dlc=(dlc + 1 + rng.randrange(8)) % 9, check=False)
        else:
            msg = can.Message(arbitration_id=i, is_extended_id=False, data=rng.randbytes(dlc))
        frames.append((bus, msg))
        if not ours(bus, i):
            filtered[bus] += 1
            continue
        if bad:
            broken[bus] += 1
            continue
        passed[bus] += 1
        mit, nodes, board = layout[bus]
        if i in board_ids and board:
            certain[bus] += remote or dlc != 8
        elif i == 0:
            certain[bus] += remote or dlc not in (6, 7, 8) or msg.data[0] not in mit
        else:
            m = odrive.MESSAGES["0.6"].get(i & odrive.CMD_ID_MASK)
            certain[bus] += remote or m is None or m.sender != "axis" or dlc != m.length

    errors: list[BaseException] = []

    def inject() -> None:
        try:
            with contextlib.ExitStack() as stack:
                buses = {b: stack.enter_context(can.Bus(interface="virtual", channel=cfg.channel))
                         for b, cfg in r.config.buses.items()}
                for k, (bus, msg) in enumerate(frames):
                    buses[bus].send(msg)
                    if k % 100 == 99:
                        time.sleep(0.001)
        except BaseException as err:  # noqa: BLE001 -- reported by the test thread
            errors.append(err)

    injector = threading.Thread(target=inject, name="fuzz-injector")
    injector.start()
    cycles = 0
    try:
        while injector.is_alive():
            r.core.cycle(BOUND_S)  # must never raise
            cycles += 1
    finally:
        injector.join(timeout=30)
    assert not errors and not injector.is_alive() and cycles > 0
    stats = r.core.buses.stats
    assert r.run_until(lambda: all(stats[b].filtered == filtered[b] for b in layout), 200)
    r.run(3)

    for bus in layout:
        assert stats[bus].malformed == broken[bus], bus  # counted by the bus layer
        counted = sum(n for k, n in r.core.malformed.items() if k.startswith(f"{bus}: "))
        assert certain[bus] <= counted <= passed[bus], (bus, certain[bus], counted, passed[bus])
    assert sum(certain.values()) > 1000
    # the real replies are still taken: fresh readings that agree with the motors; nothing was energized
    # (a cycle's bound can pass before a loaded machine's emulator replies: that period stale, the next not)
    assert r.run_until(lambda: r.fresh() and r.core.sensor_age == 0, 50), (r.core.sensor_age, r.fresh())
    assert r.core.state is State.INACTIVE
    for j in HIPS:
        joint = r.config.joints[j]
        motor = r.model(j).position_rad
        assert r.core.readings[j].position == pytest.approx(joint.to_joint(motor), abs=P_STEP)
    assert not any(r.energized(j) for j in JOINTS)


@pytest.mark.parametrize("joint", ["left_hip", "right_leg"])
def test_a_motor_error_code_faults_naming_the_joint_and_the_code(rig, joint):
    r = rig(damping_s=0.02)
    r.run(3)
    r.arm()
    r.run(3)
    r.emulator.set_error(joint, 0x4)
    # MIT: in every reply; ODrive: in its cyclic heartbeat
    assert r.run_until(lambda: r.core.state is State.FAULT, 3 * round(HEARTBEAT_S / PERIOD_S))
    assert f"{joint}: motor error code 0x4" in r.core.safety.reason
    assert r.core.errors[joint] == 0x4
    r.run(math.ceil(0.02 / PERIOD_S) + 2)  # damping, then every motor disabled
    assert r.core.state is State.FAULT and not any(r.energized(j) for j in JOINTS)


@pytest.mark.parametrize(("fault", "words"), [
    ({"position": math.nan}, "(pos_estimate: non-finite estimate (nan, "),
    ({"velocity": -math.inf}, "(pos_estimate: non-finite estimate ("),
])
def test_an_unreadable_estimate_faults_at_once_naming_the_joint(rig, fault, words):
    """A sensor fault: the ODrive answers, with a NaN or inf estimate (float32 carries both). No reading is
    ever non-finite (the reply is refused), and the robot is damped in the next period, not after the
    stale-reply periods of a silent motor."""
    r = rig(damping_s=0.02)
    r.run(3)
    r.arm()
    r.run(3)
    r.emulator.devices["right_leg"].model.encoder_fault.update(fault)
    r.run(2)  # the reply of the period after, then the tick that reads it
    assert r.core.state is State.FAULT, r.core.safety.reason
    assert f"right_leg: motor 4 on can1 sent an unreadable value {words}" in r.core.safety.reason
    assert all(math.isfinite(v) for v in (r.core.readings["right_leg"].position,
                                          r.core.readings["right_leg"].velocity))
    r.emulator.devices["right_leg"].model.encoder_fault.clear()  # it reads again: no longer a problem
    r.run(2)
    assert "right_leg" not in r.core.unreadable


def test_a_heartbeat_is_read_but_is_not_the_cycles_state_reply(rig):
    """An ODrive heartbeat carries the axis error and state, no position: a silent axis whose heartbeat
    still comes must age (and the cycle count as late), not pass as answered."""
    r = rig(plant=False)
    r.run(3)
    r.emulator.silence("left_leg")
    leg = r.config.joints["left_leg"]
    heartbeat = odrive.make_frame(leg.firmware, leg.motor_id, "Heartbeat", 0x10, odrive.AXIS_STATE_IDLE, 0, 1)
    with can.Bus(interface="virtual", channel=r.config.buses[leg.bus].channel) as bus:
        for _ in range(3):
            age, late = r.core.readings["left_leg"].age_periods, r.core.late_cycles
            bus.send(_message(heartbeat))
            r.core.cycle(SHORT_S)
            assert r.core.readings["left_leg"].age_periods == age + 1
            assert r.core.late_cycles == late + 1
    assert r.core.motor_state["left_leg"] == "IDLE" and r.core.readings["left_leg"].error_code == 0x10
    assert not r.core.malformed


def test_a_late_reply_does_not_pass_for_the_next_periods(rig):
    """Replies that come after a period's deadline are taken before the next period's frames go out, so
    every later period still reads its own replies (bench mode: a leg goes straight to its target, so its
    reply carries the position commanded in the same period)."""
    r = rig(plant=False)
    r.run(3)
    r.arm()
    start = r.core.readings["left_leg"].position
    lagging = 0
    for k in range(60):
        target = start - 1e-5 * k
        r.core.command(position={"left_leg": target})
        if k == 10:
            r.core.cycle(0.0)  # a late period: its replies arrive after its deadline ...
            assert _queued(r, sum(r.core._expected().values()))  # ... but before the next period begins
            continue
        r.core.cycle(BOUND_S)
        lagging += r.core.readings["left_leg"].position != pytest.approx(target, abs=1e-9)
    assert r.core.late_cycles == 1 and lagging == 0 and r.core.state is State.ACTIVE


def test_walks_with_the_can_bus_in_the_loop(rig, repo_root):
    from gait.controller import WalkerController
    from gait.params import GaitParams, RobotParams, SwingParams
    from walker_config import load_yaml

    params = repo_root / "params"
    robot = load_yaml(RobotParams, params / "robot.yaml")
    gait = dataclasses.replace(load_yaml(GaitParams, params / "gait.yaml"), target_speed_mps=0.3)
    swing = load_yaml(SwingParams, params / "swing.yaml")
    period_s = 0.001
    r = rig(period_s=period_s, start_push=(60.0, 0.2))
    sample = r.core.cycle(BOUND_S)
    r.arm()
    ctl = WalkerController(robot, gait, swing)
    x0 = r.sim.torso_pose()[0][0]
    steps0 = r.emulator.steps
    n = round(2.5 / period_s)
    pending = None
    worst = dict.fromkeys(JOINTS, 0.0)
    for _ in range(n):
        tick = ctl.update(r.sim.time_s, sample.position, sample.velocity)
        if pending is not None:
            r.core.command(pending.position, pending.velocity, pending.effort)
        pending = tick.commands
        sample = r.core.cycle(BOUND_S)
        truth = r.sim.sensors().position  # lockstep: the readings are this cycle's plant state
        for j in JOINTS:
            worst[j] = max(worst[j], abs(sample.position[j] - truth[j]))
        assert r.sim.torso_pose()[0][2] > 0.35, f"fell at {r.sim.time_s:.3f} s"
        assert r.core.state is State.ACTIVE, r.core.safety.reason
    assert r.core.late_cycles == 0 and not r.core.malformed
    assert r.emulator.steps - steps0 == n
    assert r.sim.torso_pose()[0][0] - x0 > 0.3  # it walked forward
    assert all(worst[j] <= P_STEP for j in HIPS) and all(worst[j] <= 1e-6 for j in LEGS), worst


def test_late_replies_within_the_deadline_are_taken_beyond_it_they_are_late(rig):
    """Injected reply latency (bench mode, wall time): under the collect deadline every reply is taken in
    its own period; beyond it the period counts as late and the joint's reading ages."""
    r = rig(plant=False)
    r.run(3)
    r.emulator.delay_replies(None, 0.002)
    late = r.core.late_cycles
    r.run(5, timeout=0.5)  # the deadline (500 ms) is far beyond the latency, on a loaded machine too
    assert r.core.late_cycles == late and r.fresh()
    r.emulator.delay_replies("left_hip", 3.0)
    r.core.cycle(0.5)  # a 500 ms deadline: left_hip's reply is 3 s late, right_hip's 2 ms
    assert r.core.late_cycles == late + 1
    assert r.core.readings["left_hip"].age_periods == 1 and r.core.readings["right_hip"].age_periods == 0


def test_an_odrive_that_drops_out_of_closed_loop_while_armed_is_a_fault(rig):
    """Its heartbeat (every 0.1 s) says so; the bridge names the joint and damps everything."""
    r = rig()
    r.run(3)
    r.arm()
    hold = {"effort": {"left_hip": 0.0, "right_hip": 0.0}, "velocity": {"left_leg": 0.0, "right_leg": 0.0}}
    r.run(round(0.3 / PERIOD_S), command=hold)
    assert r.core.state is State.ACTIVE, r.core.safety.reason
    r.model("right_leg").axis_state = odrive.AXIS_STATE_IDLE  # e.g. a drive-side watchdog or brown-out
    for _ in range(round(0.3 / PERIOD_S)):  # commands keep coming: only the drive is wrong
        r.run(1, command=hold)
        if r.core.state is not State.ACTIVE:
            break
    assert r.core.state is State.FAULT, r.core.safety.reason
    assert "right_leg: drive reports IDLE while armed" in r.core.safety.reason


def test_arming_again_after_damping_restores_the_odrive_velocity_gain(rig):
    """Damping sets an ODrive's velocity gain to the damping kd; the next arm must give the drive back its
    own gain (params/can.yaml odrive_vel_gain), or its position loop would run on the damping gain."""
    r = rig(plant=False, watchdog_periods=1, damping_s=0.004)
    r.run(3)
    r.arm()
    r.run(2, command={"position": {"left_leg": 0.0}})
    r.run(6)  # no commands: damping, then disabled
    assert r.core.state is State.INACTIVE
    leg = r.model("left_leg")
    assert leg.vel_gain != pytest.approx(r.config.joints["left_leg"].odrive_vel_gain)
    r.arm()
    r.run(2, command={"position": {"left_leg": 0.0}})
    assert leg.vel_gain == pytest.approx(r.config.joints["left_leg"].odrive_vel_gain)


def test_disable_all_names_the_joints_whose_disable_frames_did_not_go_out(rig, monkeypatch):
    """A bus that refuses to send (a full transmit queue, a bus gone): the other motors still get their
    disable frames, and the joints on that bus are named (the bridge's stop logs them as not disabled)."""
    r = rig()
    r.run(3)
    r.arm()
    r.run(3)
    bus = r.config.joints["left_hip"].bus
    on_bus = [n for n in r.config.joints if n in r.config.joints_on(bus)]

    def refuse(msg, timeout=None):
        raise can.CanError("Transmit buffer full")

    monkeypatch.setattr(r.core.buses._buses[bus].bus, "send", refuse)
    assert r.core.disable_all() == on_bus
    monkeypatch.undo()
    assert r.run_until(lambda: not any(r.energized(j) for j in JOINTS if j not in on_bus), 50)
    assert r.core.disable_all() == []


def test_the_legs_velocity_limit_beyond_the_feedforward_frame_is_named():
    """can.yaml's legs may move at 2.5 m/s (the swing leg retracts at up to 2 m/s): 125 turn/s of the
    motor through the 20 mm screw, which Set_Input_Pos's vel_ff (+-32.767 turn/s) cannot carry. The
    bridge says so at start-up, naming the joint and both speeds; a joint within the frame is not named."""
    from hardware_bridge.core import feedforward_notes

    config = load_can_config()
    notes = feedforward_notes(config)
    assert [n.split(":")[0] for n in notes] == ["left_leg", "right_leg"]
    assert "125.0 turn/s" in notes[0] and "(0.655 m/s)" in notes[0]
    slow = {n: dataclasses.replace(j, velocity_max=0.5) if j.protocol == "odrive" else j
            for n, j in config.joints.items()}
    assert feedforward_notes(dataclasses.replace(config, joints=slow)) == []
