"""Where each arm of a rig sits on the body, for pictures of both arms (the view, the demo plot).

Each arm is solved in its own body frame (docs/algorithm.md), origin at its own shoulder centre, in
the same axes for both arms: X to the person's right, Y anterior, Z up; a left arm's targets and
points are given in those axes with the origin at the left shoulder (docs/algorithm.md, "Left
arm": armik mirrors them, solves a right arm, mirrors the points back). A picture of both arms
needs one frame: the **scene frame** is the right arm's body frame, so the right arm is drawn
exactly where its records put it, and the left shoulder sits ``shoulder_separation_m`` along −X.
A one-arm rig's scene frame is its arm's own body frame.

The body files hold no distance between the shoulders, so it is estimated from the arm's
lengths: Drillis & Contini's shoulder width, 0.259 of stature H (D. A. Winter, "Biomechanics and
Motor Control of Human Movement", 4th ed., Wiley 2009, Fig. 4.1 — the table whose upper-arm
and forearm ratios `armik.kinematics.body` scales a body from), at the stature whose upper arm
plus forearm are the body's (0.186 H + 0.146 H). The default body (0.30 + 0.27 m) gives
H ≈ 1.72 m and 0.445 m between the shoulder centres. It is for drawing only: no solve uses it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from armik.kinematics.body import FOREARM_PER_STATURE, UPPER_ARM_PER_STATURE, ArmBody
from armik.kinematics.frames import FloatArray
from armik.kinematics.posture import ArmPoints, posture_from_joints
from armik.kinematics.solve_steps import points_for_side

__all__ = [
    "SHOULDER_WIDTH_PER_STATURE",
    "arm_points",
    "placed_points",
    "shoulder_separation_m",
    "shoulders_m",
]

#: Distance between the two shoulder centres per stature (Drillis & Contini 1966, in Winter's
#: Fig. 4.1, "shoulder width" 0.259 H).
SHOULDER_WIDTH_PER_STATURE = 0.259


def shoulder_separation_m(body: ArmBody) -> float:
    """Distance between the shoulder centres for ``body``, metres (module docstring)."""
    stature_m = (body.upper_arm_m + body.forearm_m) / (UPPER_ARM_PER_STATURE + FOREARM_PER_STATURE)
    return SHOULDER_WIDTH_PER_STATURE * stature_m


def shoulders_m(arms: Iterable[str | None], body: ArmBody) -> dict[str, FloatArray]:
    """Both shoulder centres in the scene frame of a rig with ``arms``, shape (3,) each.

    ``arms``: the rig's arms (``"left"``, ``"right"``), or ``[None]`` / one side for a one-arm
    rig (None is a right arm). The scene frame's origin is the right shoulder when the rig has a
    right arm, otherwise the left one; the other shoulder is where the body would put it.
    """
    sides = {"right" if arm is None else arm for arm in arms}
    separation = shoulder_separation_m(body)
    if "right" in sides:
        return {"right": np.zeros(3), "left": np.array([-separation, 0.0, 0.0])}
    return {"left": np.zeros(3), "right": np.array([separation, 0.0, 0.0])}


def placed_points(points: ArmPoints, shoulder_m: FloatArray) -> ArmPoints:
    """``points`` (an arm's own body frame) moved to the scene frame, shoulder at ``shoulder_m``.

    Only translated: both frames have the same axes, so the hand frame is unchanged.
    """
    shift = np.asarray(shoulder_m, dtype=float)
    return ArmPoints(
        points.shoulder + shift,
        points.elbow + shift,
        points.wrist + shift,
        points.R_shoulder_hand,
        points.grip + shift,
    )


def arm_points(
    joints_rad: Mapping[str, float], body: ArmBody, side: str, shoulder_m: FloatArray
) -> ArmPoints:
    """An arm's points from its joint angles, placed with its shoulder at ``shoulder_m``.

    The angles are in the right-arm sense every solve uses (missing joints at 0); a left arm's
    points are mirrored (``points_for_side``) before they are placed.
    """
    posture = posture_from_joints(joints_rad)
    return placed_points(points_for_side(posture, body, side), shoulder_m)
