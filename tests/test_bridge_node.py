"""sim_bridge node: the lockstep (one period per answered sample, a one-period actuation delay), its
timeout, rejection of malformed commands, the services, falls, realtime mode, parameter refusal.

In-process tests drive the bridge's own loop (``SimBridge.spin_once``) on the probe's executor; a fake
controller on the probe node answers ``/joint_states`` as kick_controller and swing_generator. Wall time
is only ever a failure bound, never a pass condition: that the bridge does NOT step is checked once it has
shown it went round its loop waiting (it republished its sample, it looked at the gate, its timer fired).
"""

import math
import signal
import subprocess
import sys

import pytest
from conftest import stop_process
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from walker_interfaces.srv import Push as PushSrv

from msgs_py.joints import JointCommand, decode_joint_state, encode_joint_command
from msgs_py.topics import CLOCK, CONTROL_QOS, JOINT_COMMANDS, JOINT_STATES, ODOM, TOPIC_QOS
from sim_bridge.bridge_node import SimBridge
from walker_config import ParamError
from walker_ros.bridge import BridgeParams

PERIOD = 0.001
SOURCES = ("kick_controller", "swing_generator")
DEEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)


def ns(sample):
    return sample.stamp_sec * 1_000_000_000 + sample.stamp_nanosec


class Harness:
    """The bridge under test, a fake controller answering its samples, and what came back."""

    def __init__(self, ros, **params):
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.ros = ros
        self.bridge = ros.add(SimBridge(context=ros.context, parameter_overrides=overrides))
        node = ros.node
        self.samples = {}  # stamp ns -> JointSample (the last one of that stamp)
        self.order = []  # stamps in arrival order (republished ones repeated)
        self.clock = []
        self.odom = []
        self.answer = dict.fromkeys(SOURCES, False)  # which fake sources answer
        self.hold = False  # True: answer only the stamps in self.release
        self.release = set()
        self.answered = {s: set() for s in SOURCES}
        self.hip_effort = {}  # stamp ns -> left_hip effort sent in the answer to that sample
        self.pubs = {s: node.create_publisher(JointState, JOINT_COMMANDS, CONTROL_QOS) for s in SOURCES}
        self.raw = node.create_publisher(JointState, JOINT_COMMANDS, CONTROL_QOS)  # a lockstep bridge reads
        # its commands reliably: a best-effort publisher would not match
        node.create_subscription(JointState, JOINT_STATES, self._on_sample, DEEP)
        node.create_subscription(Clock, CLOCK, lambda m: self.clock.append(
            m.clock.sec + m.clock.nanosec * 1e-9), TOPIC_QOS[CLOCK])
        node.create_subscription(Odometry, ODOM, self.odom.append, DEEP)
        assert self.spin_until(lambda: self.bridge.count_subscribers(JOINT_STATES) >= 1
                               and all(p.get_subscription_count() for p in self.pubs.values()))

    def _on_sample(self, msg):
        s = decode_joint_state(msg)
        t = ns(s)
        self.samples[t] = s
        self.order.append(t)
        self.answer_pending()

    def answer_pending(self):
        for t, s in sorted(self.samples.items()):
            if self.hold and t not in self.release:
                continue
            for source in SOURCES:
                if not self.answer[source] or t in self.answered[source]:
                    continue
                self.answered[source].add(t)
                if source == "swing_generator":
                    effort = round(t * 1e-9 % 0.1, 6)  # 0.001 N*m per ms of sim time: names the sample
                    self.hip_effort[t] = effort
                    cmd = JointCommand(s.stamp_sec, s.stamp_nanosec, effort={"left_hip": effort,
                                                                             "right_hip": 0.0},
                                       source=source)
                else:
                    cmd = JointCommand(s.stamp_sec, s.stamp_nanosec, velocity={"left_leg": 0.0,
                                                                               "right_leg": 0.0},
                                       source=source)
                self.pubs[source].publish(encode_joint_command(cmd))

    def odom_at(self, t_s, since=0):
        """The /odom message stamped ``t_s`` (to the control period), among those from index ``since``."""
        want = round(t_s / PERIOD)
        for o in reversed(self.odom[since:]):
            if round((o.header.stamp.sec + o.header.stamp.nanosec * 1e-9) / PERIOD) == want:
                return o
        return None

    def spin_until(self, cond, timeout=10.0):
        return self.ros.spin_until(cond, timeout, bridge=self.bridge)

    def republished(self, times=3):
        """Wait until the sample the bridge published last has come ``times`` more times: it went round its
        loop waiting (it republishes only then: at start-up for a source, or paused). False if it stepped
        instead."""
        stamp = self.bridge.gate.cur_ns
        seen = self.order.count(stamp)
        return self.spin_until(lambda: self.order.count(stamp) >= seen + times)

    def call(self, srv_type, name, request):
        client = self.ros.node.create_client(srv_type, f"/sim_bridge/{name}")
        assert self.spin_until(client.service_is_ready)
        future = client.call_async(request)
        assert self.spin_until(future.done)
        self.ros.node.destroy_client(client)
        return future.result()

    def start(self):
        """Both sources answer every sample; wait for the bridge to run."""
        self.answer.update(dict.fromkeys(SOURCES, True))
        self.answer_pending()
        assert self.spin_until(lambda: self.bridge.steps >= 5)


@pytest.fixture
def harness(ros):
    made = []

    def make(**params):
        made.append(Harness(ros, **params))
        return made[-1]

    return make


def test_lockstep_waits_and_advances_one_period_per_answered_sample(harness):
    h = harness(lockstep_timeout_s=60.0, start_push_n=0.0)  # the timeout must never fire here
    bridge = h.bridge
    assert h.spin_until(lambda: len(h.order) >= 3)  # sample 0, republished while the graph comes up
    assert set(h.order) == {0} and bridge.steps == 0 and set(h.clock) == {0.0}
    h.hold = True
    h.release = {0}
    h.answer["kick_controller"] = True
    h.answer_pending()
    assert h.spin_until(lambda: bridge.gate.missing == ("swing_generator",))
    assert h.republished()  # it goes round its loop with kick_controller's answer ...
    assert bridge.steps == 0  # ... and waits: one source is not enough
    h.answer["swing_generator"] = True
    h.answer_pending()
    # the answer to sample 0 releases the first period (no commands yet) and the second (sample 0's)
    assert h.spin_until(lambda: bridge.steps == 2)
    for k in range(1, 21):  # from now on: exactly one period per answered sample
        latest = round((k + 1) * PERIOD * 1e9)
        assert h.spin_until(lambda latest=latest: max(h.samples) == latest and h.clock
                            and round(h.clock[-1] * 1e9) == latest)
        # since the step it has looked at the gate and found no answer to the sample before
        assert h.spin_until(lambda: set(bridge.gate.missing) == set(SOURCES))
        assert bridge.steps == k + 1 and max(h.samples) == latest  # and no further without an answer
        h.release.add(round(k * PERIOD * 1e9))
        h.answer_pending()
        assert h.spin_until(lambda k=k: bridge.steps == k + 2)
    assert bridge.gate.timeouts == 0 and bridge.rejected[JOINT_COMMANDS] == 0 and not bridge.gate.skipped
    stamps = sorted(h.samples)
    assert stamps == [round(k * PERIOD * 1e9) for k in range(len(stamps))]
    # the one-period actuation delay: the command answering sample k acts during period k + 1, so the
    # hip force measured in sample k + 2 is the one commanded in the answer to sample k
    assert h.samples[stamps[1]].effort["left_hip"] == 0.0  # period 0 ran without commands
    for k in range(len(stamps) - 2):
        assert h.samples[stamps[k + 2]].effort["left_hip"] == pytest.approx(h.hip_effort[stamps[k]])
    values = bridge.diagnostic_values()
    assert values["latency p50 periods"] in ("0", "1") and int(values["latency p99 periods"]) <= 1


def test_timeout_steps_with_the_held_commands_and_counts(harness):
    h = harness(lockstep_timeout_s=0.1, start_push_n=0.0)
    h.answer.update(dict.fromkeys(SOURCES, True))
    h.answer_pending()
    assert h.spin_until(lambda: h.bridge.steps >= 2)
    h.answer["swing_generator"] = False  # swing_generator goes quiet
    assert h.spin_until(lambda: h.bridge.gate.timeouts >= 3, timeout=15.0)
    assert h.bridge.gate.missing == ("swing_generator",)
    assert h.bridge.steps >= 5 and h.clock[-1] >= 4 * PERIOD - 1e-9
    values = h.bridge.diagnostic_values()
    assert int(values["lockstep timeouts"]) >= 3 and values["waiting now for"] == "swing_generator"
    assert h.bridge.diagnostic_status().level == DiagnosticStatus.WARN
    last = h.hip_effort[max(h.hip_effort)]  # the held hip command keeps acting
    assert h.samples[max(h.samples)].effort["left_hip"] == pytest.approx(last)


def test_a_composed_bridge_does_not_watch_the_heartbeats_of_its_own_process(harness):
    """Controllers composed with the bridge live as long as it does; their /diagnostics are not watched
    (their status waits on the executor that the running bridge turns one event per 5 ms: on a loaded
    machine they read as silent)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from walker_ros.intra import IntraProcess

    h = harness(start_push_n=0.0)
    bus = IntraProcess()
    bus.announce("/walker/phase", "phase_detector")
    h.bridge.intra_process = bus
    h.bridge._on_diagnostics(DiagnosticArray(status=[DiagnosticStatus(name="/phase_detector"),
                                                     DiagnosticStatus(name="/kick_controller")]))
    assert set(h.bridge.liveness.last) == {"/kick_controller"}  # another process's: watched


def test_malformed_commands_are_rejected_counted_and_not_applied(harness):
    h = harness(lockstep_timeout_s=60.0, start_push_n=0.0)
    h.start()
    unknown = JointState(name=["left_hip", "left_knee"], effort=[5.0, 5.0])
    infinite = JointState(name=["left_hip", "right_hip"], effort=[5.0, math.inf])
    short = JointState(name=["left_hip", "right_hip"], effort=[5.0])
    wrong_kind = JointState(name=["left_hip", "left_leg"], effort=[5.0, 5.0])  # legs take no effort
    # NaN is not malformed: it marks a joint the column does not command (msgs_py.joints)
    absent = JointState(name=["left_hip"], effort=[math.nan])
    for msg in (unknown, infinite, short, wrong_kind, absent):
        msg.header.frame_id = "tester"
        h.raw.publish(msg)
    assert h.spin_until(lambda: h.bridge.rejected[JOINT_COMMANDS] == 4)
    seen = h.bridge.steps
    assert h.spin_until(lambda: h.bridge.steps >= seen + 5)
    assert h.bridge.rejected[JOINT_COMMANDS] == 4
    assert all(s.effort["left_hip"] != pytest.approx(5.0) for s in h.samples.values())
    assert all(math.isfinite(s.effort["left_hip"]) for s in h.samples.values())
    assert h.bridge.diagnostic_values()["commands rejected"] == "4"
    status = h.bridge.diagnostic_status()
    assert status.level == DiagnosticStatus.WARN
    # the latest refusal, with its source, on /diagnostics: the wrong kind, rejected as it was applied
    last = {kv.key: kv.value for kv in status.values}[f"last rejected {JOINT_COMMANDS}"]
    assert last.startswith("from tester: ") and "left_leg" in last, last


def test_services_pause_step_push_reset(harness):
    h = harness(lockstep_timeout_s=60.0, start_push_n=0.0, step_count=3)
    bridge = h.bridge
    h.start()
    assert not h.call(Trigger, "step", Trigger.Request()).success  # only while paused
    assert h.call(SetBool, "pause", SetBool.Request(data=True)).success
    paused_at = bridge.steps
    assert h.republished()
    assert bridge.steps == paused_at
    assert h.call(Trigger, "step", Trigger.Request()).success
    assert h.spin_until(lambda: bridge.steps == paused_at + 3)
    assert h.republished()
    assert bridge.steps == paused_at + 3  # step_count periods, then paused again
    # push: standing still, then ~/push (10 N for 0.15 s) moves the torso forward on /odom; paused, so
    # the last /odom published is the one at the end of the push (best effort drops only older ones)
    t_push = bridge.sim.time_s
    assert h.spin_until(lambda: h.odom_at(t_push) is not None)
    assert abs(h.odom_at(t_push).twist.twist.linear.x) < 1e-3
    for bad, name in (({"force_n": math.nan}, "force_n"), ({"force_n": 2000.0}, "force_n"),
                      ({"force_n": 10.0, "duration_s": -1.0}, "duration_s")):
        answer = h.call(PushSrv, "push", PushSrv.Request(**bad))
        assert not answer.success and answer.message.startswith(name), answer.message
    answer = h.call(PushSrv, "push", PushSrv.Request())  # empty: the push_force_n and push_duration_s
    assert answer.success and answer.message.startswith("push 10.0 N for 0.15 s"), answer.message
    assert bridge.set_parameters([Parameter("step_count", value=150)])[0].successful  # live
    assert h.call(Trigger, "step", Trigger.Request()).success
    assert h.spin_until(lambda: h.odom_at(t_push + 0.15) is not None, timeout=15.0)
    assert h.odom_at(t_push + 0.15).twist.twist.linear.x > 0.03
    assert h.call(SetBool, "pause", SetBool.Request(data=False)).success
    # reset: back to the keyframe at t = 0, counters cleared, and it waits for the sources again
    h.answer.update(dict.fromkeys(SOURCES, False))
    assert h.call(Trigger, "reset", Trigger.Request()).success
    assert bridge.steps == 0 and bridge.sim.time_s == 0.0 and bridge.applied == 0
    n, n_odom = len(h.order), len(h.odom)
    assert h.spin_until(lambda: h.order[n:].count(0) >= 3)  # republishing sample 0
    first = h.order.index(0, n)  # samples published before the reset may still have been on their way
    assert h.republished()
    assert set(h.order[first:]) == {0} and bridge.steps == 0
    assert h.spin_until(lambda: h.odom_at(0.0, since=n_odom) is not None)
    assert h.odom_at(0.0, since=n_odom).twist.twist.linear.x == 0.0
    h.answered = {s: set() for s in SOURCES}
    h.samples = {0: h.samples[0]}
    h.start()


def test_fall_goes_limp_and_reports_error(harness):
    h = harness(lockstep_timeout_s=60.0, start_push_n=0.0, fall_height_m=0.47)  # ready torso: 0.465 m
    h.start()
    assert "fall_height_m" in h.bridge.fell
    status = h.bridge.diagnostic_status()
    assert status.level == DiagnosticStatus.ERROR and "torso at" in status.message
    seen = h.bridge.steps
    assert h.spin_until(lambda: h.bridge.steps >= seen + 3)  # still stepping and publishing
    assert h.bridge.applied == 0 and h.bridge.ignored > 0 and h.bridge.gate.timeouts == 0
    assert h.samples[max(h.samples)].effort["left_hip"] == 0.0


def test_realtime_mode_steps_without_commands(harness):
    h = harness(mode="realtime", speed_factor=1.0)
    assert h.spin_until(lambda: h.bridge.steps >= 20)
    assert h.clock and h.clock[-1] > 0.0 and h.bridge.gate.timeouts == 0
    assert h.call(SetBool, "pause", SetBool.Request(data=True)).success
    paused_at, stamp = h.bridge.steps, ns(h.samples[max(h.samples)])
    # paused, realtime republishes the latest sample (as the lockstep does: walker trial --realtime waits
    # to hear the graph's answer to it before it unpauses), and the plant stands still
    n = len(h.order)
    assert h.spin_until(lambda: len(h.order) >= n + 3)
    assert h.bridge.steps == paused_at and set(h.order[n + 1:]) == {stamp}


def test_realtime_mode_started_paused_publishes_sample_0(harness):
    """``walker trial --realtime`` starts the bridge paused and unpauses it once the graph answers."""
    h = harness(mode="realtime", start_paused=True)
    assert h.spin_until(lambda: len(h.order) >= 3)
    assert h.bridge.steps == 0 and set(h.order) == {0}


def test_bad_control_period_is_refused_with_the_key(ros):
    with pytest.raises(ParamError, match="control_period_s"):
        SimBridge(context=ros.context, parameter_overrides=[Parameter("control_period_s", value=0.0007)])
    bridge = ros.add(SimBridge(context=ros.context))
    result = bridge.set_parameters([Parameter("control_period_s", value=0.0007)])[0]
    assert not result.successful and result.reason.startswith("control_period_s:")
    assert bridge.params.control_period_s == 0.001
    assert bridge.set_parameters([Parameter("control_period_s", value=0.002)])[0].successful
    assert bridge.params.substeps == 4


def test_keyframe_choices_are_the_models_keyframes():
    import mujoco

    from sim_bridge.bridge_node import PHYSICS_STEP_S
    from sim_bridge.sim import WalkerSim

    sim = WalkerSim()
    names = {mujoco.mj_id2name(sim.model, mujoco.mjtObj.mjOBJ_KEY, i) for i in range(sim.model.nkey)}
    spec = {f.name: f for f in BridgeParams.__dataclass_fields__.values()}["keyframe"]
    assert set(spec.metadata["choices"]) == names
    assert sim.dt_s == PHYSICS_STEP_S


@pytest.mark.slow  # starts the bridge process
def test_process_refuses_a_bad_parameter_and_runs_with_the_params_file(repo_root, ros):
    cmd = [sys.executable, "-m", "sim_bridge.bridge_node", "--ros-args"]
    bad = subprocess.Popen([*cmd, "-p", "control_period_s:=0.0007"], cwd=repo_root, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        _, err = bad.communicate(timeout=30)
    finally:
        stop_process(bad)
    assert bad.returncode == 2 and "control_period_s: 0.0007 s is not a multiple" in err
    proc = subprocess.Popen([*cmd, "--params-file", str(repo_root / "params/sim.yaml")], cwd=repo_root,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        got = []
        ros.node.create_subscription(JointState, JOINT_STATES, got.append, DEEP)
        assert ros.spin_until(lambda: len(got) >= 2, timeout=30.0), "no /joint_states from the process"
        assert {(m.header.stamp.sec, m.header.stamp.nanosec) for m in got} == {(0, 0)}  # waiting
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        stop_process(proc)


def test_the_robot_description_is_latched_for_late_subscribers(harness):
    """/robot_description: the URDF made from the model (sim_bridge.urdf), transient local, so RViz or
    Foxglove started after the bridge still gets it."""
    from std_msgs.msg import String

    from msgs_py.topics import ROBOT_DESCRIPTION

    h = harness()
    got = []
    h.ros.node.create_subscription(String, ROBOT_DESCRIPTION, lambda m: got.append(m.data),
                                   TOPIC_QOS[ROBOT_DESCRIPTION])
    assert h.spin_until(lambda: got)
    assert got[0] == h.bridge.sim.urdf() and '<joint name="left_hip" type="revolute">' in got[0]


def test_the_bridge_pauses_itself_at_pause_at_s_once(harness):
    """``pause_at_s``: the plant stops at that time exactly, whoever lags (a trial ends at its duration);
    ``~/pause false`` then runs on, and it does not pause again."""
    h = harness(lockstep_timeout_s=60.0, start_push_n=0.0, pause_at_s=0.05)
    bridge = h.bridge
    h.start()
    assert h.spin_until(lambda: bridge.paused)
    assert bridge.steps == 50 and abs(bridge.sim.time_s - 0.05) < 1e-9
    assert h.republished()
    assert bridge.steps == 50
    assert h.call(SetBool, "pause", SetBool.Request(data=False)).success
    assert h.spin_until(lambda: bridge.steps >= 80)
    assert not bridge.paused
