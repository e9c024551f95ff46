"""rosbag2 bags in the Jazzy default format (MCAP storage, metadata version 9), written and read with
``rosbags``; a bag cut short by SIGKILL is read back with the ``mcap`` stream reader.

Writing (:class:`BagWriter`): messages arrive already serialized (CDR, as a raw rclpy subscription hands
them over) and go straight into the bag, so recording costs a copy, not a deserialisation. Each topic's
connection records the offered QoS of its publisher. The MCAP writer of rosbags keeps at most one chunk
(1 MiB) in memory; :meth:`BagWriter.flush` closes the pending chunk early (every ``flush_interval_s``), so
after a SIGKILL everything up to the last flush is on disk. Splitting: past ``split_size_mb`` or
``split_duration_s`` the bag is closed and the next one opened as a sibling directory
``<out>_1``, ``<out>_2``, ... (each a complete bag).

Message types: ROS 2 Jazzy's own come with rosbags' type store; any other (walker_interfaces) is read
from its ``.msg`` file in its package's share directory (the ament index) when a topic of it is added,
and the MCAP schema of every topic holds the full ros2msg definition (with its dependencies), so the bag
decodes without the package. Reading registers each such type from the bag's own schema.

Reading (:func:`read_bag`): a complete bag (``metadata.yaml`` present) through rosbags' reader; without
``metadata.yaml`` (the recorder was killed) the ``.mcap`` files are read record by record with the
``mcap`` library until the truncated end. ``ros2 bag reindex <dir>`` on a full ROS install rebuilds the
metadata of such a bag as well.
"""

from __future__ import annotations

import json
import time
from collections import defaultdict
from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from msgs_py.topics import TRIAL_INFO

__all__ = ["TRIAL_INFO_KEY", "TRIAL_INFO_TOPIC", "BagMessage", "BagWriter", "message_definition", "qos_of",
           "read_bag", "read_topics", "trial_info", "trial_info_json"]

TRIAL_INFO_KEY = "intermittent_walker.trial"  # custom_data key of the trial metadata (JSON)
#: walker_interfaces/TrialInfo (its details_json the whole metadata), transient local: survives a SIGKILL.
#: Bags recorded before 2026-12-20 hold a std_msgs/String of the JSON there.
TRIAL_INFO_TOPIC = TRIAL_INFO
_ZERO = QosTime(0, 0)


def message_definition(msgtype: str) -> str:
    """The ``.msg`` text of ``msgtype`` (``pkg/msg/Name``) from its package's share directory, found
    through the ament index (AMENT_PREFIX_PATH); KeyError naming the type if it is not installed."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    pkg, kind, name = msgtype.split("/")
    try:
        path = Path(get_package_share_directory(pkg)) / kind / f"{name}.{kind}"
    except PackageNotFoundError:
        raise KeyError(f"message type {msgtype}: package {pkg} is not in the ament index "
                       "(AMENT_PREFIX_PATH)") from None
    if not path.is_file():
        raise KeyError(f"message type {msgtype}: no {path}")
    return path.read_text()


def _register(store, msgtype: str, text: str) -> None:
    """Register ``msgtype`` (and the types its definition carries along) in a rosbags type store."""
    store.register(get_types_from_msg(text, msgtype))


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
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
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
        self._conns[topic] = self._writer.add_connection(topic, msgtype, typestore=self.typestore,
                                                         offered_qos_profiles=list(qos))

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        """Register a topic (``msgtype`` like ``sensor_msgs/msg/JointState``); KeyError if the type is
        neither one of ROS 2 Jazzy's nor installed (:func:`message_definition`)."""
        if msgtype not in self.typestore.types:
            try:
                _register(self.typestore, msgtype, message_definition(msgtype))
            except KeyError as err:
                raise KeyError(f"{topic}: {err.args[0]}") from None
        self._topics[topic] = (msgtype, tuple(qos))
        self._connect(topic, msgtype, qos)

    def msgtype(self, topic: str) -> str:
        """The message type ``topic`` was added with."""
        return self._topics[topic][0]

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
    msg: object  # the deserialized message (rosbags' dataclass of the type), or its CDR bytes (raw_types)


def _bag_dirs(path: Path) -> list[Path]:
    """The bag and its split siblings (``<bag>_1``, ...), in order."""
    dirs = [path]
    k = 1
    while path.with_name(f"{path.name}_{k}").is_dir():
        dirs.append(path.with_name(f"{path.name}_{k}"))
        k += 1
    return dirs


def read_bag(path: str | Path, topics: Sequence[str] | None = None,
             raw_types: Collection[str] = ()) -> tuple[list[BagMessage], dict]:
    """All messages (optionally of ``topics``) in time order, and ``info``: the trial metadata (from the
    bag's custom data or its ``/walker/trial_info`` topic), whether it was recovered from a truncated
    file, the topics found (of the messages returned) and ``message_counts``: the number of messages of
    every topic in the bag, read or not (a topic of a type that cannot be decoded is left out of both).
    Raises FileNotFoundError for a path without a bag.

    A message of one of ``raw_types`` is left as its CDR bytes, for the caller's own codec (the report
    reads the control-rate streams with msgs_py's, about ten times faster than rosbags' deserializer):
    a Jazzy type always, one of this project's only when the bag's definition of it has the same fields
    as the installed one (else it is deserialized, as any other)."""
    path = Path(path)
    if path.is_file() and path.suffix == ".mcap":
        dirs, files = [], [path]
    else:
        if not path.is_dir():
            raise FileNotFoundError(f"{path}: no bag here")
        dirs, files = _bag_dirs(path), []
    out: list[BagMessage] = []
    info: dict = {"recovered": False, "trial": None, "message_counts": defaultdict(int)}
    store = get_typestore(Stores.ROS2_JAZZY)  # this bag's: its own types are registered from its schemas
    wanted = set(topics) if topics else None
    raw = _RawTypes(store, raw_types)
    for d in dirs:
        if (d / "metadata.yaml").is_file():
            out += _read_complete(d, wanted, info, store, raw)
        else:
            files += sorted(d.glob("*.mcap"))
            if not files:
                raise FileNotFoundError(f"{d}: neither metadata.yaml nor an .mcap file")
    for f in files:
        out += _read_stream(f, wanted, info, store, raw)
    out.sort(key=lambda m: m.timestamp_ns)
    if info["trial"] is None:
        for m in out:
            if m.topic == TRIAL_INFO_TOPIC:
                info["trial"] = json.loads(trial_info_json(m.msg))
                break
    info["topics"] = sorted({m.topic for m in out})
    info["message_counts"] = dict(sorted(info["message_counts"].items()))
    return out, info


def read_topics(path: str | Path, topics: Sequence[str] | None = None,
                raw_types: Collection[str] = ()) -> tuple[dict[str, list[tuple[int, object]]], dict]:
    """:func:`read_bag` by topic, for a reader that takes each topic on its own (the report):
    ``{topic: [(timestamp_ns, msg), ...]}``, each in time order, and the same ``info``."""
    messages, info = read_bag(path, topics, raw_types)
    by_topic: dict[str, list[tuple[int, object]]] = defaultdict(list)
    for m in messages:
        by_topic[m.topic].append((m.timestamp_ns, m.msg))
    return dict(by_topic), info


class _RawTypes:
    """Which of the requested ``raw_types`` a bag's messages may be left raw for (read_bag)."""

    def __init__(self, store, types: Collection[str]):
        self.store, self.types = store, frozenset(types)
        self._jazzy = frozenset(get_typestore(Stores.ROS2_JAZZY).types)
        self._installed = None  # a type store of the installed definitions, made when first needed

    def __contains__(self, msgtype: str) -> bool:
        """``msgtype`` (already registered in the bag's store) is wanted raw and means what it does here."""
        if msgtype not in self.types:
            return False
        if msgtype in self._jazzy:
            return True
        if self._installed is None:
            self._installed = get_typestore(Stores.ROS2_JAZZY)
        try:
            if msgtype not in self._installed.types:
                _register(self._installed, msgtype, message_definition(msgtype))
        except (KeyError, OSError):  # not installed here: the bag's own definition decodes it
            return False
        return self._installed.fielddefs[msgtype] == self.store.fielddefs[msgtype]


def _deserializer(store, msgtype: str, definition: str | None, raw: _RawTypes):
    """``deserialize(cdr)`` for ``msgtype``, registered from the bag's own ``definition`` when the store
    does not have it (or the identity, for a type read raw); None when it cannot be (the topic is then
    left out)."""
    if msgtype not in store.types:
        if not definition:
            return None
        try:
            _register(store, msgtype, definition)
        except Exception:  # rosbags raises its own errors for a definition it cannot parse
            return None
    if msgtype in raw:
        return bytes
    return lambda data: store.deserialize_cdr(data, msgtype)



def _read_complete(path: Path, wanted, info: dict, store, raw: _RawTypes) -> list[BagMessage]:
    import yaml
    from rosbags.rosbag2 import Reader

    out = []
    meta = yaml.safe_load((path / "metadata.yaml").read_text()) or {}
    custom = (meta.get("rosbag2_bagfile_information") or {}).get("custom_data") or {}
    with Reader(path) as reader:
        if TRIAL_INFO_KEY in custom and info["trial"] is None:
            info["trial"] = json.loads(custom[TRIAL_INFO_KEY])
        reads, readable = {}, []
        for c in reader.connections:
            read = _deserializer(store, c.msgtype, c.msgdef.data, raw)
            if read is None:  # a type that cannot be decoded: left out, and not counted
                continue
            reads[c.id] = read
            info["message_counts"][c.topic] += c.msgcount
            if wanted is None or c.topic in wanted or c.topic == TRIAL_INFO_TOPIC:
                readable.append(c)
        for conn, t, data in reader.messages(connections=readable):
            out.append(BagMessage(conn.topic, conn.msgtype, t, reads[conn.id](data)))
    return out


def _read_stream(path: Path, wanted, info: dict, store, raw: _RawTypes) -> list[BagMessage]:
    """A (possibly truncated) MCAP file, record by record with the ``mcap`` library."""
    from mcap.exceptions import McapError
    from mcap.stream_reader import StreamReader

    info["recovered"] = True
    out = []
    schemas, channels = {}, {}
    from mcap.records import Channel, Chunk, Message, Schema

    def handle(rec) -> None:
        if isinstance(rec, Schema):
            schemas[rec.id] = (rec.name, rec.data.decode() if rec.encoding == "ros2msg" else None)
        elif isinstance(rec, Channel):
            msgtype, definition = schemas.get(rec.schema_id, ("", None))
            channels[rec.id] = (rec.topic, msgtype, _deserializer(store, msgtype, definition, raw))
        elif isinstance(rec, Message) and rec.channel_id in channels:
            topic, msgtype, read = channels[rec.channel_id]
            if read is not None:
                info["message_counts"][topic] += 1
                if wanted is None or topic in wanted or topic == TRIAL_INFO_TOPIC:
                    out.append(BagMessage(topic, msgtype, rec.log_time, read(rec.data)))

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


def trial_info_json(msg) -> str:
    """The metadata JSON of a ``/walker/trial_info`` message: a walker_interfaces/TrialInfo's
    ``details_json``, or an older bag's std_msgs/String."""
    details = getattr(msg, "details_json", None)
    return msg.data if details is None else details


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
