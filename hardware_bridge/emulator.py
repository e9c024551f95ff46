"""The robot on python-can's ``virtual`` bus: motor and sensor-board models speaking the real protocols,
driven by the MuJoCo biped (CAN-in-the-loop) or by a bench model of free motor shafts.

python-can's virtual bus lives in one process, so the emulator runs in the bridge's process (the bridge
node's ``emulate`` parameter) or in a test; every frame still goes through the encoders, the bus and the
decoders of the real code path. One thread serves every bus.

Time (``lockstep``, with the MuJoCo plant): the emulated robot's time advances one control period per bus
cycle. The bridge sends the sensor board's SYNC last in each cycle; at the SYNC the plant steps one period
with the setpoints the motors latched, then every motor answers the cycle's frames with the new state and
the board answers the SYNC. So a run is paced by the bridge, as the sim bridge's lockstep is paced by the
controllers; if the bridge stops, the robot's time stops. While any motor is disabled the robot hangs in
its harness (the plant does not move), as a lab holds the robot until it is armed.

Scheduled faults (:class:`Fault`, :func:`parse_faults`; the bridge node's ``emulate_faults``): a fault due at
plant time 0 is in place before the first frame (what a preflight must find), a later one from the first
bus cycle that ends at or after its time -- the same way in every run.

The plant (sim_bridge.sim.WalkerSim): a hip motor's MIT law (kp, kd, t_ff, evaluated every physics step,
as the firmware's loop runs far faster than the bus) drives the hip motor; an ODrive axis in position mode
sets the leg servo's target and integrates its velocity feed-forward between frames (WalkerSim.command's
semantics); a damping or idle axis leaves the servo target on the measured position, so the servo acts as
its damper. Faults are injectable: a silent motor, error codes, a bus-off, dropped and late replies.

Without a plant (``sim=None``, for ``walker can`` bring-up dry runs) each motor is a free shaft (inertia
``BENCH_INERTIA``, viscous ``BENCH_DAMPING``) integrated on the wall clock, and an ODrive in position mode
goes straight to its target.

The sensor board sends what a radial boom's encoders read: gait.boom.BoomGeometry.reading of the plant's
planar ``boom_x``, ``boom_z``, ``boom_pitch`` and their rates, with the geometry of the emulator's own
configuration (``sensors.boom``), so a bridge with the same geometry decodes the plant's planar values back
within the LSB (1 urad: ``radius_m`` um of x and z). :meth:`RobotEmulator.set_boom` puts the boom at a
planar pose (the plant's state; on the bench, which has no plant, the boom stands there): ``walker can
calibrate boom --emulate`` puts the emulated robot at its poses so. The plant is on the planar model's
slides, or on a lab boom's radial arm (:func:`emulated_plant`, ``walker trial --robot can-emulated --boom
radial``) of the configuration's radius and pivot height: the angles so made are then its joints' own.
"""

from __future__ import annotations

import logging
import math
import random
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import can

from gait.boom import BoomReading

from .bus import CAN_ERR_BUSOFF, CAN_ERR_RESTARTED
from .config import CanConfig, JointConfig
from .protocols.base import Frame
from .protocols.emulated import MitMotorModel, OdriveAxisModel, SensorBoardModel
from .protocols.mit import MitLimits
from .protocols.sensors import PLANAR, SPRINGS

__all__ = ["FAULT_KINDS", "Fault", "RobotEmulator", "emulated_plant", "parse_faults"]

log = logging.getLogger(__name__)

BENCH_INERTIA = 0.01  # kg*m^2 at a free motor shaft (bench mode)
BENCH_DAMPING = 0.05  # N*m*s/rad
BENCH_STEP_S = 0.0005  # bench mode: the integration step of an enabled MIT motor's shaft (wall clock)
IDLE_WAIT_S = 0.0005  # the emulator thread waits this long on a bus when nothing came (wall)
HEARTBEAT_S = 0.1  # ODrive's cyclic Heartbeat (axis error, state): heartbeat_rate_ms, 100 by default


#: what :class:`Fault` can do, and what its target and value are
FAULT_KINDS = {
    "silent": "JOINT: the motor stops answering",
    "error": "JOINT=CODE: the motor reports error CODE (MIT byte 7; an ODrive's axis error)",
    "hot": "JOINT=DEGC: the motor reports DEGC (an MIT 8-byte reply; an ODrive's FET temperature)",
    "offset": "JOINT=D: the motor's encoder reads D (rad or m, at the joint) off the truth",
    "reads": "JOINT=V: the motor reports position V (rad or m, at the joint) whatever the truth; nan and inf "
             "for an ODrive (float32 estimates), an MIT motor's inf is its frame's range end",
    "reads-velocity": "JOINT=V: the motor reports velocity V (rad/s or m/s, at the joint), as reads",
    "bus-off": "BUS=S: the bus goes off for S s (wall)",
    "sensors-silent": "(no target): the sensor board stops answering",
}


@dataclass(frozen=True)
class Fault:
    """One scheduled fault: ``kind`` (FAULT_KINDS), its joint or bus, its value, from plant time ``at_s``."""

    kind: str
    target: str = ""
    value: float = 0.0
    at_s: float = 0.0

    def __str__(self) -> str:
        value = "" if self.kind in ("silent", "sensors-silent") else f"={self.value:g}"
        return f"{self.kind}{':' + self.target if self.target else ''}{value}@{self.at_s:g}"


def emulated_plant(config: CanConfig, keyframe: str = "ready", floor_friction: float | None = None,
                   boom: str = "slides"):
    """The emulated robot's MuJoCo plant (sim_bridge.sim.WalkerSim): on the slides, or on a radial lab boom
    (sim_bridge.boom.RadialBoom) of ``config``'s geometry (``sensors: boom:`` radius and pivot height), so the
    board's encoder angles, made from the plant's planar pose with that geometry, are the plant's own
    joints' angles. One construction for the hardware bridge and ``walker replay``. ValueError (WalkerSim's)
    for another boom."""
    from sim_bridge.boom import RadialBoom
    from sim_bridge.sim import WalkerSim

    model = None
    if boom == "radial":
        g = config.sensors.boom
        model = RadialBoom(radius_m=g.radius_m, pivot_height_m=g.pivot_height_m)
    return WalkerSim(keyframe=keyframe, floor_friction=floor_friction, boom=boom, boom_model=model)


def parse_faults(text: str, config: CanConfig) -> tuple[Fault, ...]:
    """``KIND[:TARGET][=VALUE][@T]``, comma-separated (T: plant time, s; default 0), e.g.
    ``error:left_hip=0x20@2.5,hot:right_hip=95``. ValueError naming the entry and what is wrong."""
    faults = []
    for entry in filter(None, (e.strip() for e in text.split(","))):
        head, _, at = entry.partition("@")
        head, _, value = head.partition("=")
        kind, _, target = head.partition(":")
        if kind not in FAULT_KINDS:
            raise ValueError(f"emulated fault {entry!r}: unknown kind {kind!r} (one of "
                             f"{', '.join(FAULT_KINDS)})")
        names = (config.buses if kind == "bus-off" else () if kind == "sensors-silent" else config.joints)
        if names and target not in names:
            raise ValueError(f"emulated fault {entry!r}: {target!r} is not one of {', '.join(names)}")
        if not names and target:
            raise ValueError(f"emulated fault {entry!r}: {kind} takes no target")
        needs_value = kind in ("error", "hot", "offset", "bus-off", "reads", "reads-velocity")
        if needs_value != bool(value):
            raise ValueError(f"emulated fault {entry!r}: {kind} " + ("needs =VALUE" if needs_value
                                                                    else "takes no value"))
        try:
            number = float(int(value, 0)) if kind == "error" else float(value or 0.0)
            at_s = float(at) if at else 0.0
        except ValueError:
            raise ValueError(f"emulated fault {entry!r}: not a number") from None
        sensor = kind in ("reads", "reads-velocity")  # a sensor fault: any float an encoder could report
        if not ((sensor or math.isfinite(number)) and math.isfinite(at_s) and at_s >= 0):
            raise ValueError(f"emulated fault {entry!r}: the value and time must be finite, the time >= 0")
        if sensor and math.isnan(number) and config.joints[target].protocol == "mit":
            raise ValueError(f"emulated fault {entry!r}: an MIT reply's values are 12-16 bit codes, never "
                             "NaN (an ODrive's float32 estimates can be)")
        faults.append(Fault(kind, target, number, at_s))
    return tuple(sorted(faults, key=lambda f: f.at_s))


@dataclass
class _Device:
    joint: str
    cfg: JointConfig
    model: MitMotorModel | OdriveAxisModel
    owed: list[Frame] = field(default_factory=list)  # lockstep: frames to answer after the cycle's step
    silent: bool = False
    drop_probability: float = 0.0
    latency_s: float = 0.0  # this motor's replies go out this late (wall)
    offset_rad: float = 0.0  # the encoder reads this far (motor rad) off the truth (the ``offset`` fault)
    bench_position: float = 0.0  # bench mode: motor shaft state
    bench_velocity: float = 0.0

    @property
    def enabled(self) -> bool:
        m = self.model
        if isinstance(m, MitMotorModel):
            return m.enabled
        return m.output().mode != "idle"


@dataclass
class _BusSide:
    name: str
    bus: can.BusABC
    off_until: float = -math.inf
    restarted_sent: bool = True
    devices: dict[int, _Device] = field(default_factory=dict)


class RobotEmulator:
    """The emulated robot; ``start()`` / ``stop()`` (or ``with``)."""

    def __init__(self, config: CanConfig, period_s: float, sim=None, *, lockstep: bool = True,
                 start_push: tuple[float, float] = (0.0, 0.0), seed: int = 0, faults: tuple[Fault, ...] = (),
                 firmware_limits: Mapping[str, MitLimits] | None = None,
                 reply_length: Mapping[str, int] | None = None):
        self.config = config
        self.period_s = period_s
        self.sim = sim
        self.lockstep = lockstep and sim is not None
        self.start_push = start_push
        self._rng = random.Random(seed)
        self._thread: threading.Thread | None = None
        self._running = False
        self.cycles = 0  # completed bus cycles (lockstep)
        self.steps = 0  # control periods the plant advanced
        self.frames_seen: list[tuple[float, str, Frame]] = []  # (plant time, joint, frame), for tests
        self.damping_cycle: dict[str, int] = {}  # joint -> cycles completed when its motor began damping
        self.damping_at: dict[str, float] = {}  # joint -> the plant's time then (s)
        self.record_frames = False
        self._pushed = False
        self.reply_latency_s = 0.0  # every reply goes out this late (wall): delay_replies
        self._delayed: list[tuple[float, _BusSide, can.Message]] = []
        self._sides: dict[str, _BusSide] = {}
        self.devices: dict[str, _Device] = {}
        for name, j in config.joints.items():
            # MIT: the firmware's ranges and reply length (firmware_limits, reply_length: joint -> what the
            # emulated firmware really uses; default: the configuration's)
            model = (MitMotorModel(j.motor_id, (firmware_limits or {}).get(name) or j.mit_limits(),
                                   reply_len=(reply_length or {}).get(name) or j.mit_reply_length() or 8)
                     if j.protocol == "mit" else OdriveAxisModel(j.motor_id, firmware=j.firmware))
            self.devices[name] = _Device(name, j, model, bench_position=j.to_motor(0.0))
        s = config.sensors
        self.board = SensorBoardModel(base_id=s.base_id, sync_id=s.sync_id) if s.bus else None
        self.boom = s.boom  # gait.boom.BoomGeometry: the plant's planar boom -> the encoders' angles
        # the bench's boom (no plant): the planar pose (x, z, pitch) and rates; level, at x = 0
        self.bench_boom: tuple[tuple[float, float, float], tuple[float, float, float]] = (
            (0.0, s.boom.pivot_height_m, 0.0), (0.0, 0.0, 0.0))
        self._last_bench = time.monotonic()
        self._next_heartbeat = time.monotonic() + HEARTBEAT_S
        self.board_silent = False
        self._faults = sorted(faults, key=lambda f: f.at_s)  # still to come
        self.faults_applied: list[tuple[float, Fault]] = []  # (plant time, fault)
        if sim is not None:
            self._write_states()
        elif self.board is not None:
            self._write_boom(*self.bench_boom)
        self._apply_due_faults(0.0)

    # -- lifecycle -------------------------------------------------------------------------------------
    def start(self) -> None:
        for name, b in self.config.buses.items():
            bus = can.Bus(interface="virtual", channel=b.channel, receive_own_messages=False)
            side = _BusSide(name, bus)
            side.devices = {d.cfg.motor_id: d for d in self.devices.values() if d.cfg.bus == name}
            self._sides[name] = side
        self._running = True
        self._thread = threading.Thread(target=self._serve, name="can-emulator", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """End the thread once it has taken what was sent to the drives before this call."""
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        for side in self._sides.values():
            side.bus.shutdown()
        self._sides.clear()

    def __enter__(self) -> RobotEmulator:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- fault injection -------------------------------------------------------------------------------
    def bus_off(self, bus: str, duration_s: float) -> None:
        """The bus goes off for ``duration_s`` (wall): an error frame, silence, then "restarted"."""
        side = self._sides[bus]
        side.off_until = time.monotonic() + duration_s
        side.restarted_sent = False
        self._send(side, [can.Message(arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True,
                                      is_extended_id=False, dlc=8, data=bytes(8))])

    def silence(self, joint: str, silent: bool = True) -> None:
        self.devices[joint].silent = silent

    def drop_replies(self, joint: str, probability: float) -> None:
        self.devices[joint].drop_probability = probability

    def delay_replies(self, joint: str | None, latency_s: float) -> None:
        """Every reply of ``joint`` (``None``: of every device and the board) goes out ``latency_s`` late."""
        if joint is None:
            self.reply_latency_s = latency_s
        else:
            self.devices[joint].latency_s = latency_s

    def set_error(self, joint: str, code: int) -> None:
        m = self.devices[joint].model
        if isinstance(m, MitMotorModel):
            m.error_code = code
        else:
            m.axis_error = code

    def _apply_due_faults(self, now_s: float) -> None:
        """Put in place every scheduled fault due by ``now_s`` (plant time; wall time in bench mode is
        ignored: there a fault is due only at 0)."""
        while self._faults and self._faults[0].at_s <= now_s + 1e-9:
            f = self._faults.pop(0)
            if f.kind == "silent":
                self.silence(f.target)
            elif f.kind == "error":
                self.set_error(f.target, int(f.value))
            elif f.kind == "hot":
                m = self.devices[f.target].model
                if isinstance(m, MitMotorModel):
                    m.temperature_c = f.value
                else:
                    m.fet_temperature_c = f.value
            elif f.kind == "offset":
                d = self.devices[f.target]
                d.offset_rad = f.value / d.cfg.slope(d.cfg.to_motor(0.0))
                if self.sim is not None:
                    self._write_states()
            elif f.kind in ("reads", "reads-velocity"):
                j, reads = self.devices[f.target].cfg, self.devices[f.target].model.encoder_fault
                if f.kind == "reads":  # what the bridge reads back as f.value at the joint
                    reads["position"] = j.to_motor(f.value)
                else:  # the transmission's slope at the joint's zero
                    reads["velocity"] = f.value / j.slope(j.to_motor(0.0))
            elif f.kind == "bus-off":
                self.bus_off(f.target, f.value)
            else:
                self.board_silent = True
            self.faults_applied.append((now_s, f))
            log.warning("emulator: fault %s at %.3f s", f, now_s)

    # -- the plant -------------------------------------------------------------------------------------
    def _now(self) -> float:
        return self.sim.time_s if self.sim is not None else time.monotonic()

    def _write_states(self) -> None:
        """Plant -> motor models (and the sensor board)."""
        s = self.sim.sensors()
        for name, d in self.devices.items():
            j = d.cfg
            pm = j.to_motor(s.position[name])
            slope = j.slope(pm)
            vm = s.velocity[name] / slope
            if isinstance(d.model, MitMotorModel):
                d.model.set_state(pm + d.offset_rad, vm)
            else:
                d.model.set_state(pm + d.offset_rad, vm, s.effort.get(name, 0.0) * slope)
        if self.board is not None:
            springs = [n for n in SPRINGS if n in s.position]
            self.board.set_values({n: s.position[n] for n in springs}, {n: s.velocity[n] for n in springs})
            self._write_boom(tuple(s.position.get(n, 0.0) for n in PLANAR),
                             tuple(s.velocity.get(n, 0.0) for n in PLANAR))

    def _write_boom(self, position: tuple[float, float, float], velocity: tuple[float, float, float]) -> None:
        """The planar boom -> the board's encoder angles (BoomGeometry.reading). A hip out of the arm's
        reach (only a plant gone wild) reads at the reach's end, as an arm against its stop would."""
        g = self.boom
        try:
            r = g.reading(position, velocity)
        except ValueError:
            reach = g.radius_m * (1.0 - 1e-9)
            z = min(max(position[1], g.pivot_height_m - reach), g.pivot_height_m + reach)
            r = g.reading((position[0], z, position[2]), velocity)
        channels = self.board.board.channels  # no torso_pitch on a board without its encoder
        self.board.set_values({k: v for k, v in _angles(r, "position").items() if k in channels},
                              {k: v for k, v in _angles(r, "velocity").items() if k in channels})

    def set_boom(self, position: tuple[float, float, float],
                 velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Put the boom at the planar pose ``position`` (boom_x, boom_z, boom_pitch: m, m, rad) moving at
        ``velocity``: the plant's state (WalkerSim.set_state), or the bench's boom; the board reads it at the
        next SYNC. ValueError for a non-finite value."""
        if not all(math.isfinite(v) for v in (*position, *velocity)):
            raise ValueError(f"set_boom: {position}, {velocity}: must be finite")
        if self.sim is not None:
            self.sim.set_state(dict(zip(PLANAR, position, strict=True)),
                               dict(zip(PLANAR, velocity, strict=True)))
            self._write_states()
        else:
            self.bench_boom = (tuple(position), tuple(velocity))
            if self.board is not None:
                self._write_boom(*self.bench_boom)

    def _step_plant(self) -> None:
        sim = self.sim
        if not all(d.enabled for d in self.devices.values()):
            return  # in the harness until armed
        if not self._pushed:
            self._pushed = True
            if self.start_push[0]:
                sim.push(*self.start_push)
        legs = {n: d for n, d in self.devices.items() if isinstance(d.model, OdriveAxisModel)}
        for name, d in legs.items():
            out = d.model.output()
            j = d.cfg
            slope = j.slope(out.position_rad)
            if out.mode == "position":
                sim.command(position={name: j.to_joint(out.position_rad - d.offset_rad)},
                            velocity={name: out.velocity_rad_s * slope})
            else:  # velocity (damping), torque or idle: the servo holds on the measured position: a damper
                sim.command(position={name: sim.sensors().position[name]}, velocity={name: 0.0})
        substeps = max(1, round(self.period_s / sim.dt_s))
        hips = {n: d for n, d in self.devices.items() if isinstance(d.model, MitMotorModel)}
        for _ in range(substeps):
            s = sim.sensors()
            efforts = {}
            for name, d in hips.items():
                j = d.cfg
                pm = j.to_motor(s.position[name])
                slope = j.slope(pm)
                d.model.set_state(pm + d.offset_rad, s.velocity[name] / slope)
                efforts[name] = d.model.torque(sim.time_s) / slope
            sim.command(effort=efforts)
            sim.step(1)
        self.steps += 1
        self._write_states()

    def _bench(self) -> None:
        """Bench mode: integrate the free shafts to now."""
        now = time.monotonic()
        dt, self._last_bench = min(now - self._last_bench, 0.05), now
        for d in self.devices.values():
            m = d.model
            if isinstance(m, MitMotorModel):
                # an enabled motor's loop runs on between frames: in steps of BENCH_STEP_S, so that a stiff
                # hold (kp 20 N*m/rad on BENCH_INERTIA: 45 rad/s) stays stable when frames come late; a
                # disabled one's shaft only coasts (one step, its velocity the position's rate of change)
                steps = max(1, math.ceil(dt / BENCH_STEP_S)) if m.enabled else 1
                for _ in range(steps):
                    m.set_state(d.bench_position, d.bench_velocity)
                    tau = m.torque(now) - BENCH_DAMPING * d.bench_velocity
                    d.bench_velocity += tau / BENCH_INERTIA * dt / steps
                    d.bench_position += d.bench_velocity * dt / steps
                m.set_state(d.bench_position, d.bench_velocity)
            else:
                out = m.output()
                if out.mode == "position":
                    d.bench_velocity = (out.position_rad - d.bench_position) / max(dt, 1e-3)
                    d.bench_position = out.position_rad
                else:
                    d.bench_velocity = 0.0
                m.set_state(d.bench_position, d.bench_velocity, 0.0)

    # -- the buses -------------------------------------------------------------------------------------
    def _send(self, side: _BusSide, msgs: list[can.Message]) -> None:
        for msg in msgs:
            try:
                side.bus.send(msg)
            except can.CanError as err:  # the bridge's bus is gone (shutting down)
                log.debug("emulator %s: send failed: %s", side.name, err)

    def _reply(self, side: _BusSide, d: _Device | None, frames: list[Frame]) -> None:
        if d is not None and (d.silent or (d.drop_probability and self._rng.random() < d.drop_probability)):
            return
        if d is None and self.board_silent:
            return
        if time.monotonic() < side.off_until:
            return
        msgs = [can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False,
                            is_remote_frame=f.is_remote, dlc=f.dlc if f.dlc is not None else len(f.data))
                for f in frames]
        delay = self.reply_latency_s + (d.latency_s if d is not None else 0.0)
        if delay > 0:
            due = time.monotonic() + delay
            self._delayed.extend((due, side, m) for m in msgs)
        else:
            self._send(side, msgs)

    def _send_due(self) -> None:
        """Send the delayed replies whose time has come (``reply_latency_s``, a device's ``latency_s``)."""
        if not self._delayed:
            return
        now = time.monotonic()
        keep = []
        for due, side, msg in self._delayed:
            if due <= now:
                self._send(side, [msg])
            else:
                keep.append((due, side, msg))
        self._delayed = keep

    def _serve(self) -> None:
        """The emulator's one thread. Lockstep: motor frames are latched as they come and answered at the
        cycle's SYNC, after the plant's step -- the bridge sends the SYNC last, so once it is in, every
        motor frame of the cycle is already queued on the other buses (and read before it on its own bus):
        drain those first. Otherwise: answer at once."""
        board_side = self._sides.get(self.config.sensors.bus) if self.board is not None else None
        sides = list(self._sides.values())
        motor_sides = [side for side in sides if side is not board_side]
        while self._running:
            if not self.lockstep:
                self._heartbeats()
            got = False
            for side in sides:
                if side is board_side:
                    continue
                got |= self._drain(side)
            if board_side is not None:
                msg = self._recv(board_side, 0.002 if self.lockstep else 0.0)
                frame = None if msg is None else _frame(msg)
                if frame is not None:
                    got = True
                    if frame.arbitration_id == self.config.sensors.sync_id:
                        for side in sides:
                            if side is not board_side:
                                self._drain(side)
                        self._end_cycle()
                        self._reply(board_side, None, self.board.handle(frame))
                    else:
                        self._motor_frame(board_side, frame)
            self._send_due()
            if not got and motor_sides:  # nothing came: wait on a motor bus (wakes at once on a frame)
                msg = self._recv(motor_sides[0], IDLE_WAIT_S)
                frame = None if msg is None else _frame(msg)
                if frame is not None:
                    self._motor_frame(motor_sides[0], frame)
            elif not got:
                time.sleep(IDLE_WAIT_S)
        for side in motor_sides:  # what was sent before stop() reaches the drives (the bridge's disables)
            self._drain(side)

    def _recv(self, side: _BusSide, timeout: float) -> can.Message | None:
        now = time.monotonic()
        if now >= side.off_until and not side.restarted_sent:
            side.restarted_sent = True
            self._send(side, [can.Message(arbitration_id=CAN_ERR_RESTARTED, is_error_frame=True,
                                          is_extended_id=False, dlc=8, data=bytes(8))])
        try:
            msg = side.bus.recv(timeout=timeout)
        except can.CanError:
            return None
        if msg is None or msg.is_error_frame or msg.is_extended_id or msg.is_fd:
            return None
        if time.monotonic() < side.off_until:
            return None  # a controller off the bus hears nothing
        return msg

    def _drain(self, side: _BusSide) -> bool:
        got = False
        while (msg := self._recv(side, 0.0)) is not None:
            got = True
            frame = _frame(msg)
            if frame is not None:
                self._motor_frame(side, frame)
        return got

    def _motor_frame(self, side: _BusSide, frame: Frame) -> None:
        d = self._device_for(side, frame)
        if d is None:
            return
        if self.record_frames:
            self.frames_seen.append((self._now(), d.joint, frame))
        if self.sim is None:
            self._bench()
        replies = d.model.handle(frame, self._now())
        if d.joint not in self.damping_cycle and _damping(d.model):
            self.damping_cycle[d.joint] = self.cycles
            self.damping_at[d.joint] = self._now()
        if not replies:
            return
        if self.lockstep:
            d.owed.append(frame)
        else:
            self._reply(side, d, replies)

    def _end_cycle(self) -> None:
        """Lockstep: step the plant one period, then answer every frame of the cycle with the new state."""
        if self.lockstep:
            self._step_plant()
            self._apply_due_faults(self.sim.time_s)
            for d in self.devices.values():
                owed, d.owed = d.owed, []
                side = self._sides[d.cfg.bus]
                for f in owed:
                    self._reply(side, d, d.model.handle(f, self._now()))
        self.cycles += 1
        if self.lockstep:
            self._heartbeats()

    def _heartbeats(self) -> None:
        """Every ODrive axis sends its Heartbeat unasked every HEARTBEAT_S, as the firmware does (the way an
        axis error reaches the bridge): lockstep, every HEARTBEAT_S worth of bus cycles; else on the wall
        clock."""
        if self.lockstep:
            if self.cycles % max(1, round(HEARTBEAT_S / self.period_s)):
                return
        else:
            now = time.monotonic()
            if now < self._next_heartbeat:
                return
            self._next_heartbeat = now + HEARTBEAT_S
        now = self._now()  # an axis's calibration runs on whether or not anything is sent to it
        for d in self.devices.values():
            if isinstance(d.model, OdriveAxisModel):
                self._reply(self._sides[d.cfg.bus], d, [d.model.heartbeat(now)])

    def _device_for(self, side: _BusSide, frame: Frame) -> _Device | None:
        if frame.arbitration_id in side.devices and side.devices[frame.arbitration_id].cfg.protocol == "mit":
            return side.devices[frame.arbitration_id]  # MIT: the motor's own id
        d = side.devices.get(frame.arbitration_id >> 5)  # ODrive CANSimple: node_id << 5 | cmd_id
        return d if d is not None and d.cfg.protocol == "odrive" else None


def _angles(r: BoomReading, quantity: str) -> dict[str, float]:
    """A BoomReading as the board's channels (protocols.sensors.ANGLES): its angles or their rates."""
    if quantity == "position":
        return {"boom_yaw": r.yaw, "boom_elevation": r.elevation, "torso_pitch": r.torso}
    return {"boom_yaw": r.yaw_rate, "boom_elevation": r.elevation_rate, "torso_pitch": r.torso_rate}


def _damping(m: MitMotorModel | OdriveAxisModel) -> bool:
    """Whether a motor is damping now: MIT in motor mode with kp 0 and kd > 0, no torque; an ODrive
    axis in velocity control towards 0."""
    if isinstance(m, MitMotorModel):
        _, _, kp, kd, t_ff = m.command
        return m.enabled and kp == 0.0 and kd > 0.0 and abs(t_ff) < 0.01
    out = m.output()
    return out.mode == "velocity" and abs(out.velocity_rad_s) < 1e-9


def _frame(msg: can.Message) -> Frame | None:
    try:
        return Frame(msg.arbitration_id, bytes(msg.data), msg.is_remote_frame, msg.dlc)
    except ValueError:  # not a frame any of the emulated devices could parse: ignored, as a device would
        return None
