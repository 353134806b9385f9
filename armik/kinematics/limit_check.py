"""The joint-limit test compiled for the solver's inner loop.

``JointLimits.violations_of`` is clear but slow (attribute look-ups, table objects, a tuple of
method calls); the Wang loop evaluates it hundreds of times per solve. ``compile_violations``
returns the same test as a closure over plain local floats (equal answers are tested).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from functools import lru_cache

from armik.kinematics.limits import AxialRotationRange, JointLimits, ShoulderCone

_TWO_PI = 2.0 * math.pi


ViolationFunction = Callable[
    [float, float, float, float, float, float, float], tuple[float, float, float, float, float]
]


@lru_cache(maxsize=32)
def compile_violations(limits: JointLimits) -> ViolationFunction:
    """``limits.violations_of`` as a closure over plain locals, for the solver's inner loop.

    Same answers as ``violations_of`` (tested); table types other than the shipped ones fall back
    to their own methods.
    """
    cone, axial = limits.shoulder_cone, limits.axial_rotation
    if not (isinstance(cone, ShoulderCone) and isinstance(axial, AxialRotationRange)):
        return limits.violations_of
    cone_x, cone_y = cone.plane_rad, cone.max_elevation_rad
    cone_first, cone_last = cone_x[0], cone_x[-1]
    cone_gap = cone_first + _TWO_PI - cone_last
    ax_x, ax_in, ax_ex = axial.elevation_rad, axial.internal_rad, axial.external_rad
    ax_first, ax_last = ax_x[0], ax_x[-1]
    elbow_lo, elbow_hi = limits.elbow_flexion.low_rad, limits.elbow_flexion.high_rad
    pro_lo, pro_hi = limits.forearm_pronation.low_rad, limits.forearm_pronation.high_rad
    w = limits.wrist
    w_c, w_s = math.cos(w.alpha_rad), math.sin(w.alpha_rad)
    w_x0, w_y0 = w.adduction_centre_rad, w.extension_centre_rad
    w_ia, w_ib = 1.0 / w.a_rad, 1.0 / w.b_rad
    w_inside = -min(w.a_rad, w.b_rad)
    search = bisect.bisect_right

    def violations(
        plane: float,
        elevation: float,
        axial_rotation: float,
        elbow: float,
        pronation: float,
        extension: float,
        adduction: float,
    ) -> tuple[float, float, float, float, float]:
        phi = (plane - cone_first) % _TWO_PI + cone_first
        if phi <= cone_last:
            i = search(cone_x, phi) - 1
            if i >= len(cone_x) - 1:
                theta_max = cone_y[-1]
            else:
                t = (phi - cone_x[i]) / (cone_x[i + 1] - cone_x[i])
                theta_max = cone_y[i] + t * (cone_y[i + 1] - cone_y[i])
        else:
            theta_max = cone_y[-1] + (phi - cone_last) / cone_gap * (cone_y[0] - cone_y[-1])
        if elevation <= ax_first:
            internal, external = ax_in[0], ax_ex[0]
        elif elevation >= ax_last:
            internal, external = ax_in[-1], ax_ex[-1]
        else:
            j = search(ax_x, elevation) - 1
            t = (elevation - ax_x[j]) / (ax_x[j + 1] - ax_x[j])
            internal = ax_in[j] + t * (ax_in[j + 1] - ax_in[j])
            external = ax_ex[j] + t * (ax_ex[j + 1] - ax_ex[j])
        dx, dy = adduction - w_x0, extension - w_y0
        p, q = dx * w_c + dy * w_s, dy * w_c - dx * w_s
        radius = math.sqrt(p * p + q * q)
        if radius < 1e-12:
            wrist = w_inside
        else:
            pa, qb = p * w_ia, q * w_ib
            wrist = radius * (1.0 - 1.0 / math.sqrt(pa * pa + qb * qb))
        a1, a2 = axial_rotation - internal, -external - axial_rotation
        e1, e2 = elbow_lo - elbow, elbow - elbow_hi
        r1, r2 = pro_lo - pronation, pronation - pro_hi
        return (
            elevation - theta_max,
            a1 if a1 > a2 else a2,
            e1 if e1 > e2 else e2,
            r1 if r1 > r2 else r2,
            wrist,
        )

    return violations
