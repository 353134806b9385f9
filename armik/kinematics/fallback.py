"""When the behavioural loop cannot finish: the swivel-arc search and the closest in-limit posture.

Wang (1999) assumes the target is reachable inside the limits from the straight hand path. When
the loop stalls, ``swivel_fallback`` finds, for the target hand pose, the feasible swivel angle
nearest to where the loop got (derivations.md §6); when no in-limit posture holds the hand pose at
all (or the wrist is out of reach), ``closest_in_limits`` returns an in-limit posture near it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from armik.kinematics._fast.chain import chain_hand_from_design
from armik.kinematics._fast.frames import array_from_mat
from armik.kinematics._fast.swivel import humerus_at
from armik.kinematics.body import ArmBody
from armik.kinematics.frames import FloatArray, angle_between_rotations, wrap_angle
from armik.kinematics.hand_turn import turned_nearest
from armik.kinematics.limits import LIMIT_NAMES, JointLimits, RangeLimit
from armik.kinematics.posture import (
    AnatomicalAngles,
    ArmPoints,
    ArmPosture,
    anatomical_from_posture,
    distal_angles,
    forward_kinematics,
    posture_from_anatomical,
)
from armik.kinematics.swivel import (
    ARC_TOLERANCE_RAD,
    SwivelArc,
    SwivelCircle,
    arc_holding,
    circle_numbers,
    feasible_arcs,
    nearest_arc,
    reach_range,
    swivel_circle,
    violations_at,
)
from armik.kinematics.target import HandTarget


def posture_on_circle(circle: SwivelCircle, H_design: FloatArray, psi: float) -> ArmPosture:
    """The posture with elbow at swivel angle ψ that holds the hand frame ``H_design``."""
    R_h = array_from_mat(humerus_at(circle_numbers(circle), psi))
    flexion = circle.elbow_flexion_rad
    return ArmPosture(R_h, flexion, *distal_angles(R_h, flexion, H_design))


def onto_reach_shell(
    target: HandTarget, body: ArmBody, limits: JointLimits
) -> tuple[HandTarget, bool]:
    """The target with its wrist moved onto the shell the elbow's limits reach, and whether it was.

    A wrist nearer or farther from the shoulder than the elbow's flexion range allows is moved
    along its direction to the nearest distance the range reaches; a reachable one is returned as
    it is (True).
    """
    near, far = reach_range(body.upper_arm_m, body.forearm_m, limits)
    W = target.position_m
    distance = float(np.linalg.norm(W))
    if near <= distance <= far:
        return target, True
    direction = W / distance if distance > 1e-9 else np.array([0.0, 1.0, 0.0])
    return HandTarget(direction * min(max(distance, near), far), target.R_shoulder_hand), False


def reachable_circle(
    target: HandTarget, body: ArmBody, limits: JointLimits
) -> tuple[SwivelCircle, bool]:
    """The swivel circle of the target, or of its projection onto the reachable shell."""
    on_shell, reachable = onto_reach_shell(target, body, limits)
    W = on_shell.position_m
    circle = swivel_circle(W, body.upper_arm_m, body.forearm_m)
    if circle is None:  # only at the exact shell edge with rounding: pull in by a hair
        circle = swivel_circle(W * (1.0 - 1e-9), body.upper_arm_m, body.forearm_m)
    assert circle is not None  # narrowing: the shell projection is reachable by construction
    return circle, reachable


class Fallback(NamedTuple):
    """A fallback's answer.

    Attributes:
        posture: The posture.
        kind: ``"swivel"`` or ``"closest_in_limits"``.
        discontinuity: The elbow could not stay on the feasible arc it started on (the arc has
            closed, or the start held no feasible swivel of this pose): the answer jumps along the
            circle instead of moving continuously from the start.
    """

    posture: ArmPosture
    kind: str
    discontinuity: bool


#: Beyond this swivel change from the start, a closest-in-limits answer counts as a jump.
DISCONTINUITY_RAD = math.radians(20.0)


def swivel_fallback(
    target: HandTarget,
    reached: ArmPosture,
    body: ArmBody,
    limits: JointLimits,
    start: ArmPosture | None = None,
) -> Fallback:
    """The feasible posture for the target on the arc connected to ``start``, or the closest one.

    Continuity first: if the start's swivel lies on a feasible arc of the target pose (or within
    `ARC_GRID_RAD` of its end), the answer is the point of that arc nearest to where the loop got
    (``reached``), never a point on the far side of the circle, however near. Only when no arc
    holds the start's swivel does the answer take the nearest feasible swivel anywhere, and says
    so (``discontinuity``).
    """
    circle, reachable = reachable_circle(target, body, limits)
    H_chain = chain_hand(target.R_shoulder_hand)
    psi_reached = arm_swivel(circle, reached, body)
    psi_start = psi_reached if start is None else arm_swivel(circle, start, body)
    arcs = feasible_arcs(circle, H_chain, limits)
    if arcs and reachable:
        connected = arc_holding(arcs, psi_start)
        if connected is not None:
            posture = _on_arc(circle, target, limits, connected, connected.clamp(psi_reached))
            return Fallback(posture, "swivel", False)
        nearest = nearest_arc(arcs, psi_start)
        assert nearest is not None  # narrowing: arcs is not empty
        posture = _on_arc(circle, target, limits, nearest, nearest.clamp(psi_start))
        return Fallback(posture, "swivel", True)
    posture = closest_in_limits(circle, target, limits, psi_start, body)
    moved = abs(wrap_angle(arm_swivel(circle, posture, body) - psi_start))
    return Fallback(posture, "closest_in_limits", moved > DISCONTINUITY_RAD)


def _on_arc(
    circle: SwivelCircle, target: HandTarget, limits: JointLimits, arc: SwivelArc, psi: float
) -> ArmPosture:
    """The posture at ``psi`` of ``arc``; at an end that reads as crossed, a hair inside it.

    An arc's end is bisected to where the limits hold, but the posture built there can read a
    limit as crossed by 1e-16 (a straight arm overhead, where the circle has no radius, did:
    ``limits_ok`` false on a fallback promised inside). It is moved into the arc until it holds.
    """
    posture = posture_on_circle(circle, target.R_shoulder_hand, psi)
    if limits.check(posture).ok:
        return posture
    inward = 1.0 if (psi - arc.start_rad) % (2.0 * math.pi) <= 0.5 * arc.width_rad else -1.0
    for margin in (1e-9, 1e-7, 1e-5, ARC_TOLERANCE_RAD):
        step = min(margin, 0.5 * arc.width_rad)
        moved = posture_on_circle(circle, target.R_shoulder_hand, psi + inward * step)
        if limits.check(moved).ok:
            return moved
    return posture


def chain_hand(R_shoulder_hand: FloatArray) -> FloatArray:
    """The target hand frame in the solver's column order, as an array."""
    return array_from_mat(chain_hand_from_design(R_shoulder_hand))


def arm_swivel(
    circle: SwivelCircle, posture: ArmPosture, body: ArmBody, points: ArmPoints | None = None
) -> float:
    """The swivel of ``posture`` on ``circle`` (`SwivelCircle.psi_of_arm`: straight arms too).

    ``points``: the posture's forward kinematics, if the caller has them already.
    """
    points = forward_kinematics(posture, body) if points is None else points
    return circle.psi_of_arm(
        points.elbow, posture.R_shoulder_humerus, posture.elbow_flexion_rad, points.wrist
    )


def closest_in_limits(
    circle: SwivelCircle,
    target: HandTarget,
    limits: JointLimits,
    psi_from: float,
    body: ArmBody,
) -> ArmPosture:
    """An in-limit posture as near the target as the limits allow: position first, then the hand.

    On the target's swivel circle, the swivels are ranked by what clamping them into the limits
    would cost: first the shoulder's violation (clamping the shoulder moves the wrist off the
    target), then the forearm's and wrist's (clamping those only turns the hand), then the
    distance from ``psi_from`` (continuity). The violations only stand in for the errors: the
    `CLOSEST_CANDIDATES` best swivels are clamped into every limit, with a margin (so the answer
    is always inside), and the one whose clamped posture holds the wrist nearest the target wins,
    then the one that turns the hand least from it, then the nearest ``psi_from``. Its forearm
    and wrist are then turned to hold the hand as near the target as their limits allow
    (``hand_turn.turned_nearest``; the wrist centre does not move).
    """
    grid, excess = _swivel_excess(circle, target, limits)
    # Buckets of 1e-6 rad, so that rounding noise never outranks the next criterion.
    proximal = np.round(excess[:, _PROXIMAL].sum(axis=1), 6)
    distal = np.round(excess[:, _DISTAL].sum(axis=1), 6)
    distance = _swivel_distance(grid, psi_from)
    ranked = np.lexsort((distance, distal, proximal))
    least = np.flatnonzero(proximal == proximal[ranked[0]])  # as near the target as it gets
    spread = least[:: max(1, len(least) // CLOSEST_SPREAD)]
    candidates = dict.fromkeys([*ranked[:CLOSEST_CANDIDATES].tolist(), *spread.tolist()])
    best: tuple[float, float, float] | None = None
    answer = None
    for index in candidates:
        posture = clamp_into_limits(
            posture_on_circle(circle, target.R_shoulder_hand, float(grid[index])), limits
        )
        reached = forward_kinematics(posture, body)
        score = (
            round(float(np.linalg.norm(reached.wrist - target.position_m)), 4),  # 0.1 mm
            round(angle_between_rotations(reached.R_shoulder_hand, target.R_shoulder_hand), 4),
            float(distance[index]),
        )
        if best is None or score < best:
            best, answer = score, posture
    assert answer is not None  # narrowing: the grid is never empty
    return turned_nearest(answer, target.R_shoulder_hand, limits)  # the wrist stays: the hand


def closest_near_swivel(
    circle: SwivelCircle, target: HandTarget, limits: JointLimits, psi_wanted: float
) -> ArmPosture | None:
    """Where no in-limit posture holds the hand: the elbow nearest ``psi_wanted``, wrist held.

    Among the swivels of the target's circle (the same 0.5° grid as `closest_in_limits`) whose
    shoulder and elbow are inside their limits, so the wrist stays on the target, the one
    nearest ``psi_wanted``; its forearm and wrist are clamped, then turned to hold the hand as
    near the target as their limits allow. None when no swivel holds the wrist (the shoulder
    must give, and the wrist with it).
    """
    grid, excess = _swivel_excess(circle, target, limits)
    holding = np.flatnonzero(np.round(excess[:, _PROXIMAL].sum(axis=1), 6) == 0.0)
    if holding.size == 0:
        return None
    psi = float(grid[holding[int(np.argmin(_swivel_distance(grid[holding], psi_wanted)))]])
    return turned_in_limits(circle, target, limits, psi)


def turned_in_limits(
    circle: SwivelCircle, target: HandTarget, limits: JointLimits, psi: float
) -> ArmPosture:
    """The posture at swivel ``psi`` clamped into the limits, its hand then turned nearest.

    Clamping the shoulder moves the wrist; forearm and wrist are then turned to hold the hand as
    near the target as their limits allow (``hand_turn.turned_nearest``).
    """
    clamped = clamp_into_limits(posture_on_circle(circle, target.R_shoulder_hand, psi), limits)
    return turned_nearest(clamped, target.R_shoulder_hand, limits)


def _swivel_excess(
    circle: SwivelCircle, target: HandTarget, limits: JointLimits
) -> tuple[FloatArray, FloatArray]:
    """The 0.5° grid of the target's swivels and each limit's violation there (0 inside)."""
    grid = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    excess = np.clip(
        violations_at(circle, chain_hand(target.R_shoulder_hand), grid, limits), 0, None
    )
    return grid, excess


def _swivel_distance(psi: FloatArray, psi_to: float) -> FloatArray:
    """How far each swivel of ``psi`` lies from ``psi_to`` the short way round, radians."""
    distance: FloatArray = np.abs(np.angle(np.exp(1j * (psi - psi_to))))
    return distance


#: How many of the best-ranked swivels ``closest_in_limits`` clamps and measures, and how many
#: more it samples evenly among those that hold the wrist as near: the ranking by violation alone
#: picked a hand turned 118° from the target where one 95° off held the wrist as well
#: (33 of 272 random unreachable targets). Each clamped posture costs about 0.13 ms.
CLOSEST_CANDIDATES = 24
CLOSEST_SPREAD = 24


_PROXIMAL = [
    LIMIT_NAMES.index(n) for n in ("shoulder_cone", "shoulder_axial_rotation", "elbow_flexion")
]
_DISTAL = [LIMIT_NAMES.index(n) for n in ("forearm_pronation", "wrist_ellipse")]
CLAMP_MARGIN_RAD = 1e-9
"""How far inside a bound ``clamp_into_limits`` puts an angle, so a round trip stays inside."""


def clamp_into_limits(posture: ArmPosture, limits: JointLimits) -> ArmPosture:
    """The posture with every anatomical angle pulled inside its limit (a no-op inside).

    Elevation is moved along its meridian into the cone (down to the table, or up into the
    overhead cap if that is nearer), axial rotation clamped along the circle, elbow and
    pronation clamped, and the wrist pulled radially onto the ellipse.
    """
    if limits.check(posture).ok:
        return posture
    a = anatomical_from_posture(posture)
    m = CLAMP_MARGIN_RAD
    shrink = 1.0 - 1e-9
    plane = a.plane_of_elevation_rad
    elevation = limits.shoulder_cone.clamp_elevation(plane, a.elevation_rad, m)
    axial = limits.axial_rotation.clamp(plane, elevation, a.axial_rotation_rad, m)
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
            _inside(limits.elbow_flexion, a.elbow_flexion_rad),
            _inside(limits.forearm_pronation, a.pronation_rad),
            extension,
            adduction,
        )
    )


def _inside(limit: RangeLimit, value_rad: float) -> float:
    if limit.high_rad - limit.low_rad < 2.0 * CLAMP_MARGIN_RAD:  # a joint that cannot move
        return 0.5 * (limit.low_rad + limit.high_rad)
    return min(limit.high_rad - CLAMP_MARGIN_RAD, max(limit.low_rad + CLAMP_MARGIN_RAD, value_rad))
