"""Bags that decode from the bag alone (issue 18 item 4): the MCAP schema of every walker topic holds its
type's full ros2msg definition, so rosbags' AnyReader and the mcap-ros2-support decoder read every walker
topic in a process that cannot import walker_interfaces, with the field names of the .msg files."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

from rclpy.serialization import serialize_message

from msgs_py.records import RECORDS, StepSummary
from msgs_py.topics import TRIAL_INFO
from msgs_py.typed import TOPICS, to_msg, type_name
from trials.bag import BagWriter, qos_of, read_bag
from trials.trial import trial_info_msg

MSG_DIR = Path(__file__).resolve().parents[1] / "interfaces" / "walker_interfaces" / "msg"

# Run in a fresh interpreter: walker_interfaces is refused at import and the ament index is empty, so
# nothing but the bag can tell the decoders what the types are.
_DECODE = r"""
import dataclasses, importlib.abc, json, sys
from pathlib import Path

class NoWalkerInterfaces(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "walker_interfaces":
            raise ImportError("walker_interfaces is hidden from this process")
        return None

sys.meta_path.insert(0, NoWalkerInterfaces())
try:
    import walker_interfaces  # noqa: F401
    sys.exit("walker_interfaces is importable")
except ImportError:
    pass

bag = Path(sys.argv[1])
out = {}
from rosbags.highlevel import AnyReader
with AnyReader([bag]) as reader:
    for c in reader.connections:
        if c.msgtype.startswith("walker_interfaces/"):
            for conn, _, raw in reader.messages(connections=[c]):
                msg = reader.deserialize(raw, conn.msgtype)
                # rosbags makes the constants fields too; ROS 2 spells fields lower case, constants upper
                fields = [f.name for f in dataclasses.fields(msg) if f.name != "__msgtype__"
                          and not f.name.isupper()]
                constants = {k: getattr(msg, k) for k in dir(msg) if k.isupper()}
                out.setdefault(c.topic, {})["rosbags"] = [c.msgtype, fields]
                out[c.topic]["constants"] = constants
                break

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
for path in sorted(bag.glob("*.mcap")):
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _, msg in reader.iter_decoded_messages():
            if schema.name.startswith("walker_interfaces/") and "mcap" not in out.get(channel.topic, {}):
                out.setdefault(channel.topic, {})["mcap"] = [schema.name, list(msg.__slots__)]
print(json.dumps(out))
"""


def msg_fields(name: str) -> list[str]:
    """The field names of ``walker_interfaces/msg/<name>`` as its .msg file declares them (no constants)."""
    return [text.split()[1] for text in _declarations(name) if "=" not in text]


def msg_constants(name: str) -> dict[str, int]:
    """The constants of ``walker_interfaces/msg/<name>`` as its .msg file declares them."""
    return {k.split()[1]: int(v) for k, v in (t.split("=") for t in _declarations(name) if "=" in t)}


def _declarations(name: str) -> list[str]:
    lines = (line.split("#", 1)[0].strip() for line in (MSG_DIR / f"{name}.msg").read_text().splitlines())
    return [line for line in lines if line]


def assert_decodes_from_the_bag_alone(bag: Path, repo_root: Path) -> dict:
    """Decode ``bag``'s walker topics without walker_interfaces (rosbags AnyReader, mcap-ros2-support);
    assert both decoders give each topic the .msg file's fields. Returns topic -> decoded (type, fields)."""
    env = {"PATH": "/usr/bin:/bin", "AMENT_PREFIX_PATH": "", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    proc = subprocess.run([sys.executable, "-c", _DECODE, str(bag)], cwd=repo_root, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    decoded = json.loads(proc.stdout)
    for topic, by in decoded.items():
        constants = by.pop("constants")
        assert set(by) == {"rosbags", "mcap"}, (topic, by)
        for decoder, (msgtype, fields) in by.items():
            assert fields == msg_fields(msgtype.rsplit("/", 1)[1]), (topic, decoder, fields)
        assert constants == msg_constants(by["rosbags"][0].rsplit("/", 1)[1]), topic  # the enums too
    return decoded


def test_a_bag_of_every_walker_type_decodes_without_the_package(tmp_path, repo_root):
    bag = BagWriter(tmp_path / "bag")
    for topic, cls in TOPICS.items():
        bag.add_topic(topic, type_name(cls), [qos_of(True, False)])
        bag.write(topic, 1, serialize_message(to_msg(cls(stamp_sec=1, stamp_nanosec=2))))
    bag.add_topic(TRIAL_INFO, "walker_interfaces/msg/TrialInfo", [qos_of(True, True)])
    info = trial_info_msg(json.dumps({"robot": "sim", "target_speed": 0.3}))
    bag.write(TRIAL_INFO, 1, serialize_message(info))
    bag.close()
    decoded = assert_decodes_from_the_bag_alone(tmp_path / "bag", repo_root)
    assert set(decoded) == {*TOPICS, TRIAL_INFO}
    assert {cls.__name__ for cls in RECORDS} | {"TrialInfo"} == {
        by["mcap"][0].rsplit("/", 1)[1] for by in decoded.values()}


def test_the_bag_reader_takes_the_types_from_the_bag(tmp_path, monkeypatch):
    """trials.bag.read_bag (the report's reader) needs no ament index either: it registers each type from
    the bag's own schema."""
    bag = BagWriter(tmp_path / "bag")
    bag.add_topic("/walker/steps", type_name(StepSummary), [qos_of(True, False)])
    bag.write("/walker/steps", 5, serialize_message(to_msg(StepSummary(3, 4, index=7, period_s=0.6))))
    bag.close()
    monkeypatch.setenv("AMENT_PREFIX_PATH", "")
    (m,), _ = read_bag(tmp_path / "bag")
    assert m.msgtype == "walker_interfaces/msg/StepSummary" and m.msg.index == 7 and m.msg.period_s == 0.6
    assert math.isnan(m.msg.midstance_speed_mps)  # NaN: a figure the step does not have


def test_the_report_reads_a_typed_bag_without_the_package(tmp_path, repo_root):
    """walker report on a typed bag where walker_interfaces cannot be imported: the types come from the
    bag's schemas, the enums' constants from its messages; the steps are the ones with the package."""
    from test_report import synthetic_walk, write_bag

    from trials.report import summarize

    write_bag(tmp_path / "bag", synthetic_walk(), info={"robot": "synthetic", "target_speed": 0.3})
    want = [s["midstance_speed"] for s in summarize(tmp_path / "bag")[0]["steps"]]
    code = _DECODE.split("bag = Path")[0] + (
        "from trials.report import summarize\n"
        f"summary, _ = summarize({str(tmp_path / 'bag')!r})\n"
        "speeds = [s['midstance_speed'] for s in summary['steps']]\n"
        "print(json.dumps([summary['malformed_messages'], speeds]))\n")
    env = {"PATH": "/usr/bin:/bin", "AMENT_PREFIX_PATH": "", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-c", code], cwd=repo_root, env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    malformed, speeds = json.loads(proc.stdout.strip().splitlines()[-1])
    assert malformed == {} and speeds == want and len(want) == 5
