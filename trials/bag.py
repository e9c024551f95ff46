"""rosbag2 bags in the Jazzy default format (MCAP storage, metadata version 9), written and read with
``rosbags``; a bag cut short by SIGKILL is read back with the ``mcap`` stream reader.

Writing (:class:`BagWriter`): messages arrive already serialized (CDR, as a raw rclpy subscription hands
them over) and go straight into the bag, so recording costs a copy, not a deserialisation. Each topic's
connection records the offered QoS of its publisher. The MCAP writer of rosbags keeps at most one chunk
(1 MiB) in memory; :meth:`BagWriter.flush` closes the pending chunk early (every ``flush_interval_s``), so
after a SIGKILL everything up to the last flush is on disk. Splitting: past ``split_size_mb`` or
``split_duration_s`` the bag is closed and the next one opened as a sibling directory
``<out>_1``, ``<out>_2``, ... (each a complete bag).

Reading (:func:`read_bag`): a complete bag (``metadata.yaml`` present) through rosbags' reader; without
``metadata.yaml`` (the recorder was killed) the ``.mcap`` files are read record by record with the
``mcap`` library until the truncated end. ``ros2 bag reindex <dir>`` on a full ROS install rebuilds the
metadata of such a bag as well.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from msgs_py.topics import TRIAL_INFO

__all__ = ["TRIAL_INFO_KEY", "TRIAL_INFO_TOPIC", "TYPESTORE", "BagMessage", "BagWriter", "qos_of", "read_bag",
           "trial_info"]

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
TRIAL_INFO_KEY = "intermittent_walker.trial"  # custom_data key of the trial metadata (JSON)
TRIAL_INFO_TOPIC = TRIAL_INFO  # std_msgs/String JSON, transient local: survives a SIGKILL
_ZERO = QosTime(0, 0)


def qos_of(reliable: bool, transient_local: bool, depth: int = 1) -> Qos:
    """A rosbags QoS profile (what ``metadata.yaml`` lists as ``offered_qos_profiles``)."""
    reliability = QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT
    return Qos(QosHistory.KEEP_LAST, depth, reliability,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE, _ZERO, _ZERO,
               QosLiveliness.AUTOMATIC, _ZERO, False)


class BagWriter:
    """One recording, possibly split into several bags. Not thread-safe: call from one thread."""

    def __init__(self, path: str | Path, *, split_size_mb: float = 0.0, split_duration_s: float = 0.0,
                 custom_data: dict[str, str] | None = None):
        self.base = Path(path)
        self.split_size_b = int(split_size_mb * 1e6)
        self.split_duration_ns = int(split_duration_s * 1e9)
        self.custom_data = dict(custom_data or {})
        self.paths: list[Path] = []
        self._topics: dict[str, tuple[str, Sequence[Qos]]] = {}
        self._conns: dict[str, object] = {}
        self._writer: Writer | None = None
        self._bytes = 0
        self._first_ns: int | None = None
        self.messages = 0
        self._open()

    def _open(self) -> None:
        path = self.base if not self.paths else self.base.with_name(f"{self.base.name}_{len(self.paths)}")
        if path.exists():
            raise FileExistsError(f"{path}: a bag is already there (choose another --out)")
        path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self.paths.append(path)
        self._conns = {}
        self._bytes, self._first_ns = 0, None
        for topic, (msgtype, qos) in self._topics.items():
            self._connect(topic, msgtype, qos)

    def _connect(self, topic: str, msgtype: str, qos: Sequence[Qos]) -> None:
        self._conns[topic] = self._writer.add_connection(topic, msgtype, typestore=TYPESTORE,
                                                         offered_qos_profiles=list(qos))

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        """Register a topic (``msgtype`` like ``sensor_msgs/msg/JointState``); KeyError if the type is
        not one of ROS 2 Jazzy's."""
        if msgtype not in TYPESTORE.types:
            raise KeyError(f"{topic}: message type {msgtype} is not in the ROS 2 Jazzy type store")
        self._topics[topic] = (msgtype, tuple(qos))
        self._connect(topic, msgtype, qos)

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        if self._first_ns is None:
            self._first_ns = timestamp_ns
        elif ((self.split_size_b and self._bytes >= self.split_size_b)
              or (self.split_duration_ns and timestamp_ns - self._first_ns >= self.split_duration_ns)):
            self._close_current()
            self._open()
            self._first_ns = timestamp_ns
        self._writer.write(self._conns[topic], timestamp_ns, data)
        self._bytes += len(data)
        self.messages += 1

    def flush(self) -> None:
        """Put the pending chunk on disk now (rosbags' MCAP storage otherwise waits for 1 MiB)."""
        storage = getattr(self._writer, "storage", None)
        if storage is not None and getattr(storage, "chunk", None) is not None and storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()

    def _close_current(self) -> None:
        for key, value in self.custom_data.items():
            self._writer.set_custom_data(key, value)
        self._writer.close()

    def close(self) -> None:
        if self._writer is not None:
            self._close_current()
            self._writer = None


@dataclass(frozen=True)
class BagMessage:
    topic: str
    msgtype: str
    timestamp_ns: int
    msg: object  # the deserialized message (rosbags' dataclass of the type)


def _bag_dirs(path: Path) -> list[Path]:
    """The bag and its split siblings (``<bag>_1``, ...), in order."""
    dirs = [path]
    k = 1
    while path.with_name(f"{path.name}_{k}").is_dir():
        dirs.append(path.with_name(f"{path.name}_{k}"))
        k += 1
    return dirs


def read_bag(path: str | Path, topics: Sequence[str] | None = None) -> tuple[list[BagMessage], dict]:
    """All messages (optionally of ``topics``) in time order, and ``info``: the trial metadata (from the
    bag's custom data or its ``/walker/trial_info`` topic), whether it was recovered from a truncated
    file, and the topics found. Raises FileNotFoundError for a path without a bag."""
    path = Path(path)
    if path.is_file() and path.suffix == ".mcap":
        dirs, files = [], [path]
    else:
        if not path.is_dir():
            raise FileNotFoundError(f"{path}: no bag here")
        dirs, files = _bag_dirs(path), []
    out: list[BagMessage] = []
    info: dict = {"recovered": False, "trial": None}
    wanted = set(topics) if topics else None
    for d in dirs:
        if (d / "metadata.yaml").is_file():
            out += _read_complete(d, wanted, info)
        else:
            files += sorted(d.glob("*.mcap"))
            if not files:
                raise FileNotFoundError(f"{d}: neither metadata.yaml nor an .mcap file")
    for f in files:
        out += _read_stream(f, wanted, info)
    out.sort(key=lambda m: m.timestamp_ns)
    if info["trial"] is None:
        for m in out:
            if m.topic == TRIAL_INFO_TOPIC:
                info["trial"] = json.loads(m.msg.data)
                break
    info["topics"] = sorted({m.topic for m in out})
    return out, info



def _read_complete(path: Path, wanted, info: dict) -> list[BagMessage]:
    import yaml
    from rosbags.rosbag2 import Reader

    out = []
    meta = yaml.safe_load((path / "metadata.yaml").read_text()) or {}
    custom = (meta.get("rosbag2_bagfile_information") or {}).get("custom_data") or {}
    with Reader(path) as reader:
        if TRIAL_INFO_KEY in custom and info["trial"] is None:
            info["trial"] = json.loads(custom[TRIAL_INFO_KEY])
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted
                 or c.topic == TRIAL_INFO_TOPIC]
        for conn, t, raw in reader.messages(connections=conns):
            out.append(BagMessage(conn.topic, conn.msgtype, t, TYPESTORE.deserialize_cdr(raw, conn.msgtype)))
    return out


def _read_stream(path: Path, wanted, info: dict) -> list[BagMessage]:
    """A (possibly truncated) MCAP file, record by record with the ``mcap`` library."""
    from mcap.exceptions import McapError
    from mcap.stream_reader import StreamReader

    info["recovered"] = True
    out = []
    schemas, channels = {}, {}
    from mcap.records import Channel, Chunk, Message, Schema

    def handle(rec) -> None:
        if isinstance(rec, Schema):
            schemas[rec.id] = rec.name
        elif isinstance(rec, Channel):
            channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ""))
        elif isinstance(rec, Message) and rec.channel_id in channels:
            topic, msgtype = channels[rec.channel_id]
            if wanted is None or topic in wanted or topic == TRIAL_INFO_TOPIC:
                out.append(BagMessage(topic, msgtype, rec.log_time,
                                      TYPESTORE.deserialize_cdr(rec.data, msgtype)))

    with path.open("rb") as f:
        try:
            for rec in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                if not isinstance(rec, Chunk):
                    handle(rec)
        except (McapError, EOFError, ValueError, OSError):
            pass  # the truncated end of a killed recording
    return out


def iter_topics(messages: Sequence[BagMessage], topic: str) -> Iterator[BagMessage]:
    return (m for m in messages if m.topic == topic)


def trial_info(**fields) -> str:
    """The trial metadata as JSON, with the package version, git revision and start time."""
    import subprocess
    from importlib.metadata import PackageNotFoundError, version

    try:
        pkg = version("intermittent_walker")
    except PackageNotFoundError:
        pkg = "unknown"
    root = Path(__file__).resolve().parents[1]
    rev = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                         text=True).stdout.strip() or "unknown"
    return json.dumps({"package_version": pkg, "git_revision": rev,
                       "start_time": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **fields})
