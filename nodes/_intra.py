"""Intra-process delivery of the record topics between the nodes of one process (``walker graph
--composed``), as rclcpp's intra-process communication does for C++ nodes in one container.

Through DDS, every hop of the per-sample chain in one process costs a write into the middleware, a
wake-up of the executor and a take: the composed graph at 1 kHz spent most of its sensor->command time
there (bench/bench_graph_latency.py). With an :class:`IntraProcess` bus, a record one node publishes
reaches the other nodes' callbacks at once, in the publishing thread, read from its bytes by the same
codec as off the wire (msgs_py.records.from_cdr: a malformed record is rejected and counted by each
subscriber, as before). Its DDS publish, for every other process (``ros2 topic echo``, the recorder, a
trial's monitor), is held until the sample's chain has run: the commands leave first, and recording the
walker topics adds nothing to the chain's own path. The held publishes go out in the order they were
made.

The composed nodes do not also subscribe the record topics over DDS (they would hear every record
twice), so a record topic published by another process is not heard by them: in a composed graph the
graph owns ``/walker/state``, ``/walker/phase``, ``/walker/plan`` and ``/walker/energy``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from msgs_py.records import CodecError, from_cdr, to_cdr

__all__ = ["IntraProcess", "RecordPublisher"]

_Subscriber = tuple[Callable[[Any], None], Callable[[str, Exception], None]]  # (callback, reject)


class IntraProcess:
    """The bus: ``subscribe`` a callback to a topic, ``publish`` a record's bytes to it."""

    def __init__(self) -> None:
        self._subscribers: dict[str, list[_Subscriber]] = {}
        self._held: list[tuple[Any, bytes]] = []  # (DDS publisher, bytes), in publish order
        self._depth = 0  # publishes in progress: a callback publishing is a nested publish

    def subscribe(self, topic: str, callback: Callable[[Any], None],
                  reject: Callable[[str, Exception], None]) -> None:
        """``callback(record)`` for every valid record published on ``topic`` in this process;
        ``reject(topic, error)`` for a malformed one."""
        self._subscribers.setdefault(topic, []).append((callback, reject))

    def publish(self, cls: type, topic: str, data: bytes, dds_publisher: Any) -> None:
        """Deliver ``data`` (a ``cls`` record's CDR) to this process's subscribers of ``topic`` now, and
        publish it on ``dds_publisher`` once the outermost publish in progress returns."""
        self._held.append((dds_publisher, data))
        self._depth += 1
        try:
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
        finally:
            self._depth -= 1
            if self._depth == 0:
                held, self._held = self._held, []
                for publisher, payload in held:
                    publisher.publish(payload)


class RecordPublisher:
    """A record topic's publisher: ``publish(record)`` serializes it (msgs_py.records.to_cdr) and sends it
    over DDS, or through ``intra`` (an :class:`IntraProcess`) when the node has one."""

    def __init__(self, dds_publisher: Any, topic: str, intra: IntraProcess | None = None):
        self.dds_publisher, self.topic, self.intra = dds_publisher, topic, intra

    def publish(self, record) -> None:
        data = to_cdr(record)
        if self.intra is None:
            self.dds_publisher.publish(data)
        else:
            self.intra.publish(type(record), self.topic, data, self.dds_publisher)
