"""Built-in hand motions: functions of time giving a ``HandPose`` in the body frame.

Body frame (docs/algorithm.md): origin at the right shoulder centre, X lateral, Y anterior, Z up,
metres; the hand frame columns are u (wrist → fingertips), v (thumb, the axis of a cylinder held in
a power grip), w = u × v. Every motion takes an ``ArmBody`` (default: upper arm 0.30 m, forearm
0.27 m, hand 0.08 m) and keeps the wrist comfortably inside reach: ``|W| ≤ 0.5 m`` for the default
arm and never near straight up — except the rest pose, which is the zero posture (arm hanging
straight, ``|W| = L1 + L2``) because the paper's trials start there.

- ``cylinder_reach``: Wang 1999 §3. A cylinder at shoulder level in front of the shoulder at about
  50 % of the upper-limb length; the wrist target is ``(0, 0.5 (L1 + L2 + hand), 0)``. Five
  trials, one per orientation 0, 45, 90, 135, 180° in the frontal (X–Z) plane, each from the rest
  pose and back to it, as in the experiment. At 0° the cylinder is vertical with the thumb up
  (u = +Y, v = +Z, w = +X); the angle α turns the thumb about the anterior axis towards the
  midline (−X), the pronation direction of a right arm, which the paper reports is preferred:
  ``H(α) = R_Y(−α) H(0)``; at 180° the thumb points down. (The paper does not state the sense of
  rotation; this is our reading.)
- ``steering_wheel``: Wang 1999 §4, Fig. 4. A 0.18 m radius wheel centred 0.18 m medial, 0.32 m in
  front of and 0.17 m below the shoulder, its plane tilted 25° from vertical (top away from the
  driver, as in a car). The hand grips the rim at 3 o'clock, thumb along the rim towards 12 o'clock,
  fingers through the wheel; wheel turns 0 → +90° (counter-clockwise as the driver sees it) → 0 →
  −90° → 0, and the hand frame and the wrist follow the rim rigidly.
- ``figure8``: a lemniscate of Gerono in the frontal plane 0.35 m in front of the shoulder
  (0.24 m wide, 0.12 m high), hand pointing forward and a little down, with a gently varying
  yaw, pitch and roll (≤ 0.3 rad); periodic (8 s).

Transitions use the minimum-jerk profile ``10τ³ − 15τ⁴ + 6τ⁵`` (zero velocity and acceleration
at both ends), so the targets are C² in time. Positions of the wheel and the figure eight scale
with ``body.reach_m / 0.57``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import TypeAlias

import numpy as np
from armik_hardware.joint_move import min_jerk
from numpy.typing import NDArray

from armik.config import default_limits
from armik.kinematics.body import ArmBody
from armik.kinematics.frames import rot_x, rot_y, rot_z, rotation_about
from armik.kinematics.posture import (
    JOINT_NAMES,
    forward_kinematics,
    joints_from_posture,
    posture_from_joints,
)
from armik.kinematics.solver import HandTarget, solve
from armik.kinematics.swivel import feasible_width
from armik.kinematics.tasks import cylinder_hand_frame, cylinder_target
from armik.teleop.pose import HandPose

FloatArray = NDArray[np.float64]
MotionFn: TypeAlias = Callable[[float, ArmBody], HandPose]

DEFAULT_BODY = ArmBody()

#: Hand frame of the zero posture (arm hanging, thumb forward): u = −Z, v = +Y, w = +X.
H_REST: FloatArray = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
#: Hand frame of a forward reach with the thumb up: u = +Y, v = +Z, w = +X.
H_FORWARD: FloatArray = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])

CYLINDER_ANGLES_DEG = (0.0, 45.0, 90.0, 135.0, 180.0)
# One trial: wait at rest, reach, hold the grasp, return.
_CYL_REST_S, _CYL_REACH_S, _CYL_HOLD_S, _CYL_RETURN_S = 0.5, 2.6, 1.0, 2.6
_CYL_TRIAL_S = _CYL_REST_S + _CYL_REACH_S + _CYL_HOLD_S + _CYL_RETURN_S

WHEEL_CENTRE_M = (-0.18, 0.32, -0.17)
WHEEL_RADIUS_M = 0.18
WHEEL_TILT_RAD = math.radians(25.0)
#: (time s, wheel angle rad) knots; consecutive equal values are holds.
#: The right hand at 3 o'clock turns the wheel clockwise (down): a quarter turn, back, an eighth,
#: back — the direction in which a right arm can hold the rim inside its joint limits.
_WHEEL_KNOTS = (
    (0.0, 0.0),
    (0.5, 0.0),
    (2.5, -math.pi / 2),
    (3.0, -math.pi / 2),
    (5.0, 0.0),
    (5.5, 0.0),
    (7.5, -math.pi / 4),
    (8.0, -math.pi / 4),
    (10.0, 0.0),
    (10.5, 0.0),
)

FIGURE8_CENTRE_M = (0.05, 0.35, -0.15)
FIGURE8_HALF_WIDTH_M = 0.12
FIGURE8_HALF_HEIGHT_M = 0.06
FIGURE8_PERIOD_S = 8.0


def _knot_value(t_s: float, knots: tuple[tuple[float, float], ...]) -> float:
    """Minimum-jerk interpolation between (time, value) knots, held outside them."""
    if t_s <= knots[0][0]:
        return knots[0][1]
    for (t0, v0), (t1, v1) in zip(knots, knots[1:], strict=False):
        if t_s <= t1:
            return v0 + (v1 - v0) * min_jerk((t_s - t0) / (t1 - t0))
    return knots[-1][1]


def _scale(body: ArmBody) -> float:
    return body.reach_m / DEFAULT_BODY.reach_m


def rest_pose(body: ArmBody = DEFAULT_BODY, t_s: float = 0.0) -> HandPose:
    """The hand pose of the zero posture: wrist at (0, 0, −(L1 + L2)), u = −Z, v = +Y, w = +X."""
    return HandPose(t_s, np.array([0.0, 0.0, -body.reach_m]), H_REST)


def cylinder_orientation(angle_rad: float) -> FloatArray:
    """Hand frame grasping the cylinder at ``angle_rad`` (fingers ahead), shape (3, 3)."""
    return cylinder_hand_frame(angle_rad)


@lru_cache(maxsize=8)
def _comfortable_wheel_turn(body: ArmBody) -> float:
    """The hand's turn about the rim that the arm can hold over the whole motion.

    It maximises the narrowest feasible swivel range over the wheel angles the motion visits
    (shipped limits; computed once per body).
    """
    limits = default_limits()
    centre = _scale(body) * np.array(WHEEL_CENTRE_M)
    angles = np.linspace(min(v for _, v in _WHEEL_KNOTS), max(v for _, v in _WHEEL_KNOTS), 7)
    best_turn, best_width = 0.0, -1.0
    for turn_deg in sorted(range(-60, 61, 5), key=abs):
        H0, grip = _wheel_grip(body, math.radians(turn_deg))  # noqa: N806
        narrowest = math.inf
        for angle in angles:
            R = rotation_about(wheel_axis(), float(angle))  # noqa: N806
            wrist = centre + R @ (grip - body.hand_m * H0[:, 0] - centre)
            width = feasible_width(wrist, R @ H0, body.upper_arm_m, body.forearm_m, limits)
            narrowest = min(narrowest, width)
        if narrowest > best_width + 1e-9:
            best_turn, best_width = math.radians(turn_deg), narrowest
    return best_turn


def cylinder_hold_times_s() -> tuple[float, ...]:
    """The middle of each grasp hold of ``cylinder_reach``, one per ``CYLINDER_ANGLES_DEG``."""
    mid = _CYL_REST_S + _CYL_REACH_S + 0.5 * _CYL_HOLD_S
    return tuple(k * _CYL_TRIAL_S + mid for k in range(len(CYLINDER_ANGLES_DEG)))


def cylinder_reach(t_s: float, body: ArmBody = DEFAULT_BODY) -> HandPose:
    """Wang 1999 §3: rest → grasp at 0° → rest → … → grasp at 180° → rest (see module doc)."""
    trial = int(max(t_s, 0.0) // _CYL_TRIAL_S)
    if trial >= len(CYLINDER_ANGLES_DEG):
        return rest_pose(body, t_s)
    local = max(t_s, 0.0) - trial * _CYL_TRIAL_S
    s = _knot_value(
        local,
        (
            (_CYL_REST_S, 0.0),
            (_CYL_REST_S + _CYL_REACH_S, 1.0),
            (_CYL_REST_S + _CYL_REACH_S + _CYL_HOLD_S, 1.0),
            (_CYL_TRIAL_S, 0.0),
        ),
    )
    # The hand follows the arm, not a straight line: joint angles blend from rest (all zero) to
    # the grasp posture the IK predicts, so every pose on the way is one the arm can take.
    joints = _cylinder_grasp_joints(body)[trial]
    posture = posture_from_joints(
        {name: s * angle for name, angle in zip(JOINT_NAMES, joints, strict=True)}
    )
    points = forward_kinematics(posture, body)
    return HandPose(t_s, points.wrist, points.R_shoulder_hand)


@lru_cache(maxsize=8)
def _cylinder_grasp_joints(body: ArmBody) -> tuple[tuple[float, ...], ...]:
    """The predicted (optimisation, from rest) grasp posture of each cylinder angle, as joints."""
    limits = default_limits()
    grasps = []
    for angle in CYLINDER_ANGLES_DEG:
        grasp = cylinder_target(math.radians(angle), body, limits=limits)  # comfortable turn
        target = HandTarget(grasp.position_m, grasp.R_shoulder_hand)
        result = solve(target, None, body=body, limits=limits)
        joints = joints_from_posture(result.posture)
        grasps.append(tuple(joints[name] for name in JOINT_NAMES))
    return tuple(grasps)


def wheel_axis() -> FloatArray:
    """Unit normal of the wheel plane, pointing towards the driver (back and up), shape (3,)."""
    return np.array([0.0, -math.cos(WHEEL_TILT_RAD), math.sin(WHEEL_TILT_RAD)])


def wheel_angle_rad(t_s: float) -> float:
    """Wheel rotation of ``steering_wheel`` at ``t_s``, radians (positive: counter-clockwise)."""
    return _knot_value(t_s, _WHEEL_KNOTS)


def _wheel_grip(body: ArmBody, hand_turn_rad: float) -> tuple[FloatArray, FloatArray]:
    """Hand frame and grip centre at zero wheel angle (3 o'clock), thumb along the rim.

    The hand is turned by ``hand_turn_rad`` about the thumb (the rim tangent) from "fingers
    through the wheel".
    """
    centre = _scale(body) * np.array(WHEEL_CENTRE_M)
    up_in_plane = np.array([0.0, math.sin(WHEEL_TILT_RAD), math.cos(WHEEL_TILT_RAD)])
    u = -wheel_axis()  # fingers through the wheel
    H0 = np.column_stack([u, up_in_plane, np.cross(u, up_in_plane)])  # noqa: N806
    grip = centre + _scale(body) * WHEEL_RADIUS_M * np.array([1.0, 0.0, 0.0])
    return rotation_about(up_in_plane, hand_turn_rad) @ H0, grip


def steering_wheel(t_s: float, body: ArmBody = DEFAULT_BODY) -> HandPose:
    """Wang 1999 §4: the hand fixed on a steering-wheel rim, turning it (see module doc).

    The grip is the most comfortable turn of the hand about the rim at 3 o'clock.
    """
    centre = _scale(body) * np.array(WHEEL_CENTRE_M)
    H0, grip = _wheel_grip(body, _comfortable_wheel_turn(body))  # noqa: N806
    wrist = grip - body.hand_m * H0[:, 0]
    turn = rotation_about(wheel_axis(), wheel_angle_rad(t_s))
    return HandPose(t_s, centre + turn @ (wrist - centre), turn @ H0)


def figure_eight(t_s: float, body: ArmBody = DEFAULT_BODY) -> HandPose:
    """A smooth periodic figure eight in front of the shoulder (see module doc)."""
    scale = _scale(body)
    phase = 2.0 * math.pi * t_s / FIGURE8_PERIOD_S
    offset = np.array(
        [
            FIGURE8_HALF_WIDTH_M * math.sin(phase),
            0.0,
            FIGURE8_HALF_HEIGHT_M * math.sin(2.0 * phase),
        ]
    )
    position = scale * (np.array(FIGURE8_CENTRE_M) + offset)
    yaw = 0.15 * math.sin(phase)
    pitch = 0.20 + 0.10 * math.sin(2.0 * phase)  # fingers along the forearm, slightly up
    roll = -0.30 * math.sin(phase)
    R_body_hand = rot_z(yaw) @ rot_x(pitch) @ rot_y(roll) @ H_FORWARD  # noqa: N806
    return HandPose(t_s, position, R_body_hand)


@dataclass(frozen=True, slots=True)
class Motion:
    """A named built-in motion.

    Attributes:
        name: Registry key, as in ``motion:NAME``.
        duration_s: Length of one run (one period for a periodic motion), seconds.
        pose_fn: ``(t_s, body) -> HandPose`` in the body frame; defined for every ``t_s``
            (held at the ends, or repeating if periodic).
        periodic: The motion repeats with period ``duration_s``.
        description: One line for ``--help`` and the demo.
    """

    name: str
    duration_s: float
    pose_fn: MotionFn
    periodic: bool
    description: str

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"motion {self.name!r}: duration_s must be positive")

    def pose_at(self, t_s: float, body: ArmBody = DEFAULT_BODY) -> HandPose:
        """The body-frame hand pose at ``t_s`` seconds from the motion's start."""
        return self.pose_fn(t_s, body)


MOTIONS: dict[str, Motion] = {
    motion.name: motion
    for motion in (
        Motion(
            "cylinder_reach",
            len(CYLINDER_ANGLES_DEG) * _CYL_TRIAL_S + _CYL_REST_S,
            cylinder_reach,
            False,
            "Wang 1999 §3: grasp a shoulder-level cylinder at 0/45/90/135/180° from rest",
        ),
        Motion(
            "steering_wheel",
            _WHEEL_KNOTS[-1][0],
            steering_wheel,
            False,
            "Wang 1999 §4: hand on a steering-wheel rim, turning ±90° and back",
        ),
        Motion(
            "figure8",
            FIGURE8_PERIOD_S,
            figure_eight,
            True,
            "a figure eight in front of the shoulder with a gently varying orientation",
        ),
    )
}


def with_lead_in(motion: Motion, lead_in_s: float) -> Motion:
    """The motion held at its first pose for ``lead_in_s`` before it starts.

    The demo uses it so the start-up alignment finishes before the hand begins to move.
    """

    def pose_fn(t_s: float, body: ArmBody) -> HandPose:
        pose = motion.pose_at(max(0.0, t_s - lead_in_s), body)
        return HandPose(t_s, pose.position_m, pose.R_body_hand, pose.enabled)

    return Motion(
        motion.name,
        motion.duration_s + lead_in_s,
        pose_fn,
        False,
        motion.description,
    )
