"""A ``"human"`` stream's cycle on plain numbers: the elbow one step towards the prior's swivel.

``solve_steps.toward_prior`` moves an answer along its feasible swivel arc towards the swivel the
prior predicts. It finds that arc by scanning the whole circle (720 swivels, then a bisection of
the ends), which costs some thirty times the behavioural loop it follows. In a stream the move is
at most a degree from the loop's converged answer (``prior_step_rad``), so it is enough to ask
whether the limits hold *where the elbow goes*: the same grid question on the short stretch
between where it is and where it would be, and where a limit fails on it, the same bisection of
the arc's end (``_fast.swivel.step_towards``). The answer is ``toward_prior``'s: the same posture
when the step stays inside the arc, the arc's end to within the bisection's tolerance when it
reaches it; a wrist a hair beyond what the elbow's limits let it reach (the loop converges
within its 1 mm) is projected onto that shell, as ``toward_prior`` does. Only an answer that
reads a limit as crossed where it starts (on that shell the elbow sits on its extension limit,
read as crossed by rounding) makes ``prior_step`` answer None, for the caller to take
``toward_prior`` and its search of the whole circle.
"""

from __future__ import annotations

import math

from armik.kinematics._fast.chain import ChainState, distal_for_hand, elbow_point
from armik.kinematics._fast.frames import Mat, Vec, dot, norm, sub
from armik.kinematics._fast.limits import Violations, limit_tables, packed_tables
from armik.kinematics._fast.swivel import STEP, circle_of_wrist, humerus_at
from armik.kinematics.body import ArmBody
from armik.kinematics.frames import wrap_angle
from armik.kinematics.limits import JointLimits
from armik.kinematics.swivel import ARC_GRID_RAD, ARC_TOLERANCE_RAD
from armik.kinematics.swivel_prior import SwivelPrior

__all__ = ["prior_step"]


def prior_step(
    answer: ChainState,
    W: Vec,
    H: Mat,
    body: ArmBody,
    limits: JointLimits,
    reach: tuple[float, float],
    prior: SwivelPrior,
    start_out: float | None,
    step_rad: float,
) -> tuple[ChainState, Violations] | None:
    """The posture ``step_rad`` at most from ``answer`` along its feasible arc towards the prior.

    Args:
        answer: The behavioural loop's converged, in-limit answer for the target.
        W: The target wrist centre (right arm).
        H: The target hand frame, chain order.
        body: Segment lengths.
        limits: Joint limits.
        reach: The nearest and farthest wrist distance the elbow's limits allow
            (``swivel.reach_range``).
        prior: The swivel prior.
        start_out: The stream's start swivel (the prior's input), None if undefined.
        step_rad: How far the elbow may swivel in this step.

    Returns:
        The moved posture (the hand held) and its limit violations, or None when
        ``toward_prior`` must decide (module docstring).
    """
    l1, l2 = body.upper_arm_m, body.forearm_m
    near, far = reach
    distance = norm(W)
    on_shell = W
    if not near <= distance <= far:  # within the loop's tolerance of the shell: project onto it
        if distance <= 1e-9:
            return None
        scale = min(max(distance, near), far)
        on_shell = (W[0] / distance * scale, W[1] / distance * scale, W[2] / distance * scale)
    circle = circle_of_wrist(on_shell, l1, l2)
    if circle is None:  # only at the exact shell edge with rounding: pull in by a hair
        pulled = 1.0 - 1e-9
        circle = circle_of_wrist(
            (on_shell[0] * pulled, on_shell[1] * pulled, on_shell[2] * pulled), l1, l2
        )
    if circle is None:
        return None
    centre, u, v = circle[0], circle[1], circle[2]
    elbow = elbow_point(answer, l1)
    d = sub(elbow, centre)
    psi_now = math.atan2(dot(d, v), dot(d, u))
    wanted = -prior.predict_out_rad(W, l1 + l2, start_out)
    psi = psi_now + max(-step_rad, min(step_rad, wrap_angle(wanted - psi_now)))
    arguments = (circle, H, psi_now, psi, ARC_GRID_RAD, ARC_TOLERANCE_RAD)  # as feasible_arcs
    reached: tuple[float, Violations] = STEP.run(
        (packed_tables(limits), *arguments), (limit_tables(limits), *arguments)
    )
    psi, values = reached
    if max(values) > 0.0:  # the answer itself on a limit, read as crossed by rounding
        return None
    R_h = humerus_at(circle, psi)
    flexion = circle[5]
    return ChainState(R_h, flexion, *distal_for_hand(R_h, flexion, H)), values


def warm_up(W: Vec, H: Mat, body: ArmBody, limits: JointLimits) -> None:
    """Load (or compile) the step kernel on the circle of ``W`` (a reachable wrist position)."""
    circle = circle_of_wrist(W, body.upper_arm_m, body.forearm_m)
    if circle is None:
        return
    arguments = (circle, H, 0.0, 0.1, ARC_GRID_RAD, ARC_TOLERANCE_RAD)  # as prior_step
    STEP.run((packed_tables(limits), *arguments), (limit_tables(limits), *arguments))
