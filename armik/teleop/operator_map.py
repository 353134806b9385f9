"""Operator → body mapping (the rig's ``[operator]`` table) and the clutch.

Mapping, applied to a pose ``(p, R)`` in the operator's frame (``p`` metres, ``R`` the hand frame)::

    p_body = offset_m + scale · R_body_operator · mirror(p)
    R_body = R_body_operator · mirror(R)

``mirror`` (when on) negates X in the operator frame, turning a left hand into a right hand (or a
mirrored operator into the body frame the solver expects). Positions mirror as points; a hand
frame mirrors with ``armik.kinematics.frames.mirror_hand_frame`` (u and v as directions, then
``w = u × v``), which keeps det = +1. Plain conjugation ``M R M`` would keep det = +1 too but
reverse u: a hanging left hand (u = −Z) would come out pointing up. ``scale`` multiplies
translation only, never rotation (docs/teleop.md, 'The chain'). The rig table::

    [operator]
    rotation_matrix = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]   # rows; body ← operator
    offset_m = [0.0, 0.0, 0.0]
    scale = 1.0
    mirror = false
    engage = "absolute"   # or "relative"

All keys optional (identity by default). A rotation matrix, not a quaternion or angles, because
the usual content is an axis swap (e.g. Y-up trackers: ``[[1,0,0],[0,0,-1],[0,1,0]]``), which reads
directly as a matrix and has no order ambiguity.

``Clutch`` implements relative motion from a captured reference (docs/teleop.md, 'The chain'):
while engaged, the body target is the target held at disengage moved by the operator's motion
since engagement, both expressed in the body frame::

    p_target = p_held + (p_now − p_engage)
    R_target = (R_now R_engageᵀ) R_held

so on every re-engage the target starts exactly where it was held (no jump), and moving the hand
right moves the target right however the hand was re-gripped. A measured elbow (a hint of the
swivel) is carried to the target's shoulder–wrist axis at the same swivel from the lowest elbow
as about the operator's own (``carried_elbow``): shifted with the hand, it would name another
swivel, by 9° (median) to 141° for offsets of 5–20 cm.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from armik.errors import ConfigError, InputError, check_known_keys
from armik.kinematics.frames import (
    ORTHONORMAL_TOLERANCE,
    mirror_hand_frame,
    mirror_point,
    orthonormality_error,
)
from armik.kinematics.swivel_prior import swivel_frame
from armik.teleop.pose import HandPose, matrix_from_rows, position_from_message

FloatArray = NDArray[np.float64]

OPERATOR_KEYS = ("rotation_matrix", "offset_m", "scale", "mirror", "engage")
#: ``absolute``: the first engagement goes where the mapped pose is (the loop aligns the arm to
#: it). ``relative``: from the first engagement on, the operator's motion moves the arm's hand
#: from where it is, as on every re-engage; a wrong offset then cannot leave the arm waiting.
ENGAGE_MODES = ("absolute", "relative")


@dataclass(frozen=True, slots=True, eq=False)
class OperatorMap:
    """The rig's operator → body mapping (module docstring); identity by default.

    Attributes:
        R_body_operator: Rotation taking operator-frame vectors to body-frame vectors, (3, 3).
        offset_m: Body-frame position of the operator frame's origin, metres, shape (3,).
        scale: Translation scale (body metres per operator metre), > 0.
        mirror: Negate the operator's X (a left arm or a mirrored operator).
        engage: ``absolute`` or ``relative`` (``ENGAGE_MODES``): how the first engagement starts.

    Raises:
        ConfigError: Not a rotation, a non-finite offset, a scale that is not positive, or an
            unknown engage mode.
    """

    R_body_operator: FloatArray = field(default_factory=lambda: np.eye(3))
    offset_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    scale: float = 1.0
    mirror: bool = False
    engage: str = "absolute"

    def __post_init__(self) -> None:
        rotation = np.array(self.R_body_operator, dtype=np.float64)
        offset = np.array(self.offset_m, dtype=np.float64)
        if rotation.shape != (3, 3) or not np.all(np.isfinite(rotation)):
            raise ConfigError.of_key("operator.rotation_matrix", ": must be a finite 3×3 matrix")
        if orthonormality_error(rotation) > ORTHONORMAL_TOLERANCE:
            raise ConfigError.of_key(
                "operator.rotation_matrix", ": not a rotation (orthonormal, det +1)"
            )
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ConfigError.of_key("operator.offset_m", ": must be 3 finite numbers (metres)")
        if isinstance(self.scale, bool) or not (math.isfinite(self.scale) and self.scale > 0.0):
            raise ConfigError.of_key(
                "operator.scale", f" = {self.scale!r}: must be a positive number"
            )
        if self.engage not in ENGAGE_MODES:
            raise ConfigError.of_key("operator.engage", f" = {self.engage!r}: absolute or relative")
        rotation.flags.writeable = False
        offset.flags.writeable = False
        object.__setattr__(self, "R_body_operator", rotation)
        object.__setattr__(self, "offset_m", offset)
        object.__setattr__(self, "scale", float(self.scale))

    @classmethod
    def from_table(cls, table: Mapping[str, object]) -> OperatorMap:
        """Build the mapping from a rig's ``[operator]`` table (a TOML-decoded dict).

        Raises:
            ConfigError: An unknown key, or a value of the wrong type or out of range.
        """
        check_known_keys("operator", table, OPERATOR_KEYS)
        rotation: FloatArray = np.eye(3)
        offset: FloatArray = np.zeros(3)
        key = "operator.rotation_matrix"
        try:
            if "rotation_matrix" in table:
                rows = table["rotation_matrix"]
                rotation = matrix_from_rows(rows, "[operator] rotation_matrix")
            key = "operator.offset_m"
            if "offset_m" in table:
                offset = position_from_message(table["offset_m"], "[operator] offset_m")
        except InputError as err:
            raise ConfigError(str(err), key=key) from err
        scale = table.get("scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)):
            raise ConfigError.of_key("operator.scale", f" = {scale!r}: must be a positive number")
        mirror = table.get("mirror", False)
        if not isinstance(mirror, bool):
            raise ConfigError.of_key("operator.mirror", f" = {mirror!r}: must be true or false")
        engage = table.get("engage", "absolute")
        if not isinstance(engage, str):
            raise ConfigError.of_key("operator.engage", f" = {engage!r}: absolute or relative")
        return cls(
            R_body_operator=rotation,
            offset_m=offset,
            scale=float(scale),
            mirror=mirror,
            engage=engage,
        )

    def apply(self, pose: HandPose) -> HandPose:
        """Map an operator-frame pose to the body frame (same ``t_s`` and ``enabled``)."""
        position = pose.position_m
        R_operator_hand = pose.R_body_hand  # noqa: N806 -- the pose is still in the operator frame
        elbow = pose.elbow_m
        if self.mirror:
            position = mirror_point(position)
            R_operator_hand = mirror_hand_frame(R_operator_hand)  # noqa: N806
            elbow = None if elbow is None else mirror_point(elbow)
        return pose.derived(
            position_m=self.offset_m + self.scale * (self.R_body_operator @ position),
            R_body_hand=self.R_body_operator @ R_operator_hand,
            elbow_m=None
            if elbow is None
            else self.offset_m + self.scale * (self.R_body_operator @ elbow),
        )


class Clutch:
    """Relative motion with re-anchoring on every engage (module docstring).

    Feed it body-frame poses (after ``OperatorMap.apply``) in time order; ``enabled`` on the
    input is the dead-man switch. While disengaged the output holds the last target.

    Args:
        held: Target to start from on the first engage (the robot's present hand pose from
            forward kinematics, with ``engage = "relative"``). ``None``: the first engage is
            absolute (target = input), which the loop's alignment step must then guard.
    """

    def __init__(self, held: HandPose | None = None) -> None:
        self._held = held
        self._engage: HandPose | None = None
        self._target: HandPose | None = held

    @property
    def engaged(self) -> bool:
        """True while the operator holds the dead-man switch."""
        return self._engage is not None

    def reset(self, held: HandPose | None = None) -> None:
        """Disengage and set the target to hold (``None``: next engage is absolute)."""
        self._held = held
        self._engage = None
        self._target = held

    def update(self, pose: HandPose) -> HandPose | None:
        """The body target for this input, or ``None`` before anything could be held.

        The output carries the input's ``t_s`` and ``enabled``.
        """
        if not pose.enabled:
            if self._engage is not None:
                self._engage = None
                self._held = self._target
            if self._held is None:
                return None
            return self._held.derived(t_s=pose.t_s, enabled=False)
        if self._engage is None:
            self._engage = pose
            if self._held is None:
                self._held = pose
        engage = self._engage
        held = self._held if self._held is not None else pose
        position = held.position_m + (pose.position_m - engage.position_m)
        elbow = pose.elbow_m  # a hint of the swivel: the same swivel about the target's axis
        self._target = HandPose(
            t_s=pose.t_s,
            position_m=position,
            R_body_hand=pose.R_body_hand @ engage.R_body_hand.T @ held.R_body_hand,
            enabled=True,
            elbow_m=None if elbow is None else carried_elbow(elbow, pose.position_m, position),
            gripper=pose.gripper,
            seq=pose.seq,
        )
        return self._target


def carried_elbow(
    elbow_m: FloatArray, wrist_m: FloatArray, target_wrist_m: FloatArray
) -> FloatArray:
    """The operator's elbow moved to the target's shoulder–wrist axis at the same swivel.

    The swivel is the elbow's angle about the shoulder–wrist axis (shoulder at the origin),
    counted from the lowest point of its circle, as the solver reads a hint; its distance along
    and from the axis is kept. Where either axis is near the vertical (no lowest point) or the
    elbow is on the axis, the elbow is shifted with the wrist instead.
    """
    elbow, wrist, target = (np.asarray(v, dtype=float) for v in (elbow_m, wrist_m, target_wrist_m))
    shifted: FloatArray = elbow + (target - wrist)
    # within 3° of the vertical the lowest elbow spins with a millimetre: shift instead
    here, there = (swivel_frame(w, min_tilt_sin=0.05, min_distance_m=1e-6) for w in (wrist, target))
    if here is None or there is None:
        return shifted
    (n, u, v), (n_t, u_t, v_t) = here, there
    along = float(elbow @ n)
    off = elbow - along * n
    radius = float(np.linalg.norm(off))
    if radius < 1e-6:
        return shifted
    angle = math.atan2(float(off @ v), float(off @ u))
    carried: FloatArray = along * n_t + radius * (math.cos(angle) * u_t + math.sin(angle) * v_t)
    return carried
