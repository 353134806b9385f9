"""The 7-DOF arm posture, its forward kinematics, and its three outside representations.

A posture is kept as segment frames (derivations.md §1), never as points only, so the elbow axis
stays defined when the arm is straight:

* ``R_shoulder_humerus`` — the humerus frame ``[a_ef, z_h × a_ef, z_h]`` with ``z_h = −e_h`` (the
  upper arm points along ``−z_h``) and ``a_ef`` the elbow flexion axis; identity for the hanging arm
  whose forearm would flex forward;
* elbow flexion φ_ef (0 = straight), forearm pronation ρ (> 0 pronation, 0 = mid-prone),
  wrist flexion and wrist abduction (> 0 flexion, > 0 abduction = radial deviation).

The chain is ``R_forearm = R_humerus · Rx(φ_ef) · Rz(ρ)`` (columns: dorsal, radial = thumb side,
proximal) and ``R_hand' = R_forearm · Ry(wrist_flexion) · Rx(wrist_abduction)``. The hand
frame ``[u, v, w]`` (u = long axis towards the fingers, v = thumb, w = u × v) is that frame with its
columns reordered by the constant ``HAND_FROM_CHAIN``; at the zero posture u = −Z, v = +Y, w = +X.

Representations converted to and from a posture:

* the 7 named joint angles of the rig (``JOINT_NAMES``; shoulder as intrinsic X–Y′–Z″ angles);
* anatomical angles (plane of elevation, elevation, humeral axial rotation as swing–twist from the
  hanging arm, pronation, wrist extension, wrist adduction) — derivations.md §1's conventions;
* a geometric posture: elbow point, wrist point and hand frame (how measured postures come in).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from armik.errors import InputError
from armik.kinematics.body import ArmBody
from armik.kinematics.frames import (
    ORTHONORMAL_TOLERANCE,
    FloatArray,
    check_rotation_matrix,
    finite_point,
    orthonormality_error,
    rot_x,
    rot_y,
    rot_z,
    rotation_about,
    unit,
)

#: The rig's joints, in servo order, with the names used in config, JSON and plots.
JOINT_NAMES: tuple[str, ...] = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_abduction",
)

#: Positive direction of each joint, for the README table and the CLI's help.
JOINT_POSITIVE_DIRECTION: dict[str, str] = {
    "shoulder_flexion": "arm raised forward (rotation about +X of the body frame)",
    "shoulder_abduction": "arm raised sideways, away from the body (about −Y′, after flexion)",
    "shoulder_rotation": "internal rotation: forearm swings towards the belly (about the "
    "humerus axis, pointing up the arm)",
    "elbow_flexion": "elbow bends (0 = straight)",
    "forearm_pronation": "palm turns down / thumb inwards (0 = thumb forward with the arm hanging)",
    "wrist_flexion": "palm side of the hand towards the forearm (0 = neutral)",
    "wrist_abduction": "radial deviation: hand tilts towards the thumb (0 = neutral)",
}

#: Columns of the chain hand frame (derivations.md §1) (dorsal, radial, proximal) → the hand frame
#: (u, v, w) of docs/algorithm.md.
HAND_FROM_CHAIN: FloatArray = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])

# Below this sine the elbow is taken as straight and its axis comes from elsewhere.
_STRAIGHT_SINE = 1e-9


#: No joint angle of a posture lies beyond this (two turns either way), radians: 500 "radians"
#: of elbow flexion are degrees, or a bug.
MAX_JOINT_ANGLE_RAD = 4.0 * math.pi


@dataclass(frozen=True, slots=True, eq=False)
class ArmPosture:
    """One posture of a right arm (a left arm is solved mirrored), radians.

    Attributes:
        R_shoulder_humerus: Humerus frame in the body frame, shape (3, 3) (module docstring).
        elbow_flexion_rad: 0 = straight, > 0 flexed.
        forearm_pronation_rad: > 0 pronation, < 0 supination, 0 = mid-prone.
        wrist_flexion_rad: > 0 flexion (palm side), < 0 extension.
        wrist_abduction_rad: > 0 abduction (radial deviation), < 0 adduction (ulnar deviation).
    """

    R_shoulder_humerus: FloatArray = field(default_factory=lambda: np.eye(3))
    elbow_flexion_rad: float = 0.0
    forearm_pronation_rad: float = 0.0
    wrist_flexion_rad: float = 0.0
    wrist_abduction_rad: float = 0.0

    def __post_init__(self) -> None:
        R = np.asarray(self.R_shoulder_humerus, dtype=float)
        if R.shape != (3, 3) or not np.all(np.isfinite(R)):
            raise InputError("R_shoulder_humerus must be a finite 3×3 rotation matrix")
        error = orthonormality_error(R)
        if error > ORTHONORMAL_TOLERANCE:  # a scale, shear or mirror: no arm, wrong answers
            raise InputError(
                f"R_shoulder_humerus is not a rotation (max |RᵀR − I|, |det − 1| = {error:.2g})"
            )
        object.__setattr__(self, "R_shoulder_humerus", R)
        for name in (
            "elbow_flexion_rad",
            "forearm_pronation_rad",
            "wrist_flexion_rad",
            "wrist_abduction_rad",
        ):
            value = _angle(f"posture {name}", getattr(self, name))
            if not math.isfinite(value) or abs(value) > MAX_JOINT_ANGLE_RAD:
                raise InputError(
                    f"posture {name} is {value}: must be finite and within ±720° "
                    "(radians here: degrees given as radians?)"
                )
            object.__setattr__(self, name, value)

    @classmethod
    def _trusted(
        cls,
        R_shoulder_humerus: FloatArray,
        elbow_flexion_rad: float,
        forearm_pronation_rad: float,
        wrist_flexion_rad: float,
        wrist_abduction_rad: float,
    ) -> ArmPosture:
        """A posture from values already known to be finite floats (the solver's own state).

        Skips ``__post_init__``'s checks, which cost more than a streaming solve's iteration.
        """
        posture = object.__new__(cls)
        object.__setattr__(posture, "R_shoulder_humerus", R_shoulder_humerus)
        object.__setattr__(posture, "elbow_flexion_rad", elbow_flexion_rad)
        object.__setattr__(posture, "forearm_pronation_rad", forearm_pronation_rad)
        object.__setattr__(posture, "wrist_flexion_rad", wrist_flexion_rad)
        object.__setattr__(posture, "wrist_abduction_rad", wrist_abduction_rad)
        return posture

    @property
    def upper_arm_direction(self) -> FloatArray:
        """Unit vector S → E, shape (3,)."""
        return -self.R_shoulder_humerus[:, 2]

    @property
    def elbow_axis(self) -> FloatArray:
        """The elbow flexion axis a_ef, shape (3,)."""
        return self.R_shoulder_humerus[:, 0]

    def R_shoulder_forearm(self) -> FloatArray:
        """Forearm frame (dorsal, radial, proximal), shape (3, 3)."""
        return (
            self.R_shoulder_humerus
            @ rot_x(self.elbow_flexion_rad)
            @ rot_z(self.forearm_pronation_rad)
        )

    def R_shoulder_hand(self) -> FloatArray:
        """Hand frame ``[u, v, w]`` (docs/algorithm.md) in the body frame, shape (3, 3)."""
        return (
            self.R_shoulder_forearm()
            @ rot_y(self.wrist_flexion_rad)
            @ rot_x(self.wrist_abduction_rad)
            @ HAND_FROM_CHAIN
        )


@dataclass(frozen=True, slots=True, eq=False)
class ArmPoints:
    """Joint centres and hand frame of a posture, body frame, metres.

    Attributes:
        shoulder: S, shape (3,) (the origin).
        elbow: E, shape (3,).
        wrist: W, shape (3,) — the IK position target.
        R_shoulder_hand: Hand frame ``[u, v, w]``, shape (3, 3).
        grip: The grip centre W + hand length · u, shape (3,).
    """

    shoulder: FloatArray
    elbow: FloatArray
    wrist: FloatArray
    R_shoulder_hand: FloatArray
    grip: FloatArray


def forward_kinematics(posture: ArmPosture, body: ArmBody) -> ArmPoints:
    """Shoulder, elbow and wrist centres and the hand frame of a posture."""
    R_h = posture.R_shoulder_humerus
    elbow = body.upper_arm_m * posture.upper_arm_direction
    forearm_direction = -(R_h @ rot_x(posture.elbow_flexion_rad))[:, 2]
    wrist = elbow + body.forearm_m * forearm_direction
    R_hand = posture.R_shoulder_hand()
    return ArmPoints(np.zeros(3), elbow, wrist, R_hand, wrist + body.hand_m * R_hand[:, 0])


# --- rig joint angles -------------------------------------------------------------------------


def joints_from_posture(posture: ArmPosture) -> dict[str, float]:
    """The 7 named joint angles (rad) of a posture, in ``JOINT_NAMES`` order.

    The shoulder is split as ``R_humerus = Rx(flexion) · Ry(−abduction) · Rz(rotation)``; at the
    gimbal singularity (abduction ±90°) flexion is set to 0 and rotation takes the rest.
    """
    r00, r01, r02, r10, r11, r12, _, _, r22 = posture.R_shoulder_humerus.ravel().tolist()
    sin_b = max(-1.0, min(1.0, r02))
    cos_b = math.hypot(r00, r01)
    if cos_b > _STRAIGHT_SINE:
        flexion = math.atan2(-r12, r22)
        rotation = math.atan2(-r01, r00)
    else:
        flexion = 0.0
        rotation = math.atan2(r10, r11)
    return {
        "shoulder_flexion": flexion,
        "shoulder_abduction": -math.atan2(sin_b, cos_b),
        "shoulder_rotation": rotation,
        "elbow_flexion": posture.elbow_flexion_rad,
        "forearm_pronation": posture.forearm_pronation_rad,
        "wrist_flexion": posture.wrist_flexion_rad,
        "wrist_abduction": posture.wrist_abduction_rad,
    }


def posture_from_joints(joints: Mapping[str, float]) -> ArmPosture:
    """The posture of 7 named joint angles (rad); missing names are taken as 0.

    Raises:
        InputError: An unknown joint name or a non-finite value.
    """
    unknown = set(joints) - set(JOINT_NAMES)
    if unknown:
        raise InputError(
            f"unknown joint name(s) {sorted(unknown)}; expected some of {list(JOINT_NAMES)}"
        )
    q = {name: _angle(f"joint {name}", joints.get(name, 0.0)) for name in JOINT_NAMES}
    bad = [name for name, value in q.items() if not math.isfinite(value)]
    if bad:
        raise InputError(f"joint angle(s) {bad} not finite")
    R_h = (
        rot_x(q["shoulder_flexion"])
        @ rot_y(-q["shoulder_abduction"])
        @ rot_z(q["shoulder_rotation"])
    )
    return ArmPosture(
        R_h,
        q["elbow_flexion"],
        q["forearm_pronation"],
        q["wrist_flexion"],
        q["wrist_abduction"],
    )


def _angle(what: str, given: object) -> float:
    """A joint angle as a float; a string or a bool is refused, not read as a number.

    Raises:
        InputError: ``given`` is not a real number.
    """
    if isinstance(given, numbers.Real) and not isinstance(given, bool):
        return float(given)
    if isinstance(given, np.ndarray) and given.ndim == 0 and given.dtype.kind in "iuf":
        return float(given)
    raise InputError(f"{what} must be a number (radians), got {given!r}")


# --- anatomical angles ------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class AnatomicalAngles:
    """Clinical angles of a posture (derivations.md §1), radians.

    Attributes:
        plane_of_elevation_rad: φ = atan2(e_h·Y, e_h·X): 0 = abduction plane, +π/2 = flexion
            plane (forward), −π/2 = extension (backward), ±π = across the body.
        elevation_rad: θ = angle of the upper arm from hanging (0 = hanging, π/2 = horizontal).
        axial_rotation_rad: τ, humeral rotation relative to the hanging arm by swing–twist;
            > 0 internal.
        elbow_flexion_rad: 0 = straight.
        pronation_rad: ρ, > 0 pronation.
        wrist_extension_rad: t_f of derivations.md §1, > 0 extension (= −wrist_flexion).
        wrist_adduction_rad: t_a of derivations.md §1, > 0 ulnar deviation (= −wrist_abduction).
    """

    plane_of_elevation_rad: float
    elevation_rad: float
    axial_rotation_rad: float
    elbow_flexion_rad: float
    pronation_rad: float
    wrist_extension_rad: float
    wrist_adduction_rad: float


def swing_rotation(plane_of_elevation_rad: float, elevation_rad: float) -> FloatArray:
    """The minimal rotation taking the hanging direction −Z to the upper-arm direction."""
    phi = plane_of_elevation_rad
    return rotation_about(np.array([math.sin(phi), -math.cos(phi), 0.0]), elevation_rad)


def shoulder_angles(R_shoulder_humerus: FloatArray) -> tuple[float, float, float]:
    """(plane of elevation, elevation, axial rotation) of a humerus frame, radians."""
    e_h = -R_shoulder_humerus[:, 2]
    # atan2, not acos: acos loses angles below ~1e-8 rad next to the hanging arm.
    elevation = math.atan2(math.hypot(float(e_h[0]), float(e_h[1])), -float(e_h[2]))
    plane = math.atan2(float(e_h[1]), float(e_h[0]))
    twist = swing_rotation(plane, elevation).T @ R_shoulder_humerus
    return plane, elevation, math.atan2(float(twist[1, 0]), float(twist[0, 0]))


def anatomical_from_posture(posture: ArmPosture) -> AnatomicalAngles:
    """Clinical angles of a posture (derivations.md §1)."""
    plane, elevation, axial = shoulder_angles(posture.R_shoulder_humerus)
    return AnatomicalAngles(
        plane_of_elevation_rad=plane,
        elevation_rad=elevation,
        axial_rotation_rad=axial,
        elbow_flexion_rad=posture.elbow_flexion_rad,
        pronation_rad=posture.forearm_pronation_rad,
        wrist_extension_rad=-posture.wrist_flexion_rad,
        wrist_adduction_rad=-posture.wrist_abduction_rad,
    )


def posture_from_anatomical(angles: AnatomicalAngles) -> ArmPosture:
    """The posture of a set of clinical angles (derivations.md §1)."""
    R_h = swing_rotation(angles.plane_of_elevation_rad, angles.elevation_rad) @ rot_z(
        angles.axial_rotation_rad
    )
    return ArmPosture(
        R_h,
        angles.elbow_flexion_rad,
        angles.pronation_rad,
        -angles.wrist_extension_rad,
        -angles.wrist_adduction_rad,
    )


# --- geometric posture ------------------------------------------------------------------------


def distal_angles(
    R_shoulder_humerus: FloatArray, elbow_flexion_rad: float, R_shoulder_hand: FloatArray
) -> tuple[float, float, float]:
    """(pronation, wrist flexion, wrist abduction) that put the hand at ``R_shoulder_hand``.

    ``M = (R_h Rx(φ_ef))ᵀ H' = Rz(ρ) Ry(wrist_flexion) Rx(wrist_abduction)`` (derivations.md §1),
    singular only at wrist flexion ±90°, far outside the wrist limits.
    """
    M = (R_shoulder_humerus @ rot_x(elbow_flexion_rad)).T @ R_shoulder_hand @ HAND_FROM_CHAIN.T
    pronation = math.atan2(float(M[1, 0]), float(M[0, 0]))
    wrist_flexion = math.asin(max(-1.0, min(1.0, -float(M[2, 0]))))
    wrist_abduction = math.atan2(float(M[2, 1]), float(M[2, 2]))
    return pronation, wrist_flexion, wrist_abduction


def humerus_frame(upper_arm_direction: FloatArray, elbow_axis: FloatArray) -> FloatArray:
    """``[a_ef, z_h × a_ef, z_h]`` with ``z_h = −e_h``; ``elbow_axis`` is made ⟂ to ``e_h``."""
    z_h = -unit(upper_arm_direction)
    a_ef = unit(elbow_axis - float(elbow_axis @ z_h) * z_h)
    return np.column_stack([a_ef, np.cross(z_h, a_ef), z_h])


def posture_from_points(
    elbow: FloatArray, wrist: FloatArray, R_shoulder_hand: FloatArray
) -> ArmPosture:
    """The posture whose elbow, wrist and hand frame are given (body frame, shoulder at 0).

    Segment lengths are not checked against a body: the directions define the posture, and
    ``forward_kinematics`` with ``ArmBody(|E|, |W − E|)`` reproduces the points. For a straight
    arm the elbow axis is undefined by the points; it is then taken as the hand's dorsal
    direction (``w``) made perpendicular to the arm, i.e. pronation absorbs no twist.

    Raises:
        InputError: A point that is not 3 finite numbers, a hand frame that is not a rotation,
            the elbow at the shoulder or the wrist at the elbow.
    """
    E, W = finite_point(elbow, "elbow"), finite_point(wrist, "wrist")
    H = check_rotation_matrix(R_shoulder_hand, "hand frame")
    if float(E @ E) < 1e-12 or float((W - E) @ (W - E)) < 1e-12:
        raise InputError("elbow and wrist must be distinct from the shoulder and each other")
    e_h = unit(E)
    forearm = unit(W - E)
    normal = np.cross(e_h, forearm)
    sine = math.sqrt(float(normal @ normal))
    flexion = math.atan2(sine, float(e_h @ forearm))
    if sine > _STRAIGHT_SINE:
        axis = normal / sine
    else:
        axis = H[:, 2] - float(H[:, 2] @ e_h) * e_h
        if float(axis @ axis) < 1e-12:  # hand at 90° to a straight arm: any perpendicular
            axis = np.cross(e_h, np.array([0.0, 0.0, 1.0]) if abs(e_h[2]) < 0.9 else np.eye(3)[0])
    R_h = humerus_frame(e_h, axis)
    return ArmPosture(R_h, flexion, *distal_angles(R_h, flexion, H))


def rest_posture() -> ArmPosture:
    """The zero posture (docs/algorithm.md): arm hanging, elbow straight, thumb forward."""
    return ArmPosture()
