"""Fuzzing (issue 20 item 4): every decoder of a subscribed topic, and every raw subscription of the five
controllers, with 10 000 generated messages each -- valid ones, wrong lengths, wrong layouts, flipped
bytes, huge length fields, NaN, infinity, values out of range; the CAN decoders with 10 000 random frames;
the typed subscriptions (``/cmd_vel``, ``/walker/step_length``, the sim bridge's ``/joint_commands``) and
the params files' classes with TYPED_EXAMPLES and PARAM_EXAMPLES. No exception escapes a decoder but its
own error (which names the field where there is one); no exception escapes a node's callback; every
message a node's decoder refuses is counted in its ``rejected``, and every bad parameter is named."""

from __future__ import annotations

import dataclasses
import math
import os
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from msgs_py.joints import joint_state_cdr, joint_state_from_cdr
from msgs_py.records import CodecError
from msgs_py.tap import TapError, pack, unpack
from msgs_py.topics import JOINT_COMMANDS, JOINT_STATES
from msgs_py.typed import NAN_MEANS_NONE, TOPICS, enum_values, from_cdr, to_cdr, typed_wire

pytestmark = pytest.mark.slow  # 10 000 examples per decoder

EXAMPLES = int(os.environ.get("WALKER_FUZZ_EXAMPLES", "10000"))  # a quick look: fewer
NODE_EXAMPLES = int(os.environ.get("WALKER_FUZZ_NODE_EXAMPLES", "10000"))
TYPED_EXAMPLES = int(os.environ.get("WALKER_FUZZ_TYPED_EXAMPLES", "2000"))
PARAM_EXAMPLES = int(os.environ.get("WALKER_FUZZ_PARAM_EXAMPLES", "2000"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
FUZZ_TYPED = settings(FUZZ, max_examples=TYPED_EXAMPLES)
FUZZ_PARAMS = settings(FUZZ, max_examples=PARAM_EXAMPLES)
JOINTS = ("boom_x", "boom_z", "boom_pitch", "left_hip", "left_leg", "left_spring", "right_hip", "right_leg",
          "right_spring")
WILD = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e308, -1e308, 5e-324]))


def _flip(image: bytes, edits: list[tuple[int, int]]) -> bytes:
    out = bytearray(image)
    for at, byte in edits:
        out[at % len(out)] = byte
    return bytes(out)


# The decoders take BATCH messages per hypothesis example, made by a random generator from the example's
# seed (a hypothesis strategy's draw per message costs a millisecond or more, and st.randoms() records
# every call as a draw; these cost microseconds): EXAMPLES messages per decoder in EXAMPLES // BATCH
# examples, each reproducible from its seed (in the failure report).
BATCH = 100
FUZZ_BATCHES = settings(FUZZ, max_examples=max(EXAMPLES // BATCH, 1))
_EXTREME = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 0.0, -0.0]
_ODD_BYTES = [0x00, 0x01, 0x02, 0x7F, 0x80, 0xC8, 0xFE, 0xFF]


def _float(rng) -> float:
    r = rng.random()
    if r < 0.1:
        return rng.choice(_EXTREME)
    return rng.uniform(-1e3, 1e3) if r < 0.9 else rng.uniform(-1e300, 1e300)


def _mutate(rng, image: bytes) -> bytes:
    """What goes wrong on a wire (as :func:`mutations`), drawn from ``rng``."""
    kind = rng.randrange(7)
    if kind == 0 or not image:
        return image
    if kind == 1:
        return image[:rng.randrange(len(image))]
    if kind == 2:
        return image + rng.randbytes(rng.randrange(1, 25))
    if kind in (3, 4):
        pick = (lambda: rng.randrange(256)) if kind == 3 else (lambda: rng.choice(_ODD_BYTES))
        return _flip(image, [(rng.randrange(len(image)), pick()) for _ in range(rng.randrange(1, 7))])
    if kind == 5:  # a length or count field made huge (a CDR sequence or string length)
        at = rng.randrange(0, max(len(image) - 4, 1), 4)
        return image[:at] + rng.choice([b"\xff\xff\xff\x7f", b"\xff\xff\xff\xff"]) + image[at + 4:]
    return rng.randbytes(rng.randrange(401))


def _record_image(rng, cls) -> bytes:
    """A typed record's image with random field values: floats of any size now and then NaN or infinite,
    enums from their constants, counters of any size."""
    wire = typed_wire(cls)
    enums = dict(wire.enums)
    values = []
    for k, name in enumerate(wire.names):
        if k in wire.floats:
            values.append(_float(rng))
        elif k in wire.bools:
            values.append(rng.random() < 0.5)
        elif k in enums:
            values.append(rng.choice(sorted(enums[k])))
        else:
            values.append(rng.randrange(2**31) if name == "stamp_sec" else rng.randrange(2**32))
    return b"\x00\x01\x00\x00" + wire.struct.pack(*values)


def _joint_image(rng) -> bytes:
    names = rng.sample(JOINTS + ("elbow", ""), rng.randrange(11))
    cols = tuple([_float(rng) for _ in names] for _ in range(3))
    return joint_state_cdr(rng.randrange(2**31), rng.randrange(10**9), "", tuple(names), cols)


def _tap_image(rng) -> bytes:
    topics = [("/joint_states", "sensor_msgs/msg/JointState"), ("/walker/state", "x/msg/Y")]
    entries = [(rng.randrange(2), rng.randrange(-2**63, 2**63), rng.randbytes(rng.randrange(41)))
               for _ in range(rng.randrange(6))]
    return pack(topics, entries)


SEEDS = st.integers(0, 2**32 - 1)


def _batch(seed: int, make) -> list[bytes]:
    rng = random.Random(seed)
    return [_mutate(rng, make(rng)) for _ in range(BATCH)]


@pytest.mark.parametrize("topic", sorted(TOPICS))
def test_a_typed_record_decoder_returns_a_valid_record_or_names_the_fault(topic):
    cls = TOPICS[topic]
    enums = enum_values(cls)

    @FUZZ_BATCHES
    @given(SEEDS)
    def check(seed):
        for data in _batch(seed, lambda r: _record_image(r, cls)):
            try:
                record = from_cdr(cls, data, topic)
            except CodecError as err:
                assert err.topic == topic, data.hex()
                continue
            for f in dataclasses.fields(record):
                v = getattr(record, f.name)
                if isinstance(v, float):
                    assert math.isfinite(v) or (math.isnan(v) and cls in NAN_MEANS_NONE), (f.name, data.hex())
            for field, allowed in enums.items():
                assert getattr(record, field) in allowed, (field, data.hex())
            assert cls in NAN_MEANS_NONE or from_cdr(cls, to_cdr(record), topic) == record, data.hex()

    check()


@FUZZ_BATCHES
@given(SEEDS)
def test_the_joint_state_reader_returns_a_finite_sample_or_names_the_fault(seed):
    for data in _batch(seed, _joint_image):
        try:
            sample = joint_state_from_cdr(data, JOINT_STATES)
        except CodecError as err:
            assert err.topic == JOINT_STATES, data.hex()
            continue
        for column in (sample.position, sample.velocity, sample.effort):
            assert all(math.isfinite(v) for v in column.values()), data.hex()


@FUZZ_BATCHES
@given(SEEDS)
def test_the_tap_reader_returns_its_messages_or_a_tap_error(seed):
    for data in _batch(seed, _tap_image):
        try:
            topics, messages = unpack(data)
        except TapError:
            continue
        names = {name for name, _ in topics}
        assert all(topic in names and isinstance(payload, bytes) for topic, _, payload in messages), \
            data.hex()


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
    seen = {"refused": 0, "sent": 0}
    make = _joint_image if topic == JOINT_STATES else (lambda r: _record_image(r, TOPICS[topic]))

    @settings(FUZZ, max_examples=max(NODE_EXAMPLES // BATCH, 1))
    @given(SEEDS)
    def feed(seed):
        for data in _batch(seed, make):
            before = node.rejected[topic]
            sub.callback(data)  # nothing may escape
            counted = node.rejected[topic] - before
            seen["sent"] += 1
            if _refused(topic, data):
                seen["refused"] += 1
                assert counted == 1, (node.get_name(), topic, data.hex())
            else:
                assert counted in (0, 1), (node.get_name(), topic, data.hex())

    feed()
    assert seen["sent"] >= NODE_EXAMPLES and seen["refused"] > seen["sent"] // 10, (node.get_name(), seen)


def test_no_fuzzed_message_escapes_a_controller_node_and_every_refusal_is_counted(ros):
    """Each controller's raw subscriptions (``/joint_states`` and the walker records) with NODE_EXAMPLES
    messages each, valid ones among them so the nodes also act on what they take; the typed subscriptions
    of the energy planner (``/cmd_vel``, ``/walker/step_length``) with any float (TYPED_EXAMPLES)."""
    nodes = _controllers(ros.context)
    try:
        fuzzed = set()
        for node in nodes:
            for topic, sub in _node_inputs(node).items():
                if not sub.raw or (topic != JOINT_STATES and topic not in TOPICS):
                    continue
                _fuzz_subscription(node, topic, sub)
                fuzzed.add((node.get_name(), topic))
        samples = {"/walker/plan", "/walker/phase", "/walker/state"}
        assert fuzzed == {("state_estimator", JOINT_STATES), ("phase_detector", "/walker/state"),
                          ("phase_detector", "/walker/plan"), ("energy_planner", "/walker/state"),
                          ("energy_planner", "/walker/phase"), *(("kick_controller", t) for t in samples),
                          *(("swing_generator", t) for t in samples)}
        planner = next(n for n in nodes if n.get_name() == "energy_planner")
        inputs = _node_inputs(planner)
        from geometry_msgs.msg import Twist, Vector3
        from std_msgs.msg import Float64

        @FUZZ_TYPED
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

        @FUZZ_TYPED
        @given(names, st.lists(WILD, max_size=8), st.sampled_from(["kick_controller", "swing_generator",
                                                                    "rogue", ""]))
        def command(names, values, source):
            msg = JointState(name=names, position=values[:len(names)], velocity=values[len(names):],
                             effort=[])
            msg.header.frame_id = source
            sub.callback(serialize_message(msg))  # the bridges read /joint_commands raw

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
