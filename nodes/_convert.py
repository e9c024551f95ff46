"""Records of the topics (msgs_py) <-> the gait/ types the controller cores take. No math here."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from gait.controller import Commands
from gait.estimator import ModelState
from gait.planner import GaitMode, StepPlan
from gait.steps import Step
from msgs_py.joints import JointCommand
from msgs_py.records import StepSummary, WalkerPlan, WalkerState

__all__ = ["PlanGate", "StampPairs", "joint_command", "model_state", "step_plan", "step_summary"]


def model_state(s: WalkerState) -> ModelState:
    return ModelState(stance_left=s.stance_left, contact_left=s.contact_left, contact_right=s.contact_right,
                      airborne=not (s.contact_left or s.contact_right),
                      p_p=np.array([s.x_p_m, s.z_p_m]), dp_p=np.array([s.dx_p_mps, s.dz_p_mps]),
                      p_a=np.array([s.x_a_m, s.z_a_m]), dp_a=np.array([s.dx_a_mps, s.dz_a_mps]),
                      stance_foot_x=s.stance_foot_x_m, rear_foot_x=s.rear_foot_x_m,
                      stance_spring=s.stance_spring_m, rear_spring=s.rear_spring_m,
                      stance_grf=np.array([s.grf_stance_x_n, s.grf_stance_z_n]),
                      rear_grf=np.array([s.grf_rear_x_n, s.grf_rear_z_n]), hip_z=s.hip_z_m)


def step_plan(p: WalkerPlan) -> StepPlan:
    C = np.array([p.constraint(k)[0] for k in (1, 2, 3)])
    B = np.array([p.constraint(k)[1] for k in (1, 2, 3)])
    return StepPlan(p.target_speed_mps, p.target_energy_j, p.support_length_m, p.theta_iii_rad, C, B,
                    GaitMode(p.mode), p.liftoff_lean_rad or math.nan, p.stride_m or math.nan, p.rise_m,
                    p.stance_lf_start_m, p.stance_lf_end_m)


def joint_command(c: Commands, s: WalkerState, source: str) -> JointCommand:
    """The command answering state ``s`` (its stamp), from node ``source``."""
    return JointCommand(s.stamp_sec, s.stamp_nanosec, dict(c.position), dict(c.velocity), dict(c.effort),
                        source)


def step_summary(step: Step, stamp: tuple[int, int], index: int) -> StepSummary:
    """A finished gait.steps.Step as its /walker/steps record, stamped with its touchdown's sample, as step
    ``index`` (the phase detector's step index: /walker/phase's and /walker/plan's)."""
    e = step.energy
    return StepSummary(stamp[0], stamp[1], index=index, midstance_speed_mps=step.midstance_speed,
                       target_speed_mps=step.target_speed, stride_m=step.step_length, period_s=step.period,
                       energy_ds_j=e.get("DS", math.nan), energy_ss_i_j=e.get("SS_I", math.nan),
                       energy_ss_ii_j=e.get("SS_II", math.nan), energy_ss_iii_j=e.get("SS_III", math.nan),
                       kick_work_j=step.kick_work_j, stance_foot_x_m=step.stance_foot_x,
                       terrain_height_m=step.terrain_height)


class StampPairs:
    """Pairs two record streams by stamp: ``callback(a, b)`` once both records of one sample are in.

    The controller nodes act on a state together with the phase computed FROM that state: the two topics
    arrive in either order, and acting on a state with the phase of the sample before (or after) drives
    the wrong leg at every touchdown. Bounded: unmatched records older than ``keep`` samples go.
    """

    def __init__(self, callback, keep: int = 32):
        self.callback, self.keep = callback, keep
        self._a: dict[tuple[int, int], object] = {}
        self._b: dict[tuple[int, int], object] = {}

    def _add(self, mine: dict, other: dict, stamp: tuple[int, int], record, first: bool) -> None:
        match = other.pop(stamp, None)
        if match is None:
            mine[stamp] = record
            while len(mine) > self.keep:
                mine.pop(next(iter(mine)))
            return
        self.callback(*((record, match) if first else (match, record)))

    def add_a(self, record) -> None:
        self._add(self._a, self._b, (record.stamp_sec, record.stamp_nanosec), record, True)

    def add_b(self, record) -> None:
        self._add(self._b, self._a, (record.stamp_sec, record.stamp_nanosec), record, False)


class PlanGate:
    """Holds (state, phase) samples of a step until that step's plan is in, so every sample after a
    touchdown is acted on with the plan made at that touchdown -- as the batch runner does -- whatever
    the order in which the plan and the samples arrive. A plan later than ``max_wait_s`` (of sample
    time) releases the held samples with the plan at hand, counted in ``late``.
    """

    def __init__(self, act, max_wait_s: float = 0.02):
        self.act, self.max_wait_s = act, max_wait_s
        self.plan_step = -1
        self.late = 0
        self._held: deque = deque()

    def sample(self, state, phase) -> None:
        self._held.append((state, phase))
        self._flush()

    def plan(self, step_index: int) -> None:
        self.plan_step = step_index
        self._flush()

    def _flush(self) -> None:
        newest = self._held[-1][0].stamp_s if self._held else 0.0
        while self._held:
            state, phase = self._held[0]
            if phase.step_index > self.plan_step:
                if newest - state.stamp_s < self.max_wait_s:
                    return
                self.late += 1
            self._held.popleft()
            self.act(state, phase)
