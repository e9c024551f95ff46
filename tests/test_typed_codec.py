"""msgs_py.typed: records <-> walker_interfaces messages, and the fixed CDR image of each, held to rclpy's
serializer (property-based: any record round-trips, both ways)."""

from __future__ import annotations

import dataclasses
import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from msgs_py.records import CodecError
from msgs_py.typed import TYPED, from_msg, from_typed_cdr, message_class, to_msg, to_typed_cdr, typed_wire

#: the ROS type of each record field -> a strategy of its values
_VALUES = {"uint8": st.integers(0, 255), "uint32": st.integers(0, 2**32 - 1), "boolean": st.booleans(),
           "double": st.floats(allow_nan=False, allow_infinity=False, width=64)}


def records_of(cls):
    types = dict(message_class(cls).get_fields_and_field_types())
    fields = {f.name: _VALUES[types[f.name]] for f in dataclasses.fields(cls) if f.name in types}
    return st.builds(cls, stamp_sec=st.integers(0, 2**31 - 1), stamp_nanosec=st.integers(0, 999_999_999),
                     **fields)


any_record = st.sampled_from(list(TYPED)).flatmap(records_of)
#: the records with a bool field (EnergyStatus has none)
WITH_BOOLS = [cls for cls in TYPED if any(type(f.default) is bool for f in dataclasses.fields(cls))]
with_a_bool = st.sampled_from(WITH_BOOLS).flatmap(records_of)


@given(any_record)
def test_a_record_round_trips_as_a_message_and_as_cdr(record):
    cls = type(record)
    msg = to_msg(record)
    assert from_msg(cls, msg, "/t") == record
    image = to_typed_cdr(record)
    assert deserialize_message(image, message_class(cls)) == msg  # rclpy reads our bytes
    theirs = serialize_message(msg)
    assert len(theirs) == len(image) and from_typed_cdr(cls, theirs, "/t") == record  # and we read its


@given(any_record, st.data())
def test_a_non_finite_float_is_refused_by_name(record, data):
    cls = type(record)
    wire = typed_wire(cls)
    k = data.draw(st.sampled_from(wire.floats))
    values = list(wire.struct.unpack_from(to_typed_cdr(record), 4))
    values[k] = data.draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    bad = to_typed_cdr(record)[:4] + wire.struct.pack(*values)
    with pytest.raises(CodecError, match=wire.names[k]) as err:
        from_typed_cdr(cls, bad, "/walker/x")
    assert err.value.topic == "/walker/x" and err.value.field == wire.names[k]
    msg = to_msg(record)
    setattr(msg, wire.names[k], values[k])
    with pytest.raises(CodecError, match=wire.names[k]):
        from_msg(cls, msg, "/walker/x")


@given(with_a_bool, st.integers(2, 255), st.data())
def test_a_bool_byte_other_than_0_or_1_is_refused(record, byte, data):
    cls = type(record)
    wire = typed_wire(cls)
    k = data.draw(st.sampled_from(wire.bools))
    values = list(wire.struct.unpack_from(to_typed_cdr(record), 4))
    values[k] = byte
    with pytest.raises(CodecError, match=wire.names[k]):
        from_typed_cdr(cls, b"\x00\x01\x00\x00" + wire.struct.pack(*values), "/t")


def test_bytes_of_another_size_go_through_the_deserializer_and_are_named():
    for cls in TYPED:
        with pytest.raises(CodecError, match="/walker/y"):
            from_typed_cdr(cls, b"\x00\x01\x00\x00" + struct.pack("<I", 3), "/walker/y")


def test_a_message_of_another_type_is_refused():
    from msgs_py.records import WalkerPhase, WalkerState

    with pytest.raises(CodecError, match="expected walker_interfaces/msg/WalkerPhase"):
        from_msg(WalkerPhase, to_msg(WalkerState()), "/walker/phase")
