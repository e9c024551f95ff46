"""The bridges' common node: :class:`BridgeNode`, which the sim bridge (sim_bridge.bridge_node) and the
hardware bridge (hardware_bridge.bridge_node) extend, so the controllers see one topic surface.

The base owns that surface: ``/joint_states`` out, ``/joint_commands`` in (decoded, a malformed one
rejected, the rest held in the lockstep's walker_ros.lockstep.CommandGate), the node's loop
(:meth:`~BridgeNode.spin_once`), the lockstep tail of ``poll`` and, with a simulated plant
(:meth:`~BridgeNode.attach_plant`), ``/clock``, ``/odom``, ``~/pause`` and ``~/push``. A backend supplies:

* ``poll()`` -- its own scheduling (start-up, realtime), ending in :meth:`~BridgeNode.poll_lockstep`;
* ``read_sample()`` -- the stamped joint sample to publish now;
* ``apply_command(cmd)`` -- act on one decoded command, raising ``COMMAND_ERROR`` to have it rejected;
* ``run_cycle(upto_ns)`` -- one control period: :meth:`~BridgeNode.apply_held`, then step the physics or
  run the bus cycle;
* ``params.mode`` -- ``lockstep`` or ``realtime``: in lockstep ``/joint_commands`` is read reliably (a lost
  command is sent again instead of timing the period out) and the observers named in
  ``lockstep_observers`` are waited for (walker_ros.lockstep); on a wall-clock loop best effort;

and may override ``admits`` (whose commands are decoded at all), ``hold`` (keep or ignore one in time)
and ``odom_frames``.
"""

from __future__ import annotations

import abc
import math
import struct
import time
from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String
from std_srvs.srv import SetBool
from walker_interfaces.srv import Push as PushSrv

from msgs_py.joints import (
    JointCommand,
    JointSample,
    header_from_cdr,
    joint_command_from_cdr,
    joint_sample_cdr,
)
from msgs_py.odom import ground_truth
from msgs_py.records import CodecError, stamp_ns
from msgs_py.topics import (
    CLOCK,
    COMMAND_SOURCES,
    CONTROL_QOS,
    CONTROLLERS,
    DIAGNOSTICS,
    DIAGNOSTICS_QOS,
    JOINT_COMMANDS,
    JOINT_STATES,
    OBSERVED,
    OBSERVED_QOS,
    OBSERVER_LEAD_MAX,
    ODOM,
    ROBOT_DESCRIPTION,
    TOPIC_QOS,
    command_qos,
)
from walker_config import param_specs, spec

from .liveness import Liveness
from .lockstep import CommandGate
from .node import WalkerNode

__all__ = ["DEFAULT_SOURCES", "REPUBLISH_S", "BridgeNode", "BridgeParams", "node_names"]

REPUBLISH_S = 0.05  # waiting or paused: republish the latest sample this often (wall)
#: running without waiting (a composed bridge), the executor's callbacks -- services, the observers'
#: acknowledgements, timers -- still run this often (wall): a small part of the observers' lead
#: (BridgeParams.observer_lead, 64 periods), and of a service call's patience
SPIN_EVERY_S = 0.005
#: the default of the command-source lists (the sim's lockstep_sources, the hardware's command_allowlist)
DEFAULT_SOURCES = ",".join(COMMAND_SOURCES)


@dataclass(frozen=True)
class BridgeParams:
    """Both bridges' parameters (walker_ros.bridge). The plant's (keyframe, pushes, start_paused,
    floor_friction) act in the hardware bridge only with ``emulate: true``."""

    lockstep_timeout_s: float = spec(0.5, "s", "lockstep: wall time to wait for every command source before "
                                     "the period runs anyway (a timeout, counted)", lo=0.0, lo_open=True)
    keyframe: str = spec("ready", "", "model keyframe the plant starts from (and the sim's ~/reset goes "
                         "back to)", choices=("ready", "standing"))
    start_push_n: float = spec(60.0, "N", "forward push on the torso from the first physics step (0: none)",
                               lo=-1000.0, hi=1000.0)
    start_push_s: float = spec(0.2, "s", "duration of the start push", lo=0.0, hi=10.0)
    push_force_n: float = spec(10.0, "N", "~/push with an empty request: horizontal force on the torso "
                               "(+ = forward)", lo=-1000.0, hi=1000.0)
    push_duration_s: float = spec(0.15, "s", "~/push with an empty request: duration", lo=0.0, hi=10.0)
    pause_at_s: float = spec(0.0, "s", "pause by itself once the plant's time reaches this (0: never; "
                             "~/pause false runs on): walker trial sets its duration, so that the trial "
                             "ends there exactly, whatever its observers' lag", lo=0.0)
    start_paused: bool = spec(False, "", "start paused (sample 0 is still published and answered, the "
                              "bus still polled): a recorder or monitor unpauses with ~/pause false once it "
                              "listens")
    floor_friction: float = spec(0.0, "1", "the floor's sliding friction (start-up; 0: the model's, 1.0)",
                                 lo=0.0, hi=10.0)
    lockstep_observers: str = spec("", "", f"lockstep: comma-separated node names (header.frame_id of "
                                   f"{OBSERVED}) of observers -- a recorder, a trial monitor -- the plant "
                                   "never runs more than observer_lead periods ahead of, so they miss no "
                                   "sample however busy the machine is (start-up only)")
    observer_lead: int = spec(64, "periods", "lockstep: how far the plant may run past the slowest "
                              "observer's acknowledgement (>= 16: observers acknowledge every 5 ms of "
                              "sample time)", lo=16, hi=OBSERVER_LEAD_MAX)
    observer_timeout_s: float = spec(10.0, "s", "lockstep: wall time to wait for an observer that lags "
                                     "before running on without it (counted, warned; waited for again once "
                                     "it catches up)", lo=0.0, lo_open=True)
    silent_after_s: float = spec(2.5, "s", "a controller whose /diagnostics (its 1 Hz heartbeat) is not "
                                 "heard for this long is named silent -- hung or gone -- on this bridge's "
                                 "/diagnostics and in its log", lo=1.0, hi=60.0)


def node_names(text: str) -> tuple[str, ...]:
    """A comma-separated list of node names (a bridge's command sources): each once, in order, blanks
    dropped."""
    return tuple(dict.fromkeys(s.strip() for s in text.split(",") if s.strip()))


class BridgeNode(WalkerNode, metaclass=abc.ABCMeta):
    """A bridge: its own parameter class and :class:`BridgeParams`; the backend sets ``self.gate``."""

    #: what ``apply_command`` raises for a command the backend cannot take (rejected, counted)
    COMMAND_ERROR: type[Exception] = ValueError

    def __init__(self, name: str, params: type, **kwargs: Any):
        super().__init__(name, (params, BridgeParams), **kwargs)
        self.gate: CommandGate
        self.sim = None  # the simulated plant (sim_bridge.sim.WalkerSim), if any: attach_plant
        self.paused = False
        self.step_budget = 0  # control periods to run while paused (the sim's ~/step)
        self.applied = 0  # commands applied
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)  # timers never run on /clock (the plant's)
        # raw, and in a composed graph through the bus first (walker_ros.intra): the controllers created
        # after this node take the samples from there
        self._js_pub = self.create_tapped_publisher(JointState, JOINT_STATES, CONTROL_QOS)
        self._clock_pub = self._odom_pub = None
        self._cmd_sub = None
        self._spun_at = -math.inf  # when spin_once last ran the executor (wall)
        self._paused_at_end = False  # pause_at_s has paused the plant
        self.subscribe_commands(self.params.mode == "lockstep")
        if self.intra_process is not None:  # the composed controllers' commands, in their chain
            self.intra_process.subscribe_raw(JOINT_COMMANDS, self._on_command)
            self.intra_process.note_dds_subscription(JOINT_COMMANDS)  # and others' over DDS
        self.create_subscription(Header, OBSERVED, self._on_observed, OBSERVED_QOS)
        # the controllers' heartbeats (walker_ros.liveness), checked on the wall clock
        ns = self.get_namespace().rstrip("/")  # the controllers run in the bridge's namespace
        self.liveness = Liveness((f"{ns}/{n}" for n in CONTROLLERS), self.bridge_params.silent_after_s)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, DIAGNOSTICS_QOS)
        self.create_timer(0.5, self._check_liveness, clock=self._wall)

    @property
    def bridge_params(self) -> BridgeParams:
        return self.config[BridgeParams]

    def make_gate(self, sources: tuple[str, ...], period_ns: int, first_ns: int = 0) -> CommandGate:
        """The lockstep's gate for ``sources``, with this bridge's observers (BridgeParams)."""
        bp = self.bridge_params
        return CommandGate(sources, period_ns, first_ns, observers=node_names(bp.lockstep_observers),
                           lead=bp.observer_lead)

    def subscribe_commands(self, lockstep: bool) -> None:
        """(Re)subscribe ``/joint_commands``: reliably in lockstep, best effort on a wall-clock loop."""
        if self._cmd_sub is not None:
            self.destroy_subscription(self._cmd_sub)
        self._cmd_sub = self.create_subscription(JointState, JOINT_COMMANDS, self._on_dds_command,
                                                 command_qos(lockstep), raw=True)

    def attach_plant(self, sim) -> None:
        """Run on the simulated plant ``sim``: with every sample its time on ``/clock`` and its ground
        truth on ``/odom``; its URDF on ``/robot_description`` (latched); ``~/pause`` and ``~/push``; paused
        from the start if ``start_paused``."""
        self.sim = sim
        self._clock_pub = self.create_tapped_publisher(ClockMsg, CLOCK, TOPIC_QOS[CLOCK])
        self.clock_from_samples()  # its own time is the one it publishes
        self._odom_pub = self.create_tapped_publisher(Odometry, ODOM, CONTROL_QOS)
        self._description_pub = self.create_publisher(String, ROBOT_DESCRIPTION, TOPIC_QOS[ROBOT_DESCRIPTION])
        self._description_pub.publish(String(data=sim.urdf()))  # latched: for RViz, Foxglove, late joiners
        self.create_service(SetBool, "~/pause", self._srv_pause)
        self.create_service(PushSrv, "~/push", self._srv_push)
        self.paused = self.bridge_params.start_paused

    def attach_odometry(self, publish_clock: bool) -> None:
        """Without a plant: ``/odom`` of :meth:`odometry` with every sample, and (``publish_clock``) the
        samples' time on ``/clock`` -- the robot's time, for nodes on ``use_sim_time``."""
        self._odom_pub = self.create_tapped_publisher(Odometry, ODOM, CONTROL_QOS)
        if publish_clock:
            self._clock_pub = self.create_tapped_publisher(ClockMsg, CLOCK, TOPIC_QOS[CLOCK])
            self.clock_from_samples()

    def odometry(self):
        """What ``/odom`` reports (msgs_py.odom.Plant: ``torso_pose``, ``torso_orientation``): the plant's
        ground truth, or None (no ``/odom``)."""
        return self.sim

    # -- the backend -----------------------------------------------------------------------------------
    def takes_commands(self) -> bool:
        """Whether a command would act now; the lockstep waits for the controllers only then (the sim
        always takes them; the hardware bridge only while armed)."""
        return True

    @abc.abstractmethod
    def poll(self) -> float:
        """Advance if it is time (never blocks); the wall time (s) until the next deadline, 0 after a
        period."""

    @abc.abstractmethod
    def read_sample(self) -> JointSample:
        """The joint sample to publish now, stamped."""

    @abc.abstractmethod
    def apply_command(self, cmd: JointCommand) -> None:
        """Act on one command (raise ``COMMAND_ERROR`` if it cannot be taken)."""

    @abc.abstractmethod
    def run_cycle(self, upto_ns: float | None) -> None:
        """One control period: :meth:`apply_held` ``(upto_ns)``, then the physics step or the bus cycle."""

    def admits(self, source: str) -> bool:
        """Whether a ``/joint_commands`` message sent by node ``source`` is decoded at all."""
        return True

    def hold(self, cmd: JointCommand) -> None:
        """Keep a decoded command that answers a published sample for the period it answers."""
        self.gate.hold(cmd.stamp_ns, cmd)

    def odom_frames(self) -> tuple[str, str]:
        """``/odom``'s ``header.frame_id`` and ``child_frame_id``."""
        return "odom", "torso"

    # -- input -----------------------------------------------------------------------------------------
    def _on_dds_command(self, data: bytes) -> None:
        """A ``/joint_commands`` message over DDS; in a composed graph one from a node of this process is
        ignored here: it came through the bus, in its sample's chain."""
        if self.intra_process is not None:
            try:
                source = header_from_cdr(data)[2]
            except (ValueError, IndexError, struct.error):
                source = None  # malformed: _on_command rejects it
            if source in self.intra_process.publishers(JOINT_COMMANDS):
                return
        self._on_command(data)

    def _on_command(self, data: bytes) -> None:
        """One serialized ``/joint_commands`` message: decoded (a malformed one rejected), counted by the
        lockstep's gate and held for the period it answers."""
        try:
            source = header_from_cdr(data)[2]
        except (ValueError, IndexError, struct.error):
            source = ""  # not even a header: decoded below only if "" is admitted, and rejected there
        if not self.admits(source):
            return
        try:
            cmd = joint_command_from_cdr(data, JOINT_COMMANDS)
        except CodecError as err:
            self.reject(JOINT_COMMANDS, err, source)
            return
        stamp = cmd.stamp_ns
        if not self.gate.receive(cmd.source, stamp):  # counts for the lockstep wait, also after a fall
            self.get_logger().warning(
                f"dropped a command from {cmd.source or '?'} stamped {stamp * 1e-9:.4f} s, after the latest "
                f"sample {self.gate.cur_ns * 1e-9:.4f} s", throttle_duration_sec=1.0)
            return
        self.hold(cmd)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """The controllers' heartbeats -- but not those of the controllers composed in this process with a
        composed bridge: they are alive while it is. Their once-a-second status is a timer event on the
        executor that the running bridge turns one event at a time every SPIN_EVERY_S, behind everything
        else that came; on a loaded machine (`make trial` beside a bench, load ~6) they came 2.6-3.5 s apart:
        false "silent" alarms."""
        local = self.intra_process.nodes() if self.intra_process is not None else frozenset()
        for status in msg.status:
            if status.name.rsplit("/", 1)[-1] not in local:
                self.liveness.heard(status.name)

    def _check_liveness(self) -> None:
        new, back = self.liveness.check()
        for name, seconds in new.items():
            source = name.rsplit("/", 1)[-1]
            waited = source in self.gate.sources and self.params.mode == "lockstep"
            if waited:  # the lockstep no longer waits for it, until it sends a command again
                self.gate.silent.add(source)
            self.get_logger().error(f"controller {name} silent for {seconds:.1f} s (no /diagnostics): "
                                    "hung or gone" + ("; the lockstep steps without waiting for its commands"
                                                      " until it sends one" if waited else ""))
        for name in back:
            self.get_logger().info(f"controller {name} heard again")

    def liveness_warning(self) -> str:
        """The silent controllers, for the status message ("" when none)."""
        silent = self.liveness.silent()
        return f"silent controller(s): {', '.join(silent)}" if silent else ""

    def liveness_values(self) -> dict[str, str]:
        return {"silent controllers": ", ".join(f"{n} {s:.1f} s" for n, s in self.liveness.silent().items())}

    def _on_observed(self, msg: Header) -> None:
        self.gate.observed(msg.frame_id, stamp_ns(msg.stamp.sec, msg.stamp.nanosec))

    def apply_held(self, upto_ns: float | None) -> None:
        """Apply, in arrival order, the held commands stamped ``<= upto_ns`` (all for ``math.inf``, none
        for ``None``: no sample answered yet); one the backend cannot take is rejected."""
        if upto_ns is None:
            return
        for cmd in self.gate.take(upto_ns):
            try:
                self.apply_command(cmd)
            except self.COMMAND_ERROR as err:
                self.reject(JOINT_COMMANDS, err, cmd.source)
                continue
            self.applied += 1

    # -- the loop --------------------------------------------------------------------------------------
    def spin_once(self, executor, timeout_sec: float = 0.05) -> None:
        """One turn of the node's main loop: advance if it may (:meth:`poll`), then let ``executor`` run
        callbacks (waiting at most ``timeout_sec``, less when a deadline is nearer). Right after a period
        the executor runs only if SPIN_EVERY_S has passed since it last did: a composed bridge, whose
        commands come in inside the period (walker_ros.intra), steps again at once, and one executor turn
        costs a good part of the period's own work (rclpy 7.1's EventsExecutor: about 75 us even when
        idle, here); a turn runs every callback that is ready by then."""
        wait = self.poll()
        if wait <= 0.0:
            now = time.monotonic()
            if now - self._spun_at < SPIN_EVERY_S:
                return
            self._spun_at = now
        executor.spin_once(timeout_sec=max(0.0, min(wait, timeout_sec)))

    def republish_paused(self) -> bool:
        """Paused (no ``~/step`` periods to run): the latest sample out again every REPUBLISH_S, so late
        subscribers still get it (``walker trial`` unpauses once the graph has answered it), in lockstep and
        in realtime alike; whether paused."""
        if not (self.paused and self.step_budget <= 0):
            return False
        if self.gate.now() - self.gate.published_at >= REPUBLISH_S:
            self.publish_sample()
        return True

    def poll_lockstep(self) -> float:
        """The lockstep: paused, republish now and then; else run one period once every source answered
        the previous sample (or the wait timed out: warned). Returns as :meth:`poll`."""
        gate = self.gate
        if self.republish_paused():
            return REPUBLISH_S
        bp = self.bridge_params
        timeout_s = bp.lockstep_timeout_s
        wait = gate.due(timeout_s, bp.observer_timeout_s, commands=self.takes_commands())
        if wait > 0:
            return wait
        if gate.timed_out:
            self.get_logger().warning(
                f"lockstep: no command from {', '.join(gate.missing)} for the sample at "
                f"{gate.prev_ns * 1e-9:.4f} s within {timeout_s} s; stepping with the held "
                f"commands ({gate.timeouts} timeouts)", throttle_duration_sec=1.0)
        if gate.observers_timed_out:
            self.get_logger().warning(
                f"lockstep: observer(s) {', '.join(gate.observers_timed_out)} more than {bp.observer_lead} "
                f"periods behind for {bp.observer_timeout_s} s (no {OBSERVED} acknowledgement); running on "
                "without them until they catch up -- what they record may have gaps")
        self.advance(gate.prev_ns)
        return 0.0

    def advance(self, upto_ns: float | None) -> None:
        """One control period (:meth:`run_cycle`), then the new sample out; paused once the plant's time
        reaches ``pause_at_s``."""
        self.run_cycle(upto_ns)
        self.gate.stepped()
        self.publish_sample()
        pause_at = self.bridge_params.pause_at_s
        if (pause_at and not self._paused_at_end and self.sim is not None
                and self.sim.time_s >= pause_at - 1e-9):  # once: ~/pause false runs on
            self.paused, self.step_budget, self._paused_at_end = True, 0, True
            self.get_logger().info(f"paused at t = {self.sim.time_s:.4f} s (pause_at_s)")

    # -- output ----------------------------------------------------------------------------------------
    def publish_sample(self) -> None:
        """``/joint_states`` (and, with a plant, ``/clock`` and ``/odom``) of :meth:`read_sample`."""
        sample = self.read_sample()
        stamp = stamp_ns(sample.stamp_sec, sample.stamp_nanosec)
        # published first: in a composed graph the sample's whole chain, its commands included, runs
        # inside the publish below (walker_ros.intra), and each command must find its sample published
        self.gate.published(stamp)
        self._js_pub.publish(joint_sample_cdr(sample))
        source = self.odometry()
        if source is not None and self._odom_pub is not None:
            clock, odom = ground_truth(source, stamp, *self.odom_frames())
            if self._clock_pub is not None:
                self._clock_pub.publish(clock)
                self.sample_time(stamp)
            self._odom_pub.publish(odom)

    # -- services --------------------------------------------------------------------------------------
    def _srv_pause(self, request, response):
        self.paused = bool(request.data)
        self.step_budget = 0
        self.gate.published_at = self.gate.now()  # the lockstep timeout counts from now
        response.success, response.message = True, "paused" if self.paused else "running"
        return response

    def _srv_push(self, request, response):
        """walker_interfaces/srv/Push: ``force_n`` for ``duration_s``, from sim time ``at_s`` (0 or a time
        past: now); with force and duration 0 the ``push_force_n`` and ``push_duration_s`` parameters. A
        value outside their ranges is refused, named."""
        p = self.bridge_params
        asked = {"force_n": request.force_n, "duration_s": request.duration_s}
        if not any(asked.values()):
            asked = {"force_n": p.push_force_n, "duration_s": p.push_duration_s}
        specs = param_specs(BridgeParams)
        for (name, value), param in zip(asked.items(), ("push_force_n", "push_duration_s"), strict=True):
            lo, hi = specs[param]["lo"], specs[param]["hi"]
            if not (math.isfinite(value) and lo <= value <= hi):
                response.success, response.message = False, f"{name} = {value} outside [{lo}, {hi}]"
                self.get_logger().warning(f"~/push refused: {response.message}")
                return response
        at_s = request.at_s
        if not math.isfinite(at_s):
            response.success, response.message = False, f"at_s = {at_s}: not a sim time"
            return response
        response.success = True
        response.message = self.sim.push(asked["force_n"], asked["duration_s"], at_s=at_s or None)
        self.get_logger().info(response.message)
        return response
