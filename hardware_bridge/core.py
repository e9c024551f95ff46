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

A joint's reading ages by one period each cycle it is not answered: the stale-reply watchdog of the safety
machine reads that age.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass

from .bus import CanBuses
from .config import CanConfig, JointConfig
from .protocols.base import Driver, Feedback, Frame, FrameError, Setpoint
from .protocols.mit import MIT_MODELS, MitDriver
from .protocols.odrive import OdriveDriver
from .protocols.sensors import SensorBoard
from .safety import ENERGIZED, Action, CyclePlan, JointReading, SafetyMachine, State

__all__ = ["BridgeCore", "Sample", "make_driver"]

log = logging.getLogger(__name__)

SENSOR = "sensors"  # the key of the sensor board in the expected-replies count
ENGAGED_STATES = ("CLOSED_LOOP_CONTROL",)  # ODrive axis states in which an armed axis may be
ARM_SETTLE_S = 0.2  # after arm, the drive has this long to report closed loop before "idle" is a fault


def make_driver(j: JointConfig) -> Driver:
    if j.protocol == "mit":
        return MitDriver(MIT_MODELS[j.model])
    gains = (j.odrive_vel_gain, j.odrive_vel_integrator_gain) if j.odrive_vel_gain > 0 else None
    return OdriveDriver(firmware=j.firmware, vel_gains=gains)


def _driver_key(j: JointConfig) -> tuple:
    if j.protocol == "mit":
        return (j.protocol, j.model)
    return (j.protocol, j.firmware, j.odrive_vel_gain, j.odrive_vel_integrator_gain)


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
        shared: dict[tuple[str, str], Driver] = {}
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
        self.sensor_position: dict[str, float] = {}  # boom and spring encoders (the sensor board)
        self.sensor_velocity: dict[str, float] = {}
        self.sensor_age = 10**9
        self.malformed: Counter[str] = Counter()  # "bus: reason" -> count
        self.late_cycles = 0
        self.cycles = 0
        self.errors: dict[str, int] = {}  # joint -> last nonzero error code
        self.temperature: dict[str, float] = {}
        self.motor_state: dict[str, str] = {}  # joint -> the drive's own state (ODrive heartbeat)
        self._state_cycle: dict[str, int] = {}  # joint -> cycle its state was last reported
        self._armed_cycle = 0
        self.opened_at: float | None = None  # time.monotonic() at open(): the bus-load window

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
        for name, what in plan.once:
            j, d = self.config.joints[name], self.drivers[name]
            if what == "enable":
                frames = d.enable(j.motor_id, j.mode)
            elif what == "enter_damping":
                frames = d.enter_damping(j.motor_id, self._motor_kd(name, j.damping_kd))
            else:  # disable, estop, clear_errors
                frames = getattr(d, what)(j.motor_id)
            out[j.bus].extend(frames)
        for name, action in plan.actions.items():
            j = self.config.joints[name]
            out[j.bus].extend(self._action_frames(name, j, action))
        if self.board is not None:
            out[self.config.sensors.bus].append(self.board.sync())
        return out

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
        expected: Counter = Counter()
        for n in self.config.joints:
            expected[n] += self.drivers[n].replies_per_cycle()
        if self.board is not None:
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
                continue
            who = self._owner.get((bus, fb.motor_id))
            if who is not None and self.drivers[who] is driver:
                return who, fb
            reason = f"reply from motor id {fb.motor_id}, which is no joint's"
        return None, reason

    def problems(self) -> tuple[str, ...]:
        """What is wrong beyond the joints: a silent sensor board, a bus off."""
        problems = []
        if self.board is not None and self.config.safety.require_sensors \
                and self.sensor_age >= self.config.safety.stale_reply_periods:
            problems.append(f"sensor board on {self.config.sensors.bus}: no answer for "
                            f"{'ever' if self.sensor_age >= 10**9 else f'{self.sensor_age} periods'}")
        problems.extend(f"bus {n}: bus-off" for n, st in self.buses.stats.items()
                        if st.down_since is not None)
        if self.safety.state in ENERGIZED:  # an axis that dropped out of closed loop on its own (ODrive)
            settled = self.cycles - self._armed_cycle > ARM_SETTLE_S / self.period_s
            problems.extend(f"{n}: drive reports {self.motor_state[n]} while armed" for n, at in
                            self._state_cycle.items() if settled and at > self._armed_cycle + 1
                            and self.motor_state.get(n) not in ENGAGED_STATES)
        return tuple(problems)

    def arm(self) -> tuple[bool, str]:
        """Arm on the latest readings (hardware_bridge.safety.SafetyMachine.arm)."""
        ok, why = self.safety.arm(self.readings, self.problems())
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
        """Apply decoded frames in order; returns how many state replies each joint (and the board) gave."""
        answered: Counter[str] = Counter()
        for who, payload in decoded:
            if who == SENSOR:
                self.sensor_position.update(payload.positions)
                self.sensor_velocity.update(payload.velocities)
            else:
                self._take(who, payload)
                if not _carries_state(payload):
                    continue
            answered[who] += 1
        return answered

    def _take(self, name: str, fb: Feedback) -> None:
        j, r = self.config.joints[name], self.readings[name]
        pos, vel, eff = r.position, r.velocity, r.effort
        if fb.position_rad is not None:
            pos = j.to_joint(fb.position_rad)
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
                effort: Mapping[str, float] | None = None) -> bool:
        return self.safety.command(position, velocity, effort)

    @property
    def state(self) -> State:
        return self.safety.state


def _carries_state(fb: Feedback) -> bool:
    return fb.position_rad is not None or fb.velocity_rad_s is not None


def _aged(r: JointReading) -> JointReading:
    return JointReading(r.position, r.velocity, r.effort, min(r.age_periods + 1, 10**9), r.error_code,
                        r.temperature_c)
