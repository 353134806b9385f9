"""The hand target of a solve: where the wrist centre goes and how the hand is turned.

`HandTarget` checks itself on construction (finite, within reach of any arm, a proper rotation),
so a target that exists is one the solver can work with; `checked_position` is the same check for
the streaming path, which skips building the object, and `checked_elbow_hint` the check of a
measured elbow that may come with a target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from armik.errors import InputError
from armik.kinematics._fast.chain import chain_hand_from_design
from armik.kinematics._fast.frames import Mat, Vec
from armik.kinematics.frames import (
    FloatArray,
    check_rotation_matrix,
    finite_point,
    mirror_hand_frame,
    mirror_point,
    numeric_array,
)

__all__ = [
    "MAX_ELBOW_HINT_M",
    "MAX_TARGET_DISTANCE_M",
    "HandTarget",
    "checked_elbow_hint",
    "checked_position",
    "too_far_for_an_arm",
]

#: Farther than this from the shoulder a "hand target" is a unit or frame mistake, not a reach
#: (an arm reaches under 1 m; a position in centimetres is 30 or more "metres" away).
MAX_TARGET_DISTANCE_M = 10.0

#: Farther than this from the shoulder a measured elbow is a unit or frame mistake (an upper arm
#: is 0.2–0.4 m long).
MAX_ELBOW_HINT_M = 2.0


@dataclass(frozen=True, slots=True, eq=False)
class HandTarget:
    """A hand pose to reach: wrist centre and hand frame, body frame of the arm's side.

    Attributes:
        position_m: Wrist centre W, shape (3,), metres.
        R_shoulder_hand: Hand frame ``[u, v, w]`` (docs/algorithm.md, Conventions), shape (3, 3).
    """

    position_m: FloatArray
    R_shoulder_hand: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "position_m", checked_position(self.position_m)[0])
        object.__setattr__(
            self, "R_shoulder_hand", check_rotation_matrix(self.R_shoulder_hand, "hand frame")
        )

    def loop_terms(self) -> tuple[Vec, Mat]:
        """The target as the solver loop reads it: wrist centre and chain-order hand frame."""
        x, y, z = self.position_m.tolist()
        return (x, y, z), chain_hand_from_design(self.R_shoulder_hand)

    def mirrored(self) -> HandTarget:
        """The same pose seen as the other arm's (sagittal mirror)."""
        return HandTarget(mirror_point(self.position_m), mirror_hand_frame(self.R_shoulder_hand))


def checked_position(position_m: object) -> tuple[FloatArray, list[float]]:
    """A hand target position as a (3,) float array and as 3 Python floats.

    Raises:
        InputError: Not 3 finite numbers, or farther than ``MAX_TARGET_DISTANCE_M`` from the
            shoulder.
    """
    position = numeric_array(position_m, "target position")
    values = position.tolist()
    if position.shape != (3,) or not all(map(math.isfinite, values)):
        raise InputError("target position must be 3 finite numbers (metres)")
    x, y, z = values
    if math.sqrt(x * x + y * y + z * z) > MAX_TARGET_DISTANCE_M:
        raise InputError(
            f"target position {values} m: a hand target must lie within "
            f"{MAX_TARGET_DISTANCE_M:g} m of the shoulder (check the units: metres)"
        )
    return position, values


def checked_elbow_hint(elbow_m: object) -> FloatArray:
    """A measured elbow (an elbow hint) as a (3,) float array, body frame, metres.

    Raises:
        InputError: Not 3 finite numbers, or farther than ``MAX_ELBOW_HINT_M`` from the shoulder.
    """
    hint = finite_point(elbow_m, "elbow hint")
    problem = too_far_for_an_arm(hint, "an elbow lies")
    if problem is not None:
        raise InputError(f"elbow hint {problem}")
    return hint


def too_far_for_an_arm(point: FloatArray, what_lies: str) -> str | None:
    """What is wrong with a point of an arm farther than ``MAX_ELBOW_HINT_M`` from the shoulder.

    None when it is nearer. A point metres away is centimetres or millimetres given as metres.
    ``what_lies`` names what the point should be (``"an elbow lies"``).
    """
    distance = math.hypot(*point.tolist())  # no overflow for 1e300
    if distance <= MAX_ELBOW_HINT_M:
        return None
    return (
        f"{distance:.3g} m from the shoulder: {what_lies} within {MAX_ELBOW_HINT_M:g} m of it "
        "(check the units: metres)"
    )
