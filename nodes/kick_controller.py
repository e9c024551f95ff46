"""``kick_controller``: the double-support kick of seed 1 (14), (15) -> /joint_commands, /walker/energy.

In double support the energy of the latest state, (12) with phase I's constraint from ``/walker/plan``
plus the stance spring (A5) -- taken after the lifting leg's catch-up (errata E14) -- is compared with the
plan's target; the kick law (gait.kick.KickLaw: PID, rate limit, displacement bounds, anti-windup) turns
the error into a velocity command for the rear leg's prismatic actuator (the forced displacement rate
``dl_f/dt``), from step ``kick_from_step`` on. In single support the input is zero: the stance leg's
spring base holds at ``l_f = 0``. The logic is gait.controller.KickCore. Commands carry the stamp of
the state they answer; ``/walker/energy`` reports every sample, and ``/walker/steps`` each step
(gait.steps.StepLog on the estimated state: its midstance speed is the state's ``dx_p_mps``) at the
touchdown that ends it.

    ros2 run intermittent_walker kick_controller --ros-args --params-file params/robot.yaml \\
        --params-file params/gait.yaml
    ros2 param set /kick_controller kp 0.8       # live; kp -1 is refused
"""

from __future__ import annotations

from sensor_msgs.msg import JointState

from gait.controller import KickCore
from gait.params import GaitParams, RobotParams
from gait.phase import Event, Phase
from gait.steps import StepLog
from gait.terrain import Terrain
from msgs_py.joints import joint_command_cdr
from msgs_py.records import EnergyStatus, StepSummary, WalkerPhase, WalkerState
from msgs_py.topics import CONTROL_QOS, ENERGY, JOINT_COMMANDS, KICK_CONTROLLER, STEPS, STEPS_QOS
from nodes._base import CommandNode
from nodes._convert import joint_command, model_state, step_summary
from walker_ros.node import StreamParams
from walker_ros.realtime import RealtimeParams
from walker_ros.runtime import run_node


class KickController(CommandNode):
    def __init__(self, **kwargs):
        super().__init__(KICK_CONTROLLER, (RobotParams, GaitParams, RealtimeParams, StreamParams),
                         **kwargs)
        self.core = KickCore(self.config[RobotParams], self.config[GaitParams])
        # live gains; the law keeps its state
        self.on_config(lambda config: self.core.configure(config[GaitParams]))
        self.phase = Phase.DS
        self.step_index = 0
        self._last_t: float | None = None
        self.commands = 0
        self._cmd_pub = self.create_tapped_publisher(JointState, JOINT_COMMANDS, CONTROL_QOS)
        self._energy_pub = self.create_record_publisher(EnergyStatus, ENERGY, CONTROL_QOS)
        # the step running and the one before, until it is published; the terrain hint for each step's ground
        self.steps = StepLog(Terrain.parse(self.config[GaitParams].terrain), keep=2)
        # the steps started (StepLog's count) -> (their touchdown's stamp, the phase's step index there)
        self._touchdowns: dict[int, tuple[tuple[int, int], int]] = {}
        self._steps_pub = self.create_record_publisher(StepSummary, STEPS, STEPS_QOS)
        self.subscribe_samples(self._on_sample)

    @property
    def law(self):
        return self.core.law

    def _on_sample(self, s: WalkerState, ph: WalkerPhase) -> None:
        if ph.event in (Event.TOUCHDOWN, Event.LIFT_OFF):
            self.core.reset()  # a new double support starts from l_f = 0; SS has zero input
        self.phase = Phase(ph.phase)
        self.step_index = ph.step_index
        self._on_state(s)

    def energy_now(self, s: WalkerState) -> float:
        """The energy the kick controls (gait.controller.KickCore.energy)."""
        return self.core.energy(model_state(s), self.step_plan)

    def _on_state(self, s: WalkerState) -> None:
        dt = 0.0 if self._last_t is None else s.stamp_s - self._last_t
        self._last_t = s.stamp_s
        if self.step_plan is None or dt < 0.0:
            return  # nothing to aim at yet, or an out-of-order sample (a repeated one gets the hold)
        out = self.core.update(model_state(s), self.step_plan, self.phase, dt, self.step_index)
        self._cmd_pub.publish(joint_command_cdr(joint_command(out.commands, s, self.get_name())))
        self._energy_pub.publish(EnergyStatus(
            stamp_sec=s.stamp_sec, stamp_nanosec=s.stamp_nanosec, step_index=self.plan.step_index,
            energy_j=out.energy_j, target_energy_j=self.step_plan.target_energy_j,
            energy_error_j=out.energy_error_j, kick_rate_mps=out.rate_mps,
            kick_displacement_m=out.displacement_m))
        self.commands += 1
        self._step_sample(s, out.energy_j)

    def _step_sample(self, s: WalkerState, energy_j: float) -> None:
        """Feed the step log; at a touchdown, publish the step it ended."""
        started = self.steps.count
        self.steps.sample(s.stamp_s, self.phase, s.stance_foot_x_m, s.dx_p_mps, energy_j,
                          self.step_plan.target_speed_mps)
        if self.steps.count == started:
            return
        self._touchdowns[started] = ((s.stamp_sec, s.stamp_nanosec), self.step_index)
        if started > 0:
            stamp, index = self._touchdowns.pop(started - 1)
            self._steps_pub.publish(step_summary(self.steps.steps[-2], stamp, index))

    def diagnostic_values(self) -> dict[str, str]:
        return {"late plans": str(self.plan_gate.late), "commands": str(self.commands),
                "have plan": str(self.plan is not None),
                "kp": str(self.law.gains.kp)}


def main(args: list[str] | None = None) -> int:
    return run_node(KickController, args)


if __name__ == "__main__":
    raise SystemExit(main())
