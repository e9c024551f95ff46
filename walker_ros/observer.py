"""An observer's side of the lockstep: its acknowledgements on ``/walker/observed`` (msgs_py.topics).

An observer (the recorder, the trial monitor) feeds every control-stream message it takes into a
msgs_py.stamps.StreamProgress and calls :meth:`ObserverAcks.update`; this publishes a ``std_msgs/Header``
(``frame_id`` the node's name, ``stamp`` the sample up to which it holds every stream) each time that has
moved :data:`ACK_EVERY_NS` of sample time, and again every ``republish_s`` of wall time (a sim reset, a
bridge started later). With ``ready``, nothing is acknowledged before ``ready()`` first holds (the recorder:
until it is matched to the publishers it must record from the start). A bridge that names the observer in
``lockstep_observers`` never runs further than its ``observer_lead`` ahead of it
(walker_ros.lockstep.CommandGate).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

from rclpy.clock import Clock, ClockType
from std_msgs.msg import Header

from msgs_py.stamps import StreamProgress
from msgs_py.topics import OBSERVED, OBSERVED_QOS

__all__ = ["ACK_EVERY_NS", "ObserverAcks"]

#: sample time between two acknowledgements: below the smallest lead the bridges allow (16 periods of the
#: shortest control period, 0.5 ms), so a bridge waiting for an observer always gets the next one
ACK_EVERY_NS = 5_000_000


class ObserverAcks:
    """The acknowledgements of ``node`` (its name is the observer's), from ``progress``."""

    def __init__(self, node, progress: StreamProgress, *, republish_s: float = 0.2,
                 ready: Callable[[], bool] | None = None):
        self.node, self.progress = node, progress
        self._ready = ready  # None once it has held
        self.name = node.get_name()
        self.sent_ns: int | None = None
        self.sent = 0
        #: True: no acknowledgement goes out (the observer waits for an answer from the graph that must
        #: land where it asked: a lockstep bridge then runs at most its lead further, and while it waits
        #: its executor gets through what has queued, the request among it)
        self.held = False
        self._batched = False  # inside batch(): update() waits for the batch's end
        self._pub = node.create_publisher(Header, OBSERVED, OBSERVED_QOS)
        node.create_timer(republish_s, self.republish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def update(self) -> None:
        """Acknowledge if the progress moved ACK_EVERY_NS since the last acknowledgement (inside
        :meth:`batch`: at its end)."""
        if self._batched:
            return
        acked = self.progress.acked_ns()
        if (acked is not None and (self.sent_ns is None or acked - self.sent_ns >= ACK_EVERY_NS)
                and self.ready()):
            self._send(acked)

    @contextlib.contextmanager
    def batch(self) -> Iterator[None]:
        """The messages of one batch (a composed graph's tap, 10 ms of them), taken one by one with
        :meth:`update` after each as ever: acknowledged at most once, at the batch's end, as :meth:`update`
        would there (up to its newest sample, if that moved ACK_EVERY_NS).
        The acknowledgements an update per message would send in between are overtaken before the
        bridge could use them, and each is a publish (the trial monitor's: 0.39 ms) and a take in the
        graph's process."""
        self._batched = True
        try:
            yield
        finally:
            self._batched = False
        self.update()

    def republish(self) -> None:
        acked = self.progress.acked_ns()
        if acked is not None and self.ready():
            self._send(acked)

    def ready(self) -> bool:
        """Whether acknowledgements may go out: not :attr:`held`, and ``ready()`` has held once (or there
        is none)."""
        if self._ready is not None and self._ready():
            self._ready = None
        return self._ready is None and not self.held

    def _send(self, acked: int) -> None:
        msg = Header(frame_id=self.name)
        msg.stamp.sec, msg.stamp.nanosec = divmod(acked, 1_000_000_000)
        self._pub.publish(msg)
        self.sent_ns, self.sent = acked, self.sent + 1
