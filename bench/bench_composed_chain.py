"""Benchmark: what one sample costs the composed graph's loop thread, and what recording adds to it.

The five nodes run in this process as ``walker graph --composed`` runs them (on one walker_ros.intra bus);
each sample is the serialized ``/joint_states`` of the latency bench's standing robot, handed straight to
the state estimator's subscription callback, so the whole chain -- both controllers' commands, then the
held DDS publishes of the records -- runs in the calling thread: no executor wake-up, no bridge. Prints the
median and p99 of the per-sample time in µs (``time.perf_counter`` around each sample; the median over
``--rounds`` alternating runs of each case) and what each case adds to ``none``, for:

- ``none``: nobody else listens;
- ``direct``: a process subscribes ``/joint_states``, ``/joint_commands``, ``/walker/state``,
  ``/walker/phase`` and ``/walker/energy`` raw (what a recorder in another process did before the tap):
  every publish is also a delivery into that process;
- ``tap``: a process subscribes ``/walker/tap`` only (the recorder of a composed graph): the loop keeps
  the messages and publishes a batch every 10 ms (msgs_py.tap). The flush runs in the loop thread too,
  at the end of a sample's chain, timed with that sample.

The listener processes take nothing (they only subscribe), so their own CPU is not in the figures. A
figure, not a pass/fail test.

    python bench/bench_composed_chain.py [--samples 10000] [--rounds 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_graph_latency import STANDING  # noqa: E402

from msgs_py.joints import JointSample, encode_joint_state  # noqa: E402
from msgs_py.tap import TAP, TAP_PERIOD_S, TAP_TOPICS  # noqa: E402
from msgs_py.topics import JOINT_STATES  # noqa: E402
from walker_ros.intra import IntraProcess, Tap  # noqa: E402
from walker_ros.processes import ProcessGroup  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LISTENER = """
import sys, time, rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt8MultiArray
from msgs_py.tap import TAP, TAP_TOPICS
from trials.recorder import _msg_class
rclpy.init()
node = rclpy.create_node("bench_listener")
for topic in sys.argv[1:]:
    reliability = ReliabilityPolicy.RELIABLE if topic == TAP else ReliabilityPolicy.BEST_EFFORT
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=reliability)
    cls = UInt8MultiArray if topic == TAP else _msg_class(TAP_TOPICS[topic])
    node.create_subscription(cls, topic, lambda m: None, qos, raw=True)
try:
    while rclpy.ok():
        time.sleep(0.1)
except BaseException:
    pass
"""
CASES = {"none": (), "direct": tuple(TAP_TOPICS), "tap": (TAP,)}
FLUSH_EVERY = round(TAP_PERIOD_S * 1000)  # samples of 1 kHz per tap period


def _nodes(bus):
    from nodes.energy_planner import EnergyPlanner
    from nodes.kick_controller import KickController
    from nodes.phase_detector import PhaseDetector
    from nodes.state_estimator import StateEstimatorNode
    from nodes.swing_generator import SwingGenerator

    return [cls(intra_process=bus) for cls in (StateEstimatorNode, PhaseDetector, EnergyPlanner,
                                               KickController, SwingGenerator)]


def run_case(case: str, samples: int) -> dict:
    with ProcessGroup(grace_s=15.0) as group:  # the listener, stopped on the way out
        if CASES[case]:
            group.start([sys.executable, "-c", LISTENER, *CASES[case]], cwd=ROOT, stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL)
        times, commands = _measure(case, samples)
    assert min(commands) >= samples, commands  # both controllers answered every sample
    return {"case": case, "samples": samples,
            "median_us": round(float(np.median(times)) * 1e6, 1),
            "p99_us": round(float(np.percentile(times, 99)) * 1e6, 1)}


def _measure(case: str, samples: int) -> tuple[np.ndarray, tuple[int, int]]:
    """The composed chain's time per sample (s), and how many commands each controller sent."""
    rclpy.init(args=["bench", "--ros-args", *(a for f in ("robot", "gait", "swing")
                                             for a in ("--params-file", str(ROOT / "params" / f"{f}.yaml")))])
    try:
        bus = IntraProcess()
        nodes = _nodes(bus)
        tap = Tap.start(bus, nodes[0])
        probe = rclpy.create_node("bench_probe")
        topic = CASES[case][0] if CASES[case] else None
        deadline = time.monotonic() + 20.0
        while topic and not probe.count_subscribers(topic) and time.monotonic() < deadline:
            time.sleep(0.05)  # the listener is up and discovered
        time.sleep(1.0)
        data = []
        for k in range(samples + 1000):
            t = 10.0 + k * 1e-3
            data.append(serialize_message(encode_joint_state(JointSample(
                int(t), round((t % 1) * 1e9), STANDING, {j: 0.0 for j in STANDING}))))
        on_joint_states = next(s.callback for s in nodes[0].subscriptions if s.topic_name == JOINT_STATES)
        times = np.empty(samples)
        for k, msg in enumerate(data):
            t0 = time.perf_counter()
            on_joint_states(msg)
            if k % FLUSH_EVERY == FLUSH_EVERY - 1:  # the tap's flush, every period of 1 kHz samples (in
                tap.flush()  # the graph it is due by wall time; this loop runs faster than 1 kHz)
            dt = time.perf_counter() - t0
            if k >= 1000:
                times[k - 1000] = dt
        commands = nodes[3].commands, nodes[4].commands
        for n in (*nodes, probe):
            n.destroy_node()
    finally:
        rclpy.try_shutdown()
    return times, commands


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10000, help="timed samples per run (default 10000)")
    ap.add_argument("--rounds", type=int, default=3,
                    help="runs of every case, alternating, since the machine's pace drifts (default 3)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    runs = {case: [] for case in CASES}
    for _ in range(args.rounds):
        for case in CASES:
            runs[case].append(run_case(case, args.samples))
            if not args.json:
                print(" ".join(f"{k}={v}" for k, v in runs[case][-1].items()), file=sys.stderr, flush=True)
    def median(r: list[dict], key: str) -> float:
        return round(float(np.median([x[key] for x in r])), 1)

    rows = [{"case": case, "runs": len(r), "median_us": median(r, "median_us"), "p99_us": median(r, "p99_us")}
            for case, r in runs.items()]
    base = rows[0]["median_us"]
    for row in rows:
        row["added_us"] = round(row["median_us"] - base, 1)
    if args.json:
        print(json.dumps({"benchmark": "composed_chain", "samples": args.samples, "results": rows}))
    else:
        for row in rows:
            print(" ".join(f"{k}={v}" for k, v in row.items()), flush=True)


if __name__ == "__main__":
    main()
