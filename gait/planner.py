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

import dataclasses
import math
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property

import numpy as np

from walker_config import ParamError

from .energy import conserved_energy, midstance_leg_length
from .fpe import FpeResult, StopEstimator, point_mass_energy
from .kinematics import leg_com_distance, pendulum_distance, stance_leg_from_pendulum
from .params import GaitParams, RobotParams
from .planar import Mat2, Vec2, mat2, rotation, xz
from .terrain import Terrain
from .trajectory import SwingEvents, seed1_events, solve_constraint

__all__ = ["LAST_STEP", "STAND", "START", "WALK", "GaitMode", "StepPlan", "StepPlanner", "liftoff_pose",
           "midstance_target_energy", "robot_events", "stance_leg_work_j", "swing_mass_from_foot"]


def swing_mass_from_foot(robot: RobotParams, hip: np.ndarray, foot: np.ndarray) -> np.ndarray:
    """The swing-leg CoM of a leg from ``hip`` to ``foot``: ``hip + r(|d|) d / |d|``, ``d = foot - hip``
    (the foot itself when the swing mass sits at the foot)."""
    d = np.asarray(foot, dtype=float) - np.asarray(hip, dtype=float)
    length = np.hypot(d[..., 0], d[..., 1])
    return hip + (leg_com_distance(robot, length) / length)[..., None] * d


def robot_events(robot: RobotParams, la_ii: float, ha_ii: float, ha_iii: float, la_iv: float,
                 l_s: float | np.ndarray) -> SwingEvents:
    """Events (13a-13c) for a robot whose swing mass is the leg CoM (docs/errata.md E13).

    Seed 1 puts ``p_a^iv`` on the floor, which a CoM cannot reach. Events iii and iv are therefore
    defined for the FOOT: they are (13a-13c) (gait.trajectory.seed1_events) read as the hip and the
    foot -- at iv the feet ``l_a^iv`` apart, both legs ``l_s`` long; iii is iv turned back by
    ``beta = asin(h_a^iii / l_a^iv)`` about the stance foot (errata E1). Each hip/foot pair is then mapped
    to the model: ``p_p = lam(l_s) / l_s * hip`` (the pendulum mass on the stance leg) and ``p_a`` = the
    swing-leg CoM (:func:`swing_mass_from_foot`). Event ii stays a CoM point, ``p_p^ii = (0, lam(l_s))``,
    ``p_a^ii = (l_a^ii, h_a^ii)``. With the swing mass at the foot (the two-mass model of App. A,
    ``lam(l) = l``, ``r(l) = l``) these are exactly (13a-13c).
    """
    l_s = np.asarray(l_s, dtype=float)
    feet = seed1_events(la_ii, ha_ii, ha_iii, la_iv, l_s)  # read as hip (pp) and foot (pa) points
    lam = (pendulum_distance(robot, l_s) / l_s)[..., None]
    return SwingEvents(
        pp_ii=lam * feet.pp_ii,  # (0, lam(l_s))
        pa_ii=feet.pa_ii,
        pp_iii=lam * feet.pp_iii,
        pa_iii=swing_mass_from_foot(robot, feet.pp_iii, feet.pa_iii),
        pp_iv=lam * feet.pp_iv,
        pa_iv=swing_mass_from_foot(robot, feet.pp_iv, feet.pa_iv),
    )


def stair_events(robot: RobotParams, la_ii: float, ha_ii: float, ha_iii: float, la_iv: float, l_s: float,
                 rise_m: float, stance_lf_m: float) -> SwingEvents:
    """Events for a step onto ground ``rise_m`` above the stance foot (below it: < 0), seed 2 §4.

    Going up the landing leg is shortened by the rise (it lands ``l_s - rise`` long, and extends to full
    length during the next step); going down the stance leg shortens during the step by ``-stance_lf_m``
    and the landing leg lands at full length. At iv the foot is at ``(la_iv, rise)``, the hip where the
    stance leg (``l_s + stance_lf_m``) and the landing leg meet; iii is iv turned back by
    ``beta = asin(h_a^iii / |foot|)`` about the stance foot (as (13c), errata E1); ii is the hip over the
    stance foot, the swing-leg CoM at ``(l_a^ii, h_a^ii + max(rise, 0))`` (lifted by the rise: the foot
    must clear the riser). Mapped to the model as :func:`robot_events`. ``rise_m = 0``, ``stance_lf_m =
    0`` give :func:`robot_events`' events."""
    l_st, l_sw = l_s + stance_lf_m, l_s - max(rise_m, 0.0)
    foot = np.array([la_iv, rise_m])
    d = float(np.hypot(*foot))
    a = (l_st**2 - l_sw**2 + d**2) / (2.0 * d)
    if not (0.0 < ha_iii < d and a < l_st):
        raise ParamError(f"stairs: a step of {la_iv} m rising {rise_m} m cannot be reached with legs of "
                         f"{l_st:.3f} / {l_sw:.3f} m")
    u = foot / d
    hip_iv = a * u + math.sqrt(l_st**2 - a**2) * np.array([-u[1], u[0]])
    rot = rotation(math.asin(ha_iii / d))
    hip_iii, foot_iii = hip_iv @ rot.T, foot @ rot.T
    lam = float(pendulum_distance(robot, l_st)) / l_st
    return SwingEvents(
        pp_ii=np.array([0.0, float(pendulum_distance(robot, l_st))]),
        pa_ii=np.array([la_ii, ha_ii + max(rise_m, 0.0)]),
        pp_iii=lam * hip_iii,
        pa_iii=swing_mass_from_foot(robot, hip_iii, foot_iii),
        pp_iv=lam * hip_iv,
        pa_iv=swing_mass_from_foot(robot, hip_iv, foot),
    )


@dataclass(frozen=True)
class TerrainStep:
    """What the terrain (seed 2 §4) asks of one step: its stride (moved off the step edges), the rise of
    the landing point over the stance foot, and the stance leg's forced displacement ``l_f`` at the
    start of the step (short by the last rise after a step up) and at its midstance (short by the coming
    drop before a step down)."""

    stride_m: float | None
    rise_m: float = 0.0
    stance_lf_start_m: float = 0.0
    stance_lf_end_m: float = 0.0


def liftoff_pose(rel: np.ndarray, theta_iii: np.ndarray, fraction: float = 1.0) -> np.ndarray:
    """Pendulum position at the planned lift-off: the present leg length |rel| at lean -fraction*theta_iii."""
    lean = -fraction * np.asarray(theta_iii)
    radius = np.hypot(rel[..., 0], rel[..., 1])
    return radius[..., None] * np.stack([np.sin(lean), np.cos(lean)], axis=-1)


def stance_leg_work_j(robot: RobotParams, lf_start_m: float, lf_end_m: float) -> float:
    """The work the stance leg's transition on stairs does on the walker, as the plan counts it: ``M g
    (l_f end - l_f start)`` (seed 2 §4, Fig 4: single support is not conservative while the leg moves).
    The kick aims this much below the midstance energy; the stance hip's trim in single support
    (gait.controller.SwingCore, errata E21) makes up what the robot's transition does otherwise."""
    return (robot.m_p_kg + robot.m_a_kg) * robot.g_mps2 * (lf_end_m - lf_start_m)


def midstance_target_energy(C: np.ndarray, B: np.ndarray, support_length: np.ndarray, speed: np.ndarray,
                            robot: RobotParams, offset_j: float = 0.0, stance_lf_m: float = 0.0
                            ) -> np.ndarray:
    """E of (14) for the desired midstance state ``p = (0, lam(l))``, ``dp = (v lam(l) / l, 0)`` with phase
    I's ``(C, B)``, plus the stance spring's energy (A5) at the leg length ``l_s`` and the leg servo's in
    series with it (errata E16). ``stance_lf_m``: the stance leg's forced displacement at midstance
    (stairs: shortened before a step down), ``l = l_s + stance_lf_m``.

    ``speed`` is the hip's, what the boom measures and every step figure reports. The pendulum mass sits on
    the stance leg ``lam(l)`` from the foot, below the hip, so at midstance it moves at ``lam(l) / l`` of
    the hip's speed, 0.964 on the robot (errata E15); with the mass at the foot (the two-mass simulation)
    ``lam(l) = l`` and the two are one."""
    support_length = np.asarray(support_length, dtype=float)
    speed = np.broadcast_to(np.asarray(speed, dtype=float), support_length.shape)
    leg = support_length + stance_lf_m
    distance = pendulum_distance(robot, leg)
    p_d = np.stack([np.zeros_like(support_length), distance], axis=-1)
    v_d = np.stack([speed * distance / leg, np.zeros_like(speed)], axis=-1)
    e = conserved_energy(p_d, v_d, C, B, robot.m_p_kg, robot.m_a_kg, robot.g_mps2)
    # the spring and the servo in series (E16): the same force F = (l0 - l_s) / compliance in both
    force = np.maximum(robot.l0_m - support_length, 0.0) / robot.leg_compliance_mpn
    spring = 0.5 * force**2 * robot.leg_compliance_mpn
    return e + spring + offset_j


class GaitMode(IntEnum):
    """What a plan asks of the step it is for (gait.controller.GaitSequencer decides which)."""

    WALK = 0  # a step of the gait
    LAST_STEP = 1  # the stop step: its stride from foot-placement estimation (gait.fpe); it ends standing
    STAND = 2  # standing in double support: no lift-off, no kick, both spring bases at l_f = 0, hips limp
    START = 3  # the first step from standing: in its double support the rear leg turns the hip forward
    #            over the front foot (gait.controller.KickCore), lift-off at the plan's ``liftoff_lean_rad``


#: The members by name, for the per-sample code (as gait.phase's DS, ...).
WALK, LAST_STEP, STAND, START = GaitMode


@dataclass(frozen=True)
class StepPlan:
    """One step's plan: ``C`` (3, 2, 2) and ``B`` (3, 2) for swing phases I-III, and the kick target.

    ``liftoff_lean_rad``: lift-off (event i) when the lean over the stance foot reaches minus this;
    ``stride_m``: the step length planned (event iv's feet apart)."""

    target_speed_mps: float
    target_energy_j: float
    support_length_m: float
    theta_iii_rad: float
    C: np.ndarray
    B: np.ndarray
    mode: GaitMode = GaitMode.WALK
    liftoff_lean_rad: float = math.nan
    stride_m: float = math.nan
    rise_m: float = 0.0  # the landing point's height over the stance foot
    stance_lf_start_m: float = 0.0  # the stance leg's l_f at the plan ...
    stance_lf_end_m: float = 0.0  # ... and from midstance on (stairs: the transition of seed 2 §4)

    @property
    def stairs(self) -> bool:
        """The stance leg changes length in this step's single support (seed 2 §4)."""
        return self.stance_lf_start_m != self.stance_lf_end_m

    def midstance_energy_j(self, robot: RobotParams) -> float:
        """The energy (12) + (A5) this plan wants at midstance: the kick's target plus the work of the
        stance leg's transition (:func:`stance_leg_work_j`); the target itself off the stairs."""
        return self.target_energy_j + stance_leg_work_j(robot, self.stance_lf_start_m, self.stance_lf_end_m)

    def stance_transition(self, lean_rad: float) -> tuple[float, float, float]:
        """The stance leg's transition on stairs as a function of the lean over the stance foot (errata E21):
        ``(l_f, dl_f / dlean, done)``. A quintic (zero slope and curvature at both ends) in the lean, from
        ``stance_lf_start_m`` at the planned lift-off (lean ``-liftoff_lean_rad``) to ``stance_lf_end_m`` at
        midstance (lean 0), where the swing constraint's event ii expects it; ``done`` in [0, 1] is the
        quintic's progress. Before the lift-off lean: the start value; past midstance: the end value."""
        a, b = self.stance_lf_start_m, self.stance_lf_end_m
        start = -self.liftoff_lean_rad
        if a == b or not start < 0.0:
            return b, 0.0, 1.0
        u = 1.0 - lean_rad / start  # 0 at the lift-off lean, 1 at midstance
        if u <= 0.0:
            return a, 0.0, 0.0
        if u >= 1.0:
            return b, 0.0, 1.0
        done = min(u * u * u * (10.0 + u * (-15.0 + 6.0 * u)), 1.0)  # (rounding can pass 1 by an ulp)
        d_done = 30.0 * u * u * (1.0 - u) * (1.0 - u) / -start  # d done / d lean
        return a + (b - a) * done, (b - a) * d_done, done

    @cached_property
    def constraints(self) -> tuple[tuple[Mat2, Vec2], ...]:
        """``(C, B)`` of swing phases I-III as floats (gait.planar's Mat2, Vec2): the per-sample kick's and
        swing's copy of the plan's constraint (10), made at the first sample that asks."""
        return tuple((mat2(c), xz(b)) for c, b in zip(self.C, self.B, strict=True))

    def stand(self, last_rise_m: float = 0.0) -> StepPlan:
        """This plan made the standing one (the constraint kept, unused: nothing swings). Standing,
        ``rise_m`` is the last step's: the ground under the front foot over that under the rear foot."""
        return dataclasses.replace(self, mode=GaitMode.STAND, target_speed_mps=0.0, rise_m=last_rise_m,
                                   stance_lf_start_m=0.0, stance_lf_end_m=0.0)


class StepPlanner:
    """Plans a step for one walker (scalars) from the state at touchdown."""

    def __init__(self, robot: RobotParams, gait: GaitParams):
        gait.validate_against(robot)
        self.robot, self.gait = robot, gait
        self.stop_estimator = StopEstimator(robot)
        self.terrain = Terrain.parse(gait.terrain)

    def terrain_step(self, stance_x_m: float, rear_x_m: float, stride_m: float | None,
                     longer_only: bool = False) -> TerrainStep:
        """The stride nearest the commanded one (``None``: ``la_iv_m``) whose landing point is at least
        ``foothold_margin_m`` from a step edge (``riser_margin_m`` before a riser), and the rises of the
        last and the coming step (seed 2 §4): going up the landing leg is shortened by the rise, and the
        stance leg extends back to full length during the next step; going down the stance leg shortens
        by the drop during this one. ``longer_only``: only as long or longer (a stop's last step: longer
        stops short of upright, shorter would carry the robot over its foot)."""
        t, g = self.terrain, self.gait
        if t.flat:
            return TerrainStep(stride_m)
        nominal = g.la_iv_m if stride_m is None else stride_m
        lo, hi = 2.0 * g.la_ii_m, 0.9 * self.robot.l0_m
        candidates = sorted((nominal + 0.005 * k for k in range(0 if longer_only else -20, 21)),
                            key=lambda s: abs(s - nominal))
        stride = next((s for s in candidates if lo <= s <= hi
                       and t.foothold_ok(stance_x_m + s, g.foothold_margin_m, g.riser_margin_m)), nominal)
        h = t.height(stance_x_m)
        rise, last_rise = t.height(stance_x_m + stride) - h, h - t.height(rear_x_m)
        return TerrainStep(stride, rise, -max(last_rise, 0.0), -max(-rise, 0.0))

    def support_length(self, speed: float | np.ndarray) -> np.ndarray:
        r = self.robot
        if self.gait.midstance_compression:
            return midstance_leg_length(r.l0_m, r.k0_npm, r.m_p_kg, r.m_a_kg, r.g_mps2, speed,
                                        unsprung_kg=r.foot_mass_kg, compliance_mpn=r.leg_compliance_mpn)
        return np.full(np.shape(speed), r.l0_m)

    def stride_gait(self, stride_m: float | None) -> GaitParams:
        """The gait for one step of stride ``stride_m`` (None: the configured ``la_iv_m``): the stride and
        the event-iii clearance scaled with it (``ha_iii_stride_exponent``); ParamError (named) for a stride
        this robot cannot take."""
        g = self.gait
        if stride_m is None or stride_m == g.la_iv_m:
            return g
        lo, hi = 2.0 * g.la_ii_m, self.robot.l0_m  # past event ii's foot; no longer than a leg
        if not (math.isfinite(stride_m) and lo <= stride_m <= hi):
            raise ParamError(f"step length: {stride_m} m is outside [{lo:.3f}, {hi:.3f}] m (twice la_ii_m, "
                             f"the leg l0_m)")
        h = g.ha_iii_m * (stride_m / g.la_iv_m) ** g.ha_iii_stride_exponent
        step = dataclasses.replace(g, la_iv_m=float(stride_m), ha_iii_m=h)
        try:
            step.validate_against(self.robot)
        except ParamError as err:
            raise ParamError(f"step length {stride_m} m: {err}") from None
        return step

    def events(self, speed: float | np.ndarray, stride_m: float | None = None) -> SwingEvents:
        g = self.stride_gait(stride_m)
        return robot_events(self.robot, g.la_ii_m, g.ha_ii_m, g.ha_iii_m, g.la_iv_m,
                            self.support_length(speed))

    def _liftoff_theta(self, theta_iii: float, speed: float, landed_m: float, stride_m: float) -> float:
        """The lean (magnitude) this double support lifts off at (errata E20): ``theta_iii`` of the step
        planned -- unless that step is longer than the one that just landed (``landed_m``, rear foot to
        stance foot): the pendulum then already leans further back than ``-theta_iii`` at touchdown, and
        the rear foot would lift at once, under the landing's peak load. It lifts off at the lean of the
        landed step's ``theta_iii`` instead, as a steady gait of that step would. (A landed step shorter
        than any stride this robot plans -- the first from standing -- keeps ``theta_iii``.)"""
        if not 2.0 * self.gait.la_ii_m <= landed_m < stride_m:
            return theta_iii
        return min(theta_iii, float(self.events(speed, landed_m).theta_iii))

    def stop_stride(self, speed: float) -> FpeResult:
        """The stride of the last step of a stop at ``speed`` (seed 2 B.10 with ``stop_energy_margin_j``
        to spare, gait.fpe), within the strides this robot takes (:meth:`stride_gait`)."""
        g, r = self.gait, self.robot
        l_s = float(self.support_length(speed))
        energy = point_mass_energy(r, speed, l_s)
        return self.stop_estimator.stride(energy, l_s, g.stop_energy_margin_j, lo_m=2.0 * g.la_ii_m,
                                          hi_m=min(r.l0_m, 0.9 * 2.0 * l_s))

    def midstance_energy_gap(self, plan: StepPlan, speed_mps: float) -> float:
        """The energy (12) + (A5) that separates ``plan``'s desired midstance from one at hip speed
        ``speed_mps`` (same height, phase I's constraint): what the kick's target was short by
        (gait.adapt, E17)."""
        C, B = plan.C[0], plan.B[0]
        l_s, lf = plan.support_length_m, plan.stance_lf_end_m
        return float(midstance_target_energy(C, B, l_s, plan.target_speed_mps, self.robot, 0.0, lf)
                     - midstance_target_energy(C, B, l_s, speed_mps, self.robot, 0.0, lf))

    def plan(self, pendulum_rel: np.ndarray, rear_foot_rel: np.ndarray, speed: float,
             stride_m: float | None = None, mode: GaitMode = GaitMode.WALK,
             terrain: TerrainStep | None = None, learned_offset_j: float = 0.0) -> StepPlan:
        """Plan from the pendulum and rear-foot positions relative to the new stance foot (m), for a step of
        stride ``stride_m`` (seed 2's step-to-step command; None: the configured ``la_iv_m``).

        Phase I starts at the predicted lift-off: the pendulum at :func:`liftoff_pose`, the swing mass
        where the rear leg's CoM is then, its foot still on the ground at ``rear_foot_rel``. A ``START``
        plan lifts off ``start_liftoff_lean_rad`` behind the stance foot (standing leans further back than
        a walking double support: the kick must bring the hip forward first); a ``LAST_STEP`` plan takes
        the stop stride (:meth:`stop_stride`) instead of ``stride_m`` (unless ``terrain`` gives one: then
        it was planned from the stop stride). ``terrain`` (:meth:`terrain_step`):
        the stride, the rise and the stance leg's transition of a step on stairs; the kick's target then
        leaves out the work the stance leg does, ``M g (l_f end - l_f start)`` (seed 2 §4, Fig 4: single
        support is not conservative while the leg moves). ``learned_offset_j``: the step-to-step offset of
        the target (gait.adapt.EnergyAdapter, E17), on top of the configured ``energy_offset_j``."""
        g = self.gait
        if mode == GaitMode.LAST_STEP and terrain is None:
            stride_m = self.stop_stride(speed).stride_m
        step = terrain or TerrainStep(stride_m)
        stride_m = step.stride_m
        sg = self.stride_gait(stride_m)
        l_s = float(self.support_length(speed))
        if step.rise_m or step.stance_lf_end_m:
            ev = stair_events(self.robot, sg.la_ii_m, sg.ha_ii_m, sg.ha_iii_m, sg.la_iv_m, l_s, step.rise_m,
                              step.stance_lf_end_m)
        else:
            ev = self.events(speed, stride_m)
        cond, bz = g.condition, g.condition1_bz_m
        C = np.empty((3, 2, 2))
        B = np.empty((3, 2))
        start = mode == GaitMode.START
        theta = float(ev.theta_iii)
        if stride_m is not None:  # a commanded stride (seed 2's step-to-step control): E20
            theta = self._liftoff_theta(theta, speed, -float(rear_foot_rel[0]), sg.la_iv_m)
        lean = g.start_liftoff_lean_rad if start else g.liftoff_lean_fraction * theta
        p_lift = liftoff_pose(np.asarray(pendulum_rel, dtype=float), lean)
        _, leg = stance_leg_from_pendulum(self.robot, p_lift)
        hip_lift = p_lift * (leg / np.hypot(*p_lift))
        a_lift = swing_mass_from_foot(self.robot, hip_lift, np.asarray(rear_foot_rel, dtype=float))
        C[0], B[0] = solve_constraint(p_lift, ev.pp_ii, a_lift, ev.pa_ii, cond, bz)
        C[1], B[1] = solve_constraint(ev.pp_ii, ev.pp_iii, ev.pa_ii, ev.pa_iii, cond, bz)
        C[2], B[2] = solve_constraint(ev.pp_iii, ev.pp_iv, ev.pa_iii, ev.pa_iv, cond, bz)
        e_target = float(midstance_target_energy(C[0], B[0], l_s, speed, self.robot,
                                                 g.energy_offset_j + learned_offset_j, step.stance_lf_end_m))
        e_target -= stance_leg_work_j(self.robot, step.stance_lf_start_m, step.stance_lf_end_m)
        return StepPlan(float(speed), e_target, l_s, float(ev.theta_iii), C, B, GaitMode(mode), lean,
                        sg.la_iv_m, step.rise_m, step.stance_lf_start_m, step.stance_lf_end_m)
