"""What ``/walker/markers`` draws, as plain shapes in the world frame (x forward, y left, z up), ROS-free.

From the joint positions (``/joint_states``: ``boom_x``, ``boom_z``, ``boom_pitch``, ``*_hip``, ``*_leg``,
``*_spring``; gait.kinematics' conventions), and when they are in, the model state (``/walker/state``),
the step's plan (``/walker/plan``), the torso's speed and the last step's summary (``/walker/steps``):

* ``torso``: a box at the hip, pitched with the torso;
* ``legs``: hip -> top of the spring, per leg: the feet of gait.kinematics.forward (``phi = boom_pitch +
  hip``, length ``l = l0_m + leg - spring``, the foot at ``hip + l u(phi)``);
* ``springs``: the spring of each leg (its last ``SPRING_DRAWN_M``), coloured by its load, green
  (unloaded) to red (``spring_full_m`` compressed);
* ``feet``: a sphere per foot;
* ``footholds``: the stance foot and the planned next foothold, ``stride_m`` ahead and ``rise_m`` up
  (stairs);
* ``swing_path``: the step's holonomic constraint, seed 1 eq (10): ``p_a = C_a p_p + B_a`` for the
  pendulum mass swept over the stance foot (its present distance, leaning from the lift-off lean to past
  event iii), each point with the constraint of its swing phase (I before midstance, II to the lean
  ``theta_iii``, III after), drawn from the stance foot;
* ``speed``: the target and the present speed, and the last step's midstance speed, as text.

The legs are drawn ``LEG_Y_M`` to each side of the plane (left at +y), as the MuJoCo model has them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from gait.kinematics import forward, leg_length
from gait.params import RobotParams

__all__ = ["LEG_Y_M", "SPRING_DRAWN_M", "Shape", "feet", "foot", "scene", "swing_path"]

LEG_Y_M = 0.06  # the hips' offset from the plane, m (sim_bridge/model/robot.xml)
SPRING_DRAWN_M = 0.1  # how much of the leg above the foot is drawn as its spring, m
TORSO_SIZE_M = (0.16, 0.2, 0.12)  # the torso box, m (robot.xml's torso geom)
TORSO_CENTRE_M = 0.07  # its centre above the hip, m
SWING_POINTS = 40

Point = tuple[float, float, float]
Colour = tuple[float, float, float, float]


@dataclass(frozen=True)
class Shape:
    """One marker: ``kind`` is ``cube`` (at ``points[0]``, pitched by ``pitch`` rad, nose up positive),
    ``sphere_list``, ``line_list`` (pairs of points), ``line_strip`` or ``text`` (at ``points[0]``).
    ``scale``: the cube's size, the spheres' diameter, the lines' width (x) or the text's height (z)."""

    ns: str
    kind: str
    points: tuple[Point, ...]
    colour: Colour
    scale: tuple[float, float, float]
    pitch: float = 0.0
    text: str = ""


def feet(robot: RobotParams, positions: Mapping[str, float]) -> dict[str, tuple[float, float]]:
    """Both feet in the world's (x, z), by side: gait.kinematics.forward with the left leg as its stance
    leg (which leg stands does not change where the feet are)."""
    lengths = {side: leg_length(robot, positions[f"{side}_leg"], positions[f"{side}_spring"])
               for side in ("left", "right")}
    pose = forward(robot, positions["boom_x"], positions["boom_z"], positions["boom_pitch"],
                   positions["left_hip"], lengths["left"], positions["right_hip"], lengths["right"])
    return {"left": pose.stance_foot, "right": pose.swing_foot}


def foot(robot: RobotParams, positions: Mapping[str, float], side: str) -> tuple[float, float]:
    """The foot of leg ``side`` ("left", "right") in the world's (x, z)."""
    return feet(robot, positions)[side]


def swing_path(plan, distance: float, lean_from: float, lean_to: float, n: int = SWING_POINTS
               ) -> list[tuple[float, float]]:
    """The swing mass ``p_a`` of eq (10) over the stance foot, (x, z), for the pendulum mass at
    ``distance`` from the stance foot leaning from ``lean_from`` to ``lean_to`` rad (forward positive),
    each point with the constraint of its swing phase (``plan``: a msgs_py WalkerPlan)."""
    out = []
    for k in range(n):
        lean = lean_from + (lean_to - lean_from) * k / (n - 1)
        p = (distance * math.sin(lean), distance * math.cos(lean))
        phase = 1 if lean < 0.0 else 2 if lean < plan.theta_iii_rad else 3
        (c_x, c_z), (b_x, b_z) = plan.constraint(phase)
        out.append((c_x[0] * p[0] + c_x[1] * p[1] + b_x, c_z[0] * p[0] + c_z[1] * p[1] + b_z))
    return out


def _load_colour(spring: float, full: float) -> Colour:
    load = min(max(spring / full, 0.0), 1.0)
    return load, 1.0 - load, 0.0, 1.0


def scene(robot: RobotParams, positions: Mapping[str, float], *, state=None, plan=None,
          speed_mps: float | None = None, last_step=None, spring_full_m: float = 0.08) -> list[Shape]:
    """The shapes of one frame (see the module docstring). ``state``, ``plan``, ``last_step``: msgs_py
    records (WalkerState, WalkerPlan, StepSummary) or None; ``speed_mps``: the torso's speed now."""
    hip = (positions["boom_x"], 0.0, positions["boom_z"])
    pitch = positions["boom_pitch"]
    cx = hip[0] - TORSO_CENTRE_M * math.sin(pitch)  # the box centre, TORSO_CENTRE_M up the pitched torso
    cz = hip[2] + TORSO_CENTRE_M * math.cos(pitch)
    shapes = [Shape("torso", "cube", ((cx, 0.0, cz),), (0.3, 0.45, 0.7, 1.0), TORSO_SIZE_M, pitch=pitch)]
    legs, dots = [], []
    where = feet(robot, positions)
    for side, y in (("left", LEG_Y_M), ("right", -LEG_Y_M)):
        fx, fz = where[side]
        length = math.hypot(fx - hip[0], fz - hip[2])  # the spring's top: SPRING_DRAWN_M up the leg
        k = SPRING_DRAWN_M / length if length > 0.0 else 0.0
        top = (fx - k * (fx - hip[0]), y, fz - k * (fz - hip[2]))
        legs += [(hip[0], y, hip[2]), top]
        dots.append((fx, y, fz))
        shapes.append(Shape(f"springs/{side}", "line_strip", (top, (fx, y, fz)),
                            _load_colour(positions[f"{side}_spring"], spring_full_m), (0.02, 0.0, 0.0)))
    shapes.append(Shape("legs", "line_list", tuple(legs), (0.6, 0.6, 0.65, 1.0), (0.03, 0.0, 0.0)))
    shapes.append(Shape("feet", "sphere_list", tuple(dots), (0.2, 0.2, 0.2, 1.0), (0.03, 0.03, 0.03)))
    if state is not None:
        sx, sz = where["left" if state.stance_left else "right"]
        holds = [(sx, 0.0, sz)]
        if plan is not None and math.isfinite(plan.stride_m) and plan.stride_m > 0.0:
            holds.append((sx + plan.stride_m, 0.0, sz + plan.rise_m))
        shapes.append(Shape("footholds", "sphere_list", tuple(holds), (1.0, 0.8, 0.0, 0.8),
                            (0.05, 0.05, 0.01)))
        if plan is not None:
            distance = math.hypot(state.x_p_m, state.z_p_m)
            lean_from = -(plan.liftoff_lean_rad or plan.theta_iii_rad)
            path = swing_path(plan, distance, lean_from, 1.5 * plan.theta_iii_rad)
            shapes.append(Shape("swing_path", "line_strip", tuple((sx + x, 0.0, sz + z) for x, z in path),
                                (0.1, 0.8, 0.9, 1.0), (0.01, 0.0, 0.0)))
    lines = []
    if plan is not None:
        lines.append(f"target {plan.target_speed_mps:.3f} m/s")
    if speed_mps is not None and math.isfinite(speed_mps):
        lines.append(f"now {speed_mps:.3f} m/s")
    if last_step is not None and math.isfinite(last_step.midstance_speed_mps):
        lines.append(f"step {last_step.index}: {last_step.midstance_speed_mps:.3f} m/s")
    if lines:
        shapes.append(Shape("speed", "text", ((hip[0], 0.0, hip[2] + 0.3),), (1.0, 1.0, 1.0, 1.0),
                            (0.0, 0.0, 0.05), text="\n".join(lines)))
    return shapes
