"""msgs_py.tap, the composed graph's recording tap: its wire form (hypothesis), and the recorder writing
what comes through it back under each topic -- once each, also when it had subscribed a topic directly
before the tap appeared."""

import signal
import time

import pytest
from conftest import joint_state_stamps, stop_process
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray
from test_recorder import RELIABLE, RecorderCounts, all_acked, start_recorder

from msgs_py.joints import joint_state_cdr
from msgs_py.records import WalkerState
from msgs_py.tap import TAP, TAP_QOS, TAP_TOPICS, TapBatch, TapError, pack, unpack
from msgs_py.topics import STATE
from msgs_py.typed import from_msg, to_cdr, type_name
from trials.bag import read_bag
from trials.recorder import subscribes as recorder_subscribes

TOPICS = list(TAP_TOPICS.items())
entries = st.lists(st.tuples(st.integers(0, len(TOPICS) - 1), st.integers(-2**63, 2**63 - 1),
                             st.binary(max_size=300)), max_size=30)


@given(entries)
def test_a_tap_message_round_trips_and_is_a_uint8_multiarray(batch):
    data = pack(TOPICS, batch)
    topics, messages = unpack(data)
    assert topics == TOPICS
    assert messages == [(TOPICS[k][0], t, payload) for k, t, payload in batch]
    assert bytes(deserialize_message(data, UInt8MultiArray).data) == data[16:]  # rclpy reads it as one


@given(entries.filter(bool), st.data())
def test_a_cut_or_foreign_message_is_refused(batch, data):
    packed = pack(TOPICS, batch)
    cut = data.draw(st.integers(13, len(packed) - 1))
    with pytest.raises(TapError):
        unpack(packed[:cut])
    with pytest.raises(TapError):
        unpack(b"\x00\x01\x00\x00" + bytes(12))  # a UInt8MultiArray that is no tap


def _js(k: int) -> tuple[tuple[int, int], bytes]:
    sec, nsec = 70 + k // 1000, (k % 1000) * 1_000_000
    return (sec, nsec), joint_state_cdr(sec, nsec, "", ("left_hip",), ([0.001 * k], [0.0], []))


@pytest.mark.slow  # starts a recorder
def test_the_recorder_takes_the_tap_and_records_each_message_once(repo_root, tmp_path, ros):
    """The recorder subscribes /joint_states directly (no tap yet) and records 50 samples; then a tap
    appears carrying those 50 again, 100 more, and /walker/state. The bag has the 150 samples once each,
    in order, and the states, under their own types; the recorder then takes /joint_states from the tap
    only."""
    probe = ros.node
    direct = probe.create_publisher(JointState, "/joint_states", RELIABLE)
    counts = RecorderCounts(ros)
    out = tmp_path / "bag"
    proc = start_recorder(repo_root, out)
    try:
        assert ros.spin_until(lambda: recorder_subscribes(probe, "/joint_states"), timeout=60)
        kept = []  # (topic index, publish time, bytes), as the graph's tap keeps them
        for k in range(50):
            stamp, data = _js(k)
            kept.append((0, time.time_ns(), data))
            direct.publish(data)
        assert all_acked(direct)
        assert ros.spin_until(lambda: counts.recorded("/joint_states") == 50, timeout=60), counts.values
        tap = probe.create_publisher(UInt8MultiArray, TAP, TAP_QOS)
        assert ros.spin_until(lambda: tap.get_subscription_count() > 0, timeout=30)
        states = [WalkerState(stamp_sec=70, stamp_nanosec=k, x_p_m=0.01 * k) for k in range(20)]
        for k in range(50, 150):
            kept.append((0, time.time_ns(), _js(k)[1]))
        assert TOPICS[2] == (STATE, type_name(WalkerState))  # the tap carries the states typed
        kept += [(2, time.time_ns(), to_cdr(s)) for s in states]
        for start in range(0, len(kept), 40):  # a few batches
            tap.publish(pack(TOPICS, kept[start:start + 40]))
        assert all_acked(tap)
        assert ros.spin_until(lambda: not recorder_subscribes(probe, "/joint_states"), timeout=10), \
            "the recorder still subscribes /joint_states directly"
        # the recorder's own counts: the 100 new samples and the states from the tap, the 50 it had not again
        done = lambda: counts.recorded("/joint_states") == 150 and counts.recorded(STATE) == 20  # noqa: E731
        assert ros.spin_until(done, timeout=60), counts.values
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        stop_process(proc)
    messages, _ = read_bag(out, ["/joint_states", "/walker/state"])
    assert joint_state_stamps(messages) == [_js(k)[0] for k in range(150)]
    tapped = [m for m in messages if m.topic == "/walker/state"]
    assert [m.msgtype for m in tapped] == ["walker_interfaces/msg/WalkerState"] * 20
    assert [m.msg.x_p_m for m in tapped] == [s.x_p_m for s in states]
    assert [from_msg(WalkerState, m.msg, STATE) for m in tapped] == states  # every field, the stamp too


class FakeClock:
    """A monotonic clock the test moves (seconds; the steps below are binary fractions: exact sums)."""

    def __init__(self, t: float = 100.0):
        self.t = t

    def __call__(self) -> float:
        return self.t


PERIOD = 2.0**-6  # 15.6 ms


def test_a_batch_is_due_a_period_after_the_last_and_keeps_only_the_tap_topics():
    clock = FakeClock()
    batch = TapBatch(period_s=PERIOD, clock=clock)
    batch.add("/joint_states", b"one")
    batch.add("/walker/plan", b"not tapped")  # once per step, transient local: recorded directly
    batch.add("/walker/state", b"two")
    assert len(batch) == 2 and not batch.due() and not batch.overdue()
    clock.t += PERIOD - 2.0**-20
    assert not batch.due()
    clock.t += 2.0**-20
    assert batch.due() and not batch.overdue()
    clock.t += PERIOD
    assert batch.overdue()
    taken = batch.take()
    assert [(batch.topics[k][0], data) for k, _, data in taken] == [("/joint_states", b"one"),
                                                                    ("/walker/state", b"two")]
    assert [t for _, t, _ in taken] == sorted(t for _, t, _ in taken)  # system time, in order
    assert len(batch) == 0 and not batch.due()  # the next one a period from the take, not from the last due
    clock.t += PERIOD
    assert batch.due() and batch.take() == []


def test_the_graph_side_sends_a_batch_when_due_and_after_the_stream_stops(ros):
    """walker_ros.intra.Tap: a batch is sent only once a period has passed since the last (the bus offers it
    at the end of every chain), and what was kept when the stream stopped still goes out, by the timer.
    The batching runs on a clock the test moves; ROS only carries the batches."""
    from walker_ros.intra import Tap

    probe, clock = ros.node, FakeClock()
    tap = Tap(probe, period_s=PERIOD, clock=clock)  # the fallback timer: every period of steady time
    got = []
    probe.create_subscription(UInt8MultiArray, TAP, lambda data: got.append(unpack(data)[1]), TAP_QOS,
                              raw=True)
    assert ros.spin_until(lambda: probe.count_subscribers(TAP) > 0, timeout=10)
    tap.flush()  # an empty flush: nothing sent, the next one due a period from now
    tap.add("/joint_states", b"one")
    clock.t += PERIOD / 2
    tap.flush_if_due()  # a chain ends before the period: not due, kept
    assert len(tap.batch) == 1
    clock.t += PERIOD / 2
    tap.flush_if_due()  # a chain ends after the period: the batch goes
    assert len(tap.batch) == 0
    assert ros.spin_until(lambda: len(got) == 1, timeout=10)
    tap.add("/walker/state", b"two")  # the last message before the stream stopped: no chain flushes it
    clock.t += PERIOD * 3 / 2  # due, not overdue: the timer's call leaves it for a chain
    tap._on_timer()
    assert len(tap.batch) == 1
    clock.t += PERIOD / 2  # overdue: the timer sends it
    assert ros.spin_until(lambda: len(got) == 2, timeout=10)
    assert [[(topic, data) for topic, _, data in batch] for batch in got] == [[("/joint_states", b"one")],
                                                                               [("/walker/state", b"two")]]
