"""The sample loop of :mod:`gait.twomass`, compiled with numba: seed 1's two-mass walker (§4.1, App. A).

:func:`simulate` advances every walker, sample by sample (semi-implicit Euler), until a sample brings an
event that the planner in :class:`gait.twomass.TwoMassSim` handles (lift-off i, midstance ii, touchdown
iv: it replans in numpy, a few times a step), until every walker has fallen, or for ``n_steps``. Per walker
and sample:

1. the stance leg's spring (A3) and damper (A4);
2. the swing mass on its trajectory, ``p_a = f(p)``, ``ddp_a = J ddp + h`` (gait.trajectory): eq (10) for
   the proposed method, F1a/F1b, the natural cubic spline or the cubic Bézier for the comparisons;
3. single support: the 2x2 system of (7a), (7b) for ``ddp`` (gait.twomass's docstring derives it);
   double support: both legs push, the rear one with the kick ``l_f`` of (15) on the energy error (14),
   the energy being (12a-12c) + (A5) for the proposed method, kinetic + potential + (A5) for the
   comparisons;
4. the Euler update, then the phase transitions of seed 1 Table II (gait.phase) and the falls.

The walkers are independent: each one's samples are the numpy loop's, whatever the others do.

Same numbers as numpy
---------------------
Every formula is the numpy one's, operation for operation and in the same order (``a**2`` is ``a * a`` in
numpy too; numpy's einsum over two or four terms sums them left to right, unfused), and numba compiles
without fast-math, so ``+ - * /`` and ``sqrt`` round as numpy's do: the results are numpy's to the last bit.
Two library functions are not: on a CPU with AVX-512 numpy evaluates ``arctan2`` and ``x**3`` with its
own SIMD code, which differs from the C library's (what numba calls) in the last bit for a few percent of
arguments.

* ``atan2`` gives the lean ``theta`` of the phase transitions and the fall test, only ever compared with a
  threshold: a comparison can only come out otherwise if ``theta`` is within 1e-16 rad of its threshold,
  where it moves ~1e-4 rad per sample. (Midstance, ``theta >= 0``, is exact: both are sign-correct.)
  The thresholds themselves (``theta_iii``, ``theta_iv``) come from numpy. The lean term of (12c) is
  multiplied by ``B_a x g = 0`` for both conditions of the planner.
* ``x**3`` occurs in the natural spline and the Bézier (comparison methods only). Their ``h`` is a
  second difference over ``eps^2 = 1e-10``, which lifts a last-bit difference of ``p_a`` to ~1e-7, and the
  walk amplifies that: over a 10 s sweep the midstance figures differ from numpy's by up to ~1e-2 s and
  ~2e-3 m/s -- as much as numpy's own figures differ between a CPU with AVX-512 and one without.

With numpy's AVX-512 code switched off (``NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL"``) numpy calls the
C library too, and every method's figures are the numpy loop's to the last bit.

``NUMBA_DISABLE_JIT=1`` runs this module as plain Python (slow; for debugging).
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import numba
import numpy as np

from .phase import Event, Phase

__all__ = ["BEZIER", "CONSTRAINED", "CUBIC_SPLINE", "LINEAR_LENGTH", "Kick", "Model", "Swing", "Trace",
           "Walkers", "simulate"]


_cache = True  # False once numba has found no writable cache directory


def _jit(fn):
    """``numba.njit`` with the compiled code cached on disk: NUMBA_CACHE_DIR if set, else the package's
    __pycache__, else the user's cache directory (~/.cache/numba). Where none is writable numba refuses
    ``cache=True``: then warn once and compile in every process."""
    global _cache
    if _cache:
        try:
            return numba.njit(cache=True)(fn)
        except RuntimeError as err:  # "cannot cache function ...: no locator available for file ..."
            _cache = False
            warnings.warn(f"gait.twomass_kernel: {err}; compiling on every run (set NUMBA_CACHE_DIR to a "
                          f"writable directory)", RuntimeWarning, stacklevel=2)
    return numba.njit(fn)


# trajectory methods (gait.trajectory.METHODS)
CONSTRAINED, LINEAR_LENGTH, CUBIC_SPLINE, BEZIER = 0, 1, 2, 3
_DS, _SS_I, _SS_II, _SS_III = int(Phase.DS), int(Phase.SS_I), int(Phase.SS_II), int(Phase.SS_III)
_NONE, _LIFT_OFF, _MIDSTANCE = int(Event.NONE), int(Event.LIFT_OFF), int(Event.MIDSTANCE)
_MOTION_FIX, _TOUCHDOWN = int(Event.MOTION_FIX), int(Event.TOUCHDOWN)
_FD_EPS = 1e-5  # CurveSwing.evaluate's central-difference step (m)
_FD_EPS2 = _FD_EPS**2


class Model(NamedTuple):
    """What all walkers of a run share: the robot (Table IV), the gait, the trajectory method."""

    m_p: float
    m_a: float
    g: float
    k0: float
    c0: float
    l0: float
    dt: float
    fall_height: float
    liftoff_fraction: float
    ds_timeout: float
    kp: float  # the kick law (15): gait.kick.KickGains
    ki: float
    kd: float
    rate_max: float
    lf_max: float
    lf_min: float
    method: int  # CONSTRAINED, LINEAR_LENGTH, CUBIC_SPLINE or BEZIER
    ll_min: float  # App. F (gait.trajectory.CurveSwing): l_a^min, l_a^max, K_ratio, x_a^d - x_p^s
    ll_max: float
    k_ratio: float
    ll_reach: float
    record: bool


class Walkers(NamedTuple):
    """Per walker (first axis): the state, updated in place, and the event of the last sample."""

    pos: np.ndarray  # (n, 2) pendulum mass, world
    vel: np.ndarray  # (n, 2)
    foot: np.ndarray  # (n, 2) stance foot
    rear: np.ndarray  # (n, 2) rear (kicking) foot in double support
    swing_pos: np.ndarray  # (n, 2) swing mass relative to the stance foot, last sample
    phase: np.ndarray  # (n,) int, gait.phase.Phase
    ds_time: np.ndarray  # (n,) time in double support
    fell: np.ndarray  # (n,) bool
    t_fall: np.ndarray  # (n,) NaN until the walker falls
    e_target: np.ndarray  # (n,) the kick's target energy (14)
    theta_iii: np.ndarray  # (n,) lean at event iii (13c)
    theta_iv: np.ndarray  # (n,) lean at event iv
    event: np.ndarray  # (n,) int, gait.phase.Event of the last sample


class Kick(NamedTuple):
    """The state of gait.kick.KickLaw, its arrays, updated in place."""

    lf: np.ndarray
    rate: np.ndarray
    integral: np.ndarray
    prev_err: np.ndarray


class Swing(NamedTuple):
    """The trajectories' arrays: gait.trajectory.ConstrainedSwing's (C, B) or CurveSwing's."""

    C: np.ndarray  # (n, 3, 2, 2) C_a of phases I-III (10)
    B: np.ndarray  # (n, 3, 2) B_a
    knots_x: np.ndarray  # (n, 4)
    values: np.ndarray  # (n, 4, 2) knot values (spline) or control points (Bézier)
    lift_p: np.ndarray  # (n, 2) pendulum at lift-off (F1a)
    lift_a: np.ndarray  # (n, 2) swing mass at lift-off


class Trace(NamedTuple):
    """``record=True``: one row per sample (first axis), then the walkers; empty rows otherwise."""

    t: np.ndarray
    phase: np.ndarray
    energy: np.ndarray
    pos: np.ndarray
    rel: np.ndarray
    swing: np.ndarray
    lf: np.ndarray
    foot: np.ndarray


# -- the legs ------------------------------------------------------------------------------------------
@_jit
def leg_force(rx, rz, vx, vz, natural, natural_rate, k0, c0):
    """Spring (A3) + damper (A4) of a leg from its foot to the pendulum (``rel = (rx, rz)``, pendulum
    velocity ``(vx, vz)``), zero when not compressed; a foot pushes, never pulls.

    The damper sits in parallel with the spring, so it acts on the spring's deflection rate,
    ``d(natural - |p|)/dt``; with ``l_f`` still (every leg but a kicking one) that is (A4) as printed.
    (A4) read literally would also damp the kick's own extension (docs/errata.md E12).
    """
    dist = math.sqrt(rx * rx + rz * rz)
    mag = 0.0
    if dist < natural:
        radial_speed = (rx * vx + rz * vz) / dist
        mag = k0 * (natural - dist) + c0 * (natural_rate - radial_speed)
    if mag < 0.0:
        mag = 0.0
    return mag / dist * rx, mag / dist * rz


@_jit
def spring_energy(px, pz, natural, k0):
    """(A5): ``1/2 k0 (l - |p|)^2`` while the leg is compressed, else 0."""
    compression = natural - math.sqrt(px * px + pz * pz)
    if compression < 0.0:
        compression = 0.0
    return 0.5 * k0 * (compression * compression)


# -- the swing mass (gait.trajectory) -------------------------------------------------------------------
@_jit
def constrained_swing(C, B, i, k, px, pz):
    """(p_a, J, h) of eq (10) in swing phase ``k``: ``p_a = C_a p + B_a``, ``J = C_a``, ``h = 0``.
    Returns ``(ax, az, J00, J01, J10, J11, hx, hz)``."""
    c00, c01, c10, c11 = C[i, k, 0, 0], C[i, k, 0, 1], C[i, k, 1, 0], C[i, k, 1, 1]
    return c00 * px + c01 * pz + B[i, k, 0], c10 * px + c11 * pz + B[i, k, 1], c00, c01, c10, c11, 0.0, 0.0


@_jit
def linear_length(model, sw, i, px, pz):
    """(F1a), (F1b): the foot's x runs (1 + K) times as fast as the pendulum's; the swing-leg length
    shortens to l_min as the foot passes under the hip, then lengthens to l_max 0.25 m ahead of it; the
    length is the hip's height over the foot (errata E10). CurveSwing._linear_length of one walker."""
    xa = (1.0 + model.k_ratio) * (px - sw.lift_p[i, 0]) + sw.lift_a[i, 0]
    ref = abs(px - sw.lift_a[i, 0]) if xa <= px else model.ll_reach
    ratio = abs(px - xa) / max(ref, 1e-9)
    l_sw = min((model.ll_max - model.ll_min) * ratio + model.ll_min, model.ll_max)
    return xa, max(pz - l_sw, 0.0)


@_jit
def natural_spline(kx, ky, x):
    """The natural cubic spline through 4 knots ``(kx[j], ky[j, :])`` at ``x`` (clamped to the end
    segments): gait.trajectory._natural_spline of one walker."""
    return _spline_coordinate(kx, ky[:, 0], x), _spline_coordinate(kx, ky[:, 1], x)


@_jit
def _spline_coordinate(kx, y, x):
    h0, h1, h2 = kx[1] - kx[0], kx[2] - kx[1], kx[3] - kx[2]
    dy0, dy1, dy2 = (y[1] - y[0]) / h0, (y[2] - y[1]) / h1, (y[3] - y[2]) / h2
    # second derivatives M1, M2 (M0 = M3 = 0): the 2x2 tridiagonal system
    a11, a12, a22 = 2 * (h0 + h1), h1, 2 * (h1 + h2)
    r1, r2 = 6 * (dy1 - dy0), 6 * (dy2 - dy1)
    det = a11 * a22 - a12 * a12
    moments = (0.0, (r1 * a22 - a12 * r2) / det, (a11 * r2 - a12 * r1) / det, 0.0)
    seg = min((1 if x >= kx[1] else 0) + (1 if x >= kx[2] else 0), 2)
    x0, x1 = kx[seg], kx[seg + 1]
    hh = x1 - x0
    a = (x1 - x) / hh
    b = (x - x0) / hh
    cubic = ((a**3.0 - a) * moments[seg] + (b**3.0 - b) * moments[seg + 1]) * (hh * hh) / 6.0
    return a * y[seg] + b * y[seg + 1] + cubic


@_jit
def bezier(kx, ctrl, x):
    """The cubic Bézier with control points ``ctrl`` (4, 2), parametrised by the pendulum's x from the first
    knot to the last (CurveSwing.position)."""
    s = (x - kx[0]) / (kx[3] - kx[0])
    t = 1.0 - s
    basis = (t**3.0, 3 * s * (t * t), 3 * (s * s) * t, s**3.0)  # Bernstein (gait.trajectory._bernstein)
    ax = basis[0] * ctrl[0, 0] + basis[1] * ctrl[1, 0] + basis[2] * ctrl[2, 0] + basis[3] * ctrl[3, 0]
    az = basis[0] * ctrl[0, 1] + basis[1] * ctrl[1, 1] + basis[2] * ctrl[2, 1] + basis[3] * ctrl[3, 1]
    return ax, az


@_jit
def curve_position(model, sw, i, px, pz):
    """The comparison trajectory's ``p_a = f(p)`` for walker ``i`` (CurveSwing.position)."""
    if model.method == LINEAR_LENGTH:
        return linear_length(model, sw, i, px, pz)
    if model.method == CUBIC_SPLINE:
        return natural_spline(sw.knots_x[i], sw.values[i], px)
    return bezier(sw.knots_x[i], sw.values[i], px)


@_jit
def curve_swing(model, sw, i, px, pz, vx, vz):
    """(p_a, J, h) of a comparison trajectory by central differences (CurveSwing.evaluate):
    ``J = df/dp``, ``h = dp^T (d2f/dp2) dp`` along the velocity. Returns ``(ax, az, J00, J01, J10, J11,
    hx, hz)``."""
    eps = _FD_EPS
    ax, az = curve_position(model, sw, i, px, pz)
    fx_hi, fz_hi = curve_position(model, sw, i, px + eps, pz + 0.0)
    fx_lo, fz_lo = curve_position(model, sw, i, px - eps, pz - 0.0)
    j00, j10 = (fx_hi - fx_lo) / (2 * eps), (fz_hi - fz_lo) / (2 * eps)
    fx_hi, fz_hi = curve_position(model, sw, i, px + 0.0, pz + eps)
    fx_lo, fz_lo = curve_position(model, sw, i, px - 0.0, pz - eps)
    j01, j11 = (fx_hi - fx_lo) / (2 * eps), (fz_hi - fz_lo) / (2 * eps)
    speed = math.sqrt(vx * vx + vz * vz)
    ux, uz = vx / max(speed, 1e-12), vz / max(speed, 1e-12)
    fx_hi, fz_hi = curve_position(model, sw, i, px + eps * ux, pz + eps * uz)
    fx_lo, fz_lo = curve_position(model, sw, i, px - eps * ux, pz - eps * uz)
    hx = (fx_hi - 2 * ax + fx_lo) / _FD_EPS2 * (speed * speed)
    hz = (fz_hi - 2 * az + fz_lo) / _FD_EPS2 * (speed * speed)
    return ax, az, j00, j01, j10, j11, hx, hz


# -- the energy the kick controls ------------------------------------------------------------------------
@_jit
def conserved_energy(px, pz, dx, dz, c00, c01, c10, c11, b0, b1, m_p, m_a, g):
    """Seed-1 energy (12a-12c) without the spring term (A5), gait.energy.conserved_energy:
    ``1/2 (m_p + m_a |C|) |dp|^2 + m_p g z + m_a g (-C01 x + C00 z) + m_a (B x g) theta``, ``g = (0, g)``."""
    det_c = c00 * c11 - c01 * c10
    kinetic = 0.5 * (m_p + m_a * det_c) * (dx * dx + dz * dz)
    adj_g_dot_p = g * (-c01 * px + c00 * pz)  # (|C| C^-1 g) . p
    potential = m_p * g * pz + m_a * adj_g_dot_p
    b_cross_g = b1 * 0.0 - b0 * g  # cross(B, (0, g)): 0 for both of the planner's conditions
    lean = math.atan2(px, pz) if b_cross_g != 0.0 else 0.0
    return kinetic + potential + m_a * b_cross_g * lean


@_jit
def mechanical_energy(px, pz, dx, dz, ax, az, dax, daz, m_p, m_a, g):
    """Kinetic + potential energy of both masses (seed 1 §4.1's for the comparison methods),
    gait.energy.mechanical_energy."""
    kinetic = 0.5 * m_p * (dx * dx + dz * dz) + 0.5 * m_a * (dax * dax + daz * daz)
    return kinetic + g * (m_p * pz + m_a * az)


# -- the kick law (15) -------------------------------------------------------------------------------------
@_jit
def _clip(x, lo, hi):
    """``np.clip`` of one float (NaN stays NaN)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@_jit
def kick_step(model, kick, i, e_err, dt):
    """(15) for walker ``i`` in double support: ``dl_f/dt = kp E_err + ki int E_err dt + kd dE_err/dt``,
    ``|dl_f/dt| <= rate_max``, ``lf_min <= l_f <= lf_max``, integration held while saturated in the
    error's direction (gait.kick.KickLaw.step of one active walker). The walkers not in double support
    are left alone: the numpy loop's KickLaw.step set their applied rate to 0, which nothing reads
    before the reset at their next touchdown."""
    lf = kick.lf[i]
    raw = model.kp * e_err
    if model.kd != 0.0:
        prev = kick.prev_err[i]
        raw = raw + model.kd * (0.0 if math.isnan(prev) else (e_err - prev) / dt)
        kick.prev_err[i] = e_err
    if model.ki != 0.0:
        raw = raw + model.ki * (kick.integral[i] + e_err * dt)
        pushing_up = raw > 0 and (raw > model.rate_max or lf >= model.lf_max)
        pushing_down = raw < 0 and (raw < -model.rate_max or lf <= model.lf_min)
        if not (pushing_up and e_err > 0) and not (pushing_down and e_err < 0):
            kick.integral[i] = kick.integral[i] + e_err * dt
    rate = _clip(raw, -model.rate_max, model.rate_max)
    new_lf = _clip(lf + rate * dt, model.lf_min, model.lf_max)
    kick.rate[i] = (new_lf - lf) / dt  # the rate actually applied
    kick.lf[i] = new_lf


# -- phases (seed 1 Table II) -------------------------------------------------------------------------------
@_jit
def advance_phase(phase, theta, theta_iii, liftoff_lean, ds_time, swing_down, ds_timeout):
    """gait.phase.advance for one walker: (next phase, event)."""
    if phase == _DS:
        if theta >= -liftoff_lean or ds_time >= ds_timeout:
            return _SS_I, _LIFT_OFF
    elif phase == _SS_I:
        if theta >= 0.0:
            return _SS_II, _MIDSTANCE
    elif phase in (_SS_II, _SS_III):
        if swing_down:
            return _DS, _TOUCHDOWN
        if phase == _SS_II and theta >= theta_iii:
            return _SS_III, _MOTION_FIX
    return phase, _NONE


# -- one sample ---------------------------------------------------------------------------------------------
@_jit
def single_support_acceleration(rx, rz, ax, az, j00, j01, j10, j11, hx, hz, fx, fz, m_p, m_a, g):
    """``ddp`` of single support: (m_p I - m_a K J) ddp = -m_p g + f_s + m_a K (h + g), K = M_tau - I,
    from m_p ddp = -m_p g + f_s + f_r + tau_r perp(p) / |p|^2 with (7a), (7b) and ddp_a = J ddp + h.
    (The ``* 1.0``, ``* 0.0`` and ``- 0.0`` are numpy's products with I and g = (0, g), kept so that even
    the signs of zeros are the same.)"""
    dx, dz = rx - ax, rz - az  # p - p_a
    dist2 = rx * rx + rz * rz
    # M_tau = perp(p) (d x .) / |p|^2: perp(p) = (z, -x), (d x w) = (d_z, -d_x) . w
    k00, k01 = rz * dz / dist2 - 1.0, rz * -dx / dist2 - 0.0
    k10, k11 = -rx * dz / dist2 - 0.0, -rx * -dx / dist2 - 1.0
    # lhs = m_p I - m_a K J
    l00 = m_p * 1.0 - m_a * (k00 * j00 + k01 * j10)
    l01 = m_p * 0.0 - m_a * (k00 * j01 + k01 * j11)
    l10 = m_p * 0.0 - m_a * (k10 * j00 + k11 * j10)
    l11 = m_p * 1.0 - m_a * (k10 * j01 + k11 * j11)
    # rhs = -m_p g + f_s + m_a K (h + g), g = (0, g)
    wx, wz = hx + 0.0, hz + g
    v0 = -m_p * 0.0 + fx + m_a * (k00 * wx + k01 * wz)
    v1 = -m_p * g + fz + m_a * (k10 * wx + k11 * wz)
    det = l00 * l11 - l01 * l10  # Cramer's rule (gait.planar.solve2)
    return (v0 * l11 - l01 * v1) / det, (l00 * v1 - v0 * l10) / det


@_jit
def simulate(model, w, kick, sw, trace, t, n_steps, row):
    """Advance every walker by up to ``n_steps`` samples of ``model.dt`` from time ``t``; return (samples
    done, time). Stops after the first sample in which a walker lifts off, reaches midstance or touches
    down (``w.event``: the planner's turn), or once every walker has fallen. ``row``: the first trace row
    to write (``model.record``)."""
    n = w.pos.shape[0]
    dt, m_p, m_a, g = model.dt, model.m_p, model.m_a, model.g
    proposed = model.method == CONSTRAINED
    for step in range(n_steps):
        for i in range(n):
            rx, rz = w.pos[i, 0] - w.foot[i, 0], w.pos[i, 1] - w.foot[i, 1]
            vx, vz = w.vel[i, 0], w.vel[i, 1]
            ds = w.phase[i] == _DS and not w.fell[i]
            fx, fz = leg_force(rx, rz, vx, vz, model.l0, 0.0, model.k0, model.c0)
            k = max(w.phase[i] - 1, 0)  # swing phase I-III; DS walkers on their phase-I plan
            if proposed:
                ax, az, j00, j01, j10, j11, hx, hz = constrained_swing(sw.C, sw.B, i, k, rx, rz)
            else:
                ax, az, j00, j01, j10, j11, hx, hz = curve_swing(model, sw, i, rx, rz, vx, vz)
            acc_x, acc_z = single_support_acceleration(rx, rz, ax, az, j00, j01, j10, j11, hx, hz, fx, fz,
                                                       m_p, m_a, g)
            e_cur = 0.0
            if ds or model.record:
                if proposed:
                    e_cur = conserved_energy(rx, rz, vx, vz, sw.C[i, k, 0, 0], sw.C[i, k, 0, 1],
                                             sw.C[i, k, 1, 0], sw.C[i, k, 1, 1], sw.B[i, k, 0], sw.B[i, k, 1],
                                             m_p, m_a, g)
                else:
                    dax, daz = j00 * vx + j01 * vz, j10 * vx + j11 * vz  # dp_a = J dp
                    e_cur = mechanical_energy(rx, rz, vx, vz, ax, az, dax, daz, m_p, m_a, g)
                e_cur = e_cur + spring_energy(rx, rz, model.l0, model.k0)
            if ds:
                # double support: both legs push, the rear one with the kick (15) on the energy error (14)
                gx, gz = leg_force(w.pos[i, 0] - w.rear[i, 0], w.pos[i, 1] - w.rear[i, 1], vx, vz,
                                   model.l0 + kick.lf[i], kick.rate[i], model.k0, model.c0)
                acc_x, acc_z = (fx + gx) / m_p - 0.0, (fz + gz) / m_p - g
                kick_step(model, kick, i, w.e_target[i] - e_cur, dt)
            if model.record:
                r = row + step
                trace.t[r, i], trace.phase[r, i], trace.energy[r, i] = t, w.phase[i], e_cur
                trace.pos[r, i, 0], trace.pos[r, i, 1] = w.pos[i, 0], w.pos[i, 1]
                trace.rel[r, i, 0], trace.rel[r, i, 1] = rx, rz
                trace.swing[r, i, 0], trace.swing[r, i, 1] = ax + w.foot[i, 0], az + w.foot[i, 1]
                trace.lf[r, i] = kick.lf[i]
                trace.foot[r, i, 0], trace.foot[r, i, 1] = w.foot[i, 0], w.foot[i, 1]
            if w.fell[i]:
                acc_x, acc_z = 0.0, 0.0
            # semi-implicit Euler
            w.vel[i, 0], w.vel[i, 1] = vx + acc_x * dt, vz + acc_z * dt
            w.pos[i, 0], w.pos[i, 1] = w.pos[i, 0] + w.vel[i, 0] * dt, w.pos[i, 1] + w.vel[i, 1] * dt
            w.swing_pos[i, 0], w.swing_pos[i, 1] = ax, az
            w.ds_time[i] = w.ds_time[i] + dt if ds else 0.0
        t += dt
        planner_turn = False
        fallen = 0
        for i in range(n):
            # events (Table II) on the new state, then the falls
            rx, rz = w.pos[i, 0] - w.foot[i, 0], w.pos[i, 1] - w.foot[i, 1]
            theta = math.atan2(rx, rz)  # lean from vertical, gait.planar.lean_angle
            w.event[i] = _NONE
            if not w.fell[i]:
                w.phase[i], w.event[i] = advance_phase(w.phase[i], theta, w.theta_iii[i],
                                                       model.liftoff_fraction * w.theta_iii[i], w.ds_time[i],
                                                       w.swing_pos[i, 1] <= 0.0, model.ds_timeout)
                planner_turn |= w.event[i] != _NONE and w.event[i] != _MOTION_FIX
                # too low, or rolling back before midstance (zero input cannot save it)
                low = w.pos[i, 1] < model.fall_height
                back = (w.phase[i] == _SS_I and rz * w.vel[i, 0] - rx * w.vel[i, 1] < 0
                        and theta < w.theta_iv[i] * -1.2)
                if low or back:
                    w.fell[i] = True
                    w.t_fall[i] = t
            fallen += w.fell[i]
        if planner_turn or fallen == n:
            return step + 1, t
    return n_steps, t
