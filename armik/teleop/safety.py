"""Safety pieces of the loop that act on targets and joint commands (not on servos).

* ``TargetLimiter`` — the commanded hand target follows the operator's at a bounded linear and
  angular speed, so a glitch (a 0.25 m jump in the input) becomes a bounded, smooth move, never a
  jump; the joints are rate-limited again by the hardware layer.
* ``AlignmentMove`` — the start-up move from the measured present posture to the first commanded
  one, in joint space with a minimum-jerk profile at a bounded joint speed (no swing on start-up).
* ``Watchdog`` — "no fresh pose for this long" means hold.
* ``RefusedFirstPose`` — a first pose the arm cannot take is not solved again every cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from armik_hardware.joint_move import JointMove

from armik.errors import ConfigError
from armik.kinematics.frames import FloatArray, angle_between_rotations, pose_step_towards
from armik.kinematics.solve_steps import IKResult


@dataclass(slots=True)
class TargetLimiter:
    """Moves a hand target towards the wanted one at ≤ ``speed`` m/s and ≤ ``turn`` rad/s.

    Attributes:
        max_speed_m_s: Largest wrist speed of the commanded target.
        max_turn_rad_s: Largest angular speed of the commanded hand frame.
        position_m: The last commanded wrist target, shape (3,); None before the first.
        R_shoulder_hand: The last commanded hand frame, shape (3, 3); None before the first.
    """

    max_speed_m_s: float
    max_turn_rad_s: float
    position_m: FloatArray | None = None
    R_shoulder_hand: FloatArray | None = None

    def __post_init__(self) -> None:
        if not (self.max_speed_m_s > 0 and self.max_turn_rad_s > 0):
            raise ConfigError("target limiter speeds must be positive")

    def reset(self, position_m: FloatArray, R_shoulder_hand: FloatArray) -> None:
        """Start from this target (the posture the arm actually holds)."""
        self.position_m = np.array(position_m, dtype=float)
        self.R_shoulder_hand = np.array(R_shoulder_hand, dtype=float)

    def step(
        self, position_m: FloatArray, R_shoulder_hand: FloatArray, dt_s: float
    ) -> tuple[FloatArray, FloatArray, bool]:
        """The next commanded target towards the wanted one; True if the limit was active."""
        if self.position_m is None or self.R_shoulder_hand is None:
            self.reset(position_m, R_shoulder_hand)
            assert self.position_m is not None and self.R_shoulder_hand is not None
            return self.position_m.copy(), self.R_shoulder_hand.copy(), False
        self.position_m, self.R_shoulder_hand, limited = pose_step_towards(
            self.position_m,
            self.R_shoulder_hand,
            np.asarray(position_m, dtype=float),
            np.asarray(R_shoulder_hand, dtype=float),
            self.max_speed_m_s * dt_s,
            self.max_turn_rad_s * dt_s,
        )
        return self.position_m.copy(), self.R_shoulder_hand.copy(), limited


@dataclass(frozen=True, slots=True)
class RefusedFirstPose:
    """A first pose the arm could not take, kept so that the same pose is not solved every cycle.

    A cold solve of a pose no in-limit posture holds costs milliseconds (its fallbacks scan the
    whole swivel circle): tried each cycle while the operator's hand stays there, it ate the
    cycle (about 2 ms of IK at 100 Hz, an arm waiting in IDLE). The pose is tried again once the
    hand has moved ``RETRY_M`` or turned ``RETRY_RAD``, or ``RETRY_S`` has passed.

    Attributes:
        at_s: When it was refused (the loop's clock).
        position_m: Its wrist target, body frame, shape (3,).
        R_body_hand: Its hand frame, shape (3, 3).
        answer: The IK answer that was refused (what the cycle records while it waits).
    """

    RETRY_M: ClassVar[float] = 0.005
    RETRY_RAD: ClassVar[float] = math.radians(3.0)
    RETRY_S: ClassVar[float] = 0.25

    at_s: float
    position_m: FloatArray
    R_body_hand: FloatArray
    answer: IKResult

    def covers(self, now_s: float, position_m: FloatArray, R_body_hand: FloatArray) -> bool:
        """True while this pose is still the one refused: close by, and refused lately."""
        return (
            now_s - self.at_s < self.RETRY_S
            and float(np.linalg.norm(position_m - self.position_m)) < self.RETRY_M
            and angle_between_rotations(self.R_body_hand, R_body_hand) < self.RETRY_RAD
        )


AlignmentMove = JointMove
"""The start-up move to the first commanded posture: one synchronised minimum-jerk move."""


@dataclass(slots=True)
class Watchdog:
    """Fresh input or hold: stale after ``timeout_s`` without a pose.

    Attributes:
        timeout_s: Longest gap between fresh poses before the input is stale.
        last_s: When the last fresh pose was fed, loop clock, seconds; −∞ before the first
            (stale from the start).
    """

    timeout_s: float
    last_s: float = -math.inf

    def feed(self, now_s: float) -> None:
        """A fresh pose arrived."""
        self.last_s = now_s

    def stale(self, now_s: float) -> bool:
        """True when no pose came for longer than the timeout."""
        return now_s - self.last_s > self.timeout_s
