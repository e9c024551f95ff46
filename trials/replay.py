"""``walker replay BAG``: the MuJoCo robot driven by a bag's recorded ``/joint_commands`` from the bag's
initial state, and the gap between what it does and what was recorded -- per joint and per step.

The path is the trial's robot (the bag's ``/walker/trial_info``, trials.bag.read_bag's ``info["trial"]``):

* ``can-emulated`` -- the recording's own path, in this process: hardware_bridge.core.BridgeCore and
  hardware_bridge.emulator.RobotEmulator on python-can ``virtual`` buses, every frame through the real
  encoders, bus and decoders; the emulator's plant a sim_bridge.sim.WalkerSim as the hardware bridge makes
  it with ``emulate: true`` (walker_ros.bridge.BridgeParams' defaults: keyframe ``ready``, the 60 N start
  push for 0.2 s from the first plant step; the trial's floor friction; params/sim.yaml plays no part), at
  the 1 ms period trials.trial.bridge_ros_args gives it, can.yaml's configuration (``can_config``: the
  trial's ``--can-config``, which the trial info does not record) and the emulated faults the bridge's
  last ``/diagnostics`` lists. The bridge's first cycle reads every motor (sample 0, disarmed); the trial's
  monitor arms while the bridge is paused there -- after cycle 1 -- with can.yaml's ramp, and unpauses.
  Expected: bitwise what was recorded.
* ``sim`` -- sim_bridge.sim.WalkerSim as sim_bridge.bridge_node builds it from params/sim.yaml (keyframe,
  start push, sensor noise and delay, floor friction) and the trial's start, floor friction and terrain
  (trials.trial.bridge_ros_args), with the bridge's fall check (sim_bridge.falls: limp, commands ignored).
  Its first period runs without a command (none answers a sample yet), the start push from its first
  physics step. Expected: bitwise too.
* ``hardware`` (robot ``can``) -- the lab's model-error report: the CAN path of ``can-emulated`` at the
  bag's sample period, the plant put at the bag's first ``/joint_states`` (WalkerSim.set_state), no start
  push, each sample stamped on the robot's period grid from the first one. No claim of equality.

Commands go through the lockstep's own walker_ros.lockstep.CommandGate, as the bridges take them: before
each period the recorded commands stamped at or before the sample before the latest one -- what the
bridge waits for -- are received (one controller's in the order it sent them, two controllers' in the
order the recorder heard them) and the period applies them in that order: the command computed from
sample ``k`` acts during period ``k + 1``. A source that has no answer for a sample leaves its last command
in force (counted in ``commands.missing``). A period whose wait timed out in the recording (the bag's
samples pause for the bridge's ``lockstep_timeout_s``; its status names the source it waited for) runs
without that source's answers: those the recorder had before the wait ended never reached the bridge
(``commands.timeouts``: a controller's first answers, sent before the bridge's subscription had matched),
later ones act in the next period. The hardware bridge takes commands only from its allowlist
(msgs_py.topics COMMAND_SOURCES). On the robot (``hardware``), and in a ``--realtime`` trial, the bridge
runs on the wall clock and applies whatever has come; the replay assumes each command came before the
next period (it applies those stamped at or before the latest sample): no claim of equality either.

The bridge's services between periods, from its recorded ``/diagnostics`` (a state change is reported at
once, after the period that first saw it, with the bridge's ``cycles``): ``arm``, ``disarm``, ``damp``
(``~/damp``, an aborted trial) and ``estop`` are called again after the same period -- a disarm or an
e-stop, which stop the emulated plant from the next period on, after the period the recorded plant last
stepped in (a periodic status can report a change one period before the immediate one would: a ``damp``
may so land one period early, CanReplay.between).

The comparison: the first recorded sample of each stamp against the replay's first of the same stamp
(later samples of one stamp are the paused bridge republishing it, or periods of a disarmed, frozen
plant); ``error = replayed - recorded``; ``identical`` when every recorded stamp was replayed with every
position, velocity and effort bitwise equal.

Steps are found alike in both streams, without the controllers: gait.estimator.StateEstimator (the state
estimator's code, with the trial's robot parameters) on each sample; a touchdown where single support
becomes double support, the midstance where the pendulum's lean over the stance foot crosses 0 in single
support. The torso speed there: recorded, the bag's ``/odom``; replayed, what the bridge would publish --
the plant's ground truth (``hardware``: the boom_x encoder's rate, the robot bridge's BoomOdometry).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict, deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gait.estimator import StateEstimator
from gait.params import EstimatorParams, RobotParams
from gait.terrain import Terrain
from msgs_py.joints import (
    JOINT_NAMES,
    JointCommand,
    JointSample,
    joint_command_from_cdr,
    joint_state_from_cdr,
)
from msgs_py.odom import odom_from_cdr
from msgs_py.records import CodecError, stamp_ns
from msgs_py.topics import COMMAND_SOURCES, DIAGNOSTICS, JOINT_COMMANDS, JOINT_STATES, ODOM
from trials.bag import read_bag
from walker_config import from_mapping, params_file, unwrap_ros_params
from walker_ros.lockstep import CommandGate, ns

__all__ = ["PATHS", "ReplayError", "Recording", "compare", "detect_steps", "load", "replay", "write"]

#: the trial's robot -> the replay's path
PATHS = {"can-emulated": "can-emulated", "sim": "sim", "can": "hardware"}
#: the hardware bridge's plant with ``emulate: true`` (walker_ros.bridge.BridgeParams' defaults; the test
#: checks they still are)
EMULATED_PLANT = {"keyframe": "ready", "start_push_n": 60.0, "start_push_s": 0.2}
EMULATED_PERIOD_S = 0.001  # trials.trial.bridge_ros_args: control_period_s for --robot can-emulated
EMULATED_LOCKSTEP_TIMEOUT_S = 5.0  # trials.trial.CAN_LOCKSTEP_TIMEOUT_S: its lockstep_timeout_s
REPLY_TIMEOUT_S = 0.2  # the hardware bridge in lockstep: how long a cycle waits for the replies
#: the sim bridge's parameters the replay reads (params/sim.yaml's, over these: SimBridgeParams' and
#: BridgeParams' defaults, checked by the test)
SIM_DEFAULTS = {"control_period_s": 0.001, "lockstep_sources": ",".join(COMMAND_SOURCES), "keyframe": "ready",
                "lockstep_timeout_s": 0.5, "start_push_n": 60.0, "start_push_s": 0.2, "floor_friction": 0.0,
                "fall_height_m": 0.35,
                "slip_speed_mps": 0.5, "sensor_position_std": 0.0, "sensor_velocity_std": 0.0,
                "sensor_delay_samples": 0, "sensor_seed": 0, "terrain": "flat", "boom": "slides"}
ENERGIZED_STATES = ("armed", "active")
_RAW = {"sensor_msgs/msg/JointState", "nav_msgs/msg/Odometry"}


class ReplayError(RuntimeError):
    """The bag cannot be replayed (no ``/joint_commands``, an unknown robot, ...): the message says why."""


def _stamp(sample: JointSample) -> int:
    return stamp_ns(sample.stamp_sec, sample.stamp_nanosec)


# -- the recording ---------------------------------------------------------------------------------------
@dataclass
class Recording:
    """What the replay takes from a bag."""

    bag: Path
    trial: dict
    robot: str
    samples: dict[int, JointSample]  # stamp (ns) -> the first /joint_states sample of it, in stamp order
    commands: list[JointCommand]  # /joint_commands, in the bag's order
    odom_vx: dict[int, float]  # stamp -> the first /odom's forward torso speed of it
    bridge_status: list[dict[str, str]]  # the bridge's /diagnostics values, in the bag's order
    command_times: list[int] = field(default_factory=list)  # the recorder's receive time of each command
    #: stamp -> the recorder's receive times of its first and last sample (a paused bridge republishes)
    sample_times: dict[int, tuple[int, int]] = field(default_factory=dict)
    status_times: list[int] = field(default_factory=list)  # the receive time of each bridge status
    joint_state_messages: int = 0
    malformed: dict[str, int] = field(default_factory=dict)

    @property
    def path(self) -> str:
        return PATHS[self.robot]

    @property
    def period_ns(self) -> int:
        """The sample period: the median step between two recorded stamps."""
        d = np.diff(np.fromiter(self.samples, dtype=np.int64))
        d = d[d > 0]
        return int(np.median(d)) if len(d) else 0


def load(bag: str | Path) -> Recording:
    """The bag's samples, commands, odometry and bridge status; ReplayError when it cannot be replayed,
    FileNotFoundError when there is no bag."""
    bag = Path(bag)
    messages, info = read_bag(bag, [JOINT_STATES, JOINT_COMMANDS, ODOM, DIAGNOSTICS], raw_types=_RAW)
    trial = info.get("trial") or {}
    robot = trial.get("robot")
    if not trial:
        raise ReplayError(f"{bag}: no trial metadata (/walker/trial_info): the robot and the plant's setup "
                          "are unknown")
    if robot not in PATHS:
        raise ReplayError(f"{bag}: unknown robot {robot!r} in the trial metadata (one of {', '.join(PATHS)})")
    samples: dict[int, JointSample] = {}
    sample_times: dict[int, tuple[int, int]] = {}
    status_times: list[int] = []
    commands: list[JointCommand] = []
    command_times: list[int] = []
    odom: dict[int, float] = {}
    status: list[dict[str, str]] = []
    malformed: dict[str, int] = defaultdict(int)
    n_states = 0
    for m in messages:
        try:
            if m.topic == JOINT_STATES:
                n_states += 1
                s = joint_state_from_cdr(m.msg)
                t = _stamp(s)
                samples.setdefault(t, s)
                sample_times[t] = (sample_times.get(t, (m.timestamp_ns,))[0], m.timestamp_ns)  # first, last
            elif m.topic == JOINT_COMMANDS:
                commands.append(joint_command_from_cdr(m.msg))
                command_times.append(m.timestamp_ns)
            elif m.topic == ODOM:
                o = odom_from_cdr(m.msg)
                odom.setdefault(o.stamp_ns, o.velocity[0])
            elif m.topic == DIAGNOSTICS:
                for st in m.msg.status:
                    if st.name.endswith(("/sim_bridge", "/hardware_bridge")):
                        status.append({kv.key: kv.value for kv in st.values})
                        status_times.append(m.timestamp_ns)
        except CodecError:
            malformed[m.topic] += 1
    if not commands:
        raise ReplayError(f"{bag}: no {JOINT_COMMANDS} in the bag: nothing to drive the robot with")
    if not samples:
        raise ReplayError(f"{bag}: no {JOINT_STATES} in the bag: no initial state, nothing to compare")
    samples = dict(sorted(samples.items()))
    return Recording(bag, trial, robot, samples, commands, odom, status, command_times, sample_times,
                     status_times, n_states, dict(malformed))


# -- the bridges, without ROS ----------------------------------------------------------------------------
class _Bridge:
    """What walker_ros.bridge.BridgeNode does with commands and samples, for one plant: ``gate``,
    :meth:`receive` (its ``_on_command`` after decoding), :meth:`apply_held` and :meth:`advance`."""

    lockstep = True  # False: the robot's wall-clock loop (commands up to the latest sample)
    timeout_s = math.inf  # the lockstep's wait for every source (BridgeParams.lockstep_timeout_s)
    errors: tuple[type[Exception], ...] = (ValueError,)

    def __init__(self, sources: Iterable[str], period_ns: int, first_ns: int = 0):
        self.gate = CommandGate(sources, period_ns, first_ns)
        self.applied = self.rejected = self.ignored = 0
        self.sample: JointSample | None = None

    # the backend
    def read_sample(self) -> JointSample:
        raise NotImplementedError

    def apply_command(self, cmd: JointCommand) -> None:
        raise NotImplementedError

    def run_cycle(self, upto_ns: float | None) -> None:
        raise NotImplementedError

    def torso_vx(self) -> float:
        """The forward torso speed the bridge's ``/odom`` would carry with the latest sample."""
        raise NotImplementedError

    def admits(self, source: str) -> bool:
        return True

    def hold(self, cmd: JointCommand) -> None:
        self.gate.hold(cmd.stamp_ns, cmd)

    # the common part
    def receive(self, cmd: JointCommand) -> None:
        if self.admits(cmd.source) and self.gate.receive(cmd.source, cmd.stamp_ns):
            self.hold(cmd)

    def apply_held(self, upto_ns: float | None) -> None:
        if upto_ns is None:
            return
        for cmd in self.gate.take(upto_ns):
            try:
                self.apply_command(cmd)
            except self.errors:
                self.rejected += 1
                continue
            self.applied += 1

    def publish(self) -> JointSample:
        self.sample = self.read_sample()
        self.gate.published(_stamp(self.sample))
        return self.sample

    def advance(self) -> JointSample:
        """One period (BridgeNode.advance): the held commands due, the plant's step, the new sample."""
        self.run_cycle(self.gate.prev_ns if self.lockstep else self.gate.cur_ns)
        self.gate.stepped()
        return self.publish()

    def between(self, cycles: int) -> None:
        """The services called after period ``cycles`` (none here)."""

    @property
    def cycles(self) -> int:
        raise NotImplementedError

    def close(self) -> None:
        pass


class SimReplay(_Bridge):
    """sim_bridge.bridge_node.SimBridge's plant and lockstep: ``setup`` as :func:`sim_setup` makes it."""

    def __init__(self, setup: Mapping, pushes: Iterable[tuple[float, float, float | None]] = (),
                 lockstep: bool = True):
        from sim_bridge.falls import FallMonitor
        from sim_bridge.sim import HIPS, LEGS, SensorModel, SimCommandError, WalkerSim

        self.errors = (SimCommandError,)
        self.lockstep, self.timeout_s = lockstep, setup["lockstep_timeout_s"]
        self._limp = {"effort": dict.fromkeys(HIPS, 0.0), "velocity": dict.fromkeys(LEGS, 0.0)}
        self.setup = dict(setup)
        self.sim = WalkerSim(keyframe=setup["keyframe"], sensor_model=SensorModel(
            setup["sensor_position_std"], setup["sensor_velocity_std"], setup["sensor_delay_samples"],
            setup["sensor_seed"]), floor_friction=setup["floor_friction"] or None,
            terrain=Terrain.parse(setup["terrain"]), boom=setup["boom"])
        self.substeps = round(setup["control_period_s"] / self.sim.dt_s)
        sources = tuple(s.strip() for s in setup["lockstep_sources"].split(",") if s.strip())
        super().__init__(sources, ns(setup["control_period_s"]), ns(self.sim.time_s))
        self.falls = FallMonitor(setup["fall_height_m"], setup["slip_speed_mps"])
        self.fell = ""
        self.steps = 0
        self._push_armed = True
        self._measured = None
        self.publish()  # sample 0
        for force, duration, at_s in pushes:  # ~/push, asked before the monitor unpauses the sim
            self.sim.push(force, duration, at_s=at_s or None)

    @property
    def cycles(self) -> int:
        return self.steps

    def read_sample(self) -> JointSample:
        if self._measured is None or self._measured.time_s != self.sim.time_s:
            self._measured = self.sim.measure()
        s = self._measured
        sec, nanosec = divmod(ns(s.time_s), 1_000_000_000)
        effort = {j: s.effort.get(j, 0.0) for j in s.position}  # passive joints: no actuator force
        return JointSample(sec, nanosec, s.position, s.velocity, effort)

    def hold(self, cmd: JointCommand) -> None:
        if self.fell:
            self.ignored += 1
            return
        super().hold(cmd)

    def apply_command(self, cmd: JointCommand) -> None:
        self.sim.command(cmd.position, cmd.velocity, cmd.effort)

    def run_cycle(self, upto_ns: float | None) -> None:
        if not self.fell:
            self.apply_held(upto_ns)
        else:
            self.gate.clear()
        if self._push_armed:
            self._push_armed = False
            if self.setup["start_push_n"]:
                self.sim.push(self.setup["start_push_n"], self.setup["start_push_s"])
        self.sim.step(self.substeps)
        self.steps += 1
        if not self.fell:
            reason = self.falls.check(self.sim)
            if reason:
                self.fell = f"t = {self.sim.time_s:.3f} s: {reason}"
                self.gate.clear()
                self.sim.command(**self._limp)

    def torso_vx(self) -> float:
        return float(self.sim.torso_pose()[1][0])


class CanReplay(_Bridge):
    """hardware_bridge.bridge_node.HardwareBridge with ``emulate: true``: BridgeCore against RobotEmulator
    on virtual buses, in this process. ``stamp0_ns`` (the robot's bag): samples stamped on the period grid
    from it, commands up to the latest sample; else stamped with the plant's time, in lockstep.
    ``events``: ``{cycles: [action, ...]}``, the services called after that many periods; ``stepped``
    (``stamp -> bool``: the recorded plant stepped in the period after that sample) places a disarm or an
    e-stop, which stop the plant from the next period on (:meth:`between`)."""

    def __init__(self, config, period_s: float, sim, *, start_push: tuple[float, float] = (0.0, 0.0),
                 faults=(), events: Mapping[int, list[str]] | None = None, stamp0_ns: int | None = None,
                 lockstep: bool = True, stepped: Callable[[int], bool] | None = None):
        import can

        from hardware_bridge.core import BridgeCore
        from hardware_bridge.emulator import RobotEmulator
        from hardware_bridge.safety import CommandError

        self.errors = (CommandError,)
        self.sim, self.period_s, self.stamp0_ns = sim, period_s, stamp0_ns
        self.lockstep = lockstep and stamp0_ns is None
        self.timeout_s = EMULATED_LOCKSTEP_TIMEOUT_S
        self.events = {k: list(v) for k, v in (events or {}).items()}
        self.stepped = stepped
        self._deferred: set[tuple[str, int]] = set()  # (action, period after which it is due now)
        self.done: list[dict] = []  # the services called: {"after_cycle", "action", "result"}
        self.allowlist = COMMAND_SOURCES
        super().__init__(self.allowlist, ns(period_s))
        self.emulator = RobotEmulator(config, period_s, sim, start_push=start_push, faults=faults)
        self.emulator.start()
        self.core = BridgeCore(config, period_s)
        try:
            self.core.open()
        except can.CanError:
            self.emulator.stop()
            raise
        self.run_cycle(math.inf)  # HardwareBridge.__init__: advance(inf) reads every motor once: sample 0
        self.gate.stepped()
        self.publish()

    @property
    def cycles(self) -> int:
        return self.core.cycles

    def admits(self, source: str) -> bool:
        return source in self.allowlist

    def read_sample(self) -> JointSample:
        s = self.core.sample()
        if self.stamp0_ns is None:
            stamp = ns(self.sim.time_s)
        else:
            stamp = self.stamp0_ns + (self.core.cycles - 1) * ns(self.period_s)
        sec, nanosec = divmod(stamp, 1_000_000_000)
        return JointSample(sec, nanosec, s.position, s.velocity, s.effort)

    def apply_command(self, cmd: JointCommand) -> None:
        self.core.command(cmd.position, cmd.velocity, cmd.effort, cmd.source)

    def run_cycle(self, upto_ns: float | None) -> None:
        self.apply_held(upto_ns)
        self.core.cycle(REPLY_TIMEOUT_S)

    def between(self, cycles: int) -> None:
        """The services due after period ``cycles``. The bridge reports a state change at once after the
        period that first saw it, but a periodic status may come first, already after the call: so a
        change reported with ``cycles`` N came after period N - 1 or after period N. A disarm or an
        e-stop due after N - 1 whose recorded plant still stepped in period N is moved after N."""
        safety = self.core.safety
        for action in self.events.pop(cycles, []):
            if (action in ("disarm", "estop") and (action, cycles) not in self._deferred
                    and self.stepped is not None and self.stepped(self.gate.cur_ns)):
                self._deferred.add((action, cycles + 1))
                self.events.setdefault(cycles + 1, []).insert(0, action)
                continue
            if action == "arm":
                ok, why = self.core.arm()
            elif action == "disarm":
                ok, why = safety.disarm()
            elif action == "damp":
                ok, why = safety.damp("~/damp")
            else:
                safety.estop("e-stop service")
                ok, why = True, "e-stop"
            self.done.append({"after_cycle": cycles, "action": action, "ok": ok, "result": why})

    def torso_vx(self) -> float:
        if self.stamp0_ns is not None:  # the robot's /odom: the boom encoders (BoomOdometry)
            return float(self.core.sensor_velocity.get("boom_x", 0.0))
        return float(self.sim.torso_pose()[1][0])

    def close(self) -> None:
        try:
            self.core.close()
        finally:
            self.emulator.stop()


# -- the plant's setup, from the bag ---------------------------------------------------------------------
def sim_setup(trial: Mapping, sim_yaml: Path | None = None) -> dict:
    """The sim bridge's plant for a ``walker trial --robot sim``: params/sim.yaml over SIM_DEFAULTS, then
    the trial's bridge arguments (floor friction, start standing: the standing keyframe and no push,
    terrain, boom)."""
    import yaml

    path = sim_yaml or params_file("sim.yaml")
    data = unwrap_ros_params(yaml.safe_load(path.read_text()) or {}) if path.is_file() else {}
    setup = {k: type(v)(data.get(k, v)) for k, v in SIM_DEFAULTS.items()}
    if trial.get("floor_friction") is not None:
        setup["floor_friction"] = float(trial["floor_friction"])
    if trial.get("start") == "standing":
        setup["keyframe"], setup["start_push_n"] = "standing", 0.0
    if trial.get("terrain"):
        setup["terrain"] = str(trial["terrain"])
    if trial.get("boom"):
        setup["boom"] = str(trial["boom"])
    return setup


def _faults_listed(status: list[dict[str, str]]) -> str:
    """The emulated faults the bridge's last status lists (``KIND[:TARGET][=VALUE]@T (at T s)``, each in
    hardware_bridge.emulator.parse_faults' form before its `` (at``)."""
    listed = next((s["emulated faults"] for s in reversed(status) if "emulated faults" in s), "")
    return ",".join(entry.split(" (at ")[0].strip() for entry in listed.split(", ") if entry.strip())


def _events(status: list[dict[str, str]], first_cycle: int) -> dict[int, list[str]]:
    """The services the bridge's state changes say were called, by the replay's cycle count after which:
    a change is reported at once after the period that first saw it (``cycles`` N), so the call came after
    period N - 1 (``first_cycle``: the bridge's cycle of the bag's first sample, the replay's cycle 1)."""
    out: dict[int, list[str]] = defaultdict(list)
    prev = None
    for s in status:
        state = s.get("state")
        if state is None:
            continue
        if prev is not None and state != prev:
            action = None
            if prev == "inactive" and state == "armed":
                action = "arm"
            elif prev in ENERGIZED_STATES and state == "inactive":
                action = "disarm"
            elif prev in ENERGIZED_STATES and state == "damping" and s.get("reason", "").startswith("~/damp"):
                action = "damp"
            elif state == "estop":
                action = "estop"
            if action:
                out[max(1, int(s.get("cycles", "1")) - first_cycle)].append(action)
        prev = state
    return dict(out)


def _pushes(rec: Recording) -> tuple[list[tuple], list[str]]:
    """The trial's ``~/push`` calls as ``(force, duration, at_s)``; a push at a step's midstance at that
    midstance in the recording (the bridge started it when the monitor saw it, later: not in the bag)."""
    out, notes = [], []
    pushes = rec.trial.get("pushes") or []
    midstance_s = {}
    if any(p.get("at_step") is not None for p in pushes):
        midstance_s = {s["index"]: s["midstance_t"] for s in detect_steps(_recorded_stream(rec), _robot(rec))
                       if s["midstance_t"] is not None}
    for p in pushes:
        force, duration = float(p["force_n"]), float(p["duration_s"])
        if p.get("t") is not None:
            out.append((force, duration, float(p["t"])))
        elif p.get("at_step") is not None:
            at = midstance_s.get(int(p["at_step"]))
            notes.append(f"push {force} N @step {p['at_step']}: the plant time the bridge started it is not "
                         "in the bag; replayed at the recorded midstance "
                         + (f"({at:.4f} s)" if at is not None else "(not found: left out)"))
            if at is not None:
                out.append((force, duration, at))
    return out, notes


def _bridge(rec: Recording, can_config: Path | None, notes: list[str]) -> _Bridge:
    """The replay's bridge and plant for the recording's path."""
    trial = rec.trial
    pushes, push_notes = _pushes(rec)
    notes += push_notes
    lockstep = "realtime" not in str(trial.get("mode", ""))
    if not lockstep and rec.path != "hardware":
        notes.append("a wall-paced trial (--realtime): its bridge applied each command when it came; the "
                     "replay applies those stamped up to the latest sample -- no claim of equality")
    if rec.path == "sim":
        return SimReplay(sim_setup(trial), pushes, lockstep)
    from hardware_bridge.config import load_can_config
    from hardware_bridge.emulator import emulated_plant, parse_faults
    from sim_bridge.sim import WalkerSim

    config = load_can_config(can_config).with_interface("virtual")
    if rec.path == "can-emulated":
        faults = parse_faults(_faults_listed(rec.bridge_status), config)
        friction = trial.get("floor_friction")
        sim = emulated_plant(config, EMULATED_PLANT["keyframe"], friction or None,
                             trial.get("boom", "slides"))
        events = _events(rec.bridge_status, 1)
        stamps, period_ns = set(rec.samples), ns(EMULATED_PERIOD_S)
        # the monitor arms while the bridge is paused at sample 0, after its first cycle (trials.trial)
        events = {k: [a for a in v if a != "arm"] for k, v in events.items()}
        events.setdefault(1, []).insert(0, "arm")
        bridge = CanReplay(config, EMULATED_PERIOD_S, sim, faults=faults, events=events,
                           start_push=(EMULATED_PLANT["start_push_n"], EMULATED_PLANT["start_push_s"]),
                           lockstep=lockstep, stepped=lambda t: t + period_ns in stamps)
        for force, duration, at_s in pushes:
            sim.push(force, duration, at_s=at_s or None)
        return bridge
    # the robot: the plant where the bag starts, on the bag's period grid
    stamp0, first = next(iter(rec.samples.items()))
    period_ns = rec.period_ns or ns(EMULATED_PERIOD_S)
    sim = WalkerSim(keyframe="ready")
    sim.set_state({j: v for j, v in first.position.items() if j in JOINT_NAMES},
                  {j: v for j, v in first.velocity.items() if j in JOINT_NAMES})
    overruns = next((int(s["overruns"]) for s in rec.bridge_status if "overruns" in s), 0)
    first_cycle = max(1, round(stamp0 / period_ns) - overruns)
    notes.append(f"hardware: the plant starts at the bag's first sample ({stamp0 * 1e-9:.4f} s, the "
                 f"bridge's cycle {first_cycle}), held there until armed, as the emulator's harness does; "
                 "no start push (a push by hand is not in the bag)")
    return CanReplay(config, period_ns * 1e-9, sim, events=_events(rec.bridge_status, first_cycle),
                     stamp0_ns=stamp0)


def _recorded_stream(rec: Recording):
    return ((t, s, rec.odom_vx.get(t, math.nan)) for t, s in rec.samples.items())


def _robot(rec: Recording) -> RobotParams:
    """The trial's robot parameters (its metadata's ``params.robot``; the defaults without)."""
    return from_mapping(RobotParams, (rec.trial.get("params") or {}).get("robot"), "the bag's trial info")


def _waits(rec: Recording, timeout_s: float) -> dict[int, tuple[int, tuple[str, ...]]]:
    """The periods the bridge's lockstep wait timed out in (its ``lockstep timeouts``, as many as it
    counted): by the stamp of the latest sample then, the recorder's receive time of the sample that
    period made and the sources the bridge said it was waiting for meanwhile (its status, 1 Hz; ``()``
    when none came in the wait). A timed-out period shows in the bag as that long a pause of the
    samples: from the last copy of one stamp (the paused bridge republishes it) to the next stamp."""
    counted = max((int(s.get("lockstep timeouts") or 0) for s in rec.bridge_status), default=0)
    if not counted or not math.isfinite(timeout_s):
        return {}
    times, stamps = rec.sample_times, list(rec.samples)
    pauses = sorted(((times[b][0] - times[a][1], a, b) for a, b in zip(stamps, stamps[1:], strict=False)),
                    reverse=True)[:counted]
    out = {}
    for pause, a, b in pauses:
        if pause < 0.9 * timeout_s * 1e9:
            break
        start, end = times[a][1], times[b][0]
        named = [n.strip() for s, t in zip(rec.bridge_status, rec.status_times, strict=True)
                 if start < t < end for n in s.get("waiting now for", "").split(",") if n.strip()]
        out[a] = (end, tuple(dict.fromkeys(named)))
    return out


# -- the replay ------------------------------------------------------------------------------------------
@dataclass
class Replayed:
    samples: dict[int, JointSample]  # stamp -> the replay's first sample of it
    odom_vx: dict[int, float]
    missing: dict[str, int]  # source -> periods without its answer to the sample before in the bag
    overlapping: int  # samples two sources both commanded a joint for
    timeouts: list[dict]  # the recording's timed-out lockstep waits: {"t", "sources", "lost"}
    bridge: _Bridge


def run(rec: Recording, can_config: Path | None = None, notes: list[str] | None = None,
        progress: Callable[[str], None] | None = None) -> Replayed:
    """Drive the plant with the recording's commands until its last stamp (module docstring)."""
    notes = [] if notes is None else notes
    bridge = _bridge(rec, can_config, notes)
    try:
        return _drive(bridge, rec, progress)
    finally:
        bridge.close()


class _Feed:
    """The recorded commands on their way to the bridge: per source, in the bag's order."""

    def __init__(self, rec: Recording):
        self.times = rec.command_times
        self.queues: dict[str, deque[tuple[int, JointCommand]]] = defaultdict(deque)
        for i, cmd in enumerate(rec.commands):
            self.queues[cmd.source].append((i, cmd))

    def due(self, upto_ns: int, held_back: Iterable[str] = ()) -> list[JointCommand]:
        """Every command stamped at or before ``upto_ns`` not handed out yet (but those of ``held_back``),
        in the bag's order."""
        out = []
        for source, queue in self.queues.items():
            while queue and source not in held_back and queue[0][1].stamp_ns <= upto_ns:
                out.append(queue.popleft())
        return [cmd for _, cmd in sorted(out, key=lambda x: x[0])]

    def answered(self, source: str, stamp_ns: int, before_t: int) -> bool:
        """Whether the recorder had a command of ``source`` stamped at or after ``stamp_ns`` before
        ``before_t`` (its clock)."""
        for i, cmd in self.queues[source]:
            if self.times[i] >= before_t:
                return False
            if cmd.stamp_ns >= stamp_ns:
                return True
        return False

    def waiting(self, source: str, lo_ns: int, hi_ns: int) -> bool:
        """Whether a command of ``source`` stamped in ``[lo_ns, hi_ns]`` is still to be handed out."""
        for _, cmd in self.queues[source]:
            if cmd.stamp_ns > hi_ns:
                return False
            if cmd.stamp_ns >= lo_ns:
                return True
        return False

    def drop(self, source: str, upto_ns: int, before_t: int) -> int:
        """Drop the commands of ``source`` stamped at or before ``upto_ns`` that the recorder had before
        ``before_t``: the bridge never got them (its wait for them timed out after they were sent)."""
        queue, n = self.queues[source], 0
        while queue and queue[0][1].stamp_ns <= upto_ns and self.times[queue[0][0]] < before_t:
            queue.popleft()
            n += 1
        return n


def _drive(bridge: _Bridge, rec: Recording, progress) -> Replayed:
    """Run the bridge period by period until the recording's last stamp: each period the commands that
    have come (:class:`_Feed`), the services due, the period. A period whose lockstep wait timed out in
    the recording (:func:`_waits`) runs without the commands of the sources it waited for: those the
    recorder had before the wait ended never reached the bridge; later ones came late, for the next."""
    feed = _Feed(rec)
    waits = _waits(rec, bridge.timeout_s) if bridge.lockstep else {}
    last_ns = next(reversed(rec.samples))
    max_cycles = max(len(rec.samples), max((int(s.get("cycles", s.get("steps", 0)))
                                            for s in rec.bridge_status), default=0)) + 10
    out = {_stamp(bridge.sample): bridge.sample}
    vx = {_stamp(bridge.sample): bridge.torso_vx()}
    missing: dict[str, int] = defaultdict(int)
    timeouts: list[dict] = []
    overlapping = 0
    gate = bridge.gate
    while gate.cur_ns < last_ns and bridge.cycles < max_cycles:
        held_back: tuple[str, ...] = ()
        wait = waits.pop(gate.cur_ns, None)
        prev = gate.prev_ns
        if wait is not None:
            end_t, named = wait
            held_back = named or tuple(s for s in gate.sources
                                       if not feed.answered(s, -1 if prev is None else prev, end_t))
        # what has come by now: in lockstep every answer to the sample before the latest (the bridge waited
        # for them; the later ones act no sooner anyway), on a wall clock every answer to the latest
        upto = prev if bridge.lockstep else gate.cur_ns
        arrived = [] if upto is None else feed.due(upto, held_back)
        overlapping += _overlaps(arrived)
        for cmd in arrived:
            bridge.receive(cmd)
        if prev is not None:  # the bridge waits for an answer to ``prev`` (a newer one counts too)
            for s in gate.sources:
                answered = gate.latest.get(s, -1) >= prev or feed.waiting(s, prev, gate.cur_ns)
                if s in held_back or not answered:
                    missing[s] += 1
        bridge.between(bridge.cycles)
        sample = bridge.advance()
        if wait is not None:
            lost = {s: feed.drop(s, -1 if prev is None else prev, wait[0]) for s in held_back}
            timeouts.append({"t": gate.prev_ns * 1e-9, "sources": list(held_back), "lost": lost})
        t = _stamp(sample)
        if t not in out:
            out[t] = sample
            vx[t] = bridge.torso_vx()
        if progress and bridge.cycles % 1000 == 0:
            progress(f"replayed {bridge.cycles} periods, t = {t * 1e-9:.3f} s")
    return Replayed(out, vx, dict(missing), overlapping, timeouts, bridge)


def _overlaps(commands: Iterable[JointCommand]) -> int:
    """Samples for which two sources commanded one joint: their order at the bridge decides."""
    seen: dict[int, dict[str, set[str]]] = defaultdict(dict)
    for c in commands:
        seen[c.stamp_ns].setdefault(c.source, set()).update(
            f"{col}:{j}" for col in ("position", "velocity", "effort") for j in getattr(c, col))
    count = 0
    for by_source in seen.values():
        sets = list(by_source.values())
        if any(a & b for i, a in enumerate(sets) for b in sets[i + 1:]):
            count += 1
    return count


# -- the comparison --------------------------------------------------------------------------------------
def compare(recorded: Mapping[int, JointSample], replayed: Mapping[int, JointSample]) -> dict:
    """Per joint the max |error| and RMS of position and velocity (and max |error| of effort) over the
    recorded stamps the replay has, ``error = replayed - recorded``; the first difference; the series for
    the plots (``"series"``: t, and per joint the errors)."""
    stamps = [t for t in recorded if t in replayed]
    joints = [j for j in JOINT_NAMES if stamps and j in recorded[stamps[0]].position]
    series = {"t": np.array(stamps, dtype=np.int64) * 1e-9}
    out: dict[str, dict] = {}
    first = None
    for col in ("position", "velocity", "effort"):
        for j in joints:
            rec = np.array([getattr(recorded[t], col).get(j, math.nan) for t in stamps], dtype=float)
            rep = np.array([getattr(replayed[t], col).get(j, math.nan) for t in stamps], dtype=float)
            err = rep - rec
            same = (rep == rec) | (np.isnan(rep) & np.isnan(rec))
            series[f"{col}:{j}"] = err
            if not same.all():
                k = int(np.argmin(same))
                if first is None or stamps[k] < first["t_ns"]:  # the earliest; at a tie the position's
                    first = {"t_ns": stamps[k], "t": stamps[k] * 1e-9, "joint": j, "column": col,
                             "recorded": float(rec[k]), "replayed": float(rep[k]), "error": float(err[k])}
            finite = err[np.isfinite(err)]
            row = out.setdefault(j, {})
            row[f"{col}_max_abs"] = float(np.max(np.abs(finite))) if len(finite) else None
            if col != "effort":
                row[f"{col}_rms"] = float(np.sqrt(np.mean(finite ** 2))) if len(finite) else None
    if first is not None:
        first.pop("t_ns")
    return {"stamps": len(stamps), "joints": out, "first_difference": first, "series": series,
            "unmatched": [t for t in recorded if t not in replayed]}


def detect_steps(stream: Iterable[tuple[int, JointSample, float]], robot: RobotParams) -> list[dict]:
    """The steps of a stream of ``(stamp ns, sample, torso vx)`` (module docstring): ``{"index", "t",
    "period", "midstance_t", "midstance_speed"}`` from the first touchdown on."""
    est = StateEstimator.from_params(robot, EstimatorParams())
    steps: list[dict] = []
    prev_support, prev_stance, prev_theta = None, None, None
    for t_ns, sample, vx in stream:
        try:
            s = est.update(sample.position, sample.velocity, sample.effort)
        except ValueError:
            continue
        support = int(s.contact_left) + int(s.contact_right)
        theta = math.atan2(float(s.p_p[0]), float(s.p_p[1]))
        t = t_ns * 1e-9
        if prev_support == 1 and support == 2:  # the swing foot lands: a new step
            if steps:
                steps[-1]["period"] = t - steps[-1]["t"]
            steps.append({"index": len(steps), "t": t, "period": None, "midstance_t": None,
                          "midstance_speed": None})
        elif (support == 1 and prev_support == 1 and prev_stance == s.stance_left and steps
              and steps[-1]["midstance_t"] is None and prev_theta < 0.0 <= theta):
            steps[-1]["midstance_t"] = t
            steps[-1]["midstance_speed"] = None if math.isnan(vx) else float(vx)
        prev_support, prev_stance, prev_theta = support, s.stance_left, theta
    return steps


def _paired(recorded: list[dict], replayed: list[dict]) -> list[dict]:
    out = []
    for k in range(max(len(recorded), len(replayed))):
        a = recorded[k] if k < len(recorded) else {}
        b = replayed[k] if k < len(replayed) else {}
        out.append({"index": k, "recorded_t": a.get("t"), "replayed_t": b.get("t"),
                    "recorded_period": a.get("period"), "replayed_period": b.get("period"),
                    "recorded_midstance_speed": a.get("midstance_speed"),
                    "replayed_midstance_speed": b.get("midstance_speed")})
    return out


def replay(bag: str | Path, can_config: Path | None = None,
           progress: Callable[[str], None] | None = None) -> tuple[dict, dict]:
    """Replay ``bag``: the JSON document (``walker replay --json``) and the series for the plots."""
    rec = load(bag)
    notes: list[str] = []
    if rec.malformed:
        notes.append(f"malformed messages left out: {rec.malformed}")
    if progress:
        progress(f"{rec.bag}: robot {rec.robot}, path {rec.path}: {len(rec.samples)} samples, "
                 f"{len(rec.commands)} commands")
    done = run(rec, can_config, notes, progress)
    cmp = compare(rec.samples, done.samples)
    robot = _robot(rec)
    steps = _paired(detect_steps(_recorded_stream(rec), robot),
                    detect_steps(((t, s, done.odom_vx[t]) for t, s in done.samples.items()), robot))
    bridge = done.bridge
    joints = cmp["joints"]
    identical = (not cmp["unmatched"] and cmp["first_difference"] is None and cmp["stamps"] > 0)
    if cmp["unmatched"]:
        notes.append(f"{len(cmp['unmatched'])} recorded stamps the replay never reached (first "
                     f"{cmp['unmatched'][0] * 1e-9:.4f} s)")
    if done.overlapping:
        notes.append(f"{done.overlapping} samples for which two sources commanded one joint: applied in the "
                     "order the recorder heard them, which may not be the bridge's")
    recorded_bridge = rec.bridge_status[-1] if rec.bridge_status else {}
    bridge_applied = recorded_bridge.get("commands applied")
    if bridge_applied is not None and int(bridge_applied) != bridge.applied:
        notes.append(f"the sim bridge applied {bridge_applied} commands, the replay {bridge.applied}: the "
                     "recorder did not hear every one the bridge did, or the other way round (e.g. the "
                     "controllers' answers to sample 0, repeated while the sim waited to start)")
    doc = {
        "bag": str(rec.bag), "robot": rec.robot, "path": rec.path, "samples": cmp["stamps"],
        "recorded_samples": len(rec.samples), "joint_state_messages": rec.joint_state_messages,
        "unmatched_samples": len(cmp["unmatched"]),
        "t_s": [next(iter(rec.samples)) * 1e-9, next(reversed(rec.samples)) * 1e-9],
        "period_s": rec.period_ns * 1e-9,
        "joints": joints, "steps": steps, "identical": identical,
        "first_difference": cmp["first_difference"],
        "max_abs": {col: max((r[f"{col}_max_abs"] or 0.0) for r in joints.values()) if joints else None
                    for col in ("position", "velocity", "effort")},
        "commands": {"recorded": len(rec.commands), "applied": bridge.applied, "rejected": bridge.rejected,
                     "ignored": bridge.ignored, "missing": done.missing, "overlapping": done.overlapping,
                     "timeouts": done.timeouts},
        "recorded_bridge": {k: recorded_bridge.get(k) for k in ("lockstep timeouts", "commands applied",
                                                                "cycles", "steps", "state") if
                            k in recorded_bridge},
        "plant": _plant(bridge),
        "notes": notes,
    }
    return doc, {"series": cmp["series"], "steps": steps}


def _plant(bridge: _Bridge) -> dict:
    if isinstance(bridge, SimReplay):
        return {"bridge": "sim_bridge", **bridge.setup, "fell": bridge.fell or None}
    assert isinstance(bridge, CanReplay)
    return {"bridge": "hardware_bridge (emulated)", "period_s": bridge.period_s,
            "can_config": bridge.core.config.source, "cycles": bridge.core.cycles,
            "state": bridge.core.state.value, "services": bridge.done,
            "faults": [str(f) for _, f in bridge.emulator.faults_applied]}


# -- the output ------------------------------------------------------------------------------------------
def _plots(series: Mapping, steps: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []

    def save(fig, name: str) -> None:
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    t = series["t"]
    for col, unit in (("position", "m or rad"), ("velocity", "m/s or rad/s")):
        joints = [k.split(":", 1)[1] for k in series if k.startswith(f"{col}:")]
        if not joints or not len(t):
            continue
        rows = math.ceil(len(joints) / 3)
        fig, axes = plt.subplots(rows, 3, figsize=(11, 2.3 * rows), sharex=True, squeeze=False)
        for ax, j in zip(axes.flat, joints, strict=False):
            ax.plot(t, series[f"{col}:{j}"], lw=0.7)
            ax.set_title(j, fontsize=9)
            ax.grid(alpha=0.3)
        for ax in axes.flat[len(joints):]:
            ax.set_visible(False)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        fig.suptitle(f"{col.capitalize()} error per joint: replayed - recorded [{unit}]")
        save(fig, f"{col}_error.png")
    if steps:
        idx = [s["index"] for s in steps]

        def column(key: str) -> list[float]:
            return [math.nan if s[key] is None else s[key] for s in steps]

        fig, ax = plt.subplots(figsize=(7, 3.5))
        ax.plot(idx, column("recorded_midstance_speed"), "o-", label="recorded")
        ax.plot(idx, column("replayed_midstance_speed"), "x--", label="replayed")
        ax.set(xlabel="step", ylabel="speed [m/s]", title="Midstance speed per step")
        ax.legend()
        save(fig, "midstance_speed.png")
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
        a1.plot(idx, np.array(column("replayed_t")) - np.array(column("recorded_t")), "o-")
        a1.set(ylabel="replayed - recorded [s]", title="Touchdown time")
        a2.plot(idx, column("recorded_period"), "o-", label="recorded")
        a2.plot(idx, column("replayed_period"), "x--", label="replayed")
        a2.set(xlabel="step", ylabel="period [s]", title="Step period (touchdown to touchdown)")
        a2.legend()
        save(fig, "step_timing.png")
    return written


def _num(x, f: str = "{:.3g}") -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f.format(x)


def _row(*cells) -> str:
    return "| " + " | ".join(map(str, cells)) + " |"


def _markdown(doc: dict) -> str:
    verdict = "**identical** (bitwise)" if doc["identical"] else "not identical"
    lines = [f"# Replay of `{doc['bag']}`", "",
             f"robot **{doc['robot']}**, path **{doc['path']}**: {doc['samples']} of "
             f"{doc['recorded_samples']} recorded samples compared, {doc['t_s'][0]:.3f} .. "
             f"{doc['t_s'][1]:.3f} s; {verdict}", ""]
    if doc["first_difference"]:
        d = doc["first_difference"]
        lines += [f"first difference at t = {d['t']:.4f} s: {d['joint']} {d['column']} recorded "
                  f"{d['recorded']!r}, replayed {d['replayed']!r}", ""]
    columns = ("position_max_abs", "position_rms", "velocity_max_abs", "velocity_rms", "effort_max_abs")
    lines += [_row("joint", *(c.replace("_", " ") for c in columns)), _row(*["---"] * (len(columns) + 1))]
    lines += [_row(j, *(_num(r[c]) for c in columns)) for j, r in doc["joints"].items()]
    columns = ("recorded_t", "replayed_t", "recorded_period", "replayed_period", "recorded_midstance_speed",
               "replayed_midstance_speed")
    lines += ["", _row("step", *(c.replace("_", " ") for c in columns)), _row(*["---"] * (len(columns) + 1))]
    lines += [_row(s["index"], *(_num(s[c], "{:.4f}") for c in columns)) for s in doc["steps"]]
    lines += ["", f"commands: {json.dumps(doc['commands'])}", f"plant: {json.dumps(doc['plant'])}"]
    if doc["recorded_bridge"]:
        lines.append(f"recorded bridge: {json.dumps(doc['recorded_bridge'])}")
    lines += [f"- {n}" for n in doc["notes"]]
    return "\n".join(lines) + "\n"


def write(bag: str | Path, out: str | Path | None = None, can_config: Path | None = None,
          progress: Callable[[str], None] | None = None) -> tuple[dict, list[Path]]:
    """Replay ``bag`` and write the plots, ``replay.json`` and ``summary.md`` into ``out`` (default
    ``<bag>_replay``); the document and the files written."""
    bag = Path(bag)
    out = Path(out) if out else bag.with_name(bag.name + "_replay")
    doc, data = replay(bag, can_config, progress)
    out.mkdir(parents=True, exist_ok=True)
    files = _plots(data["series"], data["steps"], out)
    doc["out"] = str(out)
    (out / "replay.json").write_text(json.dumps(doc, indent=1) + "\n")
    (out / "summary.md").write_text(_markdown(doc))
    files += [out / "replay.json", out / "summary.md"]
    return doc, files

