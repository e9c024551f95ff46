"""``hardware_bridge``: the robot's motors over CAN (hardware_bridge.core) as a ROS 2 node.

The same topic surface as the sim bridge -- ``/joint_states`` out, ``/joint_commands`` in, ``/diagnostics``
-- so the controllers cannot tell them apart. Every period (``control_period_s``, 500 Hz by default) the
bridge runs one bus cycle: the safety machine (hardware_bridge.safety) decides what each motor gets, the
frames go out, the replies come back, and the joint sample is published. The topic surface, the lockstep's
wait and ``~/pause``, ``~/push`` are walker_ros.bridge.BridgeNode's; this module is the CAN backend.

Safety (DESIGN §5): the bridge starts INACTIVE -- bus open, motors disabled, states read -- and energizes
nothing until ``~/arm`` (std_srvs/Trigger) is called; ``~/disarm`` disables, ``~/estop`` (or ``true`` on
``/walker/estop``, std_msgs/Bool) disables at once and latches until ``~/clear``. Commands stale for
``watchdog_periods`` put every joint into damping; faults are named on ``/diagnostics``. ``~/arm`` and
``~/clear`` answer only while every node holding a client of them is on ``service_allowlist`` (the trial
monitor, ``ros2 service call``'s node); ``~/disarm``, ``~/estop`` and ``~/damp`` (damping, then disabled:
an aborted trial's soft stop) answer everyone, and so does ``~/preflight`` (hardware_bridge.preflight: what
refuses a hardware trial now). A change of the safety state goes out on ``/diagnostics`` at once.

Who may command: ``/joint_commands`` is taken only while every publisher on it is a node on
``command_allowlist`` -- each name once, as the ROS graph says (asked every 0.2 s, and before acting on a
message whenever the subscription's publisher count changed) -- and only from messages whose
``header.frame_id`` (the sending node) is on it. rclpy 7.1.6 gives a subscriber no publisher gid, so a
message cannot be traced to its endpoint: while any other publisher is on the graph, every command is
refused and reported (fail closed; the watchdog then damps the joints). The PyPI Fast DDS has no
DDS-Security, so this guard plus discovery on LOCALHOST (or an explicit ``ROS_STATIC_PEERS`` list for a
workstation) is the door: node names are not credentials.

Modes: ``realtime`` (the robot: periods on a fixed grid of the wall clock, a late cycle skipping to the
next grid point, counted as overruns) or ``lockstep`` (with ``emulate``: the cycle waits, up to
``lockstep_timeout_s``, for a command from every allowlisted node answering the previous sample -- the sim
bridge's one-period actuation delay -- so a CAN-in-the-loop run is deterministic in the robot's time).
``emulate: true`` puts the buses on python-can's ``virtual`` interface and runs hardware_bridge.emulator
in this process, with the MuJoCo biped as the plant; the bridge then also publishes ``/clock`` (the plant's
time) and ``/odom`` (the plant's ground truth) and offers ``~/pause`` and ``~/push`` as the sim bridge does.

    ros2 run intermittent_walker hardware_bridge --ros-args -p can_config:=params/can.yaml
    ros2 service call /hardware_bridge/arm std_srvs/srv/Trigger
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass

import can
from diagnostic_msgs.msg import DiagnosticStatus
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from msgs_py.joints import JointCommand, JointSample
from msgs_py.topics import ESTOP, JOINT_COMMANDS, JOINT_STATES, USER_QOS
from walker_config import ParamError, spec
from walker_ros.bridge import DEFAULT_SOURCES, BridgeNode, node_names
from walker_ros.lockstep import ns
from walker_ros.runtime import own_loop, run_node

from .config import load_can_config
from .core import BridgeCore, feedforward_notes
from .preflight import preflight
from .safety import CommandError, State

__all__ = ["ROS2CLI_CALLER", "HardwareBridge", "HardwareBridgeParams", "main"]

#: the node `ros2 service call` makes for a std_srvs/Trigger call (ros2cli's ros2service, jazzy)
ROS2CLI_CALLER = "_ros2cli_requester_std_srvs_Trigger"

GRAPH_CHECK_S = 0.2  # wall: how often the bridge asks the graph who publishes /joint_commands
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's name for an endpoint whose participant is not yet discovered
UNNAMED_GRACE_S = 1.0


@dataclass(frozen=True)
class HardwareBridgeParams:
    """The hardware bridge node (hardware_bridge.bridge_node); with walker_ros.bridge.BridgeParams."""

    can_config: str = spec("", "", "path of the CAN configuration ('' : the package's params/can.yaml)")
    control_period_s: float = spec(0.002, "s", f"one bus cycle and one {JOINT_STATES} sample per period",
                                   lo=0.0005, hi=0.1)
    mode: str = spec("realtime", "", "realtime: a wall timer (the robot); lockstep: wait for the "
                     "controllers each period (emulate only)", choices=("realtime", "lockstep"))
    reply_timeout_s: float = spec(0.0, "s", "how long a cycle waits for the replies (0: 80 % of the period; "
                                  "lockstep: 0.2 s)", lo=0.0, hi=1.0)
    command_allowlist: str = spec(DEFAULT_SOURCES, "", "comma-separated node names whose "
                                  f"{JOINT_COMMANDS} are taken (the lockstep waits for each)")
    service_allowlist: str = spec(f"walker_trial_monitor,{ROS2CLI_CALLER}", "", "comma-separated node "
                                  "names that may call ~/arm and ~/clear (walker trial's monitor; "
                                  f"`ros2 service call`'s node, {ROS2CLI_CALLER}); while any other node "
                                  "holds a client of one of them, every call of it is refused, naming the "
                                  "node. ~/disarm and ~/estop are open to every node")
    emulate: bool = spec(False, "", "virtual buses + the motor emulator with the MuJoCo biped in this "
                         "process (CAN-in-the-loop)")
    arm_ramp_s: float = spec(-1.0, "s", "override of can.yaml safety.arm_ramp_s (< 0: as in the file)",
                             lo=-1.0, hi=60.0)
    publish_clock: bool = spec(False, "", "the robot (not emulated): publish the robot's time on /clock -- "
                               "control periods since the bridge started, on the period grid -- and stamp "
                               "the samples with it, for a graph on use_sim_time (walker trial --robot can)")
    emulate_faults: str = spec("", "", "emulate: faults of the emulated robot, KIND[:TARGET][=VALUE][@T] "
                               "comma-separated, T in the robot's time (s, default 0: before the first "
                               "frame); kinds: silent:JOINT, error:JOINT=CODE, hot:JOINT=DEGC, "
                               "offset:JOINT=D, bus-off:BUS=S, sensors-silent (hardware_bridge.emulator)")
    emulate_boom: str = spec("slides", "", "emulate: the emulated robot's boom -- slides (the planar model's "
                             "two massless slides) or radial (a lab boom's arm with its mass, pivot friction "
                             "and bending, sim_bridge.boom.RadialBoom, of can.yaml's sensors.boom radius and "
                             "pivot height)", choices=("slides", "radial"))

    def __post_init__(self) -> None:
        if self.mode == "lockstep" and not self.emulate:
            raise ParamError("mode: lockstep needs emulate: true (a real robot does not wait)")
        if self.emulate_faults and not self.emulate:
            raise ParamError("emulate_faults: only for the emulated robot (emulate: true)")
        if self.emulate_boom != "slides" and not self.emulate:
            raise ParamError("emulate_boom: only for the emulated robot (emulate: true); the robot's boom is "
                             "the one it is on")
        if self.publish_clock and self.emulate:
            raise ParamError("publish_clock: the emulated robot publishes its plant's /clock already")

    @property
    def allowlist(self) -> tuple[str, ...]:
        return node_names(self.command_allowlist)

    @property
    def callers(self) -> tuple[str, ...]:
        return node_names(self.service_allowlist)


def _node_name(node: str, namespace: str) -> str:
    """A node's name as the allowlists give it: bare at the top level, ``ns/name`` in a namespace."""
    return node if namespace in ("/", "") else f"{namespace.rstrip('/')}/{node}"


class HardwareBridge(BridgeNode):
    """The bridge node; drive it with :meth:`spin_once` (the bus cycle never runs inside a callback)."""

    HARDWARE_ID = "intermittent_walker/can"
    COMMAND_ERROR = CommandError

    def __init__(self, **kwargs):
        super().__init__("hardware_bridge", HardwareBridgeParams, **kwargs)
        p, bp = self.params, self.bridge_params
        config = load_can_config(p.can_config or None)
        if p.arm_ramp_s >= 0:
            config = dataclasses.replace(config, safety=dataclasses.replace(config.safety,
                                                                            arm_ramp_s=p.arm_ramp_s))
        sim = self.emulator = None
        if p.emulate:
            from .emulator import RobotEmulator, emulated_plant, parse_faults
            config = config.with_interface("virtual")
            try:
                faults = parse_faults(p.emulate_faults, config)
            except ValueError as err:
                raise ParamError(f"emulate_faults: {err}") from None
            sim = emulated_plant(config, bp.keyframe, bp.floor_friction or None, p.emulate_boom)
            self.emulator = RobotEmulator(config, p.control_period_s, sim,
                                          start_push=(bp.start_push_n, bp.start_push_s), faults=faults)
            self.emulator.start()
        self.core = BridgeCore(config, p.control_period_s)
        try:
            self.core.open()
        except can.CanError:
            if self.emulator is not None:
                self.emulator.stop()
            raise
        self.get_logger().info(f"CAN configuration {config.source}; buses "
                               + ", ".join(f"{n}: {b.interface} {b.channel}" for n, b in config.buses.items())
                               + (f"; emulated robot (MuJoCo, {p.emulate_boom} boom)" if self.emulator
                                  else ""))
        for note in feedforward_notes(config):
            self.get_logger().warning(note)
        if sim is not None:
            self.attach_plant(sim)
        else:  # the robot's own odometry: the boom's encoders (the sensor board)
            self.attach_odometry(p.publish_clock)
        self._boom = BoomOdometry(self.core)
        self.create_subscription(Bool, ESTOP, self._on_estop, USER_QOS)
        for name, cb in (("arm", self._srv_arm), ("clear", self._srv_clear)):
            self.create_service(Trigger, f"~/{name}", self._from_callers(name, cb))
        # anyone may take the power away: refusing a disarm or an e-stop never makes the robot safer
        self.create_service(Trigger, "~/disarm", self._srv_disarm)
        self.create_service(Trigger, "~/estop", self._srv_estop)
        self.create_service(Trigger, "~/damp", self._srv_damp)  # less power, as disarm: open to every node
        self.create_service(Trigger, "~/preflight", self._srv_preflight)  # reads only
        self._reported_state = (self.core.state, False)  # (state, energized): said at once when it changes
        self.refused: Counter[str] = Counter()  # intruder(s) or source -> commands refused
        self.intruders: tuple[str, ...] = ()
        self._unnamed_since: float | None = None
        self._checked_count = 0  # publishers on /joint_commands at the last graph check
        self._trusted = 0  # of them, allowlisted nodes (each name once)
        self.create_timer(GRAPH_CHECK_S, self._check_publishers, clock=self._wall)
        self.gate = self.make_gate(p.allowlist, ns(p.control_period_s))
        self.overruns = 0  # realtime: periods skipped because a cycle ended after the next one's start
        self._next_tick = time.monotonic()
        self.advance(math.inf)  # read every motor once: sample 0

    @property
    def params(self) -> HardwareBridgeParams:
        return self.config[HardwareBridgeParams]

    # -- input -----------------------------------------------------------------------------------------
    def _check_publishers(self) -> None:
        """Who publishes ``/joint_commands``, from the ROS graph: any node not on the allowlist (or an
        allowlisted name held by two publishers) is an intruder. rclpy 7.1.6's MessageInfo carries no
        publisher gid, so a message cannot be traced to its endpoint: while an intruder is on the graph
        every command is refused (fail closed: the watchdog then damps the joints)."""
        allow = self.params.allowlist
        infos = self.get_publishers_info_by_topic(JOINT_COMMANDS)
        # discovery can show an endpoint before its node's name: unnamed for UNNAMED_GRACE_S is an intruder
        now = time.monotonic()
        if not any(i.node_name == UNKNOWN_NODE for i in infos):
            self._unnamed_since = None
        elif self._unnamed_since is None:
            self._unnamed_since = now
        names = Counter(_node_name(i.node_name, i.node_namespace) for i in infos
                        if i.node_name != UNKNOWN_NODE)
        # an allowlisted name held twice: one may be a restarted node's dead predecessor, whose endpoint
        # stays on the graph until its DDS participant lease ends (Fast DDS: 20 s), or an impostor
        twice = "a restarted node's predecessor until its DDS lease ends, or an impostor"
        intruders = sorted(n if n not in allow else f"{n} (x{k}: {twice})"
                           for n, k in names.items() if n not in allow or k > 1)
        if self._unnamed_since is not None and now - self._unnamed_since >= UNNAMED_GRACE_S:
            intruders.append("a publisher of unknown node name")
        intruders = tuple(intruders)
        self._checked_count = len(infos)
        self._trusted = sum(k for n, k in names.items() if n in allow and k == 1)
        if intruders and intruders != self.intruders:
            self.get_logger().error(
                f"{JOINT_COMMANDS} has publisher(s) not on command_allowlist ({', '.join(allow)}), or "
                f"one name twice: {', '.join(intruders)}; refusing every command while they are on the graph")
        elif self.intruders and not intruders:
            self.get_logger().warning(f"{JOINT_COMMANDS}: the intruder(s) left; taking commands again")
        self.intruders = intruders

    def admits(self, source: str) -> bool:
        """Only a command whose ``header.frame_id`` is on the allowlist, while no one else publishes
        (refused ones counted and logged)."""
        allow = self.params.allowlist
        count = self._cmd_sub.get_publisher_count()
        if count != self._checked_count or count > self._trusted:
            self._check_publishers()  # a publisher came, went or is not yet named: look before acting
        if self.intruders or source not in allow or count > self._trusted:
            if self.intruders:
                who = ", ".join(self.intruders)
            else:
                who = f"source {source!r}" if source not in allow else "a publisher not yet identified"
            self.refused[who] += 1
            self.get_logger().error(f"refused {JOINT_COMMANDS} ({who}): not on command_allowlist "
                                    f"({', '.join(allow)}), or not alone", throttle_duration_sec=1.0)
            return False
        return True

    def _on_estop(self, msg: Bool) -> None:
        if msg.data:
            self.core.safety.estop(f"e-stop on {ESTOP}")
            self.get_logger().error(f"E-STOP ({ESTOP}): every motor disabled, latched until ~/clear")

    def apply_command(self, cmd: JointCommand) -> None:
        self.core.command(cmd.position, cmd.velocity, cmd.effort, cmd.source)

    # -- the loop --------------------------------------------------------------------------------------
    def takes_commands(self) -> bool:
        """Only while armed: damping, disabled, faulted or e-stopped, every command is ignored, so the
        lockstep does not wait for any (a dead state estimator, whose controllers then send nothing, made
        each period of the 2 s of damping wait the whole lockstep timeout)."""
        return self.core.state in (State.ARMED, State.ACTIVE)

    def poll(self) -> float:
        """Cycle once if it is time -- realtime: the period's start on a fixed grid of the wall clock;
        lockstep: every allowlisted node answered the previous sample (or the wait timed out) -- and return
        the wall time until the next deadline. The cycle (send, collect replies for up to 80 % of the
        period) runs here, in the node's loop, never inside a callback."""
        p = self.params
        if p.mode != "realtime":
            return self.poll_lockstep()
        now = time.monotonic()
        if now < self._next_tick:
            return self._next_tick - now
        self.advance(math.inf)
        self._next_tick += p.control_period_s
        behind = time.monotonic() - self._next_tick
        if behind > 0:  # this cycle ran past the next period's start: skip to the grid point ahead
            skipped = math.ceil(behind / p.control_period_s)
            self.overruns += skipped
            self._next_tick += skipped * p.control_period_s
        return 0.0

    def run_cycle(self, upto_ns: float | None) -> None:
        p = self.params
        self.apply_held(upto_ns)
        timeout = p.reply_timeout_s or (0.2 if p.mode == "lockstep" else None)
        self.core.cycle(timeout)
        now = self.core.state, self.core.safety.energized
        if now != self._reported_state:  # a fault, a trip, an e-stop, the end of damping: said at once
            if now[0] is State.DAMPING and self._reported_state[0] in (State.ARMED, State.ACTIVE):
                self.get_logger().error(f"{self.core.safety.reason}; the last commands, periods ago: "
                                        f"{self.command_ages()}")
            self._reported_state = now
            self.publish_diagnostics()

    def command_ages(self) -> str:
        """How many periods before the latest sample each allowlisted source's newest command was stamped
        (``kick_controller 3, swing_generator 1``; ``never``): who went quiet when the watchdog trips."""
        gate, period = self.gate, self.gate.period_ns
        return ", ".join(f"{s} {round((gate.cur_ns - gate.latest[s]) / period)}" if s in gate.latest
                         else f"{s} never" for s in self.params.allowlist)

    def read_sample(self) -> JointSample:
        s = self.core.sample()
        if self.sim is not None:
            stamp = ns(self.sim.time_s)
        elif self.params.publish_clock:  # the robot's time: the period grid since the bridge started
            stamp = (self.core.cycles + self.overruns) * ns(self.params.control_period_s)
        else:
            stamp = self.get_clock().now().nanoseconds
        sec, nanosec = divmod(stamp, 1_000_000_000)
        return JointSample(sec, nanosec, s.position, s.velocity, s.effort)

    def odometry(self):
        return self.sim if self.sim is not None else self._boom

    # -- diagnostics -----------------------------------------------------------------------------------
    def feedforward_clamped(self) -> str:
        """``joint count, ...``: position commands sent with the ODrive's velocity feedforward clamped to
        what Set_Input_Pos carries (hardware_bridge.core.feedforward_notes)."""
        out = []
        for name, j in sorted(self.core.config.joints.items()):
            driver = self.core.drivers[name]
            n = getattr(driver, "feedforward_clamped", {}).get(j.motor_id, 0)
            if n:
                out.append(f"{name} {n}")
        return ", ".join(out)

    def diagnostic_values(self) -> dict[str, str]:
        core, safety = self.core, self.core.safety
        values = {"state": safety.state.value, "reason": safety.reason,
                  "energized": "yes" if safety.energized else "no", "damping s": f"{safety.cfg.damping_s:g}",
                  "cycles": str(core.cycles),
                  "late cycles": str(core.late_cycles), "watchdog trips": str(safety.watchdog_trips),
                  "faults": str(safety.faults), "overruns": str(self.overruns), **self.gate.values(),
                  "refused publishers": ", ".join(f"{k} {v}" for k, v in sorted(self.refused.items())),
                  "malformed frames": str(sum(core.malformed.values())),
                  "commands clamped": ", ".join(f"{k} {v}" for k, v in sorted(safety.clamped.items())),
                  "commands clamped from": ", ".join(f"{k} {v}"
                                                     for k, v in sorted(safety.clamped_from.items())),
                  "feedforward clamped": self.feedforward_clamped(),
                  "last command periods ago": self.command_ages(),
                  **self.liveness_values()}
        if self.emulator is not None:  # what the emulated drives themselves are doing (the abort tests)
            values["emulated motors enabled"] = ", ".join(
                n for n, d in self.emulator.devices.items() if d.enabled) or "none"
            values["emulated faults"] = ", ".join(f"{f} (at {t:.3f} s)"
                                                  for t, f in self.emulator.faults_applied)
            values["emulated damping from"] = ", ".join(f"{j} {t:.3f} s"
                                                        for j, t in sorted(self.emulator.damping_at.items()))
            values["emulated boom"] = self.params.emulate_boom
        # lockstep: over the robot's time (the bus as it would be at the control rate); else the wall's
        elapsed = (core.cycles * self.params.control_period_s if self.params.mode == "lockstep"
                   else time.monotonic() - (core.opened_at or time.monotonic()))
        elapsed = max(elapsed, 1e-9)
        for name, st in core.buses.stats.items():
            values[f"bus {name}"] = (f"tx {st.tx} rx {st.rx} errors {st.error_frames} bus-off {st.bus_off} "
                                     f"load {100 * st.load(core.buses.bitrate(name), elapsed):.1f} %")
        for name, r in core.readings.items():
            values[f"joint {name}"] = (f"pos {r.position:.4f} vel {r.velocity:.3f} eff {r.effort:.2f} "
                                       f"age {r.age_periods if r.age_periods < 10**9 else 'never'} "
                                       f"err {r.error_code:#x}"
                                       + ("" if r.temperature_c is None else f" {r.temperature_c:.0f} degC"))
        return values

    def diagnostic_summary(self) -> tuple[bytes, str]:  # ERROR on a fault or e-stop; damping WARN
        state = self.core.state
        if state in (State.FAULT, State.ESTOP):
            return DiagnosticStatus.ERROR, f"{state.value}: {self.core.safety.reason}"
        if state is State.DAMPING:
            return DiagnosticStatus.WARN, f"{state.value}: {self.core.safety.reason}"
        silent = self.liveness_warning()
        if self.refused or self.rejected or silent:
            counts = (f"{sum(self.refused.values())} refused, {sum(self.rejected.values())} rejected "
                      "command(s)") if self.refused or self.rejected else state.value
            return DiagnosticStatus.WARN, "; ".join(filter(None, [counts, silent]))
        return DiagnosticStatus.OK, state.value

    # -- services --------------------------------------------------------------------------------------
    def _answer(self, response, result: tuple[bool, str]):
        response.success, response.message = result
        # one logging call per severity: rclpy ties a call site to its first severity and raises after
        if response.success:
            self.get_logger().info(response.message)
        else:
            self.get_logger().error(response.message)
        return response

    def _from_callers(self, name: str, handler):
        """``handler`` of service ``~/name`` for the nodes on service_allowlist only. rclpy tells a service
        nothing of its caller, so this is the graph's word (as for /joint_commands): while a node that is
        not on the list holds a client of the service, every call is refused, naming it (fail closed). A
        client whose node name discovery has not yet told is not seen: node names are not credentials
        (README, "Who may do what")."""
        service = f"{self.get_fully_qualified_name()}/{name}"

        def handle(request, response):
            allowed = self.params.callers
            others = sorted(n for n in self.clients_of(service) if n not in allowed)
            if others:
                return self._answer(response, (False, f"~/{name} refused: {', '.join(others)} hold(s) a "
                                               f"client of {service} and is not on service_allowlist "
                                               f"({', '.join(allowed)}); a call cannot be traced to its "
                                               "caller, so none is taken while they are on the graph"))
            return handler(request, response)

        return handle

    def clients_of(self, service: str) -> list[str]:
        """The nodes (fully qualified names, "/" left off at the top) with a client of ``service``."""
        out = []
        for node, namespace in self.get_node_names_and_namespaces():
            try:
                clients = self.get_client_names_and_types_by_node(node, namespace)
            except Exception:  # noqa: BLE001 - rclpy raises a bare RuntimeError for a node that just left
                continue
            if any(c == service for c, _ in clients):
                out.append(_node_name(node, namespace))
        return out

    def _srv_arm(self, request, response):
        return self._answer(response, self.core.arm())

    def _srv_disarm(self, request, response):
        return self._answer(response, self.core.safety.disarm())

    def _srv_estop(self, request, response):
        self.core.safety.estop("e-stop service")
        return self._answer(response, (True, "e-stop: every motor disabled, latched until ~/clear"))

    def _srv_damp(self, request, response):
        return self._answer(response, self.core.safety.damp("~/damp"))

    def _srv_preflight(self, request, response):
        result = preflight(self.core)
        return self._answer(response, (result.ok, result.message()))

    def _srv_clear(self, request, response):
        return self._answer(response, self.core.safety.clear())

    def destroy_node(self) -> None:
        """Disable every motor and close the buses (and the emulator) before the node goes."""
        try:
            failed = self.core.close()
            if failed:
                self.get_logger().error(
                    f"stopped, but the disable frames of {', '.join(failed)} did not go out (bus errors "
                    "above): only the drives' own CAN timeouts stop those motors; check them now")
            else:
                self.get_logger().info(f"stopped: disable frames sent to every motor "
                                       f"({', '.join(self.core.config.joints)}); buses closed")
        finally:
            if self.emulator is not None:
                self.emulator.stop()
            super().destroy_node()


class BoomOdometry:
    """The robot's ``/odom`` from the sensor board's boom encoders (msgs_py.odom.Plant): the hip point at
    ``(boom_x, 0, boom_z)`` -- ``boom_z`` is the hip's height over the floor -- pitched by ``boom_pitch``
    about y; its velocity from the encoders' rates. The planar joints, as BridgeCore makes them of the
    encoders' angles (can.yaml ``sensors: boom:``, gait.boom.BoomGeometry.planar), never the angles."""

    def __init__(self, core: BridgeCore):
        self.core = core

    def torso_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        p, v = self.core.sensor_position, self.core.sensor_velocity
        return ((p.get("boom_x", 0.0), 0.0, p.get("boom_z", 0.0)),
                (v.get("boom_x", 0.0), 0.0, v.get("boom_z", 0.0)))

    def torso_orientation(self) -> tuple[float, float, float, float]:
        half = 0.5 * self.core.sensor_position.get("boom_pitch", 0.0)
        return math.cos(half), 0.0, math.sin(half), 0.0


def main(args: list[str] | None = None) -> int:
    """walker_ros.runtime.run_node with the bridge's loop; exit status 2 for a parameter error, 1 when a bus
    does not open, both named."""
    try:
        return run_node(HardwareBridge, args, spin=own_loop)
    except can.CanError as err:
        print(f"hardware_bridge: {err}\n  is the interface up? `sudo ip link set can0 up type can bitrate "
              f"1000000 restart-ms 100` (each bus of the CAN configuration); a dry run without the robot: "
              f"--ros-args -p emulate:=true", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
