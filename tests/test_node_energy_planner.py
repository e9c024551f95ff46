"""energy_planner in-process with real rclpy: plans at touchdown, refuses bad parameters and bad input."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from rclpy.parameter import Parameter

from gait.params import GaitParams
from gait.phase import Event, Phase
from msgs_py.records import WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import CMD_VEL, CONTROL_QOS, PHASE, PLAN, PLAN_QOS, STATE, USER_QOS
from msgs_py.typed import from_msg, message_class, to_msg
from nodes.energy_planner import EnergyPlanner


@pytest.fixture
def graph(ros):
    planner = ros.add(EnergyPlanner(context=ros.context))
    plans = []
    ros.node.create_subscription(message_class(WalkerPlan), PLAN,
                                 lambda m: plans.append(from_msg(WalkerPlan, m, PLAN)), PLAN_QOS)
    pubs = {STATE: ros.node.create_publisher(message_class(WalkerState), STATE, CONTROL_QOS),
            PHASE: ros.node.create_publisher(message_class(WalkerPhase), PHASE, CONTROL_QOS),
            CMD_VEL: ros.node.create_publisher(Twist, CMD_VEL, USER_QOS)}
    assert ros.spin_until(lambda: all(p.get_subscription_count() for p in pubs.values()))
    return planner, pubs, plans, ros.spin_until


STATE_AT_TOUCHDOWN = WalkerState(stamp_sec=12, stamp_nanosec=500, x_p_m=-0.15, z_p_m=0.46,
                                 dx_p_mps=0.7, stance_foot_x_m=1.2, rear_foot_x_m=0.9)
TOUCHDOWN = WalkerPhase(stamp_sec=12, stamp_nanosec=500, phase=int(Phase.DS), event=int(Event.TOUCHDOWN),
                        step_index=4)


def test_plans_at_touchdown_with_the_sample_stamp(graph):
    planner, pubs, plans, spin_until = graph
    pubs[STATE].publish(to_msg(STATE_AT_TOUCHDOWN))
    assert spin_until(lambda: planner.state is not None)
    pubs[PHASE].publish(to_msg(TOUCHDOWN))
    assert spin_until(lambda: plans)
    plan = plans[-1]
    assert (plan.stamp_sec, plan.stamp_nanosec, plan.step_index) == (12, 500, 4)
    assert plan.target_speed_mps == pytest.approx(0.3)  # params default
    (cxx, cxz), (czx, czz) = plan.constraint(1)[0]
    assert math.isfinite(cxx * czz - cxz * czx) and plan.target_energy_j > 0


def test_cmd_vel_sets_the_next_target_and_bad_speeds_are_counted(graph):
    planner, pubs, plans, spin_until = graph
    pubs[CMD_VEL].publish(Twist(linear=Twist().linear.__class__(x=0.42)))
    assert spin_until(lambda: planner.target_speed == pytest.approx(0.42))
    pubs[CMD_VEL].publish(Twist(linear=Twist().linear.__class__(x=float("nan"))))
    assert spin_until(lambda: planner.rejected[CMD_VEL] == 1)
    assert planner.target_speed == pytest.approx(0.42)


def test_set_target_speed_answers_and_refuses_a_speed_out_of_range(graph, ros):
    """walker_interfaces/srv/SetTargetSpeed: /cmd_vel's target with an answer."""
    from walker_interfaces.srv import SetTargetSpeed

    planner, pubs, plans, spin_until = graph
    client = ros.node.create_client(SetTargetSpeed, "/energy_planner/set_target_speed")
    assert spin_until(client.service_is_ready)

    def ask(v):
        future = client.call_async(SetTargetSpeed.Request(speed_mps=v))
        assert spin_until(future.done)
        return future.result()

    answer = ask(0.37)
    assert answer.success and "0.370" in answer.message and planner.target_speed == pytest.approx(0.37)
    for bad in (-0.1, 2.5, math.nan):
        answer = ask(bad)
        assert not answer.success and answer.message.startswith("speed_mps"), answer.message
    assert planner.target_speed == pytest.approx(0.37)


def test_nan_state_is_rejected_and_never_planned_from(graph):
    """The touchdown's phase waits for its state (paired by stamp): the NaN state is not it, the valid one
    sent after is -- the one plan comes from that."""
    planner, pubs, plans, spin_until = graph
    bad = to_msg(STATE_AT_TOUCHDOWN)
    bad.x_p_m = float("nan")  # rclpy takes it; the planner's reader refuses it by name
    pubs[STATE].publish(bad)
    assert spin_until(lambda: planner.rejected[STATE] == 1)
    assert planner.state is None
    pubs[PHASE].publish(to_msg(TOUCHDOWN))
    pubs[STATE].publish(to_msg(STATE_AT_TOUCHDOWN))
    assert spin_until(lambda: plans)
    assert planner.plans_published == 1 and len(plans) == 1 and planner.rejected[STATE] == 1
    plan = plans[0]
    assert (plan.stamp_sec, plan.stamp_nanosec, plan.step_index) == (12, 500, 4)
    assert math.isfinite(plan.target_energy_j) and np.all(np.isfinite(plan.constraint(1)[0]))


def test_parameters_are_validated_on_set(graph):
    planner, *_ = graph
    ok = planner.set_parameters([Parameter("target_speed_mps", value=0.25)])[0]
    assert ok.successful and planner.config[GaitParams].target_speed_mps == 0.25
    assert planner.target_speed == 0.25  # takes effect for the next plan
    res = planner.set_parameters([Parameter("la_iv_m", value=2.0)])[0]
    assert not res.successful and "la_iv_m: stride 2.0 m is longer than two legs" in res.reason
    res = planner.set_parameters([Parameter("kp", value=-1.0)])[0]
    assert not res.successful
    assert planner.config[GaitParams].la_iv_m == 0.30 and planner.config[GaitParams].kp == 0.6


def test_a_step_length_command_sets_the_next_plans_stride_and_a_bad_one_is_refused(graph, ros):
    from std_msgs.msg import Float64

    from msgs_py.topics import STEP_LENGTH

    planner, pubs, plans, spin_until = graph
    pub = ros.node.create_publisher(Float64, STEP_LENGTH, USER_QOS)
    assert spin_until(lambda: pub.get_subscription_count() > 0)
    pub.publish(Float64(data=0.9))  # longer than a leg
    assert spin_until(lambda: planner.rejected[STEP_LENGTH] == 1)
    assert planner.stride is None
    pub.publish(Float64(data=0.35))
    assert spin_until(lambda: planner.stride == 0.35)
    pubs[STATE].publish(to_msg(STATE_AT_TOUCHDOWN))
    assert spin_until(lambda: planner.state is not None)
    pubs[PHASE].publish(to_msg(TOUCHDOWN))
    assert spin_until(lambda: plans)
    from gait.controller import plan_from
    from nodes._convert import model_state

    state = model_state(STATE_AT_TOUCHDOWN)
    speed = planner.target_speed
    theta = plans[-1].theta_iii_rad
    assert theta == pytest.approx(plan_from(planner._planner, state, speed, 0.35).theta_iii_rad)
    assert theta != pytest.approx(plan_from(planner._planner, state, speed).theta_iii_rad)


def _cli(spin_until, *args):
    """``walker ARGS`` in a subprocess while this test's executor spins (the planner answers in here)."""
    import json
    import subprocess
    import sys

    from conftest import stop_process

    proc = subprocess.Popen([sys.executable, "-m", "trials.cli", *args, "--json", "--timeout", "20"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert spin_until(lambda: proc.poll() is not None, timeout=60.0)
        out = proc.stdout.read()
    finally:
        stop_process(proc, timeout=10)
    return proc.returncode, json.loads(out)


@pytest.mark.slow  # the walker CLI
def test_walker_stop_and_start_drive_the_gait_modes(graph):
    """Issue 7: ``walker stop`` -> the next touchdown plans the last step (FPE stride), the one after it
    stands; a second stop is refused; ``walker start`` -> the first step from standing at once."""
    import dataclasses

    from gait.planner import GaitMode

    planner, pubs, plans, spin_until = graph

    def sample(k: int, event: Event) -> None:
        state = dataclasses.replace(STATE_AT_TOUCHDOWN, stamp_sec=20 + k, stamp_nanosec=0)
        pubs[STATE].publish(to_msg(state))
        assert spin_until(lambda: planner.state == state)
        pubs[PHASE].publish(to_msg(WalkerPhase(stamp_sec=20 + k, phase=int(Phase.DS), event=int(event),
                                               step_index=k)))

    sample(0, Event.NONE)  # the start-up plan: walking
    assert spin_until(lambda: plans and plans[-1].stamp_sec == 20)
    assert plans[-1].mode == GaitMode.WALK and plans[-1].stride_m == pytest.approx(0.30)
    rc, answer = _cli(spin_until, "stop")
    assert rc == 0 and answer == {"service": "/energy_planner/stop", "success": True,
                                  "message": answer["message"]} and "next touchdown" in answer["message"]
    sample(1, Event.TOUCHDOWN)
    assert spin_until(lambda: plans[-1].stamp_sec == 21)
    assert plans[-1].mode == GaitMode.LAST_STEP
    assert plans[-1].stride_m == pytest.approx(planner._planner.stop_stride(0.3).stride_m)
    sample(2, Event.TOUCHDOWN)
    assert spin_until(lambda: plans[-1].stamp_sec == 22) and plans[-1].mode == GaitMode.STAND
    rc, answer = _cli(spin_until, "stop")
    assert rc == 1 and answer["success"] is False and answer["message"] == "already standing"
    rc, answer = _cli(spin_until, "start")
    assert rc == 0 and answer["success"]
    sample(3, Event.NONE)
    assert spin_until(lambda: plans[-1].stamp_sec == 23) and plans[-1].mode == GaitMode.START
    assert plans[-1].liftoff_lean_rad == pytest.approx(planner.config[GaitParams].start_liftoff_lean_rad)


def test_a_touchdown_state_it_cannot_plan_from_leaves_the_stop_pending(graph):
    """The fuzz found a finite state the planner cannot plan from (the pendulum at the stance foot: the
    constraint's end points collinear with it). Such a touchdown is a counted rejection, and the gait does
    not move on: a requested stop is still planned at the next touchdown it can plan from."""
    import dataclasses

    from gait.planner import GaitMode

    planner, pubs, plans, spin_until = graph

    def sample(k: int, event: Event, **state) -> None:
        s = dataclasses.replace(STATE_AT_TOUCHDOWN, stamp_sec=30 + k, stamp_nanosec=0, **state)
        pubs[STATE].publish(to_msg(s))
        assert spin_until(lambda: planner.state == s)
        pubs[PHASE].publish(to_msg(WalkerPhase(stamp_sec=30 + k, phase=int(Phase.DS), event=int(event),
                                               step_index=k)))

    sample(0, Event.NONE)
    assert spin_until(lambda: plans and plans[-1].stamp_sec == 30)
    assert planner.sequencer.request_stop()[0]
    sample(1, Event.TOUCHDOWN, x_p_m=0.0, z_p_m=0.0)
    # counted under the topic whose message completed the (state, phase) pair: here the phase
    assert spin_until(lambda: sum(planner.rejected.values()) == 1)
    assert plans[-1].stamp_sec == 30 and planner.sequencer.stop_requested  # no plan, the stop still asked
    sample(2, Event.TOUCHDOWN)
    assert spin_until(lambda: plans[-1].stamp_sec == 32)
    assert plans[-1].mode == GaitMode.LAST_STEP and plans[-1].step_index == 2
