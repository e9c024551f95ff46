"""How far an observer has read the control streams (msgs_py.topics.STREAMS): the stamp of each stream's
newest message, read from its serialized bytes, and the sample up to which it holds all of them.

An observer of a lockstep graph (the recorder, the trial monitor) reports :meth:`StreamProgress.acked_ns`
on ``/walker/observed``; the sim's lockstep lets the plant run at most ``observer_lead`` periods past it
(walker_ros.lockstep.CommandGate), so every sample the observer has not read yet is still in its
publisher's history (msgs_py.topics.STREAM_DEPTH) when a reliable reader asks for it again.

The stamp of each stream is where its type keeps it: the header's at the front of the CDR image
(``sensor_msgs/JointState``, ``nav_msgs/Odometry``, ``std_msgs/Header``), the time of
``rosgraph_msgs/Clock``, and the walker's typed records (msgs_py.typed), whose ``stamp`` is their first
field: the same bytes as a header's stamp. ``/joint_commands`` has one publisher per command source
(``header.frame_id``), each its own stream.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

from .joints import header_from_cdr, stamp_from_cdr
from .records import stamp_ns
from .topics import JOINT_COMMANDS, STREAMS

__all__ = ["STALE_NS", "StreamProgress", "stamp_reader"]

#: a stream this far (sample time) behind the newest has stopped (its node died, or the sim was reset):
#: it no longer holds the acknowledgement back. A live one never lags more than the lockstep's lead.
STALE_NS = 1_000_000_000


def _stamp(data: bytes) -> int:
    """The stamp at the front of the CDR image (a header's, a Clock's time, a typed record's stamp)."""
    return stamp_ns(*stamp_from_cdr(data))


def stamp_reader(topic: str) -> Callable[[bytes], int] | None:
    """The sample stamp (ns) of a serialized message on control stream ``topic``; None for another topic."""
    return _stamp if topic in STREAMS else None


class StreamProgress:
    """The newest stamp of each control stream an observer has taken, and :meth:`acked_ns`: the sample up
    to which it has them all."""

    def __init__(self, stale_ns: int = STALE_NS):
        self.stale_ns = stale_ns
        self.latest: dict[str, int] = {}  # stream (a topic, or "/joint_commands <source>") -> stamp, ns
        self.unreadable = 0  # messages whose stamp could not be read (too short, a foreign layout)

    def note(self, stream: str, stamp_ns: int) -> None:
        """Stream ``stream`` delivered the sample stamped ``stamp_ns``."""
        if stamp_ns > self.latest.get(stream, -1):
            self.latest[stream] = stamp_ns

    def take(self, topic: str, data: bytes) -> None:
        """A serialized message of ``topic``, as taken (any other topic than the control streams: ignored)."""
        read = stamp_reader(topic)
        if read is None:
            return
        try:
            stamp = read(data)
            stream = f"{topic} {header_from_cdr(data)[2]}" if topic == JOINT_COMMANDS else topic
        except (struct.error, ValueError, IndexError, OverflowError):
            self.unreadable += 1
            return
        self.note(stream, stamp)

    def acked_ns(self) -> int | None:
        """The oldest newest-stamp among the live streams (those within ``stale_ns`` of the newest one);
        None before any."""
        if not self.latest:
            return None
        newest = max(self.latest.values())
        return min(v for v in self.latest.values() if v >= newest - self.stale_ns)
