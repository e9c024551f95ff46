"""The MJCF model of the boom-constrained biped (sim_bridge/model): compiles, steps cleanly, matches params.

"No MuJoCo warnings" over every model file, in the style of mujoco_menagerie's ``test/model_test.py``; the
mass model is checked against params/robot.yaml (seed 1 Table V) and gait/kinematics.py's leg-CoM model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

MODEL_DIR = Path(__file__).resolve().parent.parent / "sim_bridge" / "model"
MODEL_FILES = sorted(MODEL_DIR.glob("*.xml"))

JOINTS = (
    "boom_x",
    "boom_z",
    "boom_pitch",
    "left_hip",
    "left_leg",
    "left_spring",
    "right_hip",
    "right_leg",
    "right_spring",
)
ACTUATORS = ("left_hip", "right_hip", "left_leg", "right_leg")
LEGS = ("left", "right")

# params/robot.yaml
M_P_KG = 9.58
M_A_KG = 0.70
L0_M = 0.485
LEG_COM_AT_L0_M = 0.24
LEG_COM_LENGTH_RATIO = 0.5
K0_NPM = 10000.0

SIM_TIME_S = 2.0


def _step_for(model, data, seconds: float, check=None) -> None:
    """Step ``seconds`` by step count (a divergence resets ``data.time``); stop at the first warning."""
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
        if any(w.number for w in data.warning):
            return
        if check is not None:
            check()


def _load(path: Path):
    return mujoco.MjModel.from_xml_path(str(path))


def _id(model, objtype, name: str) -> int:
    return mujoco.mj_name2id(model, objtype, name)


def _joint_qadr(model, name: str) -> int:
    return int(model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, name)])


def _assert_no_warnings(data) -> None:
    counts = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}
    assert not counts, f"MuJoCo warnings: {counts}"


def _keyed_models() -> list[Path]:
    return [p for p in MODEL_FILES if _id(_load(p), mujoco.mjtObj.mjOBJ_KEY, "standing") >= 0]


def test_model_files_exist():
    names = {p.name for p in MODEL_FILES}
    assert {"robot.xml", "scene.xml"} <= names


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: p.name)
def test_compiles_and_steps_without_warnings(path: Path):
    """Every model file compiles (robot.xml alone too) and 2 s of stepping raise no warning and no NaN."""
    model = _load(path)
    data = mujoco.MjData(model)
    key = _id(model, mujoco.mjtObj.mjOBJ_KEY, "standing")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    # robot.xml alone has no floor and no keyframe: it falls freely on its boom for 2 s, still warning-free.
    _step_for(model, data, SIM_TIME_S)
    _assert_no_warnings(data)
    assert np.all(np.isfinite(data.qpos))
    assert np.all(np.isfinite(data.qvel))


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: p.name)
def test_named_joints_actuators_and_sensors(path: Path):
    model = _load(path)
    for name in JOINTS:
        assert _id(model, mujoco.mjtObj.mjOBJ_JOINT, name) >= 0, name
        for suffix in ("_pos", "_vel"):
            assert _id(model, mujoco.mjtObj.mjOBJ_SENSOR, name + suffix) >= 0, name + suffix
    for name in ACTUATORS:
        act = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        assert act >= 0, name
        # actuator names match the joint they drive
        assert int(model.actuator_trnid[act, 0]) == _id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    assert _id(model, mujoco.mjtObj.mjOBJ_SITE, "imu") >= 0
    for side in LEGS:
        hip = model.actuator(f"{side}_hip")
        np.testing.assert_allclose(hip.ctrlrange, [-18.0, 18.0])
        np.testing.assert_allclose(hip.forcerange, [-18.0, 18.0])
        leg_range = model.joint(f"{side}_leg").range
        np.testing.assert_allclose(L0_M + leg_range, [0.33, 0.53], atol=1e-12)
        np.testing.assert_allclose(model.actuator(f"{side}_leg").ctrlrange, leg_range)
        spring = model.joint(f"{side}_spring")
        np.testing.assert_allclose(spring.stiffness, K0_NPM)
        np.testing.assert_allclose(spring.range, [0.0, 0.08])


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: p.name)
def test_total_mass(path: Path):
    model = _load(path)
    assert abs(float(np.sum(model.body_mass)) - (M_P_KG + M_A_KG)) < 1e-6
    torso = _id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    assert abs(float(model.body_subtreemass[torso]) - (M_P_KG + M_A_KG)) < 1e-6
    for side in LEGS:
        thigh = _id(model, mujoco.mjtObj.mjOBJ_BODY, f"{side}_thigh")
        assert abs(float(model.body_subtreemass[thigh]) - M_A_KG) < 1e-6


def _leg_com_distance(model, data, side: str, leg_m: float, spring_m: float, hip_rad: float) -> float:
    data.qpos[:] = model.qpos0
    data.qpos[_joint_qadr(model, f"{side}_hip")] = hip_rad
    data.qpos[_joint_qadr(model, f"{side}_leg")] = leg_m
    data.qpos[_joint_qadr(model, f"{side}_spring")] = spring_m
    mujoco.mj_forward(model, data)
    thigh = _id(model, mujoco.mjtObj.mjOBJ_BODY, f"{side}_thigh")
    com_in_thigh = data.xmat[thigh].reshape(3, 3).T @ (data.subtree_com[thigh] - data.xpos[thigh])
    assert abs(com_in_thigh[0]) < 1e-12 and abs(com_in_thigh[1]) < 1e-12  # on the leg line
    return float(-com_in_thigh[2])


@pytest.mark.parametrize("side", LEGS)
@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: p.name)
def test_leg_com(path: Path, side: str):
    """Leg CoM 0.24 m from the hip at l0, moving 0.5 m per m of leg extension (gait/kinematics.py)."""
    model = _load(path)
    data = mujoco.MjData(model)
    assert _leg_com_distance(model, data, side, 0.0, 0.0, 0.0) == pytest.approx(LEG_COM_AT_L0_M, abs=1e-9)
    # the distance does not depend on the hip angle
    assert _leg_com_distance(model, data, side, 0.0, 0.0, 0.4) == pytest.approx(LEG_COM_AT_L0_M, abs=1e-9)
    ext = 0.04
    r_ext = _leg_com_distance(model, data, side, ext, 0.0, 0.0)
    assert (r_ext - LEG_COM_AT_L0_M) / ext == pytest.approx(LEG_COM_LENGTH_RATIO, abs=1e-9)
    # a positive spring deflection shortens the leg: the foot comes toward the hip
    foot = _id(model, mujoco.mjtObj.mjOBJ_SITE, f"{side}_foot")
    thigh = _id(model, mujoco.mjtObj.mjOBJ_BODY, f"{side}_thigh")
    for leg_m, spring_m in ((0.0, 0.0), (0.03, 0.0), (0.0, 0.05), (-0.1, 0.02)):
        _leg_com_distance(model, data, side, leg_m, spring_m, 0.0)
        length = np.linalg.norm(data.site_xpos[foot] - data.xpos[thigh])
        assert length == pytest.approx(L0_M + leg_m - spring_m, abs=1e-12)


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: p.name)
def test_hip_sign_foot_forward(path: Path):
    """A positive hip angle puts the foot forward: foot - hip = l u(phi) = l (sin phi, -cos phi)."""
    model = _load(path)
    data = mujoco.MjData(model)
    phi = 0.3
    for side in LEGS:
        _leg_com_distance(model, data, side, 0.0, 0.0, phi)
        foot = data.site(f"{side}_foot").xpos
        hip = data.body(f"{side}_thigh").xpos
        np.testing.assert_allclose(
            foot[[0, 2]] - hip[[0, 2]], L0_M * np.array([np.sin(phi), -np.cos(phi)]), atol=1e-12
        )


@pytest.mark.parametrize("path", _keyed_models(), ids=lambda p: p.name)
def test_standing_holds(path: Path):
    """From `standing`, hip motors off and leg targets as keyed, the robot stays up with its feet down."""
    model = _load(path)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, _id(model, mujoco.mjtObj.mjOBJ_KEY, "standing"))
    ctrl0 = data.ctrl.copy()
    for side in LEGS:
        assert data.ctrl[_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{side}_hip")] == 0.0
    mujoco.mj_forward(model, data)
    z_key = float(data.qpos[_joint_qadr(model, "boom_z")])
    feet = [_id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{side}_foot") for side in LEGS]
    radius = model.geom_size[feet, 0]
    # the keyframe is consistent: feet on the floor (sphere bottom at z = 0 within contact penetration)
    np.testing.assert_allclose(data.geom_xpos[feet, 2] - radius, 0.0, atol=1e-3)
    # springs loaded by the weight (about 4.8 mm each)
    for side in LEGS:
        assert 0.004 < data.qpos[_joint_qadr(model, f"{side}_spring")] < 0.0055

    def check():
        np.testing.assert_array_equal(data.ctrl, ctrl0)
        assert abs(data.qpos[_joint_qadr(model, "boom_z")] - z_key) < 0.02
        assert np.all(np.abs(data.geom_xpos[feet, 2]) < 0.01 + radius)

    _step_for(model, data, SIM_TIME_S, check)
    _assert_no_warnings(data)
    assert np.all(np.isfinite(data.qpos))
    # the foot sphere still touches the floor: its centre is at the radius, within 1 cm
    np.testing.assert_allclose(data.geom_xpos[feet, 2] - radius, 0.0, atol=0.01)
    # and in fact the keyframe is a static equilibrium
    assert abs(data.qpos[_joint_qadr(model, "boom_z")] - z_key) < 1e-4
    assert float(np.max(np.abs(data.qvel))) < 1e-3
    for side in LEGS:
        assert abs(data.qpos[_joint_qadr(model, f"{side}_hip")]) == pytest.approx(0.15, abs=1e-3)
