"""Bench (issue 20 item 2, the process faults): SIGKILL of each of the five controllers mid-walk, SIGSTOP
(a hang) of each for 0.2 s and for 2 s, and a command source (the kick controller, the swing generator)
sending NaN, inf or out-of-range values from the fault on (bench/faulty_source.py: the allowlisted node
itself, its serialization broken), through the graph on the emulated robot; after a kill the controller is
started again, must rejoin without restarting the bridge, and the robot is re-armed.

The hardware bridge runs in the repetition's process (python-can's ``virtual`` bus, and so the emulator,
is in-process), in lockstep with its CAN lockstep timeout (trials.trial.CAN_LOCKSTEP_TIMEOUT_S). The five
controllers are separate processes started here (``python -m walker_ros.start nodes.<name>``, as
``walker graph --lockstep`` starts them: reading the control streams reliably), so the fault hits one of
them and the others are watched. Each repetition runs in a process of its own with a ROS domain of its
own (tests/test_can_in_the_loop.py says why: a SIGKILLed peer's endpoints outlive it, and Fast DDS's
teardown after one may crash), and faults at a different phase of the gait.

Per run it prints one JSON row:

* ``damped_after_periods``: control periods from the fault to the damping frame of the last emulated
  motor to get one, less the commands of a killed command source taken after the fault (sent before it
  died: ``commands_after_the_fault``; the watchdog counts from its last), or null if nothing was damped
  (the watchdog trips after 2 periods without a command, and a dead upstream node's last state is still
  answered: 3 periods for the state estimator); ``damped_after_fault_periods``: from the fault alone;
* ``state``, ``reasons``: the safety state at the end, and every reason the bridge gave after the fault;
* ``named``: the fault's controller is named on the bridge's ``/diagnostics``: among its silent controllers
  (no heartbeat for 2.5 s), or, for the two command sources, as the one whose commands stopped
  (``last command periods ago`` when the watchdog tripped); a bad command source, in a safety reason (the
  watchdog's ``last from``), its latest refusal or the sources of the clamps;
* ``disabled_at_end``: every emulated motor disabled once the damping ended (or still walking, for a hang
  the lockstep waited out);
* ``others_alive``: the other four controllers still running;
* ``clamped``, ``clamped_from``: commands clamped to a limit, by joint and by source (a command outside the
  limits never reaches a motor: ``commands_beyond_limits_at_motors`` lists what the emulated motors held
  beyond their joint's limits, checked every period after the fault); ``commands_rejected`` and
  ``last_rejection``: commands the bridge refused after the fault, and why (its ``/diagnostics``);
* ``rejoin_s`` (kills): wall seconds from the restart to the first command of the restarted controller that
  the bridge admitted (null: none within 60 s), and ``rearmed``: rejoined, arm accepted, and both command
  sources' commands taken after it; ``refused_after_restart``, ``command_publishers_at_rejoin`` (node name
  and endpoint gid) and ``intruders_at_rejoin`` say why a restarted command source waited: its name is
  held twice, by it and by its dead predecessor, until that one's DDS lease ends (the bridge refuses a
  name held twice).

    python bench/fault_matrix.py [--runs 10] [--faults kill stop-0.2 stop-2 nan-commands inf-commands
                                 range-commands] [--nodes kick_controller ...] [--json]

A benchmark of behaviour, not of speed: the figures are periods of the robot's time, and wall time only
for the rejoin (the DDS lease of the dead endpoint).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # DDS stays on this machine

from msgs_py.topics import COMMAND_SOURCES, CONTROLLERS, JOINT_COMMANDS  # noqa: E402

FAULTS = ("kill", "stop-0.2", "stop-2", "nan-commands", "inf-commands", "range-commands")
#: a command source that sends bad values from the fault on (bench/faulty_source.py: its KIND)
COMMAND_FAULTS = {"nan-commands": "nan", "inf-commands": "inf", "range-commands": "range"}
PERIOD_S = 0.001
FAULT_AT_S = 1.0  # robot time of the first run's fault; each later run 1/10 of a step later
PHASE_STEP_S = 0.067
AFTER_S = 3.0  # robot time watched after the fault (the damping lasts 2 s)
REJOIN_WAIT_S = 60.0  # wall: the dead endpoint's DDS lease is 20 s by default


class Spinner:
    """A private rclpy context and executor in this repetition's domain, and a wait that turns the
    bridge's own loop (as tests/conftest.RosProbe does)."""

    def __init__(self, domain: int):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.executor = SingleThreadedExecutor(context=self.context)

    def until(self, cond, timeout_s: float, bridge) -> bool:
        end = time.monotonic() + timeout_s
        while not cond() and time.monotonic() < end:
            bridge.spin_once(self.executor, timeout_sec=0.01)
        return bool(cond())


def outside_limits(emulator, joints) -> list[str]:
    """What the emulated motors hold now beyond their joint's limits (at the joint, a float32 step of
    slack): an MIT motor's latched position and torque, an ODrive's position and velocity inputs."""
    from hardware_bridge.protocols.emulated import MitMotorModel
    from hardware_bridge.protocols.odrive import CONTROL_MODE_POSITION, TURN_RAD
    from hardware_bridge.safety import command_limits

    out = []
    for name, d in emulator.devices.items():
        j, m = joints[name], d.model
        if isinstance(m, MitMotorModel):
            if m.last_command_s is None:
                continue
            p_des, _, _, _, t_ff = m.command
            values = {"position": j.to_joint(p_des), "effort": abs(t_ff / j.slope(p_des))}
        else:
            if not m.armed or m.control_mode != CONTROL_MODE_POSITION:  # damping: velocity 0
                continue
            p = m.input_pos_turns * TURN_RAD
            values = {"position": j.to_joint(p), "velocity": abs(m.input_vel_turn_s * TURN_RAD * j.slope(p))}
        slack = 1e-4 * max(1.0, abs(j.position_max), abs(j.position_min))
        for kind, value in values.items():
            lo, hi = command_limits(j, kind)  # the safety machine's own limits
            tol = slack if kind == "position" else 1e-3 * hi
            if not lo - tol <= value <= hi + tol:
                out.append(f"{name} {kind} {value:.4f}")
    return out


REARM_PERIODS = 100  # a re-arm counts once the commands have been taken this many periods after it


def rearm(core, until, periods: int = REARM_PERIODS, timeout_s: float = 60.0) -> tuple[bool, str]:
    """Damping over, a fault cleared, armed; then whether commands were taken ``periods`` periods after the
    arm with the robot still armed or active (the watchdog would have damped it had a source gone quiet),
    and the arm's answer with the state it ended in. ``until(cond, timeout_s)`` turns the bridge's loop.
    The robot re-armed has fallen while damped: it is not in its harness, and it may fault again after."""
    from hardware_bridge.safety import State

    walking = (State.ARMED, State.ACTIVE)
    until(lambda: not core.safety.energized, 30.0)
    if core.state is State.FAULT:
        core.safety.clear()
    ok, why = core.arm()
    if not ok:
        return False, why
    armed_at = core.safety.ticks
    until(lambda: (core.safety.last_command_tick or 0) > armed_at + periods or core.state not in walking,
          timeout_s)
    taken = core.state in walking and (core.safety.last_command_tick or 0) > armed_at + periods
    return taken, f"{why}; {periods} periods later {core.state.name} {core.safety.reason}".strip()


def _start(name: str, domain: int, log, faulty: tuple[str, float] | None = None) -> subprocess.Popen:
    """Controller ``name``; ``faulty``: (KIND, AT_S), as bench/faulty_source.py, sending bad values."""
    from trials.graph import node_command
    from walker_ros.processes import python_env

    env = {**python_env(), "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    # as walker graph --lockstep runs them beside a lockstep bridge (the trial's graph): the control streams
    # read reliably, so a sample a hung reader missed is sent again
    args = ["-p", "use_sim_time:=true", "-p", "target_speed_mps:=0.3", "-p", "lockstep:=true"]
    cmd = node_command(name, (), args)
    if faulty is not None:
        cmd[1:4] = [str(ROOT / "bench" / "faulty_source.py"), name, faulty[0], f"{faulty[1]:.6f}"]
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)


def repetition(fault: str, target: str, run: int, domain: int, log_dir: Path) -> dict:
    """One run in this process: walk, fault ``target`` at a run-dependent time, measure (module docstring)."""
    from rclpy.parameter import Parameter

    from hardware_bridge.bridge_node import HardwareBridge
    from hardware_bridge.safety import State
    from trials.trial import CAN_LOCKSTEP_TIMEOUT_S
    from walker_ros.processes import stop

    fault_at = FAULT_AT_S + PHASE_STEP_S * run
    spin = Spinner(domain)
    params = {"emulate": True, "mode": "lockstep", "start_paused": True, "arm_ramp_s": 0.0,
              "control_period_s": PERIOD_S, "lockstep_timeout_s": CAN_LOCKSTEP_TIMEOUT_S,
              "use_sim_time": True}
    bridge = HardwareBridge(context=spin.context,
                            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    spin.executor.add_node(bridge)
    core, emulator = bridge.core, bridge.emulator
    joints = list(core.config.joints)
    files = contextlib.ExitStack()
    logs = {n: files.enter_context((log_dir / f"{fault}_{target}_{run}_{n}.log").open("w"))
            for n in CONTROLLERS}
    faulty = (COMMAND_FAULTS[fault], fault_at) if fault in COMMAND_FAULTS else None
    procs = {n: _start(n, domain, logs[n], faulty if n == target else None) for n in CONTROLLERS}
    row: dict = {"fault": fault, "target": target, "run": run, "fault_at_s": round(fault_at, 3)}
    try:
        sources = bridge.params.allowlist
        if not spin.until(lambda: all(s in bridge.gate.latest for s in sources), 90.0, bridge):
            return {**row, "error": "the controllers did not come up"}
        ok, why = core.arm()
        if not ok:
            return {**row, "error": f"arm refused: {why}"}
        bridge.paused = False
        walking = (State.ARMED, State.ACTIVE)
        if not spin.until(lambda: bridge.sim.time_s >= fault_at or core.state not in walking, 300.0, bridge):
            return {**row, "error": f"sim time stuck at {bridge.sim.time_s:.3f} s"}
        if core.state is not State.ACTIVE:
            return {**row, "error": f"not walking before the fault: {core.state.name} {core.safety.reason}"}
        victim = procs[target]
        fault_cycle = emulator.cycles  # the bridge is not stepping now: the fault hits between two periods
        latest_at_fault = dict(bridge.gate.latest)
        if fault == "kill":
            victim.kill()
            victim.wait(timeout=20)
        elif fault in COMMAND_FAULTS:
            pass  # the victim itself goes bad with its command answering the sample at fault_at
        else:
            os.kill(victim.pid, signal.SIGSTOP)
            try:  # the hang itself: wall time, the bridge's loop turning meanwhile
                spin.until(lambda: False, float(fault.split("-")[1]), bridge)
            finally:
                os.kill(victim.pid, signal.SIGCONT)
        end_s = fault_at + AFTER_S
        reasons: list[str] = []  # every safety reason seen after the fault (the damping's is cleared after)
        seen: dict = {}  # at the first period not ACTIVE: each source's last command, periods ago
        beyond: list[str] = []  # the first few commands held by a motor beyond its joint's limits
        rejected_before = bridge.rejected[JOINT_COMMANDS]

        def done() -> bool:
            if core.safety.reason and core.safety.reason not in reasons:
                reasons.append(core.safety.reason)
            if len(beyond) < 5:
                beyond.extend(outside_limits(emulator, core.config.joints))
            if core.state is not State.ACTIVE and not seen:
                gate = bridge.gate
                seen.update(ages={s: (gate.cur_ns - t) // gate.period_ns for s, t in gate.latest.items()},
                            latest=dict(gate.latest))
            if seen:  # damping began: until it ends, whatever the time
                return not core.safety.energized
            return bridge.sim.time_s >= end_s

        spin.until(done, 600.0, bridge)
        after_fault = max(emulator.damping_cycle[j] - fault_cycle for j in joints) \
            if emulator.damping_cycle else None
        late = 0  # samples a killed victim still answered: its commands taken after the fault
        if fault == "kill" and target in sources and seen:
            late = (seen["latest"].get(target, -1) - latest_at_fault.get(target, -1)) // bridge.gate.period_ns
        damping = emulator.damping_cycle
        silent = bridge.liveness_values()["silent controllers"]
        row.update({
            # from the fault, and from the victim's last command (its commands already on their way when it
            # died are taken after the fault: the watchdog counts from the last)
            "damped_after_periods": after_fault - late if after_fault is not None else None,
            "damped_after_fault_periods": after_fault, "commands_after_the_fault": late,
            "command_ages_at_trip": seen.get("ages"),
            "state": core.state.name, "reasons": reasons,
            "named": _named(fault, target, reasons, bridge, silent, seen),
            "silent_controllers": silent,
            "disabled_at_end": (not any(d.enabled for d in emulator.devices.values())) if damping
            else core.state is State.ACTIVE,
            "others_alive": all(p.poll() is None for n, p in procs.items() if n != target),
            "clamped": sum(core.safety.clamped.values()), "clamped_from": dict(core.safety.clamped_from),
            "commands_beyond_limits_at_motors": beyond,
            "commands_rejected": bridge.rejected[JOINT_COMMANDS] - rejected_before,
            "last_rejection": bridge.last_rejection.get(JOINT_COMMANDS, ""),
            "fell": bridge.sim.torso_height() < 0.35,
        })
        if fault == "kill":
            row.update(_rejoin(spin, bridge, procs, target, domain, logs[target]))
        return row
    finally:
        stop([p for p in procs.values() if p.poll() is None], grace_s=10.0)
        files.close()
        core.close()  # as the bridge's destroy_node does: every motor disabled, buses closed
        emulator.stop()


def _named(fault: str, target: str, reasons: list[str], bridge, silent: str, seen: dict) -> bool:
    """Whether the bridge's /diagnostics names ``target``: a bad command source in a reason (the watchdog's
    "last from"), in its latest refusal or among the sources of its clamps; a dead or hung one among the
    silent controllers, in a reason, or as the source whose commands stopped when the watchdog tripped."""
    if any(target in r for r in reasons):
        return True
    if fault in COMMAND_FAULTS:
        return (target in bridge.last_rejection.get(JOINT_COMMANDS, "")
                or bridge.core.safety.clamped_from[target] > 0)
    return target in silent or seen.get("ages", {}).get(target, 0) >= 2


def _rejoin(spin, bridge, procs, target: str, domain: int, log) -> dict:
    """Start ``target`` again; how long until the bridge admits its commands, and whether the robot re-arms.
    Only the command publishers' admission is observable at the bridge; for the others, the bridge
    hearing their heartbeat again is the rejoin."""
    core = bridge.core
    if core.safety.energized:  # damping still running: let it end (robot time)
        spin.until(lambda: not core.safety.energized, 300.0, bridge)
    before = dict(bridge.gate.latest)
    t0 = time.monotonic()
    procs[target] = _start(target, domain, log)
    if target in bridge.gate.sources:
        joined = lambda: bridge.gate.latest.get(target, -1) > before.get(target, -1)  # noqa: E731
    else:
        joined = lambda: f"/{target}" in bridge.liveness.last and bridge.liveness.last[f"/{target}"] > t0  # noqa: E731
    rejoined = spin.until(joined, REJOIN_WAIT_S, bridge)
    rejoin_s = round(time.monotonic() - t0, 2) if rejoined else None
    # who publishes the commands as the bridge sees it (a dead predecessor's endpoint waits for its lease)
    publishers = [f"{i.node_name} {bytes(i.endpoint_gid).hex()[:24]}"
                  for i in bridge.get_publishers_info_by_topic(JOINT_COMMANDS)]
    rearmed, why = rearm(core, lambda cond, timeout_s: spin.until(cond, timeout_s, bridge))
    return {"rejoin_s": rejoin_s, "rearmed": rejoined and rearmed, "rearm_message": why,
            "refused_after_restart": dict(bridge.refused), "command_publishers_at_rejoin": publishers,
            "intruders_at_rejoin": list(bridge.intruders)}


RECORDER_KILL_AT_STEP = 3  # the recorder is killed once the trial has logged this many steps


def recorder_run(run: int, k: int, log_dir: Path, timeout_s: float = 900.0) -> dict:
    """SIGKILL of the recorder of a sim trial (``walker trial --json``, lockstep) after its
    RECORDER_KILL_AT_STEP-th step, plus 0.067 s of wall time per run (other phases): does the trial walk on
    to its end, does it say so, and does the bag read up to the fault?"""
    import tempfile

    from trials.report import summarize

    out = Path(tempfile.mkdtemp(prefix=f"recorder_{run}_", dir=log_dir)) / "trial"
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(_domain(k))}
    row: dict = {"fault": "kill", "target": "recorder", "run": run}
    proc = subprocess.Popen([sys.executable, "-m", "trials.cli", "trial", "--speed", "0.3", "--duration", "6",
                             "--json", "--out", str(out)], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        steps = 0
        for line in proc.stderr:  # the trial's progress: one line a step
            steps += line.startswith("[walker] step ")
            if steps >= RECORDER_KILL_AT_STEP:
                break
        time.sleep(PHASE_STEP_S * run)  # the fault's phase: part of the fault's definition, not a wait
        from walker_ros.processes import descendants

        recorders = [p for p in descendants(proc.pid)
                     if b"trials.recorder" in Path(f"/proc/{p}/cmdline").read_bytes()]
        if len(recorders) != 1:
            state = "running" if proc.poll() is None else f"exit {proc.returncode}"
            return {**row, "error": f"found {len(recorders)} recorder processes after {steps} steps (the "
                                    f"trial: {state})"}
        os.kill(recorders[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=timeout_s)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    try:
        report = json.loads(stdout)
    except json.JSONDecodeError:
        return {**row, "error": f"exit {proc.returncode}: no JSON: {stderr[-500:]}"}
    try:
        summary, _ = summarize(out / "bag")
        bag = {"readable": True, "steps": summary["step_count"]}
    except Exception as err:  # noqa: BLE001 - the figure is whether it reads at all
        bag = {"readable": False, "error": str(err)[:200]}
    bridge = report.get("diagnostics", {}).get("/sim_bridge", {})
    return {**row, "exit": proc.returncode, "trial_steps": len(report.get("steps", [])),
            "fell": report.get("fell"), "walked_to_the_end": report.get("sim_s", 0.0) >= 6.0 - 1e-3,
            "named": "recorder" in bridge.get("observers not waited for", ""),
            "logged": "the recorder exited with status -9" in stderr,
            "recording_lost": report.get("recording_lost"), "bag": bag,
            "observer_timeouts": bridge.get("observer timeouts"),
            "others_alive": report.get("sim_s", 0.0) >= 6.0 - 1e-3 and not report.get("fell")}


def _domain(k: int) -> int:
    """The k-th repetition's ROS domain, 10..39: outside the test runs' domains (conftest: 100..199),
    test_can_in_the_loop's (200..231) and CI's own (77); Fast DDS takes domains up to 232. A repetition
    never shares one with the one before: a SIGKILLed controller's endpoints outlive it by the DDS lease,
    and the bridge refuses the commands of a name held by two publishers."""
    return 10 + k % 30


def run_one(fault: str, target: str, run: int, k: int, log_dir: Path, timeout_s: float = 900.0) -> dict:
    """One repetition in a process (and process group) of its own; its JSON row."""
    err_path = log_dir / f"repetition_{fault}_{target}_{run}.log"
    with open(err_path, "w") as err:
        proc = subprocess.Popen([sys.executable, __file__, "--repetition", fault, target, str(run),
                                 str(_domain(k)), str(log_dir)], cwd=ROOT, stdout=subprocess.PIPE, stderr=err,
                                text=True, start_new_session=True)
        try:
            out, _ = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            out = ""
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    try:
        return json.loads(out.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        tail = "\n".join(err_path.read_text().splitlines()[-20:])
        return {"fault": fault, "target": target, "run": run, "error": f"exit {proc.returncode}: {tail}"}


def worst(rows: list[dict]) -> dict:
    """The worst case of one fault and target: the latest damping, every flag that failed once."""
    ok = [r for r in rows if "error" not in r]
    if rows and rows[0]["target"] == "recorder":
        return {"runs": len(rows), "errors": len(rows) - len(ok),
                "walked_to_the_end_all": all(r["walked_to_the_end"] and not r["fell"] for r in ok),
                "named_all": all(r["named"] for r in ok), "logged_all": all(r["logged"] for r in ok),
                "recording_lost_all": all(r.get("recording_lost") for r in ok),
                "bag_readable_all": all(r["bag"]["readable"] for r in ok),
                "fewest_steps_in_bag": min((r["bag"].get("steps", 0) for r in ok), default=None),
                "exit_codes": sorted({r["exit"] for r in ok})}
    damped = [r["damped_after_periods"] for r in ok if r["damped_after_periods"] is not None]
    rejoin = [r["rejoin_s"] for r in ok if r.get("rejoin_s") is not None]
    return {"runs": len(rows), "errors": len(rows) - len(ok),
            "damped_runs": len(damped), "worst_damped_after_periods": max(damped) if damped else None,
            "states": sorted({r["state"] for r in ok}), "named_all": all(r["named"] for r in ok),
            "disabled_all": all(r["disabled_at_end"] for r in ok),
            "others_alive_all": all(r["others_alive"] for r in ok), "clamped": sum(r["clamped"] for r in ok),
            "fell": sum(r["fell"] for r in ok),
            **({"worst_rejoin_s": max(rejoin) if rejoin else None, "rejoined": len(rejoin),
                "rearmed_all": all(r.get("rearmed") for r in ok)}
               if any("rejoin_s" in r for r in ok) else {})}


def applies(fault: str, target: str) -> bool:
    """The recorder is only killed; only a command source can send bad commands."""
    if fault in COMMAND_FAULTS:
        return target in COMMAND_SOURCES
    return target != "recorder" or fault == "kill"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=10, help="runs per fault and controller (default 10)")
    p.add_argument("--faults", nargs="+", choices=FAULTS, default=list(FAULTS), help="default: all")
    p.add_argument("--nodes", nargs="+", choices=(*CONTROLLERS, "recorder"),
                   default=[*CONTROLLERS, "recorder"],
                   help="default: all five controllers and the recorder (of a sim trial; killed only); the "
                        "command faults hit the two command sources")
    p.add_argument("--out", type=Path, help="keep the logs here (default: a temporary directory)")
    p.add_argument("--first-domain", type=int, default=0, metavar="K",
                   help="start at the K-th of the bench's 30 ROS domains (10..39; default 0): benches run "
                        "one after the other must not share one (_domain)")
    p.add_argument("--json", action="store_true", help="only the JSON on stdout")
    args = p.parse_args()
    import tempfile

    from walker_ros.processes import remove_orphan_shm, shm_files

    rows: list[dict] = []
    shm_before = shm_files()
    with tempfile.TemporaryDirectory() as tmp:
        log_dir = args.out or Path(tmp)
        log_dir.mkdir(parents=True, exist_ok=True)
        try:
            k = args.first_domain
            for fault in args.faults:
                for target in args.nodes:
                    if not applies(fault, target):
                        continue
                    for run in range(args.runs):
                        row = (recorder_run(run, k, log_dir) if target == "recorder"
                               else run_one(fault, target, run, k, log_dir))
                        k += 1
                        rows.append(row)
                        print(json.dumps(row), file=sys.stderr, flush=True)
        finally:
            remove_orphan_shm(shm_before)
    table = {f"{f} {t}": worst([r for r in rows if r["fault"] == f and r["target"] == t])
             for f in args.faults for t in args.nodes if applies(f, t)}
    doc = {"benchmark": "fault_matrix", "runs": rows, "worst": table}
    if args.json:
        print(json.dumps(doc))
    else:
        for name, w in table.items():
            print(f"{name:32s} {json.dumps(w)}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--repetition":
        from walker_ros.processes import exit_with_result

        fault, target, run, domain, log_dir = sys.argv[2:7]
        exit_with_result(lambda: repetition(fault, target, int(run), int(domain), Path(log_dir)))
    sys.exit(main())
