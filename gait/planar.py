"""Planar (sagittal x-z) vector helpers shared by the seed-1 modules.

Convention (seed 1 eq B1): the pendulum angle ``theta`` is the lean from vertical, positive forward,
``theta = atan2(x, z)``; the planar cross product is the y-component of the 3D one,
``cross(a, b) = a_z b_x - a_x b_z``, so that for a point at constant radius ``l``,
``l**2 * dtheta/dt = cross(p, dp/dt)`` holds exactly as (B1) writes it.

Arrays have arbitrary leading batch dimensions; the last axis holds (x, z).
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross", "lean_angle", "perp", "rotation", "det2", "inv2", "solve2"]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Planar cross product ``a_z b_x - a_x b_z`` (y-component of a x b)."""
    a = np.asarray(a)
    b = np.asarray(b)
    return a[..., 1] * b[..., 0] - a[..., 0] * b[..., 1]


def perp(p: np.ndarray) -> np.ndarray:
    """``(z, -x)``: the direction of motion for increasing ``theta``; ``cross(p, perp(p)) = |p|^2``."""
    p = np.asarray(p)
    return np.stack([p[..., 1], -p[..., 0]], axis=-1)


def lean_angle(p: np.ndarray) -> np.ndarray:
    """Lean of ``p`` from vertical, positive forward: ``atan2(x, z)``."""
    p = np.asarray(p)
    return np.arctan2(p[..., 0], p[..., 1])


def rotation(angle: float | np.ndarray) -> np.ndarray:
    """Counter-clockwise rotation in the x-z plot (the matrix of seed 1 eq 13c)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def det2(m: np.ndarray) -> np.ndarray:
    """Determinant of (..., 2, 2) matrices."""
    return m[..., 0, 0] * m[..., 1, 1] - m[..., 0, 1] * m[..., 1, 0]


def inv2(m: np.ndarray) -> np.ndarray:
    """Inverse of (..., 2, 2) matrices (closed form; no LAPACK call per batch element)."""
    d = det2(m)
    out = np.empty(np.shape(m))
    out[..., 0, 0] = m[..., 1, 1] / d
    out[..., 0, 1] = -m[..., 0, 1] / d
    out[..., 1, 0] = -m[..., 1, 0] / d
    out[..., 1, 1] = m[..., 0, 0] / d
    return out


def solve2(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Solve ``m x = v`` for (..., 2, 2) ``m`` and (..., 2) ``v`` by Cramer's rule."""
    d = det2(m)
    x0 = (v[..., 0] * m[..., 1, 1] - m[..., 0, 1] * v[..., 1]) / d
    x1 = (m[..., 0, 0] * v[..., 1] - v[..., 0] * m[..., 1, 0]) / d
    return np.stack([x0, x1], axis=-1)
