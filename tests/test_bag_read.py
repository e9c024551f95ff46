"""trials.bag reads what rosbag2 writers write -- MCAP with its chunks plain or zstd, a bag compressed by
message or as a whole file, sqlite3 -- with the messages rosbags' own reader finds, in its order;
read_topics is read_bag by topic; a topic left unread is still counted; a torn file is read to its tear."""

from __future__ import annotations

import random

import numpy as np
import pytest
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore

from trials.bag import read_bag, read_topics

STORE = get_typestore(Stores.ROS2_JAZZY)
TOPICS = {"/clock": "rosgraph_msgs/msg/Clock", "/chatter": "std_msgs/msg/String",
          "/joint_states": "sensor_msgs/msg/JointState"}


def _message(msgtype: str, k: int):
    time = STORE.types["builtin_interfaces/msg/Time"]
    if msgtype == "rosgraph_msgs/msg/Clock":
        return STORE.types[msgtype](clock=time(sec=k, nanosec=7))
    if msgtype == "std_msgs/msg/String":
        return STORE.types[msgtype](data=f"message {k} " * (k % 400))  # up to 5 kB: several chunks
    header = STORE.types["std_msgs/msg/Header"](stamp=time(sec=0, nanosec=k), frame_id="")
    return STORE.types[msgtype](header=header, name=["left_hip"], position=np.array([0.1 * k]),
                                velocity=np.array([]), effort=np.array([]))


def write(path, storage=StoragePlugin.MCAP, compression=CompressionMode.NONE, n=3000, seed=1):
    """A bag of the three topics, interleaved at random times with ties (several messages at one time
    and, within one topic, out of order), large enough for several MCAP chunks."""
    rng = random.Random(seed)
    writer = Writer(path, version=9, storage_plugin=storage)
    writer.set_compression(compression, CompressionFormat.ZSTD)
    writer.open()
    conns = {t: writer.add_connection(t, m, typestore=STORE) for t, m in TOPICS.items()}
    for k in range(n):
        topic = rng.choice(list(TOPICS))
        t = 1000 * (k // 3) + rng.choice([0, 0, 5, -2000])  # ties, and now and then one from before
        writer.write(conns[topic], max(t, 0), STORE.serialize_cdr(_message(TOPICS[topic], k), TOPICS[topic]))
    writer.close()


def rosbags_messages(path):
    """(topic, time, CDR) of every message as rosbags' reader yields them, stably sorted by time (what
    trials.bag.read_bag promises)."""
    with Reader(path) as reader:
        out = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
    return sorted(out, key=lambda m: m[1])


@pytest.mark.parametrize("storage, compression", [
    (StoragePlugin.MCAP, CompressionMode.NONE), (StoragePlugin.MCAP, CompressionMode.STORAGE),
    (StoragePlugin.MCAP, CompressionMode.MESSAGE), (StoragePlugin.MCAP, CompressionMode.FILE),
    (StoragePlugin.SQLITE3, CompressionMode.NONE)])
def test_read_bag_finds_what_rosbags_finds_in_its_order(tmp_path, storage, compression):
    write(tmp_path / "bag", storage, compression)
    messages, info = read_bag(tmp_path / "bag", raw_types=set(TOPICS.values()))
    assert [(m.topic, m.timestamp_ns, m.msg) for m in messages] == rosbags_messages(tmp_path / "bag")
    assert info["topics"] == sorted(TOPICS) and not info["recovered"]
    assert sum(info["message_counts"].values()) == len(messages) == 3000


def test_read_topics_is_read_bag_by_topic_and_counts_the_topics_it_leaves(tmp_path):
    write(tmp_path / "bag")
    raw = {TOPICS["/clock"], TOPICS["/joint_states"]}
    streams, info = read_topics(tmp_path / "bag", ["/chatter", "/joint_states"], raw_types=raw)
    messages, _ = read_bag(tmp_path / "bag", raw_types=raw)
    assert set(streams) == {"/chatter", "/joint_states"} == set(info["topics"])
    for topic, stream in streams.items():
        assert stream == [(m.timestamp_ns, m.msg) for m in messages if m.topic == topic]
    counts = {t: sum(m.topic == t for m in messages) for t in TOPICS}
    assert info["message_counts"] == counts and counts["/clock"] > 0  # counted, not read


def test_a_torn_file_reads_up_to_the_tear_and_counts_what_it_read(tmp_path):
    write(tmp_path / "bag")
    mcap = tmp_path / "bag" / "bag.mcap"
    data = mcap.read_bytes()
    whole, _ = read_bag(tmp_path / "bag")
    mcap.write_bytes(data[:len(data) // 2])
    (tmp_path / "bag" / "metadata.yaml").unlink()  # as a killed recording leaves it
    half, info = read_bag(tmp_path / "bag")
    assert info["recovered"] and 0 < len(half) < len(whole)
    assert sum(info["message_counts"].values()) == len(half)
    assert {(m.topic, m.timestamp_ns) for m in half} < {(m.topic, m.timestamp_ns) for m in whole}
    mcap.write_bytes(data[:-20])  # torn in the summary, after every message
    assert len(read_bag(tmp_path / "bag")[0]) == len(whole)
