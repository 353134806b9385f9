"""Hand targets of the paper's tasks (Wang 1999 §3 and §4), body frame, metres.

* the cylinder grasp of §3: a cylinder at shoulder level straight in front of the shoulder, at
  about 50% of the upper-limb length (shoulder to grip centre), turned in the frontal plane;
  0° = vertical with the thumb up, 90° = horizontal with the thumb pointing medially, 180° =
  vertical with the thumb down. The hand grasps it from behind (u = +Y), its axis along the
  thumb (v);
* the steering wheel of §4 (Fig. 4): the grip fixed to the rim of a wheel in front of the body,
  the hand turning rigidly with the rim.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from armik.kinematics.body import ArmBody
from armik.kinematics.frames import FloatArray, rotation_about
from armik.kinematics.limits import JointLimits

#: The five cylinder orientations of the paper's experiment, degrees.
CYLINDER_ORIENTATIONS_DEG: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0, 180.0)


@dataclass(frozen=True, slots=True, eq=False)
class TaskTarget:
    """A wrist-centre position and hand frame ``[u, v, w]`` to reach.

    Attributes:
        position_m: Wrist centre W, body frame, metres, shape (3,) (the grip centre less the
            hand length along u).
        R_shoulder_hand: Hand frame ``[u, v, w]`` as columns, shape (3, 3).
    """

    position_m: FloatArray
    R_shoulder_hand: FloatArray


def cylinder_hand_frame(orientation_rad: float) -> FloatArray:
    """Hand frame grasping the cylinder turned by ``orientation`` in the frontal plane."""
    u = np.array([0.0, 1.0, 0.0])
    v = np.array([-math.sin(orientation_rad), 0.0, math.cos(orientation_rad)])
    return np.column_stack([u, v, np.cross(u, v)])


def cylinder_target(
    orientation_rad: float,
    body: ArmBody,
    distance_fraction: float = 0.5,
    limits: JointLimits | None = None,
) -> TaskTarget:
    """The §3 cylinder grasp: grip centre at ``distance_fraction`` of the upper-limb length.

    The cylinder's orientation fixes only the thumb direction v (its axis); how far the hand is
    turned about that axis is the person's choice. Without ``limits`` the fingers point straight
    ahead (u = +Y). With ``limits``, the turn is the one that leaves the widest feasible swivel
    range — the most comfortable grasp (``comfortable_grasp_turn``): at 50% of the limb length
    fingers straight ahead leave almost no feasible posture, which no person would choose.
    """
    H0 = cylinder_hand_frame(orientation_rad)
    limb = body.upper_arm_m + body.forearm_m + body.hand_m
    grip = np.array([0.0, distance_fraction * limb, 0.0])
    turn = 0.0 if limits is None else comfortable_grasp_turn(H0, grip, body, limits)
    H = rotation_about(H0[:, 1], turn) @ H0
    return TaskTarget(grip - body.hand_m * H[:, 0], H)


def comfortable_grasp_turn(
    H: FloatArray,
    grip_m: FloatArray,
    body: ArmBody,
    limits: JointLimits,
    *,
    search_rad: float = math.radians(60.0),
    step_rad: float = math.radians(5.0),
) -> float:
    """The hand's turn about its thumb axis v, grip held, leaving the widest swivel range.

    Ties go to the smallest turn; the search covers ±``search_rad`` in ``step_rad`` steps.
    """
    from armik.kinematics.swivel import feasible_width

    best_turn, best_width = 0.0, -1.0
    count = int(round(search_rad / step_rad))
    for k in sorted(range(-count, count + 1), key=abs):
        turn = k * step_rad
        turned = rotation_about(H[:, 1], turn) @ H
        wrist = grip_m - body.hand_m * turned[:, 0]
        width = feasible_width(wrist, turned, body.upper_arm_m, body.forearm_m, limits)
        if width > best_width + 1e-9:
            best_turn, best_width = turn, width
    return best_turn


@dataclass(frozen=True, slots=True)
class SteeringWheel:
    """A wheel in front of the body, body frame, metres.

    Attributes:
        centre_m: Wheel centre (x, y, z); default: in front of the body's midline, below the
            shoulder — a car's wheel as seen from the right shoulder.
        radius_m: Rim radius.
        tilt_rad: Wheel plane tilted back from vertical (the column's rake).
        hand_turn_rad: The hand turned about its thumb axis (the rim tangent) from "fingers
            along the wheel axis"; see ``with_comfortable_grip``.
        grip_angle_rad: Where the hand holds the rim at zero turn, measured in the wheel plane
            from "12 o'clock" towards the right (2 o'clock ≈ 60°).
    """

    centre_m: tuple[float, float, float] = (-0.18, 0.40, -0.20)
    radius_m: float = 0.18
    tilt_rad: float = math.radians(25.0)
    grip_angle_rad: float = math.radians(60.0)
    hand_turn_rad: float = 0.0

    def with_comfortable_grip(self, body: ArmBody, limits: JointLimits) -> SteeringWheel:
        """The same wheel held with the most comfortable grip at zero turn.

        The hand is turned about the rim (its thumb axis) so that the widest feasible swivel
        range is left (``comfortable_grasp_turn``).
        """
        start = self.target(0.0, body)
        grip = start.position_m + body.hand_m * start.R_shoulder_hand[:, 0]
        turn = comfortable_grasp_turn(start.R_shoulder_hand, grip, body, limits)
        return dataclasses.replace(self, hand_turn_rad=self.hand_turn_rad + turn)

    def target(self, turn_rad: float, body: ArmBody) -> TaskTarget:
        """Wrist target with the wheel turned by ``turn`` (> 0 clockwise, as seen by the driver)."""
        centre = np.array(self.centre_m)
        # Wheel axis: pointing back at the driver, tilted: rotate −Y about X by the tilt.
        axis = rotation_about(np.array([1.0, 0.0, 0.0]), -self.tilt_rad) @ np.array([0, -1.0, 0])
        up = np.cross(axis, np.array([1.0, 0.0, 0.0]))
        up = up / np.linalg.norm(up)
        right = np.cross(up, axis)
        angle = self.grip_angle_rad + turn_rad
        radial = math.cos(angle) * up + math.sin(angle) * right
        grip = centre + self.radius_m * radial
        # Hand frame: fingers wrap the rim from behind (u along the wheel axis, away from the
        # driver), thumb along the rim tangent towards 12 o'clock at zero turn.
        u = -axis
        tangent = -math.sin(angle) * up + math.cos(angle) * right
        v = -tangent
        H = rotation_about(v, self.hand_turn_rad) @ np.column_stack([u, v, np.cross(u, v)])
        return TaskTarget(grip - body.hand_m * H[:, 0], H)
