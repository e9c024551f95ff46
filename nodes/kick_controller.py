"""``kick_controller``: the double-support kick of seed 1 (14), (15) -> /joint_commands, /walker/energy.

In double support the energy of the latest state, (12) with phase I's constraint from ``/walker/plan``
plus the stance spring (A5), is compared with the plan's target; the kick law (gait.kick.KickLaw: PID,
rate limit, displacement bounds, anti-windup) turns the error into a velocity command for the rear leg's
prismatic actuator (the forced displacement rate ``dl_f/dt``). In single support the input is zero: the
stance leg's actuator is commanded to hold (velocity 0). Commands carry the stamp of the state they
answer; ``/walker/energy`` reports every sample.

    ros2 run intermittent_walker kick_controller --ros-args --params-file params/robot.yaml \\
        --params-file params/gait.yaml
    ros2 param set /kick_controller kp 0.8       # live; kp -1 is refused
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from gait.energy import conserved_energy
from gait.kick import KickGains, KickLaw
from gait.params import GaitParams, RobotParams
from gait.phase import Event, Phase
from msgs_py.joints import JointCommand, encode_joint_command
from msgs_py.records import EnergyStatus, WalkerPhase, WalkerPlan, WalkerState, encode
from msgs_py.topics import CONTROL_QOS, ENERGY, JOINT_COMMANDS, PHASE, PLAN, PLAN_QOS, STATE
from nodes._base import WalkerNode, run_node
from nodes._realtime import RealtimeParams


class KickController(WalkerNode):
    def __init__(self, **kwargs):
        super().__init__("kick_controller", (RobotParams, GaitParams, RealtimeParams), **kwargs)
        self.law = KickLaw(KickGains.from_gait(self.config[1]))
        self.on_config(self._apply_config)
        self.plan: WalkerPlan | None = None
        self.phase = Phase.DS
        self._last_t: float | None = None
        self.commands = 0
        self._cmd_pub = self.create_publisher(JointState, JOINT_COMMANDS, CONTROL_QOS)
        self._energy_pub = self.create_publisher(Float64MultiArray, ENERGY, CONTROL_QOS)
        self.subscribe_record(WalkerPlan, PLAN, PLAN_QOS, self._on_plan)
        self.subscribe_record(WalkerPhase, PHASE, CONTROL_QOS, self._on_phase)
        self.subscribe_record(WalkerState, STATE, CONTROL_QOS, self._on_state)

    def _apply_config(self, config: tuple) -> None:
        self.law.gains = KickGains.from_gait(config[1])  # live gains; the law keeps its state

    def _on_plan(self, plan: WalkerPlan) -> None:
        self.plan = plan

    def _on_phase(self, ph: WalkerPhase) -> None:
        if ph.event in (Event.TOUCHDOWN, Event.LIFT_OFF):
            self.law.reset()  # a new double support starts from l_f = 0; SS has zero input
        self.phase = Phase(ph.phase)

    def energy_now(self, s: WalkerState) -> float:
        """(12) with phase I's constraint, plus the stance spring's energy (A5) from its compression."""
        robot = self.config[0]
        C, B = (np.array(m) for m in self.plan.constraint(1))
        e = conserved_energy(np.array([s.x_p_m, s.z_p_m]), np.array([s.dx_p_mps, s.dz_p_mps]), C, B,
                             robot.m_p_kg, robot.m_a_kg, robot.g_mps2)
        return float(e) + 0.5 * robot.k0_npm * max(s.stance_spring_m, 0.0) ** 2

    def _on_state(self, s: WalkerState) -> None:
        dt = 0.0 if self._last_t is None else s.stamp_s - self._last_t
        self._last_t = s.stamp_s
        if self.plan is None or dt <= 0.0:
            return  # nothing to aim at yet, or a repeated / out-of-order sample
        energy = self.energy_now(s)
        e_err = self.plan.target_energy_j - energy
        in_ds = self.phase == Phase.DS
        rate = float(self.law.step(np.array([e_err]), dt, np.array([in_ds]))[0])
        stance, rear = ("left", "right") if s.stance_left else ("right", "left")
        joint = f"{rear}_leg" if in_ds else f"{stance}_leg"
        self._cmd_pub.publish(encode_joint_command(JointCommand(s.stamp_sec, s.stamp_nanosec,
                                                                velocity={joint: rate})))
        self._energy_pub.publish(encode(EnergyStatus(
            stamp_sec=s.stamp_sec, stamp_nanosec=s.stamp_nanosec, step_index=self.plan.step_index,
            energy_j=energy, target_energy_j=self.plan.target_energy_j, energy_error_j=e_err,
            kick_rate_mps=rate, kick_displacement_m=float(self.law.lf[0]))))
        self.commands += 1

    def diagnostic_values(self) -> dict[str, str]:
        return {"commands": str(self.commands), "have plan": str(self.plan is not None),
                "kp": str(self.law.gains.kp)}


def main(args: list[str] | None = None) -> int:
    return run_node(KickController, args)


if __name__ == "__main__":
    raise SystemExit(main())
