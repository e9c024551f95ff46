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
speed. The loop is vectorised across walkers (numpy), so a 21-target sweep costs about what one
walker does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .energy import conserved_energy, mechanical_energy, spring_energy
from .kick import KickGains, KickLaw
from .params import GaitParams, NumericalSimParams, RobotParams
from .phase import Event, Phase, advance
from .planar import cross, lean_angle, perp, solve2
from .planner import StepPlanner, liftoff_pose
from .trajectory import METHODS, PROPOSED_METHODS, ConstrainedSwing, CurveSwing

_DS, _SS_I = int(Phase.DS), int(Phase.SS_I)
_EYE = np.eye(2)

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
    """Vectorised two-mass walker. Deterministic: no randomness, the same inputs give the same output."""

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
        self._l0 = np.full(n, robot.l0_m)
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
        self._trace: dict[str, list[np.ndarray]] = {}
        self.e_target = np.zeros(n)

    # -- physics -----------------------------------------------------------------------------------
    def _leg_force(self, rel: np.ndarray, vel: np.ndarray, natural: np.ndarray,
                   natural_rate: np.ndarray | float = 0.0) -> np.ndarray:
        """Spring (A3) + damper (A4) of a leg from its foot to the pendulum, zero when not compressed.

        The damper sits in parallel with the spring, so it acts on the spring's deflection rate,
        ``d(l0 + l_f - |p|)/dt``; with ``l_f`` still (every leg but a kicking one) that is (A4) as printed.
        (A4) read literally would also damp the kick's own extension (docs/errata.md E12).
        """
        r = self.robot
        dist = np.sqrt(rel[:, 0] ** 2 + rel[:, 1] ** 2)
        compressed = dist < natural
        radial_speed = (rel[:, 0] * vel[:, 0] + rel[:, 1] * vel[:, 1]) / dist
        deflection_rate = natural_rate - radial_speed
        mag = np.where(compressed, r.k0_npm * (natural - dist) + r.c0_nspm * deflection_rate, 0.0)
        mag = np.maximum(mag, 0.0)  # a foot pushes, never pulls
        return (mag / dist)[:, None] * rel

    def _swing_effect(self, rel, vel):
        """(p_a, J, h) of every walker, with DS walkers evaluated on their phase-I plan."""
        swing_idx = np.maximum(self.phase - 1, 0)
        return self.traj.evaluate(rel, vel, swing_idx)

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

    def step(self) -> None:
        """Advance every walker by one Euler step."""
        r, dt = self.robot, self.sim.dt_s
        g = np.array([0.0, r.g_mps2])
        ds = (self.phase == _DS) & ~self.fell
        any_ds = bool(ds.any())
        rel = self.pos - self.foot
        f_stance = self._leg_force(rel, self.vel, self._l0)
        p_a, J, h = self._swing_effect(rel, self.vel)

        # single support: (m_p I - m_a K J) ddp = -m_p g + f_s + m_a K (h + g), K = M_tau - I
        d = rel - p_a
        dist2 = rel[:, 0] ** 2 + rel[:, 1] ** 2
        cross_row = np.stack([d[:, 1], -d[:, 0]], axis=-1)  # (d x w) = cross_row . w
        K = perp(rel)[:, :, None] * cross_row[:, None, :] / dist2[:, None, None] - _EYE
        lhs = r.m_p_kg * _EYE - r.m_a_kg * np.einsum("nij,njk->nik", K, J)
        rhs = -r.m_p_kg * g + f_stance + r.m_a_kg * np.einsum("nij,nj->ni", K, h + g)
        acc = solve2(lhs, rhs)

        e_cur = None
        if any_ds or self.record:
            swing_idx = np.maximum(self.phase - 1, 0)
            e_cur = self._energy(rel, self.vel, p_a, J, swing_idx) + spring_energy(rel, r.l0_m, r.k0_npm)
        if any_ds:
            # double support: both legs push, the rear one with the kick (15) on the energy error (14)
            f_rear = self._leg_force(self.pos - self.rear, self.vel, r.l0_m + self.kick.lf, self.kick.rate)
            acc = np.where(ds[:, None], (f_stance + f_rear) / r.m_p_kg - g, acc)
            self.kick.step(self.e_target - e_cur, dt, ds)
        if self.record:
            self._record(rel, p_a, e_cur)

        # semi-implicit Euler
        if self.fell.any():
            acc[self.fell] = 0.0
        self.vel = self.vel + acc * dt
        self.pos = self.pos + self.vel * dt
        self.swing_pos = p_a
        self.t += dt
        self.ds_time = np.where(ds, self.ds_time + dt, 0.0)
        self._events()

    def _events(self) -> None:
        rel = self.pos - self.foot
        theta = lean_angle(rel)
        swing_down = self.swing_pos[:, 1] <= 0.0
        new_phase, event = advance(self.phase, theta, self.events.theta_iii, self.ds_time, swing_down,
                                   liftoff_fraction=self.gait.liftoff_lean_fraction)
        if self.fell.any():
            event[self.fell] = Event.NONE
            new_phase[self.fell] = self.phase[self.fell]
        self.phase = new_phase
        for i in np.flatnonzero(event):
            ev = event[i]
            if ev == Event.LIFT_OFF:
                self.traj.lift_off(np.array([i]), rel[i:i + 1], (self.rear[i] - self.foot[i])[None])
                self.kick.reset(i)
            elif ev == Event.MIDSTANCE:
                self._midstance(i)
            elif ev == Event.TOUCHDOWN:
                self._touchdown(i)
        # falls: too low, or rolling back before midstance (zero input cannot save it)
        low = self.pos[:, 1] < self.sim.fall_height_m
        back = (self.phase == _SS_I) & (cross(rel, self.vel) < 0) & (theta < self.events.theta_iv * -1.2)
        new_fall = (low | back) & ~self.fell
        self.t_fall[new_fall] = self.t
        self.fell |= new_fall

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

    def _record(self, rel, p_a, e_cur) -> None:
        for key, val in (("t", np.full(self.n, self.t)), ("phase", self.phase.copy()), ("energy", e_cur),
                         ("pos", self.pos.copy()), ("rel", rel.copy()), ("swing", p_a + self.foot),
                         ("lf", self.kick.lf.copy()), ("foot", self.foot.copy())):
            self._trace.setdefault(key, []).append(val)

    # -- running -----------------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> list[SimResult]:
        """Simulate ``duration_s`` (default: the sim params'), stop early when every walker fell."""
        duration = self.sim.duration_s if duration_s is None else duration_s
        n_steps = int(round(duration / self.sim.dt_s))
        for _ in range(n_steps):
            self.step()
            if self.fell.all():
                break
        return self.results()

    def results(self) -> list[SimResult]:
        trace = None
        if self.record and self._trace:
            trace = {k: np.stack(v, axis=0) for k, v in self._trace.items()}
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
