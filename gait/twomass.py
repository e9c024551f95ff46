"""Seed 1's numerical simulator (§4.1, App. A): the planar two-mass walker, N walkers at once.

The pendulum mass ``m_p`` at ``p`` rides on spring-damper legs (A2-A4: stiffness ``k0``, damper ``c0``,
natural length ``l0 + l_f``) from the stance foot (and, in double support, the rear foot). In single
support the swing mass ``m_a`` is carried along its trajectory (exact tracking) and acts back on the
pendulum through the reaction force (7a) and moment (7b), the moment turned into a force normal to the
stance leg ("converted to translational force as ground reaction force", §4.1):

    m_p ddp = -m_p g + f_s + f_r + tau_r perp(p) / |p|^2
    f_r     = -m_a (ddp_a + g)                                                        (7a)
    tau_r   = (p - p_a) x (ddp_a + g) m_a                                             (7b)
    ddp_a   = J ddp + h                                   (the trajectory, gait.trajectory)

with ``g = (0, +g)`` (errata E2). ``ddp_a`` depends on ``ddp``, so each sample solves a 2x2 linear system
instead of using a stale acceleration. Together these keep the angular momentum of both masses about
the stance foot changing by gravity alone (Assumption 2; tested).

Integration is semi-implicit Euler (velocity first), dt = 1e-4 s as in the paper. Double support: both
legs push on the pendulum, the rear one with the kick displacement ``l_f`` of (15); the swing mass rests
on the floor. Lift-off, phase switching and touchdown follow :mod:`gait.phase`. At touchdown the swing
mass stops (an inelastic foot impact that, as in the paper's model, exerts no impulse on the pendulum);
at lift-off it takes the trajectory's velocity ``J dp`` -- the idealisation the MuJoCo robot cannot
make (issue 4 handles it there).

All the walkers of one run share the robot, the gait and the trajectory method; they differ in target
speed. The sample loop -- legs, swing mass, the 2x2 solve, the kick, the phase transitions -- is compiled
(:mod:`gait.twomass_kernel`, numba), walker by walker; this class keeps the state and does what happens a
few times a step in numpy: the planning at lift-off and touchdown (the constraint (10), the target energy
(14)) and the step records.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import twomass_kernel as kernel
from .energy import conserved_energy, mechanical_energy, spring_energy
from .kick import KickGains, KickLaw
from .params import GaitParams, NumericalSimParams, RobotParams
from .phase import Event, Phase
from .planar import perp
from .planner import StepPlanner, liftoff_pose
from .trajectory import METHODS, PROPOSED_METHODS, ConstrainedSwing, CurveSwing

#: double support ends by timeout after this long (gait.phase.advance's default, which the sim uses)
DS_TIMEOUT_S = 0.5
_METHOD_CODES = {"condition_1": kernel.CONSTRAINED, "condition_2": kernel.CONSTRAINED,
                 "linear_length": kernel.LINEAR_LENGTH, "cubic_spline": kernel.CUBIC_SPLINE,
                 "bezier": kernel.BEZIER}

__all__ = ["SimResult", "StepRecord", "TwoMassSim", "rigid_ss_acceleration", "simulate_rigid_ss"]


@dataclass
class StepRecord:
    """One walker's step (midstance to midstance is one ``index``)."""

    index: int
    t_midstance: float
    midstance_speed: float
    step_length: float = float("nan")
    period: float = float("nan")


@dataclass
class SimResult:
    """What one walker did. Traces are filled only when the simulator records (``record=True``)."""

    target_speed: float
    method: str
    fell: bool
    t_fall: float | None
    steps: list[StepRecord] = field(default_factory=list)
    trace: dict[str, np.ndarray] | None = None

    def steady_speeds(self, skip: int = 3) -> np.ndarray:
        """Midstance speeds of the steady steps: all but the first ``skip`` (at least the last 3)."""
        v = np.array([s.midstance_speed for s in self.steps])
        if len(v) <= 3:
            return v
        return v[min(skip, len(v) - 3):]


class TwoMassSim:
    """Two-mass walkers, N at once. Deterministic: no randomness, the same inputs give the same output."""

    def __init__(self, robot: RobotParams, gait: GaitParams, sim: NumericalSimParams,
                 targets: Sequence[float], method: str = "condition_2", record: bool = False,
                 energy_offset_j: float | None = None):
        if method not in METHODS:
            raise ValueError(f"unknown trajectory method {method!r}; one of {', '.join(METHODS)}")
        self.robot, self.gait, self.sim = robot, gait, sim
        self.method = method
        self.targets = np.asarray(targets, dtype=float)
        self.n = n = len(self.targets)
        self.record = record
        self.offset = gait.energy_offset_j if energy_offset_j is None else energy_offset_j
        planner = StepPlanner(robot, gait)
        self.l_mid = planner.support_length(self.targets)
        self.events = planner.events(self.targets)
        if method in PROPOSED_METHODS:
            self.traj = ConstrainedSwing(self.events, method, gait.condition1_bz_m)
        else:
            self.traj = CurveSwing(self.events, method, robot.l0_m)
        self.kick = KickLaw(KickGains.from_gait(gait), n)
        self.rows = np.arange(n)
        self._theta_iii = np.array(self.events.theta_iii, dtype=float)
        self._theta_iv = np.array(self.events.theta_iv, dtype=float)
        k = self.kick.gains
        curve = isinstance(self.traj, CurveSwing)
        self._model = kernel.Model(
            m_p=robot.m_p_kg, m_a=robot.m_a_kg, g=robot.g_mps2, k0=robot.k0_npm, c0=robot.c0_nspm,
            l0=robot.l0_m, dt=sim.dt_s, fall_height=sim.fall_height_m,
            liftoff_fraction=gait.liftoff_lean_fraction, ds_timeout=DS_TIMEOUT_S, kp=k.kp, ki=k.ki, kd=k.kd,
            rate_max=k.rate_max_mps, lf_max=k.lf_max_m, lf_min=k.lf_min_m, method=_METHOD_CODES[method],
            ll_min=CurveSwing.LL_MIN_M, ll_max=self.traj.ll_max if curve else CurveSwing.LL_MAX_M,
            k_ratio=CurveSwing.K_RATIO, ll_reach=CurveSwing.LL_REACH_M, record=record)
        self._reset_state()

    # -- state -------------------------------------------------------------------------------------
    def _reset_state(self) -> None:
        n, ev = self.n, self.events
        # Start just past midstance at the target speed (seed 1 §4.1.2: "initial velocity ... set to the
        # corresponding target velocity"); the previous lift-off is taken as the mirror of touchdown.
        self.t = 0.0
        self.pos = ev.pp_ii.copy()
        self.vel = np.stack([self.targets, np.zeros(n)], axis=-1)
        self.foot = np.zeros((n, 2))
        self.rear = np.stack([-ev.pa_iv[:, 0], np.zeros(n)], axis=-1)
        self.phase = np.full(n, int(Phase.SS_II))
        self.ds_time = np.zeros(n)
        p_lift = ev.pp_iv * np.array([-1.0, 1.0])
        self.traj.lift_off(self.rows, p_lift, self.rear - self.foot)
        self.swing_pos = ev.pa_ii.copy()
        self.fell = np.zeros(n, dtype=bool)
        self.t_fall = np.full(n, np.nan)
        self.steps: list[list[StepRecord]] = [[] for _ in range(n)]
        self.last_stride = np.full(n, np.nan)
        self.e_target = np.zeros(n)
        self.event = np.zeros(n, dtype=np.int64)  # gait.phase.Event of each walker's last sample
        self._trace = self._trace_rows(0)
        self._recorded = 0  # trace rows written

    # -- the kernel's view of the state ------------------------------------------------------------
    def _walkers(self) -> kernel.Walkers:
        return kernel.Walkers(self.pos, self.vel, self.foot, self.rear, self.swing_pos, self.phase,
                              self.ds_time, self.fell, self.t_fall, self.e_target, self._theta_iii,
                              self._theta_iv, self.event)

    def _swing(self) -> kernel.Swing:
        """The trajectory's arrays (updated in place by its ``lift_off``), zeros for the other kind's."""
        n, tr = self.n, self.traj
        if isinstance(tr, CurveSwing):
            return kernel.Swing(np.zeros((n, 3, 2, 2)), np.zeros((n, 3, 2)), tr.knots_x, tr.values, tr.lift_p,
                                tr.lift_a)
        return kernel.Swing(tr.C, tr.B, np.zeros((n, 4)), np.zeros((n, 4, 2)), np.zeros((n, 2)),
                            np.zeros((n, 2)))

    def _trace_rows(self, rows: int) -> kernel.Trace:
        """Trace arrays of ``rows`` samples (none unless recording): sample, walker, (x, z)."""
        n, rows = self.n, rows if self.record else 0
        one, two = (rows, n), (rows, n, 2)
        return kernel.Trace(t=np.zeros(one), phase=np.zeros(one, dtype=np.int64), energy=np.zeros(one),
                            pos=np.zeros(two), rel=np.zeros(two), swing=np.zeros(two), lf=np.zeros(one),
                            foot=np.zeros(two))

    # -- energy (planning) ---------------------------------------------------------------------------
    def _energy(self, rel, vel, p_a, J, swing_idx) -> np.ndarray:
        """The energy the kick controls: (12) for the proposed method, mechanical for the comparisons."""
        r = self.robot
        if self.method in PROPOSED_METHODS:
            C, B = self.traj.coefficients(swing_idx)
            return conserved_energy(rel, vel, C, B, r.m_p_kg, r.m_a_kg, r.g_mps2)
        dp_a = np.einsum("nij,nj->ni", J, vel)
        return mechanical_energy(rel, vel, p_a, dp_a, r.m_p_kg, r.m_a_kg, r.g_mps2)

    def target_energy(self) -> np.ndarray:
        """E of (14) at the desired midstance state p = (0, l_mid), dp = (v_target, 0), phase-I plan."""
        r = self.robot
        p_d = np.stack([np.zeros(self.n), self.l_mid], axis=-1)
        v_d = np.stack([self.targets, np.zeros(self.n)], axis=-1)
        zero = np.zeros(self.n, dtype=int)
        p_a, J, _ = self.traj.evaluate(p_d, v_d, zero)
        return (self._energy(p_d, v_d, p_a, J, zero) + spring_energy(p_d, r.l0_m, r.k0_npm) + self.offset)

    # -- samples and events ----------------------------------------------------------------------------
    def step(self) -> None:
        """Advance every walker by one Euler step."""
        self._advance(1)

    def _reserve_trace(self, n_steps: int) -> None:
        """Room in the trace for ``n_steps`` more samples (recording only)."""
        if self.record and len(self._trace.t) < self._recorded + n_steps:
            grown = self._trace_rows(self._recorded + n_steps)
            for old, new in zip(self._trace, grown, strict=True):
                new[:self._recorded] = old[:self._recorded]
            self._trace = grown

    def _advance(self, n_steps: int) -> None:
        """Up to ``n_steps`` samples (at least one), fewer once every walker has fallen: the kernel runs the
        samples, this handles the events it stops at."""
        self._reserve_trace(n_steps)
        while n_steps > 0:
            done, self.t = kernel.simulate(self._model, self._walkers(), kernel.Kick(
                self.kick.lf, self.kick.rate, self.kick.integral, self.kick.prev_err), self._swing(),
                self._trace, self.t, n_steps, self._recorded)
            n_steps -= done
            if self.record:
                self._recorded += done
            self._events()
            if self.fell.all():
                break

    def _events(self) -> None:
        """The planner's part of the last sample's events (the kernel did the transitions and the falls)."""
        rel = self.pos - self.foot
        for i in np.flatnonzero(self.event):
            ev = self.event[i]
            if ev == Event.LIFT_OFF:
                self.traj.lift_off(np.array([i]), rel[i:i + 1], (self.rear[i] - self.foot[i])[None])
                self.kick.reset(i)
            elif ev == Event.MIDSTANCE:
                self._midstance(i)
            elif ev == Event.TOUCHDOWN:
                self._touchdown(i)

    def _midstance(self, i: int) -> None:
        steps = self.steps[i]
        rec = StepRecord(index=len(steps), t_midstance=self.t, midstance_speed=float(self.vel[i, 0]),
                         step_length=float(self.last_stride[i]))
        if steps:
            rec.period = self.t - steps[-1].t_midstance
        steps.append(rec)

    def _touchdown(self, i: int) -> None:
        new_foot = np.array([self.foot[i, 0] + self.swing_pos[i, 0], 0.0])
        self.last_stride[i] = new_foot[0] - self.foot[i, 0]
        self.rear[i] = self.foot[i]
        self.foot[i] = new_foot
        self.kick.reset(i)
        self._plan_double_support(np.array([i]), self.pos - self.foot)

    def _plan_double_support(self, idx: np.ndarray, rel: np.ndarray) -> None:
        """At touchdown: plan phase I for the coming lift-off -- the pose of :mod:`gait.phase` (lean
        -theta_iii) at the touchdown leg length -- and fix the DS target energy (14) with that plan. The
        actual lift-off re-solves phase I from the measured state. (Re-planning at every DS sample from the
        current leg length tracks 0.002 m/s closer at 0.1 m/s and costs 40 % more time.)"""
        p_lift = liftoff_pose(rel[idx], self.events.theta_iii[idx], self.gait.liftoff_lean_fraction)
        self.traj.lift_off(idx, p_lift, self.rear[idx] - self.foot[idx])
        self.e_target[idx] = self.target_energy()[idx]

    # -- running -----------------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> list[SimResult]:
        """Simulate ``duration_s`` (default: the sim params'), stop early when every walker fell."""
        duration = self.sim.duration_s if duration_s is None else duration_s
        n_steps = int(round(duration / self.sim.dt_s))
        if n_steps > 0:
            self._advance(n_steps)
        return self.results()

    def results(self) -> list[SimResult]:
        trace = None
        if self.record and self._recorded:
            trace = {k: v[:self._recorded] for k, v in self._trace._asdict().items()}
        out = []
        for i in range(self.n):
            res = SimResult(float(self.targets[i]), self.method, bool(self.fell[i]),
                            None if np.isnan(self.t_fall[i]) else float(self.t_fall[i]), self.steps[i])
            if trace is not None:
                res.trace = {k: v[:, i] for k, v in trace.items()}
            out.append(res)
        return out


# -- the rigid-leg oracle (Assumption 3 exact) -------------------------------------------------------
def rigid_ss_acceleration(p: np.ndarray, dp: np.ndarray, C: np.ndarray, B: np.ndarray,
                          m_p: float, m_a: float, g: float) -> np.ndarray:
    """Pendulum acceleration with a rigid support leg (|p| constant) and the swing mass on eq (10).

    The leg force is whatever radial force keeps ``p . ddp = -|dp|^2``; the rest is the two-mass model
    above. Solves the 3x3 system for (ddp, leg force).
    """
    gv = np.array([0.0, g])
    d = p - (C @ p + B)
    dist2 = p @ p
    K = np.outer(perp(p), [d[1], -d[0]]) / dist2 - np.eye(2)
    n = p / np.sqrt(dist2)
    A = np.zeros((3, 3))
    A[:2, :2] = m_p * np.eye(2) - m_a * K @ C
    A[:2, 2] = -n
    A[2, :2] = p
    rhs = np.concatenate([-m_p * gv + m_a * K @ gv, [-(dp @ dp)]])
    return np.linalg.solve(A, rhs)[:2]


def simulate_rigid_ss(p0: np.ndarray, dp0: np.ndarray, C: np.ndarray, B: np.ndarray, m_p: float,
                      m_a: float, g: float, dt: float = 1e-4, t_end: float = 0.4) -> tuple[np.ndarray, ...]:
    """RK4 through single support with a rigid leg; returns (t, p, dp) sampled every step."""
    def f(y):
        return np.concatenate([y[2:], rigid_ss_acceleration(y[:2], y[2:], C, B, m_p, m_a, g)])

    y = np.concatenate([p0, dp0]).astype(float)
    n = int(round(t_end / dt))
    out = np.empty((n + 1, 4))
    out[0] = y
    for k in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = y
    t = np.arange(n + 1) * dt
    return t, out[:, :2], out[:, 2:]
