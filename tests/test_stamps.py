"""msgs_py.stamps: each control stream's sample stamp read from its serialized bytes, and an observer's
progress over the streams (what it acknowledges to the lockstep)."""

import pytest
from hypothesis import given
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from msgs_py.records import EnergyStatus, WalkerPhase, WalkerState
from msgs_py.stamps import StreamProgress, stamp_reader
from msgs_py.topics import CLOCK, ENERGY, JOINT_COMMANDS, JOINT_STATES, ODOM, PHASE, STATE, STREAMS
from msgs_py.typed import to_cdr, to_msg

secs = st.integers(0, 2**31 - 1)
nanosecs = st.integers(0, 999_999_999)
names = st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=40)


@given(secs, nanosecs, names)
def test_a_header_stamp_is_read_from_the_serialized_message(sec, nanosec, frame):
    for topic, cls in ((JOINT_STATES, JointState), (JOINT_COMMANDS, JointState), (ODOM, Odometry)):
        msg = cls()
        msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame
        assert stamp_reader(topic)(serialize_message(msg)) == sec * 10**9 + nanosec


@given(secs, nanosecs)
def test_the_clock_and_the_typed_records_are_read_too(sec, nanosec):
    """A typed record's stamp is its first field: the same bytes as a header's stamp."""
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = sec, nanosec
    assert stamp_reader(CLOCK)(serialize_message(clock)) == sec * 10**9 + nanosec
    header = Header()
    header.stamp.sec, header.stamp.nanosec = sec, nanosec
    for topic, cls in ((STATE, WalkerState), (PHASE, WalkerPhase), (ENERGY, EnergyStatus)):
        record = cls(stamp_sec=sec, stamp_nanosec=nanosec)
        data = to_cdr(record)
        assert data[:12] == serialize_message(header)[:12]
        assert stamp_reader(topic)(data) == sec * 10**9 + nanosec
        theirs = serialize_message(to_msg(record))  # rclpy's bytes
        assert stamp_reader(topic)(theirs) == sec * 10**9 + nanosec


def test_every_control_stream_has_a_reader_and_no_other_topic_does():
    assert all(stamp_reader(t) is not None for t in STREAMS)
    assert stamp_reader("/walker/plan") is None and stamp_reader("/diagnostics") is None


def command(source: str, ms: int) -> bytes:
    msg = JointState()
    msg.header.frame_id = source
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ms * 10**6, 10**9)
    return serialize_message(msg)


def test_progress_is_the_slowest_stream_and_each_command_source_is_a_stream_of_its_own():
    p = StreamProgress()
    assert p.acked_ns() is None
    p.take(JOINT_STATES, command("", 30))
    p.take(JOINT_COMMANDS, command("kick_controller", 29))
    p.take(JOINT_COMMANDS, command("swing_generator", 21))
    p.take("/walker/plan", b"anything")  # not a control stream: ignored
    assert p.acked_ns() == 21 * 10**6
    p.take(JOINT_COMMANDS, command("swing_generator", 29))
    assert p.acked_ns() == 29 * 10**6
    p.take(JOINT_COMMANDS, command("swing_generator", 5))  # an old one (reordered): no step back
    assert p.acked_ns() == 29 * 10**6


def test_a_stream_that_stopped_no_longer_holds_the_progress_back():
    p = StreamProgress(stale_ns=10**9)
    p.note(STATE, 0)
    p.note(JOINT_STATES, 900 * 10**6)
    assert p.acked_ns() == 0
    p.note(JOINT_STATES, 1001 * 10**6)  # the state stream is a second behind: it stopped
    assert p.acked_ns() == 1001 * 10**6


@pytest.mark.parametrize("data", [b"", b"\x00\x01\x00\x00\x01"])
def test_bytes_too_short_to_hold_a_stamp_are_counted_not_raised(data):
    p = StreamProgress()
    p.take(JOINT_STATES, data)
    p.take(STATE, data)
    assert p.unreadable == 2 and p.acked_ns() is None
