"""``swing_generator``: in single support, the swing leg on the constraint (10) -> ``/joint_commands``.

For swing phase k (from ``/walker/phase``) the plan's ``(C_a, B_a)`` put the swing mass at
``C_a p_p + B_a``; gait.swing.swing_target gives the swing hip angle and leg length and their rates,
commanded as position + velocity of ``<swing>_hip`` and ``<swing>_leg`` (the leg actuator position is the
length less ``l0``: the swing spring is unloaded). Double support is the kick controller's: nothing is
sent. A target the leg cannot reach is clamped to the leg's range and counted on ``/diagnostics``.

    ros2 run intermittent_walker swing_generator --ros-args --params-file params/robot.yaml
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import JointState

from gait.params import RobotParams
from gait.phase import Phase
from gait.swing import swing_target
from msgs_py.joints import JointCommand, encode_joint_command
from msgs_py.records import WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import CONTROL_QOS, JOINT_COMMANDS, PHASE, PLAN, PLAN_QOS, STATE
from nodes._base import WalkerNode, run_node
from nodes._realtime import RealtimeParams


class SwingGenerator(WalkerNode):
    def __init__(self, **kwargs):
        super().__init__("swing_generator", (RobotParams, RealtimeParams), **kwargs)
        self.plan: WalkerPlan | None = None
        self.phase = Phase.DS
        self.commands = 0
        self.clamped = 0
        self._pub = self.create_publisher(JointState, JOINT_COMMANDS, CONTROL_QOS)
        self.subscribe_record(WalkerPlan, PLAN, PLAN_QOS, self._on_plan)
        self.subscribe_record(WalkerPhase, PHASE, CONTROL_QOS, self._on_phase)
        self.subscribe_record(WalkerState, STATE, CONTROL_QOS, self._on_state)

    def _on_plan(self, plan: WalkerPlan) -> None:
        self.plan = plan

    def _on_phase(self, phase: WalkerPhase) -> None:
        self.phase = Phase(phase.phase)

    def _on_state(self, s: WalkerState) -> None:
        if self.phase == Phase.DS or self.plan is None:
            return
        robot = self.config[0]
        swing = "right" if s.stance_left else "left"
        C, B = (np.array(m) for m in self.plan.constraint(int(self.phase)))
        t = swing_target(robot, C, B, np.array([s.x_p_m, s.z_p_m]), np.array([s.dx_p_mps, s.dz_p_mps]),
                         side=swing)
        if t.clamped:
            self.clamped += 1
        hip, leg = f"{swing}_hip", f"{swing}_leg"
        self._pub.publish(encode_joint_command(JointCommand(
            s.stamp_sec, s.stamp_nanosec, position={hip: t.hip_rad, leg: t.length_m - robot.l0_m},
            velocity={hip: t.hip_rate_radps, leg: t.length_rate_mps})))
        self.commands += 1

    def diagnostic_values(self) -> dict[str, str]:
        return {"commands": str(self.commands), "clamped targets": str(self.clamped)}


def main(args: list[str] | None = None) -> int:
    return run_node(SwingGenerator, args)


if __name__ == "__main__":
    raise SystemExit(main())
