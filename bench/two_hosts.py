"""Bench and CI check (issue 20 item 5): the graph split across two machines -- "robot" runs the bridge,
"workstation" the controllers, the trial's monitor and its recorder -- made here as two Linux network
namespaces of this run's own, joined by a veth pair with addresses of its own (``10.213.K.1/30`` the robot,
``.2`` the workstation). Both ends of the pair are inside the namespaces: nothing of it passes the machine's
own interfaces, routes or netfilter (the CI's loopback guard stays on and counts nothing of it).

DDS discovery is restricted to the link with ROS 2 Jazzy's own variables, the profile README "Robot and
workstation" gives to copy: on each host ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (rmw_fastrtps: no
multicast locator, discovery sent only to the initial peers) and ``ROS_STATIC_PEERS=<the other host>``
(added to those initial peers: unicast discovery to that address, and to 127.0.0.1 for the host's own
processes). The data then flows over UDP on the link (Fast DDS's shared memory is only for participants of
one host: a link cut below silences it).

Checks (``--checks``, default all but ``latency``):

* ``lockstep``: ``walker trial`` (separate processes, recorded, with its report) on the workstation, its
  sim bridge on the robot (``--bridge-wrap``), and the same trial on one host's loopback: every step's
  figures must be equal -- a lockstep trial does not depend on how its messages travel (``--reference
  batch``: against trials.batch instead, within 1e-9, which saves the second trial).
* ``realtime``: ``walker trial --realtime --composed --control-period 0.002`` across the link (the five
  controllers in one process on the workstation, the bridge on the robot): it must walk, unfallen; the
  bridge's own latency figures (periods from a sample to its command) are printed.
* ``rogue``, ``cut``: the emulated robot's hardware bridge in a process on the robot (this script, again,
  ``--robot-side``, one for each check) at 500 Hz, the composed controllers on the workstation; the robot
  is armed and walks.
  In lockstep with a 0.25 s lockstep timeout, not in realtime: on this 2-core machine the emulated robot
  does not keep a realtime 500 Hz even on one host (its bus cycle waits for the in-process emulator's
  replies: 2267 overruns in 1977 cycles, and at 250 Hz 591 in 1322 and a fall at 0.65 s; `walker trial
  --robot can-emulated --realtime --composed --control-period 0.004`, 2026-12-21); with the timeout a
  period whose commands do not come in time is a missed period, as a deadline missed in realtime, and the
  watchdog counts those.

  ``rogue``: a node named ``rogue`` on the workstation publishes ``/joint_commands`` (as
  ``swing_generator``): the bridge must refuse every command while it is on the graph, name it, and damp;
  once it has gone the robot must re-arm. ``cut``: the link down for 1 s of wall time: the joints must be
  damped within 2 periods of the last command taken (``damped_after_periods``; the periods from the cut
  itself are beside it); once the link is back the robot must re-arm and its commands be taken again.
* ``latency``: bench/bench_graph_latency.py on the robot, the graph (and the floor's two relays) on the
  workstation (``--graph-wrap``), against the same bench with everything on the robot's loopback, in turn:
  p50 / p99 sensor -> command latency across the link and on loopback.

Needs root (``ip netns``, veth), Debian's iproute2. The namespaces (and with them the pair) are deleted on
the way out, also after a failure; every process is stopped by its PID.

    python bench/two_hosts.py [--checks lockstep realtime rogue cut latency] [--duration 4]
                              [--latency-duration 20] [--rates 500 1000] [--out DIR] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # DDS stays on this machine (or link)

CHECKS = ("lockstep", "realtime", "rogue", "cut", "latency")
DEFAULT_CHECKS = ("lockstep", "realtime", "rogue", "cut")
PERIOD_S = 0.002  # the robot-side checks' bus cycle: the hardware bridge's default, 500 Hz
#: the robot-side checks run the emulated robot in lockstep (the module docstring says why): a period whose
#: commands have not come within this (wall) is a missed period, as a realtime deadline missed
LOCKSTEP_TIMEOUT_S = 0.25
CUT_S = 1.0  # wall: the link is down this long
WALK_BEFORE_S = 1.0  # the robot's time walked before a fault
#: the step figures of a trial that must be equal across the link and on loopback (lockstep)
STEP_FIGURES = ("index", "t", "midstance_speed", "step_length", "period")


def log(msg: str) -> None:
    print(f"[two_hosts] {msg}", file=sys.stderr, flush=True)


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


class Link:
    """Two network namespaces, ``robot`` and ``workstation``, joined by a veth pair: made on entry,
    deleted (with the pair) on exit."""

    def __init__(self, k: int | None = None):
        k = os.getpid() % 250 if k is None else k
        tag = f"iw{os.getpid() % 100000}"
        self.ns = {"robot": f"{tag}r", "workstation": f"{tag}w"}
        self.dev = {"robot": f"{tag}r0", "workstation": f"{tag}w0"}
        self.ip = {"robot": f"10.213.{k}.1", "workstation": f"10.213.{k}.2"}

    def __enter__(self) -> Link:
        try:
            for ns in self.ns.values():
                _ip("netns", "add", ns)
            _ip("link", "add", self.dev["robot"], "type", "veth", "peer", "name", self.dev["workstation"])
            for host, ns in self.ns.items():
                _ip("link", "set", self.dev[host], "netns", ns)
                _ip("-n", ns, "addr", "add", f"{self.ip[host]}/30", "dev", self.dev[host])
                _ip("-n", ns, "link", "set", "lo", "up")
                _ip("-n", ns, "link", "set", self.dev[host], "up")
        except subprocess.CalledProcessError as err:
            self.__exit__(None, None, None)
            raise RuntimeError(f"making the link: {' '.join(err.cmd)}: {err.stderr.strip()}") from None
        return self

    def __exit__(self, *exc) -> None:
        for ns in self.ns.values():  # deleting a namespace deletes its end of the pair, and so the pair
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        # a pair made but not yet moved (a failure half way) is still here: gone too (absent: a no-op error)
        subprocess.run(["ip", "link", "del", self.dev["robot"]], capture_output=True)

    def peer(self, host: str) -> str:
        return self.ip["workstation" if host == "robot" else "robot"]

    def wrap(self, host: str) -> list[str]:
        """The command prefix that runs a process on ``host``: in its namespace, discovering the other."""
        return ["ip", "netns", "exec", self.ns[host], "env", "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST",
                f"ROS_STATIC_PEERS={self.peer(host)}"]


def usable() -> str:
    """Why this machine cannot make the link ("" : it can)."""
    if shutil.which("ip") is None:
        return "no `ip` (Debian's iproute2)"
    if os.geteuid() != 0:
        return "not root: `ip netns add` needs CAP_SYS_ADMIN and CAP_NET_ADMIN"
    return ""


def _run(cmd: list[str], log_path: Path, timeout_s: float) -> tuple[int, str]:
    """``cmd``'s exit status and stdout; its stderr into ``log_path``. Stopped by its PID on a timeout."""
    from walker_ros.processes import python_env, stop

    with log_path.open("w") as err:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=python_env(), stdout=subprocess.PIPE, stderr=err,
                                text=True)
        try:
            out, _ = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            stop([proc], grace_s=20.0)
            raise RuntimeError(f"{' '.join(cmd[:8])} ...: no result within {timeout_s:.0f} s ({log_path})") \
                from None
    return proc.returncode, out


def _trial(link: Link | None, out: Path, extra: list[str], timeout_s: float = 600.0) -> dict:
    """``walker trial --json`` on the workstation with its bridge on the robot (``link``), or on this
    host's loopback (None)."""
    cmd = [sys.executable, "-m", "trials.cli", "trial", "--json", "--out", str(out), *extra]
    if link is not None:
        cmd = [*link.wrap("workstation"), *cmd, "--bridge-wrap", shlex.join(link.wrap("robot"))]
    rc, stdout = _run(cmd, out.with_suffix(".log"), timeout_s)
    if rc != 0:
        raise RuntimeError(f"walker trial exited {rc} ({out.with_suffix('.log')})")
    return json.loads(stdout)


def _steps(doc: dict) -> list[dict]:
    return [{k: s.get(k) for k in STEP_FIGURES} for s in doc["steps"]]


def _batch_steps(duration_s: float) -> list[dict]:
    """The same trial's steps without ROS (trials.batch: the graph's lockstep runs the same code, its
    figures equal to ~1e-13, the batch's time a float sum of periods against the graph's integer stamps)."""
    from trials.batch import run_trial
    from trials.commands.common import walking_params

    _, robot, gait, swing, contact = walking_params()
    result = run_trial(robot, gait, swing, duration_s=duration_s, contact=contact)
    return [{k: s.as_dict().get(k) for k in STEP_FIGURES} for s in result.steps]


def _differ(a: dict, b: dict, tol: float) -> bool:
    return any(not (x == y or (isinstance(x, float) and isinstance(y, float) and abs(x - y) <= tol))
               for x, y in ((a[k], b[k]) for k in STEP_FIGURES))


def check_lockstep(link: Link, out: Path, duration_s: float, reference: str = "graph") -> dict:
    """``reference``: ``graph``, the same trial on one host's loopback (equal exactly), or ``batch``
    (trials.batch, equal within 1e-9; no second graph trial)."""
    args = ["--duration", str(duration_s)]
    across = _trial(link, out / "lockstep_link", args)
    a = _steps(across)
    if reference == "graph":
        loop = _trial(None, out / "lockstep_loopback", args)
        b, tol, ref_wall = _steps(loop), 0.0, loop.get("walk_wall_s")
    else:
        b, tol, ref_wall = _batch_steps(duration_s), 1e-9, None
    differences = [{"link": x, reference: y} for x, y in zip(a, b, strict=False) if _differ(x, y, tol)]
    equal = len(a) == len(b) and not differences
    return {"ok": equal and not across["fell"] and len(a) >= 3, "reference": reference, "tolerance": tol,
            "steps": len(a), "reference_steps": len(b), "equal": equal, "fell": across["fell"],
            "walk_wall_s": across.get("walk_wall_s"), "reference_walk_wall_s": ref_wall,
            "midstance_speeds": [s["midstance_speed"] for s in a], "first_difference": differences[:1]}


def check_realtime(link: Link, out: Path, duration_s: float) -> dict:
    doc = _trial(link, out / "realtime_link", ["--duration", str(max(duration_s, 4.0)), "--realtime",
                                               "--composed", "--control-period", str(PERIOD_S)])
    bridge = doc.get("diagnostics", {}).get("/sim_bridge", {})
    speeds = [s["midstance_speed"] for s in doc["steps"] if s.get("midstance_speed") is not None]
    return {"ok": not doc["fell"] and len(speeds) >= 3, "fell": doc["fell"],
            "fall_reason": doc["fall_reason"], "steps": len(speeds), "midstance_speeds": speeds,
            "bridge_periods": bridge.get("steps"),
            **{k: bridge.get(k) for k in ("latency p50 periods", "latency p99 periods", "samples skipped",
                                          "commands applied")}}


def check_latency(link: Link, out: Path, duration_s: float, rates: list[float]) -> dict:
    """bench_graph_latency on the robot: the graph across the link, then on the robot's loopback."""
    bench = [sys.executable, str(ROOT / "bench" / "bench_graph_latency.py"), "--duration", str(duration_s),
             "--rates", *map(str, rates), "--modes", "floor", "separate", "composed", "--json"]
    rows = {}
    for where, wrap in (("link", ["--graph-wrap", shlex.join(link.wrap("workstation"))]), ("loopback", [])):
        rc, stdout = _run([*link.wrap("robot"), *bench, *wrap], out / f"latency_{where}.log", 3600.0)
        if rc != 0:
            raise RuntimeError(f"bench_graph_latency ({where}) exited {rc}")
        rows[where] = json.loads(stdout)["results"]
    keys = ("p50_ms", "p99_ms", "late_pct", "lost_pct")
    table = [{"mode": a["mode"], "rate_hz": a.get("rate_hz"),
              **{f"link_{k}": a.get(k) for k in keys}, **{f"loopback_{k}": b.get(k) for k in keys}}
             for a, b in zip(rows["link"], rows["loopback"], strict=True)]
    return {"ok": all(r["link_p50_ms"] is not None for r in table), "table": table}


# --------------------------------------------------------------------------------------------- robot side
ROGUE = """
import rclpy
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState
from msgs_py.topics import CONTROL_QOS, JOINT_COMMANDS
rclpy.init()
node = rclpy.create_node("rogue")
pub = node.create_publisher(JointState, JOINT_COMMANDS, CONTROL_QOS)
def send():
    msg = JointState(name=["left_hip"], effort=[0.0])
    msg.header.frame_id = "swing_generator"  # it claims to be an allowlisted source
    pub.publish(msg)
node.create_timer(0.01, send)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""


def robot_side(checks: list[str], ws_wrap: list[str], dev: str, log_dir: Path) -> dict:
    """On the robot: the emulated robot's hardware bridge in this process (PERIOD_S, lockstep with
    LOCKSTEP_TIMEOUT_S), the composed controllers on the workstation (``ws_wrap``); armed, walking, then
    each of ``checks``."""
    import rclpy
    from fault_matrix import Spinner, rearm  # this folder's: a private context, a wait turning the bridge
    from rclpy.parameter import Parameter

    from hardware_bridge.bridge_node import HardwareBridge
    from walker_ros.processes import ProcessGroup, python_env

    spin = Spinner(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    params = {"emulate": True, "mode": "lockstep", "lockstep_timeout_s": LOCKSTEP_TIMEOUT_S,
              "control_period_s": PERIOD_S, "use_sim_time": True}  # can.yaml's arm ramp
    bridge = HardwareBridge(context=spin.context, parameter_overrides=[Parameter(k, value=v)
                                                                       for k, v in params.items()])
    spin.executor.add_node(bridge)
    core, gate = bridge.core, bridge.gate
    sources = bridge.params.allowlist
    period_ns = gate.period_ns

    def until(cond, timeout_s: float) -> bool:
        return spin.until(cond, timeout_s, bridge)

    def fresh_commands(n_periods: int):
        """A condition: every source has sent commands ``n_periods`` periods newer than now's."""
        latest = dict(gate.latest)
        return lambda: all(gate.latest.get(s, -1) >= latest.get(s, -1) + n_periods * period_ns
                           for s in sources)

    logs = contextlib.ExitStack()

    def arm_and_walk() -> tuple[bool, str]:
        return rearm(core, until)

    out: dict = {}
    try:
        with ProcessGroup(grace_s=20.0) as group:
            graph_log = logs.enter_context((log_dir / f"robot_side_{'_'.join(checks)}_graph.log").open("w"))
            group.start([*ws_wrap, sys.executable, "-m", "trials.cli", "graph", "--composed", "--lockstep",
                         "--ros-args", "-p", "use_sim_time:=true", "-p", "target_speed_mps:=0.3"],
                        env=python_env(), stdout=graph_log, stderr=subprocess.STDOUT)
            if not until(lambda: all(s in gate.latest for s in sources), 120.0):
                return {"error": f"no commands from {', '.join(s for s in sources if s not in gate.latest)} "
                                 "across the link within 120 s"}
            ok, why = arm_and_walk()
            if not ok:
                return {"error": f"the first arm: {why}"}
            for check in checks:
                if check == "rogue":
                    out["rogue"] = _rogue(group, ws_wrap, bridge, until, arm_and_walk, log_dir)
                elif check == "cut":
                    out["cut"] = _cut(dev, bridge, until, fresh_commands, arm_and_walk)
    finally:
        logs.close()
        bridge.destroy_node()  # every motor disabled, the buses closed, the emulator stopped
        rclpy.try_shutdown(context=spin.context)
    return out


def _rogue(group, ws_wrap, bridge, until, arm_and_walk, log_dir: Path) -> dict:
    from hardware_bridge.safety import State
    from walker_ros.processes import python_env

    core = bridge.core
    if core.state not in (State.ARMED, State.ACTIVE):
        return {"ok": False, "error": f"not armed before the rogue: {core.state.name} {core.safety.reason}"}
    with (log_dir / "robot_side_rogue.log").open("w") as rogue_log:
        rogue = group.start([*ws_wrap, sys.executable, "-c", ROGUE], env=python_env(), stdout=rogue_log,
                            stderr=subprocess.STDOUT)
        seen = until(lambda: any("rogue" in who for who in [*bridge.intruders, *bridge.refused]), 60.0)
        damped = until(lambda: core.state not in (State.ARMED, State.ACTIVE), 10.0) \
            and "watchdog" in core.safety.reason  # the refusal's: no command taken
        row = {"refused": dict(bridge.refused), "intruders": list(bridge.intruders), "named": seen,
               "damped": damped, "reason": core.safety.reason}
        group.stop([rogue])
    gone = until(lambda: not bridge.intruders, 60.0)
    rearmed, why = arm_and_walk() if gone else (False, "the rogue is still on the graph")
    return {**row, "ok": seen and damped and rearmed, "gone": gone, "rearmed": rearmed, "rearm_message": why}


def _cut(dev: str, bridge, until, fresh_commands, arm_and_walk) -> dict:
    from hardware_bridge.safety import State

    core, emulator, gate = bridge.core, bridge.emulator, bridge.gate
    start = emulator.cycles
    until(lambda: emulator.cycles >= start + WALK_BEFORE_S / PERIOD_S, 30.0)
    if core.state is not State.ACTIVE:
        return {"ok": False, "error": f"not walking before the cut: {core.state.name} {core.safety.reason}"}
    emulator.damping_cycle.clear()  # this fault's damping only
    cut_cycle, latest_at_cut = emulator.cycles, dict(gate.latest)
    _ip("link", "set", "dev", dev, "down")
    try:
        until(lambda: False, CUT_S)
    finally:
        _ip("link", "set", "dev", dev, "up")
    state_after, reason = core.state.name, core.safety.reason
    damping = dict(emulator.damping_cycle)
    after_cut = max(damping.values()) - cut_cycle if damping else None
    # commands already on their way at the cut were taken after it: the watchdog counts from the last
    late = max((gate.latest.get(s, -1) - latest_at_cut.get(s, -1)) // gate.period_ns for s in latest_at_cut)
    back = until(fresh_commands(10), 60.0)
    rearmed, why = arm_and_walk() if back else (False, "no commands across the link after it came back")
    damped_after = after_cut - late if after_cut is not None else None
    return {"ok": damped_after is not None and damped_after <= 2 and rearmed,
            "damped_after_periods": damped_after, "damped_after_cut_periods": after_cut,
            "commands_after_the_cut": late, "state_after": state_after, "reason": reason,
            "commands_back": back, "rearmed": rearmed, "rearm_message": why}


def check_robot_side(link: Link, out: Path, checks: list[str]) -> dict:
    cmd = [*link.wrap("robot"), sys.executable, str(Path(__file__).resolve()), "--robot-side",
           "--checks", *checks, "--ws-wrap", shlex.join(link.wrap("workstation")), "--dev", link.dev["robot"],
           "--out", str(out)]
    log_path = out / f"robot_side_{'_'.join(checks)}.log"
    rc, stdout = _run(cmd, log_path, 900.0)
    if rc != 0:
        raise RuntimeError(f"the robot side exited {rc} ({log_path})")
    doc = json.loads(stdout)
    if "error" in doc:
        raise RuntimeError(f"the robot side: {doc['error']}")
    return doc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checks", nargs="+", choices=CHECKS, default=list(DEFAULT_CHECKS))
    ap.add_argument("--duration", type=float, default=4.0, help="sim seconds of each trial (default 4)")
    ap.add_argument("--reference", choices=("graph", "batch"), default="graph",
                    help="lockstep: the trial the one across the link must equal -- the same on one host's "
                         "loopback (exactly), or trials.batch (within 1e-9) (default: graph)")
    ap.add_argument("--latency-duration", type=float, default=20.0,
                    help="latency: measured seconds per case (default 20)")
    ap.add_argument("--rates", type=float, nargs="+", default=[500.0, 1000.0], help="latency: rates, Hz")
    ap.add_argument("--out", type=Path, help="trial directories and logs (default: a temporary directory)")
    ap.add_argument("--json", action="store_true", help="print only the JSON document on stdout")
    ap.add_argument("--robot-side", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--ws-wrap", default="", help=argparse.SUPPRESS)
    ap.add_argument("--dev", default="", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.robot_side:
        print(json.dumps(robot_side(args.checks, shlex.split(args.ws_wrap), args.dev, args.out)))
        return 0
    why = usable()
    if why:
        print(f"two_hosts: cannot make the link: {why}", file=sys.stderr)
        return 2
    out = args.out or Path(tempfile.mkdtemp(prefix="two_hosts_"))
    out.mkdir(parents=True, exist_ok=True)
    doc: dict = {"benchmark": "two_hosts", "out": str(out), "checks": {}}
    with Link() as link:
        doc["link"] = {"robot": link.ip["robot"], "workstation": link.ip["workstation"],
                       "namespaces": link.ns, "discovery": "LOCALHOST + ROS_STATIC_PEERS (the other host)"}
        log(f"link up: robot {link.ns['robot']} {link.ip['robot']} <-> workstation {link.ns['workstation']} "
            f"{link.ip['workstation']}")
        for check in args.checks:
            log(f"{check} ...")
            if check in ("rogue", "cut"):  # each with a robot of its own: the last one fell while damped
                rows = check_robot_side(link, out, [check])
            elif check == "lockstep":
                rows = {check: check_lockstep(link, out, args.duration, args.reference)}
            elif check == "realtime":
                rows = {check: check_realtime(link, out, args.duration)}
            else:
                rows = {check: check_latency(link, out, args.latency_duration, args.rates)}
            doc["checks"].update(rows)
            for name, row in rows.items():
                log(f"{name}: {json.dumps(row)}")
    doc["ok"] = all(row.get("ok") for row in doc["checks"].values())
    if args.json:
        print(json.dumps(doc))
    return 0 if doc["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
