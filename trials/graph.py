"""``walker graph``: the five controller nodes, as separate processes or composed in one.

Separate processes (the default) are started as ``python -m walker_ros.start nodes.<name> --ros-args
--params-file ...`` (walker_ros.start: a Ctrl-C during the imports ends them cleanly);
their output is prefixed with the node name. The graph stops as a whole: on Ctrl-C or SIGTERM every child
gets SIGINT (then SIGTERM, then SIGKILL if it lingers), and when any child dies the others are stopped and
the exit status names it. ``--composed`` runs all five in one process on one executor (the lowest latency),
exchanging the walker topics in-process (walker_ros.intra; ``--no-intra-process``: over DDS).

ROS discovery stays on this machine unless the caller chose otherwise: ``ROS_AUTOMATIC_DISCOVERY_RANGE``
defaults to ``LOCALHOST`` for the children.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from msgs_py.topics import (
    CONTROLLERS,
    ENERGY_PLANNER,
    KICK_CONTROLLER,
    PHASE_DETECTOR,
    STATE_ESTIMATOR,
    SWING_GENERATOR,
)
from walker_ros.processes import ProcessGroup, python_env

NODES = CONTROLLERS  # the five controllers, in start order
STOP_GRACE_S = 5.0  # each of SIGINT and SIGTERM gets this long before the next signal


def node_command(name: str, params_files: Sequence[Path], ros_args: Sequence[str] = ()) -> list[str]:
    cmd = [sys.executable, "-m", "walker_ros.start", f"nodes.{name}", "--ros-args"]
    for f in params_files:
        cmd += ["--params-file", str(f)]
    return cmd + list(ros_args)


def _pump(name: str, stream, out) -> None:
    for line in iter(stream.readline, ""):
        out.write(f"[{name}] {line}")
        out.flush()


def run_separate(params_files: Sequence[Path], ros_args: Sequence[str] = (), nodes: Sequence[str] = NODES,
                 out=sys.stderr, log=None) -> int:
    """Run the nodes as child processes until Ctrl-C/SIGTERM (status 0) or a child's death (status 1)."""
    log = log or (lambda msg: print(f"[walker graph] {msg}", file=out, flush=True))
    env = python_env()
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    stop = threading.Event()
    # Own handlers for both: a shell starts background jobs with SIGINT ignored, and Ctrl-C must still work.
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    status = 0
    try:
        # the nodes stay in this runner's process group (session=False): a trial that stops the runner's
        # group (trials.trial) takes any node left behind by a runner that died first
        with ProcessGroup(grace_s=STOP_GRACE_S, term_grace_s=STOP_GRACE_S, log=log) as group:
            try:
                for name in nodes:
                    p = group.start(node_command(name, params_files, ros_args), name=name, session=False,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
                    threading.Thread(target=_pump, args=(name, p.stdout, out), daemon=True).start()
                    log(f"started {name} (pid {p.pid})")
                while not stop.is_set():
                    dead = group.exited()
                    if dead:
                        log("; ".join(f"{group.name(p)} exited with status {p.returncode}" for p in dead)
                            + ": stopping the graph")
                        status = 1
                        break
                    stop.wait(0.1)
            except KeyboardInterrupt:
                pass
            finally:  # before the group's stop, as before: a Ctrl-C now interrupts the stop
                for sig, handler in previous.items():
                    signal.signal(sig, handler)
    finally:
        log("stopped")
    return status


def run_composed(params_files: Sequence[Path], ros_args: Sequence[str] = (), nodes: Sequence[str] = NODES,
                 intra_process: bool = True, sim_bridge: bool = False) -> int:
    """All nodes in this process on one executor (walker_ros.runtime.make_executor), the walker topics between
    them on one walker_ros.intra.IntraProcess bus unless ``intra_process`` is false.

    ``sim_bridge``: the sim bridge too, created first, so that the controllers take its ``/joint_states``
    from the bus and it takes their ``/joint_commands`` there, inside each sample's chain; the process then
    runs the bridge's own loop (its lockstep), and its ``/clock`` and ``/odom`` go into the recording tap."""
    import importlib

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from msgs_py.tap import tap_topics
    from walker_config import ParamError
    from walker_ros.intra import IntraProcess, Tap
    from walker_ros.realtime import RealtimeParams
    from walker_ros.runtime import executor_kind, make_executor, own_loop, rclpy_session, spin_until_shutdown

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    factories = {STATE_ESTIMATOR: ("nodes.state_estimator", "StateEstimatorNode"),
                 PHASE_DETECTOR: ("nodes.phase_detector", "PhaseDetector"),
                 ENERGY_PLANNER: ("nodes.energy_planner", "EnergyPlanner"),
                 KICK_CONTROLLER: ("nodes.kick_controller", "KickController"),
                 SWING_GENERATOR: ("nodes.swing_generator", "SwingGenerator")}
    argv = ["walker", "--ros-args"] + [a for f in params_files for a in ("--params-file", str(f))]
    try:
        executor_kind()  # checked before any node exists
    except ValueError as err:
        print(f"walker graph: environment error: {err}", file=sys.stderr)
        return 2
    # walker_ros.runtime.run_node's init, shutdown and Ctrl-C
    with rclpy_session(argv + list(ros_args)) as started:
        if not started:
            return 0
        created = []
        bus = IntraProcess() if intra_process else None
        bridge = None
        try:
            executor = make_executor()
            if sim_bridge:  # first: the controllers subscribe its samples on the bus
                from sim_bridge.bridge_node import SimBridge

                bridge = SimBridge(intra_process=bus)
                created.append(bridge)
                executor.add_node(bridge)
            for name in nodes:
                module, cls = factories[name]
                node = getattr(importlib.import_module(module), cls)(intra_process=bus)
                created.append(node)
                executor.add_node(node)
            if bus is not None:  # the recording tap's batches (a stop loses the last, at most 10 ms)
                Tap.start(bus, created[0], tap_topics(bridge is not None))
            # one process: the real-time options of the first node that has them serve them all (a composed
            # sim bridge, created first, has none)
            rt_node = next((n for n in created if n.config.get(RealtimeParams) is not None), created[0])
            rt_node.apply_realtime()
            if bridge is None:
                spin_until_shutdown(executor)
            else:
                own_loop(bridge, executor)
        except ParamError as err:
            print(f"walker graph: parameter error: {err}", file=sys.stderr)
            return 2
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except RuntimeError:  # the shutdown race of walker_ros.runtime.run_node: only then a clean stop
            if rclpy.ok():
                raise
        finally:
            for node in created:
                node.destroy_node()
        return 0
