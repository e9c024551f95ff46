"""``/walker/tap``: the composed graph's recording tap -- its control-rate messages, in batches.

A recorder in another process that subscribes a control-rate topic makes every publish of it a second
delivery, into shared memory and a wake-up of that process: at 1 kHz this cost the composed graph's loop
about a quarter of its p99 latency, whether or not the recorder did anything with the messages
(bench/bench_graph_latency.py --record). So the composed graph keeps, as it goes, the serialized bytes
of :data:`TAP_TOPICS` it takes and makes -- with the time it took or made each, in system time as the
rmw stamps a message's reception -- and publishes them every 10 ms as one message, at the end of a
sample's chain; the recorder (trials.recorder) writes each back under its own topic and type, and does
not subscribe those topics itself. The bag is the one a direct
recording gives: the same topics, types and bytes.

The topics themselves are still published as always (``ros2 topic echo``, ``ros2 bag record`` and a
trial's monitor see no difference); ``/walker/plan`` is not in the tap: once per step, and transient
local, so a late recorder still gets the current plan from DDS.

Wire form: a ``std_msgs/UInt8MultiArray`` (no layout) whose data is::

    b"WTAP1", u8 topic count, then per topic: u8 length + name, u8 length + type (UTF-8)
    then per message: u8 topic index, i64 time (ns), u32 length, the message's CDR bytes

little endian, written by :func:`pack` and read by :func:`unpack`.

:class:`TapBatch` is the batching: what is kept until the next publish and when that is due, on a clock
it is given (``time.monotonic`` by default), so that its logic can be tested without waiting; the
graph's side (walker_ros.intra.Tap) publishes what it hands over.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable

from msgs_py.records import EnergyStatus, WalkerPhase, WalkerState
from msgs_py.topics import CLOCK, ENERGY, JOINT_COMMANDS, JOINT_STATES, ODOM, PHASE, STATE, TAP, TAP_QOS
from msgs_py.typed import type_name

__all__ = ["BRIDGE_TAP_TOPICS", "TAP", "TAP_PERIOD_S", "TAP_QOS", "TAP_TOPICS", "TapBatch", "TapError",
           "pack", "tap_topics", "unpack"]

TAP_PERIOD_S = 0.01  # a batch every 10 ms (wall time): 10 samples at 1 kHz, about 30 kB
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
#: topic -> type of what the tap carries
TAP_TOPICS = {JOINT_STATES: JOINT_STATE_TYPE, JOINT_COMMANDS: JOINT_STATE_TYPE, STATE: type_name(WalkerState),
              PHASE: type_name(WalkerPhase), ENERGY: type_name(EnergyStatus)}
#: and, when the sim bridge is composed with the controllers (``walker graph --composed --with-sim-bridge``),
#: its plant's time and ground truth
BRIDGE_TAP_TOPICS = {CLOCK: "rosgraph_msgs/msg/Clock", ODOM: "nav_msgs/msg/Odometry"}


def tap_topics(with_bridge: bool) -> dict[str, str]:
    """What the tap of a composed graph carries (topic -> type): TAP_TOPICS, and BRIDGE_TAP_TOPICS
    ``with_bridge``."""
    return {**TAP_TOPICS, **(BRIDGE_TAP_TOPICS if with_bridge else {})}

_MAGIC = b"WTAP1"
_ENTRY = struct.Struct("<BqI")
# UInt8MultiArray's CDR up to its data: encapsulation (CDR, little endian), no layout dims, data_offset 0
_CDR_PREFIX = b"\x00\x01\x00\x00" + struct.pack("<II", 0, 0)


class TapError(ValueError):
    """Bytes that are not a tap message."""


def pack(topics: list[tuple[str, str]], entries: list[tuple[int, int, bytes]]) -> bytes:
    """The serialized tap message of ``entries`` (topic index into ``topics``, time ns, CDR bytes)."""
    head = bytearray(_MAGIC) + bytes([len(topics)])
    for name, msgtype in topics:
        for text in (name.encode(), msgtype.encode()):
            head += bytes([len(text)]) + text
    body = b"".join(_ENTRY.pack(k, t_ns, len(data)) + data for k, t_ns, data in entries)
    return _CDR_PREFIX + struct.pack("<I", len(head) + len(body)) + bytes(head) + body


def unpack(data: bytes) -> tuple[list[tuple[str, str]], list[tuple[str, int, bytes]]]:
    """``(topics, messages)`` of a serialized tap message: topics as (name, type), messages as
    (topic name, time ns, CDR bytes) in the order they were taken or made. TapError if it is not one."""
    try:
        if not data.startswith(_CDR_PREFIX):
            raise TapError("not a little-endian UInt8MultiArray without layout")
        (n,) = struct.unpack_from("<I", data, len(_CDR_PREFIX))
        off = len(_CDR_PREFIX) + 4
        end = off + n
        if end > len(data) or data[off:off + len(_MAGIC)] != _MAGIC:
            raise TapError("no tap header")
        off += len(_MAGIC)
        count = data[off]
        off += 1
        topics = []
        for _ in range(count):
            texts = []
            for _ in range(2):
                k = data[off]
                texts.append(data[off + 1:off + 1 + k].decode())
                off += 1 + k
            topics.append((texts[0], texts[1]))
        messages = []
        while off < end:
            k, t_ns, size = _ENTRY.unpack_from(data, off)
            off += _ENTRY.size
            if off + size > end:
                raise TapError("a message runs past the end")
            messages.append((topics[k][0], t_ns, bytes(data[off:off + size])))
            off += size
    except (IndexError, struct.error, UnicodeDecodeError) as err:
        raise TapError(f"malformed tap message: {err}") from err
    return topics, messages


class TapBatch:
    """The messages of ``topics`` (:data:`TAP_TOPICS` unless given; topic -> type) kept since the last
    batch, with the system time each was taken or made (``time.time_ns``, as the rmw stamps a reception),
    and when the next batch is due: a period (``period_s``) of ``clock`` (seconds, ``time.monotonic``
    unless one is given) after the last :meth:`take`. Messages of other topics are not kept."""

    def __init__(self, period_s: float = TAP_PERIOD_S, clock: Callable[[], float] = time.monotonic,
                 topics: dict[str, str] = TAP_TOPICS):
        self.period_s = period_s
        self.topics = list(topics.items())
        self._index = {topic: k for k, (topic, _) in enumerate(self.topics)}
        self._clock = clock
        self._entries: list[tuple[int, int, bytes]] = []
        self._due = clock() + period_s

    def add(self, topic: str, data: bytes) -> None:
        k = self._index.get(topic)
        if k is not None:
            self._entries.append((k, time.time_ns(), data))

    def __len__(self) -> int:
        return len(self._entries)

    def due(self) -> bool:
        """A period has passed since the last :meth:`take`."""
        return self._clock() >= self._due

    def overdue(self) -> bool:
        """Two periods have passed since the last :meth:`take`: nothing took the batch when it was due."""
        return self._clock() >= self._due + self.period_s

    def take(self) -> list[tuple[int, int, bytes]]:
        """What was kept (topic index into :attr:`topics`, time ns, CDR bytes), in order; the next batch is
        due a period from now."""
        self._due = self._clock() + self.period_s
        entries, self._entries = self._entries, []
        return entries
