"""A generic damped-least-squares IK on the same arm, for comparison (no behaviour).

This is what a robotics library would do with the 7 rig joints: iterate
``Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`` on the 6-D pose error and clamp every joint to a box. Boxes cannot
express the shoulder cone, the coupled axial-rotation range or the wrist ellipse, so its answers
reach the hand but can leave the human limits — which is the point of showing it next to armik.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armik.kinematics.body import ArmBody
from armik.kinematics.frames import FloatArray, rot_x, rot_y, rot_z, rotvec_from_matrix
from armik.kinematics.posture import (
    HAND_FROM_CHAIN,
    JOINT_NAMES,
    ArmPosture,
    joints_from_posture,
    posture_from_joints,
)

#: Joint boxes (rad) in the rig's joint angles: the axis-aligned hull of Wang's (1998) limits,
#: the shoulder-rotation range before the overhead rows and the wrist ellipse before its fit to
#: the measured data (docs/joint_limits.md), so narrower than the shipped limits' hull at the
#: wrist (flexion -52.9..70.5° against -77..84°) and in rotation. The validation keeps them:
#: with the shipped hull its DLS baseline reaches 18 more cup grasps inside the boxes, and its
#: mean elbow error there moves from 50.6 to 51.7 mm (docs/validation.md).
DLS_JOINT_BOXES: dict[str, tuple[float, float]] = {
    "shoulder_flexion": (math.radians(-60.0), math.radians(180.0)),
    "shoulder_abduction": (math.radians(-30.0), math.radians(180.0)),
    "shoulder_rotation": (math.radians(-95.0), math.radians(80.0)),
    "elbow_flexion": (0.0, math.radians(142.0)),
    "forearm_pronation": (math.radians(-90.0), math.radians(80.0)),
    "wrist_flexion": (math.radians(-52.9), math.radians(70.5)),
    "wrist_abduction": (math.radians(-31.7), math.radians(20.5)),
}


@dataclass(frozen=True, slots=True)
class DLSParameters:
    """Tunables of the baseline: damping λ, iteration cap, tolerances, step cap.

    Attributes:
        damping: λ of ``J Jᵀ + λ² I`` (the 6-D error mixes metres and radians).
        max_iterations: Most steps taken before giving up.
        position_tolerance_m: Largest wrist-centre error of a converged answer.
        orientation_tolerance_rad: Largest hand-frame angle error of a converged answer.
        max_step_rad: Largest joint change in one step; a longer step is scaled down whole.
    """

    damping: float = 0.05
    max_iterations: int = 200
    position_tolerance_m: float = 0.001
    orientation_tolerance_rad: float = math.radians(0.5)
    max_step_rad: float = math.radians(10.0)


@dataclass(frozen=True, slots=True, eq=False)
class DLSResult:
    """The baseline's answer: posture, iterations and final errors.

    Attributes:
        posture: The last posture, every joint inside its ``DLS_JOINT_BOXES`` box (not
            necessarily inside the human limits).
        converged: Both errors within the tolerances.
        iterations: Steps taken (0: the start already met the tolerances).
        position_error_m: Final wrist-centre distance to the target.
        orientation_error_rad: Final angle between the reached and the target hand frame.
    """

    posture: ArmPosture
    converged: bool
    iterations: int
    position_error_m: float
    orientation_error_rad: float


def _pose_and_jacobian(q: FloatArray, body: ArmBody) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Wrist (3,), hand frame (3, 3) and the 6×7 geometric Jacobian at joint vector q."""
    R1 = rot_x(q[0])
    R2 = R1 @ rot_y(-q[1])
    R_h = R2 @ rot_z(q[2])
    R_e = R_h @ rot_x(q[3])
    R_f = R_e @ rot_z(q[4])
    R_w = R_f @ rot_y(q[5])
    H = R_w @ rot_x(q[6])
    elbow = -body.upper_arm_m * R_h[:, 2]
    wrist = elbow - body.forearm_m * R_e[:, 2]
    axes = np.column_stack(
        [
            np.array([1.0, 0.0, 0.0]),
            -R1[:, 1],
            R2[:, 2],
            R_h[:, 0],
            R_f[:, 2],
            R_f[:, 1],
            R_w[:, 0],
        ]
    )
    J = np.zeros((6, 7))
    J[:3, :3] = np.cross(axes[:, :3].T, wrist).T
    J[:3, 3] = np.cross(axes[:, 3], wrist - elbow)
    J[3:, :] = axes
    return wrist, H, J


def solve_dls(
    position_m: FloatArray,
    R_shoulder_hand: FloatArray,
    start: ArmPosture,
    body: ArmBody,
    params: DLSParameters | None = None,
) -> DLSResult:
    """Damped least squares from ``start`` to the hand pose, joints clamped to boxes."""
    params = params or DLSParameters()
    H_target = R_shoulder_hand @ HAND_FROM_CHAIN.T
    low = np.array([DLS_JOINT_BOXES[name][0] for name in JOINT_NAMES])
    high = np.array([DLS_JOINT_BOXES[name][1] for name in JOINT_NAMES])
    start_joints = joints_from_posture(start)
    q = np.clip(np.array([start_joints[name] for name in JOINT_NAMES]), low, high)
    damping2 = params.damping**2
    position_error = orientation_error = math.inf
    for iteration in range(params.max_iterations + 1):
        wrist, H, J = _pose_and_jacobian(q, body)
        error_p = position_m - wrist
        error_o = rotvec_from_matrix(H_target @ H.T)
        position_error = float(np.linalg.norm(error_p))
        orientation_error = float(np.linalg.norm(error_o))
        if (
            position_error <= params.position_tolerance_m
            and orientation_error <= params.orientation_tolerance_rad
        ):
            break
        if iteration == params.max_iterations:
            break
        error = np.concatenate([error_p, error_o])
        step = J.T @ np.linalg.solve(J @ J.T + damping2 * np.eye(6), error)
        largest = float(np.abs(step).max())
        if largest > params.max_step_rad:
            step *= params.max_step_rad / largest
        q = np.clip(q + step, low, high)
    converged = (
        position_error <= params.position_tolerance_m
        and orientation_error <= params.orientation_tolerance_rad
    )
    posture = posture_from_joints(dict(zip(JOINT_NAMES, q.tolist(), strict=True)))
    return DLSResult(posture, converged, iteration, position_error, orientation_error)
