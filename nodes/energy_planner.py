"""``energy_planner``: once per step, the swing constraint (10) and the kick target (14) -> ``/walker/plan``.

Subscribes ``/walker/state`` and ``/walker/phase`` (plans at every touchdown, event iv, from the state of
that sample, and once at start-up in double support) and ``/cmd_vel`` (``linear.x`` is the target speed;
it takes effect at the next step). The plan is reliable and transient-local: a kick or swing node started
mid-walk gets the current one at once.
The math is gait.planner.StepPlanner.

    ros2 run intermittent_walker energy_planner --ros-args --params-file params/robot.yaml \\
        --params-file params/gait.yaml
"""

from __future__ import annotations

import math

from geometry_msgs.msg import Twist
from std_msgs.msg import Float64MultiArray

from gait.controller import plan_from
from gait.params import GaitParams, RobotParams
from gait.phase import Event, Phase
from gait.planner import StepPlan, StepPlanner
from msgs_py.records import WalkerPhase, WalkerPlan, WalkerState, encode
from msgs_py.topics import CMD_VEL, PHASE, PLAN, PLAN_QOS, SAMPLE_QOS, STATE, USER_QOS
from nodes._base import WalkerNode, run_node
from nodes._convert import model_state

MAX_SPEED_MPS = 2.0
RECENT_STATES = 32


def plan_record(plan: StepPlan, **meta) -> WalkerPlan:
    """The ``/walker/plan`` record of a gait.planner.StepPlan; ``meta``: stamp, step index, stance side."""
    fields = {}
    for k in range(3):
        (cxx, cxz), (czx, czz) = plan.C[k]
        fields.update({f"c{k + 1}_xx": cxx, f"c{k + 1}_xz": cxz, f"c{k + 1}_zx": czx, f"c{k + 1}_zz": czz,
                       f"b{k + 1}_x": plan.B[k][0], f"b{k + 1}_z": plan.B[k][1]})
    return WalkerPlan(target_speed_mps=plan.target_speed_mps, target_energy_j=plan.target_energy_j,
                      support_length_m=plan.support_length_m, theta_iii_rad=plan.theta_iii_rad,
                      **{k: float(v) for k, v in fields.items()}, **meta)


class EnergyPlanner(WalkerNode):
    def __init__(self, **kwargs):
        super().__init__("energy_planner", (RobotParams, GaitParams), **kwargs)
        self._planner = self._make_planner(self.config)
        self.target_speed = self.config[1].target_speed_mps
        self.on_config(self._apply_config)
        self.state: WalkerState | None = None
        self._recent: dict[tuple[int, int], WalkerState] = {}  # by stamp, insertion-ordered
        self._pending: tuple[int, int] | None = None  # a touchdown whose state has not arrived yet
        self.step_index = 0
        self.plans_published = 0
        self._pub = self.create_publisher(Float64MultiArray, PLAN, PLAN_QOS)
        self.subscribe_record(WalkerState, STATE, SAMPLE_QOS, self._on_state)
        self.subscribe_record(WalkerPhase, PHASE, SAMPLE_QOS, self._on_phase)
        self.create_subscription(Twist, CMD_VEL, self._on_cmd_vel, USER_QOS)

    def _apply_config(self, config: tuple) -> None:
        """A parameter change: new planner; a new ``target_speed_mps`` sets the target (as /cmd_vel does)."""
        self._planner = self._make_planner(config)
        if config[1].target_speed_mps != self.config[1].target_speed_mps:
            self.target_speed = config[1].target_speed_mps

    @staticmethod
    def _make_planner(config: tuple) -> StepPlanner:
        robot, gait = config
        return StepPlanner(robot, gait)

    def _on_state(self, state: WalkerState) -> None:
        self.state = state
        self._recent[(state.stamp_sec, state.stamp_nanosec)] = state
        while len(self._recent) > RECENT_STATES:
            self._recent.pop(next(iter(self._recent)))
        if self._pending == (state.stamp_sec, state.stamp_nanosec):
            self._pending = None
            self.publish_plan(state)

    def _on_cmd_vel(self, msg: Twist) -> None:
        v = msg.linear.x
        if not (math.isfinite(v) and 0.0 <= v <= MAX_SPEED_MPS):
            self.reject(CMD_VEL, ValueError(f"linear.x = {v} m/s outside [0, {MAX_SPEED_MPS}]"))
            return
        self.target_speed = v

    def _on_phase(self, phase: WalkerPhase) -> None:
        if phase.phase != Phase.DS:
            return
        if phase.event == Event.TOUCHDOWN:
            # plan from the very sample that touched down: the stance foot switches at that sample, and
            # the state and phase topics arrive in either order
            self.step_index = phase.step_index
            stamp = (phase.stamp_sec, phase.stamp_nanosec)
            if stamp in self._recent:
                self.publish_plan(self._recent[stamp])
            else:
                self._pending = stamp
        elif self.plans_published == 0 and self.state is not None:
            self.publish_plan()  # standing in double support at start-up: plan the first step

    def publish_plan(self, state: WalkerState | None = None) -> WalkerPlan | None:
        """Plan from ``state`` (default: the latest) and publish it; None (and a warning) without one."""
        s = state or self.state
        if s is None:
            self.get_logger().warning("touchdown before any /walker/state: no plan",
                                      throttle_duration_sec=1.0)
            return None
        plan = plan_from(self._planner, model_state(s), self.target_speed)
        record = plan_record(plan, stamp_sec=s.stamp_sec, stamp_nanosec=s.stamp_nanosec,
                             step_index=self.step_index, stance_left=s.stance_left)
        self._pub.publish(encode(record))
        self.plans_published += 1
        return record

    def diagnostic_values(self) -> dict[str, str]:
        return {"plans published": str(self.plans_published),
                "target speed [m/s]": f"{self.target_speed:.3f}"}


def main(args: list[str] | None = None) -> int:
    return run_node(EnergyPlanner, args)


if __name__ == "__main__":
    raise SystemExit(main())
