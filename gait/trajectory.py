"""Swing-leg trajectories of seed 1: the holonomic constraint (eq 10) and the comparison methods.

Every trajectory maps the pendulum position ``p`` (relative to the stance foot) to the swing-mass
position ``p_a``; along a motion ``p(t)`` it gives

    p_a   = f(p)
    dp_a  = J(p) dp                      J = df/dp
    ddp_a = J(p) ddp + h(p, dp)          h = dp^T (d2f/dp2) dp

which is all the two-mass dynamics need (``ddp_a`` is linear in ``ddp``).

**Proposed (eq 10):** ``p_a = C_a p + B_a`` per swing phase, so ``J = C_a`` and ``h = 0``. The five or six
unknowns of ``(C_a, B_a)`` per phase are fixed by the phase's start and end events (13a-13c): four
equations.

* Condition 2 (``B_a = 0``): ``C_a [p_s p_e] = [a_s a_e]`` -- unique.
* Condition 1 (``B_a = (0, b_z)``): five unknowns. Our fifth equation is the one the paper's own words
  suggest ("an ellipse centred at an arbitrary position along the z-axis"): ``b_z``, the height of the
  ellipse centre, is a design parameter (``GaitParams.condition1_bz_m``, default 0.03 m), and then
  ``C_a [p_s p_e] = [a_s - B_a, a_e - B_a]``. The non-integrable remainder of (E1) grows with ``b_z``
  (tested): 0.03 m keeps the drift at the Condition-2 level, ~2 m breaks conservation.

**Comparisons (§4.1, App. F):** linear length interpolation (F1a/F1b), a natural cubic spline and a
cubic Bézier through the same four events, all parametrised by the pendulum's x (the paper gives no
parametrisation; x is what App. F uses). ``J`` and ``h`` come from central differences of ``f`` --
these are reference trajectories, not the controller.

Event positions (13a-13c) with the corrected β -- see docs/errata.md:

    p_p^ii  = (0, l_s)                     p_a^ii  = (l_a^ii, h_a^ii)
    p_p^iv  = l_s (cos α, sin α)           p_a^iv  = (l_a^iv, 0),  α = acos(l_a^iv / (2 l_s))
    p_p^iii = R(β) p_p^iv                  p_a^iii = R(β) p_a^iv,  β = asin(h_a^iii / l_a^iv)

(the print has ``asin(l_a^iv / h_a^iii)``, an argument of ~25: no angle). The events put the swing
*mass* on the floor at touchdown, which is right for seed 1's numerical model (swing mass at the foot,
Table IV).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .planar import det2, inv2, lean_angle, rotation

__all__ = [
    "COMPARISON_METHODS",
    "METHODS",
    "PHASE_NAMES",
    "ConstrainedSwing",
    "CurveSwing",
    "SwingEvents",
    "seed1_events",
    "solve_constraint",
]

PHASE_NAMES = ("I", "II", "III")
PROPOSED_METHODS = ("condition_1", "condition_2")
COMPARISON_METHODS = ("linear_length", "cubic_spline", "bezier")
METHODS = PROPOSED_METHODS + COMPARISON_METHODS


@dataclass(frozen=True)
class SwingEvents:
    """Pendulum and swing-mass positions at events ii, iii, iv, relative to the stance foot (13a-13c).

    Each field is an array of shape (..., 2), so one object can hold the events of many walkers.
    """

    pp_ii: np.ndarray
    pa_ii: np.ndarray
    pp_iii: np.ndarray
    pa_iii: np.ndarray
    pp_iv: np.ndarray
    pa_iv: np.ndarray

    @property
    def theta_iii(self) -> np.ndarray:
        """Lean angle of the pendulum at event iii: the phase II -> III boundary."""
        return lean_angle(self.pp_iii)

    @property
    def theta_iv(self) -> np.ndarray:
        return lean_angle(self.pp_iv)


def seed1_events(la_ii: float, ha_ii: float, ha_iii: float, la_iv: float,
                 l_s: float | np.ndarray) -> SwingEvents:
    """Events (13a)-(13c) with the corrected β = asin(h_a^iii / l_a^iv); ``l_s`` is the support-leg
    length of Assumption 3 (scalar or one per walker)."""
    l_s = np.asarray(l_s, dtype=float)
    if np.any(la_iv >= 2.0 * l_s):
        raise ValueError(f"stride l_a^iv = {la_iv} m cannot be reached with legs of {l_s} m")
    if not 0.0 < ha_iii < la_iv:
        raise ValueError(f"swing-end clearance h_a^iii = {ha_iii} m must lie in (0, l_a^iv = {la_iv})")
    ones = np.ones_like(l_s)
    alpha = np.arccos(la_iv / (2.0 * l_s))
    beta = np.arcsin(ha_iii / la_iv)
    pp_iv = np.stack([l_s * np.cos(alpha), l_s * np.sin(alpha)], axis=-1)
    pa_iv = np.stack([la_iv * ones, 0.0 * ones], axis=-1)
    rot = rotation(beta)
    return SwingEvents(
        pp_ii=np.stack([0.0 * ones, l_s], axis=-1),
        pa_ii=np.stack([la_ii * ones, ha_ii * ones], axis=-1),
        pp_iii=pp_iv @ rot.T,
        pa_iii=pa_iv @ rot.T,
        pp_iv=pp_iv,
        pa_iv=pa_iv,
    )


def solve_constraint(p_s: np.ndarray, p_e: np.ndarray, a_s: np.ndarray, a_e: np.ndarray,
                     condition: str = "condition_2", bz: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(C_a, B_a)`` of eq (10) through the phase's start and end events.

    ``p_*`` are pendulum positions, ``a_*`` swing-mass positions, shapes (..., 2). Returns C (..., 2, 2)
    and B (..., 2). ``bz``: the ellipse-centre height of Condition 1. Raises ValueError when the events do
    not determine the constraint (pendulum start and end collinear with the foot).
    """
    p_s, p_e, a_s, a_e = (np.asarray(v, dtype=float) for v in (p_s, p_e, a_s, a_e))
    P = np.stack([p_s, p_e], axis=-1)  # columns: the two pendulum events
    if np.any(np.abs(det2(P)) < 1e-12):
        raise ValueError("pendulum start and end positions are collinear with the stance foot")
    if condition == "condition_2":
        B = np.zeros(np.shape(a_s))
    elif condition == "condition_1":
        B = np.zeros(np.shape(a_s))
        B[..., 1] = bz
    else:
        raise ValueError(f"unknown constraint condition {condition!r} (condition_1 or condition_2)")
    A = np.stack([a_s - B, a_e - B], axis=-1)
    return A @ inv2(P), B


class ConstrainedSwing:
    """The proposed trajectory for N walkers: ``(C_a, B_a)`` for phases I-III each.

    Phases II and III depend only on the events; phase I is re-solved at every lift-off from the
    measured positions (seed 1 §3.3.1: "p_p^i and p_a^i [are] the current positions").
    """

    analytic = True

    def __init__(self, events: SwingEvents, condition: str = "condition_2", bz: float = 0.0):
        self.events = events
        self.condition = condition
        self.bz = bz
        n_shape = np.shape(events.pp_ii)[:-1]
        self.C = np.zeros(n_shape + (3, 2, 2))
        self.B = np.zeros(n_shape + (3, 2))
        ev = events
        self.C[..., 1, :, :], self.B[..., 1, :] = solve_constraint(ev.pp_ii, ev.pp_iii, ev.pa_ii, ev.pa_iii,
                                                                 condition, bz)
        self.C[..., 2, :, :], self.B[..., 2, :] = solve_constraint(ev.pp_iii, ev.pp_iv, ev.pa_iii, ev.pa_iv,
                                                                 condition, bz)
        self.C[..., 0, :, :] = self.C[..., 1, :, :]
        self.B[..., 0, :] = self.B[..., 1, :]

    def phase_one(self, p_lift: np.ndarray, a_lift: np.ndarray, idx: np.ndarray | slice = slice(None)
                  ) -> tuple[np.ndarray, np.ndarray]:
        """``(C, B)`` of phase I for lift-off at ``p_lift`` with the swing mass at ``a_lift`` (not stored)."""
        ev = self.events
        return solve_constraint(p_lift, ev.pp_ii[idx], a_lift, ev.pa_ii[idx], self.condition, self.bz)

    def lift_off(self, idx: np.ndarray, p_lift: np.ndarray, a_lift: np.ndarray) -> None:
        """Fix phase I for walkers ``idx`` at their lift-off."""
        self.C[idx, 0], self.B[idx, 0] = self.phase_one(p_lift, a_lift, idx)

    def evaluate(self, p: np.ndarray, dp: np.ndarray, phase: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p_a, J, h)`` for every walker in its swing ``phase`` (0, 1, 2)."""
        rows = np.arange(len(phase))
        C = self.C[rows, phase]
        B = self.B[rows, phase]
        return np.einsum("nij,nj->ni", C, p) + B, C, np.zeros_like(p)

    def coefficients(self, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows = np.arange(len(phase))
        return self.C[rows, phase], self.B[rows, phase]


class CurveSwing:
    """The comparison trajectories of seed 1 §4.1 for N walkers, as functions of the pendulum position.

    ``method``: ``linear_length`` (App. F, eqs F1a/F1b), ``cubic_spline`` (natural cubic spline through
    the four events, in the pendulum x) or ``bezier`` (cubic Bézier through the four events: its two
    inner control points are solved so that the curve meets events ii and iii).
    """

    analytic = False

    #: App. F values: l_a^min, l_a^max (swing-leg length, hip to foot), K_ratio, x_a^d - x_p^s.
    LL_MIN_M, LL_MAX_M, K_RATIO, LL_REACH_M = 0.40, 0.50, 1.65, 0.25

    def __init__(self, events: SwingEvents, method: str, l0: float):
        if method not in COMPARISON_METHODS:
            raise ValueError(f"unknown comparison trajectory {method!r}; one of {COMPARISON_METHODS}")
        self.events = events
        self.method = method
        self.ll_max = min(self.LL_MAX_M, l0)
        n = np.shape(events.pp_ii)[0]
        self.knots_x = np.zeros((n, 4))
        self.values = np.zeros((n, 4, 2))  # knot values (spline) or control points (Bézier)
        self.lift_p = np.zeros((n, 2))
        self.lift_a = np.zeros((n, 2))

    def lift_off(self, idx: np.ndarray, p_lift: np.ndarray, a_lift: np.ndarray) -> None:
        ev = self.events
        self.lift_p[idx] = p_lift
        self.lift_a[idx] = a_lift
        kx = np.stack([p_lift[:, 0], ev.pp_ii[idx, 0], ev.pp_iii[idx, 0], ev.pp_iv[idx, 0]], axis=-1)
        ka = np.stack([a_lift, ev.pa_ii[idx], ev.pa_iii[idx], ev.pa_iv[idx]], axis=-2)
        self.knots_x[idx] = kx
        if self.method == "cubic_spline":
            self.values[idx] = ka
        elif self.method == "bezier":
            s = (kx - kx[:, :1]) / (kx[:, 3:] - kx[:, :1])
            basis = _bernstein(s)  # (n, 4 points, 4 control points)
            self.values[idx] = np.linalg.solve(basis, ka)

    def position(self, p: np.ndarray) -> np.ndarray:
        if self.method == "linear_length":
            return self._linear_length(p)
        if self.method == "cubic_spline":
            return _natural_spline(self.knots_x, self.values, p[:, 0])
        kx = self.knots_x
        s = (p[:, 0] - kx[:, 0]) / (kx[:, 3] - kx[:, 0])
        return np.einsum("nk,nkd->nd", _bernstein(s[:, None])[:, 0], self.values)

    def _linear_length(self, p: np.ndarray) -> np.ndarray:
        """(F1a), (F1b): the foot's x runs (1 + K) times as fast as the pendulum's; the swing-leg length
        shortens to l_min as the foot passes under the hip, then lengthens to l_max 0.25 m ahead of it.

        The length is read as the hip's height over the foot (errata E10): read as the hip-to-foot
        distance, a 0.5 m leg under a 0.48 m hip never reaches the floor again. The foot stays on the
        floor while the leg is longer than the hip is high.
        """
        xp, zp = p[:, 0], p[:, 1]
        xa = (1.0 + self.K_RATIO) * (xp - self.lift_p[:, 0]) + self.lift_a[:, 0]
        behind = xa <= xp
        ref = np.where(behind, np.abs(xp - self.lift_a[:, 0]), self.LL_REACH_M)
        ratio = np.abs(xp - xa) / np.maximum(ref, 1e-9)
        l_sw = np.minimum((self.ll_max - self.LL_MIN_M) * ratio + self.LL_MIN_M, self.ll_max)
        return np.stack([xa, np.maximum(zp - l_sw, 0.0)], axis=-1)

    def evaluate(self, p: np.ndarray, dp: np.ndarray, phase: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p_a, J, h)`` by central differences (step 1e-5 m)."""
        eps = 1e-5
        f0 = self.position(p)
        J = np.empty(p.shape + (2,))
        for k in range(2):
            d = np.zeros_like(p)
            d[:, k] = eps
            J[:, :, k] = (self.position(p + d) - self.position(p - d)) / (2 * eps)
        speed = np.linalg.norm(dp, axis=-1, keepdims=True)
        u = dp / np.maximum(speed, 1e-12)
        h = (self.position(p + eps * u) - 2 * f0 + self.position(p - eps * u)) / eps**2 * speed**2
        return f0, J, h


def _bernstein(s: np.ndarray) -> np.ndarray:
    """Cubic Bernstein basis: s (..., m) -> (..., m, 4)."""
    t = 1.0 - s
    return np.stack([t**3, 3 * s * t**2, 3 * s**2 * t, s**3], axis=-1)


def _natural_spline(kx: np.ndarray, ky: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Natural cubic spline through 4 knots per walker, evaluated at x (clamped to the end segments)."""
    h = np.diff(kx, axis=1)  # (n, 3)
    dy = np.diff(ky, axis=1) / h[..., None]  # (n, 3, 2)
    # Second derivatives M1, M2 (M0 = M3 = 0): 2x2 tridiagonal system per walker and coordinate.
    a11 = 2 * (h[:, 0] + h[:, 1])
    a12 = h[:, 1]
    a22 = 2 * (h[:, 1] + h[:, 2])
    r1 = 6 * (dy[:, 1] - dy[:, 0])
    r2 = 6 * (dy[:, 2] - dy[:, 1])
    det = (a11 * a22 - a12 * a12)[:, None]
    m1 = (r1 * a22[:, None] - a12[:, None] * r2) / det
    m2 = (a11[:, None] * r2 - a12[:, None] * r1) / det
    M = np.stack([np.zeros_like(m1), m1, m2, np.zeros_like(m1)], axis=1)  # (n, 4, 2)
    seg = np.clip((x[:, None] >= kx[:, 1:3]).sum(axis=1), 0, 2)
    rows = np.arange(len(x))
    x0, x1 = kx[rows, seg], kx[rows, seg + 1]
    hh = (x1 - x0)[:, None]
    y0, y1 = ky[rows, seg], ky[rows, seg + 1]
    m0, m1_ = M[rows, seg], M[rows, seg + 1]
    a = ((x1 - x)[:, None]) / hh
    b = ((x - x0)[:, None]) / hh
    return a * y0 + b * y1 + ((a**3 - a) * m0 + (b**3 - b) * m1_) * hh**2 / 6.0
