"""The walker records (msgs_py.records) as the typed messages of walker_interfaces, and their CDR: what
the graph publishes on ``/walker/state``, ``/walker/phase``, ``/walker/plan``, ``/walker/energy`` and
``/walker/steps``.

Each record has a message of the same name in ``walker_interfaces/msg`` with its fields in its order,
``stamp_sec`` / ``stamp_nanosec`` as ``builtin_interfaces/Time stamp`` (tests/test_interfaces.py holds the
two to each other). :func:`to_msg` and :func:`from_msg` convert message objects (rclpy's, or the ones
rosbags deserializes from a bag); :func:`to_cdr` and :func:`from_cdr` write and read the serialized bytes
directly, for ``publish(bytes)`` and raw subscriptions on the per-sample chain.

The messages are flat (a Time, then bools, uint8, uint32 and float64), so their CDR is one fixed-size
struct: the 4-byte encapsulation header (CDR, little endian), then each field aligned to its own size,
counted from after the header, with zero padding, and the whole padded to a multiple of 4 bytes.
:class:`TypedWire` builds that struct from the message's field types and checks it against rclpy's
serializer; bytes of another size (another serializer's padding would still have the size) go through
rclpy's deserializer and :func:`from_msg`.

Reading never trusts the message: a NaN or infinite float, a bool byte other than 0 and 1, or an enum field
(:data:`ENUMS`) that is none of its message's constants raises :class:`~msgs_py.records.CodecError` naming
the topic and the field. The one exception is NaN in a record of
:data:`NAN_MEANS_NONE` (a step summary's figure that a step does not have); infinity is refused there too.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import operator
import struct
from typing import TypeVar

from .records import (
    RECORDS,
    CodecError,
    EnergyStatus,
    StepSummary,
    WalkerPhase,
    WalkerPlan,
    WalkerState,
    _Record,
)
from .topics import ENERGY, PHASE, PLAN, STATE, STEPS

__all__ = ["ENUMS", "NAN_MEANS_NONE", "TOPICS", "TYPED", "TypedWire", "enum_values", "from_cdr", "from_msg",
           "message_class", "to_cdr", "to_msg", "type_name"]

#: record -> the name of its walker_interfaces message (the record's own)
TYPED = {cls: cls.__name__ for cls in RECORDS}
#: topic -> the record its typed messages carry
TOPICS = {STATE: WalkerState, PHASE: WalkerPhase, PLAN: WalkerPlan, ENERGY: EnergyStatus, STEPS: StepSummary}
#: (record, field) -> the prefix of the message constants that are its only values (the enums)
ENUMS = {(WalkerPhase, "phase"): "PHASE_", (WalkerPhase, "event"): "EVENT_",
         (WalkerPhase, "contact_event"): "CONTACT_", (WalkerPlan, "mode"): "MODE_"}
#: records, none of them a control input, whose NaN floats are a figure that is not there
NAN_MEANS_NONE = frozenset({StepSummary})
#: ROS field type -> (struct code, alignment)
_CDR = {"boolean": ("?", 1), "uint8": ("B", 1), "uint32": ("I", 4), "int32": ("i", 4), "double": ("d", 8)}
_HEADER = b"\x00\x01\x00\x00"  # CDR, little endian
_STAMP = ("stamp_sec", "stamp_nanosec")

_R = TypeVar("_R", bound=_Record)


def type_name(cls: type[_Record]) -> str:
    """The ROS type name of record class ``cls``'s message, e.g. ``walker_interfaces/msg/WalkerState``."""
    return f"walker_interfaces/msg/{TYPED[cls]}"


def message_class(cls: type[_Record]):
    """The walker_interfaces message class of record class ``cls``."""
    import walker_interfaces.msg

    return getattr(walker_interfaces.msg, TYPED[cls])


def _body_fields(cls: type[_Record]) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if f.name not in _STAMP]


def to_msg(record: _Record):
    """The record as its walker_interfaces message."""
    msg = message_class(type(record))()
    msg.stamp.sec, msg.stamp.nanosec = record.stamp_sec, record.stamp_nanosec
    for f in _body_fields(type(record)):
        setattr(msg, f.name, getattr(record, f.name))
    return msg


@functools.cache
def enum_values(cls: type[_Record]) -> dict[str, frozenset[int]]:
    """Field -> its allowed values (the message's constants of the field's :data:`ENUMS` prefix)."""
    msg_cls = message_class(cls)
    return {field: frozenset(getattr(msg_cls, name) for name in dir(msg_cls) if name.startswith(prefix))
            for (c, field), prefix in ENUMS.items() if c is cls}


def _check_enums(cls: type[_Record], values: dict, topic: str, msg=None) -> None:
    """Each enum field of ``values`` one of its constants: the package's, or, where walker_interfaces is not
    installed (a bag read by rosbags from its own schemas), those of the message object ``msg``."""
    try:
        enums = enum_values(cls)
    except ImportError:
        enums = {field: frozenset(getattr(msg, n) for n in dir(msg) if n.startswith(prefix))
                 for (c, field), prefix in ENUMS.items() if c is cls}
    for field, allowed in enums.items():
        if values[field] not in allowed:
            raise CodecError(topic, field, f"{values[field]} is not one of {sorted(allowed)}")


def from_msg(cls: type[_R], msg, topic: str) -> _R:
    """The record of a walker_interfaces message: an rclpy message object, or the dataclass rosbags
    deserializes it to (its ``__msgtype__``); CodecError for a wrong type or a non-finite float."""
    got = getattr(msg, "__msgtype__", None) or (
        type_name(cls) if type(msg) is message_class(cls) else type(msg).__name__)  # rclpy's: installed
    if got != type_name(cls):
        raise CodecError(topic, None, f"expected {type_name(cls)}, got {got}")
    values = {"stamp_sec": msg.stamp.sec, "stamp_nanosec": msg.stamp.nanosec}
    for f in _body_fields(cls):
        v = getattr(msg, f.name)
        if isinstance(v, float) and not math.isfinite(v):
            _refuse(cls, topic, f.name, v)
        values[f.name] = v
    _check_enums(cls, values, topic, msg)
    return cls(**values)


def _refuse(cls: type[_Record], topic: str, field: str, value: float) -> None:
    """Raise CodecError for a non-finite float, unless it is a NaN that :data:`NAN_MEANS_NONE` allows."""
    if not (math.isnan(value) and cls in NAN_MEANS_NONE):
        raise CodecError(topic, field, f"value is {value}: not a finite number")


class TypedWire:
    """One record class's typed message as a fixed CDR struct (see the module docstring)."""

    def __init__(self, cls: type[_Record]):
        from rclpy.serialization import deserialize_message, serialize_message

        self.cls = cls
        self.msg_cls = message_class(cls)
        types = list(self.msg_cls.get_fields_and_field_types().items())
        if types[0] != ("stamp", "builtin_interfaces/Time"):
            raise TypeError(f"{TYPED[cls]}: the first field must be the stamp")
        fields = ["stamp_sec", "stamp_nanosec"] + [name for name, _ in types[1:]]
        kinds = ["int32", "uint32"] + [t for _, t in types[1:]]
        if fields != [f.name for f in dataclasses.fields(cls)]:
            raise TypeError(f"{TYPED[cls]}: fields differ from the record's")
        fmt, offset, bool_at = "<", 0, []
        for kind in kinds:
            code, align = _CDR[kind]
            pad = -offset % align
            fmt += "x" * pad + code
            if kind == "boolean":
                bool_at.append(len(_HEADER) + offset + pad)  # its byte in the serialized message
            offset += pad + struct.calcsize("<" + code)
        fmt += "x" * (-offset % 4)  # the serialized message ends on a 4-byte boundary (Fast CDR)
        self.struct = struct.Struct(fmt)
        self.names = fields
        self.getter = operator.attrgetter(*fields)
        self.bools = [k for k, kind in enumerate(kinds) if kind == "boolean"]
        self.floats = [k for k, kind in enumerate(kinds) if kind == "double"]
        self.enums = [(fields.index(f), allowed) for f, allowed in enum_values(cls).items()]
        # C-level gathers for the take path's checks (a per-sample cost): the floats of the values, the
        # bool bytes of the message (struct's "?" reads any non-zero byte as True; CDR allows only 0 and 1)
        self._floats_of = _gather(self.floats)
        self.bool_at = bool_at  # the byte of each bool field in the serialized message
        self._bool_bytes = _gather(bool_at)
        self.size = len(_HEADER) + self.struct.size
        # rclpy's serializer is the judge: a probe with every field set must come out of it with this size
        # and these values (it leaves padding bytes unset), and this image must deserialize to the probe
        probe = cls(**{n: _probe_value(kind, k)
                       for k, (n, kind) in enumerate(zip(fields, kinds, strict=True))})
        theirs, image = serialize_message(to_msg(probe)), self.to_cdr(probe)
        ours = self.struct.unpack_from(image, len(_HEADER))
        if (len(theirs) != self.size or self.struct.unpack_from(theirs, len(_HEADER)) != ours
                or deserialize_message(image, self.msg_cls) != to_msg(probe)):
            raise RuntimeError(f"{TYPED[cls]}: the CDR image does not match rclpy's serializer")

    def to_cdr(self, record: _Record) -> bytes:
        return _HEADER + self.struct.pack(*self.getter(record))

    def from_cdr(self, data: bytes, topic: str) -> _Record:
        if len(data) != self.size or not data.startswith(_HEADER):
            from rclpy.serialization import deserialize_message

            try:
                msg = deserialize_message(data, self.msg_cls)
            except Exception as err:  # rclpy raises a bare RuntimeError for bytes it cannot read
                raise CodecError(topic, None, f"not a {TYPED[self.cls]}: {err}") from err
            return from_msg(self.cls, msg, topic)
        values = self.struct.unpack_from(data, len(_HEADER))
        if not math.isfinite(sum(self._floats_of(values))):  # a NaN or inf in any: the sum is not finite
            for k in self.floats:  # (nor is it when finite values overflow: then nothing is refused)
                if not math.isfinite(values[k]):
                    _refuse(self.cls, topic, self.names[k], values[k])
        for k, allowed in self.enums:
            if values[k] not in allowed:
                raise CodecError(topic, self.names[k], f"{values[k]} is not one of {sorted(allowed)}")
        if self.bools and max(self._bool_bytes(data)) > 1:
            k, byte = next((k, b) for k, b in zip(self.bools, self._bool_bytes(data), strict=True) if b > 1)
            raise CodecError(topic, self.names[k], f"boolean byte must be 0 or 1, got {byte}")
        return self.cls(*values)


def _gather(indices: list[int]):
    """A function of a list that returns the items at ``indices`` as a tuple (operator.itemgetter, which
    returns a bare item for one index)."""
    if len(indices) == 1:
        k = indices[0]
        return lambda values: (values[k],)
    return operator.itemgetter(*indices) if indices else (lambda values: ())


def _probe_value(kind: str, k: int):
    return {"boolean": k % 2 == 1, "uint8": k % 5, "uint32": 1000 + k, "int32": 7 + k}.get(kind, 0.5 + k)


@functools.cache
def typed_wire(cls: type[_Record]) -> TypedWire:
    """The (cached) :class:`TypedWire` of a record class."""
    return TypedWire(cls)


def to_cdr(record: _Record) -> bytes:
    """The record as the serialized bytes of its walker_interfaces message."""
    return typed_wire(type(record)).to_cdr(record)


def from_cdr(cls: type[_R], data: bytes, topic: str) -> _R:
    """:func:`from_msg` for a raw (serialized) message; the same checks, the same CodecError."""
    return typed_wire(cls).from_cdr(data, topic)
