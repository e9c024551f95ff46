"""The hardware bridge's period, ROS-free: safety decides, the drivers encode, the buses move, replies decode.

:meth:`BridgeCore.cycle` runs one period:

1. the safety machine (hardware_bridge.safety) ticks on the latest readings (frames still queued from an
   earlier period taken first, so a late reply never passes for this period's) and says, per joint, what to
   send;
2. the actions become motor frames (joint -> motor through the transmission of hardware_bridge.config), plus
   a SYNC to the sensor board; every frame of the period goes out first (pipelined, not send-and-wait per
   motor) ...
3. ... then the replies are collected until each motor and the board have answered or the deadline passes;
   a malformed or foreign frame is counted, never raised;
4. the readings are updated (motor -> joint) and returned as one joint sample.

The sensor board sends the boom's encoder angles (hardware_bridge.protocols.sensors); a period's angles
become the planar joints ``boom_x``, ``boom_z``, ``boom_pitch`` (positions and rates) through
gait.boom.BoomGeometry.planar with can.yaml's ``sensors: boom:``, only when every boom frame of the board
(BoomAngles, BoomRates and, if fitted, TorsoPitch) came in that period, each once: a frame missing, twice (a
late one of an earlier period among them) or with an elevation no arm can have (beyond +-90 deg of level)
leaves the planar values where they were, and the board counts as not answered that period -- the
sensor-board staleness fault of ``stale_reply_periods`` names the frame (:meth:`BridgeCore.problems`). The
frames queued before a period (taken first, see 1.) are converted on their own when they are a complete
set, never mixed with the period's.

A joint's reading ages by one period each cycle it is not answered: the stale-reply watchdog of the safety
machine reads that age.

Arming is also refused when a motor's replies contradict its configuration
(:meth:`BridgeCore.contradictions`): an MIT reply of another length than the configured firmware sends, a
motor angle a table transmission cannot have, an MIT velocity field that is not the rate of change of the
position. What can and cannot be seen of a wrong MIT range is in :class:`VelocityWitness`.
"""

from __future__ import annotations

import logging
import math
import time
from collections import Counter, deque
from collections.abc import Mapping
from dataclasses import dataclass

from gait.boom import BoomReading

from .bus import CanBuses
from .config import CanConfig, JointConfig
from .protocols.base import Driver, Feedback, Frame, FrameError, Setpoint, UnreadableValue
from .protocols.mit import MitDriver, MitLimits
from .protocols.odrive import TURN_RAD, OdriveDriver, OdriveLimits
from .protocols.sensors import BOOM_FRAMES, SensorBoard, SensorReading
from .safety import ENERGIZED, Action, CyclePlan, JointReading, SafetyMachine, State

__all__ = ["BridgeCore", "Sample", "VelocityWitness", "make_driver"]

log = logging.getLogger(__name__)

NEVER = 10**9  # the age of a reading before its first reply (hardware_bridge.safety.JointReading)
SENSOR = "sensors"  # the key of the sensor board in the expected-replies count
ENGAGED_STATES = ("CLOSED_LOOP_CONTROL",)  # ODrive axis states in which an armed axis may be
#: every this long (s, in every state) the drives are asked what their state replies do not carry -- an
#: ODrive's temperatures (Driver.status_requests): the fault check and the preflight read them
STATUS_POLL_S = 0.1
ARM_SETTLE_S = 0.2  # after arm, the drive has this long to report closed loop before "idle" is a fault


def make_driver(j: JointConfig) -> Driver:
    if j.protocol == "mit":
        return MitDriver(j.mit_limits())  # the model's ranges, or its firmware's, with can.yaml's overrides
    gains = (j.odrive_vel_gain, j.odrive_vel_integrator_gain) if j.odrive_vel_gain > 0 else None
    return OdriveDriver(firmware=j.firmware, vel_gains=gains)


def feedforward_notes(config: CanConfig) -> list[str]:
    """Position-mode ODrive joints whose ``velocity_max`` is more than Set_Input_Pos can feed forward
    (int16 x 0.001 turn/s: +-32.767 turn/s of the motor): commands beyond it are sent with the feedforward
    clamped (the position loop still follows the moving target, with more lag), one line per joint naming
    both speeds."""
    notes = []
    limit = OdriveLimits().velocity_max_rad_s
    for name, j in config.joints.items():
        if j.protocol != "odrive" or j.mode != "position":
            continue
        motor = j.velocity_max / abs(j.slope(j.zero_offset_rad))
        if motor > limit:
            unit = "m/s" if j.transmission == "linear" else "rad/s"
            at_joint = limit * abs(j.slope(j.zero_offset_rad))
            turns = motor / TURN_RAD
            notes.append(f"{name}: velocity_max {j.velocity_max:g} {unit} is {turns:.1f} turn/s of the "
                         f"motor; Set_Input_Pos feeds forward at most 32.767 turn/s ({at_joint:.3f} {unit}): "
                         "faster commands go with the feedforward clamped ('feedforward clamped' on "
                         "/diagnostics)")
    return notes


def _driver_key(j: JointConfig) -> tuple:
    if j.protocol == "mit":
        return (j.protocol, j.mit_limits())
    return (j.protocol, j.firmware, j.odrive_vel_gain, j.odrive_vel_integrator_gain)


# VelocityWitness: what a segment is, and how far the velocity field's integral may be off the position change
WITNESS_SEGMENT_S = 0.2  # s of replies compared at a time
WITNESS_MOTION_RAD = 0.05  # a segment in which the motor moved less (motor side) says nothing
WITNESS_GAP_S = 0.05  # replies further apart (a silent motor, a stalled bridge) start a new segment
WITNESS_JUMP_RAD = 0.02  # a position step beyond this + 4 x |v| dt is no motion (a zero command, a glitch)
WITNESS_REL_TOL = 0.3  # allowed: 0.3 x |change| + 0.1 x the integral of |v| (+ one code of each field)
WITNESS_ABS_TOL = 0.1


class VelocityWitness:
    """Is an MIT motor's velocity field the rate of change of its position? The one observable symptom of a
    V range that is not the firmware's.

    What a wrong MIT range does, and what of it can be seen in the replies:

    * **V at rest: nothing.** The firmware encodes 0 rad/s as the mid code (``float_to_uint``: 2047 of 4095
      for any symmetric range), which decodes to ~0 with any range; noise scales, but has no known size.
    * **P at rest: nothing**, without a second sensor of the same angle (the sensor board measures the boom
      and the springs, not the hips): ``p * p_cfg / p_fw`` is a plausible angle. Only an angle beyond the
      joint limits (the safety machine's check) or outside a table transmission's range is refused.
    * **Any range, passively: the reply length**, when the configured firmware's is known (config.py
      MIT_FIRMWARES, MIT_MODEL_REPLY_LENGTHS): the V1.x/V2 CubeMars firmwares with their own ranges reply 6
      bytes (as dfki's canmotorlib states), the one of the CubeMars manual 8 (BridgeCore.contradictions).
      A firmware with other ranges and the same reply length passes this check.
    * Neither dfki's canmotorlib nor TMotorCANControl checks the ranges at all: both trust the motor type.
    * **V in motion: this check.** Position and velocity come from one encoder, so over any stretch of
      motion the velocity field integrates to the position change; with a wrong V range it integrates to
      ``v_cfg / v_fw`` times it (2.2 for the AK80-9 V1.1's 22.5 read as 50). Only while the motors are
      disabled (the bridge's time base is the wall clock; an emulator in lockstep has its own), and only
      when the shaft moves: the joint moved by hand before arming, or coasting. A segment of
      ``WITNESS_SEGMENT_S`` with at least ``WITNESS_MOTION_RAD`` of motion gives a verdict; the last two
      verdicts must both contradict (one stalled cycle cannot refuse an arm). It tells ratios beyond
      ~1.45 (or below ~0.65): not V +-45 from +-50.
    """

    def __init__(self, limits: MitLimits):
        self.limits = limits
        self.p_code = 2 * limits.p_max / 65535  # one step of each reply field
        self.v_code = 2 * limits.v_max / 4095
        self.verdicts: deque[str | None] = deque(maxlen=2)  # None: consistent; else what contradicts
        self.segments = 0  # segments with a verdict
        self.reset()

    def reset(self) -> None:
        """Start a new segment (a gap, a jump, the motors energized)."""
        self._start: tuple[float, float] | None = None  # (t, p)
        self._last: tuple[float, float, float] | None = None  # (t, p, v)
        self._integral = self._abs_integral = 0.0

    def add(self, t: float, position_rad: float, velocity_rad_s: float) -> None:
        """One reply (motor side) taken at monotonic time ``t``."""
        last = self._last
        if last is not None:
            t0, p0, v0 = last
            dt = t - t0
            jump = abs(position_rad - p0) > WITNESS_JUMP_RAD + 4 * max(abs(v0), abs(velocity_rad_s)) * dt
            if not 0 < dt <= WITNESS_GAP_S or jump:
                self.reset()
            else:
                self._integral += 0.5 * (v0 + velocity_rad_s) * dt
                self._abs_integral += 0.5 * (abs(v0) + abs(velocity_rad_s)) * dt
        if self._start is None:
            self._start = (t, position_rad)
        self._last = (t, position_rad, velocity_rad_s)
        if t - self._start[0] >= WITNESS_SEGMENT_S:
            self._judge()
            self.reset()
            self._start, self._last = (t, position_rad), (t, position_rad, velocity_rad_s)

    def _judge(self) -> None:
        (t0, p0), (t1, p1, _) = self._start, self._last
        change, integral = p1 - p0, self._integral
        if abs(change) < WITNESS_MOTION_RAD:
            return
        slack = (WITNESS_REL_TOL * abs(change) + WITNESS_ABS_TOL * self._abs_integral
                 + 2 * self.p_code + self.v_code * (t1 - t0))
        self.segments += 1
        if abs(integral - change) <= slack:
            self.verdicts.append(None)
            return
        fits = f"; they fit about +-{self.limits.v_max * change / integral:.3g} rad/s" \
            if integral * change > 0 else ""
        self.verdicts.append(f"its velocity field integrates to {integral:.3f} rad where its position moved "
                             f"{change:.3f} rad in {t1 - t0:.2f} s: the firmware's V range is not the "
                             f"configured +-{self.limits.v_max:g} rad/s{fits}")

    def contradiction(self) -> str | None:
        """What the last two verdicts say against the V range, when both do; else None."""
        if len(self.verdicts) == 2 and all(self.verdicts):
            return self.verdicts[-1]
        return None


@dataclass(frozen=True)
class Sample:
    """One period's joint sample (joint units; monotonic time ``time_s`` at the end of the collect)."""

    time_s: float
    position: dict[str, float]
    velocity: dict[str, float]
    effort: dict[str, float]


class BridgeCore:
    """The buses, drivers, sensor board and safety machine of one robot. ``buses`` may be given (tests);
    otherwise they are made from the configuration on :meth:`open`."""

    def __init__(self, config: CanConfig, period_s: float, buses: CanBuses | None = None):
        self.config = config
        self.period_s = period_s
        # one driver per protocol and model: a reply decoded by one is every same-model joint's
        shared: dict[tuple, Driver] = {}
        self.drivers = {n: shared.setdefault(_driver_key(j), make_driver(j))
                        for n, j in config.joints.items()}
        s = config.sensors
        self.board = SensorBoard(base_id=s.base_id, sync_id=s.sync_id) if s.bus else None
        filters: dict[str, list[tuple[int, int]]] = {}
        for n, j in config.joints.items():
            filters.setdefault(j.bus, []).extend(self.drivers[n].reply_ids(j.motor_id))
        if self.board is not None:
            filters.setdefault(s.bus, []).extend(self.board.reply_ids())
        self.buses = buses or CanBuses(config.buses, {b: list(dict.fromkeys(f)) for b, f in filters.items()})
        self.safety = SafetyMachine(config.joints, config.safety, period_s)
        self._owner: dict[tuple[str, int], str] = {}  # (bus, motor id) -> joint
        self._bus_drivers: dict[str, list[tuple[int, Driver]]] = {}  # bus -> (motor id, driver)
        for n, j in config.joints.items():
            self._owner[(j.bus, j.motor_id)] = n
            self._bus_drivers.setdefault(j.bus, []).append((j.motor_id, self.drivers[n]))
        self.readings: dict[str, JointReading] = {n: JointReading() for n in config.joints}
        # the sensor board's joints: boom_x, boom_z, boom_pitch (from the boom's angles) and the springs
        self.sensor_position: dict[str, float] = {}
        self.sensor_velocity: dict[str, float] = {}
        self.sensor_age = 10**9
        self.boom = s.boom  # gait.boom.BoomGeometry: the angles -> the planar joints
        self.boom_reading: BoomReading | None = None  # the encoders' angles of the last converted period
        self.board_fault = ""  # why the board's last set of frames was not taken ('' : it was)
        self.malformed: Counter[str] = Counter()  # "bus: reason" -> count
        #: joint -> (the Feedback field, why) of a reply whose value was not a number (a non-finite
        #: estimate: protocols.UnreadableValue), until that value reads again; a fault at once (problems),
        #: where a malformed frame is only counted
        self.unreadable: dict[str, tuple[str, str]] = {}
        #: joint -> the latest state change (SafetyMachine's once: enter_damping, disable, ...) sent while
        #: its bus was off: an ODrive enters damping by one-off frames, and would hold its last position
        #: through the damping without them; sent again once the bus is back (_frames)
        self._owed_once: dict[str, str] = {}
        self.late_cycles = 0
        self.cycles = 0
        self.errors: dict[str, int] = {}  # joint -> last nonzero error code
        self.temperature: dict[str, float] = {}
        self.motor_state: dict[str, str] = {}  # joint -> the drive's own state (ODrive heartbeat)
        self._state_cycle: dict[str, int] = {}  # joint -> cycle its state was last reported
        self._armed_cycle = 0
        self.opened_at: float | None = None  # time.monotonic() at open(): the bus-load window
        # what the replies say about the configuration (contradictions): the raw motor angle, the length of
        # the latest MIT reply, the velocity witnesses of the MIT motors
        self.motor_position: dict[str, float] = {}
        self.reply_length: dict[str, int] = {}
        self.witness = {n: VelocityWitness(j.mit_limits()) for n, j in config.joints.items()
                        if j.protocol == "mit"}

    # -- lifecycle -------------------------------------------------------------------------------------
    def open(self) -> None:
        self.buses.open()
        self.opened_at = time.monotonic()
        self.safety.configure()

    def disable_all(self) -> list[str]:
        """Send every motor its disable frames now, whatever the safety machine's state (best effort: a
        failed send is counted and logged, and the rest still go). Returns the joints of which a disable
        frame did not go out (their drives' own CAN timeouts must stop them)."""
        return [n for n, j in self.config.joints.items()
                if self.buses.send(j.bus, self.drivers[n].disable(j.motor_id))]

    def close(self) -> list[str]:
        """Disable every motor (best effort), then close the buses; the joints not disabled (disable_all)."""
        try:
            return self.disable_all()
        finally:
            self.buses.close()

    def __enter__(self) -> BridgeCore:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the period ------------------------------------------------------------------------------------
    def _frames(self, plan: CyclePlan) -> dict[str, list[Frame]]:
        out: dict[str, list[Frame]] = {b: [] for b in self.config.buses}
        down = {b for b, st in self.buses.stats.items() if st.down_since is not None}
        for name in [n for n in self._owed_once if self.config.joints[n].bus not in down]:
            out[self.config.joints[name].bus].extend(self._once_frames(name, self._owed_once.pop(name)))
        for name, what in plan.once:
            bus = self.config.joints[name].bus
            out[bus].extend(self._once_frames(name, what))
            if bus in down:  # lost: again once the bus is back (the latest of a joint's is its state)
                self._owed_once[name] = what
        for name, action in plan.actions.items():
            j = self.config.joints[name]
            out[j.bus].extend(self._action_frames(name, j, action))
        if self.cycles % max(1, round(STATUS_POLL_S / self.period_s)) == 0:  # in every state (preflight)
            for name, j in self.config.joints.items():
                out[j.bus].extend(self.drivers[name].status_requests(j.motor_id))
        if self.board is not None:
            out[self.config.sensors.bus].append(self.board.sync())
        return out

    def _once_frames(self, name: str, what: str) -> list[Frame]:
        """The frames of a state change (SafetyMachine's ``once``): enable, enter_damping, disable, estop,
        clear_errors."""
        j, d = self.config.joints[name], self.drivers[name]
        if what == "enable":
            return d.enable(j.motor_id, j.mode)
        if what == "enter_damping":
            return d.enter_damping(j.motor_id, self._motor_kd(name, j.damping_kd))
        return getattr(d, what)(j.motor_id)

    def _slope(self, name: str) -> float:
        j = self.config.joints[name]
        return j.slope(j.to_motor(self.readings[name].position))

    def _motor_kd(self, name: str, kd: float) -> float:
        return kd * self._slope(name) ** 2

    def _action_frames(self, name: str, j: JointConfig, a: Action) -> list[Frame]:
        d = self.drivers[name]
        if a.kind == "poll":
            return d.poll(j.motor_id)
        if a.kind == "damping":
            return d.damping(j.motor_id, self._motor_kd(name, a.kd))
        s = self._slope(name)
        sp = Setpoint(position_rad=j.to_motor(a.position), velocity_rad_s=a.velocity / s,
                      torque_nm=a.effort * s, kp=a.kp * s * s, kd=a.kd * s * s)
        return d.command(j.motor_id, sp, j.mode)

    def _expected(self) -> Counter:
        """The replies this period waits for: each motor's and the board's -- but one that answered and has
        then been silent for ``stale_reply_periods`` (a fault already) is not waited for, so that a dead
        motor does not make every period wait out its timeout; its replies are still taken, should it
        answer again. One never heard yet is waited for (the first periods)."""
        stale = self.config.safety.stale_reply_periods

        def waited(age: int) -> bool:
            return age < stale or age >= NEVER

        expected: Counter = Counter()
        for n in self.config.joints:
            if waited(self.readings[n].age_periods):
                expected[n] += self.drivers[n].replies_per_cycle()
        if self.board is not None and waited(self.sensor_age):
            expected[SENSOR] += self.board.replies_per_sync()
        return expected

    def _decode(self, bus: str, frame: Frame):
        """``(who, payload)``: the joint and its Feedback, or SENSOR and the board's values; ``(None,
        reason)`` for a frame we cannot place or decode (counted by the caller, never raised)."""
        if self.board is not None and bus == self.config.sensors.bus:
            try:
                return SENSOR, self.board.decode(frame)
            except FrameError as err:
                return None, err.reason
        reason = f"frame of no configured motor (id {frame.arbitration_id:#x})"
        for motor_id, driver in self._bus_drivers.get(bus, ()):
            if not any((frame.arbitration_id ^ i) & m == 0 for i, m in driver.reply_ids(motor_id)):
                continue
            try:
                fb = driver.decode(frame)
            except FrameError as err:
                reason = err.reason
                who = self._owner.get((bus, err.motor_id))
                if isinstance(err, UnreadableValue) and who is not None and self.drivers[who] is driver:
                    self.unreadable[who] = (err.reading, f"{err.field}: {err.reason}")
                continue
            who = self._owner.get((bus, fb.motor_id))
            if who is not None and self.drivers[who] is driver:
                if isinstance(driver, MitDriver):
                    self.reply_length[who] = len(frame.data)
                return who, fb
            reason = f"reply from motor id {fb.motor_id}, which is no joint's"
        return None, reason

    def problems(self) -> tuple[str, ...]:
        """What is wrong beyond the joints: a silent sensor board, a bus off."""
        problems = []
        if self.board is not None and self.config.safety.require_sensors \
                and self.sensor_age >= self.config.safety.stale_reply_periods:
            why = f" (last: {self.board_fault})" if self.board_fault else ""
            problems.append(f"sensor board on {self.config.sensors.bus}: no answer for "
                            f"{'ever' if self.sensor_age >= 10**9 else f'{self.sensor_age} periods'}{why}")
        problems.extend(f"bus {n}: bus-off" for n, st in self.buses.stats.items()
                        if st.down_since is not None)
        problems.extend(f"{n}: motor {self.config.joints[n].motor_id} on {self.config.joints[n].bus} sent "
                        f"an unreadable value ({why})" for n, (_, why) in self.unreadable.items())
        if self.safety.state in ENERGIZED:  # an axis that dropped out of closed loop on its own (ODrive)
            settled = self.cycles - self._armed_cycle > ARM_SETTLE_S / self.period_s
            problems.extend(f"{n}: drive reports {self.motor_state[n]} while armed" for n, at in
                            self._state_cycle.items() if settled and at > self._armed_cycle + 1
                            and self.motor_state.get(n) not in ENGAGED_STATES)
        return tuple(problems)

    def contradictions(self) -> tuple[str, ...]:
        """What the motors' replies say against their configuration; each refuses arming and names the
        joint, the bus, the value seen and the configured one. Checked (for a motor that answers):

        * MIT: a reply of another length than the configured firmware's (JointConfig.mit_reply_length):
          the motor runs another firmware, whose ranges are likely not the configured ones;
        * MIT: a velocity field that is not the rate of change of the position (:class:`VelocityWitness`);
        * a ``table`` transmission: a motor angle outside the table (beyond ``limit_margin``), where the
          joint value would read the table's end (rotary and linear joints: the safety machine's limits).

        The limits of what can be seen at all: :class:`VelocityWitness`.
        """
        out = []
        stale = self.config.safety.stale_reply_periods
        for name, j in self.config.joints.items():
            if self.readings[name].age_periods >= stale:
                continue  # no reply: the safety machine names it
            where = f"{name}: motor {j.motor_id} on {j.bus}"
            want = j.mit_reply_length() if j.protocol == "mit" else 0
            got = self.reply_length.get(name)
            if want and got is not None and got != want:
                out.append(f"{where} replies {got} bytes; the configured {j.mit_firmware_name()} firmware "
                           f"sends {want} (reply_length): it runs another firmware, whose MIT ranges are "
                           f"likely not the configured ones (v +-{j.mit_limits().v_max:g} rad/s) -- set "
                           f"`firmware` (config.MIT_FIRMWARES) or the ranges and reply_length of the motor's "
                           f"firmware")
            witness = self.witness.get(name)
            if witness is not None and (said := witness.contradiction()):
                out.append(f"{where}: {said}")
            motor = self.motor_position.get(name)
            if j.transmission == "table" and motor is not None:
                lo, hi = (j.zero_offset_rad + j.table_motor_rad[0], j.zero_offset_rad + j.table_motor_rad[-1])
                margin = self.config.safety.limit_margin
                if not lo - margin / abs(j.slope(lo)) <= motor <= hi + margin / abs(j.slope(hi)):
                    p_range = (f", or the firmware's P range is not the configured "
                               f"+-{j.mit_limits().p_max:g} rad" if j.protocol == "mit" else "")
                    out.append(f"{where} reads {motor:.4f} rad, outside [{lo:.4f}, {hi:.4f}] rad, the motor "
                               f"angles of its table transmission (+- limit_margin): a wrong zero_offset_rad "
                               f"or table{p_range}")
        return tuple(out)

    def arm(self) -> tuple[bool, str]:
        """Arm on the latest readings (hardware_bridge.safety.SafetyMachine.arm), unless the replies
        contradict the configuration (:meth:`contradictions`)."""
        ok, why = self.safety.arm(self.readings, (*self.problems(), *self.contradictions()))
        if ok:
            self._armed_cycle = self.cycles
        return ok, why

    def cycle(self, timeout_s: float | None = None) -> Sample:
        """One period (module docstring). ``timeout_s``: how long to wait for the replies (default: 80 %
        of the period)."""
        timeout_s = 0.8 * self.period_s if timeout_s is None else timeout_s
        decoded: list[tuple[str, object]] = []

        def key(bus: str, frame: Frame):
            who, payload = self._decode(bus, frame)
            if who is None:
                self.malformed[f"{bus}: {payload}"] += 1
                return None
            decoded.append((who, payload))
            # a heartbeat or status frame (no position/velocity) is taken, but is not the cycle's state reply
            return who if who == SENSOR or _carries_state(payload) else None

        # what is queued before this period's frames go out (replies that came after an earlier period's
        # deadline, unsolicited frames) is taken first: none of it can pass for one of this period's replies
        self.buses.drain(key)
        self._take_all(decoded)
        decoded.clear()
        plan = self.safety.tick(self.readings, self.problems())
        for bus, frames in self._frames(plan).items():
            if frames:
                self.buses.send(bus, frames)
        expected = self._expected()
        self.buses.collect(expected, key, time.monotonic() + timeout_s)
        answered = self._take_all(decoded)
        if any(answered[k] < v for k, v in expected.items()):
            self.late_cycles += 1
        for n, r in self.readings.items():
            if n not in answered:
                self.readings[n] = _aged(r)
        self.sensor_age = 0 if SENSOR in answered else min(self.sensor_age + 1, 10**9)
        self.cycles += 1
        return self.sample()

    def _take_all(self, decoded: list[tuple[str, object]]) -> Counter[str]:
        """Apply decoded frames in order; returns how many state replies each joint (and the board) gave --
        the board only when its frames were a complete set, taken (:meth:`_take_board`)."""
        answered: Counter[str] = Counter()
        now = time.monotonic()
        board: list[SensorReading] = []
        for who, payload in decoded:
            if who == SENSOR:
                board.append(payload)
            else:
                self._take(who, payload, now)
                if not _carries_state(payload):
                    continue
            answered[who] += 1
        if board and not self._take_board(board):
            del answered[SENSOR]
        return answered

    def _take_board(self, readings: list[SensorReading]) -> bool:
        """One period's (or one drain's) sensor-board frames: the springs as they come; the boom's angles
        converted to the planar joints only as a complete set (module docstring). Whether every frame of the
        board came, once, and was taken; else :attr:`board_fault` names the frame at fault."""
        seen = Counter(r.frame for r in readings)
        for r in readings:
            if r.frame not in BOOM_FRAMES:  # Springs: both springs, one instant
                self.sensor_position.update(r.positions)
                self.sensor_velocity.update(r.velocities)
        frames = self.board.frames
        missing = [f for f in frames if not seen[f]]
        twice = [f for f in frames if seen[f] > 1]
        fault = "; ".join([*([f"{', '.join(missing)} missing"] if missing else []),
                           *([f"{', '.join(twice)} twice (one of another period)"] if twice else [])])
        if not any(f in BOOM_FRAMES for f in (*missing, *twice)):
            fault = self._convert_boom(readings) or fault
        self.board_fault = fault
        return not fault

    def _convert_boom(self, readings: list[SensorReading]) -> str:
        """The planar boom joints from one complete set of the board's boom frames; what is wrong ('' : the
        joints were updated)."""
        pos: dict[str, float] = {}
        vel: dict[str, float] = {}
        for r in readings:
            if r.frame in BOOM_FRAMES:
                pos.update(r.positions)
                vel.update(r.velocities)
        g = self.boom
        reading = BoomReading(pos["boom_yaw"], pos["boom_elevation"], pos.get("torso_pitch", g.torso_zero),
                              vel["boom_yaw"], vel["boom_elevation"], vel.get("torso_pitch", 0.0))
        theta = g.elevation_sign * (reading.elevation - g.elevation_zero)
        if not abs(theta) < 0.5 * math.pi:  # cos(theta) <= 0: the arm past vertical, z no longer monotone
            bus = self.config.sensors.bus
            self.malformed[f"{bus}: BoomAngles: an elevation beyond +-90 deg of level"] += 1
            return (f"BoomAngles: elevation {reading.elevation:.6f} rad is {theta:.3f} rad from level "
                    f"(sensors.boom elevation_zero {g.elevation_zero:g}, elevation_sign "
                    f"{g.elevation_sign:+d}): beyond +-90 deg, no arm's angle")
        (x, z, pitch), (xd, zd, pitch_d) = g.planar(reading)
        self.sensor_position.update(boom_x=x, boom_z=z)
        self.sensor_velocity.update(boom_x=xd, boom_z=zd)
        if self.board.with_pitch:
            self.sensor_position["boom_pitch"], self.sensor_velocity["boom_pitch"] = pitch, pitch_d
        self.boom_reading = reading
        return ""

    def _take(self, name: str, fb: Feedback, now: float) -> None:
        j, r = self.config.joints[name], self.readings[name]
        pos, vel, eff = r.position, r.velocity, r.effort
        if name in self.unreadable and getattr(fb, self.unreadable[name][0]) is not None:
            del self.unreadable[name]  # that value reads again
        if fb.position_rad is not None:
            pos = j.to_joint(fb.position_rad)
            self.motor_position[name] = fb.position_rad
        witness = self.witness.get(name)
        if witness is not None and fb.position_rad is not None and fb.velocity_rad_s is not None:
            if self.safety.state is State.INACTIVE:  # disabled: motion is the plant's, on the wall clock
                witness.add(now, fb.position_rad, fb.velocity_rad_s)
            else:
                witness.reset()
        s = j.slope(fb.position_rad if fb.position_rad is not None else j.to_motor(pos))
        if fb.velocity_rad_s is not None:
            vel = fb.velocity_rad_s * s
        if fb.torque_nm is not None:
            eff = fb.torque_nm / s
        error = r.error_code if fb.error_code is None else fb.error_code
        if fb.error_code:
            self.errors[name] = fb.error_code
        temp = r.temperature_c if fb.temperature_c is None else fb.temperature_c
        if fb.state is not None:
            self.motor_state[name] = fb.state
            self._state_cycle[name] = self.cycles
        self.readings[name] = JointReading(pos, vel, eff, 0 if _carries_state(fb) else r.age_periods, error,
                                           temp)

    def sample(self) -> Sample:
        pos = {n: r.position for n, r in self.readings.items()}
        vel = {n: r.velocity for n, r in self.readings.items()}
        eff = {n: r.effort for n, r in self.readings.items()}
        pos.update(self.sensor_position)
        vel.update(self.sensor_velocity)
        eff.update((n, 0.0) for n in self.sensor_position)  # passive joints: no actuator force
        return Sample(time.monotonic(), pos, vel, eff)

    # -- commands and services -------------------------------------------------------------------------
    def command(self, position: Mapping[str, float] | None = None,
                velocity: Mapping[str, float] | None = None,
                effort: Mapping[str, float] | None = None, source: str = "") -> bool:
        return self.safety.command(position, velocity, effort, source)

    @property
    def state(self) -> State:
        return self.safety.state


def _carries_state(fb: Feedback) -> bool:
    return fb.position_rad is not None or fb.velocity_rad_s is not None


def _aged(r: JointReading) -> JointReading:
    return JointReading(r.position, r.velocity, r.effort, min(r.age_periods + 1, 10**9), r.error_code,
                        r.temperature_c)
