"""``energy_planner``: once per step, the swing constraint (10) and the kick target (14) -> ``/walker/plan``.

Subscribes ``/walker/state`` and ``/walker/phase`` (plans at every touchdown, event iv, from the state of
that sample, and once at start-up in double support), ``/cmd_vel`` (``linear.x`` is the target speed;
it takes effect at the next step) and ``/walker/step_length`` (std_msgs/Float64, m: seed 2's step-to-step
command of the stride, from the next step on; the event-iii clearance scales with it,
``ha_iii_stride_exponent``; a stride the robot cannot take is refused, named). The plan is reliable and
transient-local: a kick or swing node started mid-walk gets the current one at once.
The math is gait.planner.StepPlanner. At each walking midstance (event ii) the hip's speed against the
plan's target adapts the kick's target of the plans that follow (gait.adapt.EnergyAdapter, the
``adapt_*`` parameters, docs/errata.md E17); its offset, the last error and how many midstances it
learned from are on ``/diagnostics``.

Services (std_srvs/Trigger): ``~/stop`` -- the step planned at the next touchdown is the last, its stride
from seed 2's foot-placement estimation (gait.fpe), and its touchdown plans standing (``mode`` 2 on
``/walker/plan``: no lift-off, no kick); ``~/start`` -- standing, the first step at once (the rear leg
turns the hip forward over the front foot, then it falls into the gait). With ``start_standing: true``
the first plan stands. The response says what was done, or why not (``success: false``).
``~/set_target_speed`` (walker_interfaces/srv/SetTargetSpeed): the target speed, as ``/cmd_vel``, with an
answer (refused, named, outside [0, 2] m/s).

    ros2 run intermittent_walker energy_planner --ros-args --params-file params/robot.yaml \\
        --params-file params/gait.yaml
"""

from __future__ import annotations

import math

from geometry_msgs.msg import Twist
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from walker_interfaces.srv import SetTargetSpeed

from gait.adapt import EnergyAdapter
from gait.controller import GaitSequencer, plan_from
from gait.params import GaitParams, RobotParams
from gait.phase import Event, Phase
from gait.planner import GaitMode, StepPlan, StepPlanner
from msgs_py.records import WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import (
    CMD_VEL,
    ENERGY_PLANNER,
    PHASE,
    PLAN,
    PLAN_QOS,
    STATE,
    STEP_LENGTH,
    USER_QOS,
)
from nodes._convert import StampPairs, model_state
from walker_config import ParamError
from walker_ros.node import NodeConfig, StreamParams, WalkerNode
from walker_ros.runtime import run_node

MAX_SPEED_MPS = 2.0


def plan_record(plan: StepPlan, **meta) -> WalkerPlan:
    """The ``/walker/plan`` record of a gait.planner.StepPlan; ``meta``: stamp, step index, stance side."""
    fields = {}
    for k in range(3):
        (cxx, cxz), (czx, czz) = plan.C[k]
        fields.update({f"c{k + 1}_xx": cxx, f"c{k + 1}_xz": cxz, f"c{k + 1}_zx": czx, f"c{k + 1}_zz": czz,
                       f"b{k + 1}_x": plan.B[k][0], f"b{k + 1}_z": plan.B[k][1]})
    return WalkerPlan(target_speed_mps=plan.target_speed_mps, target_energy_j=plan.target_energy_j,
                      support_length_m=plan.support_length_m, theta_iii_rad=plan.theta_iii_rad,
                      **{k: float(v) for k, v in fields.items()}, mode=int(plan.mode),
                      liftoff_lean_rad=plan.liftoff_lean_rad, stride_m=plan.stride_m, rise_m=plan.rise_m,
                      stance_lf_start_m=plan.stance_lf_start_m, stance_lf_end_m=plan.stance_lf_end_m, **meta)


class EnergyPlanner(WalkerNode):
    def __init__(self, **kwargs):
        super().__init__(ENERGY_PLANNER, (RobotParams, GaitParams, StreamParams), **kwargs)
        self._planner = self._make_planner(self.config)
        self.target_speed = self.config[GaitParams].target_speed_mps
        self.on_config(self._apply_config)
        self.state: WalkerState | None = None  # the latest
        self.sequencer = GaitSequencer(self.config[GaitParams].start_standing)
        self.adapter = EnergyAdapter.from_gait(self.config[GaitParams])  # E17: learned at each midstance
        self.plan: StepPlan | None = None  # the last one published
        self.step_index = 0
        self.plans_published = 0
        self._pub = self.create_record_publisher(WalkerPlan, PLAN, PLAN_QOS)
        # plan from the very sample that touched down (the stance foot switches at that sample): each state
        # meets the phase computed from it, in whichever order the two topics arrive
        self._pairs = StampPairs(self._on_sample)
        self.subscribe_record(WalkerState, STATE, self.sample_qos, self._on_state)
        self.subscribe_record(WalkerPhase, PHASE, self.sample_qos, self._pairs.add_b)
        self.create_subscription(Twist, CMD_VEL, self._on_cmd_vel, USER_QOS)
        self.stride: float | None = None  # /walker/step_length: the stride of the steps planned from now on
        self.create_subscription(Float64, STEP_LENGTH, self._on_step_length, USER_QOS)
        self.create_service(Trigger, "~/stop", self._srv(self.sequencer.request_stop))
        self.create_service(Trigger, "~/start", self._srv(self.sequencer.request_start))
        self.create_service(SetTargetSpeed, "~/set_target_speed", self._srv_set_target_speed)
        self.last_stop_stride: float | None = None
        self.clock_from_samples()

    def _srv(self, request):
        def handle(_req, response):
            response.success, response.message = request()
            self.get_logger().info(f"{response.message}")
            return response
        return handle

    def _apply_config(self, config: NodeConfig) -> None:
        """A parameter change: new planner; a new ``target_speed_mps`` sets the target (as /cmd_vel does)."""
        self._planner = self._make_planner(config)
        self.adapter.configure(config[GaitParams])
        if config[GaitParams].target_speed_mps != self.config[GaitParams].target_speed_mps:
            self.target_speed = config[GaitParams].target_speed_mps

    @staticmethod
    def _make_planner(config: NodeConfig) -> StepPlanner:
        robot, gait = config[RobotParams], config[GaitParams]
        return StepPlanner(robot, gait)

    def _on_state(self, state: WalkerState) -> None:
        self.sample_time(state.stamp_ns)
        self.state = state
        self._pairs.add_a(state)

    def _on_cmd_vel(self, msg: Twist) -> None:
        try:
            self._set_target(msg.linear.x, "linear.x")
        except ValueError as err:
            self.reject(CMD_VEL, err)

    def _set_target(self, v: float, name: str) -> None:
        """The target speed of the steps planned from the next on (ValueError, naming ``name``, if it is not
        a speed in [0, MAX_SPEED_MPS])."""
        if not (math.isfinite(v) and 0.0 <= v <= MAX_SPEED_MPS):
            raise ValueError(f"{name} = {v} m/s outside [0, {MAX_SPEED_MPS}]")
        self.target_speed = float(v)

    def _srv_set_target_speed(self, request, response):
        """walker_interfaces/srv/SetTargetSpeed: as ``/cmd_vel``, with an answer."""
        try:
            self._set_target(request.speed_mps, "speed_mps")
        except ValueError as err:
            response.success, response.message = False, str(err)
        else:
            response.success = True
            response.message = f"target {self.target_speed:.3f} m/s from the next planned step"
        self.get_logger().info(f"~/set_target_speed: {response.message}")
        return response

    def _on_step_length(self, msg: Float64) -> None:
        try:
            self._planner.stride_gait(msg.data)  # refuses (named) a stride this robot cannot take
        except ParamError as err:
            self.reject(STEP_LENGTH, err)
            return
        self.stride = float(msg.data)

    def _on_sample(self, s: WalkerState, phase: WalkerPhase) -> None:
        """At start-up in double support, at every touchdown, and at a start from standing
        (gait.controller.GaitSequencer)."""
        event = Event(phase.event)
        if event == Event.MIDSTANCE and self.plan is not None:
            self.adapter.midstance(self._planner, self.plan, model_state(s))
        before = self.sequencer.snapshot()
        mode = self.sequencer.due(Phase(phase.phase), event)
        if mode is not None:
            try:
                self.publish_plan(s, mode, phase.step_index)
            except (ValueError, ArithmeticError):  # no plan from this state: the gait has not moved on
                self.sequencer.restore(before)
                raise  # counted and logged as a rejection of the state (WalkerNode.guarded)
            self.step_index = phase.step_index

    def publish_plan(self, s: WalkerState, mode: GaitMode = GaitMode.WALK, step_index: int | None = None
                     ) -> WalkerPlan:
        """Plan from the state ``s`` and publish it (as step ``step_index``; default: the current one)."""
        plan = plan_from(self._planner, model_state(s), self.target_speed, self.stride, mode,
                         self.adapter.offset_j)
        if mode == GaitMode.LAST_STEP:
            self.last_stop_stride = plan.stride_m
            self.get_logger().info(f"stop: the last step's stride is {plan.stride_m:.3f} m (foot-placement "
                                   f"estimation at {self.target_speed:.3f} m/s)")
        record = plan_record(plan, stamp_sec=s.stamp_sec, stamp_nanosec=s.stamp_nanosec,
                             step_index=step_index if step_index is not None else self.step_index,
                             stance_left=s.stance_left)
        self._pub.publish(record)
        self.plan = plan
        self.plans_published += 1
        return record

    def diagnostic_values(self) -> dict[str, str]:
        stride = self.stride if self.stride is not None else self.config[GaitParams].la_iv_m
        stop = "none" if self.last_stop_stride is None else f"{self.last_stop_stride:.3f}"
        return {"plans published": str(self.plans_published), "gait": self.sequencer.mode.name.lower(),
                "target speed [m/s]": f"{self.target_speed:.3f}", "step length [m]": f"{stride:.3f}",
                "last stop stride [m]": stop, "learned energy offset [J]": f"{self.adapter.offset_j:+.4f}",
                "midstance speed error [m/s]": f"{self.adapter.last_error_mps:+.4f}",
                "midstances learned from": str(self.adapter.learned),
                "midstances not learned (outside the window)": str(self.adapter.skipped)}


def main(args: list[str] | None = None) -> int:
    return run_node(EnergyPlanner, args)


if __name__ == "__main__":
    raise SystemExit(main())
