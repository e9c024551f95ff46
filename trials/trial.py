"""``walker trial --robot sim``: the sim bridge and the five controller nodes as processes, watched by a
monitor node that schedules pushes and speed changes in sim time and writes the per-step summary.

Processes (:func:`bridge_command`, :func:`graph_command`, :func:`recorder_command`: plain argv lists):
``python -m sim_bridge.bridge_node`` (or ``hardware_bridge.bridge_node``) and ``walker graph`` (five
processes, or one with ``--composed``), all with ``use_sim_time`` and ROS discovery on this machine only,
started and stopped by one walker_ros.processes.ProcessGroup. They run this process's interpreter from
any working directory, with the folder of this process's own code on ``PYTHONPATH``
(walker_ros.processes.python_env). The monitor (:class:`TrialMonitor`, this process) subscribes the walker's
phase, state and energy and ``/odom`` (whose stamps are its sim time, the ``/clock`` beside them) with deep
queues (msgs_py.topics), so it misses nothing in lockstep, and feeds trials.matcher.StepMatcher -- the same
per-step summary the ROS-free ``walker sweep`` writes and ``walker report`` computes from the bag. With
``record``, a recorder process (trials.recorder) writes the bag; the monitor publishes the trial metadata on
``/walker/trial_info`` first, and the sim only starts once the recorder listens to every stream
(msgs_py.topics.TRIAL_OBSERVED) and, in lockstep, has acknowledged a sample
(:meth:`TrialMonitor.wait_until_up`).
Pushes go through the bridge's ``~/push`` service (walker_interfaces/srv/Push: force, duration and start),
the timed ones asked before the sim runs, so each starts exactly at its sim time, as in the batch runner;
a push at a step's midstance is asked when the monitor sees the midstance (the sim may be up to the
lockstep's observer lead further on by then); ``/cmd_vel`` changes are published when sim time reaches
them. Every child is stopped on the way out, also on Ctrl-C and on failure: the bridge and
the graph first, the recorder last, so it has everything.

A hardware trial (``--robot can``, rehearsed exactly by ``can-emulated``; HARDWARE) runs the hardware
bridge instead (on the robot in realtime, its bus cycles on ``/clock`` for the graph's sim time) and goes:
the bridge's ``~/preflight`` (hardware_bridge.preflight; refused: nothing is armed), ``~/arm`` with
can.yaml's ramp, the schedule, the FPE stop at the duration, standing, ``~/disarm``. A fall, a fault or an
e-stop of the bridge, or Ctrl-C (:class:`CtrlC`) aborts it (:meth:`TrialMonitor.abort_trial`): ``~/damp``,
then the motors disabled, the cause on ``/diagnostics`` and in the result's ``abort``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64, Header, UInt8MultiArray
from std_srvs.srv import SetBool, Trigger
from walker_interfaces.msg import TrialInfo
from walker_interfaces.srv import Push as PushSrv

from gait.phase import Event, Phase
from gait.planner import GaitMode
from gait.steps import StopWatch
from gait.terrain import Terrain
from msgs_py.odom import odom_from_cdr
from msgs_py.records import EnergyStatus, WalkerPhase, WalkerPlan, WalkerState
from msgs_py.stamps import StreamProgress
from msgs_py.tap import tap_topics, unpack
from msgs_py.topics import (
    CMD_VEL,
    COMMAND_SOURCES,
    DIAGNOSTICS,
    DIAGNOSTICS_QOS,
    ENERGY,
    ENERGY_PLANNER,
    OBSERVED,
    OBSERVED_QOS,
    OBSERVER_QOS,
    ODOM,
    PHASE,
    PLAN,
    PLAN_QOS,
    STATE,
    STEP_LENGTH,
    TAP,
    TRIAL_INFO,
    TRIAL_INFO_QOS,
    TRIAL_OBSERVED,
    USER_QOS,
)
from msgs_py.typed import from_cdr, message_class
from trials.bag import trial_info
from trials.batch import START_STANDING_AT_S, Push, TrialResult, TrialSchedule
from trials.matcher import StepMatcher
from trials.recorder import NAME as RECORDER
from trials.recorder import subscribes as recorder_subscribes
from trials.report import ABORTED
from walker_ros.discovery import announcing
from walker_ros.observer import ObserverAcks
from walker_ros.processes import ProcessGroup, python_env
from walker_ros.realtime import set_niceness
from walker_ros.runtime import make_executor

STARTUP_TIMEOUT_S = 120.0
CAN_LOCKSTEP_TIMEOUT_S = 5.0  # --robot can-emulated: the hardware bridge's wait for the controllers (wall)
#: the robots behind the CAN hardware bridge: their trials go preflight, arm, walk, stop, disarm (below)
HARDWARE = ("can", "can-emulated")
#: a hardware trial's end: the FPE stop is asked at its duration, and the robot has this long (its own time)
#: to come to stand; it stands once the plan is STAND and the torso has been at rest for STAND_SETTLE_S
STOP_TIMEOUT_S = 8.0
STAND_SETTLE_S = 0.5
#: after an abort, the longest the monitor waits (wall) without the robot's time moving on for the bridge to
#: say its motors are disabled
ABORT_WAIT_S = 5.0
ABORT_WALL_MAX_S = 120.0  # ... and at most this long in all
#: the niceness of the trial's observers (this monitor, the recorder) in lockstep: they miss nothing either
#: way (the bridge waits for their acknowledgements, walker_ros.lockstep), and ahead of the graph in the
#: scheduler they seldom make it wait (needs CAP_SYS_NICE)
OBSERVER_NICE = -5
WIND_DOWN_S = 3.0  # the longest the monitor waits, once the sim is paused, for every node's last status
STOP_GRACE_S = 20.0  # > the graph runner's own SIGINT/SIGTERM escalation (2 x trials.graph.STOP_GRACE_S)
MONITOR = "walker_trial_monitor"  # the monitor's node name
#: what the monitor must have heard of before the sim is unpaused
STREAMS = ("phase", "state", "odom", "energy")


@dataclass
class GraphTrialConfig:
    speed: float
    duration_s: float
    pushes: Sequence[Push] = ()
    speed_schedule: Sequence[tuple[float, float]] = ()
    composed: bool = False
    realtime: bool = False
    params_files: Sequence[Path] = field(default_factory=list)
    sim_params: Path | None = None
    fall_height_m: float = 0.35
    stall_timeout_s: float = 30.0  # wall seconds without sim-time progress -> abort
    record: Path | None = None  # bag directory to record into (None: no bag)
    info: dict = field(default_factory=dict)  # trial metadata for /walker/trial_info
    robot: str = "sim"  # "sim": the sim bridge; "can-emulated": the hardware bridge on the CAN emulator
    bridge_args: Sequence[str] = ()  # extra ROS args for the bridge (e.g. -p lockstep_timeout_s:=0.05)
    floor_friction: float | None = None  # the sim floor's sliding friction (None: the model's)
    stride_schedule: Sequence[tuple[float, float]] = ()  # (sim time s, step length m) on /walker/step_length
    start: str = "push"  # "standing": the standing keyframe, no push, /energy_planner/start at start_at_s
    stop_at_s: float | None = None  # sim time of the /energy_planner/stop call
    start_at_s: float = START_STANDING_AT_S
    terrain: str = "flat"  # gait.terrain: the sim's scene and the energy planner's hint
    boom: str = "slides"  # the simulated boom (sim_bridge.sim.BOOMS): the sim bridge's, or the emulated plant
    wall_limit_s: float | None = None  # the walk also ends after this much wall time (bench/soak.py)
    #: ``every(monitor, procs)`` once per ``every_s`` of wall time while walking (bench/soak.py's log)
    every: Callable | None = None
    every_s: float = 60.0
    can_config: Path | None = None  # the hardware bridge's can.yaml (None: the package's)
    emulate_faults: str = ""  # can-emulated: the emulated robot's scheduled faults (hardware_bridge.emulator)
    #: the bridge's control period, s (None: 1 ms for the sim and the emulated robot; the robot's hardware
    #: bridge's own default, 2 ms)
    control_period_s: float | None = None
    #: a command the bridge is started under (``ip netns exec robot ...``: on "the robot", README "Robot
    #: and workstation"; ``taskset -c 1``); the bridge then runs on its own, with ``composed`` too
    bridge_wrap: Sequence[str] = ()

    def __post_init__(self) -> None:
        if self.boom != "slides" and self.robot == "can":
            raise ValueError(f"boom {self.boom!r}: the simulated boom (the sim bridge's, or the emulated "
                             "robot's plant); the robot's boom is the one it is on")

    @property
    def hardware(self) -> bool:
        """A trial behind the CAN hardware bridge (HARDWARE): preflight, arm with the ramp, the FPE stop at
        the end, disarm; aborts damp, then disable."""
        return self.robot in HARDWARE

    @property
    def end_s(self) -> float:
        """The robot's time the trial may run to: its duration, and a hardware trial's stop after it."""
        return self.duration_s + (STOP_TIMEOUT_S if self.hardware else 0.0)

    @property
    def bridge(self) -> tuple[str, str]:
        """The bridge's module and node name."""
        if self.hardware:
            return "hardware_bridge.bridge_node", "hardware_bridge"
        return "sim_bridge.bridge_node", "sim_bridge"

    @property
    def bridge_composed(self) -> bool:
        """The sim bridge runs in the composed graph's process (``walker graph --composed
        --with-sim-bridge``); the hardware bridge always runs on its own, and so does a bridge started under
        ``bridge_wrap`` (on another host: the controllers composed, the bridge on the robot)."""
        return self.composed and self.robot == "sim" and not self.bridge_wrap


def bridge_command(cfg: GraphTrialConfig) -> list[str]:
    """The bridge's command line: the sim bridge (or, ``can-emulated``, the hardware bridge on the CAN
    emulator), paused until the monitor has heard the graph, in lockstep unless ``cfg.realtime``."""
    module, _ = cfg.bridge
    return [*cfg.bridge_wrap, sys.executable, "-m", "walker_ros.start", module, "--ros-args",
            *bridge_ros_args(cfg)]


def bridge_ros_args(cfg: GraphTrialConfig) -> list[str]:
    """The bridge's ROS arguments (:func:`bridge_command`'s, after ``--ros-args``)."""
    if cfg.robot == "can":  # the robot: its time is its bus cycles, on /clock, for the graph's sim time
        cmd = ["-p", "use_sim_time:=false", "-p", "publish_clock:=true", "-p", "mode:=realtime"]
        if cfg.can_config:
            cmd += ["-p", f"can_config:={cfg.can_config}"]
        if cfg.control_period_s is not None:
            cmd += ["-p", f"control_period_s:={cfg.control_period_s}"]
        return cmd + list(cfg.bridge_args)
    cmd = ["-p", "use_sim_time:=true"]
    if cfg.sim_params and cfg.robot == "sim":
        cmd += ["--params-file", str(cfg.sim_params)]
    if cfg.robot == "can-emulated":
        # the real CAN code path on virtual buses, the emulated motors driving the MuJoCo biped; armed by
        # the monitor once the graph is up, with can.yaml's ramp. The robot's time stands still while the
        # bridge waits, so it may wait long for a controller slowed by a busy machine: a lockstep timeout
        # counts as a missed period, and two of them trip the watchdog
        cmd += ["-p", "emulate:=true", "-p", f"control_period_s:={cfg.control_period_s or 0.001}",
                "-p", f"lockstep_timeout_s:={CAN_LOCKSTEP_TIMEOUT_S}"]
        if cfg.can_config:
            cmd += ["-p", f"can_config:={cfg.can_config}"]
        if cfg.emulate_faults:
            cmd += ["-p", f"emulate_faults:={cfg.emulate_faults}"]
        if cfg.boom != "slides":  # the emulated plant's (hardware_bridge.emulator.emulated_plant)
            cmd += ["-p", f"emulate_boom:={cfg.boom}"]
    elif cfg.control_period_s is not None:
        cmd += ["-p", f"control_period_s:={cfg.control_period_s}"]
    cmd += ["-p", f"mode:={'realtime' if cfg.realtime else 'lockstep'}", "-p", "start_paused:=true",
            "-p", f"pause_at_s:={float(cfg.end_s)}"]  # the trial ends at its duration (and stop) exactly
    if not cfg.realtime:  # the monitor and the recorder miss no sample, however busy the machine is
        cmd += ["-p", f"lockstep_observers:={','.join(observers(cfg))}"]
    cmd += list(cfg.bridge_args)
    if cfg.floor_friction is not None:  # the floor, and the phase detector's friction cone (A.10) with it
        cmd += ["-p", f"floor_friction:={cfg.floor_friction}"]
    if cfg.start == "standing":
        cmd += ["-p", "keyframe:=standing", "-p", "start_push_n:=0.0"]
    if cfg.terrain != "flat":
        cmd += ["-p", f"terrain:={cfg.terrain}"]
    if cfg.boom != "slides" and cfg.robot == "sim":  # can-emulated: emulate_boom above
        cmd += ["-p", f"boom:={cfg.boom}"]
    return cmd


def observers(cfg: GraphTrialConfig) -> tuple[str, ...]:
    """The trial's observers, by node name: its monitor, and its recorder if it records."""
    return (MONITOR, *((RECORDER,) if cfg.record is not None else ()))


def graph_command(cfg: GraphTrialConfig) -> list[str]:
    """``walker graph``'s command line (``--composed`` with ``cfg.composed``): the params files, sim time,
    the target speed, and the floor friction, start and terrain the bridge has too; with
    ``cfg.bridge_composed`` the sim bridge in the same process, with its own arguments (every node gets
    them; no other node declares the bridge's parameters but ``terrain`` and ``fall_height_m``, which mean
    the same to the phase detector and the energy planner)."""
    cmd = [sys.executable, "-m", "trials.cli", "graph"] + (["--composed"] if cfg.composed else [])
    if cfg.bridge_composed:
        cmd += ["--with-sim-bridge"]
    if not cfg.realtime:
        cmd += ["--lockstep"]
    for f in cfg.params_files:
        cmd += ["--params-file", str(f)]
    cmd += ["--ros-args", "-p", "use_sim_time:=true", "-p", f"target_speed_mps:={cfg.speed}"]
    if cfg.floor_friction is not None:
        cmd += ["-p", f"friction_mu:={cfg.floor_friction}"]
    if cfg.start == "standing":
        cmd += ["-p", "start_standing:=true"]
    if cfg.terrain != "flat":
        cmd += ["-p", f"terrain:={cfg.terrain}"]
    if cfg.bridge_composed:
        cmd += bridge_ros_args(cfg)
    return cmd


def recorder_command(cfg: GraphTrialConfig) -> list[str]:
    """The recorder's command line, into ``cfg.record``. In lockstep the bridge waits for its
    acknowledgements, so it keeps every sample (the first once it is matched to every publisher of the
    trial's topics and the plan, which the plant waits for: the standing plan before a start is in the bag
    too), and it runs ahead of the graph in the scheduler
    (OBSERVER_NICE) so that seldom costs a wait; wall-paced, it yields the CPU to the control loop (its
    default, SCHED_IDLE)."""
    if cfg.record is None:
        raise ValueError("recorder_command: the trial records no bag (cfg.record is None)")
    lockstep = [] if cfg.realtime else ["-p", "sched_idle:=false", "-p", f"nice:={OBSERVER_NICE}",
                                        "-p", f"ack_after:={','.join((*recorder_topics(cfg), PLAN))}"]
    return [sys.executable, "-m", "walker_ros.start", "trials.recorder", "--ros-args", "-p",
            f"out:={cfg.record}", *lockstep]


def recorder_topics(cfg: GraphTrialConfig) -> tuple[str, ...]:
    """The topics the recorder must subscribe before the sim runs: TRIAL_OBSERVED, or from a composed
    graph its control-rate topics through the graph's tap (msgs_py.tap)."""
    if cfg.composed:
        tapped = tap_topics(cfg.bridge_composed)
        return (*(t for t in TRIAL_OBSERVED if t not in tapped), TAP)
    return TRIAL_OBSERVED


def trial_info_msg(details_json: str) -> TrialInfo:
    """The ``/walker/trial_info`` message of a trial's metadata (trials.bag.trial_info): its main fields,
    and all of it as ``details_json``."""
    d = json.loads(details_json)
    target = d.get("target_speed")
    return TrialInfo(robot=str(d.get("robot", "")),
                     target_speed_mps=math.nan if target is None else float(target),
                     mode=str(d.get("mode", "")), package_version=str(d.get("package_version", "")),
                     git_revision=str(d.get("git_revision", "")), start_time=str(d.get("start_time", "")),
                     details_json=details_json)


class TrialMonitor(Node):
    """This process's node in the trial's graph, on an executor of its own (``spinner``): it hears the
    walker's streams into a StepMatcher (the record topics read raw, msgs_py.typed.from_cdr: it takes
    every sample of five streams and must keep up with the lockstep graph on a loaded machine), plays the
    schedule in sim time (pushes through the bridge's ``~/push``, ``/cmd_vel``, ``/walker/step_length``,
    the energy planner's ``~/start`` and ``~/stop``) and fills ``result``, the TrialResult of
    trials.batch.run_trial."""

    def __init__(self, cfg: GraphTrialConfig, log: Callable[[str], None], context,
                 on_step: Callable | None = None):
        super().__init__(MONITOR, context=context)
        self.cfg, self.say, self.on_step = cfg, log, on_step
        self.bridge_name = cfg.bridge[1]
        # the nodes' executor: the monitor must keep up with the lockstep graph
        self.spinner = make_executor(context=context)
        self.spinner.add_node(self)
        if not cfg.realtime:  # like the recorder: observers of a lockstep graph must keep up with it
            try:
                set_niceness(OBSERVER_NICE)
            except OSError as err:
                log(f"nice {OBSERVER_NICE} refused by the OS ({err.strerror}): on a loaded machine the "
                    "graph will wait for this monitor more often")
        deep = OBSERVER_QOS  # every sample of the streams, reliably
        self.progress = StreamProgress()  # acknowledged on /walker/observed: the lockstep waits for it
        self.acks = ObserverAcks(self, self.progress)
        self.latest: dict[str, object] = {}
        self.procs: tuple[subprocess.Popen, ...] = ()  # the trial's children, once started
        self.sim_t = -1.0  # the sim time of the last /odom (the /clock beside it), s
        self.matcher = StepMatcher(cfg.speed, until_s=cfg.duration_s, terrain=Terrain.parse(cfg.terrain))
        self.steps = self.matcher.log
        self.result = TrialResult(cfg.speed, cfg.duration_s, self.steps.steps, pushes=list(cfg.pushes),
                                  start=cfg.start, stop_at_s=cfg.stop_at_s, terrain=cfg.terrain)
        self.stops = StopWatch()
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.diagnostics_at: dict[str, float] = {}  # node -> when its last status came (monotonic)
        self.schedule = TrialSchedule(cfg.pushes, cfg.speed_schedule, cfg.stride_schedule, start=cfg.start,
                                      start_at_s=cfg.start_at_s, stop_at_s=cfg.stop_at_s)

        # every stream read raw; from a composed graph, the ones its tap carries come in its batches
        # (msgs_py.tap), so that the graph's loop pays no delivery per sample to this process
        self.tapped = frozenset(tap_topics(cfg.bridge_composed)) if cfg.composed else frozenset()
        # the sim time is /odom's stamp: the bridge puts each sample's on /clock and /odom alike, so one
        # subscription less (a delivery per sample) does for both
        self._readers = {STATE: self._on_state, ENERGY: self._on_energy, ODOM: self._on_odom,
                         PHASE: self._on_phase}
        types = {STATE: message_class(WalkerState), ENERGY: message_class(EnergyStatus), ODOM: Odometry,
                 PHASE: message_class(WalkerPhase)}
        for topic, reader in self._readers.items():
            if topic not in self.tapped:
                self.create_subscription(types[topic], topic, reader, deep, raw=True)
        if self.tapped:
            self.create_subscription(UInt8MultiArray, TAP, self._on_tap, deep, raw=True)
        self.create_subscription(message_class(WalkerPlan), PLAN, self._on_plan, PLAN_QOS, raw=True)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, DIAGNOSTICS_QOS)
        self.cmd_vel = self.create_publisher(Twist, CMD_VEL, USER_QOS)
        self.step_length = self.create_publisher(Float64, STEP_LENGTH, USER_QOS)
        self.info = self.create_publisher(TrialInfo, TRIAL_INFO, TRIAL_INFO_QOS)  # reliable, transient local
        self.info.publish(trial_info_msg(trial_info(**cfg.info)))
        bridge = self.bridge_name
        self.push_cli = self.create_client(PushSrv, f"/{bridge}/push")
        self.pause_cli = self.create_client(SetBool, f"/{bridge}/pause")
        self.arm_cli = self.create_client(Trigger, f"/{bridge}/arm")
        self.hw_cli = {kind: self.create_client(Trigger, f"/{bridge}/{kind}")
                       for kind in ("preflight", "disarm", "damp")} if cfg.hardware else {}
        self.abort = ""  # a hardware trial's abort: its cause
        self.ctrl_c = CtrlC()  # a hardware trial's SIGINT handler (run_graph_trial installs it)
        self._monitor_status = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.gait_cli = {kind: self.create_client(Trigger, f"/{ENERGY_PLANNER}/{kind}")
                         for kind in ("start", "stop")}

    # -- the streams
    def _seen(self, topic: str, stamp: int) -> None:
        self.progress.note(topic, stamp)
        self.acks.update()

    def _on_state(self, data: bytes) -> None:
        r = from_cdr(WalkerState, data, STATE)
        self.latest["state"] = r
        self.matcher.state(r)
        self._seen(STATE, r.stamp_ns)

    def _on_energy(self, data: bytes) -> None:
        r = from_cdr(EnergyStatus, data, ENERGY)
        self.latest["energy"] = r
        self.matcher.energy(r)
        self._seen(ENERGY, r.stamp_ns)

    def _on_plan(self, data: bytes) -> None:
        self.latest["plan"] = from_cdr(WalkerPlan, data, PLAN)

    def _on_phase(self, data: bytes) -> None:
        ph = from_cdr(WalkerPhase, data, PHASE)
        self.latest["phase"] = ph
        self.matcher.phase(ph)
        odom = self.latest.get("odom")
        self.stops.sample(ph.stamp_s, self.latest.get("plan"), Event(ph.event),
                          math.nan if odom is None else odom.velocity[0])
        self._seen(PHASE, ph.stamp_ns)

    def _on_odom(self, data: bytes) -> None:
        odom = odom_from_cdr(data, ODOM)
        self.latest["odom"] = odom
        self.matcher.odom(*divmod(odom.stamp_ns, 1_000_000_000), odom.velocity[0])
        self.sim_t = odom.stamp_ns * 1e-9
        self._seen(ODOM, odom.stamp_ns)

    def _on_tap(self, data: bytes) -> None:
        """A batch of the composed graph's tap: each message it carries of a stream read here, in order;
        acknowledged once, at its end."""
        with self.acks.batch():
            for topic, _, payload in unpack(data)[1]:
                reader = self._readers.get(topic)
                if reader is not None and topic in self.tapped:
                    reader(payload)

    def _on_diagnostics(self, msg) -> None:
        for st in msg.status:
            self.diagnostics_at[st.name] = time.monotonic()
            self.diagnostics[st.name] = {
                "level": int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level),
                "message": st.message, **{kv.key: kv.value for kv in st.values}}

    # -- the services
    def _call(self, client, request, timeout_s: float):
        """The answer of ``client`` to ``request`` within ``timeout_s`` (None: none came). Meanwhile the
        monitor's acknowledgements are held: a lockstep bridge runs at most its observer lead further and
        waits, and the request is served there. Without that, a composed graph running ahead served it
        behind every event queued on its executor (one a turn): ``--stop-at 4.5`` landed at 5.6-6.2 s."""
        self.acks.held = True
        try:
            fut = client.call_async(request)
            self.spinner.spin_until_future_complete(fut, timeout_sec=timeout_s)
        finally:
            self.acks.held = False
            self.acks.update()
        return fut.result() if fut.done() else None

    def gait_request(self, kind: str) -> None:
        """The energy planner's ``~/start`` or ``~/stop``."""
        res = self._call(self.gait_cli[kind], Trigger.Request(), 10.0)
        if res is None:
            raise RuntimeError(f"/{ENERGY_PLANNER}/{kind} did not answer")
        self.say(f"t = {self.sim_t:.3f} s: /{ENERGY_PLANNER}/{kind}: {res.message}")
        if kind == "stop":
            self.stops.request(self.sim_t)

    def push_now(self, p: Push) -> None:
        """The bridge's ``~/push`` (walker_interfaces/srv/Push): at its sim time ``p.t_s``, or now (a push
        at a step's midstance)."""
        at_s = p.t_s if p.t_s is not None else 0.0
        request = PushSrv.Request(force_n=p.force_n, duration_s=p.duration_s, at_s=at_s)
        res = self._call(self.push_cli, request, 5.0)
        if res is None or not res.success:
            raise RuntimeError(f"/{self.bridge_name}/push: {'no answer' if res is None else res.message}")
        self.say(f"t = {self.sim_t:.3f} s: {res.message}")

    # -- the trial, in order: wait_until_up, start_walking, walk, wind_down, finish
    def wait_until_up(self, procs: Sequence[subprocess.Popen], recorder_topics: Sequence[str] | None) -> None:
        """Spin until every stream is heard, (``recorder_topics``) the recorder listens to those topics and,
        in lockstep, has acknowledged a sample, and, for a realtime plant, the bridge has had a command from
        every controller (:meth:`unheard_sources`); RuntimeError when a child exits or after
        STARTUP_TIMEOUT_S.

        The recorder acknowledges once it is matched to every publisher it records from the start and has
        heard each command source (trials.recorder.Recorder.matched): while the bridge is paused it
        republishes its sample and the controllers answer each again. Unpaused before that, a lockstep plant
        waits for the recorder, and a recorder that had missed a source's answer to sample 0 never got
        another: the bridge's observer timeout (10 s), then the walk without the recorder's pace (a
        fresh-clone CI run). A lockstep bridge waits for the controllers' commands itself; a realtime plant
        runs without them once unpaused, and the controllers' streams can reach this monitor before their
        ``/joint_commands`` reach the bridge: the sim robot then fell limp, 0.67 s in."""
        deadline = time.monotonic() + STARTUP_TIMEOUT_S

        def listening() -> bool:
            return recorder_topics is None or all(recorder_subscribes(self, t) for t in recorder_topics)

        acked_by: set[str] = set()  # a recorded lockstep trial: who has acknowledged on /walker/observed
        watch = None
        if self.cfg.record is not None and not self.cfg.realtime:
            watch = self.create_subscription(Header, OBSERVED, lambda m: acked_by.add(m.frame_id),
                                             OBSERVED_QOS)

        def recorder_acknowledged() -> bool:
            return watch is None or RECORDER in acked_by

        try:
            while not (all(k in self.latest for k in STREAMS) and listening() and not self.unheard_sources()
                       and recorder_acknowledged()):
                if self.ctrl_c.pressed:  # nothing is armed yet: stop at once
                    raise KeyboardInterrupt
                self.spinner.spin_once(timeout_sec=0.1)
                _check_alive(procs)
                if time.monotonic() > deadline:
                    missing = [k for k in STREAMS if k not in self.latest]
                    if not listening():
                        missing.append("the recorder's subscriptions")
                    missing.extend(f"a command from {source} at /{self.bridge_name}"
                                   for source in self.unheard_sources())
                    if not recorder_acknowledged():
                        missing.append(f"the recorder's acknowledgement on {OBSERVED}")
                    raise RuntimeError(f"the graph did not come up within {STARTUP_TIMEOUT_S:.0f} s "
                                       f"(nothing heard of: {', '.join(missing)})")
        finally:
            if watch is not None:  # 200 acknowledgements a sim second later on: not the monitor's business
                self.destroy_subscription(watch)

    def unheard_sources(self) -> list[str]:
        """A realtime plant's (not the robot's) controllers whose commands the bridge has not had yet, by
        its last ``/diagnostics`` status (``commands heard from``); none in lockstep."""
        if not self.cfg.realtime or self.cfg.robot == "can":
            return []
        heard = self.diagnostics.get(f"/{self.bridge_name}", {}).get("commands heard from", "").split(", ")
        return [s for s in COMMAND_SOURCES if s not in heard]

    def _trigger(self, client, what: str) -> Trigger.Response:
        """``client``'s Trigger answer; RuntimeError when the service is not there or does not answer."""
        if not client.wait_for_service(timeout_sec=10.0):
            raise RuntimeError(f"no {client.srv_name} service")
        res = self._call(client, Trigger.Request(), 10.0)
        if res is None:
            raise RuntimeError(f"{client.srv_name} did not answer ({what})")
        return res

    def start_walking(self) -> None:
        """A hardware trial: the preflight (refused: RuntimeError with its every problem), then arm with
        the ramp. Then unpause the bridge's plant (not on the robot, which has none)."""
        bridge = self.bridge_name
        if self.cfg.hardware:
            res = self._trigger(self.hw_cli["preflight"], "preflight")
            if not res.success:
                raise RuntimeError(f"/{bridge}/preflight: {res.message}; nothing was armed")
            self.say(res.message)
            res = self._trigger(self.arm_cli, "arm")
            if not res.success:
                raise RuntimeError(f"/{bridge}/arm refused: {res.message}")
            self.say(res.message)
        for p in self.schedule.timed_pushes():  # the bridge starts each at its sim time, exactly
            self.push_now(p)
        if self.cfg.robot != "can":
            res = self._call(self.pause_cli, SetBool.Request(data=False), 10.0)
            if not (res is not None and res.success):
                raise RuntimeError(f"the bridge did not answer /{bridge}/pause")
        self.say("graph up, walking")

    # -- a hardware trial's end and aborts
    def bridge_state(self) -> tuple[str, str]:
        """The hardware bridge's safety state and its reason, from its last /diagnostics status."""
        d = self.diagnostics.get(f"/{self.bridge_name}", {})
        return d.get("state", ""), d.get("reason", "")

    def abort_trial(self, cause: str, damp: bool) -> None:
        """Abort a hardware trial: (``damp``) the bridge's ~/damp -- damping, then disabled -- and wait for
        the bridge to say its motors are disabled (bounds below); the cause goes on /diagnostics (and so
        into the bag and the report) and into the result."""
        self.abort = cause
        self.say(f"ABORT: {cause}")
        if damp:
            try:
                self.say(f"/{self.bridge_name}/damp: {self._trigger(self.hw_cli['damp'], 'damp').message}")
            except RuntimeError as err:
                self.say(f"{err}: the bridge's own watchdog and shutdown disable the motors")
        self._say_status(DiagnosticStatus.ERROR, f"{ABORTED}{cause}")
        bridge = f"/{self.bridge_name}"
        asked = time.monotonic()
        # the damping lasts damping_s of the robot's time, which in lockstep runs at the graph's pace: wait
        # that long of it (and a second) from the last change of the bridge's state (a fault while damping
        # damps anew), or ABORT_WAIT_S of wall time without its progress, or ABORT_WALL_MAX_S in all
        damping_s = float(self.diagnostics.get(bridge, {}).get("damping s", 2.0))
        until_t, state = self.sim_t + damping_s + 1.0, self.bridge_state()
        last_t, progressed = self.sim_t, asked
        while True:
            if (self.diagnostics_at.get(bridge, 0.0) > asked
                    and self.diagnostics[bridge].get("energized") == "no"):
                break
            self.spinner.spin_once(timeout_sec=0.05)
            if self.bridge_state() != state:
                until_t, state = self.sim_t + damping_s + 1.0, self.bridge_state()
            if self.sim_t > last_t:
                last_t, progressed = self.sim_t, time.monotonic()
            now = time.monotonic()
            if self.sim_t >= until_t or now - progressed > ABORT_WAIT_S or now - asked > ABORT_WALL_MAX_S:
                self.say(f"the bridge did not say its motors are disabled (t = {self.sim_t:.3f} s, "
                         f"{time.monotonic() - asked:.1f} s after the abort)")
                break
        self.say(f"bridge: {' '.join(filter(None, self.bridge_state()))}")

    def _say_status(self, level: bytes, message: str) -> None:
        status = DiagnosticStatus(level=level, name=self.get_fully_qualified_name(), message=message,
                                  hardware_id="intermittent_walker/trial")
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._monitor_status.publish(msg)

    def _hardware_check(self) -> bool:
        """A hardware trial, each turn: True (after aborting) when the bridge is in a fault or e-stop."""
        state, reason = self.bridge_state()
        if state in ("fault", "estop"):
            self.abort_trial(f"{'e-stop' if state == 'estop' else 'fault'}: {reason}", damp=False)
            return True
        return False

    def end_hardware(self) -> None:
        """A hardware trial that was not aborted: disarm (the robot stands after the FPE stop), and wait for
        the bridge to say the disable frames went out (``energized: no``; they go with its next period)."""
        bridge = f"/{self.bridge_name}"
        asked = time.monotonic()
        res = self._trigger(self.hw_cli["disarm"], "disarm")
        self.say(f"{bridge}/disarm: {res.message}")
        while time.monotonic() - asked < ABORT_WAIT_S:
            said = self.diagnostics_at.get(bridge, 0.0) > asked
            if said and self.diagnostics[bridge].get("energized") == "no":
                return
            self.spinner.spin_once(timeout_sec=0.05)
        self.say(f"{bridge} did not say its motors are disabled within {ABORT_WAIT_S:g} s of the disarm")

    def walk(self, procs: Sequence[subprocess.Popen]) -> None:
        """Spin until sim time reaches the trial's duration or the robot falls, playing the schedule;
        RuntimeError when sim time stalls for ``cfg.stall_timeout_s`` or a child exits. A hardware trial
        then asks the FPE stop and runs until the robot stands (at most STOP_TIMEOUT_S more); a fall, a
        fault, an e-stop or Ctrl-C aborts it (:meth:`abort_trial`)."""
        started = time.monotonic()
        try:
            self._walk(procs, started)
        finally:
            self.result.walk_wall_s = time.monotonic() - started

    def _walk(self, procs: Sequence[subprocess.Popen], started: float) -> None:
        cfg, steps, result = self.cfg, self.steps, self.result
        last_t, last_progress = self.sim_t, started
        next_every = started
        n_seen = 0
        while self.sim_t < cfg.end_s:
            if cfg.hardware and self.sim_t >= cfg.duration_s:
                plan = self.latest.get("plan")
                if self.stops.request_s is None:
                    self.say(f"t = {self.sim_t:.3f} s: the trial's end: the FPE stop (seed 2 B.10)")
                    self.gait_request("stop")
                moving = self.stops.moving_s  # the last sample faster than gait.steps.REST_SPEED_MPS
                if plan is not None and plan.mode == GaitMode.STAND and (
                        moving is None or self.sim_t - moving >= STAND_SETTLE_S):
                    break
            now = time.monotonic()
            if cfg.wall_limit_s is not None and now - started >= cfg.wall_limit_s:
                break
            if cfg.every is not None and now >= next_every:
                cfg.every(self, self.procs)
                next_every += cfg.every_s
            self.spinner.spin_once(timeout_sec=0.05)
            self.matcher.drain()
            t = self.sim_t
            if t > last_t:
                last_t, last_progress = t, time.monotonic()
            elif time.monotonic() - last_progress > cfg.stall_timeout_s:
                raise RuntimeError(f"sim time stuck at {t:.3f} s for {cfg.stall_timeout_s:.0f} s")
            _check_alive(procs)
            if cfg.hardware and self.ctrl_c.pressed:
                self.abort_trial("Ctrl-C", damp=True)
                break
            if cfg.hardware and self._hardware_check():
                break
            for v in self.schedule.speeds_due(t):
                self.matcher.target_speed = v
                msg = Twist()
                msg.linear.x = float(v)
                self.cmd_vel.publish(msg)
                self.say(f"t = {t:.3f} s: {CMD_VEL} {v} m/s")
            for kind in self.schedule.requests_due(t):
                self.gait_request(kind)
            for stride in self.schedule.strides_due(t):
                self.step_length.publish(Float64(data=float(stride)))
                self.say(f"t = {t:.3f} s: {STEP_LENGTH} {stride} m")
            ph = self.latest.get("phase")
            at_midstance = ph is not None and ph.phase == Phase.SS_II and steps.steps
            for p in self.schedule.pushes_due(t, steps.steps[-1].index if at_midstance else None):
                self.push_now(p)
            if len(steps.steps) > n_seen:
                if self.on_step and n_seen:
                    self.on_step(steps.steps[n_seen - 1])
                n_seen = len(steps.steps)
            odom = self.latest.get("odom")
            if odom is not None and odom.position[2] < cfg.fall_height_m:
                result.fell = True
                result.fall_reason = (f"t = {t:.3f} s: torso at {odom.position[2]:.3f} m, "
                                      f"below {cfg.fall_height_m} m")
                if cfg.hardware:
                    self.abort_trial(f"fall: {result.fall_reason}", damp=True)
                break

    def wind_down(self) -> None:
        """Pause the sim, take in what is still in flight, and hear the last word of every node (the
        bridge's lockstep counters and latency, the nodes' late plans): a /diagnostics status from each
        node heard so far, sent after the pause (the nodes send one a second), and the bridge's in any
        case; at most WIND_DOWN_S."""
        if self.cfg.robot != "can":  # the robot has no pause: its time runs on
            self._call(self.pause_cli, SetBool.Request(data=True), 5.0)
        paused_at = time.monotonic()
        bridge = f"/{self.bridge_name}"

        def heard_all() -> bool:
            return bridge in self.diagnostics and all(t > paused_at for t in self.diagnostics_at.values())

        while not heard_all() and time.monotonic() < paused_at + WIND_DOWN_S:
            self.spinner.spin_once(timeout_sec=0.1)

    def finish(self, wall_s: float) -> TrialResult:
        """The result, from whatever was heard (also after a failure)."""
        cfg, result = self.cfg, self.result
        result.diagnostics = self.diagnostics
        self.matcher.drain(final=True)
        result.unmatched_phase_samples = self.matcher.unmatched
        result.contact_events = list(self.matcher.contact_events)
        result.floor_friction = cfg.floor_friction
        result.boom = cfg.boom
        odom, plan = self.latest.get("odom"), self.latest.get("plan")
        if odom is not None:
            result.final_speed = odom.velocity[0]
        result.stopped = (self.stops.request_s is not None and not result.fell and not self.abort
                          and plan is not None and plan.mode == GaitMode.STAND)
        result.stop = self.stops.summary()
        result.abort = self.abort
        result.sim_s = max(self.sim_t, 0.0)
        result.wall_s = wall_s
        return result


class CtrlC:
    """A hardware trial's SIGINT handler: the first Ctrl-C asks the monitor to abort -- damping, then the
    motors disabled, the bag closed, the report written (TrialMonitor.abort_trial) -- between two turns of
    its loop, never inside rclpy; a second one interrupts at once (KeyboardInterrupt; the bridge still
    disables every motor as it exits)."""

    def __init__(self) -> None:
        self.pressed = False

    def __call__(self, signum, frame) -> None:
        if self.pressed:
            raise KeyboardInterrupt
        self.pressed = True
        print("[walker] Ctrl-C: aborting the trial (damping, then disabled); Ctrl-C again to stop at once",
              file=sys.stderr, flush=True)

    @contextlib.contextmanager
    def installed(self, when: bool):
        """SIGINT handled by this while the block runs (``when``, and in the main thread only)."""
        if not (when and threading.current_thread() is threading.main_thread()):
            yield
            return
        previous = signal.signal(signal.SIGINT, self)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)


def run_graph_trial(cfg: GraphTrialConfig, log: Callable[[str], None],
                    on_step: Callable | None = None) -> TrialResult:
    """Run one trial through the graph; returns the same TrialResult as trials.batch.run_trial."""
    # this process joins the graph too (the monitor): keep DDS on this machine unless told otherwise
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = rclpy.Context()
    # no rclpy signal handler: on Ctrl-C its handler would shut the context down, and a hardware trial's
    # monitor still has to damp and disable the robot through it (TrialMonitor.walk)
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    recorder = None
    try:
        # the children start after this process's participant (rmw_fastrtps makes it with the context's
        # first node): let them find it at once
        with announcing():
            monitor = TrialMonitor(cfg, log, context, on_step)
        env = python_env(PYTHONUNBUFFERED="1")
        t0 = time.perf_counter()
        try:
            with monitor.ctrl_c.installed(cfg.hardware), ProcessGroup(grace_s=STOP_GRACE_S) as group:
                graph: list[subprocess.Popen] = []
                try:
                    if not cfg.bridge_composed:
                        graph.append(group.start(bridge_command(cfg), env=env))
                    graph.append(group.start(graph_command(cfg), env=env))
                    if cfg.record is not None:  # stopped last (on the group's exit), so it has everything
                        recorder = group.start(recorder_command(cfg), env=env)
                    # The bridge starts paused and answers sample 0 until the graph is up; unpause once the
                    # monitor hears every stream, so the summary has the trial from its first sample.
                    monitor.procs = group.procs  # every child: the bridge, the graph, the recorder
                    monitor.wait_until_up(group.procs, None if recorder is None else recorder_topics(cfg))
                    monitor.start_walking()
                    monitor.walk(graph)
                    if cfg.hardware and not monitor.abort:
                        monitor.end_hardware()
                    monitor.wind_down()
                finally:
                    monitor.finish(time.perf_counter() - t0)
                    group.stop(graph)
        finally:
            if recorder is not None and recorder.returncode != 0:
                said = monitor.diagnostics.get(f"/{RECORDER}", {}).get("message", "")
                why = f" ({said})" if said.startswith("recording stopped") else ""  # e.g. the disk full
                monitor.result.recording_lost = (
                    f"the recorder exited with status {recorder.returncode}{why}: the bag ends where it "
                    "stopped (it reads without metadata.yaml, trials.bag) and the report counts only the "
                    "steps it holds")
                log(monitor.result.recording_lost)
            monitor.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    return monitor.result


def _check_alive(procs: Sequence[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is not None:
            raise RuntimeError(f"{' '.join(p.args[:4])} exited with status {p.returncode}")
