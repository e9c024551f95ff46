"""The swing leg on the holonomic constraint (10): joint targets for the swing hip and leg.

Given the pendulum state over the stance foot and the plan's ``(C_a, B_a)`` of the current swing phase,
the swing mass must be at ``p_a = C_a p_p + B_a`` moving at ``C_a dp_p``; inverse kinematics
(gait.kinematics.swing_leg_ik) turns that into the swing hip angle and leg length and their rates.
The hip is placed on the stance leg through ``p_p``, at ``|hip| = l |p_p| / lam(l)``; its velocity is taken
as ``dp_p`` scaled the same way, i.e. at constant stance-leg length (Assumption 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import pendulum_distance, stance_leg_from_pendulum, swing_leg_ik, swing_leg_ik_velocity
from .params import RobotParams

__all__ = ["SwingTarget", "swing_target"]


@dataclass(frozen=True)
class SwingTarget:
    hip_rad: float
    hip_rate_radps: float
    length_m: float
    length_rate_mps: float
    p_a: np.ndarray  # the constraint's swing-mass position, relative to the stance foot
    clamped: bool  # the leg could not reach: length held at its limit


def swing_target(robot: RobotParams, C: np.ndarray, B: np.ndarray, p_p: np.ndarray, dp_p: np.ndarray,
                 pitch: float = 0.0, side: str = "swing") -> SwingTarget:
    """Joint targets that put the swing mass on (10) for the pendulum state ``p_p``, ``dp_p``."""
    p_p, dp_p = np.asarray(p_p, dtype=float), np.asarray(dp_p, dtype=float)
    _, l_stance = stance_leg_from_pendulum(robot, p_p)
    scale = float(l_stance / pendulum_distance(robot, l_stance))
    hip_rel, d_hip_rel = p_p * scale, dp_p * scale
    p_a, dp_a = C @ p_p + B, C @ dp_p
    ik = swing_leg_ik(robot, hip_rel, p_a, pitch, clamp=True, side=side)
    d_hip, d_len = swing_leg_ik_velocity(robot, hip_rel, p_a, d_hip_rel, dp_a, pitch)
    clamped = bool(np.any(ik.clamped))
    return SwingTarget(float(ik.hip_rad), float(d_hip), float(ik.length_m), 0.0 if clamped else float(d_len),
                       p_a, clamped)
