"""msgs_py.odom: /clock and /odom written as CDR bytes read back, by rclpy's deserializer, as the messages
they stand for; odom_from_cdr reads rclpy's own serialization."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from msgs_py.odom import clock_cdr, ground_truth, odom_from_cdr
from msgs_py.records import CodecError

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6)
vec3 = st.tuples(finite, finite, finite)
frame = st.text(st.characters(min_codepoint=33, max_codepoint=0x2FF), max_size=12)
stamps = st.integers(0, 2**31 * 10**9 - 1)


class _Plant:
    def __init__(self, pos, vel, quat):
        self.pos, self.vel, self.quat = pos, vel, quat

    def torso_pose(self):
        return self.pos, self.vel

    def torso_orientation(self):
        return self.quat  # w, x, y, z (MuJoCo's order)


@given(vec3, vec3, st.tuples(finite, finite, finite, finite), stamps, frame, frame)
def test_ground_truth_reads_as_the_messages(pos, vel, quat, stamp, parent, child):
    clock_b, odom_b = ground_truth(_Plant(pos, vel, quat), stamp, parent, child)
    clock = deserialize_message(clock_b, Clock)
    assert clock.clock.sec * 10**9 + clock.clock.nanosec == stamp
    odom = deserialize_message(odom_b, Odometry)
    assert odom.header.stamp == clock.clock
    assert (odom.header.frame_id, odom.child_frame_id) == (parent, child)
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    assert (p.x, p.y, p.z) == pos
    assert (q.w, q.x, q.y, q.z) == quat
    lin, ang = odom.twist.twist.linear, odom.twist.twist.angular
    assert (lin.x, lin.y, lin.z) == vel
    assert (ang.x, ang.y, ang.z) == (0.0, 0.0, 0.0)
    assert not any(odom.pose.covariance) and not any(odom.twist.covariance)
    back = odom_from_cdr(odom_b)
    assert (back.stamp_ns, back.position, back.velocity) == (stamp, pos, vel)


@given(vec3, vec3, stamps, frame, frame)
def test_odom_from_cdr_reads_rclpys_serialization(pos, vel, stamp, parent, child):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
    msg.header.frame_id, msg.child_frame_id = parent, child
    p, lin = msg.pose.pose.position, msg.twist.twist.linear
    p.x, p.y, p.z = pos
    lin.x, lin.y, lin.z = vel
    back = odom_from_cdr(serialize_message(msg))
    assert (back.stamp_ns, back.position, back.velocity) == (stamp, pos, vel)


def test_clock_cdr():
    assert deserialize_message(clock_cdr(12_345_678_901), Clock).clock.nanosec == 345_678_901


@given(st.binary(max_size=120))
def test_bytes_that_are_no_odometry_are_refused_by_name(data):
    try:
        odom_from_cdr(data, "/odom")
    except CodecError as err:
        assert err.topic == "/odom"


def test_a_truncated_odometry_is_refused():
    _, data = ground_truth(_Plant((0, 0, 1), (0.3, 0, 0), (1, 0, 0, 0)), 5)
    with pytest.raises(CodecError, match="/odom: not an Odometry"):
        odom_from_cdr(data[:100])
