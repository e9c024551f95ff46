"""``phase_detector``: ``/walker/state`` -> ``/walker/phase`` (DS, SS I-III and events i-iv, and contact
events), per sample.

Lift-off (i) is commanded at lean ``-theta_iii`` over the new stance foot, midstance (ii) at lean 0,
motion fix (iii) at ``theta_iii``, touchdown (iv) when the swing foot lands (both feet in contact after
midstance). ``theta_iii`` and the lift-off lean come from the latest ``/walker/plan`` (no
lift-off before the first one), and a standing plan (``mode`` 2) holds double support. The math is
gait.phase.PhaseTracker; each phase message carries its state's stamp.

Contact monitoring (seed 2 App. A.5, gait.contact.ContactMonitor): the state's ground reaction forces
are checked against (A.9) and the friction cone (A.10) with the phase just found; a slip, an early
lift-off or a fall goes out as ``contact_event`` (and the leg, ``contact_event_left``) of that
sample's phase message, and is counted on ``/diagnostics`` per kind and leg with the last one and its
time. Parameters: ``friction_mu``, ``unloaded_below_n``, ``violation_samples``, ``fall_height_m``.

    ros2 run intermittent_walker phase_detector --ros-args --params-file params/robot.yaml \\
        --params-file params/gait.yaml
"""

from __future__ import annotations

import math

from gait.contact import ContactKind, ContactMonitor, by_leg
from gait.params import ContactParams, GaitParams, RobotParams
from gait.phase import Event, PhaseTracker
from gait.planner import GaitMode, StepPlanner
from msgs_py.records import WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import CONTROL_QOS, PHASE, PHASE_DETECTOR, PLAN, PLAN_QOS, STATE
from walker_ros.node import NodeConfig, StreamParams, WalkerNode
from walker_ros.realtime import RealtimeParams
from walker_ros.runtime import run_node


class PhaseDetector(WalkerNode):
    def __init__(self, **kwargs):
        super().__init__(PHASE_DETECTOR, (RobotParams, GaitParams, RealtimeParams, ContactParams,
                                         StreamParams), **kwargs)
        robot, gait = self.config[RobotParams], self.config[GaitParams]
        theta_iii = float(StepPlanner(robot, gait).events(gait.target_speed_mps).theta_iii)
        self.tracker = PhaseTracker(theta_iii, gait.liftoff_lean_fraction, hold=True)  # until the first plan
        self.contact = ContactMonitor(self.config[ContactParams])
        self.on_config(self._apply_config)
        self.events_seen = 0
        self._pub = self.create_record_publisher(WalkerPhase, PHASE, CONTROL_QOS)
        self.subscribe_record(WalkerState, STATE, self.sample_qos, self._on_state)
        self.subscribe_record(WalkerPlan, PLAN, PLAN_QOS, self._on_plan)
        self.clock_from_samples()

    def _apply_config(self, config: NodeConfig) -> None:
        self.tracker.liftoff_fraction = config[GaitParams].liftoff_lean_fraction
        self.contact.params = config[ContactParams]

    def _on_plan(self, plan: WalkerPlan) -> None:
        self.tracker.follow(plan.theta_iii_rad, plan.liftoff_lean_rad or None, plan.mode == GaitMode.STAND,
                            plan.mode == GaitMode.LAST_STEP)

    def _on_state(self, s: WalkerState) -> None:
        self.sample_time(s.stamp_ns)
        theta = math.atan2(s.x_p_m, s.z_p_m)
        phase, event = self.tracker.update(s.stamp_s, theta, s.double_support)
        if event != Event.NONE:
            self.events_seen += 1
        forces = by_leg(s.stance_left, (s.grf_stance_x_n, s.grf_stance_z_n), (s.grf_rear_x_n, s.grf_rear_z_n))
        contact = self.contact.update(s.stamp_s, phase, s.stance_left, forces, s.hip_z_m).event
        self._pub.publish(WalkerPhase(
            stamp_sec=s.stamp_sec, stamp_nanosec=s.stamp_nanosec, phase=int(phase), event=int(event),
            step_index=self.tracker.step_index, time_in_phase_s=self.tracker.time_in_phase(s.stamp_s),
            contact_event=int(contact.kind) if contact else 0,
            contact_event_left=bool(contact and contact.leg == "left")))

    def diagnostic_values(self) -> dict[str, str]:
        values = {"phase": self.tracker.phase.name, "step": str(self.tracker.step_index),
                  "events": str(self.events_seen)}
        for kind in (ContactKind.SLIP, ContactKind.EARLY_LIFTOFF, ContactKind.FALL):
            for leg in ("left", "right"):
                values[f"contact {kind.label} {leg}"] = str(self.contact.counts[(kind, leg)])
        last = self.contact.last
        values["contact last"] = f"{last.kind.label} {last.leg} at {last.t_s:.3f} s" if last else "none"
        return values

    def diagnostic_warnings(self) -> list[str]:
        n, last = sum(self.contact.counts.values()), self.contact.last
        return [f"{n} contact event(s), last: {last.kind.label} {last.leg}"] if n else []


def main(args: list[str] | None = None) -> int:
    return run_node(PhaseDetector, args)


if __name__ == "__main__":
    raise SystemExit(main())
