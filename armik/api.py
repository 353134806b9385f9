"""`armik.solve`: one hand pose in, the posture a person would take out, with shipped defaults.

The kinematics functions take everything explicitly (body, limits, start, prior); this is the
front door for a user who has a hand pose and wants an answer::

    import armik
    result = armik.solve([0.05, 0.35, -0.15], [[0, 0, 1], [1, 0, 0], [0, 1, 0]], method="human")
    print(result.converged, result.points.elbow)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from armik.config import load_body, load_swivel_prior
from armik.errors import InputError, field_named
from armik.kinematics.arrays import FloatArray
from armik.kinematics.body import ArmBody
from armik.kinematics.frames import (
    NEAR_ROTATION_TOLERANCE,
    exact_if_near_rotation,
    numeric_array,
    orthonormality_error,
)
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import ArmPosture
from armik.kinematics.solver import IKResult, Method, Side
from armik.kinematics.solver import solve as solve_target
from armik.kinematics.solver import solve_path as solve_path_targets
from armik.kinematics.swivel_prior import SwivelPrior
from armik.kinematics.target import HandTarget
from armik.kinematics.wang_parameters import WangParameters

__all__ = ["solve", "solve_path"]


def solve(
    position: object,
    orientation: object,
    *,
    method: Method = "optimization",
    start: ArmPosture | None = None,
    body: ArmBody | None = None,
    limits: JointLimits | None = None,
    side: Side = "right",
    elbow_hint: object = None,
    prior: SwivelPrior | None = None,
    params: WangParameters | None = None,
) -> IKResult:
    """The posture a person takes to put the hand at a pose (see `armik.kinematics.solve`).

    Args:
        position: Wrist centre ``[x, y, z]``, metres, body frame of ``side`` (X to the
            person's right, lateral for a right arm; Y forward, Z up; origin at that shoulder).
        orientation: The hand frame, a 3×3 rotation matrix whose columns are u (towards the
            fingertips), v (the thumb) and w = u × v, or a scipy ``Rotation`` (body ← hand); one
            within 1e-2 of a rotation (printed to 3 decimals or more) is taken as its nearest.
        method: ``"optimization"``, ``"rules"``, ``"middle"`` or ``"human"``.
        start: Where the arm starts (default: hanging at rest).
        body: Segment lengths (default: the shipped body, ``config/body.toml``).
        limits: Joint limits (default: the shipped ones).
        side: ``"right"`` or ``"left"``.
        elbow_hint: A measured elbow ``[x, y, z]``: the answer takes the in-limit swivel nearest it.
        prior: The swivel prior of ``"human"`` (default: the shipped one).
        params: Solver parameters (default: the paper's).

    Raises:
        InputError: A malformed position, orientation or hint, an unknown method or side, or a
            start, body, limits, prior or params of the wrong type (the message says how to make
            one).
    """
    hint: FloatArray | None = None
    if elbow_hint is not None:
        hint = numeric_array(elbow_hint, "elbow hint")
    body, limits, prior = _shipped_defaults(body, limits, method, prior)
    return solve_target(
        _target(position, orientation), start, body=body, limits=limits, method=method,
        side=side, params=params, elbow_hint=hint, prior=prior,
    )  # fmt: skip


def solve_path(
    poses: Sequence[tuple[object, object] | HandTarget],
    *,
    method: Method = "optimization",
    start: ArmPosture | None = None,
    body: ArmBody | None = None,
    limits: JointLimits | None = None,
    side: Side = "right",
    prior: SwivelPrior | None = None,
    params: WangParameters | None = None,
    trajectory_dependent: bool = False,
) -> list[IKResult]:
    """The postures along a hand path, each from the previous answer (``Solver.solve_path``).

    ``poses`` are ``(position, orientation)`` pairs as `solve` takes them, or hand targets;
    the other arguments are `solve`'s. ``"human"`` moves the first elbow all the way to the
    prior's swivel and every later one at most 1° towards it, so the path stays continuous;
    ``"rules"`` and ``"optimization"`` move every later one at most 1° towards the loop's
    answer from the path's start, so a closed path repeats (``trajectory_dependent=True``: the
    paper's loop alone, which drifts lap after lap, Wang 1999 §4).

    Raises:
        InputError: As `solve`, naming the pose.
    """
    if isinstance(poses, (str, bytes)) or not hasattr(poses, "__iter__"):
        raise InputError(
            f"poses must be a list of (position, orientation) pairs or HandTargets, "
            f"not {type(poses).__name__}"
        )
    targets = []
    for index, pose in enumerate(poses):
        if isinstance(pose, HandTarget):
            targets.append(pose)
            continue
        try:
            position, orientation = pose
            targets.append(_target(position, orientation))
        except (TypeError, ValueError) as err:
            raise InputError(
                f"pose {index}: expected (position, orientation)", field=f"poses[{index}]"
            ) from err
        except InputError as err:
            field = f"poses[{index}]" + (f".{err.field}" if err.field else "")
            raise InputError(f"pose {index}: {err}", field=field) from err
    body, limits, prior = _shipped_defaults(body, limits, method, prior)
    return solve_path_targets(
        targets, start, body=body, limits=limits, method=method, side=side, params=params,
        prior=prior, trajectory_dependent=trajectory_dependent,
    )  # fmt: skip


def _shipped_defaults(
    body: ArmBody | None, limits: JointLimits | None, method: str, prior: SwivelPrior | None
) -> tuple[ArmBody, JointLimits, SwivelPrior | None]:
    """The shipped body, limits and (for ``"human"``) prior, where the caller gave none."""
    shipped = load_body()
    return (
        body if body is not None else shipped.body,
        limits if limits is not None else shipped.limits,
        prior if prior is not None or method != "human" else load_swivel_prior(),
    )


def _target(position: object, orientation: object) -> HandTarget:
    """A hand target from `solve`'s arguments, imprecise but usable as `armik solve` takes it."""
    with field_named("orientation"):
        matrix = _rotation_matrix(orientation)
    with field_named("position"):
        return HandTarget(numeric_array(position, "position"), matrix)


def _rotation_matrix(orientation: object) -> FloatArray:
    """An orientation as `solve` takes it, imprecise but usable, as an exact rotation matrix."""
    if hasattr(orientation, "as_matrix"):  # a scipy Rotation
        orientation = orientation.as_matrix()
    matrix = numeric_array(orientation, "orientation")
    if matrix.shape != (3, 3):
        raise InputError("orientation must be a 3×3 rotation matrix (columns u, v, w)")
    if np.isfinite(matrix).all():
        error = orthonormality_error(matrix)
        if error > NEAR_ROTATION_TOLERANCE or np.linalg.det(matrix) <= 0.0:
            raise InputError(
                f"orientation is not a rotation (max |RᵀR − I|, |det − 1| = {error:.2g}; "
                f"rounding stays within {NEAR_ROTATION_TOLERANCE:g}): give orthonormal columns "
                "u, v, w = u × v"
            )
    return exact_if_near_rotation(matrix)
