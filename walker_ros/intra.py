"""Intra-process delivery of the record topics between the nodes of one process (``walker graph
--composed``), as rclcpp's intra-process communication does for C++ nodes in one container.

Through DDS, every hop of the per-sample chain in one process costs a write into the middleware, a
wake-up of the executor and a take: the composed graph at 1 kHz spent most of its sensor->command time
there (bench/bench_graph_latency.py). With an :class:`IntraProcess` bus, a record one node publishes
reaches the other nodes' callbacks at once, in the publishing thread, read from its bytes by the same
codec as off the wire (msgs_py.typed.from_cdr: a malformed record is rejected and counted by each
subscriber, as before). Its DDS publish, for every other process (``ros2 topic echo``, the recorder, a
trial's monitor), is held until the sample's chain has run: the commands leave before any observer is
served. The held publishes go out in the order they were made.

The composed nodes do not also subscribe the record topics over DDS (they would hear every record
twice), so a record topic published by another process is not heard by them: in a composed graph the
graph owns ``/walker/state``, ``/walker/phase``, ``/walker/plan`` and ``/walker/energy``.

The bus also feeds the graph's recording :class:`Tap` (msgs_py.tap): the control-rate messages the graph
takes and makes, published in batches for the recorder, so that recording them costs the loop no extra
delivery per message.

With the sim bridge in the process (``walker graph --composed --with-sim-bridge``), created first, the bus
also carries the bridge's ``/joint_states`` to the estimator and the controllers' ``/joint_commands`` back
(raw bytes: :meth:`IntraProcess.publish_raw`, read by msgs_py.joints' codecs), so a sample's whole chain,
its commands included, runs inside the bridge's publish (each node takes its sim time from the samples it
handles: walker_ros.node.WalkerNode.clock_from_samples). A bus message goes out over DDS only if someone
outside the process subscribes it (or it is transient local): :meth:`IntraProcess.heard`.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from typing import Any

from rclpy.qos import DurabilityPolicy

from msgs_py.records import CodecError
from msgs_py.tap import TAP, TAP_PERIOD_S, TAP_QOS, TAP_TOPICS, TapBatch, pack
from msgs_py.typed import from_cdr, to_cdr

__all__ = ["IntraProcess", "RecordPublisher", "Tap", "TappedPublisher"]

_Subscriber = tuple[Callable[[Any], None], Callable[[str, Exception], None]]  # (callback, reject)


class IntraProcess:
    """The bus: ``subscribe`` a callback to a record topic (``subscribe_raw``: to a topic's bytes), and
    ``publish`` a record's bytes to it (``publish_raw``: bytes to raw subscribers)."""

    def __init__(self) -> None:
        self._subscribers: dict[str, list[_Subscriber]] = {}
        self._raw: dict[str, list[Callable[[bytes], None]]] = {}  # topic -> callbacks taking the bytes
        self._publishers: dict[str, set[str]] = {}  # topic -> the nodes of this process publishing it here
        self._local_dds: dict[str, int] = {}  # topic -> DDS subscriptions of it in this process
        self._held: list[tuple[Any, str, bytes]] = []  # (DDS publisher, topic, bytes), in publish order
        self._depth = 0  # publishes in progress: a callback publishing is a nested publish
        self.tap: Tap | None = None  # the graph's recording tap, once started (Tap.start)

    def to_tap(self, topic: str, data: bytes) -> None:
        """Put a message the graph took or made into its recording tap, if it has one."""
        if self.tap is not None:
            self.tap.add(topic, data)

    def announce(self, topic: str, node: str) -> None:
        """Node ``node`` of this process publishes ``topic`` on the bus: its subscribers in this process
        take it from here (:meth:`publishes`), not over DDS."""
        self._publishers.setdefault(topic, set()).add(node)

    def nodes(self) -> frozenset[str]:
        """The nodes of this process that publish on the bus (their names, as announced)."""
        return frozenset().union(*self._publishers.values())

    def publishes(self, topic: str) -> bool:
        """Whether a node of this process publishes ``topic`` on the bus."""
        return topic in self._publishers

    def publishers(self, topic: str) -> frozenset[str]:
        """The nodes of this process that publish ``topic`` on the bus (a DDS subscriber of the same topic
        in this process ignores their messages: it has them from the bus)."""
        return frozenset(self._publishers.get(topic, ()))

    def note_dds_subscription(self, topic: str) -> None:
        """A node of this process also subscribes ``topic`` over DDS, for other processes' messages (a
        composed bridge's ``/joint_commands``): what the bus delivers goes out over DDS only when someone
        else subscribes too."""
        self._local_dds[topic] = self._local_dds.get(topic, 0) + 1

    def subscribe(self, topic: str, callback: Callable[[Any], None],
                  reject: Callable[[str, Exception], None]) -> None:
        """``callback(record)`` for every valid record published on ``topic`` in this process;
        ``reject(topic, error)`` for a malformed one."""
        self._subscribers.setdefault(topic, []).append((callback, reject))

    def subscribe_raw(self, topic: str, callback: Callable[[bytes], None]) -> None:
        """``callback(data)`` with the bytes of every message :meth:`publish_raw` sends on ``topic`` (it
        decodes them, and rejects what it cannot read, itself)."""
        self._raw.setdefault(topic, []).append(callback)

    def has_raw_subscribers(self, topic: str) -> bool:
        return topic in self._raw

    def publish(self, cls: type, topic: str, data: bytes, dds_publisher: Any) -> None:
        """Deliver ``data`` (a ``cls`` record's CDR) to this process's subscribers of ``topic`` now, and
        publish it on ``dds_publisher`` once the outermost publish in progress returns."""
        self._run(topic, data, dds_publisher, self._deliver, cls)

    def publish_raw(self, topic: str, data: bytes, dds_publisher: Any) -> None:
        """:meth:`publish` for the raw subscribers of ``topic`` (``/joint_states``, ``/joint_commands``
        between a composed bridge and the controllers)."""
        self._run(topic, data, dds_publisher, self._deliver_raw, None)

    def _run(self, topic: str, data: bytes, dds_publisher: Any, deliver: Callable, cls: type | None) -> None:
        self._held.append((dds_publisher, topic, data))
        self.to_tap(topic, data)
        self._depth += 1
        try:
            deliver(cls, topic, data)
        except BaseException:
            self._depth -= 1
            if self._depth == 0:  # still send what was made; the error that stopped the chain goes on
                with contextlib.suppress(Exception):  # e.g. the context shut down by Ctrl-C meanwhile
                    self._send_held()
            raise
        self._depth -= 1
        if self._depth == 0:
            self._send_held()

    def _deliver(self, cls: type, topic: str, data: bytes) -> None:
        subscribers = self._subscribers.get(topic)
        if subscribers:
            try:
                record = from_cdr(cls, data, topic)
            except CodecError as err:
                for _, reject in subscribers:
                    reject(topic, err)
            else:
                for callback, _ in subscribers:
                    callback(record)

    def _deliver_raw(self, _cls: None, topic: str, data: bytes) -> None:
        for callback in self._raw.get(topic, ()):
            callback(data)

    def _send_held(self) -> None:
        held, self._held = self._held, []
        for publisher, topic, payload in held:
            if self.heard(publisher, topic):
                publisher.publish(payload)
        if self.tap is not None:
            self.tap.flush_if_due()  # the chain is done: the loop is idle until the next sample

    def heard(self, publisher: Any, topic: str) -> bool:
        """Whether a DDS publish on ``publisher`` would reach anyone: a subscriber outside this process
        (those of this process take the topic from the bus, or are counted by note_dds_subscription), or,
        for a transient-local publisher, a later one (:func:`always_sent`). A volatile message no one
        subscribes would reach no one who subscribes later either, and the publish itself costs more than
        the asking (rclpy 7.1: a raw publish about 3-8 us, the count about 1.5 us)."""
        return always_sent(publisher) or publisher.get_subscription_count() > self._local_dds.get(topic, 0)


def always_sent(publisher: Any) -> bool:
    """A publisher whose messages go out whether or not anyone subscribes now: transient local (a late
    subscriber gets its history), or not an rclpy publisher (nothing to ask). Asked once per publisher and
    kept on it."""
    try:
        return publisher._walker_always_sent
    except AttributeError:
        qos = getattr(publisher, "qos_profile", None)
        sent = (not hasattr(publisher, "get_subscription_count")
                or (qos is not None and qos.durability == DurabilityPolicy.TRANSIENT_LOCAL))
        publisher._walker_always_sent = sent
        return sent


class RecordPublisher:
    """A record topic's publisher: ``publish(record)`` serializes it as its typed message
    (msgs_py.typed.to_cdr) and sends it over DDS, or through ``intra`` (an :class:`IntraProcess`) when the
    node has one."""

    def __init__(self, dds_publisher: Any, topic: str, intra: IntraProcess | None = None):
        self.dds_publisher, self.topic, self.intra = dds_publisher, topic, intra

    def publish(self, record) -> None:
        data = to_cdr(record)
        if self.intra is None:
            self.dds_publisher.publish(data)
        else:
            self.intra.publish(type(record), self.topic, data, self.dds_publisher)


class TappedPublisher:
    """A publisher of serialized messages (a controller's ``/joint_commands``, a composed bridge's
    ``/joint_states``) that, in a composed graph, also puts each into the graph's recording tap, and
    delivers it on the bus first when a node of the process takes it from there (a composed bridge)."""

    def __init__(self, dds_publisher: Any, topic: str, intra: IntraProcess | None = None):
        self.dds_publisher, self.topic, self.intra = dds_publisher, topic, intra

    def publish(self, data: bytes) -> None:
        bus = self.intra
        if bus is None:
            self.dds_publisher.publish(data)
        elif bus.has_raw_subscribers(self.topic):
            bus.publish_raw(self.topic, data, self.dds_publisher)
        else:
            if bus.heard(self.dds_publisher, self.topic):
                self.dds_publisher.publish(data)
            bus.to_tap(self.topic, data)


class Tap:
    """The composed graph's side of msgs_py.tap: keeps the messages of TAP_TOPICS with their system time
    (as the rmw stamps a message's reception, so they sit with the directly recorded topics) and
    publishes them about every ``period_s`` of wall time while someone subscribes ``/walker/tap``, else
    drops them. It keeps them whether or not anyone listens (a list append per message), so a recorder's
    first batch also holds the period before the graph saw its subscription.

    The batch goes out at the end of a sample's chain (:meth:`flush_if_due`, called by the bus once the
    chain's held publishes are sent): then the commands are out and the loop waits for the next sample,
    so packing and sending the batch never holds up a sample that has come in. A timer is the fallback
    when no chain has run for a period (the stream stopped): what was kept still goes out."""

    def __init__(self, node, period_s: float = TAP_PERIOD_S, clock: Callable[[], float] = time.monotonic,
                 topics: dict[str, str] = TAP_TOPICS):
        """``clock``: the batching's (msgs_py.tap.TapBatch); the fallback timer runs on steady time;
        ``topics``: what it keeps (msgs_py.tap.tap_topics)."""
        from rclpy.clock import Clock, ClockType
        from std_msgs.msg import UInt8MultiArray

        self._pub = node.create_publisher(UInt8MultiArray, TAP, TAP_QOS)
        self.batch = TapBatch(period_s, clock, topics)
        self.add = self.batch.add  # once per message at the control rate: no extra call
        node.create_timer(period_s, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))

    @classmethod
    def start(cls, bus: IntraProcess, node, topics: dict[str, str] = TAP_TOPICS,
              period_s: float = TAP_PERIOD_S) -> Tap:
        """A tap on ``node`` (its publisher and flush timer) of ``topics``, fed by ``bus``."""
        bus.tap = tap = cls(node, period_s, topics=topics)
        return tap

    def flush_if_due(self) -> None:
        """:meth:`flush` if a period has passed since the last flush."""
        if self.batch.due():
            self.flush()

    def _on_timer(self) -> None:
        if self.batch.overdue():  # no chain has flushed for a period
            self.flush()

    def flush(self) -> None:
        """Publish what has been kept, if anyone listens; the next flush is due a period from now."""
        entries = self.batch.take()
        if entries and self._pub.get_subscription_count() > 0:
            self._pub.publish(pack(self.batch.topics, entries))
