"""The safety state machine of the hardware bridge (DESIGN §5), pure: no bus, no ROS, time counted in periods.

Modelled on ros2_control's hardware-component lifecycle::

    UNCONFIGURED --configure--> INACTIVE --arm--> ARMED --ramp done--> ACTIVE
                                   ^  ^             |  \\                 |
                                   |  +--disarm-----+   +-- watchdog ---> DAMPING --damping_s--> INACTIVE
                                   |                                       (fault: FAULT, latched)
                                   +----------------clear----------------- FAULT / ESTOP

- INACTIVE: the bus is open, the motors are disabled and only polled (their state is read). Nothing is ever
  energized before an explicit :meth:`SafetyMachine.arm`.
- ARMED: the motors are enabled; over ``arm_ramp_s`` each command is blended in from the position measured at
  arm (efforts from zero); before a joint's first command it holds that position (``hold_kp``).
- ACTIVE: commands pass, clamped to the joint's limits (each clamp counted); a position-mode joint's position
  sent moves at most ``velocity_max`` per second (a jump is sent as a move at that speed; counted too). A
  command beyond a limit by more than ``command_margin`` of its range is refused (CommandError): a controller
  gone wrong, whose commands then stop, so the watchdog damps.
- Watchdog: once a joint has been commanded, ``watchdog_periods`` periods in a row without a new command for
  it put every joint into DAMPING (kd-only), then, after ``damping_s``, disabled (INACTIVE; re-arm to go on).
- Faults -- a motor silent for ``stale_reply_periods``, a motor error code, a measured position beyond a limit
  by ``limit_margin`` or a speed above 1.5 x ``velocity_max``, a motor hotter than ``temperature_max_c`` --
  give damping then disabled, latched in FAULT (with the joint named) until :meth:`clear`.
- Damp (:meth:`SafetyMachine.damp`, a trial's abort): ARMED / ACTIVE -> DAMPING, then disabled (as the
  watchdog).
- E-stop: from any state, disable at once (the protocol's e-stop frame), latched in ESTOP until :meth:`clear`.

The machine works at the joints (rad, m, N*m, N); the bus layer maps to motors (hardware_bridge.config).
"""

from __future__ import annotations

import enum
import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

from .config import JointConfig, SafetyConfig

__all__ = ["Action", "CommandError", "CyclePlan", "JointReading", "SafetyMachine", "State", "command_limits"]


class State(enum.Enum):
    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ARMED = "armed"
    ACTIVE = "active"
    DAMPING = "damping"
    FAULT = "fault"
    ESTOP = "estop"


ENERGIZED = (State.ARMED, State.ACTIVE)


class CommandError(ValueError):
    """A joint command the configuration cannot take (names the joint)."""


@dataclass(frozen=True)
class JointReading:
    """What the bus last heard of one joint's motor (joint units). ``age_periods``: periods since its last
    reply (0: answered this period)."""

    position: float = 0.0
    velocity: float = 0.0
    effort: float = 0.0
    age_periods: int = 10**9
    error_code: int = 0
    temperature_c: float | None = None


def command_limits(j: JointConfig, kind: str) -> tuple[float, float]:
    """A joint's limits of a command ``kind``: position, velocity or effort."""
    if kind == "position":
        return j.position_min, j.position_max
    top = j.velocity_max if kind == "velocity" else j.effort_max
    return -top, top


def _not_finite(r: JointReading) -> str:
    """``"velocity reads nan: not a finite number"`` for each value of ``r`` that is not a number, ``""``
    if none: a sensor fault (an ODrive's float32 estimates can carry NaN and inf). Checked before any
    range: a NaN compares false with every limit, and would pass them all."""
    bad = [f"{what} reads {v}" for what, v in
           (("position", r.position), ("velocity", r.velocity), ("effort", r.effort)) if not math.isfinite(v)]
    return f"{', '.join(bad)}: not a finite number" if bad else ""


@dataclass(frozen=True)
class Action:
    """What to send one joint this period: ``poll`` (read only), ``command`` (position/velocity/effort with
    gains kp, kd -- joint units) or ``damping`` (kd only)."""

    kind: str
    position: float = 0.0
    velocity: float = 0.0
    effort: float = 0.0
    kp: float = 0.0
    kd: float = 0.0


@dataclass
class CyclePlan:
    """The period's actions, plus the one-off transitions (joint -> ``enable`` / ``disable`` /
    ``enter_damping`` / ``estop`` / ``clear_errors``), sent before the actions."""

    actions: dict[str, Action]
    once: list[tuple[str, str]] = field(default_factory=list)


@dataclass
class _Target:
    position: float | None = None  # position-mode joints: the (integrated) target
    velocity: float = 0.0
    effort: float = 0.0
    commanded: bool = False
    stale_periods: int = 0
    fresh: bool = False
    source: str = ""  # the command source that last commanded it (named when the watchdog trips)
    sent: float | None = None  # position-mode joints: the position sent last period


class SafetyMachine:
    """See the module docstring. Drive it with :meth:`command` as commands arrive and :meth:`tick` once per
    period; it returns what to send."""

    def __init__(self, joints: Mapping[str, JointConfig], safety: SafetyConfig, period_s: float):
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self.joints = dict(joints)
        self.cfg = safety
        self.period_s = period_s
        self._damping_periods = math.ceil(safety.damping_s / period_s - 1e-9)  # then disabled
        self.state = State.UNCONFIGURED
        self.reason = ""  # why the machine is in DAMPING / FAULT / ESTOP, naming the joint
        self.clamped: Counter[str] = Counter()  # joint -> commands clamped to a limit
        self.clamped_from: Counter[str] = Counter()  # the same clamps by command source ("hold": no command)
        self.ignored = 0  # commands received while not armed
        self.watchdog_trips = 0
        self.faults = 0
        self.ticks = 0  # periods ticked
        self.last_command_tick: int | None = None  # ticks done when the latest command was taken
        self._once: list[tuple[str, str]] = []
        self._periods_in_state = 0
        self._readings: dict[str, JointReading] = {j: JointReading() for j in self.joints}
        self._reset_targets()

    def _reset_targets(self) -> None:
        self._targets = {j: _Target() for j in self.joints}
        self._arm_position = {j: self._readings[j].position for j in self.joints}

    def _enter(self, state: State, reason: str = "") -> None:
        self.state = state
        self.reason = reason
        self._periods_in_state = 0

    def _all(self, what: str) -> None:
        self._once.extend((j, what) for j in self.joints)

    # -- transitions -----------------------------------------------------------------------------------
    def configure(self) -> None:
        """The bus is open: UNCONFIGURED -> INACTIVE (motors disabled, polled)."""
        if self.state is State.UNCONFIGURED:
            self._enter(State.INACTIVE)
            self._all("disable")

    def problems(self) -> list[str]:
        """What keeps the joints from being armed, or faults them when armed; each names the joint."""
        out = []
        cfg = self.cfg
        for name, r in self._readings.items():
            j = self.joints[name]
            if r.age_periods >= cfg.stale_reply_periods:
                out.append(f"{name}: no reply from motor {j.motor_id} on {j.bus} for "
                           f"{'ever' if r.age_periods >= 10**9 else f'{r.age_periods} periods'}")
                continue
            if r.error_code:
                out.append(f"{name}: motor error code {r.error_code:#x}")
            unread = _not_finite(r)
            if unread:
                out.append(f"{name}: {unread}")
                continue
            if not (j.position_min - cfg.limit_margin <= r.position <= j.position_max + cfg.limit_margin):
                out.append(f"{name}: position {r.position:.4f} outside [{j.position_min}, {j.position_max}] "
                           f"(+-{cfg.limit_margin})")
            if abs(r.velocity) > 1.5 * j.velocity_max:
                out.append(f"{name}: speed {r.velocity:.3f} above 1.5 x velocity_max {j.velocity_max}")
            if r.temperature_c is not None and r.temperature_c > cfg.temperature_max_c:
                out.append(f"{name}: {r.temperature_c:.0f} degC above {cfg.temperature_max_c} degC")
        return out

    def arm(self, readings: Mapping[str, JointReading] | None = None,
            external_problems: tuple[str, ...] = ()) -> tuple[bool, str]:
        """INACTIVE -> ARMED if every motor answers (in ``readings``, else those of the last tick) and
        nothing is wrong; ``(ok, why)``."""
        self._readings.update(readings or {})
        if self.state is not State.INACTIVE:
            return False, f"cannot arm from {self.state.value} (arm from inactive; clear a fault first)"
        problems = [*self.problems(), *external_problems]
        if problems:
            return False, "; ".join(problems)
        self._reset_targets()
        self._enter(State.ARMED)
        self._all("enable")
        return True, f"armed: ramping in over {self.cfg.arm_ramp_s} s"

    def disarm(self) -> tuple[bool, str]:
        if self.state in (*ENERGIZED, State.DAMPING):
            self._enter(State.INACTIVE)
            self._all("disable")
            return True, "disarmed: motors disabled"
        return False, f"not armed ({self.state.value})"

    @property
    def energized(self) -> bool:
        """Whether any motor may be powered now: armed, active, still damping, or a transition (a disable)
        not yet sent: the frames of :meth:`disarm` go out with the next period."""
        return bool(self._once) or self.state in ENERGIZED or (
            self.state in (State.DAMPING, State.FAULT) and self._damping_frames_due())

    def damp(self, reason: str) -> tuple[bool, str]:
        """ARMED / ACTIVE -> DAMPING (kd only), then after ``damping_s`` disabled (INACTIVE): the soft stop of
        an aborted trial (a fall, Ctrl-C). Not from a disabled state: damping energizes the motors."""
        if self.state not in ENERGIZED:
            return False, f"not armed ({self.state.value}): nothing to damp"
        self._damp(State.DAMPING, reason)
        return True, f"damping ({reason}), disabled in {self.cfg.damping_s:g} s"

    def estop(self, reason: str = "e-stop") -> None:
        """Disable every motor at once, from any state; latched until :meth:`clear`."""
        if self.state is not State.ESTOP:
            self._enter(State.ESTOP, reason)
        self._all("estop")

    def clear(self) -> tuple[bool, str]:
        """FAULT / ESTOP -> INACTIVE (motor errors cleared, motors disabled)."""
        if self.state not in (State.FAULT, State.ESTOP):
            return False, f"nothing to clear ({self.state.value})"
        self._enter(State.INACTIVE)
        self._all("clear_errors")
        self._all("disable")
        return True, "cleared: inactive, motors disabled"

    def _damp(self, state: State, reason: str) -> None:
        self._enter(state, reason)
        self._all("enter_damping")

    # -- input -----------------------------------------------------------------------------------------
    def command(self, position: Mapping[str, float] | None = None,
                velocity: Mapping[str, float] | None = None,
                effort: Mapping[str, float] | None = None, source: str = "") -> bool:
        """Take one joint command from node ``source`` (the sim bridge's semantics: ``torque`` joints take
        efforts, ``position`` joints positions and/or velocities, a velocity being integrated into the
        target every period). Raises :class:`CommandError` naming the joint for a command the joint cannot
        take, a non-finite value, or one beyond a limit by more than ``command_margin`` of its range.
        Returns False (and counts) when not armed: the command is not acted on."""
        position, velocity, effort = position or {}, velocity or {}, effort or {}
        for kind, values in (("position", position), ("velocity", velocity), ("effort", effort)):
            for name, value in values.items():
                j = self.joints.get(name)
                if j is None:
                    raise CommandError(f"{name}: not a joint of the CAN configuration")
                if (kind == "effort") != (j.mode == "torque"):
                    raise CommandError(f"{name}: {j.mode} joint, cannot take a {kind} command")
                if not math.isfinite(value):
                    raise CommandError(f"{name}: {kind} command is {value}")
                lo, hi = command_limits(j, kind)
                slack = self.cfg.command_margin * (hi - lo)
                if not lo - slack <= value <= hi + slack:
                    raise CommandError(f"{name}: {kind} command {value:g} is beyond its limits [{lo:g}, "
                                       f"{hi:g}] by more than command_margin {self.cfg.command_margin:g} of "
                                       "the range")
        if self.state not in ENERGIZED:
            self.ignored += 1
            return False
        for name in {*position, *velocity, *effort}:
            t = self._targets[name]
            if name in position:
                t.position = position[name]
            if name in velocity:
                t.velocity = velocity[name]
            if name in effort:
                t.effort = effort[name]
            t.commanded = t.fresh = True
            t.source = source
        self.last_command_tick = self.ticks
        return True

    def hold(self, name: str, position: float) -> None:
        """Move the point a not-yet-commanded torque joint holds (``hold_kp``) to ``position`` (clamped
        to its limits) -- ``walker can jog`` on a hip. Only while armed; raises CommandError otherwise."""
        j = self.joints.get(name)
        if j is None or j.mode != "torque":
            raise CommandError(f"{name}: hold is for torque joints (position joints take position commands)")
        if self.state not in ENERGIZED:
            raise CommandError(f"{name}: not armed ({self.state.value})")
        if not math.isfinite(position):
            raise CommandError(f"{name}: hold position is {position}")
        self._arm_position[name] = self._clamp(name, position, j.position_min, j.position_max)

    # -- the period ------------------------------------------------------------------------------------
    def tick(self, readings: Mapping[str, JointReading], external_problems: tuple[str, ...] = ()
             ) -> CyclePlan:
        """One period: check faults (the joints', and ``external_problems`` such as a silent sensor board
        or a bus off) and the watchdog on the latest ``readings``, advance the state, say what to send."""
        self._readings.update(readings)
        self.ticks += 1
        self._periods_in_state += 1
        if self.state in (*ENERGIZED, State.DAMPING):
            problems = [*self.problems(), *external_problems]
            if problems:
                self.faults += 1
                self._damp(State.FAULT, "; ".join(problems))
        if self.state in ENERGIZED:
            self._watchdog()
        if self.state in (State.DAMPING, State.FAULT) and self._periods_in_state == self._damping_periods + 1:
            if self.state is State.DAMPING:
                self._enter(State.INACTIVE)
            self._all("disable")
        if self.state is State.ARMED and self._ramp() >= 1.0:
            self._enter(State.ACTIVE)
        actions = {name: self._action(name) for name in self.joints}
        once, self._once = self._once, []
        return CyclePlan(actions, once)

    def _watchdog(self) -> None:
        for name, t in self._targets.items():
            if t.fresh:
                t.stale_periods, t.fresh = 0, False
            elif t.commanded:
                t.stale_periods += 1
                if t.stale_periods >= self.cfg.watchdog_periods:
                    self.watchdog_trips += 1
                    self._damp(State.DAMPING, f"watchdog: no command for {name} for {t.stale_periods} "
                               f"periods" + (f" (last from {t.source})" if t.source else ""))
                    return

    def _ramp(self) -> float:
        if self.state is not State.ARMED:
            return 1.0
        if self.cfg.arm_ramp_s <= 0:
            return 1.0
        return min(1.0, self._periods_in_state * self.period_s / self.cfg.arm_ramp_s)

    def _damping_frames_due(self) -> bool:
        return self._periods_in_state <= self._damping_periods

    def _action(self, name: str) -> Action:
        j, t = self.joints[name], self._targets[name]
        if self.state in (State.DAMPING, State.FAULT) and self._damping_frames_due():
            return Action("damping", kd=j.damping_kd)
        if self.state not in ENERGIZED:
            return Action("poll")
        a = self._ramp()
        hold = self._arm_position[name]
        if j.mode == "torque":
            effort = a * t.effort if t.commanded else 0.0
            kp = (1.0 - a) * j.hold_kp if t.commanded else j.hold_kp
            return Action("command", position=self._clamp(name, hold, j.position_min, j.position_max),
                          effort=self._clamp(name, effort, -j.effort_max, j.effort_max), kp=kp)
        # position mode: integrate the velocity command into the target (WalkerSim.command's semantics)
        target = hold if t.position is None else t.position
        target = self._clamp(name, target, j.position_min, j.position_max)
        velocity = self._clamp(name, t.velocity, -j.velocity_max, j.velocity_max)
        sent = hold + a * (target - hold)
        # the position sent moves at most velocity_max per period: a jump (a controller gone wrong, a target
        # clamped to a stop far from the leg) would be a step the drive follows at its own top speed
        last = hold if t.sent is None else t.sent
        reach = j.velocity_max * self.period_s
        sent = t.sent = self._clamp(name, sent, last - reach, last + reach)
        if t.velocity:
            t.position = min(max(target + velocity * self.period_s, j.position_min), j.position_max)
        return Action("command", position=sent, velocity=a * velocity, kp=j.kp, kd=j.kd)

    def _clamp(self, name: str, value: float, lo: float, hi: float) -> float:
        if value < lo or value > hi:
            self.clamped[name] += 1
            self.clamped_from[self._targets[name].source or "hold"] += 1
            return lo if value < lo else hi
        return value
