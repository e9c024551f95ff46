"""``walker trial --robot sim``: the sim bridge and the five controller nodes as processes, watched by a
monitor node that schedules pushes and speed changes in sim time and writes the per-step summary.

Processes: ``python -m sim_bridge.bridge_node`` and ``walker graph`` (five processes, or one with
``--composed``), all with ``use_sim_time`` and ROS discovery on this machine only. The monitor (this
process) subscribes ``/walker/phase``, ``/walker/state``, ``/walker/energy``, ``/odom`` and ``/clock``
with deep queues, so it misses nothing in lockstep, and feeds trials.matcher.StepMatcher -- the same
per-step summary the ROS-free ``walker sweep`` writes and ``walker report`` computes from the bag. With
``record``, a recorder process (trials.recorder) writes the bag; the monitor publishes the trial metadata
on ``/walker/trial_info`` first, and the sim only starts once the recorder listens to every stream.
Pushes go through the bridge's ``~/push`` service (force and duration set as its parameters first), so
their start lands within a few control periods of the asked time;
``/cmd_vel`` changes are published when sim time reaches them. Every child is stopped on the way out,
also on Ctrl-C and on failure.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from gait.phase import Event, Phase
from gait.planner import GaitMode
from gait.steps import StopWatch
from gait.terrain import Terrain
from trials.batch import START_STANDING_AT_S, Push, TrialResult, TrialSchedule
from trials.matcher import StepMatcher

ROOT = Path(__file__).resolve().parents[1]
STARTUP_TIMEOUT_S = 120.0
CAN_LOCKSTEP_TIMEOUT_S = 5.0  # --robot can-emulated: the hardware bridge's wait for the controllers (wall)
#: the niceness of the trial's observers (this monitor, the recorder) in lockstep: the graph waits for nothing
#: but the bridge, so they go ahead of it in the scheduler and keep every sample (needs CAP_SYS_NICE)
OBSERVER_NICE = -5
STOP_GRACE_S = 20.0  # > the graph runner's own SIGINT/SIGTERM escalation (2 x 5 s)
RECORDED = ("/joint_states", "/joint_commands", "/walker/state", "/walker/phase", "/walker/energy", "/odom",
            "/clock", "/walker/trial_info")  # the recorder must listen to these before the sim runs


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

    @property
    def bridge(self) -> tuple[str, str]:
        """The bridge's module and node name."""
        if self.robot == "can-emulated":
            return "hardware_bridge.bridge_node", "hardware_bridge"
        return "sim_bridge.bridge_node", "sim_bridge"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _stop(procs: Sequence[subprocess.Popen]) -> None:
    """SIGINT every child (the graph runner passes it on to its nodes), then, after STOP_GRACE_S, SIGKILL
    what is left of each child's process group: its own session, so a node whose runner died first is
    never left behind."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + STOP_GRACE_S
    for p in procs:
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
    for p in procs:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(p.pid, signal.SIGKILL)  # the group id is the child's pid (start_new_session)
        p.wait()


def run_graph_trial(cfg: GraphTrialConfig, log: Callable[[str], None],
                    on_step: Callable | None = None) -> TrialResult:
    """Run one trial through the graph; returns the same TrialResult as trials.batch.run_trial."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import Parameter as ParamMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64, Float64MultiArray, String
    from std_srvs.srv import SetBool, Trigger

    from msgs_py.records import EnergyStatus, WalkerPhase, WalkerPlan, WalkerState, from_cdr
    from msgs_py.tap import TAP, TAP_TOPICS
    from msgs_py.topics import (
        CLOCK,
        CMD_VEL,
        DIAGNOSTICS,
        DIAGNOSTICS_QOS,
        ENERGY,
        PHASE,
        PLAN,
        PLAN_QOS,
        STATE,
        STEP_LENGTH,
        USER_QOS,
    )
    from trials.bag import TRIAL_INFO_TOPIC, trial_info
    from trials.recorder import subscribes as recorder_subscribes
    from walker_ros.realtime import set_niceness
    from walker_ros.runtime import make_executor

    # this process joins the graph too (the monitor): keep DDS on this machine unless told otherwise
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    module, bridge = cfg.bridge
    sim_args = ["--ros-args", "-p", "use_sim_time:=true"]
    if cfg.sim_params and cfg.robot == "sim":
        sim_args += ["--params-file", str(cfg.sim_params)]
    if cfg.robot == "can-emulated":
        # the real CAN code path on virtual buses, the emulated motors driving the MuJoCo biped; armed by
        # this monitor once the graph is up, without the ramp (the emulated robot hangs until armed). The
        # robot's time stands still while the bridge waits, so it may wait long for a controller slowed
        # by a busy machine: a lockstep timeout counts as a missed period, and two of them trip the watchdog
        sim_args += ["-p", "emulate:=true", "-p", "arm_ramp_s:=0.0", "-p", "control_period_s:=0.001",
                     "-p", f"lockstep_timeout_s:={CAN_LOCKSTEP_TIMEOUT_S}"]
    sim_args += ["-p", f"mode:={'realtime' if cfg.realtime else 'lockstep'}", "-p", "start_paused:=true",
                 *cfg.bridge_args]
    if cfg.floor_friction is not None:  # the floor, and the phase detector's friction cone (A.10) with it
        sim_args += ["-p", f"floor_friction:={cfg.floor_friction}"]
    standing = cfg.start == "standing"
    if standing:
        sim_args += ["-p", "keyframe:=standing", "-p", "start_push_n:=0.0"]
    if cfg.terrain != "flat":
        sim_args += ["-p", f"terrain:={cfg.terrain}"]
    graph_cmd = [sys.executable, "-m", "trials.cli", "graph"] + (["--composed"] if cfg.composed else [])
    for f in cfg.params_files:
        graph_cmd += ["--params-file", str(f)]
    graph_cmd += ["--ros-args", "-p", "use_sim_time:=true", "-p", f"target_speed_mps:={cfg.speed}"]
    if cfg.floor_friction is not None:
        graph_cmd += ["-p", f"friction_mu:={cfg.floor_friction}"]
    if standing:
        graph_cmd += ["-p", "start_standing:=true"]
    if cfg.terrain != "flat":
        graph_cmd += ["-p", f"terrain:={cfg.terrain}"]
    procs: list[subprocess.Popen] = []
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("walker_trial_monitor", context=context)
    # the nodes' executor, and the record topics read raw (msgs_py.records.from_cdr): the monitor takes
    # every sample of five streams and must keep up with the lockstep graph on a loaded machine
    executor = make_executor(context=context)
    executor.add_node(node)
    if not cfg.realtime:  # like the recorder: observers of a lockstep graph must keep up with it
        try:
            set_niceness(OBSERVER_NICE)
        except OSError as err:
            log(f"nice {OBSERVER_NICE} refused by the OS ({err.strerror}): on a loaded machine the summary "
                "may miss samples")
    deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT)
    latest: dict[str, object] = {}
    clock = {"t": -1.0}

    matcher = StepMatcher(cfg.speed, until_s=cfg.duration_s, terrain=Terrain.parse(cfg.terrain))
    steps = matcher.log
    result = TrialResult(cfg.speed, cfg.duration_s, steps.steps, pushes=list(cfg.pushes), start=cfg.start,
                         stop_at_s=cfg.stop_at_s, terrain=cfg.terrain)
    stops = StopWatch()

    def on_phase(data: bytes):
        ph = from_cdr(WalkerPhase, data, PHASE)
        latest["phase"] = ph
        matcher.phase(ph)
        odom = latest.get("odom")
        stops.sample(ph.stamp_s, latest.get("plan"), Event(ph.event),
                     math.nan if odom is None else float(odom.twist.twist.linear.x))

    def on_record(kind: str, cls, topic: str, feed):
        def callback(data: bytes):
            r = from_cdr(cls, data, topic)
            latest[kind] = r
            feed(r)
        return callback

    def on_odom(m):
        latest["odom"] = m
        matcher.odom(m.header.stamp.sec, m.header.stamp.nanosec, float(m.twist.twist.linear.x))

    node.create_subscription(Float64MultiArray, STATE, on_record("state", WalkerState, STATE, matcher.state),
                             deep, raw=True)
    node.create_subscription(Float64MultiArray, ENERGY,
                             on_record("energy", EnergyStatus, ENERGY, matcher.energy), deep, raw=True)
    node.create_subscription(Odometry, "/odom", on_odom, deep)
    node.create_subscription(Float64MultiArray, PHASE, on_phase, deep, raw=True)
    node.create_subscription(Float64MultiArray, PLAN, on_record("plan", WalkerPlan, PLAN, lambda r: None),
                             PLAN_QOS, raw=True)
    node.create_subscription(Clock, CLOCK, lambda m: clock.__setitem__(
        "t", m.clock.sec + m.clock.nanosec * 1e-9), deep)
    diagnostics: dict[str, dict[str, str]] = {}

    def on_diagnostics(msg) -> None:
        for st in msg.status:
            diagnostics[st.name] = {"level": int.from_bytes(st.level, "little") if isinstance(st.level, bytes)
                                    else int(st.level), "message": st.message,
                                    **{kv.key: kv.value for kv in st.values}}

    node.create_subscription(DiagnosticArray, DIAGNOSTICS, on_diagnostics, DIAGNOSTICS_QOS)
    cmd_vel = node.create_publisher(Twist, CMD_VEL, USER_QOS)
    step_length = node.create_publisher(Float64, STEP_LENGTH, USER_QOS)
    info_pub = node.create_publisher(String, TRIAL_INFO_TOPIC, PLAN_QOS)  # reliable, transient local
    info_pub.publish(String(data=trial_info(**cfg.info)))
    push_cli = node.create_client(Trigger, f"/{bridge}/push")
    pause_cli = node.create_client(SetBool, f"/{bridge}/pause")
    param_cli = node.create_client(SetParameters, f"/{bridge}/set_parameters")
    arm_cli = node.create_client(Trigger, f"/{bridge}/arm")
    gait_cli = {kind: node.create_client(Trigger, f"/energy_planner/{kind}") for kind in ("start", "stop")}

    def gait_request(kind: str) -> None:
        fut = gait_cli[kind].call_async(Trigger.Request())
        executor.spin_until_future_complete(fut, timeout_sec=10.0)
        if not (fut.done() and fut.result() is not None):
            raise RuntimeError(f"/energy_planner/{kind} did not answer")
        log(f"t = {clock['t']:.3f} s: /energy_planner/{kind}: {fut.result().message}")
        if kind == "stop":
            stops.request(clock["t"])

    def push_now(p: Push) -> None:
        req = SetParameters.Request(parameters=[
            ParamMsg(name=n, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v))
            for n, v in (("push_force_n", p.force_n), ("push_duration_s", p.duration_s))])
        fut = param_cli.call_async(req)
        executor.spin_until_future_complete(fut, timeout_sec=5.0)
        fut = push_cli.call_async(Trigger.Request())
        executor.spin_until_future_complete(fut, timeout_sec=5.0)
        log(f"t = {clock['t']:.3f} s: push {p.force_n:+.1f} N for {p.duration_s} s")

    schedule = TrialSchedule(cfg.pushes, cfg.speed_schedule, cfg.stride_schedule, start=cfg.start,
                             start_at_s=cfg.start_at_s, stop_at_s=cfg.stop_at_s)
    t0 = time.perf_counter()
    recorder = None
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", module, *sim_args], cwd=ROOT,
                                      env=_env(), start_new_session=True))
        procs.append(subprocess.Popen(graph_cmd, cwd=ROOT, env=_env(), start_new_session=True))
        if cfg.record is not None:  # stopped last (see finally), so it has everything
            # lockstep: the graph waits for nothing but the bridge, so the recorder runs ahead of it in the
            # scheduler (OBSERVER_NICE) and keeps every sample; wall-paced, it yields the CPU to the control
            # loop (its default, SCHED_IDLE)
            sched = [] if cfg.realtime else ["-p", "sched_idle:=false", "-p", f"nice:={OBSERVER_NICE}"]
            recorder = subprocess.Popen([sys.executable, "-m", "trials.recorder", "--ros-args", "-p",
                                         f"out:={cfg.record}", *sched], cwd=ROOT, env=_env(),
                                        start_new_session=True)
        # The bridge starts paused and answers sample 0 until the graph is up; unpause once this monitor
        # hears every stream, so the summary has the trial from its first sample.
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        # a composed graph's control-rate topics reach the recorder through its tap (msgs_py.tap)
        recorded = ([t for t in RECORDED if t not in TAP_TOPICS] + [TAP]) if cfg.composed else RECORDED

        def listening() -> bool:
            return cfg.record is None or all(recorder_subscribes(node, t) for t in recorded)

        while not (all(k in latest for k in ("phase", "state", "odom", "energy")) and listening()):
            executor.spin_once(timeout_sec=0.1)
            _check_alive(procs + ([recorder] if recorder else []))
            if time.monotonic() > deadline:
                missing = [k for k in ("phase", "state", "odom", "energy") if k not in latest]
                if not listening():
                    missing.append("the recorder's subscriptions")
                raise RuntimeError(f"the graph did not come up within {STARTUP_TIMEOUT_S:.0f} s "
                                   f"(nothing heard of: {', '.join(missing)})")
        if cfg.robot == "can-emulated":
            if not arm_cli.wait_for_service(timeout_sec=10.0):
                raise RuntimeError(f"no /{bridge}/arm service")
            fut = arm_cli.call_async(Trigger.Request())
            executor.spin_until_future_complete(fut, timeout_sec=10.0)
            if not (fut.done() and fut.result() is not None and fut.result().success):
                why = fut.result().message if fut.done() and fut.result() is not None else "no answer"
                raise RuntimeError(f"/{bridge}/arm refused: {why}")
            log(fut.result().message)
        fut = pause_cli.call_async(SetBool.Request(data=False))
        executor.spin_until_future_complete(fut, timeout_sec=10.0)
        if not (fut.done() and fut.result() is not None and fut.result().success):
            raise RuntimeError(f"the bridge did not answer /{bridge}/pause")
        log("graph up, walking")
        last_t, last_progress = clock["t"], time.monotonic()
        n_seen = 0
        while clock["t"] < cfg.duration_s:
            executor.spin_once(timeout_sec=0.05)
            matcher.drain()
            t = clock["t"]
            if t > last_t:
                last_t, last_progress = t, time.monotonic()
            elif time.monotonic() - last_progress > cfg.stall_timeout_s:
                raise RuntimeError(f"sim time stuck at {t:.3f} s for {cfg.stall_timeout_s:.0f} s")
            _check_alive(procs)
            for v in schedule.speeds_due(t):
                matcher.target_speed = v
                msg = Twist()
                msg.linear.x = float(v)
                cmd_vel.publish(msg)
                log(f"t = {t:.3f} s: /cmd_vel {v} m/s")
            for kind in schedule.requests_due(t):
                gait_request(kind)
            for stride in schedule.strides_due(t):
                step_length.publish(Float64(data=float(stride)))
                log(f"t = {t:.3f} s: {STEP_LENGTH} {stride} m")
            ph = latest.get("phase")
            at_midstance = ph is not None and ph.phase == Phase.SS_II and steps.steps
            for p in schedule.pushes_due(t, steps.steps[-1].index if at_midstance else None):
                push_now(p)
            if len(steps.steps) > n_seen:
                if on_step and n_seen:
                    on_step(steps.steps[n_seen - 1])
                n_seen = len(steps.steps)
            odom = latest.get("odom")
            if odom is not None and odom.pose.pose.position.z < cfg.fall_height_m:
                result.fell = True
                result.fall_reason = (f"t = {t:.3f} s: torso at {odom.pose.pose.position.z:.3f} m, "
                                      f"below {cfg.fall_height_m} m")
                break
        # stop the sim, take in what is still in flight, and hear the last word of every node (the sim
        # bridge's lockstep counters and latency, the nodes' late plans)
        fut = pause_cli.call_async(SetBool.Request(data=True))
        executor.spin_until_future_complete(fut, timeout_sec=5.0)
        end = time.monotonic() + 2.0
        while time.monotonic() < end or f"/{bridge}" not in diagnostics:
            executor.spin_once(timeout_sec=0.1)
            if time.monotonic() > end + 3.0:
                break
    finally:
        result.diagnostics = diagnostics
        matcher.drain(final=True)
        result.unmatched_phase_samples = matcher.unmatched
        result.contact_events = list(matcher.contact_events)
        result.floor_friction = cfg.floor_friction
        odom, plan = latest.get("odom"), latest.get("plan")
        if odom is not None:
            result.final_speed = float(odom.twist.twist.linear.x)
        result.stopped = (cfg.stop_at_s is not None and not result.fell and plan is not None
                          and plan.mode == GaitMode.STAND)
        result.stop = stops.summary()
        result.sim_s = max(clock["t"], 0.0)
        result.wall_s = time.perf_counter() - t0
        _stop(procs)
        if recorder is not None:
            _stop([recorder])
            if recorder.returncode != 0:
                log(f"the recorder exited with status {recorder.returncode}: the bag may lack metadata.yaml")
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return result


def _check_alive(procs: Sequence[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is not None:
            raise RuntimeError(f"{' '.join(p.args[:4])} exited with status {p.returncode}")
