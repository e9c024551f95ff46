"""What every walker node shares: parameters from the gait/ dataclasses, input rejection counting on
``/diagnostics``, and the ``main()`` of a Jazzy node.

Parameters: each field of a ``gait.params`` dataclass becomes a ROS parameter with its default, unit,
description and range (the same table that validates the YAML files), and a set that the dataclass
refuses -- wrong type, out of range, a stride longer than two legs -- is refused with the reason, so
``ros2 param set /energy_planner la_iv_m 2.0`` answers ``la_iv_m: stride 2.0 m is longer than two legs``.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from gait.params import ParamError, RobotParams, from_mapping, param_specs
from gait.planner import StepPlan
from msgs_py.records import CodecError, WalkerPhase, WalkerPlan, WalkerState, from_cdr
from msgs_py.topics import DIAGNOSTICS, DIAGNOSTICS_QOS, PHASE, PLAN, PLAN_QOS, SAMPLE_QOS, STATE
from nodes._convert import PlanGate, StampPairs, step_plan
from nodes._intra import IntraProcess, RecordPublisher, TappedPublisher

__all__ = ["WalkerNode", "executor_kind", "make_executor", "rclpy_session", "run_node",
           "spin_until_shutdown"]

_BIG = 1e300  # ROS ranges need both ends


class WalkerNode(Node):
    """A node whose parameters are gait/ dataclasses, validated on every set."""

    HARDWARE_ID = "intermittent_walker"  # /diagnostics hardware_id

    def __init__(self, name: str, param_classes: Sequence[type], *, intra_process: IntraProcess | None = None,
                 **kwargs: Any):
        super().__init__(name, **kwargs)
        #: the record topics' in-process bus of a composed graph (nodes._intra), or None: over DDS
        self.intra_process = intra_process
        self._param_classes = tuple(param_classes)
        for cls in self._param_classes:
            for pname, spec in param_specs(cls).items():
                self.declare_parameter(pname, spec["default"], _descriptor(spec))
        self.config = self._build({})  # raises ParamError at start-up for a bad --params-file
        self._on_config: list[Callable[[tuple], None]] = []
        self.add_on_set_parameters_callback(self._validate)
        self.rejected: Counter[str] = Counter()
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.create_timer(1.0, self._publish_diagnostics)

    # -- parameters ------------------------------------------------------------------------------------
    def _build(self, changes: dict[str, Any]) -> tuple:
        """The dataclasses from the current parameters with ``changes`` applied; ParamError if refused."""
        configs = []
        for cls in self._param_classes:
            specs = param_specs(cls)
            values = {n: changes.get(n, self.get_parameter(n).value) for n in specs}
            for n, spec in specs.items():  # `-p cpu_affinity:=1` arrives as an integer
                if isinstance(spec["default"], str) and isinstance(values[n], int | float):
                    values[n] = str(values[n])
            configs.append(from_mapping(cls, values, f"{self.get_name()} parameters"))
        robot = next((c for c in configs if isinstance(c, RobotParams)), None)
        if robot is not None:  # cross checks, e.g. the gait's stride against the robot's legs
            for cfg in configs:
                if hasattr(cfg, "validate_against"):
                    cfg.validate_against(robot)
        return tuple(configs)

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        try:
            config = self._build({p.name: p.value for p in params})
        except ParamError as err:
            reason = str(err).split("parameters: ", 1)[-1]
            self.get_logger().warning(f"refused parameter change: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        for callback in self._on_config:
            callback(config)
        self.config = config
        return SetParametersResult(successful=True)

    def on_config(self, callback: Callable[[tuple], None]) -> None:
        """Call ``callback(new_config)`` on every accepted parameter change, while ``self.config`` still
        holds the old one."""
        self._on_config.append(callback)

    # -- records ---------------------------------------------------------------------------------------
    def create_record_publisher(self, topic: str, qos) -> RecordPublisher:
        """A msgs_py record topic's publisher: ``publish(record)``, over DDS or, in a composed graph,
        through the in-process bus first (nodes._intra)."""
        publisher = self.create_publisher(Float64MultiArray, topic, qos)
        return RecordPublisher(publisher, topic, self.intra_process)

    def create_tapped_publisher(self, msg_type: type, topic: str, qos) -> TappedPublisher:
        """A publisher of serialized ``msg_type`` messages that, in a composed graph, also puts each into
        the graph's recording tap (nodes._intra.Tap)."""
        return TappedPublisher(self.create_publisher(msg_type, topic, qos), topic, self.intra_process)

    def create_tapped_subscription(self, msg_type: type, topic: str, callback: Callable[[bytes], None],
                                   qos) -> None:
        """A raw subscription whose messages, in a composed graph, also go into its recording tap."""
        bus = self.intra_process
        if bus is None:
            self.create_subscription(msg_type, topic, callback, qos, raw=True)
            return

        def on_message(data: bytes) -> None:
            bus.to_tap(topic, data)
            callback(data)

        self.create_subscription(msg_type, topic, on_message, qos, raw=True)

    def subscribe_record(self, cls: type, topic: str, qos, callback: Callable[[Any], None]) -> None:
        """Subscribe to a msgs_py record topic: ``callback(record)`` for a valid message; a malformed one
        is rejected (counted, logged) and never reaches the callback. The subscription is raw: the record
        is read from the serialized bytes (msgs_py.records.from_cdr), with decode's checks. In a composed
        graph the record comes from the in-process bus instead (nodes._intra), read by the same codec."""
        if self.intra_process is not None:
            self.intra_process.subscribe(topic, callback, self.reject)
            return

        def on_message(data: bytes) -> None:
            try:
                record = from_cdr(cls, data, topic)
            except CodecError as err:
                self.reject(topic, err)
                return
            callback(record)

        self.create_subscription(Float64MultiArray, topic, on_message, qos, raw=True)

    def subscribe_samples(self, on_sample: Callable[[WalkerState, WalkerPhase], None]) -> None:
        """The controllers' input. ``/walker/plan`` is kept as ``self.plan`` (the record) and
        ``self.step_plan`` (gait.planner.StepPlan); each ``/walker/state`` meets the ``/walker/phase``
        computed from it (nodes._convert.StampPairs) and ``on_sample(state, phase)`` runs once its step's
        plan is in (nodes._convert.PlanGate, ``self.plan_gate``)."""
        self.plan: WalkerPlan | None = None
        self.step_plan: StepPlan | None = None
        self.plan_gate = PlanGate(on_sample)
        pairs = StampPairs(self.plan_gate.sample)

        def on_plan(plan: WalkerPlan) -> None:
            self.plan, self.step_plan = plan, step_plan(plan)
            self.plan_gate.plan(plan.step_index)

        self.subscribe_record(WalkerPlan, PLAN, PLAN_QOS, on_plan)
        self.subscribe_record(WalkerPhase, PHASE, SAMPLE_QOS, pairs.add_b)
        self.subscribe_record(WalkerState, STATE, SAMPLE_QOS, pairs.add_a)

    def reject(self, topic: str, err: Exception) -> None:
        """Count and log (throttled) a message that is not acted on."""
        self.rejected[topic] += 1
        self.get_logger().warning(f"rejected input on {topic}: {err}", throttle_duration_sec=1.0)

    def diagnostic_values(self) -> dict[str, str]:
        """Extra key/values for this node's diagnostic status (override)."""
        return {}

    def diagnostic_warnings(self) -> list[str]:
        """Conditions that make this node's status WARN, each a short message (override)."""
        return []

    def apply_realtime(self) -> None:
        """Apply this node's RealtimeParams, if it has them (called once start-up is done)."""
        from nodes._realtime import RealtimeParams, apply_realtime

        rt = next((c for c in self.config if isinstance(c, RealtimeParams)), None)
        if rt is not None:
            applied = apply_realtime(rt, self.get_logger().warning)
            if applied:
                self.get_logger().info(f"real-time options: {', '.join(applied)}")

    def diagnostic_summary(self) -> tuple[bytes, str]:
        """The status's level and message: WARN for rejected input or any ``diagnostic_warnings``, else
        OK (override for other levels, e.g. ERROR)."""
        total = sum(self.rejected.values())
        warnings = ([f"{total} input message(s) rejected"] if total else []) + self.diagnostic_warnings()
        return (DiagnosticStatus.WARN, "; ".join(warnings)) if warnings else (DiagnosticStatus.OK, "ok")

    def diagnostic_status(self) -> DiagnosticStatus:
        """This node's status: ``diagnostic_summary``, the rejected-input counts and ``diagnostic_values``."""
        status = DiagnosticStatus(name=self.get_fully_qualified_name(), hardware_id=self.HARDWARE_ID)
        status.level, status.message = self.diagnostic_summary()
        values = {f"rejected {topic}": str(n) for topic, n in sorted(self.rejected.items())}
        values.update(self.diagnostic_values())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        return status

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray(status=[self.diagnostic_status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)


def _descriptor(spec: dict) -> ParameterDescriptor:
    unit = f" [{spec['unit']}]" if spec.get("unit") else ""
    desc = ParameterDescriptor(description=f"{spec['doc']}{unit}")
    default, lo, hi = spec["default"], spec.get("lo"), spec.get("hi")
    if isinstance(default, float) and (lo is not None or hi is not None):
        desc.floating_point_range = [FloatingPointRange(from_value=float(lo if lo is not None else -_BIG),
                                                        to_value=float(hi if hi is not None else _BIG))]
    elif isinstance(default, int) and not isinstance(default, bool) and (lo is not None or hi is not None):
        desc.integer_range = [IntegerRange(from_value=int(lo if lo is not None else -(2**62)),
                                           to_value=int(hi if hi is not None else 2**62))]
    if spec.get("choices"):
        desc.additional_constraints = f"one of: {', '.join(spec['choices'])}"
    if isinstance(default, str):
        desc.dynamic_typing = True  # a text parameter may arrive parsed as a number; _build converts it
    return desc


def own_loop(node, executor) -> None:
    """``run_node``'s ``spin`` for a node that runs its own loop (``node.spin_once(executor)``: the
    bridges' lockstep and bus cycle, which never run inside a callback)."""
    while rclpy.ok():
        node.spin_once(executor)


def executor_kind() -> str:
    """``WALKER_EXECUTOR``: ``events`` (the default) or ``single``; ValueError naming anything else."""
    choice = os.environ.get("WALKER_EXECUTOR", "events")
    if choice not in ("events", "single"):
        raise ValueError(f"WALKER_EXECUTOR={choice!r}: use 'events' (the default) or 'single'")
    return choice


def make_executor(context=None) -> Executor:
    """The executor every walker process runs its nodes on: rclpy's EventsExecutor, or the
    SingleThreadedExecutor with ``WALKER_EXECUTOR=single``.

    The EventsExecutor runs the wait and the dispatch in C++; the SingleThreadedExecutor rebuilds its
    wait set in Python on every callback, which on this graph was most of a sample's cost (the graph at
    500 Hz: sensor->command p50 4.8 ms on it, 1.5 ms on the EventsExecutor; bench/bench_graph_latency.py).
    """
    if executor_kind() == "single":
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


def spin_until_shutdown(executor: Executor, context=None) -> None:
    """Spin until the context shuts down (Ctrl-C, SIGTERM, ``rclpy.shutdown``).

    In rclpy 7.1.6 (the PyPI Jazzy wheel) ``EventsExecutor.spin()`` never returns on SIGINT or SIGTERM,
    whose handlers only shut the context down; ``spin_once`` with a timeout does return, and then
    raises ExternalShutdownException, so this loop stops within 0.1 s on either executor.
    """
    while rclpy.ok(context=context):
        executor.spin_once(timeout_sec=0.1)


@contextlib.contextmanager
def rclpy_session(args: list[str] | None = None):
    """``rclpy.init(args)`` ... ``rclpy.try_shutdown()``, in which Ctrl-C (SIGINT) stops the process's
    nodes between two callbacks, never inside one, and never cuts their stop short. Yields whether
    start-up got as far as rclpy's signal handler (False: a Ctrl-C ended it before; return at once).

    rclpy's handler, in from the end of ``rclpy.init``, shuts the context down, which ends the spin at
    the next callback boundary (and every node's own loop, which checks ``rclpy.ok()``), and then calls
    the handler it found: Python's default for SIGINT, which raises KeyboardInterrupt wherever the main
    thread is. Inside a bag write that left a partial record in the MCAP chunk, a file rosbags cannot
    read (once in about a hundred recorder stops under bench/bench_graph_latency.py --interleave); a
    second Ctrl-C inside a bridge's ``destroy_node`` would skip the disable frames of the motors not yet
    sent. So from then on Python's handler does nothing, and rclpy's shutdown is all a SIGINT does.
    Before it, while ``rcl_init`` runs, Python's handler still raises: that is the only thing a Ctrl-C
    there can stop. Python's own is put back at the end. (A process started with SIGINT ignored keeps
    it ignored; SIGTERM, whose Python default is not a Python handler, never raised.)"""
    previous = signal.getsignal(signal.SIGINT)
    quiet = previous is signal.default_int_handler
    started = False

    def on_sigint(signum, frame) -> None:
        if not started:
            previous(signum, frame)  # KeyboardInterrupt: start-up ends here

    if quiet:
        signal.signal(signal.SIGINT, on_sigint)
    try:
        try:
            rclpy.init(args=args)
            started = True
        except KeyboardInterrupt:
            pass
        yield started
    finally:
        rclpy.try_shutdown()
        if quiet:
            signal.signal(signal.SIGINT, previous)


def run_node(factory: Callable[[], Node], args: list[str] | None = None,
             spin: Callable[[Node, Executor], None] | None = None) -> int:
    """Jazzy ``main()``: init, spin, clean shutdown on Ctrl-C / SIGTERM / external shutdown; returns the
    exit status (2 for a parameter error, named). ``spin(node, executor)`` replaces ``executor.spin()``
    for a node that runs its own loop (the bridges' lockstep). Ctrl-C: :func:`rclpy_session`.

    Executor: :func:`make_executor` (the EventsExecutor unless ``WALKER_EXECUTOR=single``), spun by
    :func:`spin_until_shutdown`.
    """
    with rclpy_session(args) as started:
        if not started:
            return 0
        node = None
        try:
            try:
                node = factory()
            except ParamError as err:
                print(f"parameter error: {err}", file=sys.stderr)
                return 2
            if isinstance(node, WalkerNode):
                node.apply_realtime()
            try:
                executor = make_executor()
            except ValueError as err:
                print(f"environment error: {err}", file=sys.stderr)
                return 2
            executor.add_node(node)
            if spin is None:
                spin_until_shutdown(executor)
            else:
                spin(node, executor)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except RuntimeError:
            # rclpy 7.1.6 can fail to take a message that arrives while SIGINT shuts the context down
            # ("Unable to convert call argument"), and a node's own loop can meet the context shut down
            # between rclpy.ok() and the executor's wait; only then is it part of a clean stop
            if rclpy.ok():
                raise
        finally:
            if node is not None:
                node.destroy_node()
        return 0
