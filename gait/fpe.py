"""Foot-placement estimation to stop (seed 2, §5 and Appendix B, B.1-B.10), reduced to our planar robot.

Seed 2 chooses the last foot placement so that the total energy after the impact equals the potential
energy of balance upright over the new foot (B.10): the pendulum then rises over that foot and comes to
rest there. In the plane its unknowns (B.12) reduce to the lean and rate before the impact and the swing
leg's angle, i.e. the stride ``l``:

* B.1: the energy of single support is conserved -- the state just before touchdown follows from the
  energy (the planner gives that of its midstance target) and the stride;
* B.2: the swing foot is on the ground at touchdown: hip and the two feet form the triangle of the
  stride;
* A.20 (gait.impact.solve_impact): the touchdown impulse;
* B.10: ``TE+ = U_max``.

Our legs carry series springs with a strong damper (k0, c0), so the touchdown is not the instantaneous
inelastic impact of a rigid leg: the landing spring takes the velocity along the new leg over the next
~0.1 s, and the rear leg unloads. Seed 2 itself evaluates FPE "after the transient" when the support leg
changes length (§6); we do the same: the double support after touchdown is integrated for a point mass
on the two spring-damper legs (unilateral: a spring only pushes; both spring bases at ``l_f = 0``, as
the robot stands from that touchdown on), from the impact -- with the spring carrying no impulse, A.20
stops only the landing foot link (gait.impact), whose kinetic energy is lost -- to the moment the rear
leg unloads, and B.10 is applied to the energy then:

    TE+ = 1/2 M |v|^2 + M g z + 1/2 k0 c^2   vs   U_max = M g z_up + 1/2 k0 c_up^2

with ``z_up``/``c_up`` the height and compression standing still on the front leg. ``margin(l) = U_max -
TE+`` grows with the stride (a longer step turns more of the velocity into the landing leg); the stop
stride is where it equals ``energy_margin_j`` (> 0: the robot stops short of upright and settles back onto
the rear foot, in double support -- standing).

The rigid-leg (compass) case, ``v+ = v- - (e.v-) e`` along the new leg ``e``, is :func:`rigid_margin`; on
our robot it overestimates the touchdown loss some 100-fold (bench/bench_impact_map.py) and is kept as
the paper's reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .impact import solve_impact
from .params import RobotParams

__all__ = ["FpeResult", "StopEstimator", "point_mass_energy", "rigid_margin"]


@dataclass(frozen=True)
class FpeResult:
    """The stop stride and what it was computed from."""

    stride_m: float
    margin_j: float  # U_max - TE+ at that stride, J
    touchdown_speed_mps: float
    converged: bool  # False: no stride in the range reaches the margin (the closest end is returned)


def _touchdown_state(robot: RobotParams, energy_j: float, stride_m: float, support_length_m: float,
                     mass: float) -> tuple[np.ndarray, np.ndarray] | None:
    """B.1 + B.2 for a point mass ``mass``: the hip relative to the NEW foot and its velocity just before
    touchdown, ``None`` when the energy does not carry the mass that far.

    The geometry is the planner's event iv (13b): the feet ``stride_m`` apart, both legs
    ``support_length_m`` long -- the rear (stance) leg by its spring's compression ``l0 - l_s``, the
    landing leg shortened by its actuator. The velocity is perpendicular to the rear leg."""
    r, l_s = robot, support_length_m
    z2 = l_s**2 - 0.25 * stride_m**2
    if z2 <= 0.0:
        return None
    p = np.array([-0.5 * stride_m, math.sqrt(z2)])
    c_rear = max(r.l0_m - l_s, 0.0)
    kinetic = energy_j - mass * r.g_mps2 * p[1] - 0.5 * r.k0_npm * c_rear**2
    if kinetic <= 0.0:
        return None
    d = (p - np.array([-stride_m, 0.0])) / l_s  # along the rear leg, foot -> hip
    return p, math.sqrt(2.0 * kinetic / mass) * np.array([d[1], -d[0]])


def _upright(robot: RobotParams, mass: float, natural_length_m: float) -> float:
    """U_max: standing still upright on one leg of natural length ``natural_length_m``, its spring
    carrying the weight, J."""
    c = mass * robot.g_mps2 / robot.k0_npm
    return mass * robot.g_mps2 * (natural_length_m - c) + 0.5 * robot.k0_npm * c**2


def point_mass_energy(robot: RobotParams, speed_mps: float, height_m: float) -> float:
    """B.1's conserved quantity for the whole robot as a point mass at the hip: moving at ``speed_mps`` at
    hip height ``height_m`` over the stance foot (midstance), the stance spring compressed to it, J."""
    m = robot.m_p_kg + robot.m_a_kg
    c = max(robot.l0_m - height_m, 0.0)
    return 0.5 * m * speed_mps**2 + m * robot.g_mps2 * height_m + 0.5 * robot.k0_npm * c**2


def rigid_margin(robot: RobotParams, energy_j: float, stride_m: float, support_length_m: float) -> float:
    """``U_max - TE+`` for rigid legs: A.20 for a point mass whose new foot may not move along the leg
    (the compass-gait impact: the velocity along the new leg is lost)."""
    mass = robot.m_p_kg + robot.m_a_kg
    state = _touchdown_state(robot, energy_j, stride_m, support_length_m, mass)
    if state is None:
        return math.inf
    p, v = state
    e = p / np.linalg.norm(p)
    v_plus = solve_impact(mass * np.eye(2), e[None, :], v).u_plus
    te = 0.5 * mass * float(v_plus @ v_plus) + mass * robot.g_mps2 * float(p[1])
    return _upright(robot, mass, support_length_m) - te


class StopEstimator:
    """The stop stride of our robot (module docstring): the whole robot as a point mass at the hip on two
    massless spring-damper legs (k0, c0) whose actuators hold still from touchdown on -- the rear leg at
    ``l_f = 0``, the landing leg at the support length it landed with.

    ``foot_kg``: the unsprung mass below a spring (robot.xml's foot link), stopped at touchdown (A.20
    with the spring carrying no impulse, gait.impact); ``dt_s``: the RK4 step of the transient, which
    ends when the rear leg no longer pushes, or after ``max_transient_s``."""

    def __init__(self, robot: RobotParams, foot_kg: float = 0.34, dt_s: float = 2e-4,
                 max_transient_s: float = 0.5):
        self.robot = robot
        self.mass = robot.m_p_kg + robot.m_a_kg
        self.foot_kg = foot_kg
        self.dt_s, self.max_transient_s = dt_s, max_transient_s

    def _forces(self, p: np.ndarray, v: np.ndarray, feet: np.ndarray, natural: np.ndarray) -> np.ndarray:
        """Each leg's push on the hip (2 x 2): spring + damper along the leg, never pulling."""
        r = self.robot
        d = p[None, :] - feet
        length = np.hypot(d[:, 0], d[:, 1])
        u = d / length[:, None]
        push = r.k0_npm * (natural - length) - r.c0_nspm * (u @ v)
        push = np.where(length < natural, np.maximum(push, 0.0), 0.0)
        return push[:, None] * u

    def margin(self, energy_j: float, stride_m: float, support_length_m: float) -> tuple[float, float]:
        """``(U_max - TE+ after the transient, touchdown speed m/s)`` for a stop on a stride of
        ``stride_m`` with the legs ``support_length_m`` long at touchdown; ``(inf, 0)`` when the energy
        does not reach touchdown."""
        r, m = self.robot, self.mass
        state = _touchdown_state(r, energy_j, stride_m, support_length_m, m)
        if state is None:
            return math.inf, 0.0
        p, v = state
        speed = float(np.hypot(*v))
        # the landing foot link moves with the hip at touchdown and is stopped: its kinetic energy is lost
        v = v * math.sqrt(max(1.0 - self.foot_kg / m, 0.0))
        feet = np.array([[0.0, 0.0], [-stride_m, 0.0]])  # new (front) foot, rear foot
        natural = np.array([r.l0_m, r.l0_m])  # both spring bases at l_f = 0 from touchdown on
        g = np.array([0.0, -r.g_mps2])

        def deriv(p, v):
            return v, self._forces(p, v, feet, natural).sum(axis=0) / m + g

        t, dt = 0.0, self.dt_s
        while t < self.max_transient_s:  # RK4 until the rear leg no longer pushes
            k1p, k1v = deriv(p, v)
            k2p, k2v = deriv(p + 0.5 * dt * k1p, v + 0.5 * dt * k1v)
            k3p, k3v = deriv(p + 0.5 * dt * k2p, v + 0.5 * dt * k2v)
            k4p, k4v = deriv(p + dt * k3p, v + dt * k3v)
            p = p + dt / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
            v = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            t += dt
            if not self._forces(p, v, feet, natural)[1].any():
                break
        c = max(r.l0_m - float(np.hypot(*p)), 0.0)
        te = 0.5 * m * float(v @ v) + m * r.g_mps2 * float(p[1]) + 0.5 * r.k0_npm * c**2
        return _upright(r, m, r.l0_m) - te, speed

    def stride(self, energy_j: float, support_length_m: float, energy_margin_j: float = 0.0,
               lo_m: float = 0.1, hi_m: float = 0.45, tol_m: float = 1e-3) -> FpeResult:
        """The stride whose margin is ``energy_margin_j`` (B.10 with that much to spare), by bisection on
        ``[lo_m, hi_m]`` -- the margin grows with the stride; ``converged`` is False (and the nearer end
        returned) when the range holds no such stride."""
        def f(s: float) -> float:
            return self.margin(energy_j, s, support_length_m)[0] - energy_margin_j

        converged = f(lo_m) < 0.0 < f(hi_m)
        if not converged:
            lo_m = hi_m = lo_m if f(lo_m) >= 0.0 else hi_m
        while hi_m - lo_m > tol_m:
            mid = 0.5 * (lo_m + hi_m)
            lo_m, hi_m = (lo_m, mid) if f(mid) > 0.0 else (mid, hi_m)
        s = 0.5 * (lo_m + hi_m)
        margin, speed = self.margin(energy_j, s, support_length_m)
        return FpeResult(s, margin, speed, converged)
