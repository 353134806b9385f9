"""MediaPipe pose landmarks → the operator's hand pose in armik's body frame.

MediaPipe's pose landmarker gives 33 *world* landmarks per person (BlazePose topology), in metres,
origin between the hips, axes those of the camera image: x to the image's right, y down, z away
from the camera (right-handed). armik does not trust the camera's placement: the body frame
(docs/algorithm.md) is built from the operator's own trunk, so a tilted or off-centre webcam
changes nothing::

    X = unit(right shoulder − left shoulder)                 lateral (for the right arm)
    Z = unit(shoulder centre − hip centre, made ⟂ X)         superior
    Y = Z × X                                                anterior
    origin = the tracked arm's shoulder landmark S

The arm is then retargeted segment by segment to the rig's arm (``ArmBody``): the elbow hint is
``E = upper_arm_m · unit(E_op − S_op)`` and the wrist ``W = E + forearm_m · unit(W_op − E_op)``,
so the rig sees the operator's upper-arm and forearm directions (hence the same elbow angle) at
its own lengths, and the elbow hint lies exactly on the rig's arm.

Hand frame (docs/algorithm.md: u wrist → fingertips, v thumb direction, w = u × v), from the
wrist W and the index and pinky knuckles I, P that the pose model tracks::

    u = unit((I + P)/2 − W)
    v = unit(b − (b·u) u),  b = I − P       (pinky → index: the axis of a power grip)
    w = u × v

so the hanging, thumb-forward hand of the zero posture gives u = −Z, v = +Y, w = +X. A left arm
is read in the same frame (origin at the left shoulder, X still towards the operator's right):
set the rig's ``[operator] mirror = true`` to drive a right-arm rig with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from armik.errors import InputError
from armik.kinematics.body import ArmBody

FloatArray = NDArray[np.float64]
Side = Literal["right", "left"]

#: Landmarks per pose in MediaPipe's BlazePose topology.
LANDMARK_COUNT = 33
#: Indices of the landmarks armik reads (MediaPipe's ``PoseLandmark``).
NOSE = 0
SHOULDER = {"left": 11, "right": 12}
ELBOW = {"left": 13, "right": 14}
WRIST = {"left": 15, "right": 16}
PINKY = {"left": 17, "right": 18}
INDEX = {"left": 19, "right": 20}
HIP = {"left": 23, "right": 24}

#: Landmarks below this visibility are guesses: a frame that needs one is not used.
DEFAULT_MIN_VISIBILITY = 0.5
#: Shorter vectors carry no direction (a collapsed arm, shoulders or palm): the frame is not used.
MIN_SPAN_M = 0.01


class LandmarkError(InputError):
    """A landmark set armik cannot turn into a pose (arm not visible, collapsed geometry)."""


@dataclass(frozen=True, slots=True, eq=False)
class ArmTarget:
    """The operator's arm, retargeted to the rig's arm, in the body frame (metres).

    Attributes:
        wrist_m: The wrist centre W, shape (3,): the IK's position target.
        R_body_hand: The hand frame, columns u, v, w, shape (3, 3), an exact rotation.
        elbow_m: The elbow hint E, shape (3,), at ``upper_arm_m`` from the shoulder.
    """

    wrist_m: FloatArray
    R_body_hand: FloatArray
    elbow_m: FloatArray


def _unit(vector: FloatArray, what: str) -> FloatArray:
    norm = float(np.linalg.norm(vector))
    if norm < MIN_SPAN_M:
        raise LandmarkError(f"{what} spans {norm * 1000:.1f} mm: no direction to read")
    unit: FloatArray = vector / norm
    return unit


def body_axes(world_m: FloatArray) -> FloatArray:
    """The body frame's axes X, Y, Z as the columns of a rotation (world ← body), shape (3, 3).

    Args:
        world_m: The 33 world landmarks, shape (33, 3), in MediaPipe's world frame.

    Raises:
        LandmarkError: The shoulders coincide, or the trunk is parallel to the shoulder line.
    """
    lateral = _unit(world_m[SHOULDER["right"]] - world_m[SHOULDER["left"]], "the shoulder line")
    shoulders = (world_m[SHOULDER["right"]] + world_m[SHOULDER["left"]]) / 2.0
    hips = (world_m[HIP["right"]] + world_m[HIP["left"]]) / 2.0
    trunk = shoulders - hips
    superior = _unit(trunk - float(trunk @ lateral) * lateral, "the trunk (hips → shoulders)")
    anterior = np.cross(superior, lateral)
    return np.column_stack([lateral, anterior, superior])


def arm_target(
    world_m: FloatArray,
    body: ArmBody,
    side: Side = "right",
    visibility: FloatArray | None = None,
    min_visibility: float = DEFAULT_MIN_VISIBILITY,
) -> ArmTarget:
    """The operator's arm from one set of world landmarks (module docstring), in the body frame.

    Args:
        world_m: The 33 world landmarks, shape (33, 3), metres, MediaPipe's world frame.
        body: The rig's arm: the upper arm and forearm lengths the arm is retargeted to.
        side: Which of the operator's arms to read.
        visibility: MediaPipe's visibility per landmark, shape (33,), or None (all visible).
        min_visibility: Both shoulders and the arm's elbow, wrist, index and pinky must be at
            least this visible. The hips are not checked: a seated operator's are often out of
            the picture, and MediaPipe still places them (its world origin is between them).

    Raises:
        LandmarkError: A wrong shape, a non-finite value, a landmark the arm needs is not
            visible enough, or collapsed geometry (coinciding points).
    """
    points = np.asarray(world_m, dtype=np.float64)
    if points.shape != (LANDMARK_COUNT, 3) or not np.isfinite(points).all():
        raise LandmarkError(f"expected {LANDMARK_COUNT} finite 3D landmarks, got {points.shape}")
    needed = {
        "left shoulder": SHOULDER["left"],
        "right shoulder": SHOULDER["right"],
        f"{side} elbow": ELBOW[side],
        f"{side} wrist": WRIST[side],
        f"{side} index knuckle": INDEX[side],
        f"{side} pinky knuckle": PINKY[side],
    }
    if visibility is not None:
        seen = np.asarray(visibility, dtype=np.float64)
        for name, index in needed.items():
            if not seen[index] >= min_visibility:  # also refuses NaN
                raise LandmarkError(
                    f"{name} not visible enough ({seen[index]:.3f} < {min_visibility:g})"
                )
    R_world_body = body_axes(points)
    # Body-frame coordinates of each landmark, relative to the tracked shoulder.
    local = (points - points[SHOULDER[side]]) @ R_world_body
    elbow_op, wrist_op = local[ELBOW[side]], local[WRIST[side]]
    elbow = body.upper_arm_m * _unit(elbow_op, f"the {side} upper arm")
    wrist = elbow + body.forearm_m * _unit(wrist_op - elbow_op, f"the {side} forearm")
    index, pinky = local[INDEX[side]], local[PINKY[side]]
    u = _unit((index + pinky) / 2.0 - wrist_op, f"the {side} hand (wrist → knuckles)")
    across = index - pinky
    v = _unit(across - float(across @ u) * u, f"the {side} palm (pinky → index)")
    w = np.cross(u, v)
    return ArmTarget(wrist_m=wrist, R_body_hand=np.column_stack([u, v, w]), elbow_m=elbow)
