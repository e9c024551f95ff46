"""The recorder writes a Jazzy-default bag (MCAP, metadata v9, QoS recorded) that independent readers open,
closes it cleanly on SIGINT, and leaves a readable file after SIGKILL.

Every test waits for what it then counts: the recorder's own counts on ``/diagnostics`` (once a second),
the reliable publisher's acknowledgements (the messages are in the recorder's queues), or the bag file
itself -- never for a time."""

import json
import os
import re
import signal
import subprocess
import sys

import pytest
import yaml
from conftest import joint_state_stamps, stop_process
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from walker_interfaces.msg import TrialInfo

from msgs_py.joints import JointSample, encode_joint_state
from msgs_py.records import WalkerState
from msgs_py.topics import CONTROL_QOS, DIAGNOSTICS, DIAGNOSTICS_QOS, STATE
from msgs_py.typed import message_class, to_msg
from trials.bag import TRIAL_INFO_TOPIC, read_bag
from trials.recorder import subscribes as recorder_subscribes
from trials.trial import trial_info_msg

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


pytestmark = pytest.mark.slow  # every test starts a recorder process


#: how the tests run the recorder: normal scheduling. What they check is the bag and the accounting; its
#: default, SCHED_IDLE, takes only CPU time nothing else wants, which a machine busy with other work does
#: not have (test_by_default_every_thread_of_the_recorder_runs_under_sched_idle checks the default)
NORMAL = ("-p", "sched_idle:=false", "-p", "nice:=0")


def start_recorder(repo_root, out, *extra, sched=NORMAL):
    return subprocess.Popen([sys.executable, "-m", "trials.recorder", "--ros-args", "-p", f"out:={out}",
                             *sched, *extra], cwd=repo_root, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


class RecorderCounts:
    """The recorder's counts as it last reported them on ``/diagnostics``: ``recorded(topic)``,
    ``lost(topic)`` (-1 before its first report of the topic)."""

    def __init__(self, ros):
        self.values: dict[str, str] = {}
        self.level, self.message = b"\x00", ""
        ros.node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on, DIAGNOSTICS_QOS)

    def _on(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.endswith("/recorder"):
                self.values = {kv.key: kv.value for kv in status.values}
                self.level, self.message = status.level, status.message

    def recorded(self, topic: str) -> int:
        return int(self.values.get(f"recorded {topic}", -1))

    def lost(self, topic: str) -> int:
        return int(self.values.get(f"lost {topic}", 0))


def all_acked(pub, timeout_s: float = 120.0) -> bool:
    """Every message of the reliable ``pub`` is acknowledged by every subscriber: in their queues. (A
    deadline, not a wait: 30 s ran out once in a fresh-clone run beside three graph trials.)"""
    return pub.wait_for_all_acked(Duration(seconds=timeout_s))


@pytest.fixture
def stream(ros):
    """``(wait_for_recorder, publish, sent, ros, wait_recorded, counts)``: /joint_states (reliable),
    /walker/state (best effort) and the trial info published to a recorder, and what it reports."""
    probe = ros.node
    pubs = {"js": probe.create_publisher(JointState, "/joint_states", RELIABLE),
            "state": probe.create_publisher(message_class(WalkerState), STATE, CONTROL_QOS),
            "info": probe.create_publisher(TrialInfo, TRIAL_INFO_TOPIC, LATCHED)}
    pubs["info"].publish(trial_info_msg(json.dumps({"robot": "synthetic", "target_speed": 0.3})))
    sent = {"js": [], "state": []}
    counts = RecorderCounts(ros)

    def wait_for_recorder(timeout=60.0):
        topics = ("/joint_states", STATE, TRIAL_INFO_TOPIC)
        return ros.spin_until(lambda: all(recorder_subscribes(probe, t) for t in topics), timeout=timeout)

    def publish(n, rate_hz=200.0, acked=True):
        """``n`` samples at about ``rate_hz`` (the stream's pace); with ``acked``, every 50 and the last
        acknowledged before going on, so the publisher's history (100) never drops one."""
        for _ in range(n):
            k = len(sent["js"])
            sec, nsec = 50 + k // 1000, (k % 1000) * 1_000_000
            pubs["js"].publish(encode_joint_state(JointSample(sec, nsec, {"left_hip": 0.001 * k},
                                                              {"left_hip": 0.0})))
            pubs["state"].publish(to_msg(WalkerState(stamp_sec=sec, stamp_nanosec=nsec, x_p_m=0.001 * k)))
            sent["js"].append((sec, nsec))
            ros.executor.spin_once(timeout_sec=1.0 / rate_hz)  # the pace, not a wait for anything
            if acked and len(sent["js"]) % 50 == 0:
                assert all_acked(pubs["js"])
        assert not acked or all_acked(pubs["js"])

    def wait_recorded(n, topic="/joint_states", timeout=60.0):
        """The recorder reports ``n`` messages of ``topic`` recorded (written to its bag)."""
        return ros.spin_until(lambda: counts.recorded(topic) >= n, timeout=timeout)

    return wait_for_recorder, publish, sent, ros, wait_recorded, counts


def test_a_recording_opens_with_rosbags_and_mcap(repo_root, tmp_path, stream):
    wait_for_recorder, publish, sent, ros, wait_recorded, counts = stream
    out = tmp_path / "bag"
    proc = start_recorder(repo_root, out)
    try:
        assert wait_for_recorder(), "the recorder did not subscribe"
        publish(300)
        assert wait_recorded(300) and wait_recorded(300, STATE), counts.values
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        stop_process(proc)
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topics["/joint_states"]["topic_metadata"]["type"] == "sensor_msgs/msg/JointState"
    assert "reliability" in str(topics[STATE]["topic_metadata"]["offered_qos_profiles"])
    # rosbags' own reader
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as reader:
        conns = [c for c in reader.connections if c.topic == "/joint_states"]
        stamps = [(m.header.stamp.sec, m.header.stamp.nanosec)
                  for c, _, raw in reader.messages(connections=conns)
                  for m in [reader.deserialize(raw, c.msgtype)]]
    assert stamps == sent["js"]  # reliable: every message, in order
    # the mcap library, independent of rosbags
    from mcap.reader import make_reader

    with (out / f"{out.name}.mcap").open("rb") as f:
        reader = make_reader(f)
        counts = {}
        for _, channel, _ in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        schemas = {c.topic: reader.get_summary().schemas[c.schema_id].name
                   for c in reader.get_summary().channels.values()}
    assert counts["/joint_states"] == 300 and counts[STATE] == 300  # a control stream: reliable, all
    assert counts[TRIAL_INFO_TOPIC] == 1 and schemas[STATE] == "walker_interfaces/msg/WalkerState"
    _, info = read_bag(out)
    assert info["trial"]["robot"] == "synthetic" and not info["recovered"]


def test_by_default_every_thread_of_the_recorder_runs_under_sched_idle(repo_root, tmp_path, ros):
    """Its DDS threads too, which run before the node sets the policy (walker_ros.realtime)."""
    proc = start_recorder(repo_root, tmp_path / "idle", sched=())
    try:
        def idle() -> bool:
            try:
                policies = {os.sched_getscheduler(int(t)) for t in os.listdir(f"/proc/{proc.pid}/task")}
            except (FileNotFoundError, ProcessLookupError):  # a thread that just ended
                return False
            return policies == {os.SCHED_IDLE}

        assert ros.spin_until(idle, timeout=120.0), "not every thread runs under SCHED_IDLE"
    finally:
        stop_process(proc)


def test_sigkill_leaves_a_readable_bag(repo_root, tmp_path, stream):
    wait_for_recorder, publish, sent, ros, wait_recorded, _ = stream
    out = tmp_path / "killed"
    proc = start_recorder(repo_root, out, "-p", "flush_interval_s:=0.2")
    try:
        assert wait_for_recorder(), "the recorder did not subscribe"
        publish(400)
        assert wait_recorded(400)

        def on_disk() -> bool:  # what a reader finds in the file now: the flushed chunks
            return joint_state_stamps(read_bag(out)[0]) == sent["js"]

        assert ros.spin_until(on_disk, timeout=30.0), "the last messages never reached the file"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        stop_process(proc)
    assert not (out / "metadata.yaml").exists()
    messages, info = read_bag(out)
    assert info["recovered"] and info["trial"]["robot"] == "synthetic"
    assert joint_state_stamps(messages) == sent["js"]  # all up to the last flush, after the last message


def test_a_recorder_that_falls_behind_counts_what_it_lost(repo_root, tmp_path, stream):
    """Frozen for longer than its queue holds (SIGSTOP; queue_depth 5), the recorder loses messages, and
    counts them from the gaps in the publisher's sequence numbers: recorded + lost = sent, exactly."""
    wait_for_recorder, publish, sent, ros, wait_recorded, counts = stream
    out = tmp_path / "behind"
    proc = start_recorder(repo_root, out, "-p", "queue_depth:=5")
    try:
        assert wait_for_recorder(), "the recorder did not subscribe"
        publish(20)
        assert wait_recorded(20)  # taken: the count starts from a message it has
        proc.send_signal(signal.SIGSTOP)
        publish(300, rate_hz=1000.0, acked=False)  # the publisher keeps 100 of them, the recorder's queue 5
        proc.send_signal(signal.SIGCONT)
        publish(20)  # acknowledged: the recorder has caught up with the publisher's history
        # every message sent is now recorded or counted lost, by the recorder's own report
        js = "/joint_states"
        accounted = lambda: counts.recorded(js) + counts.lost(js) == len(sent["js"])  # noqa: E731
        assert ros.spin_until(accounted, timeout=60.0), counts.values
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGCONT)
        stop_process(proc)
    assert proc.returncode == 0, err
    recorded = sum(m.topic == "/joint_states" for m in read_bag(out)[0])
    found = re.search(r"lost while recording .*?/joint_states (\d+)", err)
    assert found, err
    assert recorded < len(sent["js"]) and recorded + int(found.group(1)) == len(sent["js"]), err


@pytest.fixture
def small_disk(tmp_path):
    """A file system of 64 KiB of the test's own (tmpfs; root only), unmounted afterwards."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    mnt = tmp_path / "small"
    mnt.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], check=True)
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_a_full_disk_stops_the_recording_names_it_and_the_recorder_keeps_acknowledging(repo_root, small_disk,
                                                                                      stream):
    """Issue 20's full disk: the recording stops at the first write the disk refuses, ERROR on /diagnostics
    names the bag and the cause, the recorder goes on taking (and so acknowledging: a lockstep graph is not
    held back), the bag reads up to the fault, and the recorder's exit status says it ended early."""
    wait_for_recorder, publish, sent, ros, wait_recorded, counts = stream
    out = small_disk / "bag"
    proc = start_recorder(repo_root, out, "-p", "flush_interval_s:=0.2")
    try:
        assert wait_for_recorder(), "the recorder did not subscribe"
        stopped = lambda: "No space left on device" in counts.message  # noqa: E731
        while not stopped() and len(sent["js"]) < 20_000:
            publish(200)  # asserts every message acknowledged: taken from the queue, written or not
            ros.spin_until(stopped, timeout=1.5)  # its next report (once a second)
        assert stopped(), counts.values
        assert counts.level == DiagnosticStatus.ERROR and str(out) in counts.message, counts.message
        publish(200)  # still taken (acknowledged) after the fault, and counted
        assert ros.spin_until(lambda: int(counts.values.get("not recorded", 0)) >= 200, timeout=30.0), \
            counts.values
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 1, proc.stderr.read()[-2000:]
    finally:
        stop_process(proc)
    stamps = joint_state_stamps(read_bag(out)[0])
    assert len(stamps) > 100 and stamps == sent["js"][:len(stamps)]  # readable up to the fault, in order


def test_what_is_queued_at_sigint_is_recorded(repo_root, tmp_path, stream):
    """Messages that have reached the recorder's queues but not yet been taken when SIGINT comes are
    written before the bag closes (the last take runs after rclpy's context is down)."""
    wait_for_recorder, publish, sent, ros, wait_recorded, _ = stream
    out = tmp_path / "queued"
    proc = start_recorder(repo_root, out, "-p", "take_period_s:=60.0")  # only the last take takes them
    try:
        assert wait_for_recorder(), "the recorder did not subscribe"
        publish(100, rate_hz=1000.0)  # acknowledged: delivered into the queues (depth 1000)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        stop_process(proc)
    assert joint_state_stamps(read_bag(out)[0]) == sent["js"]


def test_bad_topic_parameter_is_refused(repo_root, tmp_path):
    proc = start_recorder(repo_root, tmp_path / "x", "-p", "topics:=joint_states")
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        stop_process(proc)
    assert proc.returncode == 2 and "topics" in err and "joint_states" in err


def test_an_existing_bag_is_not_overwritten(repo_root, tmp_path):
    (tmp_path / "b").mkdir()
    proc = start_recorder(repo_root, tmp_path / "b")
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        stop_process(proc)
    assert proc.returncode == 2 and "already there" in err


def test_walker_record_cli(repo_root, tmp_path, stream):
    wait_for_recorder, publish, sent, ros, wait_recorded, _ = stream
    out = tmp_path / "cli"
    proc = subprocess.Popen([sys.executable, "-m", "trials.cli", "record", "--out", str(out), "--topics",
                             "/joint_states", STATE, TRIAL_INFO_TOPIC, "--ros-args", *NORMAL], cwd=repo_root,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert wait_for_recorder(), "walker record did not subscribe"
        publish(50)
        assert wait_recorded(50)
        proc.send_signal(signal.SIGTERM)  # SIGTERM closes the bag as cleanly as Ctrl-C
        assert proc.wait(timeout=30) == 0
    finally:
        stop_process(proc)
    messages, info = read_bag(out)
    assert not info["recovered"] and set(info["topics"]) == {"/joint_states", STATE, TRIAL_INFO_TOPIC}
    assert sum(m.topic == "/joint_states" for m in messages) == 50


def test_the_first_acknowledgement_waits_until_every_publisher_of_ack_after_is_matched(tmp_path, ros):
    """A lockstep bridge holds the plant until the recorder acknowledges; with ``ack_after`` that waits
    until it is matched to every publisher of those topics, so the standing plan a planner publishes
    before the start is in the bag (it had missed it: only the start's plan, the latest, came)."""
    from rclpy.parameter import Parameter

    from msgs_py.records import WalkerPlan
    from msgs_py.topics import PLAN, PLAN_QOS
    from trials.recorder import Recorder

    state = ros.node.create_publisher(message_class(WalkerState), STATE, CONTROL_QOS)
    rec = ros.add(Recorder(context=ros.context, parameter_overrides=[
        Parameter("out", value=str(tmp_path / "bag")), Parameter("sched_idle", value=False),
        Parameter("nice", value=0), Parameter("topics", value=f"{STATE},{PLAN}"),
        Parameter("ack_after", value=f"{STATE},{PLAN}"), Parameter("discovery_period_s", value=0.05)]))
    k = iter(range(1, 10**6))

    def taken() -> bool:  # one more state sample, and whether the recorder has taken it
        n = next(k)
        state.publish(to_msg(WalkerState(stamp_sec=1, stamp_nanosec=n * 1_000_000)))
        return ros.spin_until(lambda: rec.progress.latest.get(STATE, -1) == 1_000_000_000 + n * 1_000_000,
                              timeout=10.0)

    assert ros.spin_until(lambda: STATE in rec._subs and taken(), timeout=30.0)
    assert not rec.matched() and rec.acks.sent == 0  # no plan publisher yet: no acknowledgement
    plan = ros.node.create_publisher(message_class(WalkerPlan), PLAN, PLAN_QOS)
    plan.publish(to_msg(WalkerPlan(mode=2)))  # standing, before anything subscribes the plan
    assert ros.spin_until(rec.matched, timeout=30.0)
    assert ros.spin_until(lambda: taken() and rec.acks.sent > 0, timeout=30.0)
    assert ros.spin_until(lambda: rec.recorded.get(PLAN) == 1, timeout=30.0)  # the transient-local plan


def test_the_first_acknowledgement_waits_for_a_command_from_every_source(tmp_path, ros):
    """A lockstep bridge's first period applies the answers to sample 0 it holds; the recorder does not
    acknowledge (so the bridge does not step) until it has taken one from each command source too, or the
    bag would lack what the first period applied (the replay's start-up difference)."""
    from rclpy.parameter import Parameter

    from msgs_py.joints import JointCommand, encode_joint_command
    from msgs_py.topics import COMMAND_SOURCES, JOINT_COMMANDS
    from trials.recorder import Recorder

    samples = ros.node.create_publisher(JointState, "/joint_states", CONTROL_QOS)
    commands = {source: ros.node.create_publisher(JointState, JOINT_COMMANDS, CONTROL_QOS)
                for source in COMMAND_SOURCES}
    topics = f"/joint_states,{JOINT_COMMANDS}"
    rec = ros.add(Recorder(context=ros.context, parameter_overrides=[
        Parameter("out", value=str(tmp_path / "bag")), Parameter("sched_idle", value=False),
        Parameter("nice", value=0), Parameter("topics", value=topics), Parameter("ack_after", value=topics),
        Parameter("discovery_period_s", value=0.05)]))
    sample0 = JointSample(0, 0, {"left_hip": 0.0}, {"left_hip": 0.0})

    def answered(source: str) -> JointState:
        return encode_joint_command(JointCommand(0, 0, effort={"left_hip": 0.0}, source=source))

    def republish_until(done, *answers) -> bool:  # sample 0 again (a paused bridge does), and the answers
        def once() -> bool:
            samples.publish(encode_joint_state(sample0))
            for source in answers:
                commands[source].publish(answered(source))
            return done()
        return ros.spin_until(once, timeout=30.0)

    first, second = COMMAND_SOURCES
    assert republish_until(lambda: "/joint_states" in rec.progress.latest
                           and f"{JOINT_COMMANDS} {first}" in rec.progress.latest, first)
    assert rec._subs[JOINT_COMMANDS].get_publisher_count() == 2  # matched to both sources ...
    assert not rec.matched() and rec.acks.sent == 0  # ... but has heard only one
    assert republish_until(lambda: rec.acks.sent > 0, first, second)
    assert rec.matched() and f"{JOINT_COMMANDS} {second}" in rec.progress.latest
