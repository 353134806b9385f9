"""The joint-limit formulas, on plain numbers: the one place each is written.

``kinematics.limits`` holds the limits as data (tables and constants from ``config/body.toml``,
checked on load) and answers through these functions; the compiled Wang loop calls the same
functions on ``LimitTables``, the numbers of a ``JointLimits`` taken out once (``limit_tables``),
or packed into one array for numba (``packed_tables``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from armik.kinematics._fast.jit import jitable

if TYPE_CHECKING:
    from armik.kinematics.limits import JointLimits

_TWO_PI = 2.0 * math.pi

Violations = tuple[float, float, float, float, float]
#: A breakpoint table: floats for Python callers, an array for the compiled loop.
Table = tuple[float, ...] | NDArray[np.float64]
ViolationFunction = Callable[[float, float, float, float, float, float, float], Violations]


class LimitTables(NamedTuple):
    """The numbers of a ``JointLimits``, which the compiled loop can read.

    Breakpoint tables (tuples in Python, array views in the compiled loop) and the constants of
    the range and ellipse tests.
    """

    cone_plane: Table
    cone_max_elevation: Table
    axial_elevation: Table
    axial_internal: Table
    axial_external: Table
    elbow_low: float
    elbow_high: float
    pronation_low: float
    pronation_high: float
    wrist_cos_alpha: float
    wrist_sin_alpha: float
    wrist_adduction_centre: float
    wrist_extension_centre: float
    wrist_inverse_a: float
    wrist_inverse_b: float
    cone_cap_start: float
    axial_top_plane: float
    axial_blend_from: float
    axial_blend_to: float


@lru_cache(maxsize=32)
def limit_tables(limits: JointLimits) -> LimitTables:
    """The numbers of ``limits`` as plain floats (cached per limits object)."""
    cone, axial, wrist = limits.shoulder_cone, limits.axial_rotation, limits.wrist
    return LimitTables(
        tuple(cone.plane_rad),
        tuple(cone.max_elevation_rad),
        tuple(axial.elevation_rad),
        tuple(axial.internal_rad),
        tuple(axial.external_rad),
        limits.elbow_flexion.low_rad,
        limits.elbow_flexion.high_rad,
        limits.forearm_pronation.low_rad,
        limits.forearm_pronation.high_rad,
        math.cos(wrist.alpha_rad),
        math.sin(wrist.alpha_rad),
        wrist.adduction_centre_rad,
        wrist.extension_centre_rad,
        1.0 / wrist.a_rad,
        1.0 / wrist.b_rad,
        cone.cap_start_rad,
        axial.overhead_plane_rad,
        axial.overhead_from_rad,
        axial.overhead_to_rad,
    )


@lru_cache(maxsize=32)
def packed_tables(limits: JointLimits) -> NDArray[np.float64]:
    """``limit_tables`` as one flat read-only array, for the compiled loop.

    The two table lengths, the five tables, then the constants: one array crosses into numba in
    one step, where a tuple of tables is typed value by value. ``unpack_tables`` reads it.
    """
    t = limit_tables(limits)
    packed = np.array(
        [
            len(t.cone_plane),
            len(t.axial_elevation),
            *t.cone_plane,
            *t.cone_max_elevation,
            *t.axial_elevation,
            *t.axial_internal,
            *t.axial_external,
            *t[5:],
        ],
        dtype=np.float64,
    )
    packed.flags.writeable = False
    return packed


@jitable
def unpack_tables(packed: NDArray[np.float64]) -> LimitTables:
    """The ``LimitTables`` of a ``packed_tables`` array (views into it)."""
    n_cone, n_axial = int(packed[0]), int(packed[1])
    i = 2
    cone_plane = packed[i : i + n_cone]
    cone_max = packed[i + n_cone : i + 2 * n_cone]
    i += 2 * n_cone
    axial_elevation = packed[i : i + n_axial]
    axial_internal = packed[i + n_axial : i + 2 * n_axial]
    axial_external = packed[i + 2 * n_axial : i + 3 * n_axial]
    i += 3 * n_axial
    return LimitTables(
        cone_plane, cone_max, axial_elevation, axial_internal, axial_external,
        packed[i], packed[i + 1], packed[i + 2], packed[i + 3], packed[i + 4], packed[i + 5],
        packed[i + 6], packed[i + 7], packed[i + 8], packed[i + 9], packed[i + 10],
        packed[i + 11], packed[i + 12], packed[i + 13],
    )  # fmt: skip


@jitable
def _segment(xs: Table, x: float) -> int:
    """Index i with xs[i] ≤ x < xs[i + 1] for xs[0] ≤ x < xs[-1] (bisection; xs increasing)."""
    low, high = 0, len(xs) - 1
    while high - low > 1:
        middle = (low + high) // 2
        if xs[middle] <= x:
            low = middle
        else:
            high = middle
    return low


@jitable
def wrap(angle: float) -> float:
    """The angle in (−π, π], radians: +180° is the last row of the shoulder cone's plane table.

    ``frames.wrap_angle`` is [−π, π); the two differ only at exactly ±π.
    """
    wrapped = (angle + math.pi) % _TWO_PI - math.pi
    return math.pi if wrapped == -math.pi else wrapped


@jitable
def interpolate(xs: Table, ys: Table, x: float) -> float:
    """Piecewise linear in a breakpoint table, held constant beyond its ends."""
    n = len(xs)
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    i = _segment(xs, x)
    return ys[i] + (x - xs[i]) / (xs[i + 1] - xs[i]) * (ys[i + 1] - ys[i])


# --- one function per limit: the only place each formula is written ------------------------------


@jitable
def range_violation(low: float, high: float, value: float) -> float:
    """``max(low − x, x − high)``: a range's signed violation (negative inside)."""
    below, above = low - value, value - high
    return below if below > above else above


@jitable
def cone_max_elevation(xs: Table, ys: Table, plane: float) -> float:
    """θ_max(φ) of the cone's table, periodic in φ (the last point joins the first)."""
    first, last = xs[0], xs[len(xs) - 1]
    phi = (plane - first) % _TWO_PI + first
    if phi <= last:
        return interpolate(xs, ys, phi)
    gap = first + _TWO_PI - last
    return ys[len(ys) - 1] + (phi - last) / gap * (ys[0] - ys[len(ys) - 1])


@jitable
def cone_violation(xs: Table, ys: Table, cap_start: float, plane: float, elevation: float) -> float:
    """``min(θ − θ_max(φ), (π − cap) − θ)``: the cone, or inside the overhead cap."""
    cone = elevation - cone_max_elevation(xs, ys, plane)
    cap = cap_start - elevation
    return cone if cone < cap else cap


@jitable
def axial_chart_offset(
    top_plane: float, blend_from: float, blend_to: float, plane: float, elevation: float
) -> float:
    """``2 s(θ) wrap(φ − φ_top)``: how far the overhead chart turns τ at (φ, θ), radians."""
    if elevation <= blend_from:
        return 0.0
    share = 1.0
    if elevation < blend_to:
        share = (elevation - blend_from) / (blend_to - blend_from)
    return 2.0 * share * wrap(plane - top_plane)


@jitable
def axial_bounds(
    elevations: Table,
    internal: Table,
    external: Table,
    top_plane: float,
    blend_from: float,
    blend_to: float,
    plane: float,
    elevation: float,
) -> tuple[float, float]:
    """(−ER(θ), IR(θ)) carried into the chart of τ (``AxialRotationRange``), radians."""
    offset = axial_chart_offset(top_plane, blend_from, blend_to, plane, elevation)
    return (
        offset - interpolate(elevations, external, elevation),
        offset + interpolate(elevations, internal, elevation),
    )


@jitable
def axial_violation(low: float, high: float, axial_rotation: float) -> float:
    """Signed distance on the circle from τ to the range [low, high], radians."""
    return abs(wrap(axial_rotation - 0.5 * (low + high))) - 0.5 * (high - low)


@jitable
def wrist_axes(
    cos_alpha: float,
    sin_alpha: float,
    adduction_centre: float,
    extension_centre: float,
    adduction: float,
    extension: float,
) -> tuple[float, float]:
    """(p, q): the wrist angles in the ellipse's own axes, from its centre, radians."""
    dx, dy = adduction - adduction_centre, extension - extension_centre
    return dx * cos_alpha + dy * sin_alpha, dy * cos_alpha - dx * sin_alpha


@jitable
def wrist_violation(
    cos_alpha: float,
    sin_alpha: float,
    adduction_centre: float,
    extension_centre: float,
    inverse_a: float,
    inverse_b: float,
    adduction: float,
    extension: float,
) -> float:
    """Signed distance to the wrist ellipse's boundary along the ray from its centre, radians."""
    p, q = wrist_axes(
        cos_alpha, sin_alpha, adduction_centre, extension_centre, adduction, extension
    )
    radius = math.sqrt(p * p + q * q)
    if radius < 1e-12:
        return -1.0 / (inverse_a if inverse_a > inverse_b else inverse_b)
    pa, qb = p * inverse_a, q * inverse_b
    return radius * (1.0 - 1.0 / math.sqrt(pa * pa + qb * qb))


@jitable
def violations_from_tables(
    t: LimitTables,
    plane: float,
    elevation: float,
    axial_rotation: float,
    elbow: float,
    pronation: float,
    extension: float,
    adduction: float,
) -> Violations:
    """Signed violations (``LIMIT_NAMES`` order, radians, negative inside) of anatomical angles."""
    low, high = axial_bounds(
        t.axial_elevation, t.axial_internal, t.axial_external, t.axial_top_plane,
        t.axial_blend_from, t.axial_blend_to, plane, elevation,
    )  # fmt: skip
    return (
        cone_violation(t.cone_plane, t.cone_max_elevation, t.cone_cap_start, plane, elevation),
        axial_violation(low, high, axial_rotation),
        range_violation(t.elbow_low, t.elbow_high, elbow),
        range_violation(t.pronation_low, t.pronation_high, pronation),
        wrist_violation(
            t.wrist_cos_alpha, t.wrist_sin_alpha, t.wrist_adduction_centre,
            t.wrist_extension_centre, t.wrist_inverse_a, t.wrist_inverse_b, adduction, extension,
        ),
    )  # fmt: skip


@lru_cache(maxsize=32)
def compile_violations(limits: JointLimits) -> ViolationFunction:
    """``limits.violations_of`` on the plain-number tables, for Python callers in hot loops."""
    tables = limit_tables(limits)

    def violations(
        plane: float,
        elevation: float,
        axial_rotation: float,
        elbow: float,
        pronation: float,
        extension: float,
        adduction: float,
    ) -> Violations:
        return violations_from_tables(
            tables, plane, elevation, axial_rotation, elbow, pronation, extension, adduction
        )

    return violations
