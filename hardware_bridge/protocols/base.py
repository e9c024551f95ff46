"""Protocol-neutral types of the CAN motor protocols: frames, setpoints, feedback, the driver interface.

Everything in ``hardware_bridge.protocols`` is pure (DESIGN §6, "pure logic, thin I/O", after mjbots/moteus'
``make_*`` functions): a driver turns a :class:`Setpoint` into :class:`Frame` values and a received
:class:`Frame` into :class:`Feedback`. Only the bus layer touches python-can; it converts
``can.Message(arbitration_id=f.arbitration_id, data=f.data, is_remote_frame=f.is_remote, dlc=f.length,
is_extended_id=False)`` and back.

Units: SI on the motor side of the transmission (rad, rad/s, N m, N m/rad, N m s/rad, degC, V, A).

Errors (a small hierarchy, like python-can's ``can/exceptions.py``):

* :class:`FrameError` (a ``ValueError``) -- a received frame that cannot be decoded: wrong DLC, unknown
  command id, a reply of another motor, a value out of range. ``Driver.decode`` raises nothing else.
* ``ValueError`` -- a programming error on the sending side: NaN in a setpoint, unknown mode, motor id out
  of range. Out-of-range *finite* setpoints are never an error: every driver clamps them to its limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

MAX_STANDARD_ID = 0x7FF  # 11-bit identifiers only: these protocols never use extended frames
MAX_CLASSIC_DLC = 8
MODES = ("position", "torque")  # controller modes a Driver accepts in enable() / command()


@dataclass(frozen=True, slots=True)
class Frame:
    """A classic CAN 2.0A frame (always an 11-bit standard identifier).

    ``is_remote`` marks an RTR request (ODrive CANSimple uses them for its Get_* messages); a remote frame
    carries no data and its ``dlc`` is the requested length. ``dlc=None`` means ``len(data)``.
    Construction checks the shape (``ValueError``), so every Frame in the system is a well-formed one.
    """

    arbitration_id: int
    data: bytes = b""
    is_remote: bool = False
    dlc: int | None = None

    def __post_init__(self) -> None:
        if not 0 <= self.arbitration_id <= MAX_STANDARD_ID:
            raise ValueError(f"arbitration_id 0x{self.arbitration_id:X} is not an 11-bit standard id")
        if not isinstance(self.data, bytes):
            object.__setattr__(self, "data", bytes(self.data))
        if len(self.data) > MAX_CLASSIC_DLC:
            raise ValueError(f"a classic CAN frame carries at most 8 data bytes, got {len(self.data)}")
        if self.is_remote and self.data:
            raise ValueError("a remote (RTR) frame carries no data bytes")
        if self.dlc is not None and not 0 <= self.dlc <= MAX_CLASSIC_DLC:
            raise ValueError(f"dlc {self.dlc} is outside 0..8")
        if self.dlc is not None and not self.is_remote and self.dlc != len(self.data):
            raise ValueError(f"dlc {self.dlc} does not match the {len(self.data)} data bytes")

    @property
    def length(self) -> int:
        """The DLC on the wire: the requested length of a remote frame, else the number of data bytes."""
        return len(self.data) if self.dlc is None else self.dlc

    def __str__(self) -> str:
        kind = "RTR" if self.is_remote else self.data.hex(" ").upper() or "-"
        return f"0x{self.arbitration_id:03X} [{self.length}] {kind}"


class FrameError(ValueError):
    """A received frame that cannot be decoded.

    The message names the protocol, the motor id when known, the field and why, e.g.
    ``"odrive-0.6 motor 3: dlc: Get_Encoder_Estimates needs 8 bytes, got 6 (frame 0x069 [6] ...)"``.
    """

    def __init__(
        self,
        protocol: str,
        frame: Frame,
        reason: str,
        *,
        motor_id: int | None = None,
        field: str | None = None,
    ):
        self.protocol = protocol
        self.frame = frame
        self.reason = reason
        self.motor_id = motor_id
        self.field = field
        who = protocol if motor_id is None else f"{protocol} motor {motor_id}"
        what = reason if field is None else f"{field}: {reason}"
        super().__init__(f"{who}: {what} (frame {frame})")


class UnreadableValue(FrameError):
    """A well-formed reply whose value is not a number (an ODrive's NaN or inf estimate): the motor's sensor
    has failed, not the bus. Refused as every FrameError is (no reading is ever non-finite), and the bridge
    faults on it at once, naming the joint (hardware_bridge.core.BridgeCore.problems). ``reading``: the
    Feedback field it would have filled (``position_rad``, ``torque_nm``)."""

    def __init__(self, protocol: str, frame: Frame, reason: str, *, motor_id: int, field: str, reading: str):
        super().__init__(protocol, frame, reason, motor_id=motor_id, field=field)
        self.reading = reading


@dataclass(frozen=True, slots=True)
class Setpoint:
    """One joint command on the motor side of the transmission (SI units).

    The MIT impedance law is ``torque = kp (position - q) + kd (velocity - qd) + torque_nm``; protocols
    with their own position loop (ODrive) use position, velocity and torque as feed-forwards and their
    configured gains.
    """

    position_rad: float = 0.0
    velocity_rad_s: float = 0.0
    torque_nm: float = 0.0
    kp: float = 0.0  # N m / rad
    kd: float = 0.0  # N m s / rad


@dataclass(frozen=True, slots=True)
class Feedback:
    """What one reply frame says about one motor; ``None`` = this frame does not carry that quantity.

    A nonzero ``error_code`` is a motor fault (its meaning is protocol-specific). ``state`` is the ODrive
    axis-state name (``"IDLE"``, ``"CLOSED_LOOP_CONTROL"``, ...); MIT motors report none.
    """

    motor_id: int
    position_rad: float | None = None
    velocity_rad_s: float | None = None
    torque_nm: float | None = None
    temperature_c: float | None = None
    error_code: int | None = None
    state: str | None = None
    bus_voltage_v: float | None = None
    current_a: float | None = None


@runtime_checkable
class Driver(Protocol):
    """One protocol + motor-model configuration. Pure and stateless: methods only build or parse frames.

    ``command`` returns the per-cycle frames: the setpoint and whatever elicits this cycle's state reply;
    the bus layer then waits for ``replies_per_cycle()`` replies per motor. ``reply_ids`` gives the
    ``(can_id, can_mask)`` kernel filters that pass this motor's replies.
    """

    name: str

    def enable(self, motor_id: int, mode: str) -> list[Frame]: ...

    def disable(self, motor_id: int) -> list[Frame]: ...

    def set_zero(self, motor_id: int) -> list[Frame]: ...

    def clear_errors(self, motor_id: int) -> list[Frame]: ...

    def command(self, motor_id: int, sp: Setpoint, mode: str) -> list[Frame]: ...

    def enter_damping(self, motor_id: int, kd: float) -> list[Frame]: ...

    def damping(self, motor_id: int, kd: float) -> list[Frame]: ...

    def poll(self, motor_id: int) -> list[Frame]: ...

    def status_requests(self, motor_id: int) -> list[Frame]:
        """Frames that ask for what the state replies do not carry (an ODrive's temperatures), sent every
        hardware_bridge.core.STATUS_POLL_S in every state; their replies are taken, never waited for."""
        ...

    def estop(self, motor_id: int) -> list[Frame]: ...

    def reply_ids(self, motor_id: int) -> list[tuple[int, int]]: ...

    def decode(self, frame: Frame) -> Feedback: ...

    def replies_per_cycle(self) -> int: ...


def check_finite(**values: float) -> None:
    """Raise ``ValueError`` naming the first NaN among ``values`` (infinities are clamped by the codecs)."""
    for name, value in values.items():
        if math.isnan(value):
            raise ValueError(f"{name} is NaN")


def check_mode(mode: str) -> str:
    """Return ``mode`` if it is one of :data:`MODES`, else raise ``ValueError``."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    return mode


def clamp(x: float, lo: float, hi: float) -> float:
    """``x`` limited to ``[lo, hi]`` (``lo <= hi``); NaN must have been rejected before."""
    return lo if x < lo else hi if x > hi else x
