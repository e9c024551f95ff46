"""CI's walking check: short lockstep trials of the MuJoCo robot through the multi-process graph, with the
bag and the report a trial writes."""

import json
import subprocess
import sys

import pytest
import yaml
from conftest import cpu_hog, stop_process
from test_bag_schemas import assert_decodes_from_the_bag_alone

pytestmark = pytest.mark.slow  # every test runs a trial: the bridge, the graph and the recorder as processes


def trial(repo_root, duration_s, *extra, robot="sim"):
    """The trial's JSON; its log (stderr) is in ``report["_log_tail"]`` for the failure messages."""
    proc = subprocess.Popen([sys.executable, "-m", "trials.cli", "trial", "--robot", robot, "--speed", "0.3",
                             "--duration", str(duration_s), "--json", *extra], cwd=repo_root,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=400)
    finally:
        stop_process(proc, timeout=30)
    tail = "\n".join(line for line in err.splitlines()
                     if any(word in line for word in ("WARN", "ERROR", "[walker]"))
                     or line.startswith("walker "))  # the CLI's own failure message
    assert proc.returncode == 0, (tail or err)[-3000:]  # the log's warnings, else all of it (a traceback)
    report = json.loads(out)  # stdout holds only the JSON
    report["_log_tail"] = tail[-3000:]
    return report


@pytest.fixture(scope="module")
def walked(repo_root, tmp_path_factory):
    """``(report, out)``: the one 3 s recorded trial with video that several tests read (a trial is most of
    a test's time): the multi-process graph's walk, its bag, report and video, and the quiet run the
    loaded and the composed trials must equal (the recorder and the video change nothing in a lockstep
    walk: the video is rendered from the bag afterwards)."""
    out = tmp_path_factory.mktemp("walked") / "t"
    return trial(repo_root, 3, "--video", "--out", str(out)), out


def test_the_robot_walks_through_the_multiprocess_graph(repo_root, walked):
    report, out = walked
    assert report["robot"] == "sim" and report["target_speed"] == 0.3 and report["fell"] is False
    assert report["sim_s"] >= 3.0 and report["mode"] == "separate lockstep"
    assert report["contact_events"] == []  # seed 2 A.9/A.10: the feet neither lift early nor slide
    steps = [s for s in report["steps"] if s["midstance_speed"] is not None]
    assert len(steps) >= 3, report["steps"]
    assert all(0.2 < s["midstance_speed"] < 0.45 for s in steps)  # walking, near the target from the start
    assert all(abs(s["step_length"] - 0.3) < 0.03 for s in steps[1:])
    assert {"index", "t", "midstance_speed", "step_length", "period"} <= set(steps[0])
    assert report["unmatched_phase_samples"] == 0  # lockstep loses no sample (msgs_py.topics)
    bridge = report["diagnostics"]["/sim_bridge"]
    assert bridge["lockstep timeouts"] == "0", (bridge, report["_log_tail"])
    assert bridge["observer timeouts"] == "0", (bridge, report["_log_tail"])
    assert bridge["observers"] == "walker_trial_monitor, recorder"
    assert bridge["latency p99 periods"] == "1", bridge

    # the trial's bag: Jazzy's default format, readable by rosbags and by the mcap library; its report has
    # the very steps of the trial's JSON
    bag = out / "bag"
    assert report["bag"] == str(bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert json.loads(meta["custom_data"]["intermittent_walker.trial"])["target_speed"] == 0.3
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        topics = {c.topic for c in reader.connections}
    assert {"/joint_states", "/walker/phase", "/odom", "/joint_commands", "/walker/trial_info"} <= topics
    with (bag / "bag.mcap").open("rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages(topics=["/walker/phase"])) >= 2900  # 1 kHz, 3 s
    summary = json.loads((out / "report" / "summary.json").read_text())
    assert summary["steps"] == report["steps"] and not summary["missing_topics"]
    assert (out / "report" / "speed_per_step.png").stat().st_size > 0
    # every walker topic decodes from the bag alone, with the .msg files' field names (issue 18)
    decoded = assert_decodes_from_the_bag_alone(bag, repo_root)
    assert {"/walker/state", "/walker/phase", "/walker/plan", "/walker/energy", "/walker/steps",
            "/walker/trial_info"} <= set(decoded)
    # /walker/steps (the kick controller's StepSummary, one per finished step) has the trial's figures --
    # all but the midstance speed, which it takes from the estimated state where the trial reads /odom
    from trials.bag import read_bag

    messages, info = read_bag(bag, ["/walker/steps"])
    assert info["trial"]["target_speed"] == 0.3
    summaries = [m.msg for m in messages if m.topic == "/walker/steps"]
    # indexed as /walker/phase and /walker/plan count steps (the start-up plan is step 0, so the first
    # touchdown starts step 1), where the trial's JSON counts from its first touchdown
    first = summaries[0].index
    assert first == 1 and [m.index - first for m in summaries] == list(range(len(report["steps"]) - 1))
    for m in summaries:
        want = report["steps"][m.index - first]
        assert m.period_s == pytest.approx(want["period"], abs=1e-9)
        assert m.kick_work_j == pytest.approx(want["kick_work_j"], abs=1e-9)
        assert m.energy_ss_ii_j == pytest.approx(want["energy"]["SS_II"], abs=1e-9)
        assert m.target_speed_mps == 0.3 and abs(m.midstance_speed_mps - want["midstance_speed"]) < 0.03
        assert m.index == first or m.stride_m == pytest.approx(want["step_length"], abs=1e-9)


def test_a_composed_trial_walks_as_the_separate_graph_and_records_through_the_tap(repo_root, tmp_path,
                                                                                   walked):
    """``--composed``: the sim bridge and the nodes on one in-process bus (walker_ros.intra) take the very
    steps of the separate graph, and the recorder gets the control-rate topics, the bridge's /clock and
    /odom too, from the graph's /walker/tap batches -- every sample, under the topics' own names and
    types."""
    report = trial(repo_root, 3, "--composed", "--out", str(tmp_path / "t"))
    separate, _ = walked
    assert report["mode"] == "composed lockstep" and report["fell"] is False
    assert report["steps"] and report["steps"] == separate["steps"]
    assert report["unmatched_phase_samples"] == 0
    recorder = report["diagnostics"]["/recorder"]
    assert recorder["from the tap"] == ", ".join(sorted(
        ["/clock", "/joint_commands", "/joint_states", "/odom", "/walker/energy", "/walker/phase",
         "/walker/state"]))
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "t" / "bag"
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {t: sum(c.msgcount for c in reader.connections if c.topic == t) for t in types}
    assert types["/joint_states"] == "sensor_msgs/msg/JointState"
    assert types["/walker/state"] == "walker_interfaces/msg/WalkerState"
    assert types["/odom"] == "nav_msgs/msg/Odometry" and types["/clock"] == "rosgraph_msgs/msg/Clock"
    assert "/walker/tap" not in types
    assert counts["/joint_states"] >= 3000 and counts["/walker/phase"] >= 2900  # 1 kHz, 3 s
    assert counts["/odom"] >= 3000 and counts["/clock"] >= 3000
    assert counts["/joint_commands"] >= 2 * 2900  # both controllers, every sample
    summary = json.loads((tmp_path / "t" / "report" / "summary.json").read_text())
    assert summary["steps"] == report["steps"] and not summary["missing_topics"]


def sample_stamps_ms(bag) -> dict[str, set[int]]:
    """Per control stream (``/joint_commands`` per source), the sample stamps (ms) the bag holds."""
    from msgs_py.topics import JOINT_COMMANDS, STREAMS
    from trials.bag import read_bag

    messages, _ = read_bag(bag)
    out: dict[str, set[int]] = {}
    for m in messages:
        if m.topic not in STREAMS:
            continue
        if hasattr(m.msg, "header"):
            stamp, source = m.msg.header.stamp, m.msg.header.frame_id
            ns = stamp.sec * 10**9 + stamp.nanosec
        elif hasattr(m.msg, "clock"):
            ns, source = m.msg.clock.sec * 10**9 + m.msg.clock.nanosec, ""
        else:  # a walker record: its stamp first
            ns, source = m.msg.stamp.sec * 10**9 + m.msg.stamp.nanosec, ""
        key = f"{m.topic} {source}" if m.topic == JOINT_COMMANDS else m.topic
        out.setdefault(key, set()).add(round(ns / 1e6))
    return out


def test_a_lockstep_trial_is_the_same_and_records_every_sample_with_both_cpus_busy(repo_root, tmp_path,
                                                                                   walked):
    """Issue 20's lossless lockstep: with a busy loop of the test's own on every CPU, at the graph's
    priority, the trial's per-step figures are the quiet run's, bit for bit, no period ran on held
    commands, and the bag holds every sample of every control stream (the recorder's acknowledgements hold
    the plant back), so the report's steps are the trial's."""
    quiet, quiet_out = walked
    with cpu_hog():
        loaded = trial(repo_root, 3, "--out", str(tmp_path / "loaded"))
    assert loaded["steps"] and loaded["steps"] == quiet["steps"]
    for name, report, out in (("quiet", quiet, quiet_out), ("loaded", loaded, tmp_path / "loaded")):
        bridge, recorder = report["diagnostics"]["/sim_bridge"], report["diagnostics"]["/recorder"]
        assert bridge["lockstep timeouts"] == "0" and bridge["observer timeouts"] == "0", (name, bridge)
        assert report["unmatched_phase_samples"] == 0, name
        assert not [k for k in recorder if k.startswith("lost")], (name, recorder)
        summary = json.loads((out / "report" / "summary.json").read_text())
        assert summary["steps"] == report["steps"], name
        streams = sample_stamps_ms(out / "bag")
        assert len(streams) == 8, sorted(streams)  # 7 streams, /joint_commands from two sources
        for key, stamps in streams.items():
            first, last = min(stamps), max(stamps)
            assert first <= 1 and last >= 2990, (name, key, first, last)
            missing = set(range(first, last + 1)) - stamps
            assert not missing, (name, key, sorted(missing))


def test_lockstep_trials_through_the_graph_are_deterministic(repo_root):
    """Bit for bit, across six processes each, with a push: the bridge starts a timed push at its sim time
    itself (walker_interfaces/srv/Push at_s), whenever the monitor asked."""
    a = trial(repo_root, 1.2, "--no-record", "--push", "0.55:-10:0.1")
    b = trial(repo_root, 1.2, "--no-record", "--push", "0.55:-10:0.1")
    assert a["steps"] and a["steps"] == b["steps"]
    assert "push -10.0 N for 0.1 s at t = 0.5500 s" in a["_log_tail"], a["_log_tail"]
    calm = trial(repo_root, 1.2, "--no-record")
    assert calm["steps"][0]["midstance_speed"] > a["steps"][0]["midstance_speed"] + 0.02  # it did push


@pytest.mark.slow
def test_the_robot_walks_over_the_emulated_can_bus(repo_root):
    """Issue 6: the same graph walks the emulated robot through the hardware bridge's CAN code path (the
    controllers composed, for the CI's time: the separate processes walk it in test_hardware_trial.py and
    test_replay.py)."""
    report = trial(repo_root, 8, "--no-record", "--composed", robot="can-emulated")
    assert report["robot"] == "can-emulated"
    assert report["fell"] is False, (report["fall_reason"], report["diagnostics"].get("/hardware_bridge"),
                                     report["_log_tail"])
    # the steps before the trial's end: then the FPE stop, and the robot standing is disarmed
    steps = [s for s in report["steps"] if s["midstance_speed"] is not None and s["t"] < 8.0]
    assert len(steps) >= 10, report["steps"]
    assert all(abs(s["midstance_speed"] - 0.3) < 0.03 for s in steps[3:])  # the target (errata E15-E17)
    assert report["stopped"] is True and report["aborted"] is None, report["stop"]
    bridge = report["diagnostics"]["/hardware_bridge"]
    assert bridge["state"] == "inactive" and bridge["watchdog trips"] == "0" and bridge["faults"] == "0"
    assert bridge["emulated motors enabled"] == "none"
    assert bridge["late cycles"] == "0" and bridge["malformed frames"] == "0"
    assert bridge["latency p99 periods"] == "1"


def test_a_slippery_floor_raises_slip_events_through_the_graph(repo_root):
    """Issue 7 item 4: on a floor of friction 0.3 the feet slide; the phase detector names the leg."""
    report = trial(repo_root, 3, "--no-record", "--floor-friction", "0.3")
    assert report["floor_friction"] == 0.3
    slips = [e for e in report["contact_events"] if e["kind"] == "slip"]
    assert slips and all(e["leg"] in ("left", "right") for e in slips), report["contact_events"]


def test_a_step_length_command_is_followed_through_the_graph(repo_root):
    """Issue 7 item 3: /walker/step_length 0.35 m at 2 s; the steps from the next one on take it.

    The monitor publishes the command as a user would, when it sees 2 s on /clock: the lockstep sim may
    be a few tenths of a second further by then (more on a loaded machine), so the command can miss the
    touchdown after 2 s and be taken at the one after; the steps checked start past that one."""
    report = trial(repo_root, 6, "--no-record", "--step-length", "2:0.35")
    assert report["fell"] is False
    after = [s for s in report["steps"] if s["t"] > 3.5 and s["step_length"] is not None]
    assert len(after) >= 2 and all(abs(s["step_length"] - 0.35) < 0.015 for s in after), report["steps"]


def test_start_from_standing_and_stop_through_the_graph(repo_root, tmp_path):
    """Issue 7 items 2 and 6 through the graph: ~/start from the standing pose, walking at 0.3 m/s, then
    ~/stop: the last step's stride from FPE, standing within 3 touchdowns and at rest (< 0.02 m/s); the
    report finds the same stop in the bag."""
    # composed, for the CI's time (the same nodes; the separate processes walk in the tests above)
    report = trial(repo_root, 8.5, "--out", str(tmp_path / "t"), "--start", "standing", "--stop-at", "4.5",
                   "--composed")
    assert report["fell"] is False, report["_log_tail"]
    assert report["start"] == "standing" and report["stop_at"] == 4.5
    walking = [s["midstance_speed"] for s in report["steps"] if s["t"] < 4.5 and s["midstance_speed"]]
    assert walking and all(abs(v - 0.3) <= 0.03 for v in walking[1:]), report["steps"]
    stop = report["stop"]
    # asked at 4.5 s and served within the bridge's observer lead (64 periods): the monitor holds its
    # acknowledgements while it waits for the answer (it landed 1.1-1.7 s late before, on a loaded machine
    # too late for the robot to be at rest by the end)
    assert 4.5 <= stop["requested_at"] <= 4.5 + 0.1, stop
    assert report["stopped"] is True and stop["touchdowns"] <= 3, stop
    assert stop["stride_m"] and abs(report["steps"][-1]["step_length"] - stop["stride_m"]) < 0.02
    assert abs(report["final_speed"]) < 0.02, report["final_speed"]
    summary = json.loads((tmp_path / "t" / "report" / "summary.json").read_text())
    assert summary["stop"]["standing"] is True and summary["stop"]["touchdowns"] == stop["touchdowns"]
    assert summary["stop"]["stride_m"] == stop["stride_m"]
    assert summary["start"]["steps_to_target"] is not None and summary["start"]["steps_to_target"] < 8
    assert [m["mode"] for m in summary["gait_modes"]][:1] == ["stand"]  # standing until ~/start
    assert {"stop.png", "touchdown_losses.png"} <= {p.name for p in (tmp_path / "t" / "report").iterdir()}


def test_a_step_up_and_down_through_the_graph(repo_root):
    """Issue 7 item 5 through the graph: the sim's stairs and the planner's terrain hint from one
    --terrain; per step the JSON gives the ground height under the stance foot."""
    report = trial(repo_root, 9, "--no-record", "--terrain", "stairs:0.04:1", "--composed")  # the CI's time
    assert report["fell"] is False, report["_log_tail"]
    assert report["terrain"] == "stairs:0.04:1"
    heights = [s["terrain_height"] for s in report["steps"]]
    assert 0.04 in heights and heights[-1] == 0.0 and heights[0] == 0.0, heights


def test_a_trial_with_video_renders_its_bag_after_the_walk(walked):
    """``walker trial --video`` (issue 18 item 7): report/video.mp4 at 30 fps, whose frames change, and the
    poster, both linked from the report."""
    import imageio.v3 as iio
    import numpy as np

    report, out = walked
    video = report["video"]
    assert "error" not in video, video
    assert video["fps"] == 30 and video["frames"] >= 3 * 30
    frames = iio.imread(video["video"])
    assert iio.immeta(video["video"])["fps"] >= 25 and len(frames) == video["frames"]
    step = len(frames) // 6
    assert all(np.abs(frames[k].astype(int) - frames[k + step].astype(int)).mean() > 0.5
               for k in range(0, len(frames) - step, step))  # the robot walks: the picture changes
    md = (out / "report" / "summary.md").read_text()
    assert "[video.mp4](video.mp4)" in md and "(poster.png)" in md
    assert (out / "report" / "poster.png").stat().st_size > 10_000
