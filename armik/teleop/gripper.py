"""The gripper's command: the pose message's ``gripper`` value (0 open, 1 closed) as a goal.

A rig's ``[gripper]`` is one more servo on the bus (`armik_hardware.rig.GRIPPER`) whose angle
is its closing angle, radians: 0 at open, ``stroke_rad`` at closed. The loop owns when the value
counts: only while ENGAGED does a new value move the gripper; while IDLE, ALIGNING or in HOLD
(stale input, dead-man released, an IK refusal) it keeps its last goal, as the arm does. A pose
without a ``gripper`` value keeps the last command too. Before the first value there is no goal:
the bus holds the gripper where it stood at start. The bus clamps the goal to the stroke and
rate-limits it to the rig's ``max_speed_deg_s``, as it does for every joint.
"""

from __future__ import annotations

import math

from armik_hardware.rig import GRIPPER, Rig

__all__ = ["GripperCommand"]


class GripperCommand:
    """The gripper's goal, radians of closing from open, from the operator's ``gripper`` values.

    Args:
        stroke_rad: Closing angle from open to closed, radians (> 0).

    Raises:
        ValueError: A stroke that is not a positive number.
    """

    def __init__(self, stroke_rad: float) -> None:
        if not (math.isfinite(stroke_rad) and stroke_rad > 0.0):
            raise ValueError(f"gripper stroke {stroke_rad!r} rad: must be positive")
        self.stroke_rad = stroke_rad
        self.goal_rad: float | None = None  # none until the first value: the bus holds
        self.value: float | None = None  # the last value taken, 0..1

    @classmethod
    def for_rig(cls, rig: Rig) -> GripperCommand | None:
        """The command for a rig's gripper, or None if the rig has none."""
        if GRIPPER not in rig.joints:
            return None
        return cls(rig.servo(GRIPPER).max_rad)

    def update(self, value: float | None) -> float | None:
        """Take a new ``gripper`` value (None: keep the last command); the goal, radians.

        Returns:
            The goal, or None while no value has arrived yet (the servo holds where it is).
        """
        if value is not None and math.isfinite(value):
            self.value = min(max(float(value), 0.0), 1.0)
            self.goal_rad = self.value * self.stroke_rad
        return self.goal_rad
