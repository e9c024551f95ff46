"""``params/can.yaml``: which motor drives which joint, and how (validated on load).

Per joint: the bus, the motor id, the protocol (``mit`` with a motor ``model``, or ``odrive`` with a
``firmware``), the control ``mode`` (``torque``: the joint takes efforts; ``position``: it takes positions
and/or velocities, a velocity being integrated into the position target every period as the sim bridge
does), the transmission from motor angle to joint value, the joint's limits and gains. A wrong value is a
:class:`~gait.params.ParamError` naming the file, the joint and the key::

    ParamError: params/can.yaml: joints.left_hip: motor_id: must be <= 2047, got 4000

MIT frame ranges (:meth:`JointConfig.mit_limits`): the ``model``'s defaults (``protocols.mit.MIT_MODELS``),
or those of one of its firmwares named by ``firmware`` (:data:`MIT_FIRMWARES`, e.g. ``AK80-9`` ``v1.1``: V
+-22.5 rad/s), then any of ``p_max``, ``v_max``, ``t_max``, ``kp_max``, ``kd_max`` given (0 or absent: not
overridden). They must be the ranges the motor's firmware really uses, or every field scales wrongly.
``reply_length`` is the length of the firmware's replies (6: Katz mbed firmware and the older CubeMars
firmwares, 7: Katz STM32 firmware with the bus voltage, 8: CubeMars AK with temperature and error code;
0: the firmware's of the table, else any): a motor that replies otherwise is refused at arm
(hardware_bridge.core.BridgeCore.contradictions), as the sign that its firmware is not the configured one.

Transmissions (``joint`` in rad or m, ``motor`` in rad at the motor's shaft as the protocol reports it):

- ``rotary``: ``joint = direction * (motor - zero_offset_rad) / gear_ratio``
- ``linear`` (a screw): ``joint = direction * (motor - zero_offset_rad) * m_per_rad``
- ``table``: ``joint = interp(motor - zero_offset_rad, table_motor_rad, table_joint)`` (piecewise linear,
  strictly monotone both ways), for a linkage whose ratio changes along the stroke.

Gains are given at the joint (N*m/rad or N/m; N*m*s/rad or N*s/m) and turned into motor gains with the
local slope ``s = d joint / d motor``: ``k_motor = k_joint * s**2``; efforts go ``tau_motor = F * s``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gait.boom import BoomGeometry
from walker_config import ParamError, can_config, from_mapping, spec

if TYPE_CHECKING:
    from .protocols.mit import MitLimits

__all__ = ["BoomConfig", "BusConfig", "CanConfig", "HarnessPose", "JointConfig", "PreflightConfig",
           "SafetyConfig", "SensorConfig", "load_can_config"]

ACTUATED = ("left_hip", "left_leg", "right_hip", "right_leg")
MAX_STD_ID = 0x7FF
ODRIVE_FIRMWARES = ("0.5", "0.6")  # protocols.odrive.FIRMWARES
MIT_RANGE_KEYS = ("p_max", "v_max", "t_max", "kp_max", "kd_max")  # protocols.mit.MitLimits' fields
MIT_RANGE_MAX = 1.0e4  # an override above this is a typo (the largest published range: P +-95.5 rad)


@dataclass(frozen=True)
class MitFirmware:
    """One firmware of an MIT motor model whose frame ranges or replies differ from the model's defaults:
    its ranges (``MitLimits`` fields) and the length of its replies (0: not known)."""

    ranges: Mapping[str, float]
    reply_length: int = 0


# dfki-ric-underactuated-lab/mini-cheetah-tmotor-python-can src/motor_driver/canmotorlib.py (commit
# 0ef9f89a8f3ad8e9bb8ad1ed6ff0f8cecde12801): the *_PARAMS tables (KP 0..500, KD 0..5 for all) and the reply
# length: "6 bytes are received from the motor", except the AK10-9 V1.1, which "also sends back temperature
# data and an error code. Hence data is 2 bytes longer" (that library reads 6 bytes of any reply, so 6 is
# its authors' statement, not a measurement). Its AK80-6 V1 counts angles the other way (AXIS_DIRECTION -1):
# set `direction` accordingly. Check the ranges of *your* motor's firmware (CubeMars' release notes).
_DFKI = {"kp_max": 500.0, "kd_max": 5.0}
MIT_FIRMWARES: dict[tuple[str, str], MitFirmware] = {
    ("AK80-6", "v1"): MitFirmware({"p_max": 95.5, "v_max": 45.0, "t_max": 18.0, **_DFKI}, 6),
    ("AK80-6", "v1.1"): MitFirmware({"p_max": 12.5, "v_max": 22.5, "t_max": 12.0, **_DFKI}, 6),
    ("AK80-6", "v2"): MitFirmware({"p_max": 12.5, "v_max": 76.0, "t_max": 12.0, **_DFKI}, 6),
    ("AK80-9", "v1.1"): MitFirmware({"p_max": 12.5, "v_max": 22.5, "t_max": 18.0, **_DFKI}, 6),
    ("AK80-9", "v2"): MitFirmware({"p_max": 12.5, "v_max": 25.64, "t_max": 18.0, **_DFKI}, 6),
    ("AK70-10", "v1.1"): MitFirmware({"p_max": 12.5, "v_max": 50.0, "t_max": 24.0, **_DFKI}, 6),
    ("AK10-9", "v1.1"): MitFirmware({"p_max": 12.5, "v_max": 50.0, "t_max": 65.0, **_DFKI}, 8),
}
# The reply length of each model's default firmware, the one whose ranges protocols.mit.MIT_MODELS gives:
# the CubeMars AK manual's MIT mode replies 8 bytes, with the temperature and the error code
# (TMotorCANControl, the source of those ranges, reads 6 or 8). Katz's mini-cheetah firmware replies 6 (mbed)
# or 7 bytes (STM32): 0, any. A model not named here: any.
MIT_MODEL_REPLY_LENGTHS = {"mini-cheetah": 0, "AK80-9": 8, "AK10-9": 8, "AK60-6": 8, "AK70-10": 8,
                           "AK80-6": 8, "AK80-64": 8}


@dataclass(frozen=True)
class BusConfig:
    """One CAN bus (python-can ``can.Bus(interface=..., channel=..., bitrate=...)``)."""

    interface: str = spec("socketcan", "", "python-can interface (socketcan on the robot, virtual for the "
                          "emulator and tests)", choices=("socketcan", "virtual"))
    channel: str = spec("can0", "", "the interface name (ip link) or virtual channel")
    bitrate: int = spec(1_000_000, "bit/s", "classic CAN bit rate (bus-load statistics use it)",
                        lo=10_000, hi=1_000_000)


@dataclass(frozen=True)
class JointConfig:
    """One actuated joint and its motor."""

    bus: str = spec("can0", "", "name of a bus of `buses`")
    motor_id: int = spec(1, "", "CAN id of the motor (MIT) or ODrive node id", lo=0, hi=MAX_STD_ID)
    protocol: str = spec("mit", "", "motor protocol", choices=("mit", "odrive"))
    model: str = spec("AK80-9", "", "MIT: motor model (the MIT frame's ranges, protocols.mit.MIT_MODELS)")
    firmware: str = spec("", "", "ODrive: CANSimple firmware, 0.5 or 0.6 ('': 0.6). MIT: one of the model's "
                         "firmwares whose ranges and replies differ from the model's defaults "
                         "(config.MIT_FIRMWARES, e.g. AK80-9 v1.1; '': the model's defaults)")
    # MIT frame ranges of the motor's firmware, overriding the model's / firmware's (0: not overridden)
    p_max: float = spec(0.0, "rad", "MIT: position range +-p_max of the motor's firmware (0: the model's)",
                        lo=0.0, hi=MIT_RANGE_MAX)
    v_max: float = spec(0.0, "rad/s", "MIT: velocity range +-v_max (0: the model's; AK80-9 V1.1 firmware: "
                        "22.5)", lo=0.0, hi=MIT_RANGE_MAX)
    t_max: float = spec(0.0, "N*m", "MIT: torque range +-t_max (0: the model's)", lo=0.0, hi=MIT_RANGE_MAX)
    kp_max: float = spec(0.0, "N*m/rad", "MIT: stiffness range [0, kp_max] (0: the model's)", lo=0.0,
                         hi=MIT_RANGE_MAX)
    kd_max: float = spec(0.0, "N*m*s/rad", "MIT: damping range [0, kd_max] (0: the model's)", lo=0.0,
                         hi=MIT_RANGE_MAX)
    reply_length: int = spec(0, "bytes", "MIT: the length of the firmware's replies -- 6: Katz mbed firmware "
                             "(and CubeMars V1.x/V2), 7: Katz STM32 firmware (+ bus voltage), 8: CubeMars AK "
                             "(+ temperature, error code); 0: the model's / firmware's, else any. Another "
                             "length refuses arming", lo=0, hi=8)
    mode: str = spec("torque", "", "torque: takes efforts; position: takes positions and velocities",
                     choices=("torque", "position"))
    transmission: str = spec("rotary", "", "motor angle -> joint value",
                             choices=("rotary", "linear", "table"))
    direction: int = spec(1, "", "+1 or -1 (rotary, linear)", lo=-1, hi=1)
    gear_ratio: float = spec(1.0, "1", "rotary: motor rad per joint rad", lo=0.0, lo_open=True)
    m_per_rad: float = spec(0.001, "m/rad", "linear: joint m per motor rad (screw lead / 2 pi)",
                            lo=0.0, lo_open=True)
    zero_offset_rad: float = spec(0.0, "rad", "motor angle at joint zero")
    position_min: float = spec(-1.0, "rad or m", "joint lower limit: commands are clamped to it; a measured "
                               "position beyond it (by `limit_margin`) is a fault")
    position_max: float = spec(1.0, "rad or m", "joint upper limit")
    velocity_max: float = spec(20.0, "rad/s or m/s", "joint speed limit (commands clamped; measured beyond "
                               "it is a fault)", lo=0.0, lo_open=True)
    effort_max: float = spec(18.0, "N*m or N", "joint effort limit (commands clamped)", lo=0.0, lo_open=True)
    kp: float = spec(0.0, "N*m/rad or N/m", "position mode, MIT: joint stiffness sent with each command",
                     lo=0.0)
    kd: float = spec(0.0, "N*m*s/rad or N*s/m", "position mode, MIT: joint damping sent with each command",
                     lo=0.0)
    hold_kp: float = spec(0.0, "N*m/rad or N/m", "armed, before the first command: stiffness holding the "
                          "position measured at arm (0: torque joints hold zero effort)", lo=0.0)
    damping_kd: float = spec(1.0, "N*m*s/rad or N*s/m", "damping (watchdog, fault): kd-only frames",
                             lo=0.0, lo_open=True)
    odrive_vel_gain: float = spec(0.0, "N*m/(turn/s)", "ODrive: the drive's velocity gain, sent again at "
                                  "every arm (damping overwrites it; 0: unknown, not restored)", lo=0.0)
    odrive_vel_integrator_gain: float = spec(0.0, "N*m/turn", "ODrive: the drive's velocity integrator "
                                             "gain, restored with odrive_vel_gain", lo=0.0)
    table_motor_rad: tuple[float, ...] = ()
    table_joint: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.protocol == "odrive":
            if not self.firmware:
                object.__setattr__(self, "firmware", "0.6")
            if self.firmware not in ODRIVE_FIRMWARES:
                raise ParamError(f"firmware: an ODrive's must be one of {', '.join(ODRIVE_FIRMWARES)}, got "
                                 f"{self.firmware!r}")
            given = [k for k in (*MIT_RANGE_KEYS, "reply_length") if getattr(self, k)]
            if given:
                raise ParamError(f"{given[0]}: only for protocol: mit (this joint is odrive)")
        if self.reply_length not in (0, 6, 7, 8):  # protocols.mit.REPLY_LENGTHS
            raise ParamError(f"reply_length: must be 0 (any) or one of 6, 7, 8, got {self.reply_length}")
        if self.direction not in (-1, 1):
            raise ParamError(f"direction: must be +1 or -1, got {self.direction}")
        if not self.position_min < self.position_max:
            raise ParamError(f"position_min ({self.position_min}) must be below position_max "
                             f"({self.position_max})")
        if self.transmission == "table":
            m, j = np.asarray(self.table_motor_rad, float), np.asarray(self.table_joint, float)
            if len(m) < 2 or len(m) != len(j):
                raise ParamError(f"table_motor_rad / table_joint: need two or more points each, of equal "
                                 f"length; got {len(m)} and {len(j)}")
            if not (np.all(np.isfinite(m)) and np.all(np.isfinite(j))):
                raise ParamError("table_motor_rad / table_joint: must be finite numbers")
            if not np.all(np.diff(m) > 0):
                raise ParamError("table_motor_rad: must increase strictly")
            dj = np.diff(j)
            if not (np.all(dj > 0) or np.all(dj < 0)):
                raise ParamError("table_joint: must be strictly monotone (one joint value per motor angle)")
        elif self.table_motor_rad or self.table_joint:
            raise ParamError(f"table_motor_rad / table_joint: only for transmission: table "
                             f"(this joint is {self.transmission})")

    # -- MIT mode ----------------------------------------------------------------------------------------
    def mit_limits(self) -> MitLimits:
        """The MIT frame's ranges of this joint's motor: the model's (``protocols.mit.MIT_MODELS``) or its
        ``firmware``'s (:data:`MIT_FIRMWARES`), with the ``p_max`` ... ``kd_max`` given here applied.
        ParamError naming the key for an unknown model or firmware."""
        from .protocols.mit import MIT_MODELS

        if self.model not in MIT_MODELS:
            raise ParamError(f"model: {self.model!r} unknown (one of {', '.join(MIT_MODELS)})")
        limits = MIT_MODELS[self.model]
        if self.firmware:
            limits = dataclasses.replace(limits, **self._mit_firmware().ranges)
        overrides = {k: getattr(self, k) for k in MIT_RANGE_KEYS if getattr(self, k)}
        return dataclasses.replace(limits, **overrides)

    def mit_reply_length(self) -> int:
        """The length of the replies this joint's MIT motor sends: ``reply_length``, else its firmware's or
        model's (:data:`MIT_FIRMWARES`, :data:`MIT_MODEL_REPLY_LENGTHS`); 0: any."""
        if self.reply_length:
            return self.reply_length
        if self.firmware:
            return self._mit_firmware().reply_length
        return MIT_MODEL_REPLY_LENGTHS.get(self.model, 0)

    def mit_firmware_name(self) -> str:
        """``AK80-9``, ``AK80-9 v1.1``, with `` (ranges overridden)`` when range keys are given (messages)."""
        name = f"{self.model} {self.firmware}" if self.firmware else self.model
        return name + (" (ranges overridden)" if any(getattr(self, k) for k in MIT_RANGE_KEYS) else "")

    def _mit_firmware(self) -> MitFirmware:
        found = MIT_FIRMWARES.get((self.model, self.firmware))
        if found is None:
            known = [f for m, f in MIT_FIRMWARES if m == self.model]
            raise ParamError(f"firmware: {self.firmware!r} is not a known {self.model} firmware (known: "
                             f"{', '.join(known) or 'none'}; '' for the model's defaults, or give the ranges "
                             f"with p_max, v_max, t_max, kp_max, kd_max and reply_length)")
        return found

    # -- the transmission ------------------------------------------------------------------------------
    def to_joint(self, motor_rad: float) -> float:
        d = motor_rad - self.zero_offset_rad
        if self.transmission == "rotary":
            return self.direction * d / self.gear_ratio
        if self.transmission == "linear":
            return self.direction * d * self.m_per_rad
        return float(np.interp(d, self.table_motor_rad, self.table_joint))

    def to_motor(self, joint: float) -> float:
        if self.transmission == "rotary":
            return self.zero_offset_rad + self.direction * joint * self.gear_ratio
        if self.transmission == "linear":
            return self.zero_offset_rad + self.direction * joint / self.m_per_rad
        m, j = self.table_motor_rad, self.table_joint
        if j[0] > j[-1]:
            m, j = m[::-1], j[::-1]
        return self.zero_offset_rad + float(np.interp(joint, j, m))

    def slope(self, motor_rad: float) -> float:
        """``d joint / d motor`` at ``motor_rad`` (signed)."""
        if self.transmission == "rotary":
            return self.direction / self.gear_ratio
        if self.transmission == "linear":
            return self.direction * self.m_per_rad
        m, j = self.table_motor_rad, self.table_joint
        i = int(np.clip(np.searchsorted(m, motor_rad - self.zero_offset_rad) - 1, 0, len(m) - 2))
        return (j[i + 1] - j[i]) / (m[i + 1] - m[i])


_BOOM = {f.name: f.default for f in dataclasses.fields(BoomGeometry)}  # its defaults are can.yaml's


@dataclass(frozen=True)
class BoomConfig:
    """``sensors: boom:``, the radial boom's geometry and how its encoders read: the fields of
    gait.boom.BoomGeometry (one conversion for the bridge, the emulator and ``walker can calibrate boom``,
    which measures them). Each encoder reads ``zero + sign * angle``; then ``x = R psi``,
    ``z = H + R sin(theta)``, ``pitch`` = the torso's angle (gait/boom.py, docs/hardware.md "Boom")."""

    radius_m: float = spec(_BOOM["radius_m"], "m", "R: from the pivot (where the yaw and elevation axes "
                           "cross) to the hip point", lo=0.0, lo_open=True, hi=20.0)
    pivot_height_m: float = spec(_BOOM["pivot_height_m"], "m", "H: the pivot's height above the floor (the "
                                 "hip's height with the arm level)", lo=-5.0, hi=5.0)
    yaw_zero: float = spec(_BOOM["yaw_zero"], "rad", "what the yaw encoder reads at boom_x = 0")
    elevation_zero: float = spec(_BOOM["elevation_zero"], "rad", "what the elevation encoder reads with the "
                                 "arm level")
    torso_zero: float = spec(_BOOM["torso_zero"], "rad", "what the torso-pitch encoder reads with the torso "
                             "level")
    yaw_sign: int = spec(_BOOM["yaw_sign"], "", "+1: the yaw encoder counts up as the robot walks forward "
                         "(+x), -1: down", lo=-1, hi=1)
    elevation_sign: int = spec(_BOOM["elevation_sign"], "", "+1: the elevation encoder counts up as the hip "
                               "rises, -1: down", lo=-1, hi=1)
    torso_sign: int = spec(_BOOM["torso_sign"], "", "+1: the torso encoder counts up with boom_pitch (the "
                           "torso's pitch about +y), -1: down", lo=-1, hi=1)

    def __post_init__(self) -> None:
        for name in ("yaw_sign", "elevation_sign", "torso_sign"):
            if getattr(self, name) not in (-1, 1):
                raise ParamError(f"{name}: must be +1 or -1, got {getattr(self, name)}")

    def geometry(self) -> BoomGeometry:
        return BoomGeometry(**dataclasses.asdict(self))


@dataclass(frozen=True)
class SensorConfig:
    """The sensor board (boom and spring encoders, hardware_bridge.protocols.sensors)."""

    bus: str = spec("can1", "", "name of a bus of `buses` ('' : no sensor board)")
    base_id: int = spec(0x100, "", "CAN id base of the board's frames", lo=0, hi=MAX_STD_ID)
    sync_id: int = spec(0x080, "", "CAN id of the SYNC frame that makes the board answer", lo=0,
                        hi=MAX_STD_ID)
    #: the boom's geometry (``sensors: boom:``, :class:`BoomConfig`): the encoders' angles -> boom_x, ...
    boom: BoomGeometry = field(default_factory=BoomGeometry)


@dataclass(frozen=True)
class SafetyConfig:
    """DESIGN §5: never energized without arm; stale commands or faults -> damping, then disabled."""

    watchdog_periods: int = spec(2, "periods", "armed/active: this many periods in a row without a new "
                                 "command for a joint that had one -> every joint damping", lo=1, hi=1000)
    damping_s: float = spec(2.0, "s", "damping lasts this long, then the motors are disabled", lo=0.0)
    arm_ramp_s: float = spec(1.0, "s", "after arm, commands are blended in from the measured position (and "
                             "efforts from zero) over this time", lo=0.0, hi=60.0)
    stale_reply_periods: int = spec(10, "periods", "a motor that has not answered for this many periods is "
                                    "a fault", lo=1, hi=100_000)
    limit_margin: float = spec(0.05, "rad or m", "measured position beyond a limit by more than this, or a "
                               "speed above 1.5 x velocity_max, is a fault", lo=0.0)
    temperature_max_c: float = spec(80.0, "degC", "a motor hotter than this is a fault", lo=0.0, hi=200.0)
    require_sensors: bool = spec(True, "", "a sensor board that stops answering is a fault")
    command_margin: float = spec(0.25, "", "a command beyond a joint's limit by more than this fraction "
                                 "of the limit's range (position: max - min; velocity, effort: 2 x the max) "
                                 "is refused as a controller gone wrong, and the watchdog then damps; within "
                                 "it, it is clamped", lo=0.0)


@dataclass(frozen=True)
class HarnessPose:
    """One joint with the robot hanging in its harness, ready to be armed (hardware_bridge.preflight)."""

    position: float = spec(0.0, "rad or m", "the joint's value in the harness pose")
    tolerance: float = spec(0.2, "rad or m", "how far from it the preflight accepts", lo=0.0, lo_open=True)


@dataclass(frozen=True)
class PreflightConfig:
    """What ``walker trial --robot can`` checks before it arms (hardware_bridge.preflight)."""

    temperature_max_c: float = spec(60.0, "degC", "a motor at or above this refuses the trial (below "
                                    "safety.temperature_max_c: walking heats the motors)", lo=0.0, hi=200.0)
    #: joint -> its harness pose (a joint not named: only its limits are checked)
    harness: dict[str, HarnessPose] = field(default_factory=dict)


@dataclass(frozen=True)
class CanConfig:
    buses: dict[str, BusConfig]
    joints: dict[str, JointConfig]
    sensors: SensorConfig = field(default_factory=SensorConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    source: str = "<mapping>"
    preflight: PreflightConfig = field(default_factory=PreflightConfig)

    def with_interface(self, interface: str) -> CanConfig:
        """Every bus on ``interface`` (``virtual``: the emulator's in-process buses)."""
        buses = {n: dataclasses.replace(b, interface=interface) for n, b in self.buses.items()}
        return dataclasses.replace(self, buses=buses)

    def joints_on(self, bus: str) -> dict[str, JointConfig]:
        return {n: j for n, j in self.joints.items() if j.bus == bus}


def _section(data: Mapping[str, Any], key: str, source: str) -> Mapping[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise ParamError(f"{source}: {key}: expected a mapping, got {type(value).__name__}")
    return value


def _joint(name: str, raw: Any, where: str) -> JointConfig:
    if not isinstance(raw, Mapping):
        raise ParamError(f"{where}: expected a mapping of keys to values, got {type(raw).__name__}")
    raw = dict(raw)
    tables = {}
    for key in ("table_motor_rad", "table_joint"):
        if key in raw:
            value = raw.pop(key)
            if not isinstance(value, list | tuple) or not all(
                    isinstance(v, int | float) and not isinstance(v, bool) for v in value):
                raise ParamError(f"{where}: {key}: must be a list of numbers, got {value!r}")
            tables[key] = tuple(float(v) for v in value)
    # a table joint is checked as a rotary one first, then given its tables (a JointConfig of transmission
    # table is only valid with them)
    table = raw.get("transmission") == "table"
    joint = from_mapping(JointConfig, {**raw, "transmission": "rotary"} if table else raw, where)
    try:
        return dataclasses.replace(joint, **tables, **({"transmission": "table"} if table else {})) \
            if tables or table else joint
    except ParamError as err:
        raise ParamError(f"{where}: {err}") from None


def from_dict(data: Mapping[str, Any], source: str = "<mapping>") -> CanConfig:
    """Build and cross-check a :class:`CanConfig`; ParamError names ``source``, the section, the joint and
    the key."""
    if not isinstance(data, Mapping):
        raise ParamError(f"{source}: expected a mapping with buses, joints, sensors, safety")
    unknown = set(data) - {"buses", "joints", "sensors", "safety", "preflight"}
    if unknown:
        raise ParamError(f"{source}: unknown section(s) {', '.join(sorted(unknown))} (expected buses, "
                         f"joints, sensors, safety, preflight)")
    buses = {str(n): from_mapping(BusConfig, b, f"{source}: buses.{n}")
             for n, b in _section(data, "buses", source).items()}
    if not buses:
        raise ParamError(f"{source}: buses: at least one bus is needed")
    joints = {str(n): _joint(str(n), j, f"{source}: joints.{n}")
              for n, j in _section(data, "joints", source).items()}
    missing = [j for j in ACTUATED if j not in joints]
    extra = [j for j in joints if j not in ACTUATED]
    if missing or extra:
        raise ParamError(f"{source}: joints: need exactly {', '.join(ACTUATED)}"
                         + (f"; missing {', '.join(missing)}" if missing else "")
                         + (f"; unknown {', '.join(extra)}" if extra else ""))
    sensors = _sensors(_section(data, "sensors", source), f"{source}: sensors")
    safety = from_mapping(SafetyConfig, _section(data, "safety", source), f"{source}: safety")
    seen: dict[tuple[str, int], str] = {}
    for name, j in joints.items():
        where = f"{source}: joints.{name}"
        if j.bus not in buses:
            raise ParamError(f"{where}: bus: {j.bus!r} is not one of buses ({', '.join(buses)})")
        if j.protocol == "mit":
            try:
                limits = j.mit_limits()  # the model's or firmware's ranges, with the overrides
            except ParamError as err:
                raise ParamError(f"{where}: {err}") from None
            worst = max(abs(j.to_motor(j.position_min)), abs(j.to_motor(j.position_max)))
            if worst > limits.p_max:
                key = "p_max" if j.p_max else "position_min/max"
                raise ParamError(f"{where}: {key}: motor angle {worst:.2f} rad (position_min/max) is beyond "
                                 f"the {j.mit_firmware_name()} MIT frame range +-{limits.p_max} rad")
        if j.protocol == "odrive" and j.motor_id > 0x3F:
            raise ParamError(f"{where}: motor_id: ODrive node ids are 0..63, got {j.motor_id}")
        key = (j.bus, j.motor_id)
        if key in seen:
            raise ParamError(f"{where}: motor_id: {j.motor_id} on {j.bus} is also {seen[key]}'s")
        seen[key] = name
        if not all(math.isfinite(v) for v in (j.to_motor(j.position_min), j.to_motor(j.position_max))):
            raise ParamError(f"{where}: the transmission maps the limits to non-finite motor angles")
    if sensors.bus and sensors.bus not in buses:
        raise ParamError(f"{source}: sensors: bus: {sensors.bus!r} is not one of buses ({', '.join(buses)})")
    return CanConfig(buses, joints, sensors, safety, source,
                     _preflight(_section(data, "preflight", source), joints, f"{source}: preflight"))


def _sensors(raw: Mapping[str, Any], where: str) -> SensorConfig:
    raw = dict(raw)
    boom = raw.pop("boom", None)
    if boom is not None and not isinstance(boom, Mapping):
        raise ParamError(f"{where}: boom: expected a mapping of the boom's geometry (radius_m, "
                         f"pivot_height_m, ...), got {type(boom).__name__}")
    geometry = from_mapping(BoomConfig, boom, f"{where}.boom").geometry()
    return dataclasses.replace(from_mapping(SensorConfig, raw, where), boom=geometry)


def _preflight(raw: Mapping[str, Any], joints: Mapping[str, JointConfig], where: str) -> PreflightConfig:
    raw = dict(raw)
    harness_raw = raw.pop("harness", None) or {}
    if not isinstance(harness_raw, Mapping):
        raise ParamError(f"{where}: harness: expected a mapping of joint names to poses, got "
                         f"{type(harness_raw).__name__}")
    harness = {}
    for name, pose in harness_raw.items():
        if name not in joints:
            raise ParamError(f"{where}: harness.{name}: not a joint ({', '.join(joints)})")
        harness[str(name)] = h = from_mapping(HarnessPose, pose, f"{where}: harness.{name}")
        j = joints[name]
        if not j.position_min <= h.position <= j.position_max:
            raise ParamError(f"{where}: harness.{name}: position {h.position} is outside the joint's limits "
                             f"[{j.position_min}, {j.position_max}]")
    return dataclasses.replace(from_mapping(PreflightConfig, raw, where), harness=harness)


def load_can_config(path: str | Path | None = None) -> CanConfig:
    """Read and validate a ``can.yaml`` (default: the installed ``params/can.yaml``, walker_config.data)."""
    import yaml

    path = Path(path) if path else can_config()
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as err:
        raise ParamError(f"{path}: cannot read the CAN configuration: {err.strerror}") from err
    except yaml.YAMLError as err:
        raise ParamError(f"{path}: not valid YAML: {err}") from err
    return from_dict(data or {}, str(path))
