"""walker report on bags: figures equal the stream they came from; a bag missing topics says so; bags of
the labelled arrays the graph recorded before the typed messages (every version of them) still report."""

import dataclasses
import json
import math

import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from gait.phase import Phase
from gait.steps import StepLog
from msgs_py import labelled
from msgs_py.joints import JointSample, encode_joint_state
from msgs_py.records import EnergyStatus, WalkerPhase, WalkerState
from msgs_py.typed import to_msg, type_name
from trials.bag import TRIAL_INFO_TOPIC, BagWriter, qos_of
from trials.report import report
from trials.trial import trial_info_msg

RECORDS = {"/walker/phase": WalkerPhase, "/walker/state": WalkerState, "/walker/energy": EnergyStatus}
#: topic -> its type, in the bags of today (typed) and of before 2026-12-20 (labelled)
TYPES = {"typed": {**{t: type_name(c) for t, c in RECORDS.items()}, "/odom": "nav_msgs/msg/Odometry",
                   TRIAL_INFO_TOPIC: "walker_interfaces/msg/TrialInfo"},
         "labelled": {**dict.fromkeys(RECORDS, labelled.TYPE), "/odom": "nav_msgs/msg/Odometry",
                      TRIAL_INFO_TOPIC: "std_msgs/msg/String"}}
BOTH = pytest.mark.parametrize("fmt", ["typed", "labelled"])


def synthetic_walk(n_steps=6, period_ms=600):
    """Samples at 1 kHz of a walker taking steps of 0.3 m: phase, state, energy, odometry per sample."""
    out = []
    for k in range(n_steps * period_ms):
        step, ms = divmod(k, period_ms)
        phase = Phase.DS if ms < 50 else Phase.SS_I if ms < 250 else Phase.SS_II if ms < 450 else Phase.SS_III
        sec, nsec = divmod(k * 1_000_000, 1_000_000_000)
        vx = 0.3 + 0.01 * step + 0.2 * abs(ms - 250) / 250  # slowest at midstance (the SS_II start)
        foot = 0.3 * step
        out.append((k, sec, nsec, phase, vx, foot, 50.0 + 0.001 * ms + step))
    return out


def write_bag(path, samples, topics=tuple(TYPES["typed"]), info=None, transform=None, fmt="typed",
              edit=None, joints=None):
    """A bag of ``samples`` in format ``fmt`` (typed: today's; labelled: before 2026-12-20).
    ``transform(topic, k, record) -> record`` edits each walker record (sample ``k``) before it is encoded;
    ``edit(topic, k, msg) -> msg`` each encoded labelled array (the older schemas); ``joints(k, sec, nsec)
    -> msgs_py.joints.JointSample``: a ``/joint_states`` sample with each."""
    bag = BagWriter(path)
    for t in topics:
        bag.add_topic(t, TYPES[fmt][t], [qos_of(False, False)])
    if joints is not None:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState", [qos_of(False, False)])
    if info is not None and TRIAL_INFO_TOPIC in topics:
        details = json.dumps(info)
        bag.write(TRIAL_INFO_TOPIC, 0, serialize_message(
            trial_info_msg(details) if fmt == "typed" else String(data=details)))
    encode = to_msg if fmt == "typed" else labelled.encode
    for k, sec, nsec, phase, vx, foot, energy in samples:
        t_ns = k * 1_000_000 + 1
        stamp = {"stamp_sec": sec, "stamp_nanosec": nsec}
        recs = {"/walker/phase": WalkerPhase(**stamp, phase=int(phase)),
                "/walker/state": WalkerState(**stamp, stance_foot_x_m=foot),
                "/walker/energy": EnergyStatus(**stamp, energy_j=energy)}
        if transform is not None:
            recs = {t: transform(t, k, r) for t, r in recs.items()}
        recs = {t: encode(r) for t, r in recs.items()}
        if edit is not None:
            recs = {t: edit(t, k, m) for t, m in recs.items()}
        odom = Odometry()
        odom.header.stamp.sec, odom.header.stamp.nanosec = sec, nsec
        odom.twist.twist.linear.x = vx
        recs["/odom"] = odom
        if joints is not None:
            bag.write("/joint_states", t_ns, serialize_message(encode_joint_state(joints(k, sec, nsec))))
        for topic in ("/walker/state", "/odom", "/walker/energy", "/walker/phase"):  # phase last, as live
            if topic in topics:
                bag.write(topic, t_ns, serialize_message(recs[topic]))
    bag.close()


def expected_steps(samples):
    log = StepLog()
    for k, _, _, phase, vx, foot, energy in samples:
        log.sample(k * 1e-3, phase, foot, vx, energy, 0.3)
    return log.steps


@BOTH
def test_report_steps_equal_the_stream(tmp_path, fmt):
    samples = synthetic_walk()
    write_bag(tmp_path / "bag", samples, info={"robot": "synthetic", "target_speed": 0.3, "pushes": []},
              fmt=fmt)
    summary, files = report(tmp_path / "bag", tmp_path / "out")
    want = expected_steps(samples)
    assert [s["midstance_speed"] for s in summary["steps"]] == [s.midstance_speed for s in want]
    assert [s["step_length"] for s in summary["steps"]] == [s.as_dict()["step_length"] for s in want]
    assert summary["step_count"] == len(want) == 5  # steps run touchdown to touchdown
    seg = summary["segments"][0]
    steady = [s.midstance_speed for s in want[3:]]
    assert seg["target"] == 0.3 and seg["mean"] == pytest.approx(sum(steady) / len(steady))
    assert summary["trial"]["robot"] == "synthetic" and not summary["missing_topics"].get("/odom")
    for name in ("speed_per_step.png", "step_length_per_step.png", "energy.png", "phases.png", "summary.md",
                 "summary.json"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["step_count"] == 5


def _older(topic, k, msg):
    """The record as walker_state/1 / walker_phase/1 wrote it (bags from before the contact monitor)."""
    cls = {"/walker/state": WalkerState, "/walker/phase": WalkerPhase}.get(topic)
    if cls is None:
        return msg
    (label, n), = labelled.OLDER[cls].items()
    msg.layout.dim = [type(msg.layout.dim[0])(label=label, size=n, stride=n)] + list(msg.layout.dim[1:n + 1])
    msg.data = list(msg.data)[:n]
    return msg


def test_a_bag_of_the_older_schemas_reports_the_same_steps(tmp_path):
    samples = synthetic_walk()
    write_bag(tmp_path / "bag", samples, fmt="labelled", edit=_older)
    summary, _ = report(tmp_path / "bag", tmp_path / "out")
    assert summary["malformed_messages"] == {} and summary["contact_events"] == []
    assert [s["midstance_speed"] for s in summary["steps"]] == [s.midstance_speed
                                                                for s in expected_steps(samples)]


@BOTH
def test_the_report_lists_the_contact_events(tmp_path, fmt):
    def slip_at_1234(topic, k, record):
        if topic == "/walker/phase" and k in (1234, 2500):
            return dataclasses.replace(record, contact_event=1 if k == 1234 else 2,
                                       contact_event_left=k == 1234)
        return record

    write_bag(tmp_path / "bag", synthetic_walk(), transform=slip_at_1234, fmt=fmt)
    summary, _ = report(tmp_path / "bag", tmp_path / "out")
    assert summary["contact_events"] == [{"t": 1.234, "kind": "slip", "leg": "left"},
                                         {"t": 2.5, "kind": "early_liftoff", "leg": "right"}]
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "contact events (seed 2 A.9/A.10): 2 (early_liftoff right: 1, slip left: 1)" in md


def test_a_bag_missing_topics_reports_what_it_can(tmp_path):
    samples = synthetic_walk(3)
    write_bag(tmp_path / "bag", samples, topics=("/walker/phase", "/walker/state"))
    summary, files = report(tmp_path / "bag", tmp_path / "out")
    assert set(summary["missing_topics"]) >= {"/odom", "/walker/energy", TRIAL_INFO_TOPIC}
    assert summary["step_count"] == 0  # no odometry: no midstance speed to match, said so
    assert summary["unmatched_phase_samples"] > 0
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "/odom" in md and "midstance speeds" in md
    assert (tmp_path / "out" / "phases.png").exists() and not (tmp_path / "out" / "energy.png").exists()


@BOTH
def test_report_on_a_killed_recording(tmp_path, fmt):
    samples = synthetic_walk(3)
    write_bag(tmp_path / "bag", samples, fmt=fmt)
    (tmp_path / "bag" / "metadata.yaml").unlink()  # what SIGKILL leaves
    mcap = tmp_path / "bag" / "bag.mcap"
    mcap.write_bytes(mcap.read_bytes()[:-4000])  # and a torn end
    summary, _ = report(tmp_path / "bag", tmp_path / "out")
    assert summary["recovered_from_truncated_bag"]
    assert summary["steps"] and all(math.isfinite(s["midstance_speed"]) for s in summary["steps"][:1])


def test_report_of_a_path_without_a_bag_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no bag"):
        report(tmp_path / "nothing")


def test_a_split_recording_reads_back_whole(tmp_path):
    samples = synthetic_walk(3)
    bag = BagWriter(tmp_path / "bag", split_duration_s=0.5)
    bag.add_topic("/walker/phase", TYPES["typed"]["/walker/phase"], [qos_of(False, False)])
    for k, sec, nsec, phase, *_ in samples:
        bag.write("/walker/phase", k * 1_000_000, serialize_message(
            to_msg(WalkerPhase(stamp_sec=sec, stamp_nanosec=nsec, phase=int(phase)))))
    bag.close()
    assert [p.name for p in bag.paths] == ["bag", "bag_1", "bag_2", "bag_3"]  # 1.8 s in 0.5 s pieces
    assert all((p / "metadata.yaml").is_file() for p in bag.paths)
    from trials.bag import read_bag

    messages, _ = read_bag(tmp_path / "bag")
    assert [m.timestamp_ns for m in messages] == [k * 1_000_000 for k, *_ in samples]


def test_a_step_computed_across_a_sample_gap_is_marked_and_left_out_of_the_means(tmp_path):
    """Issue 20: where a recording lost samples (a realtime recorder that fell behind), the report marks
    every step whose figures were computed across the gap and leaves it out of the segment's mean, instead
    of reporting a figure the walk did not have."""
    samples = synthetic_walk(n_steps=8)
    lost = set(range(5 * 600 + 240, 5 * 600 + 262))  # 22 samples around a midstance (t = 3.24 s)
    write_bag(tmp_path / "bag", [s for s in samples if s[0] not in lost],
              info={"robot": "synthetic", "target_speed": 0.3, "pushes": []})
    summary, _ = report(tmp_path / "bag", tmp_path / "out")
    assert summary["gaps"]["samples_missing"] == len(lost)
    assert summary["steps_across_gaps"] == [4]  # the step from the touchdown at 3.0 s
    whole = expected_steps(samples)
    kept = [s.midstance_speed for s in whole[3:] if s.index != 4]  # steady: after the first three
    seg = summary["segments"][0]
    assert seg["steady_steps"] == len(kept) and seg["mean"] == pytest.approx(sum(kept) / len(kept))
    assert "left out of the means: 4" in (tmp_path / "out" / "summary.md").read_text()

    write_bag(tmp_path / "whole", samples, info={"robot": "synthetic", "target_speed": 0.3, "pushes": []})
    summary, _ = report(tmp_path / "whole", tmp_path / "out2")
    assert summary["steps_across_gaps"] == [] and summary["gaps"]["samples_missing"] == 0


def test_the_report_gives_the_kick_adaptation_the_energy_planner_reported(tmp_path):
    """Issue 22 item 4: the learned offset (gait.adapt, errata E17) from the energy planner's last
    /diagnostics status in the bag, in summary.json and summary.md."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from trials.report import ADAPTATION_KEYS

    samples = synthetic_walk()
    write_bag(tmp_path / "bag", samples)
    bag = BagWriter(tmp_path / "bag2")
    bag.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", [qos_of(False, False)])
    for t_ns, offset in ((1, "+0.0100"), (2, "+0.0877")):  # the last status counts
        values = dict(zip(ADAPTATION_KEYS, (offset, "-0.0020", "10", "1"), strict=True))
        status = DiagnosticStatus(name="energy_planner: energy_planner", message="ok",
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        bag.write("/diagnostics", t_ns, serialize_message(DiagnosticArray(status=[status])))
    bag.close()
    summary, _ = report(tmp_path / "bag2", tmp_path / "out")
    assert summary["kick_adaptation"] == {"offset_j": 0.0877, "last_error_mps": -0.002, "learned": 10,
                                          "skipped": 1}
    assert "kick adaptation (errata E17): offset 0.0877 J learned from 10 midstances" in (
        tmp_path / "out" / "summary.md").read_text()
    assert report(tmp_path / "bag", tmp_path / "out1")[0]["kick_adaptation"] == {}  # none in the bag


def test_the_report_meters_what_the_steady_steps_cost(tmp_path):
    """Issue 22 item 6: the energetics of the steady steps from the /joint_states efforts, against their
    closed form: hips at 2 N*m and 1.5 rad/s, legs at 100 N and -0.01 m/s, the hip moving at 0.5 m/s, over
    whole steps from the touchdown of step 3 to the last."""
    from gait.energetics import load_motors
    from gait.params import RobotParams
    from walker_config import params_file

    def joints(k, sec, nsec):
        t = k * 1e-3
        return JointSample(sec, nsec, {"boom_x": 0.5 * t, "left_hip": 0.0, "right_hip": 0.0, "left_leg": 0.0,
                                       "right_leg": 0.0},
                           {"boom_x": 0.5, "left_hip": 1.5, "right_hip": -1.5, "left_leg": -0.01,
                            "right_leg": -0.01},
                           {"boom_x": 0.0, "left_hip": 2.0, "right_hip": 2.0, "left_leg": 100.0,
                            "right_leg": 100.0})

    samples = synthetic_walk(n_steps=7)
    write_bag(tmp_path / "bag", samples, info={"robot": "synthetic", "target_speed": 0.3, "pushes": []},
              joints=joints)
    summary, _ = report(tmp_path / "bag", tmp_path / "out")
    e = summary["energetics"]
    assert (e["from_step"], e["to_step"]) == (3, 5)  # touchdowns at 1.8 s and 3.0 s (steps 0-5 start)
    span = 3.0 - 1.8
    assert e["duration_s"] == pytest.approx(span) and e["distance_m"] == pytest.approx(0.5 * span)
    work = (2 * 2.0 * 1.5 + 2 * 100.0 * 0.01) * span
    assert e["mechanical_work_j"] == pytest.approx(work)
    assert e["positive_work_j"] == pytest.approx(2.0 * 1.5 * span)  # only the left hip gives positive work
    robot = RobotParams()
    assert e["cot_mechanical"] == pytest.approx(work / (robot.total_mass_kg * robot.g_mps2 * 0.5 * span))
    motors = load_motors(params_file("motors.yaml"))
    loss = sum(motors[j].copper_loss_w(f) for j, f in joints(0, 0, 0).effort.items() if j in motors) * span
    assert e["copper_loss_j"] == pytest.approx(loss)
    # the drive draws max(P + R I^2, 0): the left hip gives 3 W, the braking right hip's -3 W and the
    # legs' -1 W each are taken off their copper loss
    drawn = sum(max(joints(0, 0, 0).effort[j] * v + motors[j].copper_loss_w(joints(0, 0, 0).effort[j]), 0.0)
                for j, v in joints(0, 0, 0).velocity.items() if j in motors) * span
    assert e["electrical_j"] == pytest.approx(drawn)
    assert e["joints"]["left_leg"]["peak_effort"] == 100.0 and e["samples_missing"] == 0
    assert "energetics (steps 3-5" in (tmp_path / "out" / "summary.md").read_text()
    assert report(tmp_path / "bag", tmp_path / "out1")[0]["energetics"]  # (a second report reads the same)

    write_bag(tmp_path / "no_joints", samples, info={"robot": "synthetic", "target_speed": 0.3, "pushes": []})
    assert report(tmp_path / "no_joints", tmp_path / "out2")[0]["energetics"] == {}


@pytest.mark.parametrize("style", ["line", "markers"])
def test_a_thinned_stream_draws_the_same_pixels(style):
    """trials.report._thin keeps the points a 20 k-sample stream needs at the figure's resolution: the
    PNG drawn from what it keeps is the PNG drawn from all of it, but for antialiasing at a few edges."""
    import io

    import numpy as np
    from matplotlib.figure import Figure
    from PIL import Image

    from trials.report import DPI, _cells, _thin

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 20.0, 20000)
    y = np.sin(2 * np.pi * t / 5.0) + rng.normal(0, 1e-4, t.size)  # slow, as the energy between kicks
    y[(t > 5) & (t < 5.01)] += 3.0  # a spike of a few samples (a kick)
    y[7000] = np.nan

    def png(keep):
        fig = Figure(figsize=(8, 3))
        ax = fig.subplots()
        ax.plot(t[keep], y[keep], *(["."] if style == "markers" else []), lw=0.8, ms=1.5)
        ax.set_xlim(t[0], t[-1])
        ax.set_ylim(np.nanmin(y), np.nanmax(y))
        buf = io.BytesIO()
        fig.savefig(buf, dpi=DPI)
        return np.asarray(Image.open(buf).convert("L"), dtype=int), fig

    whole, fig = png(np.arange(t.size))
    keep = _thin(t, y, _cells(fig))
    thinned, _ = png(keep)
    assert len(keep) < t.size / 2  # it thins
    assert keep[0] == 0 and keep[-1] == t.size - 1 and 7000 in keep
    assert np.mean(np.abs(whole - thinned) > 64) < 0.002


def test_a_topic_without_messages_is_missing_and_one_left_unread_is_present(tmp_path):
    """The report reads only the topics it uses (``/clock``, one per sample, it does not): the bag's topics
    are still listed from their message counts, and one recorded without a message is missing."""
    from rosgraph_msgs.msg import Clock

    bag = BagWriter(tmp_path / "bag")
    for topic, msgtype in (("/walker/phase", type_name(WalkerPhase)), ("/odom", "nav_msgs/msg/Odometry"),
                           ("/clock", "rosgraph_msgs/msg/Clock")):
        bag.add_topic(topic, msgtype, [qos_of(False, False)])
    for k in range(50):
        clock = Clock()
        clock.clock.nanosec = k * 1_000_000
        bag.write("/clock", k * 1_000_000, serialize_message(clock))
        bag.write("/walker/phase", k * 1_000_000, serialize_message(to_msg(WalkerPhase(stamp_nanosec=k))))
    bag.close()
    summary, _ = report(tmp_path / "bag", tmp_path / "out")
    assert summary["topics"] == ["/clock", "/walker/phase"]
    assert "/odom" in summary["missing_topics"]
