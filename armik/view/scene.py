"""What the view draws of one cycle, computed from its record (no viewer needed).

A cycle record is the dict ``TeleopLoop`` records (``recording.py``): commanded and present servo
ticks, the target hand pose, the state. Ticks are turned back into joint angles with the rig's
mapping; the angles into points with armik's own FK (``points_for_side``, so a left rig is drawn
as the left arm), and into limit margins with the body's coupled human limits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from armik_hardware.mapping import rad_from_ticks
from armik_hardware.rig import Rig

from armik.kinematics.body import ArmBody
from armik.kinematics.frames import FloatArray
from armik.kinematics.limits import LIMIT_NAMES, JointLimits
from armik.kinematics.posture import ArmPoints, posture_from_joints
from armik.kinematics.solve_steps import points_for_side
from armik.kinematics.swivel import swivel_circle

#: Points drawn on the swivel circle (closed: the first point is repeated).
CIRCLE_POINTS = 64
#: A margin this large (degrees) or more is drawn fully green; 0 is red, inside-out magenta.
COMFORT_MARGIN_DEG = 20.0

Colour = tuple[int, int, int]


@dataclass(frozen=True, slots=True, eq=False)
class CycleScene:
    """One cycle as drawn.

    Attributes:
        t_s: Time since the start of the run, seconds.
        state: Loop state name (``ENGAGED``, ``HOLD``, …); reason: why.
        commanded_rad: Joint → commanded angle; present_rad: joint → angle read back.
        commanded: FK of the commanded posture (None when nothing was commanded).
        present: FK of the present posture, the hand the servos achieved.
        target_position_m: Wrist target, shape (3,), or None (no target this cycle).
        R_body_target: Target hand frame ``[u, v, w]``, shape (3, 3), or None.
        swivel_circle_m: The elbow's circle for the target wrist (or the commanded one when
            there is no target), shape (CIRCLE_POINTS + 1, 3); None if unreachable.
        margins_deg: ``LIMIT_NAMES`` → margin of the commanded posture, degrees (> 0 inside).
        position_error_mm: The IK's position error this cycle, or None.
    """

    t_s: float
    state: str
    reason: str
    commanded_rad: dict[str, float]
    present_rad: dict[str, float]
    commanded: ArmPoints | None
    present: ArmPoints | None
    target_position_m: FloatArray | None
    R_body_target: FloatArray | None
    swivel_circle_m: FloatArray | None
    margins_deg: dict[str, float]
    position_error_mm: float | None


def margin_colour(margin_deg: float) -> Colour:
    """Green at ``COMFORT_MARGIN_DEG`` and above, amber half-way, red at 0, magenta outside."""
    if not math.isfinite(margin_deg):
        return (128, 128, 128)
    if margin_deg < 0.0:
        return (200, 0, 200)
    t = min(1.0, margin_deg / COMFORT_MARGIN_DEG)
    if t < 0.5:  # red → amber
        return (220, int(40 + 2 * t * 150), 40)
    return (int(220 - 2 * (t - 0.5) * 180), 190, int(40 + 2 * (t - 0.5) * 40))


class SceneBuilder:
    """Builds ``CycleScene`` s for one rig, body and side.

    Args:
        rig: The rig whose ticks the records hold (its mapping turns them into angles).
        body: Segment lengths.
        limits: The human joint limits (for the margins).
        side: ``"right"`` or ``"left"``.
    """

    def __init__(self, rig: Rig, body: ArmBody, limits: JointLimits, side: str = "right") -> None:
        self.rig, self.body, self.limits, self.side = rig, body, limits, side

    def joints_from_ticks(self, ticks: Mapping[str, Any] | None) -> dict[str, float]:
        """Joint angles (rad) of a ticks mapping; joints without a finite value are left out."""
        joints: dict[str, float] = {}
        for spec in self.rig.arm_servos:  # the gripper is no arm joint
            value = (ticks or {}).get(spec.joint)
            if isinstance(value, (int, float)) and math.isfinite(value):
                joints[spec.joint] = rad_from_ticks(
                    value, spec.zero_ticks, spec.direction, spec.gear_ratio
                )
        return joints

    def _points(self, joints: Mapping[str, float]) -> ArmPoints | None:
        if not joints:
            return None
        return points_for_side(posture_from_joints(joints), self.body, self.side)

    def scene(self, cycle: Mapping[str, Any]) -> CycleScene:
        """The scene of one cycle record."""
        commanded_rad = self.joints_from_ticks(cycle.get("commanded_ticks"))
        present_rad = self.joints_from_ticks(cycle.get("present_ticks"))
        commanded = self._points(commanded_rad)
        margins = {name: math.nan for name in LIMIT_NAMES}
        if commanded_rad:
            report = self.limits.check(posture_from_joints(commanded_rad))
            margins = {c.name: -math.degrees(c.violation_rad) for c in report.checks}
        target = cycle.get("target")
        position = R = None
        if isinstance(target, Mapping):
            position = np.asarray(target["position"], dtype=float)
            R = np.asarray(target["matrix"], dtype=float)
        ik = cycle.get("ik")
        error = float(ik["position_error_mm"]) if isinstance(ik, Mapping) else None
        wrist = (
            position if position is not None else (None if commanded is None else commanded.wrist)
        )
        return CycleScene(
            t_s=float(cycle.get("t", 0.0)),
            state=str(cycle.get("state", "")),
            reason=str(cycle.get("reason", "")),
            commanded_rad=commanded_rad,
            present_rad=present_rad,
            commanded=commanded,
            present=self._points(present_rad),
            target_position_m=position,
            R_body_target=R,
            swivel_circle_m=None if wrist is None else self.circle(wrist),
            margins_deg=margins,
            position_error_mm=error,
        )

    def circle(self, wrist: FloatArray) -> FloatArray | None:
        """The elbow's swivel circle for a wrist position, shape (CIRCLE_POINTS + 1, 3)."""
        found = swivel_circle(wrist, self.body.upper_arm_m, self.body.forearm_m)
        if found is None:
            return None
        psi = np.linspace(0.0, 2.0 * math.pi, CIRCLE_POINTS + 1)
        ring = np.cos(psi)[:, None] * found.u + np.sin(psi)[:, None] * found.v
        return found.centre + found.radius_m * ring

    def shoulder_cone_outline(self, planes: int = 145) -> FloatArray:
        """Where the elbow sits at the shoulder cone's edge, per plane of elevation, (planes, 3).

        Body frame of this side (mirrored for a left arm), metres: the elbow at the largest
        elevation the cone allows in each plane, capped at straight up.
        """
        cone = self.limits.shoulder_cone
        phi = np.linspace(-math.pi, math.pi, planes)
        theta = np.array([min(math.pi, cone.max_elevation(float(p))) for p in phi])
        direction = np.stack(
            [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), -np.cos(theta)], axis=1
        )
        points: FloatArray = self.body.upper_arm_m * direction
        if self.side == "left":
            points = points * np.array([-1.0, 1.0, 1.0])
        return points
