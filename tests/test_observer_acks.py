"""walker_ros.observer.ObserverAcks: an acknowledgement each ACK_EVERY_NS of sample time, and at most one
per batch of messages (a composed graph's tap), at its end."""

from __future__ import annotations

import pytest

from msgs_py.stamps import StreamProgress
from walker_ros.observer import ACK_EVERY_NS, ObserverAcks


class _Node:
    """What ObserverAcks asks of its node: a name, a publisher (its messages kept), a timer (not run)."""

    def __init__(self):
        self.sent = []

    def get_name(self):
        return "monitor"

    def create_publisher(self, _type, _topic, _qos):
        node = self

        class _Pub:
            def publish(self, msg):
                node.sent.append(msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec)

        return _Pub()

    def create_timer(self, *_args, **_kwargs):
        return None


def _take(acks: ObserverAcks, progress: StreamProgress, samples: range) -> None:
    for k in samples:  # two streams, as the monitor's: the sample is held once both have it
        for stream in ("state", "phase"):
            progress.note(stream, k * 1_000_000)
            acks.update()


@pytest.mark.parametrize("batch", [1, 7, 20, 64])
def test_a_batch_is_acknowledged_once_at_its_end(batch):
    node, progress = _Node(), StreamProgress()
    acks = ObserverAcks(node, progress)
    for start in range(0, 200, batch):
        with acks.batch():
            _take(acks, progress, range(start, min(start + batch, 200)))
        newest = (min(start + batch, 200) - 1) * 1_000_000
        # what the batch leaves unacknowledged is less than ACK_EVERY_NS, as one by one...
        assert newest - node.sent[-1] < ACK_EVERY_NS
    one_by_one = _Node()
    plain = ObserverAcks(one_by_one, p := StreamProgress())
    _take(plain, p, range(200))
    assert len(one_by_one.sent) == 200 * 1_000_000 // ACK_EVERY_NS  # every 5 ms of sample time
    # ...in no more acknowledgements than one a batch, nor than one by one (a batch of one sample)
    assert len(node.sent) <= min(-(-200 // batch), len(one_by_one.sent) + 1)
    assert node.sent == sorted(node.sent)


def test_a_held_acknowledgement_stays_held_through_a_batch():
    node, progress = _Node(), StreamProgress()
    acks = ObserverAcks(node, progress)
    acks.held = True
    with acks.batch():
        _take(acks, progress, range(50))
    assert node.sent == []
    acks.held = False
    acks.update()
    assert node.sent == [49 * 1_000_000]
