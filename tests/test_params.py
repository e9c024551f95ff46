"""Parameter files: defaults, and errors that name the file and the key."""

import dataclasses

import pytest

from gait.params import GaitParams, NumericalSimParams, RobotParams
from walker_config import ParamError, from_mapping, load_yaml, param_specs


@pytest.mark.parametrize("cls,name", [(RobotParams, "robot"), (GaitParams, "gait"),
                                      (RobotParams, "numerical_robot"), (GaitParams, "numerical_gait"),
                                      (NumericalSimParams, "numerical_sim")])
def test_shipped_files_load(repo_root, cls, name):
    params = load_yaml(cls, repo_root / "params" / f"{name}.yaml")
    assert dataclasses.is_dataclass(params)


def test_table_v_defaults(repo_root):
    robot = load_yaml(RobotParams, repo_root / "params" / "robot.yaml")
    gait = load_yaml(GaitParams, repo_root / "params" / "gait.yaml")
    assert (robot.m_p_kg, robot.m_a_kg, robot.l0_m) == (9.58, 0.70, 0.485)
    assert (gait.la_ii_m, gait.ha_ii_m, gait.ha_iii_m, gait.la_iv_m) == (0.085, 0.280, 0.032, 0.30)
    gait.validate_against(robot)


def test_unknown_key_names_key_and_file(tmp_path):
    f = tmp_path / "robot.yaml"
    f.write_text("m_p_kgg: 9.0\n")
    with pytest.raises(ParamError, match=r"robot\.yaml: unknown key 'm_p_kgg'.*did you mean m_p_kg"):
        load_yaml(RobotParams, f)


@pytest.mark.parametrize("data,pattern", [
    ({"m_p_kg": -1.0}, r"m_p_kg: must be > 0"),
    ({"m_a_kg": "heavy"}, r"m_a_kg: must be a number"),
    ({"k0_npm": float("nan")}, r"k0_npm: must be finite"),
    ({"swing_mass_at_foot": 1}, r"swing_mass_at_foot: must be true or false"),
    ({"leg_min_m": 0.6}, r"leg_min_m < l0_m <= leg_max_m"),
])
def test_bad_robot_values(data, pattern):
    with pytest.raises(ParamError, match=pattern):
        from_mapping(RobotParams, data, "robot.yaml")


def test_bad_gait_values():
    with pytest.raises(ParamError, match="condition: must be one of"):
        from_mapping(GaitParams, {"condition": "condition_3"}, "gait.yaml")
    with pytest.raises(ParamError, match="la_iv_m: stride 1.0 m is longer than two legs"):
        from_mapping(GaitParams, {"la_iv_m": 1.0}).validate_against(RobotParams())
    with pytest.raises(ParamError, match="ha_iii_m"):
        from_mapping(GaitParams, {"ha_iii_m": 0.4}).validate_against(RobotParams())


def test_ros_params_layout_and_plain_layout_agree(tmp_path):
    ros = tmp_path / "a.yaml"
    ros.write_text("/**:\n  ros__parameters:\n    kp: 0.7\n")
    plain = tmp_path / "b.yaml"
    plain.write_text("kp: 0.7\n")
    assert load_yaml(GaitParams, ros) == load_yaml(GaitParams, plain)


def test_missing_and_invalid_files(tmp_path):
    with pytest.raises(ParamError, match="cannot read"):
        load_yaml(RobotParams, tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1\n")
    with pytest.raises(ParamError, match="not valid YAML"):
        load_yaml(RobotParams, bad)


def test_specs_carry_units():
    specs = param_specs(GaitParams)
    assert specs["kp"]["unit"] == "(m/s)/J"
    assert all(s["doc"] for s in specs.values())
