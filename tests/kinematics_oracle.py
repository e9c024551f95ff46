"""The vectorised kinematics the per-sample code ran on before (issue 17): the tests' oracle for
gait.kinematics' ``forward``, ``forward_velocity``, ``swing_leg_ik`` and ``swing_leg_ik_velocity``.

The same equations on numpy arrays with any broadcastable leading shape (planar vectors with a last axis
of size 2), ``atan2``, ``hypot``, ``sin`` and ``cos`` numpy's; production code holds one implementation
of each equation (the per-sample one), and tests/test_kinematics.py checks it against these to 1e-12.
:func:`forward_on_floats` and its siblings wrap them in the production functions' signatures, to run a
call site (gait.estimator, gait.swing, gait.controller) on the oracle (:func:`on_the_oracle`).
``leg_direction``, ``leg_com_distance``, ``pendulum_distance`` and ``stance_leg_from_pendulum`` have one
implementation, for floats and arrays, in gait.kinematics; they are used from there.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from unittest import mock

import numpy as np

import gait.kinematics as kin
from gait.kinematics import KinematicsError, leg_com_distance, leg_direction, pendulum_distance
from gait.params import RobotParams
from gait.planar import cross, xz

_LENGTH_TOL_M = kin._LENGTH_TOL_M
_com_slope = kin._com_slope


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


def _leg_normal(phi) -> np.ndarray:
    """``n(phi) = du/dphi = (cos phi, sin phi)``; ``cross(u, n) = 1``."""
    phi = np.asarray(phi, float)
    return _vec(np.cos(phi), np.sin(phi))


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
    """Velocities ``(dp_p, dp_a)`` (..., 2) of the two masses, the stance foot being fixed: the array form of
    :func:`gait.kinematics.forward_velocity`, whose docstring derives it."""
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
    """Rates ``(d_hip_rad, d_length_mps)`` of the swing joints, (...,): the array form of
    :func:`gait.kinematics.swing_leg_ik_velocity`, whose docstring derives it."""
    del pitch
    d = np.asarray(p_a, float) - np.asarray(hip_rel, float)
    dd = np.asarray(d_p_a, float) - np.asarray(d_hip_rel, float)
    dist2 = _dot(d, d)
    d_hip = -cross(d, dd) / dist2 - np.asarray(d_pitch, float)  # CCW rate = -(y-component cross)
    k = _com_slope(robot)
    d_len = _dot(d, dd) / (np.sqrt(dist2) * k) if k != 0.0 else np.zeros_like(dist2)
    d_hip, d_len = np.broadcast_arrays(d_hip, d_len)
    return d_hip, d_len


# ------------------------------------------------------------------------------ in production's signatures
def forward_on_floats(robot: RobotParams, *joints: float) -> kin.PlanarPose:
    """:func:`forward` of one sample as gait.kinematics.forward returns it (``(x, z)`` tuples)."""
    pose = forward(robot, *joints)
    return kin.PlanarPose(*(xz(getattr(pose, name)) for name in kin.PlanarPose._fields))


def forward_velocity_on_floats(robot: RobotParams, *joints: float):
    dp_p, dp_a = forward_velocity(robot, *joints)
    return xz(dp_p), xz(dp_a)


def swing_leg_ik_on_floats(robot: RobotParams, hip_rel, p_a, pitch: float = 0.0, *, clamp: bool = False,
                           side: str = "swing") -> tuple[float, float, bool]:
    ik = swing_leg_ik(robot, np.array(hip_rel), np.array(p_a), pitch, clamp=clamp, side=side)
    return float(ik.hip_rad), float(ik.length_m), bool(ik.clamped)


def swing_leg_ik_velocity_on_floats(robot: RobotParams, hip_rel, p_a, d_hip_rel, d_p_a, pitch: float = 0.0,
                                    d_pitch: float = 0.0) -> tuple[float, float]:
    d_hip, d_len = swing_leg_ik_velocity(robot, np.array(hip_rel), np.array(p_a), np.array(d_hip_rel),
                                         np.array(d_p_a), pitch, d_pitch)
    return float(d_hip), float(d_len)


_ON_FLOATS = {"forward": forward_on_floats, "forward_velocity": forward_velocity_on_floats,
              "swing_leg_ik": swing_leg_ik_on_floats,
              "swing_leg_ik_velocity": swing_leg_ik_velocity_on_floats}


@contextlib.contextmanager
def on_the_oracle() -> Iterator[None]:
    """Within: the per-sample call sites (gait.estimator, gait.swing, gait.controller) call the oracle's
    functions where they call gait.kinematics' ``forward``, ``forward_velocity``, ``swing_leg_ik`` and
    ``swing_leg_ik_velocity``; the code of the call sites is production's."""
    import gait.controller
    import gait.estimator
    import gait.swing

    with contextlib.ExitStack() as stack:
        for module in (gait.estimator, gait.swing, gait.controller):
            for name, oracle in _ON_FLOATS.items():
                if hasattr(module, name):
                    assert getattr(module, name) is getattr(kin, name), (module.__name__, name)
                    stack.enter_context(mock.patch.object(module, name, oracle))
        yield
