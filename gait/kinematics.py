"""Planar kinematics of the boom-constrained biped: joints <-> the two-mass model of seed 1.

Conventions
-----------
* Sagittal x-z plane, x forward, z up, SI units (m, rad, m/s, rad/s).
* Every angle is counter-clockwise in the x-z plot (x to the right, z up), i.e. a rotation about -y.
* A leg direction (hip -> foot) at absolute angle ``phi`` is ``u(phi) = (sin phi, -cos phi)``: ``phi = 0`` is
  straight down, ``phi > 0`` puts the foot forward. Its derivative is
  ``n(phi) = du/dphi = (cos phi, sin phi)``.
* Joints (the public names): ``boom_x``, ``boom_z`` (hip point in the world, m); ``boom_pitch`` (torso pitch,
  rad, 0 when the boom holds it, positive = nose up); per leg ``left_hip`` / ``right_hip`` (hip angle relative
  to the torso, rad; absolute leg angle ``phi = boom_pitch + hip``), ``left_leg`` / ``right_leg`` (prismatic
  actuator = forced displacement ``l_f`` of the spring base, m) and ``left_spring`` / ``right_spring``
  (passive spring compression, m, positive = compressed). Leg length hip -> foot: ``l = l0_m + leg - spring``.

Mass model
----------
* Each leg has mass ``m_a`` with its CoM on the leg line at ``r(l) = leg_com_at_l0_m + leg_com_length_ratio *
  (l - l0_m)`` from the hip. The torso, ``m_t = m_p - m_a``, has its CoM at the hip point.
* Pendulum mass ``m_p`` (torso + stance leg) at ``p_p``; swing mass ``m_a`` (swing-leg CoM) at ``p_a``. Both,
  and ``swing_foot_rel``, are RELATIVE TO THE STANCE FOOT. ``p_p`` lies on the stance leg:
  ``p_p = -lam(l) u(phi_stance)`` with ``lam(l) = (m_t l + m_a (l - r(l))) / m_p`` (linear in ``l``).
* ``robot.swing_mass_at_foot`` (seed-1 Table IV / App. A two-mass simulation): the swing mass sits at the
  foot, ``r(l) = l``, and the pendulum mass sits at the top of the stance spring, ``lam(l) = l`` (``p_p`` =
  the hip). That is the model of App. A, whose spring length is ``|p_p|``; applying ``r = l`` to the stance
  leg too would put ``p_p`` at ``(m_t / m_p) l``, which is not seed 1's model.

All functions accept scalars or numpy arrays with any broadcastable leading shape; planar vectors have a last
axis of size 2. The module imports only numpy, the standard library and :mod:`gait.params`.

Scalar path
-----------
The per-sample code (gait.estimator, gait.controller, gait.swing) runs at 0.5-1 kHz on one sample, where
numpy's per-call overhead is most of the cost. ``forward_scalar``, ``forward_velocity_scalar``,
``leg_com_distance_scalar``, ``pendulum_distance_scalar``, ``stance_leg_from_pendulum_scalar`` (and its
length alone, ``stance_leg_length_scalar``), ``swing_leg_ik_scalar`` and ``swing_leg_ik_velocity_scalar``
are the same equations on plain floats, planar vectors as ``(x, z)`` tuples (gait.planar.Vec2), in the
same order of operations as their vectorised twins: ``+ - * /`` and ``sqrt`` are the same IEEE
operations, ``atan2`` and ``hypot`` are numpy's (gait.planar.arctan2_scalar, hypot_scalar), and ``sin``,
``cos`` are ``math``'s, which agree bit for bit with numpy 2.4.6's float64 ones where we checked (x86-64
with AVX-512, glibc); a numpy build that dispatches them to other SIMD code may differ in the last bit.
tests/test_scalar_kinematics.py checks every pair over the joints' ranges to 1e-12. Degenerate input
differs in kind: where numpy returns inf or NaN with a RuntimeWarning (a zero-length vector, an infinite
angle) the scalar path raises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gait.params import RobotParams
from gait.planar import Vec2, arctan2_scalar, cross, hypot_scalar

__all__ = [
    "KinematicsError",
    "PlanarPose",
    "PlanarPoseScalar",
    "SwingIK",
    "forward",
    "forward_scalar",
    "forward_velocity",
    "forward_velocity_scalar",
    "leg_com_distance",
    "leg_com_distance_scalar",
    "leg_direction",
    "leg_length",
    "pendulum_distance",
    "pendulum_distance_scalar",
    "stance_leg_from_pendulum",
    "stance_leg_from_pendulum_scalar",
    "stance_leg_length_scalar",
    "swing_leg_ik",
    "swing_leg_ik_scalar",
    "swing_leg_ik_velocity",
    "swing_leg_ik_velocity_scalar",
]

_LENGTH_TOL_M = 1e-9  # slack on the leg-length range and on the fixed CoM distance (rounding, not physics)


class KinematicsError(ValueError):
    """A requested leg position is out of the leg's reach; the message names the joint."""


# --------------------------------------------------------------------------------------------- 2D helpers
def _vec(x, z) -> np.ndarray:
    """Stack x and z (broadcast together) into (..., 2)."""
    return np.stack(np.broadcast_arrays(np.asarray(x, float), np.asarray(z, float)), axis=-1)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _col(s) -> np.ndarray:
    """A scalar field as a column to scale (..., 2) vectors."""
    return np.asarray(s, float)[..., None]


def _wrap(angle):
    """Wrap to (-pi, pi]."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def leg_direction(phi) -> np.ndarray:
    """Unit vector hip -> foot, ``u(phi) = (sin phi, -cos phi)``."""
    phi = np.asarray(phi, float)
    return _vec(np.sin(phi), -np.cos(phi))


def _leg_normal(phi) -> np.ndarray:
    """``n(phi) = du/dphi = (cos phi, sin phi)``; ``cross(u, n) = 1``."""
    phi = np.asarray(phi, float)
    return _vec(np.cos(phi), np.sin(phi))


# --------------------------------------------------------------------------------------------- leg model
def leg_length(robot: RobotParams, leg, spring):
    """Hip-to-foot length ``l = l0_m + leg - spring`` (``leg`` = actuator l_f, ``spring`` = compression)."""
    return robot.l0_m + np.asarray(leg, float) - np.asarray(spring, float)


def _com_slope(robot: RobotParams) -> float:
    """``dr/dl``: 1 with the mass at the foot, else ``leg_com_length_ratio``."""
    return 1.0 if robot.swing_mass_at_foot else robot.leg_com_length_ratio


def leg_com_distance(robot: RobotParams, length):
    """Hip to leg CoM: ``r(l) = leg_com_at_l0_m + leg_com_length_ratio (l - l0_m)``, or ``l`` at the foot."""
    length = np.asarray(length, float)
    if robot.swing_mass_at_foot:
        return length
    return robot.leg_com_at_l0_m + robot.leg_com_length_ratio * (length - robot.l0_m)


def _lam_coeffs(robot: RobotParams) -> tuple[float, float]:
    """``lam(l) = a l + b``: ``a = 1 - k m_a / m_p``, ``b = -m_a (r0 - k l0) / m_p`` (k = ratio, r0 = r(l0));
    ``(1, 0)`` with the mass at the foot."""
    if robot.swing_mass_at_foot:
        return 1.0, 0.0
    m_a, m_p, k = robot.m_a_kg, robot.m_p_kg, robot.leg_com_length_ratio
    if not m_a < m_p:
        raise KinematicsError(f"torso mass m_p_kg - m_a_kg must be > 0, got {m_p} - {m_a}")
    return 1.0 - k * m_a / m_p, -m_a * (robot.leg_com_at_l0_m - k * robot.l0_m) / m_p


def pendulum_distance(robot: RobotParams, length):
    """Stance foot to pendulum mass: ``lam(l) = (m_t l + m_a (l - r(l))) / m_p`` (``l`` at the foot)."""
    a, b = _lam_coeffs(robot)
    return a * np.asarray(length, float) + b


# --------------------------------------------------------------------------------------------- forward
@dataclass(frozen=True, eq=False)
class PlanarPose:
    """Positions (..., 2): ``hip``, ``stance_foot``, ``swing_foot`` in the world; ``p_p``, ``p_a`` and
    ``swing_foot_rel`` relative to the stance foot."""

    hip: np.ndarray
    stance_foot: np.ndarray
    swing_foot: np.ndarray
    p_p: np.ndarray
    p_a: np.ndarray
    swing_foot_rel: np.ndarray


def forward(robot: RobotParams, boom_x, boom_z, pitch, hip_stance, len_stance, hip_swing, len_swing
            ) -> PlanarPose:
    """Joint state -> :class:`PlanarPose`. ``len_*`` are leg LENGTHS hip -> foot (see :func:`leg_length`).

    ``h = (boom_x, boom_z)``, ``u_s = u(pitch + hip_stance)``, ``u_w = u(pitch + hip_swing)``:
    stance foot ``h + l_s u_s``; swing foot ``h + l_w u_w``; relative to the stance foot the hip is
    ``-l_s u_s``, ``p_p = -lam(l_s) u_s``, ``p_a = -l_s u_s + r(l_w) u_w``, swing foot ``-l_s u_s + l_w u_w``.
    """
    joints = (boom_x, boom_z, pitch, hip_stance, len_stance, hip_swing, len_swing)
    bx, bz, pitch, q_s, l_s, q_w, l_w = np.broadcast_arrays(*(np.asarray(v, float) for v in joints))
    u_s, u_w = leg_direction(pitch + q_s), leg_direction(pitch + q_w)
    hip = _vec(bx, bz)
    hip_rel = -_col(l_s) * u_s
    swing_foot_rel = hip_rel + _col(l_w) * u_w
    return PlanarPose(
        hip=hip,
        stance_foot=hip - hip_rel,
        swing_foot=hip - hip_rel + swing_foot_rel,
        p_p=-_col(pendulum_distance(robot, l_s)) * u_s,
        p_a=hip_rel + _col(leg_com_distance(robot, l_w)) * u_w,
        swing_foot_rel=swing_foot_rel,
    )


def forward_velocity(robot: RobotParams, pitch, hip_stance, len_stance, hip_swing, len_swing,
                     d_boom_x, d_boom_z, d_pitch, d_hip_stance, d_len_stance, d_hip_swing, d_len_swing
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Velocities ``(dp_p, dp_a)`` (..., 2) of the two masses, the stance foot being fixed.

    The hip velocity is the boom's, ``v_h = (d_boom_x, d_boom_z)``; the masses move relative to the hip:
    with ``phi = pitch + hip``, ``dphi = d_pitch + d_hip``, ``d/dt(r u) = r' dl u + r dphi n``:

    * ``dp_p = v_h + (m_a / m_p) (r'(l_s) dl_s u_s + r(l_s) dphi_s n_s)``  (``p_p - h = (l_s - lam) u_s``
      and ``l - lam(l) = m_a r(l) / m_p``; ``dp_p = v_h`` with the mass at the foot),
    * ``dp_a = v_h + r'(l_w) dl_w u_w + r(l_w) dphi_w n_w``.

    With a fixed stance foot ``v_h = -(dl_s u_s + l_s dphi_s n_s)``, and these equal the time derivatives of
    :func:`forward`'s ``p_p`` and ``p_a``; the boom rates are used because they are measured directly
    (the spring-compression rate inside ``dl_s`` is the noisy one).
    """
    pitch, q_s, l_s, q_w, l_w, dbx, dbz, dpitch, dq_s, dl_s, dq_w, dl_w = np.broadcast_arrays(
        *(np.asarray(v, float) for v in (pitch, hip_stance, len_stance, hip_swing, len_swing, d_boom_x,
                                          d_boom_z, d_pitch, d_hip_stance, d_len_stance, d_hip_swing,
                                          d_len_swing)))
    v_h = _vec(dbx, dbz)
    k = _com_slope(robot)

    def d_com(phi, dphi, length, d_length):  # d/dt (r(l) u(phi))
        return (_col(k * d_length) * leg_direction(phi)
                + _col(leg_com_distance(robot, length) * dphi) * _leg_normal(phi))

    if robot.swing_mass_at_foot:
        dp_p = v_h
    else:
        dp_p = v_h + (robot.m_a_kg / robot.m_p_kg) * d_com(pitch + q_s, dpitch + dq_s, l_s, dl_s)
    dp_a = v_h + d_com(pitch + q_w, dpitch + dq_w, l_w, dl_w)
    return dp_p, dp_a


# --------------------------------------------------------------------------------------------- inverse
def stance_leg_from_pendulum(robot: RobotParams, p_p) -> tuple[np.ndarray, np.ndarray]:
    """Pendulum position (relative to the stance foot) -> absolute stance-leg angle and length ``(phi, l)``.

    ``p_p = -lam u(phi) = lam (-sin phi, cos phi)`` so ``phi = atan2(-x_p, z_p)``, ``l = (|p_p| - b) / a``
    (``lam = a l + b``). The length is not range-checked: the caller decides what an over-long leg means.
    """
    p_p = np.asarray(p_p, float)
    a, b = _lam_coeffs(robot)
    return np.arctan2(-p_p[..., 0], p_p[..., 1]), (np.hypot(p_p[..., 0], p_p[..., 1]) - b) / a


@dataclass(frozen=True, eq=False)
class SwingIK:
    """Swing-leg joint solution: ``hip_rad`` (relative to the torso), ``length_m`` (hip -> foot) and
    ``clamped`` (True where the length was clamped into reach)."""

    hip_rad: np.ndarray
    length_m: np.ndarray
    clamped: np.ndarray


def swing_leg_ik(robot: RobotParams, hip_rel, p_a, pitch=0.0, *, clamp: bool = False, side: str = "swing"
                 ) -> SwingIK:
    """Hip angle and leg length that put the swing-leg CoM at ``p_a`` (both relative to the stance foot).

    ``d = p_a - hip_rel = r(l) u(phi)``: ``phi = atan2(d_x, -d_z)``, ``hip = wrap(phi - pitch)``,
    ``l = l0 + (|d| - r(l0)) / leg_com_length_ratio`` (``l = |d|`` with the mass at the foot).
    A length outside ``[leg_min_m, leg_max_m]`` (or, with ``leg_com_length_ratio == 0``, ``|d| != r(l0)``,
    where the length is then undetermined and returned as ``l0_m``) raises :class:`KinematicsError` naming
    the joint ``{side}_leg``; ``clamp=True`` clamps instead and flags ``clamped``.
    """
    d = np.asarray(p_a, float) - np.asarray(hip_rel, float)
    dist = np.hypot(d[..., 0], d[..., 1])
    hip = _wrap(np.arctan2(d[..., 0], -d[..., 1]) - np.asarray(pitch, float))
    lo, hi = robot.leg_min_m, robot.leg_max_m
    k = _com_slope(robot)
    joint = f"{side}_leg"
    if k == 0.0:
        r0 = robot.leg_com_at_l0_m
        bad = np.abs(dist - r0) > _LENGTH_TOL_M
        if np.any(bad) and not clamp:
            raise KinematicsError(
                f"{joint}: the swing-leg CoM must sit at the fixed hip distance leg_com_at_l0_m = {r0:.6g} m "
                f"(leg_com_length_ratio = 0), but the target needs {_span(dist[bad])} m{_count(bad)}")
        length = np.full_like(dist, robot.l0_m)
    else:
        length = robot.l0_m + (dist - leg_com_distance(robot, robot.l0_m)) / k
        bad = (length < lo - _LENGTH_TOL_M) | (length > hi + _LENGTH_TOL_M)
        if np.any(bad) and not clamp:
            raise KinematicsError(
                f"{joint}: required leg length {_span(length[bad])} m (hip to foot) is outside the allowed "
                f"[{lo:.6g}, {hi:.6g}] m (leg_min_m, leg_max_m){_count(bad)}")
        length = np.where(bad, np.clip(length, lo, hi), length)
    hip, length, bad = np.broadcast_arrays(hip, length, bad)
    return SwingIK(hip_rad=hip, length_m=length, clamped=bad)


def _span(values: np.ndarray) -> str:
    lo, hi = float(np.min(values)), float(np.max(values))
    return f"{lo:.6g}" if lo == hi else f"{lo:.6g}..{hi:.6g}"


def _count(bad: np.ndarray) -> str:
    return f" ({int(np.count_nonzero(bad))} of {bad.size} samples)" if bad.size > 1 else ""


def swing_leg_ik_velocity(robot: RobotParams, hip_rel, p_a, d_hip_rel, d_p_a, pitch=0.0, d_pitch=0.0
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Rates ``(d_hip_rad, d_length_mps)`` of the swing joints for CoM velocity ``d_p_a`` (relative to the
    stance foot, like ``p_a``; ``d_hip_rel`` is the hip velocity, i.e. the boom velocity for a fixed foot).

    ``d = p_a - hip_rel = r u``, ``dd = d_p_a - d_hip_rel = r' dl u + r dphi n``:
    ``dphi = cross(d, dd) / |d|^2``, ``d_hip = dphi - d_pitch``, ``dl = dot(d, dd) / (|d| r')``
    (0 when ``leg_com_length_ratio == 0``).
    ``pitch`` is accepted for symmetry with :func:`swing_leg_ik`; the rates do not depend on it.
    """
    del pitch
    d = np.asarray(p_a, float) - np.asarray(hip_rel, float)
    dd = np.asarray(d_p_a, float) - np.asarray(d_hip_rel, float)
    dist2 = _dot(d, d)
    d_hip = -cross(d, dd) / dist2 - np.asarray(d_pitch, float)  # CCW rate = -(y-component cross)
    k = _com_slope(robot)
    d_len = _dot(d, dd) / (np.sqrt(dist2) * k) if k != 0.0 else np.zeros_like(dist2)
    d_hip, d_len = np.broadcast_arrays(d_hip, d_len)
    return d_hip, d_len


# --------------------------------------------------------------------------------------------- scalar path
# One sample on plain floats, for the per-sample code (see the module docstring). Each function is its
# vectorised twin above, operation for operation; tests/test_scalar_kinematics.py holds them together.
class PlanarPoseScalar(NamedTuple):
    """:class:`PlanarPose` of one sample: the same positions as ``(x, z)`` tuples."""

    hip: Vec2
    stance_foot: Vec2
    swing_foot: Vec2
    p_p: Vec2
    p_a: Vec2
    swing_foot_rel: Vec2


def leg_com_distance_scalar(robot: RobotParams, length: float) -> float:
    """:func:`leg_com_distance` of one length: ``r(l) = leg_com_at_l0_m + leg_com_length_ratio (l - l0_m)``,
    or ``l`` at the foot."""
    if robot.swing_mass_at_foot:
        return length
    return robot.leg_com_at_l0_m + robot.leg_com_length_ratio * (length - robot.l0_m)


def pendulum_distance_scalar(robot: RobotParams, length: float) -> float:
    """:func:`pendulum_distance` of one length: ``lam(l) = (m_t l + m_a (l - r(l))) / m_p`` (``l`` at the
    foot)."""
    a, b = _lam_coeffs(robot)
    return a * length + b


def forward_scalar(robot: RobotParams, boom_x: float, boom_z: float, pitch: float, hip_stance: float,
                   len_stance: float, hip_swing: float, len_swing: float) -> PlanarPoseScalar:
    """:func:`forward` of one sample, on floats. ``len_*`` are leg LENGTHS hip -> foot.

    ``h = (boom_x, boom_z)``, ``u_s = u(pitch + hip_stance)``, ``u_w = u(pitch + hip_swing)``:
    stance foot ``h + l_s u_s``; swing foot ``h + l_w u_w``; relative to the stance foot the hip is
    ``-l_s u_s``, ``p_p = -lam(l_s) u_s``, ``p_a = -l_s u_s + r(l_w) u_w``, swing foot ``-l_s u_s + l_w u_w``.
    """
    phi_s, phi_w = pitch + hip_stance, pitch + hip_swing
    us_x, us_z = math.sin(phi_s), -math.cos(phi_s)
    uw_x, uw_z = math.sin(phi_w), -math.cos(phi_w)
    rel_x, rel_z = -len_stance * us_x, -len_stance * us_z  # the hip relative to the stance foot
    swing_x, swing_z = rel_x + len_swing * uw_x, rel_z + len_swing * uw_z
    foot_x, foot_z = boom_x - rel_x, boom_z - rel_z
    lam = pendulum_distance_scalar(robot, len_stance)
    r_w = leg_com_distance_scalar(robot, len_swing)
    return PlanarPoseScalar(
        hip=(boom_x, boom_z),
        stance_foot=(foot_x, foot_z),
        swing_foot=(foot_x + swing_x, foot_z + swing_z),
        p_p=(-lam * us_x, -lam * us_z),
        p_a=(rel_x + r_w * uw_x, rel_z + r_w * uw_z),
        swing_foot_rel=(swing_x, swing_z),
    )


def _d_com_scalar(robot: RobotParams, k: float, phi: float, dphi: float, length: float, d_length: float
                  ) -> Vec2:
    """``d/dt (r(l) u(phi)) = r' dl u + r dphi n`` (``k = r'``), of one sample."""
    axial, normal = k * d_length, leg_com_distance_scalar(robot, length) * dphi
    s, c = math.sin(phi), math.cos(phi)
    return axial * s + normal * c, axial * -c + normal * s


def forward_velocity_scalar(robot: RobotParams, pitch: float, hip_stance: float, len_stance: float,
                            hip_swing: float, len_swing: float, d_boom_x: float, d_boom_z: float,
                            d_pitch: float, d_hip_stance: float, d_len_stance: float, d_hip_swing: float,
                            d_len_swing: float) -> tuple[Vec2, Vec2]:
    """:func:`forward_velocity` of one sample, on floats: ``(dp_p, dp_a)``, the stance foot being fixed.

    ``dp_p = v_h + (m_a / m_p) (r'(l_s) dl_s u_s + r(l_s) dphi_s n_s)`` (``v_h`` with the mass at the foot),
    ``dp_a = v_h + r'(l_w) dl_w u_w + r(l_w) dphi_w n_w``, ``v_h = (d_boom_x, d_boom_z)``.
    """
    k = _com_slope(robot)
    if robot.swing_mass_at_foot:
        dp_p = (d_boom_x, d_boom_z)
    else:
        ratio = robot.m_a_kg / robot.m_p_kg
        cx, cz = _d_com_scalar(robot, k, pitch + hip_stance, d_pitch + d_hip_stance, len_stance, d_len_stance)
        dp_p = (d_boom_x + ratio * cx, d_boom_z + ratio * cz)
    cx, cz = _d_com_scalar(robot, k, pitch + hip_swing, d_pitch + d_hip_swing, len_swing, d_len_swing)
    return dp_p, (d_boom_x + cx, d_boom_z + cz)


def stance_leg_from_pendulum_scalar(robot: RobotParams, p_p: Vec2) -> tuple[float, float]:
    """:func:`stance_leg_from_pendulum` of one sample: ``(phi, l)`` with ``phi = atan2(-x_p, z_p)``,
    ``l = (|p_p| - b) / a`` (``lam = a l + b``); the length is not range-checked."""
    x, z = p_p
    return arctan2_scalar(-x, z), stance_leg_length_scalar(robot, hypot_scalar(x, z))


def stance_leg_length_scalar(robot: RobotParams, distance: float) -> float:
    """The length alone of :func:`stance_leg_from_pendulum_scalar`, from ``distance = |p_p|``:
    ``l = (|p_p| - b) / a``, the inverse of :func:`pendulum_distance_scalar`."""
    a, b = _lam_coeffs(robot)
    return (distance - b) / a


def swing_leg_ik_scalar(robot: RobotParams, hip_rel: Vec2, p_a: Vec2, pitch: float = 0.0, *,
                        clamp: bool = False, side: str = "swing") -> tuple[float, float, bool]:
    """:func:`swing_leg_ik` of one sample: ``(hip_rad, length_m, clamped)``.

    ``d = p_a - hip_rel = r(l) u(phi)``: ``phi = atan2(d_x, -d_z)``, ``hip = wrap(phi - pitch)``,
    ``l = l0 + (|d| - r(l0)) / leg_com_length_ratio`` (``l = |d|`` with the mass at the foot); out of reach
    it raises :class:`KinematicsError` naming ``{side}_leg`` as :func:`swing_leg_ik` does, or clamps.
    """
    dx, dz = p_a[0] - hip_rel[0], p_a[1] - hip_rel[1]
    dist = hypot_scalar(dx, dz)
    angle = arctan2_scalar(dx, -dz) - pitch
    hip = arctan2_scalar(math.sin(angle), math.cos(angle))  # _wrap
    lo, hi = robot.leg_min_m, robot.leg_max_m
    k = _com_slope(robot)
    joint = f"{side}_leg"
    if k == 0.0:
        r0 = robot.leg_com_at_l0_m
        bad = abs(dist - r0) > _LENGTH_TOL_M
        if bad and not clamp:
            raise KinematicsError(
                f"{joint}: the swing-leg CoM must sit at the fixed hip distance leg_com_at_l0_m = {r0:.6g} m "
                f"(leg_com_length_ratio = 0), but the target needs {dist:.6g} m")
        return hip, robot.l0_m, bad
    length = robot.l0_m + (dist - leg_com_distance_scalar(robot, robot.l0_m)) / k
    bad = length < lo - _LENGTH_TOL_M or length > hi + _LENGTH_TOL_M
    if bad:
        if not clamp:
            raise KinematicsError(
                f"{joint}: required leg length {length:.6g} m (hip to foot) is outside the allowed "
                f"[{lo:.6g}, {hi:.6g}] m (leg_min_m, leg_max_m)")
        length = min(max(length, lo), hi)
    return hip, length, bad


def swing_leg_ik_velocity_scalar(robot: RobotParams, hip_rel: Vec2, p_a: Vec2, d_hip_rel: Vec2, d_p_a: Vec2,
                                 pitch: float = 0.0, d_pitch: float = 0.0) -> tuple[float, float]:
    """:func:`swing_leg_ik_velocity` of one sample: ``(d_hip_rad, d_length_mps)``.

    ``d = p_a - hip_rel``, ``dd = d_p_a - d_hip_rel``: ``dphi = cross(d, dd) / |d|^2``,
    ``d_hip = dphi - d_pitch``, ``dl = dot(d, dd) / (|d| r')`` (0 when ``leg_com_length_ratio == 0``).
    """
    del pitch
    dx, dz = p_a[0] - hip_rel[0], p_a[1] - hip_rel[1]
    ddx, ddz = d_p_a[0] - d_hip_rel[0], d_p_a[1] - d_hip_rel[1]
    dist2 = dx * dx + dz * dz
    d_hip = -(dz * ddx - dx * ddz) / dist2 - d_pitch  # CCW rate = -(y-component cross)
    k = _com_slope(robot)
    d_len = (dx * ddx + dz * ddz) / (math.sqrt(dist2) * k) if k != 0.0 else 0.0
    return d_hip, d_len
