"""The base of every walker node: parameters from frozen dataclasses (walker_config.spec), input
rejection counted on ``/diagnostics``, and the record topics' publishers and subscriptions (over DDS, or
through a composed graph's in-process bus, walker_ros.intra).

Parameters: each field of a parameter dataclass becomes a ROS parameter with its default, unit,
description and range (the same table that validates the YAML files), and a set that the dataclass
refuses -- wrong type, out of range, a stride longer than two legs -- is refused with the reason, so
``ros2 param set /energy_planner la_iv_m 2.0`` answers ``la_iv_m: stride 2.0 m is longer than two legs``.
The node's configuration is read by class: ``self.config[GaitParams]``. A node of the per-sample chain
adds :class:`StreamParams` and subscribes the control streams with :attr:`WalkerNode.sample_qos`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time

from gait.params import RobotParams
from msgs_py.records import CodecError
from msgs_py.topics import DIAGNOSTICS, DIAGNOSTICS_QOS, sample_qos
from msgs_py.typed import from_cdr, message_class
from walker_config import ParamError, from_mapping, param_specs
from walker_config import spec as param

from .intra import IntraProcess, RecordPublisher, TappedPublisher

__all__ = ["NodeConfig", "StreamParams", "WalkerNode"]

_T = TypeVar("_T")
_BIG = 1e300  # ROS ranges need both ends


@dataclass(frozen=True)
class StreamParams:
    """How a node of the per-sample chain reads the control streams (msgs_py.topics.sample_qos)."""

    lockstep: bool = param(False, "", "the graph runs in the sim's lockstep: read the control streams "
                           "reliably, so a sample lost on the way is sent again instead of the bridge's "
                           "lockstep timing out; false (a wall-clock loop, the robot): best effort, a lost "
                           "sample is not waited for (start-up only)")


class NodeConfig:
    """A node's parameter dataclasses, read by class: ``config[GaitParams]``."""

    def __init__(self, configs: Sequence[object]):
        self._by_class = {type(c): c for c in configs}

    def __getitem__(self, cls: type[_T]) -> _T:
        try:
            return self._by_class[cls]  # type: ignore[return-value]
        except KeyError:
            raise KeyError(f"this node has no {cls.__name__} parameters") from None

    def get(self, cls: type[_T]) -> _T | None:
        return self._by_class.get(cls)  # type: ignore[return-value]

    def __iter__(self) -> Iterator[object]:
        return iter(self._by_class.values())


class WalkerNode(Node):
    """A node whose parameters are frozen dataclasses, validated on every set."""

    HARDWARE_ID = "intermittent_walker"  # /diagnostics hardware_id

    def __init__(self, name: str, param_classes: Sequence[type], *, intra_process: IntraProcess | None = None,
                 **kwargs: Any):
        super().__init__(name, **kwargs)
        #: the record topics' in-process bus of a composed graph (walker_ros.intra), or None: over DDS
        self.intra_process = intra_process
        self._param_classes = tuple(param_classes)
        for cls in self._param_classes:
            for pname, spec in param_specs(cls).items():
                self.declare_parameter(pname, spec["default"], _descriptor(spec))
        self.config = self._build({})  # raises ParamError at start-up for a bad --params-file
        self._on_config: list[Callable[[NodeConfig], None]] = []
        self.add_on_set_parameters_callback(self._validate)
        self.rejected: Counter[str] = Counter()
        self.last_rejection: dict[str, str] = {}  # topic -> why its latest rejected message was
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        # once a second of wall time, also when sim time stands still or crawls: it is the node's heartbeat
        # (walker_ros.liveness)
        from rclpy.clock import Clock, ClockType

        self.create_timer(1.0, self.publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._sample_clock = None  # clock_from_samples

    # -- sim time --------------------------------------------------------------------------------------
    def clock_from_samples(self) -> None:
        """With ``use_sim_time``: this node's time is the stamp of the newest sample it handled
        (:meth:`sample_time`) instead of ``/clock`` over DDS. The bridge stamps every sample with the sim time
        it publishes on ``/clock`` beside it, so the two agree; but ``/clock`` would be one more delivery per
        sample in each process of the chain (six of a separate lockstep tick's 23: the bridge's own and the
        five nodes'), for a time these nodes read only to stamp their diagnostics. The recorder and users'
        tools still take ``/clock`` (the trial monitor reads the same times off ``/odom``). A later
        ``use_sim_time`` change goes back to rclpy's TimeSource, which subscribes ``/clock`` again (rclpy 7.1
        keeps a node's in ``_time_source``)."""
        source = getattr(self, "_time_source", None)
        clock_sub = getattr(source, "_clock_sub", None)
        if clock_sub is None:  # wall time, or an rclpy whose TimeSource this does not know
            return
        self.destroy_subscription(clock_sub)
        source._clock_sub = None
        self._sample_clock = self.get_clock()

    def sample_time(self, stamp_ns: int) -> None:
        """A sample stamped ``stamp_ns`` is being handled: with :meth:`clock_from_samples`, it is this
        node's time now (what rclpy's TimeSource does with a ``/clock`` message)."""
        if self._sample_clock is not None:
            self._sample_clock.set_ros_time_override(Time(nanoseconds=stamp_ns))

    # -- parameters ------------------------------------------------------------------------------------
    def _build(self, changes: dict[str, Any]) -> NodeConfig:
        """The dataclasses from the current parameters with ``changes`` applied; ParamError if refused."""
        configs = []
        for cls in self._param_classes:
            specs = param_specs(cls)
            values = {n: changes.get(n, self.get_parameter(n).value) for n in specs}
            for n, spec in specs.items():  # `-p cpu_affinity:=1` arrives as an integer
                if isinstance(spec["default"], str) and isinstance(values[n], int | float):
                    values[n] = str(values[n])
            configs.append(from_mapping(cls, values, f"{self.get_name()} parameters"))
        config = NodeConfig(configs)
        robot = config.get(RobotParams)
        if robot is not None:  # cross checks, e.g. the gait's stride against the robot's legs
            for cfg in configs:
                if hasattr(cfg, "validate_against"):
                    cfg.validate_against(robot)
        return config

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

    def on_config(self, callback: Callable[[NodeConfig], None]) -> None:
        """Call ``callback(new_config)`` on every accepted parameter change, while ``self.config`` still
        holds the old one."""
        self._on_config.append(callback)

    @property
    def sample_qos(self):
        """The QoS this node subscribes the control streams with: reliable with ``lockstep`` (StreamParams),
        else best effort."""
        stream = self.config.get(StreamParams)
        return sample_qos(stream is not None and stream.lockstep)

    # -- records ---------------------------------------------------------------------------------------
    def create_record_publisher(self, cls: type, topic: str, qos) -> RecordPublisher:
        """A publisher of ``cls`` records (msgs_py.records) as their typed messages (msgs_py.typed):
        ``publish(record)``, over DDS or, in a composed graph, through the in-process bus first
        (walker_ros.intra)."""
        publisher = self.create_publisher(message_class(cls), topic, qos)
        return RecordPublisher(publisher, topic, self.intra_process)

    def create_tapped_publisher(self, msg_type: type, topic: str, qos) -> TappedPublisher:
        """A publisher of serialized ``msg_type`` messages that, in a composed graph, also puts each into
        the graph's recording tap, and hands it to the nodes of the process that take ``topic`` from the
        bus (walker_ros.intra.TappedPublisher)."""
        if self.intra_process is not None:
            self.intra_process.announce(topic, self.get_name())
        return TappedPublisher(self.create_publisher(msg_type, topic, qos), topic, self.intra_process)

    def create_tapped_subscription(self, msg_type: type, topic: str, callback: Callable[[bytes], None],
                                   qos) -> None:
        """A raw subscription whose messages, in a composed graph, also go into its recording tap; taken
        from the bus instead of DDS when a node created before this one publishes ``topic`` there (a
        composed bridge's ``/joint_states``)."""
        bus = self.intra_process
        if bus is None:
            self.create_subscription(msg_type, topic, callback, qos, raw=True)
            return
        if bus.publishes(topic):
            bus.subscribe_raw(topic, callback)  # the publisher's bus puts it into the tap
            return

        def on_message(data: bytes) -> None:
            bus.to_tap(topic, data)
            callback(data)

        self.create_subscription(msg_type, topic, on_message, qos, raw=True)

    def subscribe_record(self, cls: type, topic: str, qos, callback: Callable[[Any], None]) -> None:
        """Subscribe to a msgs_py record topic: ``callback(record)`` for a valid message; a malformed one
        is rejected (counted, logged) and never reaches the callback, and so is one the callback cannot act
        on (a ValueError or ArithmeticError out of it: a finite but impossible state, say), so that no
        input ends the node. The subscription is raw: the record is read from the serialized bytes
        (msgs_py.typed.from_cdr), with its checks. In a composed graph the record comes from the in-process
        bus instead (walker_ros.intra), read by the same codec."""
        act = self.guarded(topic, callback)
        if self.intra_process is not None:
            self.intra_process.subscribe(topic, act, self.reject)
            return

        def on_message(data: bytes) -> None:
            try:
                record = from_cdr(cls, data, topic)
            except CodecError as err:
                self.reject(topic, err)
                return
            act(record)

        self.create_subscription(message_class(cls), topic, on_message, qos, raw=True)

    def guarded(self, topic: str, callback: Callable[[Any], None]) -> Callable[[Any], None]:
        """``callback`` with what it raises about its input (ValueError, ArithmeticError) counted and
        logged as a rejection of ``topic`` instead of ending the node."""

        def act(message: Any) -> None:
            try:
                callback(message)
            except (ValueError, ArithmeticError) as err:
                self.reject(topic, err)

        return act

    def reject(self, topic: str, err: Exception, source: str = "") -> None:
        """Count and log (throttled) a message that is not acted on (from node ``source``, if known); the
        latest reason per topic goes on ``/diagnostics``."""
        self.rejected[topic] += 1
        why = f"from {source}: {err}" if source else str(err)
        self.last_rejection[topic] = why
        self.get_logger().warning(f"rejected input on {topic} {why}" if source else
                                  f"rejected input on {topic}: {why}", throttle_duration_sec=1.0)

    def diagnostic_values(self) -> dict[str, str]:
        """Extra key/values for this node's diagnostic status (override)."""
        return {}

    def diagnostic_warnings(self) -> list[str]:
        """Conditions that make this node's status WARN, each a short message (override)."""
        return []

    def apply_realtime(self) -> None:
        """Apply this node's RealtimeParams, if it has them (called once start-up is done)."""
        from .realtime import RealtimeParams, apply_realtime

        rt = self.config.get(RealtimeParams)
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
        values.update((f"last rejected {topic}", why) for topic, why in sorted(self.last_rejection.items()))
        values.update(self.diagnostic_values())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        return status

    def publish_diagnostics(self) -> None:
        """This node's /diagnostics status now (also sent once a second)."""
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
