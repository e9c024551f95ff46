"""``sim_bridge``: the MuJoCo biped (sim_bridge.sim.WalkerSim) as a ROS 2 node, headless.

Publishes ``/joint_states`` (every sensor sample, stamped with the sim time), ``/clock`` (the sim time),
``/odom`` (ground truth: torso position and orientation, and its linear velocity in the world frame) and
``/diagnostics``; applies ``/joint_commands`` (by joint name, WalkerSim.command) and rejects malformed ones.
That surface, the lockstep's wait and ``~/pause`` and ``~/push`` are walker_ros.bridge.BridgeNode's (shared
with the hardware bridge); this module is the MuJoCo backend.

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
counts a timeout and warns, naming the missing source(s). In lockstep ``/joint_commands`` is read
reliably, as the controllers read the samples with ``lockstep: true``, so no period runs on held commands
because a message was lost; observers named in ``lockstep_observers`` (``walker trial`` names its recorder
and monitor) hold the plant back too (walker_ros.lockstep). ``mode: realtime``: a wall timer at
``control_period_s / speed_factor`` applies the latest commands, steps and publishes; nothing waits (paused,
the latest sample goes out again every ``REPUBLISH_S``, as in lockstep).

Services: ``~/reset`` (Trigger), ``~/pause`` (SetBool), ``~/step`` (Trigger: ``step_count`` periods while
paused), ``~/push`` (walker_interfaces/srv/Push: ``force_n`` for ``duration_s`` on the torso; an empty
request uses ``push_force_n`` and ``push_duration_s``). A fall (torso below
``fall_height_m``, or a loaded foot sliding faster than ``slip_speed_mps``) makes the joints limp (hip
efforts 0, leg velocities 0), ignores the controllers until ``~/reset`` and reports ERROR on
``/diagnostics``.

    ros2 run intermittent_walker sim_bridge --ros-args --params-file params/sim.yaml
    ros2 service call /sim_bridge/push walker_interfaces/srv/Push "{force_n: -10.0, duration_s: 0.15}"
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticStatus
from std_srvs.srv import Trigger

from gait.terrain import Terrain
from msgs_py.joints import JointCommand, JointSample
from msgs_py.topics import JOINT_COMMANDS, JOINT_STATES, ODOM
from walker_config import ParamError, spec
from walker_ros.bridge import DEFAULT_SOURCES, REPUBLISH_S, BridgeNode, node_names
from walker_ros.lockstep import ns
from walker_ros.node import NodeConfig
from walker_ros.runtime import own_loop, run_node

from .falls import FallMonitor
from .sim import HIPS, LEGS, SensorModel, SimCommandError, WalkerSim

__all__ = ["PHYSICS_STEP_S", "SimBridge", "SimBridgeParams", "main"]

PHYSICS_STEP_S = 0.0005  # the model's <option timestep> (checked against the model at start-up)
WAITING_LOG_S = 2.0  # start-up: "waiting for ..." this often (wall)


@dataclass(frozen=True)
class SimBridgeParams:
    """The sim bridge node (sim_bridge.bridge_node); with walker_ros.bridge.BridgeParams."""

    control_period_s: float = spec(0.001, "s", "control period: one sample and one command per period; a "
                                   "multiple of the 0.5 ms physics step", lo=0.0, lo_open=True, hi=1.0)
    mode: str = spec("lockstep", "", "lockstep: wait for the controllers' commands every period "
                     "(deterministic); realtime: a wall timer, no waiting", choices=("lockstep", "realtime"))
    speed_factor: float = spec(1.0, "1", "realtime mode: sim seconds per wall second", lo=0.0, lo_open=True,
                               hi=100.0)
    lockstep_sources: str = spec(DEFAULT_SOURCES, "", "comma-separated node names "
                                 f"(header.frame_id of {JOINT_COMMANDS}) the lockstep waits for")
    step_count: int = spec(1, "", "~/step: control periods to advance while paused", lo=1, hi=1_000_000)
    fall_height_m: float = spec(0.35, "m", "the walker has fallen when the torso is lower", lo=0.0)
    slip_speed_mps: float = spec(0.5, "m/s", "the walker has fallen when a loaded foot slides faster",
                                 lo=0.0, lo_open=True)
    sensor_position_std: float = spec(0.0, "m or rad", "white noise on every joint position (start-up only)",
                                      lo=0.0, hi=0.1)
    sensor_velocity_std: float = spec(0.0, "m/s or rad/s", "white noise on every joint velocity "
                                      "(start-up only)", lo=0.0, hi=10.0)
    sensor_delay_samples: int = spec(0, "", f"transport delay of {JOINT_STATES} in samples (start-up only)",
                                     lo=0, hi=100)
    sensor_seed: int = spec(0, "", "seed of the sensor noise", lo=0)
    terrain: str = spec("flat", "", "the ground (start-up): flat, or stairs:H:N -- N steps of H m up, then "
                        "down, as the energy planner's terrain hint (gait.terrain)")
    boom: str = spec("slides", "", "the boom (start-up): slides (two massless slides, robot.xml) or radial "
                     "(a lab boom's arm: yaw and elevation hinges, mass, bending, friction, a parallelogram; "
                     "sim_bridge.boom); /joint_states stay planar either way", choices=("slides", "radial"))
    odom_frame: str = spec("odom", "", f"{ODOM} header.frame_id")
    child_frame: str = spec("torso", "", f"{ODOM} child_frame_id")

    def __post_init__(self) -> None:
        n = round(self.control_period_s / PHYSICS_STEP_S)
        if n < 1 or abs(n * PHYSICS_STEP_S - self.control_period_s) > 1e-9:
            raise ParamError(f"control_period_s: {self.control_period_s} s is not a multiple of the "
                             f"physics step {PHYSICS_STEP_S} s")
        flat = Terrain.parse(self.terrain).flat  # a named ParamError for a malformed one
        if not flat and self.boom == "radial":
            raise ParamError(f"terrain {self.terrain}: not on the radial boom (the stairs' treads are "
                             "straight boxes, and the radial robot walks on a circle); use boom: slides")
        for key in ("odom_frame", "child_frame"):
            if not getattr(self, key).strip():
                raise ParamError(f"{key}: must not be empty")
        names = [s.strip() for s in self.lockstep_sources.split(",")]
        if any(not s for s in names) and self.lockstep_sources.strip():
            raise ParamError(f"lockstep_sources: empty name in {self.lockstep_sources!r}")

    @property
    def sources(self) -> tuple[str, ...]:
        return node_names(self.lockstep_sources)

    @property
    def substeps(self) -> int:
        return round(self.control_period_s / PHYSICS_STEP_S)


class SimBridge(BridgeNode):
    """The sim bridge. Drive it with :meth:`spin_once` (lockstep runs there, never inside a callback)."""

    COMMAND_ERROR = SimCommandError

    def __init__(self, **kwargs):
        super().__init__("sim_bridge", SimBridgeParams, **kwargs)
        p, bp = self.params, self.bridge_params
        self.attach_plant(WalkerSim(keyframe=bp.keyframe, sensor_model=SensorModel(
            p.sensor_position_std, p.sensor_velocity_std, p.sensor_delay_samples, p.sensor_seed),
            floor_friction=bp.floor_friction or None, terrain=Terrain.parse(p.terrain), boom=p.boom))
        self._measured = None
        if abs(self.sim.dt_s - PHYSICS_STEP_S) > 1e-12:
            raise RuntimeError(f"model timestep {self.sim.dt_s} s, expected {PHYSICS_STEP_S} s")
        self.create_service(Trigger, "~/reset", self._srv_reset)
        self.create_service(Trigger, "~/step", self._srv_step)
        self._timer = None
        self._reset_state()
        self.on_config(self._apply_config)
        self._make_timer(p)
        self.publish_sample()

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
        self.gate = self.make_gate(p.sources, ns(p.control_period_s), ns(self.sim.time_s))
        self._push_armed = True
        self._waiting_logged_at = -math.inf

    def _apply_config(self, config: NodeConfig) -> None:
        new, old = config[SimBridgeParams], self.params
        if (new.mode, new.control_period_s, new.speed_factor) != (old.mode, old.control_period_s,
                                                                   old.speed_factor):
            self._make_timer(new)
        if new.mode != old.mode:
            self.subscribe_commands(new.mode == "lockstep")
        self.gate.sources, self.gate.period_ns = new.sources, ns(new.control_period_s)

    def _make_timer(self, p: SimBridgeParams) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if p.mode == "realtime":
            self._timer = self.create_timer(p.control_period_s / p.speed_factor, self._on_realtime_tick,
                                            clock=self._wall)

    # -- the backend -----------------------------------------------------------------------------------
    def hold(self, cmd: JointCommand) -> None:
        if self.fell:
            self.ignored += 1
            return
        super().hold(cmd)

    def apply_command(self, cmd: JointCommand) -> None:
        self.sim.command(cmd.position, cmd.velocity, cmd.effort)

    def poll(self) -> float:
        """Lockstep: step once if the commands are in (or the wait timed out); never blocks. Returns the
        wall time (s) until the next deadline, 0 after a step."""
        if self.params.mode != "lockstep":
            return REPUBLISH_S
        if self.steps == 0:  # start-up: every source must be there
            wait = self._wait_for_sources()
            if wait is not None:
                return wait
        return self.poll_lockstep()

    def _wait_for_sources(self) -> float | None:
        """Start-up: until every source has sent a command, republish sample 0; the wall time until the
        next republish, or None once every source is there."""
        gate = self.gate
        absent = gate.absent()
        if not absent:
            return None
        now = time.monotonic()
        gate.missing = tuple(absent)
        if now - self._waiting_logged_at >= WAITING_LOG_S:
            self._waiting_logged_at = now
            self.get_logger().info(f"waiting for {JOINT_COMMANDS} from {', '.join(absent)}")
        if now - gate.published_at >= REPUBLISH_S:
            self.publish_sample()
            return REPUBLISH_S
        return gate.published_at + REPUBLISH_S - now

    def _on_realtime_tick(self) -> None:
        if self.params.mode != "realtime" or self.republish_paused():
            return
        self.advance(math.inf)

    def run_cycle(self, upto_ns: float | None) -> None:
        """Apply the commands due, step one control period, check for a fall."""
        p = self.params
        if self.paused:
            self.step_budget -= 1
        if not self.fell:
            self.apply_held(upto_ns)
        else:
            self.gate.clear()
        if self._push_armed:
            self._push_armed = False
            bp = self.bridge_params
            if bp.start_push_n:
                self.sim.push(bp.start_push_n, bp.start_push_s)
        self.sim.step(p.substeps)
        self.steps += 1
        if not self.fell:
            self._check_fall(p)

    def _check_fall(self, p: SimBridgeParams) -> None:
        self._falls.fall_height_m, self._falls.slip_speed_mps = p.fall_height_m, p.slip_speed_mps
        reason = self._falls.check(self.sim)
        if reason:
            self.fell = f"t = {self.sim.time_s:.3f} s: {reason}"
            self.gate.clear()
            self.sim.command(effort=dict.fromkeys(HIPS, 0.0), velocity=dict.fromkeys(LEGS, 0.0))
            self.get_logger().error(f"fell: {self.fell}; joints limp, commands ignored until ~/reset")

    def read_sample(self) -> JointSample:
        # a new sample goes through the sensor model once; republishing (start-up, paused) sends it again,
        # so the noise and delay do not depend on how long the graph took to come up
        if self._measured is None or self._measured.time_s != self.sim.time_s:
            self._measured = self.sim.measure()
        s = self._measured
        sec, nanosec = divmod(ns(s.time_s), 1_000_000_000)
        effort = {j: s.effort.get(j, 0.0) for j in s.position}  # passive joints: no actuator force
        return JointSample(sec, nanosec, s.position, s.velocity, effort)

    def odom_frames(self) -> tuple[str, str]:
        return self.params.odom_frame, self.params.child_frame

    # -- diagnostics -----------------------------------------------------------------------------------
    def diagnostic_values(self) -> dict[str, str]:
        return {
            "mode": self.params.mode, "boom": self.params.boom, "paused": str(self.paused),
            "sim time s": f"{self.sim.time_s:.4f}",
            "steps": str(self.steps), **self.gate.values(), "commands applied": str(self.applied),
            "commands rejected": str(self.rejected[JOINT_COMMANDS]),
            "commands ignored (fallen)": str(self.ignored),
            "fell": str(bool(self.fell)), "fall reason": self.fell, **self.liveness_values(),
        }

    def diagnostic_summary(self) -> tuple[bytes, str]:  # ERROR on a fall; lockstep timeouts WARN
        total = sum(self.rejected.values())
        if self.fell:
            return DiagnosticStatus.ERROR, f"fell: {self.fell}"
        silent = self.liveness_warning()
        if total or self.gate.timeouts or silent:
            return (DiagnosticStatus.WARN, "; ".join(filter(None, [
                f"{total} input message(s) rejected, {self.gate.timeouts} lockstep timeout(s)"
                if total or self.gate.timeouts else "", silent])))
        return DiagnosticStatus.OK, "ok"

    # -- services (~/pause and ~/push: walker_ros.bridge) ----------------------------------------------
    def _srv_reset(self, request, response):
        keyframe = self.bridge_params.keyframe
        self.sim.reset(keyframe)
        self.step_budget = 0
        self._reset_state()
        self.publish_sample()
        response.success, response.message = True, f"reset to keyframe {keyframe!r}"
        self.get_logger().info(response.message)
        return response

    def _srv_step(self, request, response):
        if not self.paused:
            response.success, response.message = False, "not paused (call ~/pause true first)"
            return response
        n = self.params.step_count
        self.step_budget += n
        self.gate.published_at = time.monotonic()
        response.success, response.message = True, f"stepping {n} control period(s)"
        return response


def main(args: list[str] | None = None) -> int:
    """walker_ros.runtime.run_node with the bridge's own loop (SimBridge.spin_once: executor.spin_once + the
    lockstep); exit status 2 for a parameter error, named."""
    return run_node(SimBridge, args, spin=own_loop)


if __name__ == "__main__":
    raise SystemExit(main())
