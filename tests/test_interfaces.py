"""The ROS interface package walker_interfaces (interfaces/walker_interfaces, built by scripts/setup.sh):
installed where the ament index finds it, its messages hold the records' fields with the same names and
kinds, its constants are gait's enums, and its messages round-trip through rclpy's serializer."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from gait.contact import ContactKind
from gait.phase import Event, Phase
from gait.planner import GaitMode
from msgs_py import records
from msgs_py.typed import message_class, type_name

try:
    import walker_interfaces.msg as interfaces
except ImportError as err:  # setup builds it: without it the typed topics cannot run
    raise ImportError(f"walker_interfaces is not built ({err}): run make setup") from err

#: record -> its typed message
PAIRS = {records.WalkerState: interfaces.WalkerState, records.WalkerPhase: interfaces.WalkerPhase,
         records.WalkerPlan: interfaces.WalkerPlan, records.EnergyStatus: interfaces.EnergyStatus,
         records.StepSummary: interfaces.StepSummary}
#: the record field kinds and the ROS types that carry them
KINDS = {bool: {"boolean"}, int: {"uint8", "uint32"}, float: {"double"}}
SOURCE = Path(__file__).resolve().parents[1] / "interfaces" / "walker_interfaces"


def _typed_fields(msg_cls) -> list[tuple[str, str]]:
    return list(msg_cls.get_fields_and_field_types().items())


def test_the_package_is_installed_where_ros_finds_it():
    share = Path(get_package_share_directory("walker_interfaces"))
    for path in sorted((SOURCE / "msg").glob("*.msg")) + sorted((SOURCE / "srv").glob("*.srv")):
        assert (share / path.parent.name / path.name).read_text() == path.read_text(), path.name


def test_every_record_is_carried_by_its_message():
    assert set(PAIRS) == set(records.RECORDS)
    for record, msg_cls in PAIRS.items():
        assert message_class(record) is msg_cls
        assert type_name(record) == f"walker_interfaces/msg/{msg_cls.__name__}"


@pytest.mark.parametrize("record", list(PAIRS), ids=lambda r: r.__name__)
def test_a_typed_message_has_the_records_fields(record):
    typed = _typed_fields(PAIRS[record])
    assert typed[0] == ("stamp", "builtin_interfaces/Time")
    fields = [f for f in dataclasses.fields(record) if f.name not in ("stamp_sec", "stamp_nanosec")]
    assert [name for name, _ in typed[1:]] == [f.name for f in fields]
    for (name, ros_type), f in zip(typed[1:], fields, strict=True):
        assert ros_type in KINDS[type(f.default)], (name, ros_type)


def _constants(msg_cls, prefix: str) -> dict[str, int]:
    return {k[len(prefix):]: getattr(msg_cls, k) for k in dir(msg_cls) if k.startswith(prefix)}


def test_the_constants_are_gaits_enums():
    phase, plan = interfaces.WalkerPhase, interfaces.WalkerPlan
    for enum, msg_cls, prefix in ((Phase, phase, "PHASE_"), (Event, phase, "EVENT_"),
                                  (ContactKind, phase, "CONTACT_"), (GaitMode, plan, "MODE_")):
        assert {m.name: m.value for m in enum} == _constants(msg_cls, prefix), prefix


@given(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999),
       st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=17, max_size=17),
       st.booleans())
def test_a_state_round_trips_through_the_serializer(sec, nanosec, values, flag):
    msg = interfaces.WalkerState()
    msg.stamp.sec, msg.stamp.nanosec = sec, nanosec
    floats = [name for name, t in _typed_fields(interfaces.WalkerState) if t == "double"]
    assert len(floats) == len(values)
    for name, v in zip(floats, values, strict=True):
        setattr(msg, name, v)
    msg.stance_left = msg.contact_right = flag
    back = deserialize_message(serialize_message(msg), interfaces.WalkerState)
    assert back == msg and (back.stamp.sec, back.stamp.nanosec) == (sec, nanosec)
    assert all(math.isclose(getattr(back, n), v, rel_tol=0, abs_tol=0)
               for n, v in zip(floats, values, strict=True))


def test_the_services_take_their_arguments():
    from walker_interfaces.srv import Push, SetTargetSpeed

    req = Push.Request(force_n=10.0, duration_s=0.15)
    assert (req.force_n, req.duration_s) == (10.0, 0.15)
    assert set(Push.Response.get_fields_and_field_types()) == {"success", "message"}
    assert SetTargetSpeed.Request(speed_mps=0.35).speed_mps == 0.35
