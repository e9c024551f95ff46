"""``/joint_states`` and ``/joint_commands``: sensor_msgs/JointState by joint name (DESIGN §2, §4).

Joint names are the public contract. Commands carry, in ``header.stamp``, the stamp of the sensor sample
they answer, so the bridge measures sensor->command latency every tick. :func:`decode_joint_state` and
:func:`decode_joint_command` reject malformed input with :class:`~msgs_py.records.CodecError` naming the
topic and the joint: unknown joint names, length mismatches, NaN/inf -- except that in a command a NaN
marks a joint that column does not command (one message can carry hip efforts beside leg positions, as
ros2_control reads a NaN command).
"""

from __future__ import annotations

import functools
import math
import struct
from dataclasses import dataclass, field

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from .records import CodecError, stamp_ns
from .topics import JOINT_COMMANDS, JOINT_STATES

__all__ = [
    "ACTUATED_JOINTS", "BOOM_JOINTS", "JOINT_NAMES", "SPRING_JOINTS", "JointCommand", "JointSample",
    "decode_joint_command", "decode_joint_state", "encode_joint_command", "encode_joint_state",
    "header_from_cdr", "joint_command_cdr", "joint_command_from_cdr", "joint_sample_cdr", "joint_state_cdr",
    "joint_state_from_cdr", "stamp_from_cdr",
]

ACTUATED_JOINTS = ("left_hip", "left_leg", "right_hip", "right_leg")
SPRING_JOINTS = ("left_spring", "right_spring")
BOOM_JOINTS = ("boom_x", "boom_z", "boom_pitch")
JOINT_NAMES = ACTUATED_JOINTS + SPRING_JOINTS + BOOM_JOINTS


@dataclass(frozen=True)
class JointSample:
    """One ``/joint_states`` sample: name -> position (m or rad) and velocity; effort where measured."""

    stamp_sec: int
    stamp_nanosec: int
    position: dict[str, float]
    velocity: dict[str, float]
    effort: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class JointCommand:
    """One ``/joint_commands`` message: per actuated joint a position, velocity and/or effort target
    (a missing entry means "not commanded"), stamped with the sample it answers. ``source`` (in
    ``header.frame_id``) names the node that sent it: the sim bridge's lockstep waits for each source."""

    stamp_sec: int
    stamp_nanosec: int
    position: dict[str, float] = field(default_factory=dict)
    velocity: dict[str, float] = field(default_factory=dict)
    effort: dict[str, float] = field(default_factory=dict)
    source: str = ""

    @property
    def stamp_ns(self) -> int:
        return stamp_ns(self.stamp_sec, self.stamp_nanosec)


def _stamp(sec: int, nanosec: int) -> Time:
    return Time(sec=int(sec), nanosec=int(nanosec))


def encode_joint_state(sample: JointSample) -> JointState:
    msg = JointState()
    msg.header.stamp = _stamp(sample.stamp_sec, sample.stamp_nanosec)
    names = list(sample.position)
    msg.name = names
    msg.position = [float(sample.position[n]) for n in names]
    msg.velocity = [float(sample.velocity.get(n, 0.0)) for n in names]
    msg.effort = [float(sample.effort[n]) for n in names] if sample.effort else []
    return msg


def _columns(names: list[str], columns: tuple, topic: str, allowed: tuple[str, ...],
             nan_is_absent: bool = False) -> dict[str, dict[str, float]]:
    """``{"position": {...}, "velocity": {...}, "effort": {...}}`` of a JointState's names and columns,
    checked: every name allowed and named once, every column empty or one value per name, every value
    finite (or, with ``nan_is_absent``, NaN for "not commanded", left out)."""
    _check_names(tuple(names), topic, allowed)
    out = {}
    for col, values in zip(("position", "velocity", "effort"), columns, strict=True):
        if values and len(values) != len(names):
            raise CodecError(topic, col, f"{len(values)} values for {len(names)} joints")
        if not all(map(math.isfinite, values)):
            for n, v in zip(names, values, strict=False):
                if not math.isfinite(v) and not (nan_is_absent and math.isnan(v)):
                    raise CodecError(topic, n, f"{col} is {v}: not a finite number")
            out[col] = {n: float(v) for n, v in zip(names, values, strict=False) if not math.isnan(v)}
        else:
            out[col] = dict(zip(names, map(float, values), strict=False))
    return out


@functools.lru_cache(maxsize=256)
def _check_names(names: tuple[str, ...], topic: str, allowed: tuple[str, ...]) -> None:
    """CodecError for a joint named twice or not in ``allowed`` (cached: a stream names the same joints)."""
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise CodecError(topic, dup, "joint named twice")
    for n in names:
        if n not in allowed:
            raise CodecError(topic, n, f"unknown joint (expected one of {', '.join(allowed)})")


def _msg_columns(msg: JointState) -> tuple:
    return msg.position, msg.velocity, msg.effort


def decode_joint_state(msg: JointState, topic: str = JOINT_STATES) -> JointSample:
    return _joint_sample(msg.header.stamp.sec, msg.header.stamp.nanosec, list(msg.name), _msg_columns(msg),
                         topic)


def _joint_sample(sec: int, nanosec: int, names: list[str], columns: tuple, topic: str) -> JointSample:
    cols = _columns(names, columns, topic, JOINT_NAMES)
    if not cols["position"] and names:
        raise CodecError(topic, "position", "joint states without positions")
    return JointSample(sec, nanosec, cols["position"], cols["velocity"], cols["effort"])


def _command_columns(cmd: JointCommand) -> tuple[tuple[str, ...], tuple[list[float], ...]]:
    """A command's joint names and its (position, velocity, effort) columns, each empty or one value per
    name. JointState has no per-entry "absent" marker: a column is given for every named joint or left
    empty, and NaN marks a joint the column does not command (as ros2_control reads a NaN command).
    ValueError for a commanded value that is not finite."""
    names = tuple(dict.fromkeys([*cmd.position, *cmd.velocity, *cmd.effort]))
    columns = []
    for col in ("position", "velocity", "effort"):
        values = getattr(cmd, col)
        if values and not all(map(math.isfinite, values.values())):
            bad = [n for n, v in values.items() if not math.isfinite(v)]
            raise ValueError(f"joint command: {col} of {', '.join(bad)} is not a finite number")
        columns.append([float(values.get(n, math.nan)) for n in names] if values else [])
    return names, tuple(columns)


def encode_joint_command(cmd: JointCommand) -> JointState:
    names, (position, velocity, effort) = _command_columns(cmd)
    msg = JointState()
    msg.header.stamp = _stamp(cmd.stamp_sec, cmd.stamp_nanosec)
    msg.header.frame_id = cmd.source
    msg.name = list(names)
    msg.position, msg.velocity, msg.effort = position, velocity, effort
    return msg


def decode_joint_command(msg: JointState, topic: str = JOINT_COMMANDS) -> JointCommand:
    cols = _columns(list(msg.name), _msg_columns(msg), topic, ACTUATED_JOINTS, nan_is_absent=True)
    return JointCommand(msg.header.stamp.sec, msg.header.stamp.nanosec, cols["position"], cols["velocity"],
                        cols["effort"], msg.header.frame_id)


# -- the serialized (CDR) form, for publish(bytes) and raw subscriptions --------------------------------
# sensor_msgs/JointState in CDR, little endian, after the 4-byte encapsulation header (alignment counts
# from there): header.stamp (int32 sec, uint32 nanosec), header.frame_id (uint32 length with the NUL,
# the bytes, NUL), name (uint32 count, then each string as frame_id, 4-aligned), then position, velocity
# and effort, each a uint32 count and, if not empty, the float64 values 8-aligned. Padding is zero.
_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


def _pad(n: int, k: int) -> bytes:
    return bytes(-n % k)


@functools.lru_cache(maxsize=64)
def _names_cdr(frame_id: str, names: tuple[str, ...]) -> bytes:
    """frame_id and the names, as serialized from offset 8 (after the stamp): the same in every message
    of one source commanding one set of joints, so written once."""
    out = bytearray()

    def string(text: str) -> None:
        raw = text.encode().split(b"\0", 1)[0] + b"\0"  # a NUL ends the string, as rclpy writes it
        out.extend(_pad(8 + len(out), 4) + _U32.pack(len(raw)) + raw)

    string(frame_id)
    out += _pad(8 + len(out), 4) + _U32.pack(len(names))
    for name in names:
        string(name)
    return bytes(out)


class _Layout:
    """The CDR layout of the JointStates of one stream: a frame_id, joint names and column lengths fix
    every byte but the stamp and the values, so one ``struct.Struct`` writes (and reads) the whole message
    after the encapsulation header -- stamp, the names block (:func:`_names_cdr`), each column's count and
    values with their padding -- in one call."""

    def __init__(self, frame_id: str, names: tuple[str, ...], lengths: tuple[int, int, int]):
        self.frame_id, self.names, self.lengths = frame_id, names, lengths
        self.block = _names_cdr(frame_id, names)
        fmt, off = [f"<iI{len(self.block)}s"], 8 + len(self.block)
        for n in lengths:
            fmt.append(f"{-off % 4}xI")
            off += -off % 4 + 4
            if n:
                fmt.append(f"{-off % 8}x{n}d")
                off += -off % 8 + 8 * n
        self.struct = struct.Struct("".join(fmt))

    def pack(self, sec: int, nanosec: int, columns: tuple) -> bytes:
        args: list = [sec, nanosec, self.block]
        for values in columns:
            args.append(len(values))
            args.extend(values)
        return _ENCAPSULATION + self.struct.pack(*args)

    def unpack(self, data: bytes) -> tuple | None:
        """The three columns of ``data`` if it has this layout (its names block and counts), else None."""
        if not data.startswith(self.block, 12):
            return None
        fields = self.struct.unpack_from(data, 4)
        columns, k = [], 3
        for n in self.lengths:
            if fields[k] != n:
                return None
            columns.append(fields[k + 1:k + 1 + n])
            k += 1 + n
        return tuple(columns)


@functools.lru_cache(maxsize=64)
def _layout(frame_id: str, names: tuple[str, ...], lengths: tuple[int, int, int]) -> _Layout:
    return _Layout(frame_id, names, lengths)


_read_layouts: dict[int, list[_Layout]] = {}  # message length -> the layouts read at that length
_READ_LAYOUTS_MAX = 64


def joint_state_cdr(sec: int, nanosec: int, frame_id: str, names: tuple[str, ...], columns: tuple) -> bytes:
    """The CDR bytes of a JointState: ``columns`` is (position, velocity, effort), each empty or one
    float per name. rclpy's ``deserialize_message`` reads them back (tests/test_msgs_codecs.py)."""
    return _layout(frame_id, names, (len(columns[0]), len(columns[1]), len(columns[2]))).pack(sec, nanosec,
                                                                                               columns)


def joint_sample_cdr(sample: JointSample) -> bytes:
    """:func:`encode_joint_state`'s message, serialized (the bridges publish their samples raw)."""
    names = tuple(sample.position)
    velocity = sample.velocity
    columns = (list(sample.position.values()), [velocity.get(n, 0.0) for n in names],
               [sample.effort[n] for n in names] if sample.effort else ())
    return joint_state_cdr(sample.stamp_sec, sample.stamp_nanosec, "", names, columns)


def joint_command_cdr(cmd: JointCommand) -> bytes:
    """:func:`encode_joint_command`'s message, serialized: the same checks, the same bytes to a reader."""
    names, columns = _command_columns(cmd)
    return joint_state_cdr(cmd.stamp_sec, cmd.stamp_nanosec, cmd.source, names, columns)


def _string_at(data: bytes, off: int) -> tuple[str, int]:
    """The CDR string at ``off`` (4-aligned from there, counted after the encapsulation header) and the
    offset after it; ValueError (also UnicodeDecodeError), IndexError or struct.error if there is none."""
    off += -(off - 4) % 4
    (n,) = _U32.unpack_from(data, off)
    if n == 0 or data[off + 3 + n] != 0:
        raise ValueError("string without its NUL")
    return data[off + 4:off + 3 + n].decode(), off + 4 + n


def stamp_from_cdr(data: bytes) -> tuple[int, int]:
    """``(sec, nanosec)`` of the builtin_interfaces/Time a little-endian CDR message starts with (a
    std_msgs/Header's stamp: JointState, Odometry; rosgraph_msgs/Clock; a walker_interfaces record's
    stamp); ValueError or struct.error for
    bytes that are not one."""
    if data[:2] != _ENCAPSULATION[:2]:
        raise ValueError("not little-endian CDR")
    return _STAMP.unpack_from(data, 4)


def header_from_cdr(data: bytes) -> tuple[int, int, str]:
    """``(sec, nanosec, frame_id)`` of the std_msgs/Header a little-endian CDR message starts with; the
    errors of :func:`stamp_from_cdr` and :func:`_string_at`."""
    sec, nanosec = stamp_from_cdr(data)
    return sec, nanosec, _string_at(data, 12)[0]


def _read_cdr(data: bytes) -> tuple[int, int, str, list[str], tuple]:
    """(sec, nanosec, frame_id, names, columns) of a little-endian JointState; ValueError (also
    UnicodeDecodeError), IndexError or struct.error for bytes that are not one. A stream's messages share
    their layout (:class:`_Layout`): once one has been read field by field, the next of the same length,
    names block and counts is read in one unpack."""
    sec, nanosec = stamp_from_cdr(data)
    for layout in _read_layouts.get(len(data), ()):
        columns = layout.unpack(data)
        if columns is not None:
            return sec, nanosec, layout.frame_id, list(layout.names), columns
    frame_id, names, columns = _read_fields(data)
    layout = _layout(frame_id, tuple(names), (len(columns[0]), len(columns[1]), len(columns[2])))
    if layout.unpack(data) is not None:  # this message has the layout's bytes (zero padding, no inner NUL)
        if sum(map(len, _read_layouts.values())) >= _READ_LAYOUTS_MAX:
            _read_layouts.clear()
        _read_layouts.setdefault(len(data), []).append(layout)
    return sec, nanosec, frame_id, names, columns


def _read_fields(data: bytes) -> tuple[str, list[str], tuple]:
    """:func:`_read_cdr` field by field."""
    frame_id, off = _string_at(data, 12)
    off += -(off - 4) % 4
    (count,) = _U32.unpack_from(data, off)
    off += 4
    if count > len(data):
        raise ValueError("name count past the message's end")
    names = []
    for _ in range(count):
        name, off = _string_at(data, off)
        names.append(name)
    columns = []
    for _ in range(3):
        off += -(off - 4) % 4
        (n,) = _U32.unpack_from(data, off)
        off += 4
        if n:
            off += -(off - 4) % 8
            columns.append(struct.unpack_from(f"<{n}d", data, off))
            off += 8 * n
        else:
            columns.append(())
    return frame_id, names, tuple(columns)


def _deserialized(data: bytes, topic: str) -> JointState:
    """rclpy's reading of bytes :func:`_read_cdr` does not take (another byte order, a malformed message);
    CodecError naming ``topic`` and what rclpy could not read."""
    from rclpy.serialization import deserialize_message

    try:
        return deserialize_message(data, JointState)
    except Exception as err:  # rclpy raises a bare RuntimeError for bytes it cannot read
        raise CodecError(topic, None, f"not a JointState: {err}") from err


def joint_state_from_cdr(data: bytes, topic: str = JOINT_STATES) -> JointSample:
    """:func:`decode_joint_state` of a raw (serialized) message: the same checks, the same CodecError.
    Bytes this reader does not take (another byte order, a malformed message) go through rclpy's
    deserializer, which names what it cannot read."""
    try:
        sec, nanosec, _, names, columns = _read_cdr(data)
    except (ValueError, IndexError, struct.error):
        return decode_joint_state(_deserialized(data, topic), topic)
    return _joint_sample(sec, nanosec, names, columns, topic)


def joint_command_from_cdr(data: bytes, topic: str = JOINT_COMMANDS) -> JointCommand:
    """:func:`decode_joint_command` of a raw message: the same checks, the same CodecError (through rclpy's
    deserializer for bytes this reader does not take, as :func:`joint_state_from_cdr`)."""
    try:
        sec, nanosec, frame_id, names, columns = _read_cdr(data)
    except (ValueError, IndexError, struct.error):
        return decode_joint_command(_deserialized(data, topic), topic)
    cols = _columns(names, columns, topic, ACTUATED_JOINTS, nan_is_absent=True)
    return JointCommand(sec, nanosec, cols["position"], cols["velocity"], cols["effort"], frame_id)
