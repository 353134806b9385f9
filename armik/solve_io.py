"""JSON Lines in and out for ``armik solve`` (the contract of the README's `armik solve`).

A target line: ``{"position": [x, y, z], "orientation": {"matrix" | "quat_wxyz" | "quat_xyzw"},
"start"?: {"joints_deg": {...}} | {"elbow": [..], "wrist": [..], "hand_matrix": [[..]]},
"body"?: {"upper_arm_m": .., "forearm_m": .., "hand_m"?: ..}, "elbow"?: [x, y, z]}`` — body
frame of the chosen side, metres; ``elbow`` is a measured elbow (a hint: the answer takes the
in-limit swivel nearest it). A result line: converged, method, iterations, errors, limits,
joints, points, hand frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from armik.errors import ConfigError, InputError, field_named
from armik.kinematics.body import ArmBody
from armik.kinematics.frames import FloatArray, mirror_hand_frame, mirror_point
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import (
    JOINT_NAMES,
    ArmPosture,
    joints_from_posture,
    posture_from_joints,
    posture_from_points,
)
from armik.kinematics.solver import HandTarget, IKResult, check_plausible_start
from armik.kinematics.target import checked_elbow_hint, too_far_for_an_arm
from armik.teleop.pose import (
    MessageFieldError,
    elbow_from_message,
    matrix_from_rows,
    number_from_message,
    orientation_from_message,
    position_from_message,
)
from armik.validate.ergonomics import ergonomics_fields as ergonomics_fields

TARGET_KEYS = ("position", "orientation", "start", "body", "elbow")
BODY_KEYS = ("upper_arm_m", "forearm_m", "hand_m")


@dataclass(frozen=True, slots=True, eq=False)
class SolveRequest:
    """One parsed target line: the target, where to start, whose arm, and a measured elbow.

    Attributes:
        target: The hand pose, body frame of the chosen side, metres.
        start: The line's ``start`` posture (a left arm's points mirrored to a right arm's), or
            None: the solver's default start (with ``--path``, the previous answer).
        body: The default link lengths with the line's ``body`` lengths replaced, metres.
        elbow_hint: The line's measured ``elbow``, shape (3,), metres: the answer takes the
            in-limit swivel nearest it; None without one.
    """

    target: HandTarget
    start: ArmPosture | None
    body: ArmBody
    elbow_hint: FloatArray | None = None


def _parse_start(value: object, side: str) -> ArmPosture:
    if not isinstance(value, dict):
        raise MessageFieldError("start", f"expected an object, got {type(value).__name__}")
    if "joints_deg" in value:
        if set(value) != {"joints_deg"}:
            raise MessageFieldError("start", "give either joints_deg or elbow/wrist/hand_matrix")
        joints = value["joints_deg"]
        if not isinstance(joints, dict):
            raise MessageFieldError("start.joints_deg", "expected an object of joint angles")
        unknown = sorted(set(joints) - set(JOINT_NAMES))
        if unknown:
            raise MessageFieldError(
                f"start.joints_deg.{unknown[0]}",
                f"unknown joint (expected {', '.join(JOINT_NAMES)})",
            )
        radians = {}
        for name, angle in joints.items():
            degrees = number_from_message(angle, f"start.joints_deg.{name}")
            if abs(degrees) > 360.0:
                raise MessageFieldError(f"start.joints_deg.{name}", "must be within ±360°")
            radians[name] = math.radians(degrees)
        posture = posture_from_joints(radians)
        check_plausible_start(posture)  # an --path line's start too, not only a one-off solve
        return posture
    missing = [key for key in ("elbow", "wrist", "hand_matrix") if key not in value]
    if missing:
        raise MessageFieldError(f"start.{missing[0]}", "missing (or give joints_deg)")
    unknown = sorted(set(value) - {"elbow", "wrist", "hand_matrix"})
    if unknown:
        raise MessageFieldError(f"start.{unknown[0]}", "unknown field")
    elbow = position_from_message(value["elbow"], "start.elbow")
    wrist = position_from_message(value["wrist"], "start.wrist")
    for name, point in (("elbow", elbow), ("wrist", wrist)):  # the directions make the posture
        problem = too_far_for_an_arm(point, "an arm's points lie")
        if problem is not None:
            raise MessageFieldError(f"start.{name}", problem)
    hand = matrix_from_rows(value["hand_matrix"], "start.hand_matrix")
    if side == "left":
        elbow, wrist, hand = mirror_point(elbow), mirror_point(wrist), mirror_hand_frame(hand)
    try:
        return posture_from_points(elbow, wrist, hand)
    except InputError as err:
        raise MessageFieldError("start", str(err)) from err


def _parse_body(value: object, default: ArmBody) -> ArmBody:
    if not isinstance(value, dict):
        raise MessageFieldError("body", f"expected an object, got {type(value).__name__}")
    unknown = sorted(set(value) - set(BODY_KEYS))
    if unknown:
        raise MessageFieldError(f"body.{unknown[0]}", f"unknown (expected {', '.join(BODY_KEYS)})")
    lengths = {key: number_from_message(value[key], f"body.{key}") for key in value}
    for key, length in lengths.items():
        if not 0.0 < length <= 5.0:
            raise MessageFieldError(f"body.{key}", "must be a positive length in metres, ≤ 5 m")
    try:
        return replace(default, **lengths)
    except ConfigError as err:
        raise MessageFieldError("body", str(err)) from err


def request_from_message(obj: object, default_body: ArmBody, side: str) -> SolveRequest:
    """Parse one decoded target line.

    Raises:
        MessageFieldError: A field is missing, unknown or malformed (the message names it).
    """
    if not isinstance(obj, dict):
        raise MessageFieldError("line", f"expected a JSON object, got {type(obj).__name__}")
    unknown = sorted(set(obj) - set(TARGET_KEYS))
    if unknown:
        raise MessageFieldError(unknown[0], f"unknown field (expected {', '.join(TARGET_KEYS)})")
    for key in ("position", "orientation"):
        if key not in obj:
            raise MessageFieldError(key, "missing")
    orientation = orientation_from_message(obj["orientation"])
    with field_named("position"):
        target = HandTarget(position_from_message(obj["position"]), orientation)
    with field_named("start"):
        start = _parse_start(obj["start"], side) if "start" in obj else None
    body = _parse_body(obj["body"], default_body) if "body" in obj else default_body
    with field_named("elbow"):  # a line's elbow is in the body frame: checked as a hint here
        hint = checked_elbow_hint(elbow_from_message(obj["elbow"])) if "elbow" in obj else None
    return SolveRequest(target, start, body, hint)


def _rounded(values: Any, digits: int = 6) -> Any:
    return np.round(np.asarray(values, dtype=float), digits).tolist()


#: Decimals of ``joints_deg``, tried in turn: the first whose angles, read back, hold every limit
#: the answer holds (else the angles as computed). Answers on a limit (an active one, an arc's
#: end) rounded to 4 decimals read back 1e-6 rad outside it: 341 of 800 random in-limit answers.
JOINT_DECIMALS = (4, 9)


def joints_deg_as_written(posture: ArmPosture, limits: JointLimits | None) -> dict[str, float]:
    """The posture's joint angles in degrees, as short as they can be written and still hold.

    Without ``limits``, or for a posture outside them, 4 decimals. Otherwise the first of
    `JOINT_DECIMALS` whose angles, read back into a posture, hold the limits too, else the
    angles unrounded: a program that checks the written angles finds what ``limits_ok`` says.
    """
    degrees = {name: math.degrees(value) for name, value in joints_from_posture(posture).items()}

    def rounded(digits: int) -> dict[str, float]:
        return {name: round(value, digits) for name, value in degrees.items()}

    if limits is None or not limits.is_inside(posture):
        return rounded(JOINT_DECIMALS[0])
    for digits in JOINT_DECIMALS:
        written = rounded(digits)
        back = posture_from_joints({name: math.radians(v) for name, v in written.items()})
        if limits.is_inside(back):
            return written
    return degrees


def message_from_result(result: IKResult, limits: JointLimits | None = None) -> dict[str, Any]:
    """The result object of one solve (plus diagnostics: fallback, violations).

    ``limits``: the limits solved in; with them, ``joints_deg`` is written precisely enough to
    hold them when read back (`joints_deg_as_written`).
    """
    points = result.points
    return {
        "converged": result.converged,
        "method": result.method,
        "iterations": result.iterations,
        "position_error_mm": round(result.position_error_m * 1e3, 4),
        "orientation_error_deg": round(math.degrees(result.orientation_error_rad), 4),
        "limits_ok": result.limits.ok,
        "joints_deg": joints_deg_as_written(result.posture, limits),
        "points_m": {
            "shoulder": _rounded(points.shoulder),
            "elbow": _rounded(points.elbow),
            "wrist": _rounded(points.wrist),
        },
        "hand_matrix": _rounded(points.R_shoulder_hand, 9),
        "fallback": result.fallback,
        "discontinuity": result.discontinuity,
        "violated_limits_deg": {
            check.name: round(math.degrees(check.violation_rad), 4)
            for check in result.limits.violated
        },
        "active_limits": list(result.active_limits),
    }
