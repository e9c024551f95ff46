"""walker_ros.intra: the composed graph's in-process delivery of the record topics.

What a node hears through the bus is what it would hear through DDS (the same codec, the same
rejections), and every record still goes out on DDS -- after the sample's chain has run, in the order
the records were made.
"""

import math

import pytest

from msgs_py.records import CodecError, WalkerPhase, WalkerState
from msgs_py.typed import from_cdr, to_cdr
from walker_ros.intra import IntraProcess, RecordPublisher


class FakeDds:
    """A DDS publisher that logs what it sends, to one shared log."""

    def __init__(self, topic, log):
        self.topic, self.log = topic, log

    def publish(self, data):
        self.log.append(("dds", self.topic, data))


def _state(t_ns=1_000, x=0.1):
    return WalkerState(stamp_sec=t_ns // 10**9, stamp_nanosec=t_ns % 10**9, x_p_m=x, z_p_m=0.45)


def test_a_chain_runs_before_its_records_go_out_on_dds():
    """The estimator publishes a state; the phase detector answers it with a phase in its callback; a
    controller hears both and commands. The command goes out before either record reaches DDS, and the
    two records then go out in the order they were published (state, then phase)."""
    bus, log = IntraProcess(), []
    state_pub = RecordPublisher(FakeDds("/walker/state", log), "/walker/state", bus)
    phase_pub = RecordPublisher(FakeDds("/walker/phase", log), "/walker/phase", bus)

    def phase_detector(s):
        log.append(("phase_detector", s.stamp_ns))
        phase_pub.publish(WalkerPhase(stamp_sec=s.stamp_sec, stamp_nanosec=s.stamp_nanosec, phase=1))

    bus.subscribe("/walker/state", phase_detector, pytest.fail)
    bus.subscribe("/walker/state", lambda s: log.append(("controller state", s.x_p_m)), pytest.fail)
    bus.subscribe("/walker/phase", lambda p: log.append(("controller command", p.phase)), pytest.fail)
    state = _state()
    state_pub.publish(state)
    assert [e[:2] for e in log] == [("phase_detector", 1_000), ("controller command", 1),
                                    ("controller state", 0.1), ("dds", "/walker/state"),
                                    ("dds", "/walker/phase")]
    assert from_cdr(WalkerState, log[3][2], "/walker/state") == state  # the bytes a DDS reader gets


def test_a_malformed_record_is_rejected_by_every_subscriber_and_still_published():
    """As over DDS: a NaN reaches no callback, each subscriber counts it, and the message goes out
    (a separate process would reject it the same way)."""
    bus, log, rejected = IntraProcess(), [], []
    pub = RecordPublisher(FakeDds("/walker/state", log), "/walker/state", bus)
    for who in ("phase_detector", "kick_controller"):
        bus.subscribe("/walker/state", lambda s: pytest.fail("a NaN state was acted on"),
                      lambda topic, err, who=who: rejected.append((who, topic, err)))
    pub.publish(_state(x=math.nan))
    assert [(w, t) for w, t, _ in rejected] == [("phase_detector", "/walker/state"),
                                                ("kick_controller", "/walker/state")]
    assert all(isinstance(e, CodecError) and e.field == "x_p_m" for _, _, e in rejected)
    assert [e[:2] for e in log] == [("dds", "/walker/state")]


def test_a_callback_that_raises_does_not_hold_back_later_records():
    bus, log = IntraProcess(), []
    pub = RecordPublisher(FakeDds("/walker/state", log), "/walker/state", bus)

    def boom(_):
        raise RuntimeError("callback failed")

    bus.subscribe("/walker/state", boom, pytest.fail)
    with pytest.raises(RuntimeError):
        pub.publish(_state(1_000))
    assert len(log) == 1  # what it had published still went out
    bus._subscribers.clear()
    pub.publish(_state(2_000))
    assert len(log) == 2  # and the next publish is not held as if still nested


def test_without_a_bus_a_record_goes_straight_to_dds():
    log = []
    RecordPublisher(FakeDds("/walker/state", log), "/walker/state").publish(_state())
    assert log == [("dds", "/walker/state", to_cdr(_state()))]


def test_topics_are_kept_apart():
    bus, heard = IntraProcess(), []
    bus.subscribe("/walker/phase", heard.append, pytest.fail)
    RecordPublisher(FakeDds("/walker/state", []), "/walker/state", bus).publish(_state())
    assert heard == []


class FakeTap:
    """A Tap that logs when the bus asks it to flush."""

    def __init__(self, log):
        self.log = log

    def add(self, topic, data):
        self.log.append(("tap add", topic))

    def flush_if_due(self):
        self.log.append(("tap flush?",))


def test_the_tap_is_offered_its_flush_once_per_chain_after_the_records_went_out():
    """The recording tap's batch goes out when the chain is done: after the commands and the held DDS
    publishes, once per sample (not per record), while the loop waits for the next sample."""
    bus, log = IntraProcess(), []
    bus.tap = FakeTap(log)
    state_pub = RecordPublisher(FakeDds("/walker/state", log), "/walker/state", bus)
    phase_pub = RecordPublisher(FakeDds("/walker/phase", log), "/walker/phase", bus)
    bus.subscribe("/walker/state", lambda s: phase_pub.publish(
        WalkerPhase(stamp_sec=s.stamp_sec, stamp_nanosec=s.stamp_nanosec, phase=1)), pytest.fail)
    bus.subscribe("/walker/phase", lambda p: log.append(("command",)), pytest.fail)
    state_pub.publish(_state())
    assert [e[:2] for e in log] == [("tap add", "/walker/state"), ("tap add", "/walker/phase"), ("command",),
                                    ("dds", "/walker/state"), ("dds", "/walker/phase"), ("tap flush?",)]


class CountingDds(FakeDds):
    """An rclpy-like publisher: ``subscribers`` matched, volatile or transient local."""

    def __init__(self, topic, log, subscribers, latched=False):
        from rclpy.qos import DurabilityPolicy, QoSProfile

        super().__init__(topic, log)
        self.subscribers = subscribers
        self.qos_profile = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                                      else DurabilityPolicy.VOLATILE)

    def get_subscription_count(self):
        return self.subscribers


def test_what_no_one_else_hears_is_not_sent_over_dds():
    """A volatile record no subscriber outside the process would get is delivered on the bus only; one
    someone subscribes, or a transient-local one (a late joiner gets it), goes out over DDS too. A DDS
    subscription of the process's own (a composed bridge's /joint_commands) does not count as someone."""
    bus, log = IntraProcess(), []
    heard = []
    bus.subscribe("/walker/state", heard.append, lambda t, e: None)
    bus.subscribe_raw("/joint_commands", heard.append)
    bus.note_dds_subscription("/joint_commands")
    alone = RecordPublisher(CountingDds("/walker/state", log, 0), "/walker/state", bus)
    alone.publish(_state(1_000))
    assert heard and not log
    RecordPublisher(CountingDds("/walker/state", log, 1), "/walker/state", bus).publish(_state(2_000))
    RecordPublisher(CountingDds("/walker/plan", log, 0, latched=True), "/walker/plan", bus).publish(
        _state(3_000))
    own = CountingDds("/joint_commands", log, 1)  # only the bridge's own DDS subscription
    bus.publish_raw("/joint_commands", b"cmd", own)
    own.subscribers = 2  # and someone else's
    bus.publish_raw("/joint_commands", b"cmd2", own)
    assert [(kind, topic) for kind, topic, _ in log] == [("dds", "/walker/state"), ("dds", "/walker/plan"),
                                                           ("dds", "/joint_commands")]
    assert log[-1][2] == b"cmd2" and heard[-2:] == [b"cmd", b"cmd2"]
