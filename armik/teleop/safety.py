"""Safety pieces of the loop that act on targets and joint commands (not on servos).

* ``TargetLimiter`` — the commanded hand target follows the operator's at a bounded linear and
  angular speed, so a glitch (a 0.25 m jump in the input) becomes a bounded, smooth move, never a
  jump; the joints are rate-limited again by the hardware layer.
* ``AlignmentMove`` — the start-up move from the measured present posture to the first commanded
  one, in joint space with a minimum-jerk profile at a bounded joint speed (no swing on start-up).
* ``Watchdog`` — "no fresh pose for this long" means hold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from armik.errors import ConfigError
from armik.kinematics.frames import FloatArray, rotation_about, rotvec_from_matrix


@dataclass(slots=True)
class TargetLimiter:
    """Moves a hand target towards the wanted one at ≤ ``speed`` m/s and ≤ ``turn`` rad/s.

    Attributes:
        max_speed_m_s: Largest wrist speed of the commanded target.
        max_turn_rad_s: Largest angular speed of the commanded hand frame.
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
        limited = False
        delta = np.asarray(position_m, dtype=float) - self.position_m
        distance = float(np.linalg.norm(delta))
        reach = self.max_speed_m_s * dt_s
        if distance > reach:
            delta *= reach / distance
            limited = True
        self.position_m = self.position_m + delta
        turn = rotvec_from_matrix(np.asarray(R_shoulder_hand) @ self.R_shoulder_hand.T)
        angle = float(np.linalg.norm(turn))
        allowed = self.max_turn_rad_s * dt_s
        if angle > allowed:
            self.R_shoulder_hand = rotation_about(turn / angle, allowed) @ self.R_shoulder_hand
            limited = True
        else:
            self.R_shoulder_hand = np.array(R_shoulder_hand, dtype=float)
        return self.position_m.copy(), self.R_shoulder_hand.copy(), limited


@dataclass(frozen=True, slots=True)
class AlignmentMove:
    """A minimum-jerk joint move from ``start`` to ``goal`` (radians) over ``duration_s``."""

    start: Mapping[str, float]
    goal: Mapping[str, float]
    duration_s: float

    @classmethod
    def plan(
        cls,
        start: Mapping[str, float],
        goal: Mapping[str, float],
        max_speed_rad_s: float,
        min_duration_s: float,
    ) -> AlignmentMove:
        """A move whose peak joint speed stays below ``max_speed_rad_s`` (min-jerk peak 1.875×)."""
        largest = max((abs(goal[j] - start[j]) for j in goal if j in start), default=0.0)
        duration = max(min_duration_s, 1.875 * largest / max_speed_rad_s)
        return cls(dict(start), dict(goal), duration)

    def at(self, elapsed_s: float) -> dict[str, float]:
        """Joint angles ``elapsed_s`` into the move (the goal once it is over)."""
        s = min(1.0, max(0.0, elapsed_s / self.duration_s)) if self.duration_s > 0 else 1.0
        blend = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        return {
            joint: self.start.get(joint, goal) + blend * (goal - self.start.get(joint, goal))
            for joint, goal in self.goal.items()
        }

    def done(self, elapsed_s: float) -> bool:
        """True once the move is over."""
        return elapsed_s >= self.duration_s


@dataclass(slots=True)
class Watchdog:
    """Fresh input or hold: stale after ``timeout_s`` without a pose."""

    timeout_s: float
    last_s: float = -math.inf

    def feed(self, now_s: float) -> None:
        """A fresh pose arrived."""
        self.last_s = now_s

    def stale(self, now_s: float) -> bool:
        """True when no pose came for longer than the timeout."""
        return now_s - self.last_s > self.timeout_s
