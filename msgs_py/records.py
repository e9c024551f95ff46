"""The walker's own topic payloads as typed records, and their self-describing wire form.

Each record is a frozen dataclass of scalar fields (floats, ints, bools). On the wire it is a
``std_msgs/Float64MultiArray`` whose layout carries the labels, so ``ros2 topic echo``, bag tools and
Foxglove show named fields without a generated interface package:

    layout.dim[0]   label "walker_state/2"  size N  stride N     <- schema name / version, field count
    layout.dim[1:]  label "<field>"         size 1  stride 1     <- one per field, in order
    data            N float64 values, in the same order

Every record starts with ``stamp_sec`` and ``stamp_nanosec``: the stamp of the sensor sample it was
computed from, so a consumer can tell how old it is and a bridge can measure sensor->command latency.
Both are exact in float64.

The per-sample chain does not build those message objects: :func:`to_cdr` and :func:`from_cdr` write and
read the serialized (CDR) bytes directly, for ``publish(bytes)`` and raw subscriptions. A schema's layout
serializes to the same bytes in every message, so :class:`Wire` writes them once (checked against
rclpy's deserializer) and a message is that prefix plus its N float64 values; a message whose prefix
differs (another serializer's padding, a wrong layout) goes through rclpy's deserializer and
:func:`decode`, which names the fault. Measured (``bench/bench_msgs_codec.py``), this takes a 22-field
state from about 43 to 1.5 µs to publish and from 60 to 4.5 µs to read.

A schema's version goes up when its fields change; fields are only ever appended, so :func:`decode`
with ``older=True`` still reads a bag of an earlier version (``OLDER``; the new fields take defaults).

:func:`decode` never trusts the message: a wrong schema, a missing, extra or mislabelled field, a short
payload or a NaN/inf value raises :class:`CodecError` naming the topic and the field.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import operator
import struct
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from std_msgs.msg import Float64MultiArray, MultiArrayDimension

__all__ = [
    "CodecError",
    "EnergyStatus",
    "WalkerPhase",
    "WalkerPlan",
    "WalkerState",
    "decode",
    "encode",
    "from_cdr",
    "stamp_ns",
    "to_cdr",
]


def stamp_ns(sec: int, nanosec: int) -> int:
    """A ``(sec, nanosec)`` stamp (a record's, or a message header's) as integer nanoseconds: exact, so it
    keys a sample across topics."""
    return int(sec) * 1_000_000_000 + int(nanosec)


class CodecError(ValueError):
    """A message that does not match its topic's contract. ``topic`` and ``field`` name the culprit."""

    def __init__(self, topic: str, field: str | None, reason: str):
        self.topic, self.field, self.reason = topic, field, reason
        where = f"{topic}: field {field!r}" if field else topic
        super().__init__(f"{where}: {reason}")


@dataclass(frozen=True)
class _Record:
    """Base of the walker records: a schema name and a stamp."""

    SCHEMA: ClassVar[str] = ""
    #: older schemas whose fields are the first N of this one: ``decode(..., older=True)`` reads them,
    #: the fields they lack taking their defaults (bags recorded before a field was added)
    OLDER: ClassVar[dict[str, int]] = {}
    stamp_sec: int = 0
    stamp_nanosec: int = 0

    @property
    def stamp_s(self) -> float:
        return self.stamp_sec + 1e-9 * self.stamp_nanosec

    @property
    def stamp_ns(self) -> int:
        return stamp_ns(self.stamp_sec, self.stamp_nanosec)


@dataclass(frozen=True)
class WalkerState(_Record):
    """``/walker/state``: the seed-1 model state, relative to the stance foot (state_estimator)."""

    SCHEMA: ClassVar[str] = "walker_state/2"
    #: walker_state/1 (to 2026-12) is this record without the ground reaction forces
    OLDER: ClassVar[dict[str, int]] = {"walker_state/1": 17}
    stance_left: bool = True
    x_p_m: float = 0.0
    z_p_m: float = 0.0
    dx_p_mps: float = 0.0
    dz_p_mps: float = 0.0
    x_a_m: float = 0.0
    z_a_m: float = 0.0
    dx_a_mps: float = 0.0
    dz_a_mps: float = 0.0
    stance_foot_x_m: float = 0.0
    rear_foot_x_m: float = 0.0
    stance_spring_m: float = 0.0
    rear_spring_m: float = 0.0
    contact_left: bool = False
    contact_right: bool = False
    # the floor's force on the stance and on the other foot, world (x forward, z up), N: gait.contact
    # from the spring and the hip torque; 0 for a foot the estimator counts in the air
    grf_stance_x_n: float = 0.0
    grf_stance_z_n: float = 0.0
    grf_rear_x_n: float = 0.0
    grf_rear_z_n: float = 0.0
    hip_z_m: float = 0.0  # hip height over the floor (the boom's boom_z), m

    @property
    def double_support(self) -> bool:
        return self.contact_left and self.contact_right


@dataclass(frozen=True)
class WalkerPhase(_Record):
    """``/walker/phase``: gait phase (gait.phase.Phase) and the event that entered it (phase_detector)."""

    SCHEMA: ClassVar[str] = "walker_phase/2"
    #: walker_phase/1 (to 2026-12) is this record without the contact event
    OLDER: ClassVar[dict[str, int]] = {"walker_phase/1": 6}
    phase: int = 0
    event: int = 0
    step_index: int = 0
    time_in_phase_s: float = 0.0
    contact_event: int = 0  # gait.contact.ContactKind: 0 none, 1 slip, 2 early lift-off, 3 fall
    contact_event_left: bool = False  # the leg it names: True left, False right (with contact_event != 0)


@dataclass(frozen=True)
class WalkerPlan(_Record):
    """``/walker/plan``: one step's constraint (10) per swing phase and the kick target (energy_planner).

    ``c<k>_<row><col>`` is ``C_a`` of swing phase k (1 = I, 2 = II, 3 = III), ``b<k>_<x|z>`` its ``B_a``.
    ``mode`` (gait.planner.GaitMode): 0 walk, 1 the last step of a stop, 2 standing, 3 the first step
    from standing; ``liftoff_lean_rad``: lift-off at minus this lean (0: the phase detector's own rule);
    ``stride_m``: the step length planned; on stairs ``rise_m`` (the landing point's height over the
    stance foot) and the stance leg's forced displacement at the plan and from midstance on,
    ``stance_lf_start_m`` / ``stance_lf_end_m`` (2: these six added).
    """

    SCHEMA: ClassVar[str] = "walker_plan/2"
    OLDER: ClassVar[dict[str, int]] = {"walker_plan/1": 26}
    step_index: int = 0
    stance_left: bool = True
    target_speed_mps: float = 0.0
    target_energy_j: float = 0.0
    support_length_m: float = 0.0
    theta_iii_rad: float = 0.0
    c1_xx: float = 1.0
    c1_xz: float = 0.0
    c1_zx: float = 0.0
    c1_zz: float = 1.0
    b1_x: float = 0.0
    b1_z: float = 0.0
    c2_xx: float = 1.0
    c2_xz: float = 0.0
    c2_zx: float = 0.0
    c2_zz: float = 1.0
    b2_x: float = 0.0
    b2_z: float = 0.0
    c3_xx: float = 1.0
    c3_xz: float = 0.0
    c3_zx: float = 0.0
    c3_zz: float = 1.0
    b3_x: float = 0.0
    b3_z: float = 0.0
    mode: int = 0
    liftoff_lean_rad: float = 0.0
    stride_m: float = 0.0
    rise_m: float = 0.0
    stance_lf_start_m: float = 0.0
    stance_lf_end_m: float = 0.0

    def constraint(self, swing_phase: int) -> tuple[tuple[tuple[float, float], tuple[float, float]],
                                                      tuple[float, float]]:
        """``(C_a, B_a)`` of swing phase 1, 2 or 3 as nested tuples."""
        if swing_phase not in (1, 2, 3):
            raise ValueError(f"swing phase must be 1, 2 or 3, got {swing_phase}")
        g = lambda name: getattr(self, f"{name[0]}{swing_phase}_{name[1:]}")  # noqa: E731
        return ((g("cxx"), g("cxz")), (g("czx"), g("czz"))), (g("bx"), g("bz"))


@dataclass(frozen=True)
class EnergyStatus(_Record):
    """``/walker/energy``: the energies of (14) and the kick of (15) (kick_controller)."""

    SCHEMA: ClassVar[str] = "walker_energy/1"
    step_index: int = 0
    energy_j: float = 0.0
    target_energy_j: float = 0.0
    energy_error_j: float = 0.0
    kick_rate_mps: float = 0.0
    kick_displacement_m: float = 0.0


_R = TypeVar("_R", bound=_Record)


def _fields(cls: type[_Record]) -> list[dataclasses.Field]:
    return list(dataclasses.fields(cls))


def encode(record: _Record) -> Float64MultiArray:
    """The record as a labelled Float64MultiArray."""
    fields = _fields(type(record))
    msg = Float64MultiArray()
    n = len(fields)
    msg.layout.dim = [MultiArrayDimension(label=record.SCHEMA, size=n, stride=n)] + [
        MultiArrayDimension(label=f.name, size=1, stride=1) for f in fields]
    msg.data = [float(getattr(record, f.name)) for f in fields]
    return msg


def _convert(f: dataclasses.Field, value: float, topic: str) -> Any:
    if not math.isfinite(value):
        raise CodecError(topic, f.name, f"value is {value}: not a finite number")
    kind = type(f.default)
    if kind is bool:
        if value not in (0.0, 1.0):
            raise CodecError(topic, f.name, f"boolean must be 0 or 1, got {value}")
        return bool(value)
    if kind is int:
        if value != int(value):
            raise CodecError(topic, f.name, f"integer field holds {value}")
        return int(value)
    return value


def decode(cls: type[_R], msg: Float64MultiArray, topic: str, *, older: bool = False) -> _R:
    """Check ``msg`` against ``cls``'s contract and build the record; raise CodecError otherwise.

    ``older=True`` (for reading bags) also accepts a schema of ``cls.OLDER``: its fields are checked the
    same way and the ones it does not have take their defaults. The nodes never pass it: a live graph
    speaks one schema."""
    fields = _fields(cls)
    dims = list(msg.layout.dim)
    label = dims[0].label if dims else None
    if older and label in cls.OLDER:
        fields = fields[:cls.OLDER[label]]
    elif label != cls.SCHEMA:
        raise CodecError(topic, None, f"expected schema {cls.SCHEMA!r}, got {label or 'no layout'!r}")
    labels = [d.label for d in dims[1:]]
    for k, f in enumerate(fields):
        if k >= len(labels):
            raise CodecError(topic, f.name, "missing from the layout")
        if labels[k] != f.name:
            raise CodecError(topic, f.name, f"layout has {labels[k]!r} in its place")
    if len(labels) > len(fields):
        raise CodecError(topic, labels[len(fields)], f"not a field of {label}")
    data = msg.data
    if len(data) != len(fields):
        missing = fields[len(data)].name if len(data) < len(fields) else None
        raise CodecError(topic, missing, f"payload has {len(data)} values, the schema {len(fields)}")
    return cls(**{f.name: _convert(f, float(v), topic) for f, v in zip(fields, data, strict=True)})


def _cdr_prefix(dims: list[tuple[str, int, int]], n: int) -> bytes:
    """The serialized Float64MultiArray up to its data: encapsulation (CDR, little endian), the layout
    (``dims``: label, size, stride; data_offset 0) and the data's length ``n``, padded for float64.
    Padding is zero, so every process writes the same bytes (rclpy's serializer leaves it unset)."""
    out = bytearray(struct.pack("<I", len(dims)))  # alignment counts from after the 4-byte header

    def align(k: int) -> None:
        out.extend(bytes(-len(out) % k))

    for label, size, stride in dims:
        text = label.encode() + b"\0"
        align(4)
        out += struct.pack("<I", len(text)) + text
        align(4)
        out += struct.pack("<II", size, stride)
    align(4)
    out += struct.pack("<II", 0, n)
    align(8)
    return b"\x00\x01\x00\x00" + bytes(out)


class Wire:
    """One record class's serialized form: the CDR bytes of its layout (the same in every message) and
    the struct of its N float64 values that follow them."""

    def __init__(self, cls: type[_Record]):
        from rclpy.serialization import deserialize_message

        self.cls = cls
        self.names = names = [f.name for f in _fields(cls)]
        self.values = struct.Struct(f"<{len(names)}d")
        self.getter = operator.attrgetter(*names)
        template = encode(cls())
        self.prefix = _cdr_prefix([(d.label, d.size, d.stride) for d in template.layout.dim], len(names))
        self.size = len(self.prefix) + self.values.size
        probe = [float(k + 1) for k in range(len(names))]
        back = deserialize_message(self.prefix + self.values.pack(*probe), Float64MultiArray)
        template.data = probe
        if back != template:  # pragma: no cover - rclpy's deserializer is the judge of the image
            raise RuntimeError(f"{cls.SCHEMA}: the CDR image does not deserialize to its message")
        kinds = [type(f.default) for f in _fields(cls)]
        self.exact = [(k, n, kind) for k, (n, kind) in enumerate(zip(names, kinds, strict=True))
                      if kind in (bool, int)]

    def to_cdr(self, record: _Record) -> bytes:
        return self.prefix + self.values.pack(*self.getter(record))

    def from_cdr(self, data: bytes, topic: str) -> _Record:
        if len(data) != self.size or not data.startswith(self.prefix):
            from rclpy.serialization import deserialize_message

            try:
                msg = deserialize_message(data, Float64MultiArray)
            except Exception as err:  # rclpy raises a bare RuntimeError for bytes it cannot read
                raise CodecError(topic, None, f"not a Float64MultiArray: {err}") from err
            return decode(self.cls, msg, topic)
        values = list(self.values.unpack_from(data, len(self.prefix)))
        if not all(map(math.isfinite, values)):
            k = next(k for k, v in enumerate(values) if not math.isfinite(v))
            raise CodecError(topic, self.names[k], f"value is {values[k]}: not a finite number")
        for k, name, kind in self.exact:
            v = values[k]
            if kind is bool:
                if v not in (0.0, 1.0):
                    raise CodecError(topic, name, f"boolean must be 0 or 1, got {v}")
                values[k] = v == 1.0
            else:
                if v != int(v):
                    raise CodecError(topic, name, f"integer field holds {v}")
                values[k] = int(v)
        return self.cls(*values)


@functools.cache
def wire(cls: type[_Record]) -> Wire:
    """The (cached) :class:`Wire` of a record class."""
    return Wire(cls)


def to_cdr(record: _Record) -> bytes:
    """The record as the serialized bytes of its labelled Float64MultiArray (:func:`encode`)."""
    return wire(type(record)).to_cdr(record)


def from_cdr(cls: type[_R], data: bytes, topic: str) -> _R:
    """:func:`decode` for a raw (serialized) message; the same checks, the same CodecError."""
    return wire(cls).from_cdr(data, topic)
