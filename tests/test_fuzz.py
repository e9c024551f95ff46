"""Fuzzing (issue 20 item 4): every decoder of a subscribed topic and the CAN decoders with 10 000 generated
inputs each -- valid ones, wrong lengths, wrong layouts, flipped bytes, NaN, infinity, values out of
range -- and every node's subscriptions with NODE_EXAMPLES each. No exception escapes a decoder but its
own error (which names the field where there is one); no exception escapes a node's callback; every
message a node's decoder refuses is counted in its ``rejected``. The params files' classes with every kind
of fault, PARAM_EXAMPLES each.

CI runs the node level at 1 000 messages per subscription (the decoders it runs are the ones fuzzed at
10 000 above); ``WALKER_FUZZ_NODE_EXAMPLES=10000`` runs it in full (bench/RESULTS.md has the figures)."""

from __future__ import annotations

import dataclasses
import math
import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState
from test_typed_codec import records_of

from msgs_py.joints import joint_state_cdr, joint_state_from_cdr
from msgs_py.records import CodecError
from msgs_py.tap import TapError, pack, unpack
from msgs_py.topics import JOINT_COMMANDS, JOINT_STATES
from msgs_py.typed import NAN_MEANS_NONE, TOPICS, enum_values, from_cdr, to_cdr, typed_wire

pytestmark = pytest.mark.slow  # 10 000 examples per decoder

EXAMPLES = int(os.environ.get("WALKER_FUZZ_EXAMPLES", "10000"))  # a quick look: fewer
NODE_EXAMPLES = int(os.environ.get("WALKER_FUZZ_NODE_EXAMPLES", "1000"))
PARAM_EXAMPLES = int(os.environ.get("WALKER_FUZZ_PARAM_EXAMPLES", "2000"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
FUZZ_NODE = settings(FUZZ, max_examples=NODE_EXAMPLES)
FUZZ_PARAMS = settings(FUZZ, max_examples=PARAM_EXAMPLES)
JOINTS = ("boom_x", "boom_z", "boom_pitch", "left_hip", "left_leg", "left_spring", "right_hip", "right_leg",
          "right_spring")
WILD = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e308, -1e308, 5e-324]))


def _flip(image: bytes, edits: list[tuple[int, int]]) -> bytes:
    out = bytearray(image)
    for at, byte in edits:
        out[at % len(out)] = byte
    return bytes(out)


def mutations(images: st.SearchStrategy[bytes]) -> st.SearchStrategy[bytes]:
    """Valid serialized messages and what goes wrong with them on a wire: cut short, run long, bytes
    changed (a float made NaN, a bool 7, an enum 200, a length field huge), or no message at all."""
    return st.one_of(
        images,
        st.tuples(images, st.integers(0, 10_000)).map(lambda p: p[0][:p[1] % max(len(p[0]), 1)]),
        st.tuples(images, st.binary(min_size=1, max_size=24)).map(lambda p: p[0] + p[1]),
        st.tuples(images, st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), min_size=1,
                                   max_size=6)).map(lambda p: _flip(*p)),
        st.binary(max_size=400),
    )


def record_images(cls) -> st.SearchStrategy[bytes]:
    """Serialized typed records, some of them with a float of any value (NaN, inf) written in."""
    wire = typed_wire(cls)

    def with_float(record, k, value):
        values = list(wire.struct.unpack_from(to_cdr(record), 4))
        values[k] = value
        return to_cdr(record)[:4] + wire.struct.pack(*values)

    plain = records_of(cls).map(to_cdr)
    if not wire.floats:
        return plain
    return st.one_of(plain, st.builds(with_float, records_of(cls), st.sampled_from(wire.floats), WILD))


@pytest.mark.parametrize("topic", sorted(TOPICS))
def test_a_typed_record_decoder_returns_a_valid_record_or_names_the_fault(topic):
    cls = TOPICS[topic]
    enums = enum_values(cls)

    @FUZZ
    @given(mutations(record_images(cls)))
    def check(data):
        try:
            record = from_cdr(cls, data, topic)
        except CodecError as err:
            assert err.topic == topic
            return
        for f in dataclasses.fields(record):
            v = getattr(record, f.name)
            if isinstance(v, float):
                assert math.isfinite(v) or (math.isnan(v) and cls in NAN_MEANS_NONE), f.name
        for field, allowed in enums.items():
            assert getattr(record, field) in allowed, field
        assert from_cdr(cls, to_cdr(record), topic) == record or cls in NAN_MEANS_NONE

    check()


def joint_images(source: str = "") -> st.SearchStrategy[bytes]:
    names = st.lists(st.sampled_from(JOINTS + ("elbow", "")), min_size=0, max_size=10, unique=True)

    def image(names, values):
        cols = tuple([v] * len(names) for v in values)
        return joint_state_cdr(3, 500, source, tuple(names), cols)

    return st.builds(image, names, st.tuples(WILD, WILD, WILD))


@FUZZ
@given(mutations(joint_images()))
def test_the_joint_state_reader_returns_a_finite_sample_or_names_the_fault(data):
    try:
        sample = joint_state_from_cdr(data, JOINT_STATES)
    except CodecError as err:
        assert err.topic == JOINT_STATES
        return
    for column in (sample.position, sample.velocity, sample.effort):
        assert all(math.isfinite(v) for v in column.values())


def _tap_images():
    topics = [("/joint_states", "sensor_msgs/msg/JointState"), ("/walker/state", "x/msg/Y")]
    entries = st.lists(st.tuples(st.integers(0, 1), st.integers(-2**63, 2**63 - 1), st.binary(max_size=40)),
                       max_size=5)
    return entries.map(lambda e: pack(topics, e))


@FUZZ
@given(mutations(_tap_images()))
def test_the_tap_reader_returns_its_messages_or_a_tap_error(data):
    try:
        topics, messages = unpack(data)
    except TapError:
        return
    names = {name for name, _ in topics}
    assert all(topic in names and isinstance(payload, bytes) for topic, _, payload in messages)


# -- the nodes ---------------------------------------------------------------------------------------------
def _node_inputs(node) -> dict[str, object]:
    """topic -> the callback of each subscription of ``node`` that a fuzzer can reach."""
    return {sub.topic_name: sub for sub in node.subscriptions}


def _controllers(context):
    from nodes.energy_planner import EnergyPlanner
    from nodes.kick_controller import KickController
    from nodes.phase_detector import PhaseDetector
    from nodes.state_estimator import StateEstimatorNode
    from nodes.swing_generator import SwingGenerator

    return [cls(context=context) for cls in (StateEstimatorNode, PhaseDetector, EnergyPlanner, KickController,
                                             SwingGenerator)]


def _image_strategy(topic: str) -> st.SearchStrategy[bytes]:
    if topic == JOINT_STATES:
        return mutations(joint_images())
    return mutations(record_images(TOPICS[topic]))


def _refused(topic: str, data: bytes) -> bool:
    """Whether the topic's own decoder refuses ``data`` (then the node must count it)."""
    try:
        if topic == JOINT_STATES:
            joint_state_from_cdr(data, topic)
        else:
            from_cdr(TOPICS[topic], data, topic)
    except CodecError:
        return True
    return False


def _fuzz_subscription(node, topic: str, sub) -> None:
    """NODE_EXAMPLES messages into one raw subscription's callback: nothing escapes; each the decoder
    refuses is counted once, and a message it takes is counted at most once (refused further on)."""
    seen = {"refused": 0}

    @FUZZ_NODE
    @given(_image_strategy(topic))
    def feed(data):
        before = node.rejected[topic]
        sub.callback(data)  # nothing may escape
        counted = node.rejected[topic] - before
        if _refused(topic, data):
            seen["refused"] += 1
            assert counted == 1, (node.get_name(), topic)
        else:
            assert counted in (0, 1), (node.get_name(), topic)

    feed()
    assert seen["refused"] > NODE_EXAMPLES // 10, (node.get_name(), topic)  # the faults were tried


def test_no_fuzzed_message_escapes_a_controller_node_and_every_refusal_is_counted(ros):
    """Each controller's raw subscriptions (``/joint_states`` and the walker records) with NODE_EXAMPLES
    messages each, valid ones among them so the nodes also act on what they take; the typed subscriptions
    of the energy planner (``/cmd_vel``, ``/walker/step_length``) with any float."""
    nodes = _controllers(ros.context)
    try:
        for node in nodes:
            for topic, sub in _node_inputs(node).items():
                if not sub.raw or (topic != JOINT_STATES and topic not in TOPICS):
                    continue
                _fuzz_subscription(node, topic, sub)
        planner = next(n for n in nodes if n.get_name() == "energy_planner")
        inputs = _node_inputs(planner)
        from geometry_msgs.msg import Twist, Vector3
        from std_msgs.msg import Float64

        @FUZZ_NODE
        @given(WILD)
        def user(v):
            before = dict(planner.rejected)
            inputs["/cmd_vel"].callback(Twist(linear=Vector3(x=v)))
            inputs["/walker/step_length"].callback(Float64(data=v))
            for topic in ("/cmd_vel", "/walker/step_length"):
                assert planner.rejected[topic] - before.get(topic, 0) in (0, 1)
            if not math.isfinite(v):
                assert planner.rejected["/cmd_vel"] - before.get("/cmd_vel", 0) == 1

        user()
    finally:
        for node in nodes:
            node.destroy_node()


def test_no_fuzzed_command_escapes_the_sim_bridge(ros, repo_root):
    """``/joint_commands`` into the sim bridge: names, columns and values of any kind, from an allowlisted
    source or not."""
    from sim_bridge.bridge_node import SimBridge

    bridge = SimBridge(context=ros.context)
    try:
        sub = _node_inputs(bridge)[JOINT_COMMANDS]
        names = st.lists(st.sampled_from(JOINTS + ("elbow",)), max_size=6, unique=True)

        @FUZZ_NODE
        @given(names, st.lists(WILD, max_size=8), st.sampled_from(["kick_controller", "swing_generator",
                                                                    "rogue", ""]))
        def command(names, values, source):
            msg = JointState(name=names, position=values[:len(names)], velocity=values[len(names):],
                             effort=[])
            msg.header.frame_id = source
            sub.callback(msg)

        command()
    finally:
        bridge.destroy_node()


# -- CAN -------------------------------------------------------------------------------------------------
def test_a_random_frame_never_raises_and_never_puts_a_non_finite_reading_in(request):
    """Every configured bus's decoders (MIT, ODrive, the sensor board) with random frames -- on the ids they
    listen to half the time: a frame is placed and its feedback taken, or refused with a reason; a taken
    one leaves every joint reading finite (test_can_core also runs 10 000 through the real bus path)."""
    from test_can_core import can_config

    from hardware_bridge.core import SENSOR, BridgeCore
    from hardware_bridge.protocols.base import Frame

    cfg = can_config(request.node.name)
    core = BridgeCore(cfg, 0.002)
    # the ids the bridge listens to: each driver's reply ids for its motors (the MIT master id; an ODrive
    # node's 32 command ids), and the sensor board's
    listened = {cfg.sensors.base_id + k for k in range(1, 5)}
    for drivers in core._bus_drivers.values():
        for motor_id, driver in drivers:
            for i, mask in driver.reply_ids(motor_id):
                listened |= {c for c in range(0x800) if (c ^ i) & mask == 0}  # as BridgeCore._decode
    ids = st.one_of(st.integers(0, 0x7FF), st.sampled_from(sorted(listened)))

    @FUZZ
    @given(st.sampled_from(sorted(cfg.buses)), ids, st.binary(max_size=8), st.booleans())
    def frame(bus, arbitration_id, data, remote):
        f = Frame(arbitration_id, b"" if remote else data, is_remote=remote,
                  dlc=len(data) if remote else None)
        who, payload = core._decode(bus, f)
        if who is None:
            assert isinstance(payload, str) and payload
            return
        core._take_all([(who, payload)])
        if who == SENSOR:
            values = [*core.sensor_position.values(), *core.sensor_velocity.values()]
        else:
            r = core.readings[who]
            values = [r.position, r.velocity, r.effort]
        assert all(math.isfinite(v) for v in values), (bus, f, who, payload)

    frame()


# -- parameter files -------------------------------------------------------------------------------------
def _param_classes():
    from gait import params as g
    from hardware_bridge.bridge_node import HardwareBridgeParams
    from sim_bridge.bridge_node import SimBridgeParams
    from trials.recorder import RecorderParams
    from viz.node import VizParams
    from walker_ros.node import StreamParams
    from walker_ros.realtime import RealtimeParams

    return [g.RobotParams, g.GaitParams, g.SwingParams, g.EstimatorParams, g.ContactParams,
            g.NumericalSimParams, StreamParams, RealtimeParams, SimBridgeParams, HardwareBridgeParams,
            RecorderParams, VizParams]


def _shipped(cls) -> dict:
    """The values of the shipped params files that ``cls`` takes (each file's, where they make a valid
    set: sim.yaml's ``mode`` is the sim bridge's, not the hardware bridge's), its defaults elsewhere."""
    import yaml

    from walker_config import ParamError, from_mapping, param_specs, params_dir, unwrap_ros_params

    names = set(param_specs(cls))
    values = {n: s["default"] for n, s in param_specs(cls).items()}
    for path in sorted(params_dir().glob("*.yaml")):
        data = unwrap_ros_params(yaml.safe_load(path.read_text()))
        if isinstance(data, dict):
            merged = {**values, **{k: v for k, v in data.items() if k in names}}
            try:
                from_mapping(cls, merged)
            except ParamError:
                continue
            values = merged
    return values


NOT_OF_THE_TYPE = {bool: ["yes", 1, 0.0, None, [True]], str: [3, 2.5, None, ["a"], True],
                   int: ["1", 1.5, None, True, [1]], float: ["0.3", None, True, [0.3], {"x": 1}]}


@pytest.mark.parametrize("cls", _param_classes(), ids=lambda c: c.__name__)
def test_a_params_mapping_with_any_fault_is_refused_naming_the_key(cls):
    """Each parameter class from the shipped values with one fault -- a key missing, an unknown key, a
    value of another type, out of range, NaN or infinite: a missing key keeps its default; every other
    fault is a ParamError that names the key (and the source)."""
    from walker_config import ParamError, from_mapping, param_specs

    specs = param_specs(cls)
    base = _shipped(cls)

    def faults(name):
        spec = specs[name]
        kind = type(spec["default"])
        bad = [*NOT_OF_THE_TYPE[kind]]
        if kind in (int, float):
            bad += [v for v in (spec.get("lo"), spec.get("hi")) if v is not None]  # edges: maybe fine
            if spec.get("lo") is not None:
                bad.append(kind(spec["lo"] - 1))
            if spec.get("hi") is not None:
                bad.append(kind(spec["hi"] + 1))
            if kind is float:
                bad += [math.nan, math.inf, -math.inf]
        if spec.get("choices"):
            bad.append("not_" + spec["choices"][0])
        return st.sampled_from(bad)

    name_st = st.sampled_from(sorted(specs))

    @FUZZ_PARAMS
    @given(name_st.flatmap(lambda n: st.tuples(st.just(n), st.sampled_from(["missing", "extra", "value"]),
                                                faults(n))))
    def check(case):
        name, kind, value = case
        data = dict(base)
        if kind == "missing":
            del data[name]
        elif kind == "extra":
            data[name + "_typo"] = base[name]
        else:
            data[name] = value
        try:
            from_mapping(cls, data, "fuzz.yaml")
        except ParamError as err:
            assert "fuzz.yaml" in str(err)
            if kind != "missing":
                assert name in str(err), (kind, name, value, str(err))
            return
        assert kind == "missing" or (kind == "value" and _in_range(specs[name], value)), (kind, name, value)

    check()


def _in_range(spec: dict, value) -> bool:
    """A value of the field's type within its bounds (the edge values the faults include)."""
    kind = type(spec["default"])
    if kind in (int, float) and isinstance(value, kind) and not isinstance(value, bool):
        lo, hi = spec.get("lo"), spec.get("hi")
        return math.isfinite(value) and (lo is None or value >= lo) and (hi is None or value <= hi)
    return False
