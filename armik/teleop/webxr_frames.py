"""WebXR's frames in armik's: the reference space's axes, and the grip's or phone's hand frame.

WebXR poses come in a reference space with +Y up, −Z forward (where the viewer faced when the
session started) and +X to the right, in metres. armik's body frame has X lateral (right, for a
right arm), Y anterior and Z up, so a WebXR vector ``(x, y, z)`` is ``(x, −z, y)`` in armik::

    R_BODY_XR = [[1, 0, 0],
                 [0, 0, -1],
                 [0, 1, 0]]

The origin stays WebXR's (the floor or the head at the start); the rig's ``[operator]`` table
(``armik operator-calibrate``) moves it to the shoulder and scales the operator's arm to the rig's.

What the pose's own axes mean depends on the space the page tracks:

* ``grip`` (a controller, or a tracked hand's grip): per the WebXR spec, −Z runs along a rod held
  in the fist towards the thumb, +X out of the back of a right hand (out of the palm of a left
  one), Y = Z × X, the origin at the fist's centre. armik's hand frame is u (wrist → fingertips)
  = −Y, v (thumb, the held cylinder's axis) = −Z, w = u × v = +X. The identity grip is armik's
  zero-posture hand (u = −Z, v = +Y, w = +X in the body frame). The origin is moved back along u
  by ``GRIP_TO_WRIST_M`` to the wrist centre, which is armik's position target.
* ``viewer`` (a phone held as the hand, in an AR session): the phone's view space, −Z out of its
  camera, +Y towards its top edge. u = −Z (the camera points where the fingers would), v = +Y,
  w = +X; the position is the phone's.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np

from armik.teleop.pose import FloatArray, HandPose

__all__ = [
    "GRIP_TO_WRIST_M",
    "R_BODY_XR",
    "R_GRIP_HAND",
    "R_VIEWER_HAND",
    "WebXrSpace",
    "body_pose_from_webxr",
]

WebXrSpace = Literal["grip", "viewer"]

#: Body ← WebXR reference space (module docstring): x → x, y (up) → z, −z (forward) → y.
R_BODY_XR: FloatArray = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: Grip ← hand: the columns are armik's u, v, w in grip coordinates (−Y, −Z, +X).
R_GRIP_HAND: FloatArray = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
#: Phone view space ← hand: u, v, w = −Z, +Y, +X.
R_VIEWER_HAND: FloatArray = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
#: Fist centre (the grip's origin) to wrist centre along the hand, metres (the default body's
#: wrist-to-grip-centre length).
GRIP_TO_WRIST_M = 0.08

for _matrix in (R_BODY_XR, R_GRIP_HAND, R_VIEWER_HAND):
    _matrix.flags.writeable = False


def body_pose_from_webxr(
    pose: HandPose, space: WebXrSpace = "grip", grip_to_wrist_m: float = GRIP_TO_WRIST_M
) -> HandPose:
    """A pose in WebXR's reference space, as the page sent it, in armik's axes.

    Args:
        pose: Parsed message: ``position_m`` is the grip's (or phone's) origin and
            ``R_body_hand`` the grip's (or phone's) orientation, both in the reference space.
        space: Which space the page tracked (module docstring).
        grip_to_wrist_m: Fist centre to wrist centre, for ``grip``.

    Returns:
        The wrist centre and armik's hand frame, in armik's axes (WebXR's origin); an elbow, if
        sent, in armik's axes too; every other field as it came.
    """
    local = R_GRIP_HAND if space == "grip" else R_VIEWER_HAND
    R_body_hand = R_BODY_XR @ pose.R_body_hand @ local
    position = R_BODY_XR @ pose.position_m
    if space == "grip":
        position = position - grip_to_wrist_m * R_body_hand[:, 0]
    elbow = None if pose.elbow_m is None else R_BODY_XR @ pose.elbow_m
    return replace(pose, position_m=position, R_body_hand=R_body_hand, elbow_m=elbow)
