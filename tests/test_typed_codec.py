"""msgs_py.typed: records <-> walker_interfaces messages, and the fixed CDR image of each, held to rclpy's
serializer (property-based: any record round-trips, both ways). A non-finite float is refused by name,
except NaN in a step summary (NAN_MEANS_NONE: a figure the step does not have)."""

from __future__ import annotations

import dataclasses
import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from msgs_py.records import RECORDS, CodecError, StepSummary
from msgs_py.topics import ENERGY, PHASE, PLAN, STATE, STEPS
from msgs_py.typed import (
    ENUMS,
    NAN_MEANS_NONE,
    TOPICS,
    TYPED,
    enum_values,
    from_cdr,
    from_msg,
    message_class,
    to_cdr,
    to_msg,
    type_name,
    typed_wire,
)

#: the ROS type of each record field -> a strategy of its values
_VALUES = {"uint8": st.integers(0, 255), "uint32": st.integers(0, 2**32 - 1), "boolean": st.booleans(),
           "double": st.floats(allow_nan=False, allow_infinity=False, width=64)}
#: a float of a NAN_MEANS_NONE record: finite, or NaN (a figure that is not there)
_FINITE_OR_NAN = st.one_of(_VALUES["double"], st.just(math.nan))


def records_of(cls, nan: bool = False):
    """Records of ``cls`` with any values its message can carry (an enum field: its constants); ``nan``:
    floats may be NaN too."""
    types = dict(message_class(cls).get_fields_and_field_types())
    values = dict(_VALUES, double=_FINITE_OR_NAN) if nan else _VALUES
    fields = {f.name: values[types[f.name]] for f in dataclasses.fields(cls) if f.name in types}
    fields.update({name: st.sampled_from(sorted(allowed)) for name, allowed in enum_values(cls).items()})
    return st.builds(cls, stamp_sec=st.integers(0, 2**31 - 1), stamp_nanosec=st.integers(0, 999_999_999),
                     **fields)


def _same(a, b) -> bool:
    """Record equality with NaN equal to NaN (a step summary's "none")."""
    def key(r):
        return [repr(v) if isinstance(v, float) else v for v in dataclasses.astuple(r)]
    return type(a) is type(b) and key(a) == key(b)


any_record = st.sampled_from(list(TYPED)).flatmap(records_of)
#: the records with a bool field (EnergyStatus and StepSummary have none)
WITH_BOOLS = [cls for cls in TYPED if any(type(f.default) is bool for f in dataclasses.fields(cls))]
with_a_bool = st.sampled_from(WITH_BOOLS).flatmap(records_of)
#: a record whose NaN floats are allowed, with some of them NaN
with_nan = st.sampled_from(sorted(NAN_MEANS_NONE, key=lambda c: c.__name__)).flatmap(
    lambda cls: records_of(cls, nan=True))


def test_every_record_has_its_typed_message_and_its_topic():
    assert set(TYPED) == set(RECORDS) and StepSummary in TYPED
    assert {StepSummary} == NAN_MEANS_NONE  # no control input: the chain's records refuse NaN
    assert {topic: cls.__name__ for topic, cls in TOPICS.items()} == {
        STATE: "WalkerState", PHASE: "WalkerPhase", PLAN: "WalkerPlan", ENERGY: "EnergyStatus",
        STEPS: "StepSummary"}
    for cls in RECORDS:
        assert type_name(cls) == f"walker_interfaces/msg/{cls.__name__}"
        assert message_class(cls).__name__ == cls.__name__


@given(any_record)
def test_a_record_round_trips_as_a_message_and_as_cdr(record):
    cls = type(record)
    msg = to_msg(record)
    assert from_msg(cls, msg, "/t") == record
    image = to_cdr(record)
    assert deserialize_message(image, message_class(cls)) == msg  # rclpy reads our bytes
    theirs = serialize_message(msg)
    assert len(theirs) == len(image) and from_cdr(cls, theirs, "/t") == record  # and we read its


@given(with_nan)
def test_a_step_summary_round_trips_with_its_nan_figures(record):
    """NaN in a NAN_MEANS_NONE record is a figure that is not there: it round-trips as NaN, both ways."""
    cls = type(record)
    msg = to_msg(record)
    assert _same(from_msg(cls, msg, "/walker/steps"), record)
    image = to_cdr(record)
    back = deserialize_message(image, message_class(cls))  # rclpy reads our bytes, NaN and all
    assert _same(from_msg(cls, back, "/walker/steps"), record)
    theirs = serialize_message(msg)
    assert len(theirs) == len(image) and _same(from_cdr(cls, theirs, "/walker/steps"), record)
    assert _same(from_cdr(cls, image, "/walker/steps"), record)


def test_a_step_summary_with_its_default_nan_figures_round_trips():
    """StepSummary's defaults leave its figures NaN (the first step has no stride): read back as NaN."""
    first = StepSummary(stamp_sec=3, stamp_nanosec=4, index=0, period_s=0.5)
    back = from_cdr(StepSummary, to_cdr(first), "/walker/steps")
    assert _same(back, first) and math.isnan(back.stride_m) and back.period_s == 0.5
    assert _same(from_msg(StepSummary, to_msg(first), "/walker/steps"), first)


@given(any_record, st.data())
def test_a_non_finite_float_is_refused_by_name(record, data):
    """NaN and +/-inf in any record; in a NAN_MEANS_NONE one (a step summary) +/-inf only: its NaN is
    allowed (test_a_nan_is_read_only_where_it_means_none)."""
    cls = type(record)
    wire = typed_wire(cls)
    k = data.draw(st.sampled_from(wire.floats))
    values = list(wire.struct.unpack_from(to_cdr(record), 4))
    refused = [math.inf, -math.inf] if cls in NAN_MEANS_NONE else [math.nan, math.inf, -math.inf]
    values[k] = data.draw(st.sampled_from(refused))
    bad = to_cdr(record)[:4] + wire.struct.pack(*values)
    with pytest.raises(CodecError, match=wire.names[k]) as err:
        from_cdr(cls, bad, "/walker/x")
    assert err.value.topic == "/walker/x" and err.value.field == wire.names[k]
    msg = to_msg(record)
    setattr(msg, wire.names[k], values[k])
    with pytest.raises(CodecError, match=wire.names[k]) as err:
        from_msg(cls, msg, "/walker/x")
    assert err.value.topic == "/walker/x" and err.value.field == wire.names[k]


@given(any_record, st.data())
def test_a_nan_is_read_only_where_it_means_none(record, data):
    """The same NaN byte image: read as NaN in a step summary, refused by name in every other record."""
    cls = type(record)
    wire = typed_wire(cls)
    k = data.draw(st.sampled_from(wire.floats))
    values = list(wire.struct.unpack_from(to_cdr(record), 4))
    values[k] = math.nan
    image = to_cdr(record)[:4] + wire.struct.pack(*values)
    msg = to_msg(record)
    setattr(msg, wire.names[k], math.nan)
    if cls in NAN_MEANS_NONE:
        expected = dataclasses.replace(record, **{wire.names[k]: math.nan})
        assert _same(from_cdr(cls, image, "/walker/x"), expected)
        assert _same(from_msg(cls, msg, "/walker/x"), expected)
    else:
        with pytest.raises(CodecError, match=rf"/walker/x: field '{wire.names[k]}': value is nan"):
            from_cdr(cls, image, "/walker/x")
        with pytest.raises(CodecError, match=rf"/walker/x: field '{wire.names[k]}': value is nan"):
            from_msg(cls, msg, "/walker/x")


@given(with_a_bool, st.integers(2, 255), st.data())
def test_a_bool_byte_other_than_0_or_1_is_refused(record, byte, data):
    cls = type(record)
    wire = typed_wire(cls)
    j = data.draw(st.sampled_from(range(len(wire.bools))))
    image = bytearray(to_cdr(record))
    assert image[wire.bool_at[j]] == getattr(record, wire.names[wire.bools[j]])  # the bool's own byte
    image[wire.bool_at[j]] = byte
    with pytest.raises(CodecError, match=f"{wire.names[wire.bools[j]]}.*got {byte}"):
        from_cdr(cls, bytes(image), "/t")


def test_bytes_of_another_size_go_through_the_deserializer_and_are_named():
    for cls in TYPED:
        with pytest.raises(CodecError, match="/walker/y"):
            from_cdr(cls, b"\x00\x01\x00\x00" + struct.pack("<I", 3), "/walker/y")


def test_a_message_of_another_type_is_refused():
    from msgs_py.records import WalkerPhase, WalkerState

    with pytest.raises(CodecError, match="expected walker_interfaces/msg/WalkerPhase"):
        from_msg(WalkerPhase, to_msg(WalkerState()), "/walker/phase")


@given(st.sampled_from(sorted(ENUMS, key=str)), st.integers(0, 255), st.data())
def test_an_enum_value_that_is_none_of_its_constants_is_refused_by_name(key, value, data):
    cls, field = key
    allowed = enum_values(cls)[field]
    assert allowed == {getattr(message_class(cls), n) for n in dir(message_class(cls))
                       if n.startswith(ENUMS[key])}
    record = dataclasses.replace(data.draw(records_of(cls)), **{field: value})
    image = to_cdr(record)
    if value in allowed:
        assert from_cdr(cls, image, "/t") == record
        return
    with pytest.raises(CodecError, match=f"{field}.*{value} is not one of") as err:
        from_cdr(cls, image, "/walker/x")
    assert err.value.field == field
    with pytest.raises(CodecError, match=field):
        from_msg(cls, to_msg(record), "/walker/x")
