"""Scalar 3-D maths on tuples for the solver's hot path.

numpy spends microseconds per call on 3×3 arrays; the Wang loop makes a few hundred such calls
per solve, so the inner loop works on plain floats: vectors are 3-tuples and matrices 9-tuples in
row-major order. Conversions to and from numpy happen only at the solver's edges. Every function
here is ``@jitable`` (``jit``): plain Python, and compilable into the numba loop.
"""

from __future__ import annotations

import math
from typing import TypeAlias

import numpy as np

from armik.kinematics._fast.jit import jitable
from armik.kinematics.arrays import FloatArray

Vec: TypeAlias = tuple[float, float, float]
Mat: TypeAlias = tuple[float, float, float, float, float, float, float, float, float]

IDENTITY: Mat = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def mat_from_array(R: FloatArray) -> Mat:
    """A (3, 3) array as a row-major 9-tuple."""
    r = R.ravel().tolist()
    return (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8])


def array_from_mat(m: Mat) -> FloatArray:
    """A row-major 9-tuple as a (3, 3) array."""
    return np.array(m, dtype=float).reshape(3, 3)


@jitable
def dot(a: Vec, b: Vec) -> float:
    """A · b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@jitable
def cross(a: Vec, b: Vec) -> Vec:
    """A × b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@jitable
def norm(a: Vec) -> float:
    """|a|."""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@jitable
def scale(a: Vec, s: float) -> Vec:
    """S a."""
    return (a[0] * s, a[1] * s, a[2] * s)


@jitable
def add(a: Vec, b: Vec) -> Vec:
    """A + b."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@jitable
def sub(a: Vec, b: Vec) -> Vec:
    """A − b."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@jitable
def column(m: Mat, j: int) -> Vec:
    """Column j of m."""
    return (m[j], m[3 + j], m[6 + j])


@jitable
def matmul(a: Mat, b: Mat) -> Mat:
    """A b."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (
        a0 * b0 + a1 * b3 + a2 * b6,
        a0 * b1 + a1 * b4 + a2 * b7,
        a0 * b2 + a1 * b5 + a2 * b8,
        a3 * b0 + a4 * b3 + a5 * b6,
        a3 * b1 + a4 * b4 + a5 * b7,
        a3 * b2 + a4 * b5 + a5 * b8,
        a6 * b0 + a7 * b3 + a8 * b6,
        a6 * b1 + a7 * b4 + a8 * b7,
        a6 * b2 + a7 * b5 + a8 * b8,
    )


@jitable
def matmul_tn(a: Mat, b: Mat) -> Mat:
    """aᵀ b."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (
        a0 * b0 + a3 * b3 + a6 * b6,
        a0 * b1 + a3 * b4 + a6 * b7,
        a0 * b2 + a3 * b5 + a6 * b8,
        a1 * b0 + a4 * b3 + a7 * b6,
        a1 * b1 + a4 * b4 + a7 * b7,
        a1 * b2 + a4 * b5 + a7 * b8,
        a2 * b0 + a5 * b3 + a8 * b6,
        a2 * b1 + a5 * b4 + a8 * b7,
        a2 * b2 + a5 * b5 + a8 * b8,
    )


@jitable
def matmul_nt(a: Mat, b: Mat) -> Mat:
    """A bᵀ."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (
        a0 * b0 + a1 * b1 + a2 * b2,
        a0 * b3 + a1 * b4 + a2 * b5,
        a0 * b6 + a1 * b7 + a2 * b8,
        a3 * b0 + a4 * b1 + a5 * b2,
        a3 * b3 + a4 * b4 + a5 * b5,
        a3 * b6 + a4 * b7 + a5 * b8,
        a6 * b0 + a7 * b1 + a8 * b2,
        a6 * b3 + a7 * b4 + a8 * b5,
        a6 * b6 + a7 * b7 + a8 * b8,
    )


@jitable
def post_rotate(m: Mat, axis: int, angle: float) -> Mat:
    """``m · R_axis(angle)`` for axis 0 (X), 1 (Y) or 2 (Z): two columns mixed, no full product."""
    c, s = math.cos(angle), math.sin(angle)
    m0, m1, m2, m3, m4, m5, m6, m7, m8 = m
    if axis == 0:  # columns 1, 2
        return (
            m0, c * m1 + s * m2, c * m2 - s * m1,
            m3, c * m4 + s * m5, c * m5 - s * m4,
            m6, c * m7 + s * m8, c * m8 - s * m7,
        )  # fmt: skip
    if axis == 1:  # columns 2, 0
        return (
            c * m0 - s * m2, m1, c * m2 + s * m0,
            c * m3 - s * m5, m4, c * m5 + s * m3,
            c * m6 - s * m8, m7, c * m8 + s * m6,
        )  # fmt: skip
    return (  # columns 0, 1
        c * m0 + s * m1, c * m1 - s * m0, m2,
        c * m3 + s * m4, c * m4 - s * m3, m5,
        c * m6 + s * m7, c * m7 - s * m6, m8,
    )  # fmt: skip


@jitable
def matvec(m: Mat, v: Vec) -> Vec:
    """M v."""
    return (
        m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
        m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
        m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
    )


@jitable
def rotation_about(axis: Vec, angle: float) -> Mat:
    """Rotation by ``angle`` about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    k = 1.0 - c
    return (
        c + x * x * k,
        x * y * k - z * s,
        x * z * k + y * s,
        y * x * k + z * s,
        c + y * y * k,
        y * z * k - x * s,
        z * x * k - y * s,
        z * y * k + x * s,
        c + z * z * k,
    )


@jitable
def rot_x(angle: float) -> Mat:
    """Rotation about X."""
    c, s = math.cos(angle), math.sin(angle)
    return (1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)


@jitable
def rot_y(angle: float) -> Mat:
    """Rotation about Y."""
    c, s = math.cos(angle), math.sin(angle)
    return (c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)


@jitable
def rot_z(angle: float) -> Mat:
    """Rotation about Z."""
    c, s = math.cos(angle), math.sin(angle)
    return (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)


@jitable
def rotvec(m: Mat) -> tuple[Vec, float]:
    """Unit axis and angle (rad, in [0, π]) of a rotation; robust near 0 and 180°."""
    cos_angle = (m[0] + m[4] + m[8] - 1.0) * 0.5
    cos_angle = -1.0 if cos_angle < -1.0 else (1.0 if cos_angle > 1.0 else cos_angle)
    anti = ((m[7] - m[5]) * 0.5, (m[2] - m[6]) * 0.5, (m[3] - m[1]) * 0.5)
    sin_angle = norm(anti)
    angle = math.atan2(sin_angle, cos_angle)
    if angle < math.pi - 1e-3 and sin_angle > 1e-15:
        return scale(anti, 1.0 / sin_angle), angle
    if sin_angle <= 1e-15 and cos_angle > 0.0:
        return (1.0, 0.0, 0.0), 0.0
    # Near 180° the antisymmetric part vanishes; the symmetric part is exact at any angle:
    # (R + Rᵀ)/2 − cos·I = (1 − cos) n nᵀ, so its dominant column is n up to sign.
    diag = (m[0], m[4], m[8])
    j = 0 if diag[0] >= diag[1] and diag[0] >= diag[2] else (1 if diag[1] >= diag[2] else 2)
    col = (
        (m[j] + m[3 * j]) * 0.5 - cos_angle * (j == 0),
        (m[3 + j] + m[3 * j + 1]) * 0.5 - cos_angle * (j == 1),
        (m[6 + j] + m[3 * j + 2]) * 0.5 - cos_angle * (j == 2),
    )
    axis = scale(col, 1.0 / norm(col))
    if dot(axis, anti) < 0.0:
        axis = scale(axis, -1.0)
    return axis, angle


@jitable
def minimal_rotation(a: Vec, b: Vec) -> Mat:
    """The smallest rotation taking direction a onto direction b (both nonzero)."""
    axis = cross(a, b)
    s = norm(axis)
    c = dot(a, b)
    if s < 1e-15 * max(1.0, abs(c)):
        if c >= 0.0:
            return IDENTITY
        helper: Vec = (1.0, 0.0, 0.0) if abs(a[0]) < 0.9 * norm(a) else (0.0, 1.0, 0.0)
        perp = cross(a, helper)
        return rotation_about(scale(perp, 1.0 / norm(perp)), math.pi)
    return rotation_about(scale(axis, 1.0 / s), math.atan2(s, c))


@jitable
def solve3(m: Mat, b: Vec) -> tuple[bool, Vec]:
    """(True, x) with m x = b (Cramer's rule), or (False, 0) when m is (nearly) singular."""
    m0, m1, m2, m3, m4, m5, m6, m7, m8 = m
    c0 = m4 * m8 - m5 * m7
    c1 = m5 * m6 - m3 * m8
    c2 = m3 * m7 - m4 * m6
    det = m0 * c0 + m1 * c1 + m2 * c2
    if abs(det) < 1e-12:
        return False, (0.0, 0.0, 0.0)
    inv = 1.0 / det
    b0, b1, b2 = b
    return True, (
        (b0 * c0 + b1 * (m2 * m7 - m1 * m8) + b2 * (m1 * m5 - m2 * m4)) * inv,
        (b0 * c1 + b1 * (m0 * m8 - m2 * m6) + b2 * (m2 * m3 - m0 * m5)) * inv,
        (b0 * c2 + b1 * (m1 * m6 - m0 * m7) + b2 * (m0 * m4 - m1 * m3)) * inv,
    )


@jitable
def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to [−π, π), radians (the joint limits' own ``limits.wrap`` is (−π, π])."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
