"""params/can.yaml validation and the transmissions (hardware_bridge.config)."""

from __future__ import annotations

import copy

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from hardware_bridge.config import JointConfig, from_dict, load_can_config
from walker_config import ParamError, can_config

RAW = yaml.safe_load(can_config().read_text())


def test_the_shipped_file_loads():
    cfg = load_can_config()
    assert set(cfg.joints) == {"left_hip", "left_leg", "right_hip", "right_leg"}
    assert cfg.joints["left_leg"].protocol == "odrive"


@pytest.mark.parametrize(("path", "value", "words"), [
    (("joints", "left_hip", "motor_id"), 4000, ["joints.left_hip", "motor_id", "2047"]),
    (("joints", "right_leg", "protocol"), "canopen", ["joints.right_leg", "protocol"]),
    (("joints", "left_hip", "bus"), "can7", ["joints.left_hip", "bus", "can7"]),
    (("joints", "left_hip", "model"), "AK99", ["joints.left_hip", "model"]),
    (("joints", "left_hip", "kp_gain"), 1.0, ["joints.left_hip", "kp_gain"]),
    (("joints", "left_leg", "motor_id"), 1, ["joints.left_leg", "motor_id", "left_hip"]),
    (("joints", "left_hip", "position_max"), -2.0, ["joints.left_hip", "position_min"]),
    (("joints", "left_hip", "position_max"), 20.0, ["joints.left_hip", "MIT frame range"]),
    (("safety", "watchdog_periods"), 0, ["safety", "watchdog_periods"]),
    (("buses", "can0", "bitrate"), 5_000_000, ["buses.can0", "bitrate"]),
])
def test_a_wrong_value_names_the_joint_and_key(path, value, words):
    raw = copy.deepcopy(RAW)
    node = raw
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ParamError) as err:
        from_dict(raw, "can.yaml")
    assert all(w in str(err.value) for w in words), str(err.value)


def test_a_missing_joint_is_named():
    raw = copy.deepcopy(RAW)
    del raw["joints"]["right_hip"]
    with pytest.raises(ParamError, match="missing right_hip"):
        from_dict(raw, "can.yaml")


TABLE = JointConfig(transmission="table", mode="position", table_motor_rad=(-10.0, 0.0, 10.0, 30.0),
                    table_joint=(0.05, 0.0, -0.04, -0.1), position_min=-0.1, position_max=0.05,
                    zero_offset_rad=1.0)


@pytest.mark.parametrize("joint", [
    JointConfig(direction=-1, gear_ratio=9.0, zero_offset_rad=0.3),
    JointConfig(transmission="linear", m_per_rad=0.0016, direction=-1, zero_offset_rad=2.0),
    TABLE,
])
@given(x=st.floats(-0.1, 0.05))
def test_transmissions_round_trip(joint, x):
    assert joint.to_joint(joint.to_motor(x)) == pytest.approx(x, abs=1e-12)
    m = joint.to_motor(x)
    h = 1e-6
    numeric = (joint.to_joint(m + h) - joint.to_joint(m - h)) / (2 * h)
    if joint.transmission != "table" or min(abs(m - 1.0 - b) for b in joint.table_motor_rad) > 1e-5:
        assert joint.slope(m) == pytest.approx(numeric, rel=1e-6)


def test_a_table_must_be_monotone():
    with pytest.raises(ParamError, match="strictly monotone"):
        JointConfig(transmission="table", table_motor_rad=(0.0, 1.0, 2.0), table_joint=(0.0, 1.0, 0.5))
