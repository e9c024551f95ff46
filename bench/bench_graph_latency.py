"""Benchmark: sensor -> command latency through the node graph, against a DDS relay floor.

A fake bridge in this process publishes ``/joint_states`` (a robot standing on both feet, legs apart, so
the graph plans a step and the kick controller answers every sample) at 500 Hz and 1 kHz, and times the
first ``/joint_commands`` message answering each sample against that sample's stamp. The chain is four
hops: bridge -> state_estimator -> phase_detector -> kick_controller and swing_generator (each acts on a
state together with its phase) -> bridge. The floor is three hops through two relay processes that only
copy a ``JointState`` on (raw, no deserialisation). The fake bridge and the relays spin the nodes'
executor (walker_ros.runtime.make_executor: the EventsExecutor, or ``WALKER_EXECUTOR=single``). Modes:
the graph as separate processes, and ``--composed``, each also with the real-time options (``_rt``:
SCHED_FIFO 20 on every thread, mlockall, gc.freeze).

Prints what it measured (p50 / p99 / max latency, late samples = latency over one period, samples lost);
it is a figure, not a pass/fail test. Goals from issue 3: multi-process p99 <= one period at 500 Hz,
composed at 1 kHz with < 0.1 % late.

    python bench/bench_graph_latency.py [--duration 60] [--rates 500 1000] [--modes ...] [--graph-wrap CMD]
                                        [--record [--pairs N] [--interleave]
                                         [--recorder-param NAME:=VALUE ...] [--recorder-wrap CMD]
                                         [--null-recorder]] [--json]

``--record`` runs each graph mode again with the recorder (trials.recorder) taking every default topic
into a bag, and prints the p99 cost of recording (issue 5 goal: < 5 %) and how many samples it kept;
``--pairs N`` alternates N such (plain, recorded) pairs per mode and prints the median cost and its range,
and the cost on the pooled samples (every plain run's latencies against every recorded run's) with a 90 %
bootstrap interval over the pairs (``recording_cost`` in the JSON, with the ``recorder`` it ran:
``--recorder-param`` passes a parameter to the recorder, e.g. ``nice:=0``; ``--recorder-wrap`` runs it
under a command, e.g. ``'chrt --idle 0'``; ``--null-recorder`` puts in its place a node that subscribes
what the recorder would and drops what it takes, so the graph's cost of being listened to shows apart from the
recorder's own work). ``--interleave`` makes the pairs windows of ``--duration`` within one run of the
graph and one fake bridge, the recorder started and stopped between them (P R R P P R ...; the windows
begin 3 s after the recorder has subscribed or exited): separate runs differ by more than recording costs
(where the processes land on the CPUs, how soon they discover each other), which windows of one run share.
``--graph-wrap CMD`` starts the graph and the floor's relays under a command: bench/two_hosts.py runs this
bench on "the robot" with the graph on "the workstation", across a link.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import shlex
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from msgs_py.joints import JointSample, encode_joint_state  # noqa: E402
from msgs_py.tap import TAP, TAP_TOPICS  # noqa: E402
from msgs_py.topics import CONTROL_QOS, JOINT_COMMANDS, JOINT_STATES  # noqa: E402
from trials.recorder import subscribes as recorder_subscribes  # noqa: E402
from walker_ros.processes import ProcessGroup  # noqa: E402
from walker_ros.runtime import make_executor  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: a JointState's header stamp in its CDR bytes: int32 sec, uint32 nanosec after the 4-byte encapsulation
#: (little endian, as every publisher on this machine writes it)
_STAMP = struct.Struct("<iI")
#: the real-time options of the "_rt" modes (walker_ros/realtime.py); refusals are logged by the nodes
RT_OPTIONS = ("rt_priority:=20", "mlockall:=true", "gc_freeze:=true")
MODES = ("floor", "separate", "separate_rt", "composed", "composed_rt")
#: run only when named: the composed graph with its nodes exchanging the walker topics over DDS
EXTRA_MODES = ("composed_dds",)
STOP_GRACE_S = 15.0  # SIGINT to a benched process, then SIGTERM/SIGKILL (walker_ros.processes)
SETTLE_S = 3.0  # --interleave: seconds between a recorder's start or stop and the next window
BOOTSTRAP = 1000  # resamplings of the pairs for the pooled recording cost's interval
STANDING = {"boom_x": 0.0, "boom_z": 0.45, "boom_pitch": 0.0, "left_hip": 0.33, "right_hip": -0.33,
            "left_leg": 0.0, "right_leg": 0.0, "left_spring": 0.01, "right_spring": 0.01}
#: the end of the helper scripts below: spin the script's ``node`` until SIGINT, then shut down
_SPIN = """
ex = make_executor(); ex.add_node(node)
try:
    spin_until_shutdown(ex)
except BaseException:
    pass
finally:
    rclpy.try_shutdown()
"""
RELAY = """
import os, sys, rclpy
from sensor_msgs.msg import JointState
from msgs_py.topics import CONTROL_QOS
from walker_ros.runtime import make_executor, spin_until_shutdown
rclpy.init()
node = rclpy.create_node(sys.argv[3])
pub = node.create_publisher(JointState, sys.argv[2], CONTROL_QOS)
node.create_subscription(JointState, sys.argv[1], pub.publish, CONTROL_QOS, raw=True)
""" + _SPIN

#: --null-recorder: a node named like the recorder that subscribes (raw) the topics the recorder takes at
#: the control rate -- the composed graph's tap, or a separate graph's topics themselves -- and drops what
#: it takes: what the graph pays for being listened to, apart from the recorder's own work
NULL_RECORDER = """
import sys, rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt8MultiArray
from msgs_py.tap import TAP, TAP_QOS, TAP_TOPICS
from walker_ros.runtime import make_executor, spin_until_shutdown
from trials.recorder import _msg_class
rclpy.init()
node = rclpy.create_node("recorder_null")
deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
for topic in sys.argv[1:]:
    cls = UInt8MultiArray if topic == TAP else _msg_class(TAP_TOPICS[topic])
    node.create_subscription(cls, topic, lambda m: None, TAP_QOS if topic == TAP else deep, raw=True)
""" + _SPIN


def _start(group: ProcessGroup, cmd: list[str]) -> subprocess.Popen:
    return group.start(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _stats(lat: np.ndarray, sent: int, rate_hz: float) -> dict:
    """p50 / p99 / max latency (ms), late (over one period) and lost (never answered) samples (%)."""
    if len(lat) == 0:
        return {"rate_hz": rate_hz, "sent": sent, "received": 0}
    return {"rate_hz": rate_hz, "sent": sent, "received": len(lat),
            "lost_pct": round(100.0 * max(sent - len(lat), 0) / max(sent, 1), 3),
            "p50_ms": round(float(np.percentile(lat, 50)) * 1e3, 3),
            "p99_ms": round(float(np.percentile(lat, 99)) * 1e3, 3),
            "max_ms": round(float(lat.max()) * 1e3, 3),
            "late_pct": round(100.0 * float(np.mean(lat > 1.0 / rate_hz)), 3), "_latencies": lat}


def measure(out_topic: str, in_topic: str, rate_hz: float, duration_s: float, warmup_s: float = 3.0,
            schedule: Callable[[], object] | None = None) -> dict:
    """Publish joint states on ``out_topic`` at ``rate_hz``; time what comes back on ``in_topic``.

    With ``schedule``, measure for as long as it runs (in a thread, after the warm-up) instead of
    ``duration_s``; the row then also holds every sample's stamp (``_sent``, ns) and the stamps of the
    answered ones (``_stamps``, with ``_latencies`` in the same order), to be cut into its windows."""
    context = rclpy.Context()
    rclpy.init(args=[], context=context)  # not sys.argv, where a NAME:=VALUE reads as a remap rule
    node = rclpy.create_node("bench_bridge", context=context)
    pub = node.create_publisher(JointState, out_topic, CONTROL_QOS)
    clock = node.get_clock()
    first_reply: dict[int, float] = {}  # sample stamp (ns) -> latency (s) of its first answer
    sent: list[int] = []  # the stamps of the samples sent while measuring
    measuring = threading.Event()

    def on_reply(data: bytes) -> None:  # raw: the header's stamp, without deserialising the message
        if measuring.is_set():
            sec, nanosec = _STAMP.unpack_from(data, 4)
            stamp = sec * 1_000_000_000 + nanosec
            first_reply.setdefault(stamp, (clock.now().nanoseconds - stamp) * 1e-9)

    def tick() -> None:
        now = clock.now().nanoseconds
        pub.publish(encode_joint_state(JointSample(now // 1_000_000_000, now % 1_000_000_000, STANDING,
                                                   {k: 0.0 for k in STANDING})))
        if measuring.is_set():
            sent.append(now)

    node.create_subscription(JointState, in_topic, on_reply, CONTROL_QOS, raw=True)
    node.create_timer(1.0 / rate_hz, tick)
    executor = make_executor(context=context)
    executor.add_node(node)
    gc.collect()
    gc.freeze()  # the fake bridge's own garbage collections are not the graph's latency
    try:
        end = time.monotonic() + warmup_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        measuring.set()
        if schedule is None:
            end = time.monotonic() + duration_s
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
        else:
            failure: list[BaseException] = []
            thread = threading.Thread(target=_catching(schedule, failure), name="schedule")
            thread.start()
            while thread.is_alive():
                executor.spin_once(timeout_sec=0.01)
            if failure:
                raise failure[0]
        measuring.clear()
    finally:
        gc.unfreeze()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    row = _stats(np.array(list(first_reply.values())), len(sent), rate_hz)
    if schedule is not None:
        row.update(_sent=np.array(sent), _stamps=np.array(list(first_reply)))
    return row


def _catching(fn: Callable[[], object], failure: list[BaseException]) -> Callable[[], None]:
    def target() -> None:
        try:
            fn()
        except BaseException as err:  # handed to the measuring thread, which raises it
            failure.append(err)
    return target


def _wait_for_recorder(topic: str, timeout_s: float = 30.0, node=None) -> None:
    """Until a node named ``recorder*`` subscribes ``topic`` (RuntimeError after ``timeout_s``), as
    ``node`` sees the graph (default: a probe node of its own)."""
    if node is None:
        context = rclpy.Context()
        rclpy.init(args=[], context=context)  # not sys.argv, where a NAME:=VALUE reads as a remap rule
        probe = rclpy.create_node("bench_probe", context=context)
        try:
            return _wait_for_recorder(topic, timeout_s, probe)
        finally:
            probe.destroy_node()
            rclpy.try_shutdown(context=context)
    deadline = time.monotonic() + timeout_s
    while not recorder_subscribes(node, topic):
        if time.monotonic() > deadline:
            raise RuntimeError(f"the recorder did not subscribe {topic} within {timeout_s:.0f} s")
        time.sleep(0.1)


def _graph_procs(group: ProcessGroup, mode: str, wrap: tuple[str, ...] = ()) -> tuple[str, str]:
    """Start ``mode``'s processes (the relays, or ``walker graph``) in ``group``, each under the command
    ``wrap`` (--graph-wrap); (bridge out, bridge in)."""
    if mode == "floor":
        _start(group, [*wrap, sys.executable, "-c", RELAY, "/bench/a", "/bench/b", "relay_a"])
        _start(group, [*wrap, sys.executable, "-c", RELAY, "/bench/b", "/bench/c", "relay_b"])
        return "/bench/a", "/bench/c"
    cmd = [sys.executable, "-m", "trials.cli", "graph"]
    if mode.startswith("composed"):
        cmd.append("--composed")
    if mode == "composed_dds":
        cmd.append("--no-intra-process")
    if mode.endswith("_rt"):
        cmd += ["--ros-args", *(a for opt in RT_OPTIONS for a in ("-p", opt))]
    _start(group, [*wrap, *cmd])
    return JOINT_STATES, JOINT_COMMANDS


def _tapped(mode: str) -> bool:
    """Whether ``mode``'s graph is recorded through its tap (msgs_py.tap) rather than directly."""
    return mode.startswith("composed") and mode != "composed_dds"


def _start_recorder(group: ProcessGroup, mode: str, recorder_params: tuple[str, ...],
                    recorder_wrap: tuple[str, ...],
                    null_recorder: bool) -> tuple[subprocess.Popen, Path | None]:
    """Start the recorder (trials.recorder, every default topic, as in a walker trial, into a temporary
    bag) or the null recorder in ``group``; (its process, the bag or None)."""
    import tempfile

    if null_recorder:
        cmd, bag_dir = [sys.executable, "-c", NULL_RECORDER, *((TAP,) if _tapped(mode) else TAP_TOPICS)], None
    else:
        bag_dir = Path(tempfile.mkdtemp(prefix="bench_rec_")) / "bag"
        cmd = [sys.executable, "-m", "trials.recorder", "--ros-args", "-p", f"out:={bag_dir}",
               *(a for param in recorder_params for a in ("-p", param))]
    return _start(group, [*recorder_wrap, *cmd]), bag_dir


def _recorded_joint_states(bag_dir: Path | None) -> int | None:
    """How many /joint_states the bag holds (None for the null recorder); the bag is removed. A bag that
    cannot be read is kept, named on stderr, and counts -1."""
    if bag_dir is None:
        return None
    import shutil

    from msgs_py.topics import JOINT_STATES
    from trials.bag import read_bag

    try:
        messages, _ = read_bag(bag_dir, [JOINT_STATES])
    except Exception as err:  # a finding, not a reason to lose the run's measurements
        print(f"bench: the recorder's bag {bag_dir} cannot be read ({type(err).__name__}: {err}); kept",
              file=sys.stderr, flush=True)
        return -1
    shutil.rmtree(bag_dir.parent, ignore_errors=True)
    return len(messages)


def run(mode: str, rate_hz: float, duration_s: float, record: bool = False,
        recorder_params: tuple[str, ...] = (), recorder_wrap: tuple[str, ...] = (),
        null_recorder: bool = False, graph_wrap: tuple[str, ...] = ()) -> dict:
    bag_dir = None
    with ProcessGroup(grace_s=STOP_GRACE_S) as group:  # the graph (and the recorder) stopped on the way out
        topics = _graph_procs(group, mode, graph_wrap)
        if record:
            _, bag_dir = _start_recorder(group, mode, recorder_params, recorder_wrap, null_recorder)
        time.sleep(4.0)  # let the processes start and discover each other
        if record:  # and the recorder take its control-rate topics: its start-up is not recording's cost
            _wait_for_recorder(TAP if _tapped(mode) else JOINT_STATES)
        row = {"mode": mode + ("+record" if record else ""), **measure(*topics, rate_hz, duration_s)}
    kept = _recorded_joint_states(bag_dir)
    if kept is not None:
        row["recorded_joint_states"] = kept
    return row


def run_interleaved(mode: str, rate_hz: float, window_s: float, pairs: int,
                    recorder_params: tuple[str, ...] = (), recorder_wrap: tuple[str, ...] = (),
                    null_recorder: bool = False, settle_s: float = SETTLE_S) -> list[tuple[dict, dict]]:
    """``pairs`` (plain, recorded) windows of ``window_s`` in one run of ``mode``'s graph and one fake
    bridge, the recorder started before and stopped after each stretch of recorded windows, in the order
    P R R P P R R P ...; each window begins ``settle_s`` after the recorder has subscribed or exited, so
    its start-up and the closing of its bag are not in any window. One graph and one bridge for all the
    windows: the run-to-run differences of separate runs (where the processes land, how quickly they
    discover each other) are not in the comparison."""
    group = ProcessGroup(grace_s=STOP_GRACE_S)
    order = [(False, True) if k % 2 == 0 else (True, False) for k in range(pairs)]  # P R, R P, P R, ...
    windows: list[tuple[bool, int, int, int | None]] = []  # (recorded, start ns, end ns, kept)

    def schedule() -> None:
        context = rclpy.Context()
        rclpy.init(args=[], context=context)
        probe = rclpy.create_node("bench_probe", context=context)
        running = None  # (the recorder's process, its bag, the index of its first window)

        def stop_recorder() -> None:  # and give its windows the count its bag kept
            recorder, bag_dir, first = running
            group.stop([recorder])
            kept = _recorded_joint_states(bag_dir)
            windows[first:] = [w[:3] + (kept,) for w in windows[first:]]

        try:
            for recorded in [w for pair in order for w in pair]:
                if recorded and running is None:
                    running = (*_start_recorder(group, mode, recorder_params, recorder_wrap,
                                                null_recorder), len(windows))
                    _wait_for_recorder(TAP if _tapped(mode) else JOINT_STATES, node=probe)
                    time.sleep(settle_s)
                elif not recorded and running is not None:
                    stop_recorder()
                    running = None
                    time.sleep(settle_s)
                start = time.time_ns()
                time.sleep(window_s)
                windows.append((recorded, start, time.time_ns(), None))
        finally:
            if running is not None:
                stop_recorder()
            probe.destroy_node()
            rclpy.try_shutdown(context=context)

    with group:  # the graph stopped on the way out
        topics = _graph_procs(group, mode)
        time.sleep(4.0)  # let the graph start and discover the bridge
        whole = measure(*topics, rate_hz, 0.0, schedule=schedule)
    rows = []
    for recorded, start, end, kept in windows:
        sent = int(np.count_nonzero((whole["_sent"] >= start) & (whole["_sent"] < end)))
        inside = (whole["_stamps"] >= start) & (whole["_stamps"] < end)
        row = {"mode": mode + ("+record" if recorded else ""), "window_s": window_s,
               **_stats(whole["_latencies"][inside], sent, rate_hz)}
        if kept is not None:
            row["recorded_joint_states"] = kept  # over the recorder's whole run, its windows and settling
        rows.append(row)
    return [(rows[i], rows[i + 1]) if not windows[i][0] else (rows[i + 1], rows[i])
            for i in range(0, len(rows) - 1, 2)]


def _cost_summary(mode: str, rate: float, pairs: list[tuple[dict, dict]]) -> dict:
    """The p99 cost of recording over alternating (plain, recorded) pairs, since one pair alone moves by
    tens of percent on a shared machine: the median of the pairs' costs and their range, and the cost on
    the pooled samples (all plain runs' latencies against all recorded runs') with a 90 % bootstrap
    interval over the pairs."""
    costs = [100 * (r["p99_ms"] / p["p99_ms"] - 1) for p, r in pairs if p.get("p99_ms") and r.get("p99_ms")]
    out = {"mode": mode, "rate_hz": rate, "pairs": len(pairs),
           "p99_plain_ms_median": round(float(np.median([p.get("p99_ms", np.nan) for p, _ in pairs])), 3),
           "p99_recorded_ms_median": round(float(np.median([r.get("p99_ms", np.nan) for _, r in pairs])), 3)}
    if costs:
        out.update(cost_pct_median=round(float(np.median(costs)), 1), cost_pct_min=round(min(costs), 1),
                   cost_pct_max=round(max(costs), 1))
    runs = [(p["_latencies"], r["_latencies"]) for p, r in pairs
            if len(p.get("_latencies", ())) and len(r.get("_latencies", ()))]
    if runs:
        def pooled_p99(idx) -> tuple[float, float]:
            return tuple(float(np.percentile(np.concatenate([runs[i][k] for i in idx]), 99)) for k in (0, 1))

        def cost(p99s: tuple[float, float]) -> float:
            return 100 * (p99s[1] / p99s[0] - 1)

        rng = np.random.default_rng(0)
        boot = [cost(pooled_p99(rng.integers(0, len(runs), len(runs)))) for _ in range(BOOTSTRAP)]
        plain, recorded = pooled_p99(range(len(runs)))
        out.update(p99_plain_ms_pooled=round(plain * 1e3, 3), p99_recorded_ms_pooled=round(recorded * 1e3, 3),
                   cost_pct_pooled=round(cost((plain, recorded)), 1),
                   cost_pct_pooled_90ci=[round(float(np.percentile(boot, 5)), 1),
                                         round(float(np.percentile(boot, 95)), 1)])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="measured seconds per case (default 60)")
    ap.add_argument("--rates", type=float, nargs="+", default=[500.0, 1000.0])
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES + EXTRA_MODES,
                    help="_rt: with " + " ".join(RT_OPTIONS) + "; composed_dds (only when named): composed "
                         "with --no-intra-process")
    ap.add_argument("--record", action="store_true",
                    help="run every graph mode twice, without and with the recorder, and give the p99 cost")
    ap.add_argument("--pairs", type=int, default=1,
                    help="with --record: alternate this many (plain, recorded) runs per mode and give the "
                         "median cost and its range (default 1)")
    ap.add_argument("--recorder-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="with --record: a parameter for the recorder, e.g. nice:=0 (repeatable)")
    ap.add_argument("--recorder-wrap", default="", metavar="CMD",
                    help="with --record: run the recorder under this command, e.g. 'chrt --idle 0'")
    ap.add_argument("--null-recorder", action="store_true",
                    help="with --record: in place of the recorder, a node that subscribes what it would at "
                         "the control rate (the tap, or the topics) and drops what it takes")
    ap.add_argument("--interleave", action="store_true",
                    help="with --record: the pairs as windows of --duration in one run of each graph and "
                         "one fake bridge, the recorder started and stopped between them (P R R P ...; "
                         f"{SETTLE_S:.0f} s of settling after each start or stop)")
    ap.add_argument("--graph-wrap", default="", metavar="CMD",
                    help="run the graph (and the floor's relays) under this command, e.g. 'ip netns exec "
                         "workstation env ROS_STATIC_PEERS=10.213.0.1': across a link from this process's "
                         "fake bridge (bench/two_hosts.py); not with --interleave")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.graph_wrap and args.interleave:
        ap.error("--graph-wrap: not with --interleave")
    graph_wrap = tuple(shlex.split(args.graph_wrap))
    recorder = {"recorder_params": tuple(args.recorder_param),
                "recorder_wrap": tuple(shlex.split(args.recorder_wrap)), "null_recorder": args.null_recorder}
    recorder_label = ("null" if args.null_recorder
                      else " ".join([args.recorder_wrap, *args.recorder_param]).strip() or "defaults")
    rows, costs = [], []
    for rate in args.rates:
        floor = None
        for mode in args.modes:
            record_pairs = args.record and mode != "floor"
            if record_pairs and args.interleave:
                pairs = run_interleaved(mode, rate, args.duration, max(args.pairs, 1), **recorder)
                for row in (row for pair in pairs for row in pair):
                    rows.append(row)
                    if not args.json:
                        print(" ".join(f"{k}={v}" for k, v in row.items() if not k.startswith("_")),
                              flush=True)
                costs.append({**_cost_summary(mode, rate, pairs), "recorder": recorder_label,
                              "design": "interleaved"})
                if not args.json:
                    print("recording cost: " + " ".join(f"{k}={v}" for k, v in costs[-1].items()), flush=True)
                continue
            variants = (False, True) * max(args.pairs, 1) if record_pairs else (False,)
            plain, pairs = None, []
            for record in variants:
                row = run(mode, rate, args.duration, record, **recorder, graph_wrap=graph_wrap)
                if mode == "floor":
                    floor = row
                elif floor and floor.get("p50_ms") and row.get("p50_ms"):
                    row["p50_over_floor"] = round(row["p50_ms"] / floor["p50_ms"], 2)
                    row["p99_over_floor"] = round(row["p99_ms"] / floor["p99_ms"], 2)
                if record and plain and plain.get("p99_ms") and row.get("p99_ms"):
                    row["p99_cost_of_recording_pct"] = round(100 * (row["p99_ms"] / plain["p99_ms"] - 1), 1)
                if record:
                    pairs.append((plain, row))
                plain = row if not record else plain
                rows.append(row)
                if not args.json:
                    print(" ".join(f"{k}={v}" for k, v in row.items() if not k.startswith("_")), flush=True)
            if pairs:
                costs.append({**_cost_summary(mode, rate, pairs), "recorder": recorder_label,
                              "design": "runs"})
                if not args.json:
                    print("recording cost: " + " ".join(f"{k}={v}" for k, v in costs[-1].items()), flush=True)
    if args.json:
        results = [{k: v for k, v in row.items() if not k.startswith("_")} for row in rows]
        print(json.dumps({"benchmark": "graph_latency", "duration_s": args.duration,
                          "graph_wrap": args.graph_wrap or None, "results": results,
                          "recording_cost": costs}))


if __name__ == "__main__":
    main()
