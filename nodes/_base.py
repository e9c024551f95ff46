"""What the command nodes (kick controller, swing generator) share on top of walker_ros.node: the
sample they act on, a state paired with the phase computed from it, once its step's plan is in."""

from __future__ import annotations

from collections.abc import Callable

from gait.planner import StepPlan
from msgs_py.records import WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import PHASE, PLAN, PLAN_QOS, STATE
from walker_ros.node import WalkerNode

from ._convert import PlanGate, StampPairs, step_plan

__all__ = ["CommandNode"]


class CommandNode(WalkerNode):
    """A node that answers every sample with a command (``subscribe_samples``)."""

    def subscribe_samples(self, on_sample: Callable[[WalkerState, WalkerPhase], None]) -> None:
        """The controllers' input. ``/walker/plan`` is kept as ``self.plan`` (the record) and
        ``self.step_plan`` (gait.planner.StepPlan); each ``/walker/state`` meets the ``/walker/phase``
        computed from it (nodes._convert.StampPairs) and ``on_sample(state, phase)`` runs once its step's
        plan is in (nodes._convert.PlanGate, ``self.plan_gate``)."""
        self.plan: WalkerPlan | None = None
        self.step_plan: StepPlan | None = None
        self.plan_gate = PlanGate(on_sample)
        pairs = StampPairs(self.plan_gate.sample)

        def on_plan(plan: WalkerPlan) -> None:
            self.plan, self.step_plan = plan, step_plan(plan)
            self.plan_gate.plan(plan.step_index)

        self.subscribe_record(WalkerPlan, PLAN, PLAN_QOS, on_plan)
        self.subscribe_record(WalkerPhase, PHASE, self.sample_qos, pairs.add_b)

        def on_state(state: WalkerState) -> None:
            self.sample_time(state.stamp_ns)
            pairs.add_a(state)

        self.subscribe_record(WalkerState, STATE, self.sample_qos, on_state)
        self.clock_from_samples()

