"""Topic codecs: round trips (hypothesis) and named rejection of malformed messages. The records' codec
here is the labelled Float64MultiArray one (msgs_py.labelled: old bags, benchmarks); the typed messages
the graph speaks are tests/test_typed_codec.py's."""

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from msgs_py.joints import (
    ACTUATED_JOINTS,
    JOINT_NAMES,
    JointCommand,
    JointSample,
    decode_joint_command,
    decode_joint_state,
    encode_joint_command,
    encode_joint_state,
    joint_command_cdr,
    joint_command_from_cdr,
    joint_sample_cdr,
    joint_state_cdr,
    joint_state_from_cdr,
)
from msgs_py.labelled import OLDER, SCHEMA, decode, encode, from_cdr, to_cdr
from msgs_py.records import CodecError, EnergyStatus, WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import CONTROL_QOS, OBSERVER_LEAD_MAX, PLAN_QOS, TOPIC_QOS, command_qos, sample_qos

#: the records that had a labelled form
RECORDS = (WalkerState, WalkerPhase, WalkerPlan, EnergyStatus)
finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e9, max_value=1e9)


def _strategy(cls):
    kw = {}
    for f in dataclasses.fields(cls):
        if f.name == "stamp_nanosec":
            kw[f.name] = st.integers(0, 999_999_999)
        elif isinstance(f.default, bool):
            kw[f.name] = st.booleans()
        elif isinstance(f.default, int):
            kw[f.name] = st.integers(0, 2**31)
        else:
            kw[f.name] = finite
    return st.builds(cls, **kw)


@pytest.mark.parametrize("cls", RECORDS)
@given(data=st.data())
def test_records_round_trip(cls, data):
    rec = data.draw(_strategy(cls))
    assert decode(cls, encode(rec), "/t") == rec


@pytest.mark.parametrize("cls", RECORDS)
@given(data=st.data())
def test_the_raw_codec_is_rclpys_serialization(cls, data):
    """to_cdr writes what rclpy's deserializer reads as encode(); from_cdr reads it, and rclpy's own
    serialization (whose padding bytes differ, so it takes the full decode)."""
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64MultiArray

    rec = data.draw(_strategy(cls))
    raw = to_cdr(rec)
    assert deserialize_message(raw, Float64MultiArray) == encode(rec)
    assert len(raw) == len(serialize_message(encode(rec)))
    assert from_cdr(cls, raw, "/t") == rec
    assert from_cdr(cls, serialize_message(encode(rec)), "/t") == rec


def test_the_raw_codec_rejects_what_decode_rejects():
    from rclpy.serialization import serialize_message

    def raw(msg):
        return serialize_message(msg)

    bad = encode(WalkerState())
    bad.data[3] = math.inf  # x_p_m
    with pytest.raises(CodecError, match=r"/walker/state: field 'x_p_m': value is inf"):
        from_cdr(WalkerState, raw(bad), "/walker/state")
    frac = encode(WalkerPhase())
    frac.data[2] = 1.5
    with pytest.raises(CodecError, match=r"'phase': integer field holds 1.5"):
        from_cdr(WalkerPhase, raw(frac), "/walker/phase")
    flag = encode(WalkerState())
    flag.data[2] = 0.5  # stance_left
    with pytest.raises(CodecError, match=r"'stance_left': boolean must be 0 or 1"):
        from_cdr(WalkerState, raw(flag), "/walker/state")
    # a different layout is not the fast path's prefix: the full decode names the fault
    with pytest.raises(CodecError, match=r"expected schema 'walker_phase/2', got 'walker_state/2'"):
        from_cdr(WalkerPhase, to_cdr(WalkerState()), "/walker/phase")
    mislabelled = encode(WalkerState(x_p_m=0.1))
    mislabelled.layout.dim[3].label = "stance"
    with pytest.raises(CodecError, match=r"field 'stance_left': layout has 'stance'"):
        from_cdr(WalkerState, raw(mislabelled), "/walker/state")
    short = encode(WalkerState())
    short.data = list(short.data)[:-1]
    with pytest.raises(CodecError, match=r"'hip_z_m': payload has 21 values, the schema 22"):
        from_cdr(WalkerState, raw(short), "/walker/state")
    with pytest.raises(CodecError, match=r"/walker/state: not a Float64MultiArray"):
        from_cdr(WalkerState, b"\x00\x01\x00\x00garbage", "/walker/state")


def test_labels_travel_in_the_message():
    msg = encode(WalkerPlan(step_index=3, target_energy_j=58.4))
    assert msg.layout.dim[0].label == "walker_plan/2" == SCHEMA[WalkerPlan]
    labels = [d.label for d in msg.layout.dim[1:]]
    assert labels[:4] == ["stamp_sec", "stamp_nanosec", "step_index", "stance_left"]
    assert msg.data[labels.index("target_energy_j")] == 58.4


def test_rejections_name_topic_and_field():
    msg = encode(WalkerState(x_p_m=0.1))
    bad = encode(WalkerState())
    bad.data[3] = math.nan  # x_p_m
    with pytest.raises(CodecError, match=r"/walker/state: field 'x_p_m': value is nan"):
        decode(WalkerState, bad, "/walker/state")
    short = encode(WalkerState())
    short.data = list(short.data)[:-1]
    with pytest.raises(CodecError, match=r"'hip_z_m': payload has 21 values, the schema 22"):
        decode(WalkerState, short, "/walker/state")
    msg.layout.dim[3].label = "stance"
    with pytest.raises(CodecError, match=r"field 'stance_left': layout has 'stance'"):
        decode(WalkerState, msg, "/walker/state")
    with pytest.raises(CodecError, match=r"expected schema 'walker_phase/2', got 'walker_state/2'"):
        decode(WalkerPhase, encode(WalkerState()), "/walker/phase")
    frac = encode(WalkerPhase())
    frac.data[2] = 1.5
    with pytest.raises(CodecError, match=r"'phase': integer field holds 1.5"):
        decode(WalkerPhase, frac, "/walker/phase")


def _as_older(msg, schema: str, n: int):
    """``msg`` cut down to the first ``n`` fields under the label ``schema``: what an older node sent."""
    msg.layout.dim = [type(msg.layout.dim[0])(label=schema, size=n, stride=n)] + list(msg.layout.dim[1:n + 1])
    msg.data = list(msg.data)[:n]
    return msg


@pytest.mark.parametrize("cls, older, n", [(WalkerState, "walker_state/1", 17),
                                            (WalkerPhase, "walker_phase/1", 6),
                                            (WalkerPlan, "walker_plan/1", 26)])
def test_a_bag_of_the_older_schema_still_reads(cls, older, n):
    """Fields are only appended: a /1 record is the /2 one's first fields; the new ones take defaults."""
    full = {WalkerPhase: lambda: cls(stamp_sec=4, stamp_nanosec=9, step_index=3),
            WalkerPlan: lambda: cls(stamp_sec=4, stamp_nanosec=9, step_index=3, b3_z=0.02)}.get(
        cls, lambda: cls(4, 9, x_p_m=0.1))()
    assert OLDER[cls][older] == n
    msg = _as_older(encode(full), older, n)
    with pytest.raises(CodecError, match=rf"expected schema '{SCHEMA[cls]}', got '{older}'"):
        decode(cls, msg, "/t")  # a live graph speaks one schema
    got = decode(cls, msg, "/t", older=True)
    assert got == full  # the fields /1 lacks are at their defaults in `full` too
    msg.layout.dim[2].label = "stamp_ns"
    with pytest.raises(CodecError, match=r"field 'stamp_nanosec': layout has 'stamp_ns'"):
        decode(cls, msg, "/t", older=True)


def test_plan_constraint_accessor():
    plan = WalkerPlan(c2_xx=2.0, c2_zx=0.5, b2_z=0.03)
    assert plan.constraint(2) == (((2.0, 0.0), (0.5, 1.0)), (0.0, 0.03))
    with pytest.raises(ValueError):
        plan.constraint(4)


joint_values = st.dictionaries(st.sampled_from(JOINT_NAMES), finite, min_size=1)


@given(joint_values, st.integers(0, 2**31), st.integers(0, 999_999_999))
def test_joint_state_round_trip(pos, sec, nsec):
    vel = {k: v / 2 for k, v in pos.items()}
    sample = JointSample(sec, nsec, pos, vel)
    assert decode_joint_state(encode_joint_state(sample)) == sample


@given(st.dictionaries(st.sampled_from(ACTUATED_JOINTS), finite, min_size=1),
       st.dictionaries(st.sampled_from(ACTUATED_JOINTS), finite), st.text(max_size=20))
def test_joint_command_round_trip(effort, velocity, source):
    """Columns may name different joints (hip efforts beside leg velocities): NaN marks "not commanded"."""
    cmd = JointCommand(5, 7, velocity=velocity, effort=effort, source=source)
    assert decode_joint_command(encode_joint_command(cmd)) == cmd


def test_a_command_cannot_carry_nan_for_a_commanded_joint():
    with pytest.raises(ValueError, match="left_hip"):
        encode_joint_command(JointCommand(0, 0, effort={"left_hip": float("nan")}))


def test_joint_messages_are_checked_by_name():
    msg = encode_joint_state(JointSample(0, 0, {"left_hip": 0.1}, {"left_hip": 0.0}))
    msg.name = ["left_knee"]
    with pytest.raises(CodecError, match=r"/joint_states: field 'left_knee': unknown joint"):
        decode_joint_state(msg)
    msg = encode_joint_command(JointCommand(0, 0, effort={"left_hip": 1.0, "right_hip": 2.0}))
    msg.effort = [1.0, float("inf")]
    with pytest.raises(CodecError, match=r"'right_hip': effort is inf"):
        decode_joint_command(msg)
    msg.effort = [1.0]
    with pytest.raises(CodecError, match=r"'effort': 1 values for 2 joints"):
        decode_joint_command(msg)
    cmd = encode_joint_command(JointCommand(0, 0, effort={"boom_x": 1.0}))
    with pytest.raises(CodecError, match="'boom_x': unknown joint"):  # not actuated: never commanded
        decode_joint_command(cmd)


# -- JointState as raw CDR (msgs_py.joints.joint_state_cdr / joint_command_cdr / joint_state_from_cdr) ------
def _same(a: JointState, b: JointState) -> bool:
    """Message equality with NaN equal to NaN (a command's "not commanded")."""
    def cols(m):
        return [[repr(v) for v in getattr(m, c)] for c in ("position", "velocity", "effort")]
    return (a.header == b.header and list(a.name) == list(b.name) and cols(a) == cols(b))


@given(st.dictionaries(st.sampled_from(ACTUATED_JOINTS), finite),
       st.dictionaries(st.sampled_from(ACTUATED_JOINTS), finite),
       st.dictionaries(st.sampled_from(ACTUATED_JOINTS), finite), st.text(max_size=20),
       st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))
def test_a_raw_command_deserializes_to_the_encoded_message(position, velocity, effort, source, sec, nsec):
    """rclpy's deserializer is the judge: the bytes read as encode_joint_command's message serialized by
    rclpy (a NUL ends a string in both), whatever the columns given (empty ones too: an empty float64
    sequence has no alignment padding)."""
    cmd = JointCommand(sec, nsec, position, velocity, effort, source)
    back = deserialize_message(joint_command_cdr(cmd), JointState)
    assert _same(back, deserialize_message(serialize_message(encode_joint_command(cmd)), JointState))


def test_a_raw_command_refuses_what_the_message_refuses():
    with pytest.raises(ValueError, match="effort of left_hip"):
        joint_command_cdr(JointCommand(0, 0, effort={"left_hip": float("nan")}))


names = st.lists(st.one_of(st.sampled_from(JOINT_NAMES), st.text(max_size=12)), max_size=10)
values = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _outcome(read, data):
    try:
        return read(data)
    except CodecError as err:
        return (err.topic, err.field, err.reason)


@pytest.mark.parametrize("read, from_msg", [(joint_state_from_cdr, decode_joint_state),
                                             (joint_command_from_cdr, decode_joint_command)])
@given(names, st.lists(values, max_size=10), st.lists(values, max_size=10), st.lists(values, max_size=10),
       st.text(max_size=12), st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))
@settings(max_examples=300)
def test_a_raw_joint_state_reads_as_the_message_does(read, from_msg, names, position, velocity, effort,
                                                     frame_id, sec, nsec):
    """joint_state_from_cdr (joint_command_from_cdr, the bridges' reading of their commands) on rclpy's
    serialization gives decode_joint_state's sample (decode_joint_command's command) of the message a
    typed subscription would get, or the same CodecError (topic, field, reason): unknown or repeated
    names, ragged columns, NaN/inf."""
    msg = JointState(name=names, position=position, velocity=velocity, effort=effort)
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nsec, frame_id
    data = serialize_message(msg)
    assert repr(_outcome(read, data)) == repr(_outcome(from_msg, deserialize_message(data, JointState)))


@given(st.binary(max_size=80))
def test_bytes_that_are_no_joint_state_are_refused_by_name(data):
    try:
        sample = joint_state_from_cdr(data, "/joint_states")
    except CodecError as err:
        assert err.topic == "/joint_states"
    else:  # a few short byte strings are a valid (empty) message
        assert not sample.position


def test_a_truncated_joint_state_is_refused():
    msg = encode_joint_state(JointSample(1, 2, {n: 0.1 for n in JOINT_NAMES}, {n: 0.0 for n in JOINT_NAMES}))
    data = serialize_message(msg)
    with pytest.raises(CodecError, match="/joint_states: not a JointState"):
        joint_state_from_cdr(data[:-12])


@given(st.dictionaries(st.sampled_from(JOINT_NAMES), finite),
       st.dictionaries(st.sampled_from(JOINT_NAMES), finite),
       st.booleans(), st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))
def test_a_raw_sample_is_the_encoded_message_serialized(position, velocity, with_effort, sec, nsec):
    """joint_sample_cdr's bytes read, by rclpy's deserializer, as encode_joint_state's message (rclpy's own
    serialization leaves its padding bytes uninitialised, so the bytes themselves are not compared)."""
    effort = {n: 0.5 for n in position} if with_effort else {}
    sample = JointSample(sec, nsec, position, velocity, effort)
    assert _same(deserialize_message(joint_sample_cdr(sample), JointState), encode_joint_state(sample))


@given(st.binary(max_size=80))
def test_bytes_that_are_no_command_are_refused_by_name(data):
    try:
        joint_command_from_cdr(data)
    except CodecError as err:
        assert err.topic == "/joint_commands"


@given(names, st.lists(values, max_size=10), st.lists(values, max_size=10), st.lists(values, max_size=10),
       st.text(max_size=12), st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))
@settings(max_examples=300)
def test_a_stream_read_by_its_layout_reads_as_field_by_field(names, position, velocity, effort, frame_id, sec,
                                                             nsec):
    """Our own bytes (zero padding) are read in one unpack from the second message of a layout on: the same
    sample, command or CodecError as rclpy's deserializer and the first, field-by-field read."""
    data = joint_state_cdr(sec, nsec, frame_id, tuple(names), (position, velocity, effort))
    msg = deserialize_message(data, JointState)
    for read, from_msg in ((joint_state_from_cdr, decode_joint_state), (joint_command_from_cdr,
                                                                       decode_joint_command)):
        expected = _outcome(from_msg, msg)
        assert repr(_outcome(read, data)) == repr(expected)
        assert repr(_outcome(read, data)) == repr(expected)  # the layout is known now


def test_layouts_of_the_same_length_are_told_apart():
    """Two positions and no efforts, or the other way round: the same length, other counts."""
    a = joint_state_cdr(1, 0, "", ("left_hip", "left_leg"), ((0.1, 0.2), (), ()))
    b = joint_state_cdr(2, 0, "", ("left_hip", "left_leg"), ((), (), (0.3, 0.4)))
    assert len(a) == len(b)
    for _ in range(2):
        assert joint_command_from_cdr(a).position == {"left_hip": 0.1, "left_leg": 0.2}
        assert joint_command_from_cdr(b).effort == {"left_hip": 0.3, "left_leg": 0.4}
        assert joint_command_from_cdr(b).position == {}


def test_qos_contract():
    # the control streams' publishers offer reliable delivery from a keep-last history that holds what the
    # lockstep lets an observer fall behind; the chain reads best effort on a wall clock, reliably in lockstep
    assert CONTROL_QOS.reliability.name == "RELIABLE" and CONTROL_QOS.history.name == "KEEP_LAST"
    assert CONTROL_QOS.depth >= OBSERVER_LEAD_MAX + 8
    for qos in (sample_qos, command_qos):
        assert qos(False).reliability.name == "BEST_EFFORT" and qos(True).reliability.name == "RELIABLE"
    assert PLAN_QOS.durability.name == "TRANSIENT_LOCAL" and PLAN_QOS.reliability.name == "RELIABLE"
    assert set(TOPIC_QOS) >= {"/joint_states", "/walker/state", "/walker/plan", "/joint_commands"}
