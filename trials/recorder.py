"""``recorder``: the walker's topics into a rosbag2 bag (MCAP, metadata version 9) via trials.bag.

Records ``topics`` (default: every walker topic, ``/joint_states``, ``/joint_commands``, ``/cmd_vel``,
``/diagnostics``, ``/clock``, ``/odom`` and ``/walker/trial_info``) as they appear: the graph is looked
up every ``discovery_period_s``, and each topic is subscribed raw (the serialized CDR goes to the bag as
is) with its publishers' QoS -- best effort when any publisher is, transient local when all are, so a
late recorder still gets the latest plan -- and a deep queue (``queue_depth``), recording that QoS in the
bag. Timestamps are the time of reception: the rmw's reception stamp (system time), or the node clock
(sim time with ``use_sim_time``) when ``take_period_s`` is 0. The trial metadata of
``/walker/trial_info`` (JSON) also goes into the bag's custom data.

From a composed graph (``walker graph --composed``), the control-rate topics of msgs_py.tap
(``/joint_states``, ``/joint_commands``, ``/walker/state``, ``/walker/phase``, ``/walker/energy``) come
in the graph's ``/walker/tap`` batches instead: the recorder takes those, writes each message under its
own topic with the time the graph took or made it, and does not subscribe the topics themselves -- a
subscriber in another process on a 1 kHz topic is a second delivery of every message, which cost the
loop about a quarter of its p99 latency. The bag is the same. A topic the recorder had subscribed before
the tap appeared is unsubscribed at the tap's first batch, and the tap's copies of what it had already
recorded are left out. The other topics are recorded directly as before.

Scheduling: every thread of the recorder runs under Linux SCHED_IDLE (``sched_idle``), so it takes only
CPU time that nothing else wants (the scheduler runs the control loop first, the moment it wakes) and
catches up from its queues. A recorder that falls further behind than its queues hold loses messages: a
gap in a topic's publication sequence numbers (one publisher, batched intake) is counted per topic
(``lost <topic>`` on ``/diagnostics``, and a warning at once and when the bag closes). Beside a lockstep
graph, which keeps every CPU busy, run it with ``sched_idle:=false`` and a niceness (``walker trial``
does).

Lockstep: the recorder reads every topic whose publishers offer reliable delivery reliably (the control
streams do, msgs_py.topics), and acknowledges on ``/walker/observed`` the sample up to which it holds
every control stream (walker_ros.observer). A lockstep sim bridge that names ``recorder`` in its
``lockstep_observers`` (``walker trial`` does) never runs more than ``observer_lead`` periods ahead, so
the publishers still hold whatever the recorder has not read: the bag has every sample, however busy the
machine. With ``ack_after`` (``walker trial`` gives its streams and ``/walker/plan``), the
first acknowledgement waits until every publisher of those topics is matched, so the plant holds until
then: a plan published before a late match would reach the bag only as the latest one.

Crash safety: SIGINT/SIGTERM close the bag (``metadata.yaml`` written); the pending chunk is flushed every
``flush_interval_s``, so after a SIGKILL everything but the last interval is readable (trials.bag). A write
the file system refuses (a full disk) stops the recording, not the recorder: ERROR on ``/diagnostics``
naming the bag and the cause, every later message still taken and acknowledged (a lockstep graph goes on)
and counted as ``not recorded``, the bag readable up to the fault, exit status 1.

    ros2 run intermittent_walker recorder --ros-args -p out:=bags/trial1
    walker record --out bags/trial1 [--topics /joint_states /walker/state]
"""

from __future__ import annotations

import contextlib
import importlib
import time
from dataclasses import dataclass

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from msgs_py.stamps import StreamProgress
from msgs_py.tap import TAP_TOPICS, TapError, unpack
from msgs_py.topics import PUBLISHERS, RECORDED, TAP
from trials.bag import TRIAL_INFO_KEY, TRIAL_INFO_TOPIC, BagWriter, qos_of, trial_info_json
from walker_config import ParamError, spec
from walker_ros.node import WalkerNode
from walker_ros.observer import ObserverAcks
from walker_ros.realtime import leave_sched_idle, set_niceness, set_sched_idle
from walker_ros.runtime import run_node

DEFAULT_TOPICS = RECORDED
NAME = "recorder"  # the node's name (what a lockstep bridge's lockstep_observers names)


@dataclass(frozen=True)
class RecorderParams:
    out: str = spec("", "", "bag directory to create; empty: bags/walker_<date>_<time>")
    topics: str = spec(",".join(DEFAULT_TOPICS), "", "comma-separated topics to record")
    split_size_mb: float = spec(0.0, "MB", "start the next bag (<out>_1, ...) past this size; 0 = never",
                                lo=0.0)
    split_duration_s: float = spec(0.0, "s", "start the next bag past this duration; 0 = never", lo=0.0)
    flush_interval_s: float = spec(1.0, "s", "put the pending chunk on disk this often (SIGKILL loses at "
                                   "most this much)", lo=0.01)
    queue_depth: int = spec(1000, "", "subscription queue per topic (no drops while the recorder catches "
                            "up)", lo=1, hi=100000)
    discovery_period_s: float = spec(0.5, "s", "how often the graph is looked up for new topics", lo=0.05)
    take_period_s: float = spec(0.01, "s", "messages are taken from the subscriptions in batches this often "
                                "(no executor wake-up per message); 0 = one callback per message", lo=0.0)
    sched_idle: bool = spec(True, "", "run every thread of the recorder under Linux SCHED_IDLE: it takes "
                            "only CPU time nothing else wants (the control loop runs first) and catches up "
                            "from its queues; false: normal scheduling at nice (for a lockstep "
                            "graph, which keeps every CPU busy: walker trial sets false and nice -5)")
    ack_after: str = spec("", "", "lockstep: comma-separated topics whose every publisher must be "
                          "matched before the first acknowledgement on /walker/observed, so what they "
                          "publish from the start is in the bag (walker trial: its streams and /walker/plan, "
                          "whose standing plan before a start a late match would miss); empty: acknowledge "
                          "at once")
    nice: int = spec(19, "", "scheduling niceness of the recorder process with sched_idle false: 19 "
                     "yields the CPU to the control loop; below 0 (privileged) it keeps up with a lockstep "
                     "graph on a loaded machine", lo=-20, hi=19)

    def __post_init__(self) -> None:
        for name in ("topics", "ack_after"):
            for t in _topic_list(getattr(self, name)):
                if not t.startswith("/"):
                    raise ParamError(f"{name}: {t!r} is not an absolute topic name")

    @property
    def topic_list(self) -> list[str]:
        return _topic_list(self.topics)


def _topic_list(topics: str) -> list[str]:
    return [t.strip() for t in topics.split(",") if t.strip()]


def subscribes(node, topic: str) -> bool:
    """Whether a recorder node (named ``recorder*``) subscribes ``topic``, as ``node`` sees the graph."""
    return any(i.node_name.startswith(NAME) for i in node.get_subscriptions_info_by_topic(topic))


def _msg_class(type_name: str):
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class Recorder(WalkerNode):
    def __init__(self, **kwargs):
        super().__init__(NAME, (RecorderParams,), **kwargs)
        p: RecorderParams = self.config[RecorderParams]
        out = p.out or time.strftime("bags/walker_%Y%m%d_%H%M%S")
        try:
            self.bag = BagWriter(out, split_size_mb=p.split_size_mb, split_duration_s=p.split_duration_s)
        except FileExistsError as err:  # refused before SCHED_IDLE: at once, however busy the machine
            raise ParamError(f"out: {err}") from err
        self._schedule(p)
        self.recorded: dict[str, int] = {}
        #: why the recording stopped ("" : it did not): the bag's file system refused a write (a full disk);
        #: from then on the recorder takes every message (acknowledging, so a lockstep graph goes on) and
        #: counts it as not recorded, reports ERROR on /diagnostics, and exits with status 1
        self.stopped = ""
        self.unrecorded = 0
        self.exit_status = 0  # walker_ros.runtime.run_node's exit status
        self.lost: dict[str, int] = {}  # per topic, messages its publisher sent that never reached the bag
        self._seq: dict[str, int] = {}  # per topic, the publication sequence number last taken
        self._shared: set[str] = set()  # topics with several publishers, whose numbers interleave
        self._subs = {}
        self._writers = {}
        self._last_ns: dict[str, int] = {}  # per topic, the time of the last message recorded directly
        self._tapped: set[str] = set()  # topics taken from a composed graph's /walker/tap
        self._wanted = p.topic_list
        # how far every control stream is in the bag, acknowledged on /walker/observed: a lockstep bridge
        # that names this recorder in lockstep_observers never runs further ahead (walker_ros.lockstep)
        self.progress = StreamProgress()
        self._ack_after = _topic_list(p.ack_after)
        self.acks = ObserverAcks(self, self.progress, ready=self.matched if self._ack_after else None)
        self.get_logger().info(f"recording into {self.bag.paths[0]}: {', '.join(self._wanted)}")
        # Batched intake: the subscriptions live on a node no executor spins, and a timer takes whatever
        # has queued up -- one wake-up per period instead of one per message (rclpy's per-callback cost is
        # most of the recorder's CPU at 1 kHz; bench/bench_graph_latency.py --record measures it).
        self._intake = rclpy.create_node("recorder_intake", context=self.context) if p.take_period_s else None
        self._discover()
        self.create_timer(p.discovery_period_s, self._discover)
        if self._intake is not None:
            self.create_timer(p.take_period_s, self._take_all)
        self.create_timer(p.flush_interval_s, lambda: self._bag_io(self.bag.flush))

    def _schedule(self, p: RecorderParams) -> None:
        """SCHED_IDLE or the niceness, on every thread: the DDS receive threads are already running."""
        if p.sched_idle:
            try:
                set_sched_idle()
                return
            except OSError as err:
                self.get_logger().warning(f"sched_idle refused by the OS ({err.strerror}); recording at "
                                          f"nice {p.nice}")
        if p.nice:
            try:
                set_niceness(p.nice)
            except OSError as err:
                self.get_logger().warning(f"nice {p.nice} refused by the OS ({err.strerror}); recording at "
                                          "the niceness it was started with")

    def _discover(self) -> None:
        for topic in [t for t in self._shared if self.count_publishers(t) == 1]:
            self._shared.discard(topic)  # one publisher again: its numbers count from the next message
            self._seq.pop(topic, None)
        types = dict(self.get_topic_names_and_types())
        if TAP not in self._subs and TAP in types and self.get_publishers_info_by_topic(TAP):
            self._take_from_tap()
        for topic in self._wanted:
            if (topic in self._subs or topic not in types or topic in self._tapped
                    or (TAP in self._subs and topic in TAP_TOPICS)):
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue
            type_name = types[topic][0]
            best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in pubs)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in pubs)
            try:
                cls = _msg_class(type_name)
                # once the recording has stopped, still subscribed: taken and acknowledged, not recorded
                self._bag_io(self.bag.add_topic, topic, type_name, [qos_of(not best_effort, latched,
                                                                          pubs[0].qos_profile.depth or 1)])
            except (ImportError, AttributeError, KeyError, ValueError) as err:
                self.get_logger().warning(f"{topic}: not recorded ({err})")
                self._subs[topic] = None
                continue
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.config[RecorderParams].queue_depth,
                             reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                             else ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                             else DurabilityPolicy.VOLATILE)
            self.recorded[topic] = 0
            owner = self._intake or self
            self._subs[topic] = owner.create_subscription(cls, topic, self._writer_for(topic), qos, raw=True)
            self.get_logger().info(f"recording {topic} [{type_name}]")

    def matched(self) -> bool:
        """Whether every topic of ``ack_after`` is subscribed (directly or through the tap) and matched to
        every publisher of it that the graph shows -- at least one, and as many as the topic contract's
        ``PUBLISHERS`` gives (``/joint_commands``: both command sources): the graph may not show the second
        yet (discovery), and its first commands were then lost (a fresh-clone CI run: the swing
        generator's first 12). And that it has taken a message from each of those publishers where a
        topic has several (a stream of ``/joint_commands`` per source): a lockstep bridge's first period
        applies the answers to sample 0 it holds, which were otherwise missing from the bag when they came
        before the recorder listened (the replay's start-up difference). Until then the recorder does not
        acknowledge, so a lockstep bridge holds the plant: a transient-local topic matched late gives only
        its latest message (the start's plan, not the standing one before it)."""
        for topic in self._ack_after:
            via = TAP if topic in self._tapped or (TAP in self._subs and topic in TAP_TOPICS) else topic
            sub = self._subs.get(via)
            least = PUBLISHERS.get(via, 1)
            if sub is None or sub.get_publisher_count() < max(least, self.count_publishers(via)):
                return False
        heard = [stream.split(" ", 1)[0] for stream in self.progress.latest]  # "topic" or "topic source"
        return all(heard.count(topic) >= least for topic, least in PUBLISHERS.items()
                   if topic in self._wanted and (topic in self._ack_after or TAP in self._ack_after))

    def _take_from_tap(self) -> None:
        """Subscribe the composed graph's tap. A topic it carries is no longer subscribed directly from
        its first batch on (until then both come in, and the tap's copies of what was already recorded
        are left out)."""
        from std_msgs.msg import UInt8MultiArray

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.config[RecorderParams].queue_depth,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        self._writers[TAP] = self._on_tap
        self._subs[TAP] = (self._intake or self).create_subscription(UInt8MultiArray, TAP, self._on_tap, qos,
                                                                      raw=True)
        self.get_logger().info(f"recording {', '.join(t for t in TAP_TOPICS if t in self._wanted)} from "
                               f"the composed graph's {TAP}")

    def _on_tap(self, data: bytes, _t_ns: int | None = None) -> None:
        try:
            topics, messages = unpack(data)
        except TapError as err:
            self.reject(TAP, err)
            return
        for topic, type_name in topics:
            if topic in self._wanted and topic not in self._tapped:
                direct = self._subs.pop(topic, None)
                if direct is not None:
                    (self._intake or self).destroy_subscription(direct)
                else:  # never recorded directly
                    self.recorded[topic] = 0  # below: best effort, depth 1
                    self._bag_io(self.bag.add_topic, topic, type_name, [qos_of(False, False, 1)])
                self._tapped.add(topic)
        for topic, t_ns, payload in messages:
            if topic in self._tapped and t_ns > self._last_ns.get(topic, -1):
                if self._write(topic, t_ns, payload):
                    self.recorded[topic] += 1
                self.progress.take(topic, payload)
        if self._intake is None:  # one callback per batch: acknowledge here (else once per take)
            self.acks.update()

    def _take_all(self) -> None:
        for topic, sub in list(self._subs.items()):
            if sub is None or self._subs.get(topic) is not sub:  # not recorded, or dropped for the tap
                continue
            write = self._writers[topic]
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    data, info = taken
                    seq = info.get("publication_sequence_number")
                    if seq:
                        self._count_lost(topic, seq)
                    write(data, info.get("received_timestamp") or self.get_clock().now().nanoseconds)
        self.acks.update()

    def _count_lost(self, topic: str, seq: int) -> None:
        """Count a gap in a topic's publication sequence numbers as messages lost: its queue (or the
        publisher's history, for the tap) overflowed while the recorder had no CPU. A gap counts only
        while the topic has one publisher (with several, their numbers interleave); a number that goes
        back is a restarted publisher."""
        last, self._seq[topic] = self._seq.get(topic), seq
        if last is None or seq <= last + 1 or topic in self._shared:
            return
        if self.count_publishers(topic) != 1:
            self._shared.add(topic)
            return
        self.lost[topic] = self.lost.get(topic, 0) + seq - last - 1
        self.get_logger().warning(
            f"{topic}: {seq - last - 1} messages lost: the recorder fell behind its queue; give it more CPU "
            "(-p sched_idle:=false, a lower nice) or a deeper queue_depth", throttle_duration_sec=5.0)

    def _writer_for(self, topic: str):
        def on_message(data: bytes, t_ns: int | None = None) -> None:
            t_ns = self.get_clock().now().nanoseconds if t_ns is None else t_ns
            if self._write(topic, t_ns, data):
                self.recorded[topic] += 1
            self._last_ns[topic] = t_ns
            self.progress.take(topic, data)
            if self._intake is None:  # one callback per message: acknowledge here (else once per take)
                self.acks.update()
            if topic == TRIAL_INFO_TOPIC:
                msg = self.bag.typestore.deserialize_cdr(data, self.bag.msgtype(topic))
                self.bag.custom_data[TRIAL_INFO_KEY] = trial_info_json(msg)
        self._writers[topic] = on_message
        return on_message

    # -- the bag's I/O: a refused write stops the recording, nothing else -----------------------------
    def _bag_io(self, call, *args) -> bool:
        """``call(*args)`` (a method of the bag); False once the recording has stopped, this call's refused
        write included."""
        if self.stopped:
            return False
        try:
            call(*args)
            return True
        except OSError as err:
            self._stop(err)
            return False

    def _write(self, topic: str, t_ns: int, data: bytes) -> bool:
        """Write one message; False (counted as not recorded) once the recording has stopped."""
        if self._bag_io(self.bag.write, topic, t_ns, data):
            return True
        self.unrecorded += 1
        return False

    def _stop(self, err: OSError) -> None:
        """The file system refused a write (ENOSPC: the disk is full; EIO, EDQUOT, ...): stop recording,
        say so at once, and exit with status 1 when stopped."""
        if self.stopped:
            return
        self.stopped = f"{self.bag.paths[-1]}: {err.strerror or err}"
        self.exit_status = 1
        self.get_logger().error(
            f"recording stopped: {self.stopped}; the bag holds what reached the disk before (it reads "
            "without metadata.yaml: trials.bag), and the rest of the trial goes on unrecorded")
        self.publish_diagnostics()

    def diagnostic_summary(self) -> tuple[bytes, str]:
        if self.stopped:
            return DiagnosticStatus.ERROR, f"recording stopped: {self.stopped}"
        return super().diagnostic_summary()

    def diagnostic_values(self) -> dict[str, str]:
        values = {"bag": str(self.bag.paths[-1]), "messages": str(self.bag.messages),
                  "from the tap": ", ".join(sorted(self._tapped)) or "none",
                  "recording stopped": self.stopped or "no", "not recorded": str(self.unrecorded)}
        values.update({f"recorded {t}": str(n) for t, n in sorted(self.recorded.items())})
        values.update({f"lost {t}": str(n) for t, n in sorted(self.lost.items())})
        return values

    def destroy_node(self) -> None:
        # closing the bag is not background work: under SCHED_IDLE, on a machine whose CPUs are all busy,
        # the recorder would get next to no CPU time to take its queues and write the metadata
        with contextlib.suppress(OSError):
            leave_sched_idle()
        if self._intake is not None:
            with contextlib.suppress(Exception):  # the context may be shut down already (Ctrl-C)
                self._take_all()
            self._intake.destroy_node()
        try:
            self.bag.close()
        except OSError as err:  # the footer and metadata.yaml did not fit: the chunks before them still read
            self._stop(err)
        if self.stopped:
            self.get_logger().error(f"recording stopped early: {self.stopped}; {self.bag.messages} messages "
                                    f"before it, {self.unrecorded} not recorded after")
        else:
            self.get_logger().info(f"closed {', '.join(map(str, self.bag.paths))}: {self.bag.messages} "
                                   "messages")
        if self.lost:
            self.get_logger().warning("lost while recording (the recorder fell behind): "
                                      + ", ".join(f"{t} {n}" for t, n in sorted(self.lost.items())))
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(Recorder, args)  # Ctrl-C stops it between two writes (rclpy_session)


if __name__ == "__main__":
    raise SystemExit(main())
