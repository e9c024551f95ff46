"""The labelled ``std_msgs/Float64MultiArray`` records of the graph before the typed messages
(msgs_py.typed): what bags recorded before 2026-12-20 hold on ``/walker/state``, ``/walker/phase``,
``/walker/plan`` and ``/walker/energy``. The report still reads them (trials.report); nothing publishes them.

A labelled record carries its field labels in its layout:

    layout.dim[0]   label "walker_state/2"  size N  stride N     <- schema name / version, field count
    layout.dim[1:]  label "<field>"         size 1  stride 1     <- one per field, in order
    data            N float64 values, in the same order

A schema's version went up when its fields changed; fields were only ever appended, so :func:`decode`
with ``older=True`` reads every version (:data:`OLDER`; the fields a version lacks take their defaults).
:func:`to_cdr` and :func:`from_cdr` write and read the serialized bytes directly (:class:`Wire`: the
layout's bytes are the same in every message), for ``bench/bench_msgs_codec.py``'s comparison with the
typed messages and for tests that write an old bag.

:func:`decode` never trusts the message: a wrong schema, a missing, extra or mislabelled field, a short
payload or a NaN/inf value raises :class:`~msgs_py.records.CodecError` naming the topic and the field.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import operator
import struct
from typing import Any, TypeVar

from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from .records import CodecError, EnergyStatus, WalkerPhase, WalkerPlan, WalkerState, _Record

__all__ = ["OLDER", "SCHEMA", "TYPE", "decode", "encode", "from_cdr", "to_cdr"]

TYPE = "std_msgs/msg/Float64MultiArray"
#: record -> the schema label of its last labelled version
SCHEMA = {WalkerState: "walker_state/2", WalkerPhase: "walker_phase/2", WalkerPlan: "walker_plan/2",
          EnergyStatus: "walker_energy/1"}
#: record -> {older schema: its field count}: the first N fields of the last version
OLDER = {WalkerState: {"walker_state/1": 17},  # without the ground reaction forces
         WalkerPhase: {"walker_phase/1": 6},  # without the contact event
         WalkerPlan: {"walker_plan/1": 26},  # without the mode, lift-off lean, stride and stairs fields
         EnergyStatus: {}}

_R = TypeVar("_R", bound=_Record)


def _fields(cls: type[_Record]) -> list[dataclasses.Field]:
    return list(dataclasses.fields(cls))


def encode(record: _Record) -> Float64MultiArray:
    """The record as a labelled Float64MultiArray."""
    fields = _fields(type(record))
    msg = Float64MultiArray()
    n = len(fields)
    msg.layout.dim = [MultiArrayDimension(label=SCHEMA[type(record)], size=n, stride=n)] + [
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

    ``older=True`` also accepts a schema of :data:`OLDER`: its fields are checked the same way and the
    ones it does not have take their defaults."""
    fields = _fields(cls)
    dims = list(msg.layout.dim)
    label = dims[0].label if dims else None
    if older and label in OLDER[cls]:
        fields = fields[:OLDER[cls][label]]
    elif label != SCHEMA[cls]:
        raise CodecError(topic, None, f"expected schema {SCHEMA[cls]!r}, got {label or 'no layout'!r}")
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
            raise RuntimeError(f"{SCHEMA[cls]}: the CDR image does not deserialize to its message")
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
