"""When the behavioural loop cannot finish: the swivel-arc search and the closest in-limit posture.

Wang (1999) assumes the target is reachable inside the limits from the straight hand path. When
the loop stalls, ``swivel_fallback`` finds, for the target hand pose, the feasible swivel angle
nearest to where the loop got (gaps.md §4); when no in-limit posture holds the hand pose at all
(or the wrist is out of reach), ``closest_in_limits`` returns an in-limit posture near it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from armik.kinematics.body import ArmBody
from armik.kinematics.chain import hand_gaps_from_design
from armik.kinematics.frames import FloatArray
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import (
    AnatomicalAngles,
    ArmPosture,
    anatomical_from_posture,
    distal_angles,
    forward_kinematics,
    posture_from_anatomical,
)
from armik.kinematics.smallmath import array_from_mat
from armik.kinematics.swivel import (
    SwivelCircle,
    closest_feasible,
    feasible_arcs,
    frames_at,
    reach_range,
    swivel_circle,
    violations_at,
)

if TYPE_CHECKING:
    from armik.kinematics.solver import HandTarget


def posture_on_circle(circle: SwivelCircle, H_design: FloatArray, psi: float) -> ArmPosture:
    """The posture with elbow at swivel angle ψ that holds the hand frame ``H_design``."""
    R_h = frames_at(circle, np.array([psi]))[0]
    flexion = circle.elbow_flexion_rad
    return ArmPosture(R_h, flexion, *distal_angles(R_h, flexion, H_design))


def reachable_circle(
    target: HandTarget, body: ArmBody, limits: JointLimits
) -> tuple[SwivelCircle, bool]:
    """The swivel circle of the target, or of its projection onto the reachable shell."""
    near, far = reach_range(body.upper_arm_m, body.forearm_m, limits)
    W = target.position_m
    distance = float(np.linalg.norm(W))
    reachable = near <= distance <= far
    if not reachable:
        direction = W / distance if distance > 1e-9 else np.array([0.0, 1.0, 0.0])
        W = direction * min(max(distance, near), far)
    circle = swivel_circle(W, body.upper_arm_m, body.forearm_m)
    if circle is None:  # only at the exact shell edge with rounding: pull in by a hair
        circle = swivel_circle(W * (1.0 - 1e-9), body.upper_arm_m, body.forearm_m)
    assert circle is not None  # narrowing: the shell projection is reachable by construction
    return circle, reachable


def swivel_fallback(
    target: HandTarget, reached: ArmPosture, body: ArmBody, limits: JointLimits
) -> tuple[ArmPosture, str]:
    """The feasible posture for the target nearest to ``reached``, or the closest in-limit one."""
    circle, reachable = reachable_circle(target, body, limits)
    H_gaps = hand_gaps(target.R_shoulder_hand)
    psi_reached = circle.psi_of(forward_kinematics(reached, body).elbow)
    arcs = feasible_arcs(circle, H_gaps, limits)
    psi = closest_feasible(arcs, psi_reached)
    if psi is not None and reachable:
        return posture_on_circle(circle, target.R_shoulder_hand, psi), "swivel"
    return closest_in_limits(circle, target, limits, psi, psi_reached), "closest_in_limits"


def hand_gaps(R_shoulder_hand: FloatArray) -> FloatArray:
    """The target hand frame in the solver's column order, as an array."""
    return array_from_mat(hand_gaps_from_design(R_shoulder_hand))


def closest_in_limits(
    circle: SwivelCircle,
    target: HandTarget,
    limits: JointLimits,
    psi: float | None,
    psi_reached: float,
) -> ArmPosture:
    """An in-limit posture near the target: the least-violating ψ, clamped into every limit."""
    if psi is None:
        grid = np.linspace(-math.pi, math.pi, 720, endpoint=False)
        excess = np.clip(
            violations_at(circle, hand_gaps(target.R_shoulder_hand), grid, limits), 0, None
        )
        total = excess.sum(axis=1)
        # Prefer the least violation; among equals, the ψ nearest to where the loop got.
        distance = np.abs(np.angle(np.exp(1j * (grid - psi_reached))))
        psi = float(grid[np.lexsort((distance, total))[0]])
    return clamp_into_limits(posture_on_circle(circle, target.R_shoulder_hand, psi), limits)


def clamp_into_limits(posture: ArmPosture, limits: JointLimits) -> ArmPosture:
    """The posture with every anatomical angle pulled inside its limit (a no-op inside).

    Elevation is lowered into the cone, axial rotation, elbow and pronation clamped, and the
    wrist pulled radially onto the ellipse.
    """
    if limits.check(posture).ok:
        return posture
    a = anatomical_from_posture(posture)
    shrink = 1.0 - 1e-9
    elevation = min(a.elevation_rad, limits.shoulder_cone.max_elevation(a.plane_of_elevation_rad))
    low, high = limits.axial_rotation.bounds(a.plane_of_elevation_rad, elevation)
    axial = min(high, max(low, a.axial_rotation_rad))
    adduction, extension = a.wrist_adduction_rad, a.wrist_extension_rad
    w = limits.wrist
    value = w.value(adduction, extension)
    if value > 1.0:
        factor = shrink / math.sqrt(value)
        adduction = w.adduction_centre_rad + (adduction - w.adduction_centre_rad) * factor
        extension = w.extension_centre_rad + (extension - w.extension_centre_rad) * factor
    return posture_from_anatomical(
        AnatomicalAngles(
            a.plane_of_elevation_rad,
            elevation,
            axial,
            limits.elbow_flexion.clamp(a.elbow_flexion_rad),
            limits.forearm_pronation.clamp(a.pronation_rad),
            extension,
            adduction,
        )
    )
