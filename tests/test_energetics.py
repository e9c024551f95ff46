"""What walking costs (gait.energetics, trials.compare): the meter's integrals against their closed forms,
its windows, the motor table, the metered simulator's physics, and the continuous-feedback baseline's
behaviour against the intermittent controller's (issue 22 item 6)."""

from __future__ import annotations

import dataclasses
import math

import pytest
from conftest import REPO_ROOT, run_json
from hypothesis import given, settings
from hypothesis import strategies as st

from gait.energetics import EnergyMeter, Motor, Totals, cost_of_transport, load_motors
from gait.phase import DS
from trials.batch import run_trial
from trials.commands.common import load_walking_params, params_files
from trials.compare import HIPS, LEGS, MeteredSim
from walker_config import params_file

finite = st.floats(-500.0, 500.0, allow_nan=False)


def _feed(meter: EnergyMeter, n: int, dt: float, effort: float, velocity: float, joint: str = "j") -> None:
    for k in range(n):
        meter.sample(k * dt, {"boom_x": 0.3 * k * dt}, {joint: velocity}, {joint: effort})


@settings(max_examples=60, deadline=None)
@given(effort=finite, velocity=st.floats(-20.0, 20.0, allow_nan=False), n=st.integers(2, 50),
       dt=st.floats(1e-4, 1e-2), k=st.floats(0.01, 20.0), r=st.floats(0.0, 2.0))
def test_constant_power_integrates_to_its_closed_form(effort, velocity, n, dt, k, r):
    meter = EnergyMeter(["j"], {"j": Motor("m", k, r)})
    _feed(meter, n, dt, effort, velocity)
    tot = meter.totals()
    span = (n - 1) * dt
    p, loss = effort * velocity, r * (effort / k) ** 2
    assert tot.work_j["j"] == pytest.approx(abs(p) * span, rel=1e-9, abs=1e-12)
    assert tot.positive_work_j["j"] == pytest.approx(max(p, 0.0) * span, rel=1e-9, abs=1e-12)
    assert tot.copper_loss_j["j"] == pytest.approx(loss * span, rel=1e-9, abs=1e-12)
    assert tot.electrical_j["j"] == pytest.approx(max(p + loss, 0.0) * span, rel=1e-9, abs=1e-12)
    assert tot.peak_effort["j"] == abs(effort)
    assert tot.x_m == pytest.approx(0.3 * span)


def test_a_linear_ramp_of_power_is_integrated_exactly():
    """The trapezoid rule is exact for a power linear in time that keeps its sign: v = 2 t, F = 3 N ->
    int_0^1 6 t dt = 3 J."""
    meter = EnergyMeter(["j"])
    for k in range(11):
        t = k / 10
        meter.sample(t, {}, {"j": 2 * t}, {"j": 3.0})
    assert meter.totals().work_j["j"] == pytest.approx(3.0, rel=1e-12)
    assert meter.totals().electrical_j == {}  # no motor: no electrical estimate


def test_a_window_is_the_difference_of_two_totals_and_its_peaks_are_its_own():
    meter = EnergyMeter(["j"], {"j": Motor("m", 1.0, 1.0)})
    _feed(meter, 11, 0.1, 5.0, 1.0)  # 0 .. 1 s at 5 W, peak 5
    start = meter.totals()
    meter.reset_peaks()
    for k in range(11, 21):  # 1.1 .. 2.0 s at 2 W
        meter.sample(k * 0.1, {"boom_x": 0.3 * k * 0.1}, {"j": 1.0}, {"j": 2.0})
    window = meter.totals().since(start)
    assert window.t_s == pytest.approx(1.0)
    assert window.x_m == pytest.approx(0.3)
    # the first interval (1.0 -> 1.1 s) goes from 5 W to 2 W: 0.35 J; then 0.9 s at 2 W
    assert window.work_j["j"] == pytest.approx(0.35 + 1.8)
    assert window.peak_effort["j"] == 2.0


def test_cost_of_transport_and_a_window_without_distance():
    assert cost_of_transport(100.0, 10.0, 10.0, 2.0) == pytest.approx(0.5)
    assert math.isnan(cost_of_transport(100.0, 10.0, 10.0, 0.0))
    summary = Totals(1.0, 0.0, {"j": 1.0}, {"j": 1.0}, {}, {}, {"j": 1.0}).summary(10.0, 9.81)
    assert summary["cot_mechanical"] is None  # JSON-ready: no NaN
    assert summary["cot_electrical"] is None  # no motors


def test_motor_constants_are_checked_and_the_table_names_a_missing_motor(tmp_path):
    with pytest.raises(ValueError, match="motor x"):
        Motor("x", 0.0, 0.1)
    motors = load_motors(params_file("motors.yaml"))
    assert set(motors) == set(HIPS + LEGS)
    assert motors["left_hip"].effort_per_amp == pytest.approx(0.091 * 9, rel=1e-3)  # Kt times the 9:1 gear
    bad = tmp_path / "motors.yaml"
    bad.write_text("motors: {A: {effort_per_amp: 1.0, resistance_ohm: 0.1}}\njoints: {left_hip: B}\n")
    with pytest.raises(ValueError, match="left_hip.*'B'"):
        load_motors(bad)
    for text, match in (("motors: [1, 2\n", "not YAML"), ("- a list\n", "expected the mappings"),
                        ("motors: {A: {effort_per_amp: 1.0}}\njoints: {left_hip: A}\n", "resistance_ohm")):
        bad.write_text(text)
        with pytest.raises(ValueError, match=match):
            load_motors(bad)


def _walking(files=None):
    return load_walking_params(files or params_files())


def test_the_metered_simulator_walks_the_plain_simulators_steps():
    """MeteredSim steps one physics step at a time to meter each: the trial is the same, step for step."""
    robot, gait, swing, contact = _walking()
    plain = run_trial(robot, gait, swing, duration_s=3.0, contact=contact)
    meter = EnergyMeter(HIPS + LEGS)
    metered = run_trial(robot, gait, swing, duration_s=3.0, contact=contact,
                        sim=MeteredSim(meter, keyframe="ready"))
    assert [s.as_dict() for s in metered.steps] == [s.as_dict() for s in plain.steps]
    assert meter.totals().t_s == pytest.approx(3.0)


def test_metering_at_the_control_rate_misses_the_legs_fast_servo_mode():
    """What the compare docstring says of a 1 kHz meter (a bag's /joint_states) against the physics step:
    the hips' work within 2 %, the legs' 1-15 % low and their peak force well below (the touchdown spike
    and the carriage mode are faster than 1 ms; ~4 % and half with E19's blend, ~15 % without)."""
    robot, gait, swing, contact = _walking()
    fine, coarse = EnergyMeter(HIPS + LEGS), EnergyMeter(HIPS + LEGS)

    def on_tick(tick, sim):
        s = sim.sensors()
        coarse.sample(s.time_s, s.position, s.velocity, s.effort)

    run_trial(robot, gait, swing, duration_s=6.0, contact=contact, on_tick=on_tick,
              sim=MeteredSim(fine, keyframe="ready"))
    a, b = fine.totals(), coarse.totals()
    for j in HIPS:
        assert b.work_j[j] == pytest.approx(a.work_j[j], rel=0.02), j
    for j in LEGS:
        assert 0.85 * a.work_j[j] < b.work_j[j] < 0.99 * a.work_j[j], j
        assert b.peak_effort[j] < 0.8 * a.peak_effort[j], j


def test_the_baseline_regulates_in_single_support_and_never_kicks():
    """params/continuous.yaml: no kick in double support, the stance hip's regulator at work through single
    support, and the speed tracked; the shipped (intermittent) params never regulate."""
    robot, gait, swing, contact = _walking([*params_files(), params_file("continuous.yaml")])
    seen = {"ds_rates": [], "ss_regulator": []}

    def on_tick(tick, sim):
        if tick.kick is not None and tick.phase == DS and tick.step_index >= 1:
            seen["ds_rates"].append(tick.kick.rate_mps)
        if tick.swing is not None and tick.phase != DS:
            seen["ss_regulator"].append(tick.swing.regulator_nm)

    r = run_trial(robot, gait, swing, duration_s=12.0, contact=contact, on_tick=on_tick)
    assert not r.fell, r.fall_reason
    assert seen["ds_rates"] and all(rate == 0.0 for rate in seen["ds_rates"])
    busy = sum(1 for tau in seen["ss_regulator"] if tau != 0.0)
    assert busy > 0.9 * len(seen["ss_regulator"])  # continuous: at (almost) every single-support sample
    speeds = [s.midstance_speed for s in r.complete()[5:]]
    assert abs(sum(speeds) / len(speeds) - gait.target_speed_mps) < 0.005

    robot, gait, swing, contact = _walking()
    regulated = []
    run_trial(robot, gait, swing, duration_s=4.0, contact=contact,
              on_tick=lambda tick, sim: regulated.append(tick.swing.regulator_nm if tick.swing else 0.0))
    assert not any(regulated)


def test_the_regulator_brakes_above_the_target():
    """Started from a push well above the target speed, the baseline's stance hip brakes (a positive torque:
    the leg turned forward) in single support, and the robot slows to the target (the proportional
    regulator alone settles 0.04 m/s below it; the adaptation E17, shared, takes that out)."""
    robot, gait, swing, contact = _walking([*params_files(), params_file("continuous.yaml")])
    gait = dataclasses.replace(gait, target_speed_mps=0.15)
    braking = []

    def on_tick(tick, sim):
        braking.append(tick.swing is not None and tick.swing.regulator_nm > 0)

    r = run_trial(robot, gait, swing, duration_s=12.0, contact=contact, on_tick=on_tick)
    assert not r.fell, r.fall_reason
    assert any(braking)
    assert abs(r.complete()[-1].midstance_speed - 0.15) < 0.01


@pytest.mark.slow
def test_walker_compare_json_shape():
    """``walker compare --json``: one row per controller and speed, a ratio per speed (the README's
    contract), and the figures are those of walking (no fall, CoT > 0)."""
    doc = run_json(REPO_ROOT, "-m", "trials.cli", "compare", "--speeds", "0.3", "--duration", "8",
                   "--skip", "3", "--workers", "2", "--json", timeout_s=600)
    assert [(r["controller"], r["target_speed"]) for r in doc["rows"]] == [("intermittent", 0.3),
                                                                             ("continuous", 0.3)]
    for r in doc["rows"]:
        assert not r["fell"]
        e = r["energetics"]
        assert r["cot_mechanical"] > 0
        assert e["electrical_j"] >= e["positive_work_j"]  # the drive supplies at least the positive work
        assert r["controller_us_per_tick"] > 0 and r["steps"] > 3
        assert set(r["energetics"]["joints"]) == set(HIPS + LEGS)
    (q,) = doc["ratios"]
    assert q["target_speed"] == 0.3 and q["cot_mechanical"] > 0
    assert doc["params_files"]["continuous"][-1].endswith("continuous.yaml")


def test_the_liftoff_blend_starts_the_swing_leg_where_it_is(tmp_path):
    """Errata E19: the lift-off pose predicted at touchdown misses the constraint (10) by 1-2 cm, so the
    swing leg's length target stepped at lift-off and the stiff leg servo jerked (1-2 kN for a few ms,
    most of the swing leg's work). With ``liftoff_blend_s`` the first target is the leg's measured
    length, and the work in the 20 ms after lift-off falls several-fold; without it the step is back."""
    from gait.phase import LIFT_OFF

    robot, gait, swing, contact = _walking()
    assert swing.liftoff_blend_s > 0  # shipped on (params/swing.yaml)

    def run(params):
        steps, gaps, work = [], [], [0.0]
        lift = {"t": None, "leg": None}

        class Sim(MeteredSim):
            def step(self, n: int = 1) -> None:
                for _ in range(n):
                    super().step(1)
                    if lift["t"] is not None and self.time_s - lift["t"] < 0.02:
                        s = self.sensors()
                        work[0] += abs(s.effort[lift["leg"]] * s.velocity[lift["leg"]]) * self.dt_s

        def on_tick(tick, sim):
            if tick.event == LIFT_OFF and sim.time_s > 2.0:
                leg = ("right" if tick.state.stance_left else "left") + "_leg"
                lift.update(t=sim.time_s, leg=leg)
                steps.append(sim.time_s)
                gaps.append(abs(tick.commands.position[leg] - sim.sensors().position[leg]))

        r = run_trial(robot, gait, params, duration_s=6.0, contact=contact, on_tick=on_tick,
                      sim=Sim(EnergyMeter(LEGS), keyframe="ready"))
        assert not r.fell and steps
        return max(gaps), work[0] / len(steps)

    gap_on, work_on = run(swing)
    gap_off, work_off = run(dataclasses.replace(swing, liftoff_blend_s=0.0))
    # m: the target at lift-off against the leg's position (with the blend, the length the estimator sees:
    # the spring base less the spring's last ~3 mm of compression, released as the foot unloads)
    assert gap_on < 0.005 < 0.01 < gap_off
    assert work_on < 0.4 * work_off, (work_on, work_off)


@pytest.mark.slow
def test_walker_compare_through_the_graph(tmp_path):
    """``walker compare --graph``: each controller's trial through the node graph (separate processes,
    lockstep), recorded, its figures from the bag; the same document shape, ``through: graph``, no CPU
    figure; both walk."""
    out = tmp_path / "cmp"
    doc = run_json(REPO_ROOT, "-m", "trials.cli", "compare", "--graph", "--speeds", "0.3", "--duration", "5",
                   "--skip", "2", "--out", str(out), "--json", timeout_s=900)
    assert doc["through"] == "graph"
    assert [r["controller"] for r in doc["rows"]] == ["intermittent", "continuous"]
    for r in doc["rows"]:
        assert not r["fell"] and r["steps"] >= 3, r
        assert r["cot_mechanical"] > 0 and r["controller_us_per_tick"] is None
        assert (out / f"{r['controller']}_0.3" / "bag" / "metadata.yaml").is_file()
        assert r["energetics"]["metered_from"] == "/joint_states"
    assert (out / "compare.json").is_file() and doc["ratios"][0]["cot_mechanical"] > 0
