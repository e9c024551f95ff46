"""``sim_bridge``: the MuJoCo biped (sim_bridge.sim.WalkerSim) as a ROS 2 node, headless.

Publishes ``/joint_states`` (every sensor sample, stamped with the sim time), ``/clock`` (the sim time),
``/odom`` (ground truth: torso position and orientation, and its linear velocity in the world frame) and
``/diagnostics``; applies ``/joint_commands`` (by joint name, WalkerSim.command) and rejects malformed ones.

Lockstep (``mode: lockstep``, the default; deterministic): the command computed from sample ``k`` acts
during control period ``k + 1`` -- the one-period actuation delay of trials.batch. Each period:

1. publish sample ``k`` (stamp ``t_k``);
2. wait until every node of ``lockstep_sources`` (the ``header.frame_id`` of its commands) has sent a
   command stamped ``>= t_{k-1}`` (a newer stamp also counts: a node may skip a sample);
3. apply, in arrival order, the received commands stamped ``<= t_{k-1}`` (a command answering ``t_k``
   is held for the next period);
4. step the physics one control period; ``k += 1``.

A command stamped after the latest sample answers nothing published (e.g. one in flight across a reset)
and is dropped. Start-up (and after ``~/reset``): until every source has sent a command the physics does
not advance and sample 0 is republished every 0.05 s; the start push acts from the first physics step.
After ``lockstep_timeout_s`` (wall) without every source the bridge steps anyway with the held commands,
counts a timeout and warns, naming the missing source(s). ``mode: realtime``: a wall timer at
``control_period_s / speed_factor`` applies the latest commands, steps and publishes; nothing waits.

Services: ``~/reset`` (Trigger), ``~/pause`` (SetBool), ``~/step`` (Trigger: ``step_count`` periods while
paused), ``~/push`` (Trigger: ``push_force_n`` for ``push_duration_s`` on the torso). A fall (torso below
``fall_height_m``, or a loaded foot sliding faster than ``slip_speed_mps``) makes the joints limp (hip
efforts 0, leg velocities 0), ignores the controllers until ``~/reset`` and reports ERROR on
``/diagnostics``.

    ros2 run intermittent_walker sim_bridge --ros-args --params-file params/sim.yaml
    ros2 service call /sim_bridge/push std_srvs/srv/Trigger
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from gait.terrain import Terrain
from msgs_py.joints import JointSample, decode_joint_command, encode_joint_state
from msgs_py.odom import ground_truth
from msgs_py.records import CodecError
from msgs_py.topics import CLOCK, CONTROL_QOS, JOINT_COMMANDS, JOINT_STATES, ODOM, TOPIC_QOS
from walker_config import ParamError, spec
from walker_ros.lockstep import CommandGate, ns
from walker_ros.node import WalkerNode
from walker_ros.runtime import own_loop, run_node

from .falls import FallMonitor
from .sim import HIPS, LEGS, SensorModel, SimCommandError, WalkerSim

__all__ = ["COMMAND_QOS", "PHYSICS_STEP_S", "SimBridge", "SimBridgeParams", "main"]

PHYSICS_STEP_S = 0.0005  # the model's <option timestep> (checked against the model at start-up)
#: two publishers send one message each per sample: depth 1 would drop one
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
REPUBLISH_S = 0.05  # start-up: republish the current sample this often (wall)
WAITING_LOG_S = 2.0  # start-up: "waiting for ..." this often (wall)


@dataclass(frozen=True)
class SimBridgeParams:
    """The sim bridge node (sim_bridge.bridge_node)."""

    control_period_s: float = spec(0.001, "s", "control period: one sample and one command per period; a "
                                   "multiple of the 0.5 ms physics step", lo=0.0, lo_open=True, hi=1.0)
    mode: str = spec("lockstep", "", "lockstep: wait for the controllers' commands every period "
                     "(deterministic); realtime: a wall timer, no waiting", choices=("lockstep", "realtime"))
    speed_factor: float = spec(1.0, "1", "realtime mode: sim seconds per wall second", lo=0.0, lo_open=True,
                               hi=100.0)
    lockstep_sources: str = spec("kick_controller,swing_generator", "", "comma-separated node names "
                                 "(header.frame_id of /joint_commands) the lockstep waits for")
    lockstep_timeout_s: float = spec(0.5, "s", "wall time the lockstep waits for every source before it "
                                     "steps anyway", lo=0.0, lo_open=True)
    keyframe: str = spec("ready", "", "model keyframe to start from and to reset to",
                         choices=("ready", "standing"))
    start_push_n: float = spec(60.0, "N", "forward push on the torso from the first physics step (0: none)",
                               lo=-1000.0, hi=1000.0)
    start_push_s: float = spec(0.2, "s", "duration of the start push", lo=0.0, hi=10.0)
    push_force_n: float = spec(10.0, "N", "~/push: horizontal force on the torso (+ = forward)",
                               lo=-1000.0, hi=1000.0)
    push_duration_s: float = spec(0.15, "s", "~/push: duration", lo=0.0, hi=10.0)
    step_count: int = spec(1, "", "~/step: control periods to advance while paused", lo=1, hi=1_000_000)
    start_paused: bool = spec(False, "", "start paused (sample 0 is still published and answered): a "
                              "recorder or monitor unpauses with ~/pause false once it listens")
    fall_height_m: float = spec(0.35, "m", "the walker has fallen when the torso is lower", lo=0.0)
    slip_speed_mps: float = spec(0.5, "m/s", "the walker has fallen when a loaded foot slides faster",
                                 lo=0.0, lo_open=True)
    sensor_position_std: float = spec(0.0, "m or rad", "white noise on every joint position (start-up only)",
                                      lo=0.0, hi=0.1)
    sensor_velocity_std: float = spec(0.0, "m/s or rad/s", "white noise on every joint velocity "
                                      "(start-up only)", lo=0.0, hi=10.0)
    sensor_delay_samples: int = spec(0, "", "transport delay of /joint_states in samples (start-up only)",
                                     lo=0, hi=100)
    sensor_seed: int = spec(0, "", "seed of the sensor noise", lo=0)
    floor_friction: float = spec(0.0, "1", "the floor's sliding friction (start-up; 0: the model's, 1.0)",
                                 lo=0.0, hi=10.0)
    terrain: str = spec("flat", "", "the ground (start-up): flat, or stairs:H:N -- N steps of H m up, then "
                        "down, as the energy planner's terrain hint (gait.terrain)")
    odom_frame: str = spec("odom", "", "/odom header.frame_id")
    child_frame: str = spec("torso", "", "/odom child_frame_id")

    def __post_init__(self) -> None:
        n = round(self.control_period_s / PHYSICS_STEP_S)
        if n < 1 or abs(n * PHYSICS_STEP_S - self.control_period_s) > 1e-9:
            raise ParamError(f"control_period_s: {self.control_period_s} s is not a multiple of the "
                             f"physics step {PHYSICS_STEP_S} s")
        Terrain.parse(self.terrain)  # a named ParamError for a malformed one
        for key in ("odom_frame", "child_frame"):
            if not getattr(self, key).strip():
                raise ParamError(f"{key}: must not be empty")
        names = [s.strip() for s in self.lockstep_sources.split(",")]
        if any(not s for s in names) and self.lockstep_sources.strip():
            raise ParamError(f"lockstep_sources: empty name in {self.lockstep_sources!r}")

    @property
    def sources(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s.strip() for s in self.lockstep_sources.split(",") if s.strip()))

    @property
    def substeps(self) -> int:
        return round(self.control_period_s / PHYSICS_STEP_S)


class SimBridge(WalkerNode):
    """The sim bridge. Drive it with :meth:`spin_once` (lockstep runs there, never inside a callback)."""

    def __init__(self, **kwargs):
        super().__init__("sim_bridge", (SimBridgeParams,), **kwargs)
        p = self.params
        self.sim = WalkerSim(keyframe=p.keyframe, sensor_model=SensorModel(
            p.sensor_position_std, p.sensor_velocity_std, p.sensor_delay_samples, p.sensor_seed),
            floor_friction=p.floor_friction or None, terrain=Terrain.parse(p.terrain))
        self._measured = None
        if abs(self.sim.dt_s - PHYSICS_STEP_S) > 1e-12:
            raise RuntimeError(f"model timestep {self.sim.dt_s} s, expected {PHYSICS_STEP_S} s")
        self._js_pub = self.create_publisher(JointState, JOINT_STATES, CONTROL_QOS)
        self._clock_pub = self.create_publisher(ClockMsg, CLOCK, TOPIC_QOS[CLOCK])
        self._odom_pub = self.create_publisher(Odometry, ODOM, CONTROL_QOS)
        self.create_subscription(JointState, JOINT_COMMANDS, self._on_command, COMMAND_QOS)
        self.create_service(Trigger, "~/reset", self._srv_reset)
        self.create_service(SetBool, "~/pause", self._srv_pause)
        self.create_service(Trigger, "~/step", self._srv_step)
        self.create_service(Trigger, "~/push", self._srv_push)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)  # timers never run on /clock (our own)
        self._timer = None
        self.paused = p.start_paused
        self._step_budget = 0
        self._reset_state()
        self.on_config(self._apply_config)
        self._make_timer(p)
        self._publish_sample()

    @property
    def params(self) -> SimBridgeParams:
        return self.config[SimBridgeParams]

    # -- state -----------------------------------------------------------------------------------------
    def _reset_state(self) -> None:
        self.steps = 0
        self.applied = 0
        self.ignored = 0  # commands received after a fall
        self.fell = ""
        self._falls = FallMonitor()
        self.rejected.clear()
        p = self.params
        self.gate = CommandGate(p.sources, ns(p.control_period_s), ns(self.sim.time_s))
        self._push_armed = True
        self._waiting_logged_at = -math.inf

    def _apply_config(self, config: tuple) -> None:
        new, old = config[SimBridgeParams], self.params
        if (new.mode, new.control_period_s, new.speed_factor) != (old.mode, old.control_period_s,
                                                                   old.speed_factor):
            self._make_timer(new)
        self.gate.sources, self.gate.period_ns = new.sources, ns(new.control_period_s)

    def _make_timer(self, p: SimBridgeParams) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if p.mode == "realtime":
            self._timer = self.create_timer(p.control_period_s / p.speed_factor, self._on_realtime_tick,
                                            clock=self._wall)

    # -- input -----------------------------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        try:
            cmd = decode_joint_command(msg, JOINT_COMMANDS)
        except CodecError as err:
            self.reject(JOINT_COMMANDS, err)
            return
        stamp = cmd.stamp_ns
        if not self.gate.receive(cmd.source, stamp):  # counts for the lockstep wait, also after a fall
            self.get_logger().warning(
                f"dropped a command from {cmd.source or '?'} stamped {stamp * 1e-9:.4f} s, after the latest "
                f"sample {self.gate.cur_ns * 1e-9:.4f} s", throttle_duration_sec=1.0)
            return
        if self.fell:
            self.ignored += 1
            return
        self.gate.hold(stamp, cmd)

    def _apply_commands(self, upto_ns: int | None) -> None:
        """Apply, in arrival order, the held commands stamped ``<= upto_ns`` (all for ``math.inf``)."""
        if upto_ns is None:
            return
        for cmd in self.gate.take(upto_ns):
            try:
                self.sim.command(cmd.position, cmd.velocity, cmd.effort)
            except SimCommandError as err:
                self.reject(JOINT_COMMANDS, err)
                continue
            self.applied += 1

    # -- the loop --------------------------------------------------------------------------------------
    def spin_once(self, executor, timeout_sec: float = 0.05) -> None:
        """One turn of the node's main loop: advance the lockstep if it may, then let ``executor`` run
        callbacks (waiting at most ``timeout_sec``, less when a deadline is nearer)."""
        wait = self.poll()
        executor.spin_once(timeout_sec=max(0.0, min(wait, timeout_sec)))

    def poll(self) -> float:
        """Lockstep: step once if the commands are in (or the wait timed out); never blocks. Returns the
        wall time (s) until the next deadline, 0 after a step."""
        p = self.params
        if p.mode != "lockstep":
            return REPUBLISH_S
        now = time.monotonic()
        gate = self.gate
        if self.steps == 0:  # start-up: every source must be there
            absent = gate.absent()
            if absent:
                gate.missing = tuple(absent)
                if now - self._waiting_logged_at >= WAITING_LOG_S:
                    self._waiting_logged_at = now
                    self.get_logger().info(f"waiting for {JOINT_COMMANDS} from {', '.join(absent)}")
                if now - gate.published_at >= REPUBLISH_S:
                    self._publish_sample()
                    return REPUBLISH_S
                return gate.published_at + REPUBLISH_S - now
        if self.paused and self._step_budget <= 0:
            if now - gate.published_at >= REPUBLISH_S:  # late subscribers still get the sample
                self._publish_sample()
            return REPUBLISH_S
        wait = gate.due(p.lockstep_timeout_s)
        if wait > 0:
            return wait
        if gate.timed_out:
            self.get_logger().warning(
                f"lockstep: no command from {', '.join(gate.missing)} for the sample at "
                f"{gate.prev_ns * 1e-9:.4f} s within {p.lockstep_timeout_s} s; stepping with the held "
                f"commands ({gate.timeouts} timeouts)", throttle_duration_sec=1.0)
        self._advance(gate.prev_ns)
        return 0.0

    def _on_realtime_tick(self) -> None:
        if self.params.mode != "realtime" or (self.paused and self._step_budget <= 0):
            return
        self._advance(math.inf)

    def _advance(self, upto_ns) -> None:
        """Apply the commands due, step one control period, check for a fall, publish the new sample."""
        p = self.params
        if self.paused:
            self._step_budget -= 1
        if not self.fell:
            self._apply_commands(upto_ns)
        else:
            self.gate.clear()
        if self._push_armed:
            self._push_armed = False
            if p.start_push_n:
                self.sim.push(p.start_push_n, p.start_push_s)
        self.sim.step(p.substeps)
        self.steps += 1
        if not self.fell:
            self._check_fall(p)
        self.gate.stepped()
        self._publish_sample()

    def _check_fall(self, p: SimBridgeParams) -> None:
        self._falls.fall_height_m, self._falls.slip_speed_mps = p.fall_height_m, p.slip_speed_mps
        reason = self._falls.check(self.sim)
        if reason:
            self.fell = f"t = {self.sim.time_s:.3f} s: {reason}"
            self.gate.clear()
            self.sim.command(effort=dict.fromkeys(HIPS, 0.0), velocity=dict.fromkeys(LEGS, 0.0))
            self.get_logger().error(f"fell: {self.fell}; joints limp, commands ignored until ~/reset")

    # -- output ----------------------------------------------------------------------------------------
    def _publish_sample(self) -> None:
        # a new sample goes through the sensor model once; republishing (start-up, paused) sends it again,
        # so the noise and delay do not depend on how long the graph took to come up
        if self._measured is None or self._measured.time_s != self.sim.time_s:
            self._measured = self.sim.measure()
        s = self._measured
        stamp = ns(s.time_s)
        sec, nanosec = divmod(stamp, 1_000_000_000)
        effort = {j: s.effort.get(j, 0.0) for j in s.position}  # passive joints: no actuator force
        self._js_pub.publish(encode_joint_state(JointSample(sec, nanosec, s.position, s.velocity, effort)))
        clock, odom = ground_truth(self.sim, stamp, self.params.odom_frame, self.params.child_frame)
        self._clock_pub.publish(clock)
        self._odom_pub.publish(odom)
        self.gate.published(stamp)

    def diagnostic_values(self) -> dict[str, str]:
        return {
            "mode": self.params.mode, "paused": str(self.paused), "sim time s": f"{self.sim.time_s:.4f}",
            "steps": str(self.steps), **self.gate.values(), "commands applied": str(self.applied),
            "commands rejected": str(self.rejected[JOINT_COMMANDS]),
            "commands ignored (fallen)": str(self.ignored),
            "fell": str(bool(self.fell)), "fall reason": self.fell,
        }

    def diagnostic_summary(self) -> tuple[bytes, str]:  # ERROR on a fall; lockstep timeouts WARN
        total = sum(self.rejected.values())
        if self.fell:
            return DiagnosticStatus.ERROR, f"fell: {self.fell}"
        if total or self.gate.timeouts:
            return (DiagnosticStatus.WARN,
                    f"{total} input message(s) rejected, {self.gate.timeouts} lockstep timeout(s)")
        return DiagnosticStatus.OK, "ok"

    # -- services --------------------------------------------------------------------------------------
    def _srv_reset(self, request, response):
        self.sim.reset(self.params.keyframe)
        self._step_budget = 0
        self._reset_state()
        self._publish_sample()
        response.success, response.message = True, f"reset to keyframe {self.params.keyframe!r}"
        self.get_logger().info(response.message)
        return response

    def _srv_pause(self, request, response):
        self.paused = bool(request.data)
        self._step_budget = 0
        self.gate.published_at = time.monotonic()  # the lockstep timeout counts from now
        response.success, response.message = True, "paused" if self.paused else "running"
        return response

    def _srv_step(self, request, response):
        if not self.paused:
            response.success, response.message = False, "not paused (call ~/pause true first)"
            return response
        n = self.params.step_count
        self._step_budget += n
        self.gate.published_at = time.monotonic()
        response.success, response.message = True, f"stepping {n} control period(s)"
        return response

    def _srv_push(self, request, response):
        p = self.params
        response.success, response.message = True, self.sim.push(p.push_force_n, p.push_duration_s)
        self.get_logger().info(response.message)
        return response


def main(args: list[str] | None = None) -> int:
    """walker_ros.runtime.run_node with the bridge's own loop (SimBridge.spin_once: executor.spin_once + the
    lockstep); exit status 2 for a parameter error, named."""
    return run_node(SimBridge, args, spin=own_loop)


if __name__ == "__main__":
    raise SystemExit(main())
