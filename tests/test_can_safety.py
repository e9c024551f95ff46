"""The safety state machine (hardware_bridge.safety): DESIGN §5, pure, in periods."""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

from hardware_bridge.config import load_can_config
from hardware_bridge.safety import CommandError, JointReading, SafetyMachine, State

PERIOD_S = 0.002
CONFIG = load_can_config()
FRESH = {j: JointReading(position=0.0, age_periods=0) for j in CONFIG.joints}


def machine(**safety) -> SafetyMachine:
    m = SafetyMachine(CONFIG.joints, dataclasses.replace(CONFIG.safety, **safety), PERIOD_S)
    m.configure()
    return m


def armed(**safety) -> SafetyMachine:
    m = machine(**safety)
    m.tick(FRESH)
    ok, why = m.arm()
    assert ok, why
    return m


def test_nothing_is_energized_before_arm():
    m = machine()
    plan = m.tick(FRESH)
    assert m.state is State.INACTIVE
    assert {a.kind for a in plan.actions.values()} == {"poll"}
    assert {what for _, what in plan.once} == {"disable"}
    assert not m.command(effort={"left_hip": 1.0})  # not acted on
    assert {a.kind for a in m.tick(FRESH).actions.values()} == {"poll"}


def test_arm_is_refused_while_a_motor_is_silent_and_names_it():
    m = machine()
    m.tick({**FRESH, "right_leg": JointReading(age_periods=10**9)})
    ok, why = m.arm()
    assert not ok and "right_leg" in why and "no reply" in why
    assert m.state is State.INACTIVE


def test_arm_enables_and_ramps_efforts_in_from_zero():
    m = armed(arm_ramp_s=0.01)  # 5 periods
    plan = m.tick(FRESH)
    assert {what for _, what in plan.once} == {"enable"}
    efforts = []
    for _ in range(6):
        m.command(effort={"left_hip": 10.0, "right_hip": 10.0},
                  position={"left_leg": 0.01, "right_leg": 0.01})
        efforts.append(m.tick(FRESH).actions["left_hip"].effort)
    assert efforts[0] == pytest.approx(4.0)  # 2nd period of 5
    assert efforts[-1] == pytest.approx(10.0)
    assert efforts == sorted(efforts)
    assert m.state is State.ACTIVE


def test_watchdog_damps_every_joint_within_two_periods():
    m = armed(arm_ramp_s=0.0, watchdog_periods=2)
    m.tick(FRESH)
    m.command(effort={"left_hip": 1.0, "right_hip": 1.0}, velocity={"left_leg": 0.0, "right_leg": 0.0})
    assert m.tick(FRESH).actions["left_hip"].kind == "command"  # the fresh command
    assert m.tick(FRESH).actions["left_hip"].kind == "command"  # 1 period stale: held
    plan = m.tick(FRESH)  # 2 periods stale
    assert m.state is State.DAMPING and "watchdog" in m.reason
    assert {a.kind for a in plan.actions.values()} == {"damping"}
    assert {what for _, what in plan.once} == {"enter_damping"}
    assert plan.actions["left_leg"].kd == CONFIG.joints["left_leg"].damping_kd


def test_the_watchdog_names_the_source_that_last_commanded_the_joint():
    m = armed(arm_ramp_s=0.0, watchdog_periods=2)
    m.command(effort={"left_hip": 1.0, "right_hip": 1.0}, source="swing_generator")
    for _ in range(3):
        m.tick(FRESH)
    assert m.state is State.DAMPING
    assert "left_hip" in m.reason and "last from swing_generator" in m.reason, m.reason


def test_one_silent_controller_is_enough_for_the_watchdog():
    m = armed(arm_ramp_s=0.0, watchdog_periods=2)
    for _ in range(3):  # the swing generator (hips) goes quiet, the kick controller (legs) goes on
        m.command(velocity={"left_leg": 0.0, "right_leg": 0.0})
        if _ == 0:
            m.command(effort={"left_hip": 1.0, "right_hip": 1.0})
        m.tick(FRESH)
    assert m.state is State.DAMPING and "hip" in m.reason


def test_damping_then_disabled_after_damping_s():
    m = armed(arm_ramp_s=0.0, watchdog_periods=1, damping_s=0.01)
    m.command(effort={"left_hip": 1.0})
    m.tick(FRESH)
    m.tick(FRESH)
    assert m.state is State.DAMPING
    kinds = [m.tick(FRESH) for _ in range(6)]
    assert m.state is State.INACTIVE
    assert any(("left_hip", "disable") in p.once for p in kinds)
    assert {a.kind for a in kinds[-1].actions.values()} == {"poll"}


def test_estop_disables_at_once_and_latches_until_clear():
    m = armed(arm_ramp_s=0.0)
    m.tick(FRESH)
    m.estop("test")
    plan = m.tick(FRESH)
    assert m.state is State.ESTOP
    assert {what for _, what in plan.once} == {"estop"}
    assert {a.kind for a in plan.actions.values()} == {"poll"}
    assert not m.arm()[0]
    assert m.clear()[0] and m.state is State.INACTIVE
    m.tick(FRESH)
    assert m.arm()[0]


@pytest.mark.parametrize(("reading", "words"), [
    (JointReading(position=2.0, age_periods=0), ["left_hip", "position"]),
    (JointReading(velocity=100.0, age_periods=0), ["left_hip", "speed"]),
    (JointReading(error_code=0x4, age_periods=0), ["left_hip", "error code 0x4"]),
    (JointReading(temperature_c=95.0, age_periods=0), ["left_hip", "degC"]),
    (JointReading(age_periods=50), ["left_hip", "no reply"]),
    # a sensor fault: an ODrive's float32 estimates can carry NaN or inf (a NaN compares false with any
    # limit, so each is checked for being a number before its range)
    (JointReading(position=math.nan, age_periods=0), ["left_hip", "position", "nan", "not a finite number"]),
    (JointReading(velocity=math.nan, age_periods=0), ["left_hip", "velocity", "nan", "not a finite number"]),
    (JointReading(velocity=-math.inf, age_periods=0), ["left_hip", "velocity", "-inf"]),
    (JointReading(effort=math.nan, age_periods=0), ["left_hip", "effort", "nan"]),
])
def test_a_fault_damps_and_names_the_joint(reading, words):
    m = armed(arm_ramp_s=0.0)
    m.tick(FRESH)
    plan = m.tick({**FRESH, "left_hip": reading})
    assert m.state is State.FAULT
    assert all(w in m.reason for w in words), m.reason
    assert {a.kind for a in plan.actions.values()} == {"damping"}
    assert not m.arm()[0]


def test_commands_are_limit_checked():
    m = armed(arm_ramp_s=0.0)
    m.tick(FRESH)
    m.command(effort={"left_hip": 25.0}, position={"left_leg": 0.09})  # beyond, within command_margin
    for _ in range(100):  # the leg moves to its stop at velocity_max (the next test)
        plan = m.tick(FRESH)
        m.command(effort={"left_hip": 25.0}, position={"left_leg": 0.09})
    assert plan.actions["left_hip"].effort == CONFIG.joints["left_hip"].effort_max
    assert plan.actions["left_leg"].position == CONFIG.joints["left_leg"].position_max
    assert m.clamped["left_hip"] and m.clamped["left_leg"]


def test_a_position_target_moves_at_most_velocity_max_per_period():
    """A leg's position command beyond its stop (within command_margin) is clamped to the stop; and a jump
    there is sent as a move at velocity_max, not one period's step (which would be the drive's whole speed:
    in fault_matrix's runs the emulated leg hit 20 m/s and faulted on its speed)."""
    m = armed(arm_ramp_s=0.0)
    m.tick(FRESH)  # held at 0.0 (the reading at arm)
    leg = CONFIG.joints["left_leg"]
    step = leg.velocity_max * PERIOD_S
    sent = []
    for _ in range(40):
        m.command(position={"left_leg": 0.09, "right_leg": 0.0}, source="kick_controller")
        sent.append(m.tick(FRESH).actions["left_leg"].position)
    assert sent[0] == pytest.approx(step)
    assert all(b - a <= step + 1e-12 for a, b in zip([0.0, *sent], sent, strict=False))
    assert sent[-1] == pytest.approx(leg.position_max)  # then it stays at the stop
    assert m.clamped["left_leg"] >= 40 and not m.clamped["right_leg"]
    assert m.clamped_from == {"kick_controller": m.clamped["left_leg"]}  # who sent them
    assert m.state is State.ACTIVE


def test_a_command_far_beyond_a_limit_is_refused_naming_the_joint_and_the_limit():
    """Beyond a limit by more than command_margin (25 %) of its range: a controller gone wrong (in
    fault_matrix's runs a source sending 1000 was clamped, and the robot flailed into a stop 0.2-2.7 s
    later); refused, so its commands stop and the watchdog damps. Within the margin: clamped."""
    m = armed(arm_ramp_s=0.0)
    m.tick(FRESH)
    for kw, words in (({"effort": {"left_hip": 1000.0}}, "left_hip: effort command 1000 is beyond its limits "
                                                          "[-18, 18]"),
                      ({"position": {"left_leg": -0.21}}, "left_leg: position command -0.21"),
                      ({"velocity": {"right_leg": 3.8}}, "right_leg: velocity command 3.8")):
        with pytest.raises(CommandError, match=re.escape(words)):
            m.command(**kw)
    assert m.command(effort={"left_hip": 26.0}, position={"left_leg": -0.2})  # 1.44 x, 45 mm beyond: clamped
    plan = m.tick(FRESH)
    assert plan.actions["left_hip"].effort == CONFIG.joints["left_hip"].effort_max and m.clamped["left_hip"]


def test_a_command_the_joint_cannot_take_is_refused_by_name():
    m = armed()
    with pytest.raises(CommandError, match="left_leg: position joint, cannot take a effort"):
        m.command(effort={"left_leg": 1.0})
    with pytest.raises(CommandError, match="left_hip"):
        m.command(effort={"left_hip": float("nan")})


def test_a_leg_velocity_is_integrated_into_its_target():
    m = armed(arm_ramp_s=0.0)
    m.tick(FRESH)
    m.command(position={"left_leg": 0.0}, velocity={"left_leg": 0.1})
    sent = []
    for _ in range(3):
        m.command(velocity={"left_leg": 0.1})  # keep the watchdog fed
        sent.append(m.tick(FRESH).actions["left_leg"].position)
    assert sent == pytest.approx([0.0, 0.1 * PERIOD_S, 0.2 * PERIOD_S])
