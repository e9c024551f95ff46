"""The once-per-step planner of seed 1 §3.3: the constraint (10) of each swing phase, the kick target (14).

Shared by the two-mass simulator and the ``energy_planner`` node, so both plan a step the same way:

* the events (13a-13c) for the support length ``l_s`` of the target speed (the loaded midstance leg,
  errata E8), phases II and III from the events alone;
* phase I for the coming lift-off, predicted at lean ``-fraction * theta_iii`` over the new stance foot
  with the present leg length (gait.phase; errata E9), swing mass starting at the rear foot;
* the target energy: (12) at ``p = (0, l_s)``, ``dp = (v_target, 0)`` with phase I's constraint, plus the
  spring energy (A5) there and the configured offset.

Arrays broadcast: one planner call can plan many walkers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .energy import conserved_energy, midstance_leg_length, spring_energy
from .params import GaitParams, RobotParams
from .trajectory import SwingEvents, seed1_events, solve_constraint

__all__ = ["StepPlan", "StepPlanner", "liftoff_pose", "midstance_target_energy"]


def liftoff_pose(rel: np.ndarray, theta_iii: np.ndarray, fraction: float = 1.0) -> np.ndarray:
    """Pendulum position at the planned lift-off: the present leg length |rel| at lean -fraction*theta_iii."""
    lean = -fraction * np.asarray(theta_iii)
    radius = np.hypot(rel[..., 0], rel[..., 1])
    return radius[..., None] * np.stack([np.sin(lean), np.cos(lean)], axis=-1)


def midstance_target_energy(C: np.ndarray, B: np.ndarray, support_length: np.ndarray, speed: np.ndarray,
                            robot: RobotParams, offset_j: float = 0.0) -> np.ndarray:
    """E of (14) for the desired midstance state ``(0, l_s)``, ``(v, 0)`` with phase I's ``(C, B)``."""
    support_length = np.asarray(support_length, dtype=float)
    speed = np.broadcast_to(np.asarray(speed, dtype=float), support_length.shape)
    p_d = np.stack([np.zeros_like(support_length), support_length], axis=-1)
    v_d = np.stack([speed, np.zeros_like(speed)], axis=-1)
    e = conserved_energy(p_d, v_d, C, B, robot.m_p_kg, robot.m_a_kg, robot.g_mps2)
    return e + spring_energy(p_d, robot.l0_m, robot.k0_npm) + offset_j


@dataclass(frozen=True)
class StepPlan:
    """One step's plan: ``C`` (3, 2, 2) and ``B`` (3, 2) for swing phases I-III, and the kick target."""

    target_speed_mps: float
    target_energy_j: float
    support_length_m: float
    theta_iii_rad: float
    C: np.ndarray
    B: np.ndarray


class StepPlanner:
    """Plans a step for one walker (scalars) from the state at touchdown."""

    def __init__(self, robot: RobotParams, gait: GaitParams):
        gait.validate_against(robot)
        self.robot, self.gait = robot, gait

    def support_length(self, speed: float | np.ndarray) -> np.ndarray:
        r = self.robot
        if self.gait.midstance_compression:
            return midstance_leg_length(r.l0_m, r.k0_npm, r.m_p_kg, r.m_a_kg, r.g_mps2, speed)
        return np.full(np.shape(speed), r.l0_m)

    def events(self, speed: float | np.ndarray) -> SwingEvents:
        g = self.gait
        return seed1_events(g.la_ii_m, g.ha_ii_m, g.ha_iii_m, g.la_iv_m, self.support_length(speed))

    def plan(self, pendulum_rel: np.ndarray, rear_foot_rel: np.ndarray, speed: float) -> StepPlan:
        """Plan from the pendulum and rear-foot positions relative to the new stance foot (m)."""
        g = self.gait
        ev = self.events(speed)
        cond, bz = g.condition, g.condition1_bz_m
        C = np.empty((3, 2, 2))
        B = np.empty((3, 2))
        p_lift = liftoff_pose(np.asarray(pendulum_rel, dtype=float), ev.theta_iii, g.liftoff_lean_fraction)
        C[0], B[0] = solve_constraint(p_lift, ev.pp_ii, rear_foot_rel, ev.pa_ii, cond, bz)
        C[1], B[1] = solve_constraint(ev.pp_ii, ev.pp_iii, ev.pa_ii, ev.pa_iii, cond, bz)
        C[2], B[2] = solve_constraint(ev.pp_iii, ev.pp_iv, ev.pa_iii, ev.pa_iv, cond, bz)
        l_s = float(self.support_length(speed))
        e_target = float(midstance_target_energy(C[0], B[0], l_s, speed, self.robot, g.energy_offset_j))
        return StepPlan(float(speed), e_target, l_s, float(ev.theta_iii), C, B)
