"""Choosing the elbow: the in-limit swivel nearest a wanted one, with the hand held.

Self-motion (a turn of the whole arm about the shoulder–wrist axis) moves the elbow on its
swivel circle without moving the hand. Two things use it to pick where the elbow goes:

* an elbow hint (a tracker saw the operator's elbow): the in-limit swivel nearest the hint, on
  any feasible arc;
* the human prior (``swivel_prior``): the solver's answer moved along its own feasible arc
  towards the predicted swivel, never across an infeasible stretch (that would be a jump).
"""

from __future__ import annotations

import math

from armik.kinematics.body import ArmBody
from armik.kinematics.fallback import chain_hand, posture_on_circle, reachable_circle
from armik.kinematics.frames import wrap_angle
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import ArmPosture
from armik.kinematics.swivel import (
    SwivelArc,
    SwivelCircle,
    arc_holding,
    feasible_arcs,
    nearest_arc,
)
from armik.kinematics.target import HandTarget

__all__ = ["posture_at_swivel", "step_along_arc"]

#: Arc ends are bisected to 1e-5 rad; a posture exactly there may read a limit as crossed by
#: rounding, so the answer steps inward this much at a time until every limit holds.
_INWARD_STEP_RAD = 1e-4


def posture_at_swivel(
    target: HandTarget,
    body: ArmBody,
    limits: JointLimits,
    psi_wanted: float,
    psi_from: float | None = None,
) -> ArmPosture | None:
    """The posture that holds ``target`` with its elbow at the in-limit ψ nearest ``psi_wanted``.

    Args:
        target: The hand pose (right arm).
        body: Segment lengths.
        limits: Joint limits.
        psi_wanted: The swivel to get as near as possible to (the solver's ψ, right-handed about
            the shoulder–wrist axis, 0 = lowest elbow).
        psi_from: If given, self-motion from there: stay on the arc that contains it, or that
            ends within `ARC_GRID_RAD` of it (an answer a hair outside an end by rounding).
            Without such an arc — the one it was on has closed, or is a sliver narrower than
            the scan's grid — there is no self-motion from it: None, for the caller to keep
            its answer, since any other arc is a jump across the circle.

    Returns:
        The posture, or None when the wrist is out of reach, no in-limit swivel holds the pose,
        or no arc holds ``psi_from``.
    """
    circle, arcs = _circle_and_arcs(target, body, limits)
    arc = nearest_arc(arcs, psi_wanted) if psi_from is None else arc_holding(arcs, psi_from)
    if circle is None or arc is None:
        return None
    return _posture_on_arc(circle, target, limits, arc, psi_wanted)


def step_along_arc(
    target: HandTarget,
    body: ArmBody,
    limits: JointLimits,
    psi_goal: float,
    psi_from: float,
    step_rad: float,
) -> ArmPosture | None:
    """The posture a step of at most ``step_rad`` along the arc holding ``psi_from`` reaches.

    The step goes the way the arc goes, towards its swivel nearest ``psi_goal``: the shortest
    way round the circle may run into the arc's near end while that swivel lies the other way
    along it (a hint 10° past one end of a 300° arc, the elbow near the other). None when no arc
    holds ``psi_from``, as for `posture_at_swivel`.
    """
    circle, arcs = _circle_and_arcs(target, body, limits)
    arc = arc_holding(arcs, psi_from)
    if circle is None or arc is None:
        return None
    along = _along(arc, arc.clamp(psi_goal)) - _along(arc, psi_from)
    turn = max(-step_rad, min(step_rad, along))
    return _posture_on_arc(circle, target, limits, arc, psi_from + turn)


def _circle_and_arcs(
    target: HandTarget, body: ArmBody, limits: JointLimits
) -> tuple[SwivelCircle | None, list[SwivelArc]]:
    """The target's swivel circle and its feasible arcs; (None, []) out of reach."""
    circle, reachable = reachable_circle(target, body, limits)
    if not reachable:
        return None, []
    return circle, feasible_arcs(circle, chain_hand(target.R_shoulder_hand), limits)


def _posture_on_arc(
    circle: SwivelCircle, target: HandTarget, limits: JointLimits, arc: SwivelArc, psi: float
) -> ArmPosture:
    """The posture at ``arc``'s swivel nearest ``psi``, stepped inward until every limit holds."""
    psi = arc.clamp(psi)
    posture = posture_on_circle(circle, target.R_shoulder_hand, psi)
    near_start = abs(wrap_angle(psi - arc.start_rad)) < abs(wrap_angle(psi - arc.end_rad))
    inward = _INWARD_STEP_RAD if near_start else -_INWARD_STEP_RAD
    for _ in range(20):
        if limits.check(posture).ok or arc.width_rad < 2 * _INWARD_STEP_RAD:
            break
        psi += inward
        posture = posture_on_circle(circle, target.R_shoulder_hand, psi)
    return posture


def _along(arc: SwivelArc, psi: float) -> float:
    """How far along ``arc`` from its start ``psi`` lies, in [0, width] (the nearer end if off)."""
    u = (psi - arc.start_rad) % (2.0 * math.pi)
    if u <= arc.width_rad:
        return u
    return 0.0 if 2.0 * math.pi - u < u - arc.width_rad else arc.width_rad
