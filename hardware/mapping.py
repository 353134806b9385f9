"""Joint angle ↔ servo tick mapping, with clamping to limits and a per-cycle rate limit.

One `JointMapper` per servo turns a joint command (radians) into the Goal_Position it sends
(ticks) and a Present_Position back into radians. The conversion is the one formula of the rig
file, applied the same way in both directions (GELLO's command path forgot the sign)::

    ticks = zero_ticks + direction * gear_ratio * angle_rad / (2π) * ticks_per_rev

with the model's ``ticks_per_rev`` (4096; AX and XL-320: 1024 over 300°, so 1228.8) from its
register map (`armik_hardware.register_map`).

Commands pass three guards, in this order:

1. a non-finite command (NaN, ±inf) is rejected: nothing new is sent, the last sent value is held
   and the rejection is counted;
2. the target is clamped to the joint limits and to the servo's own Min/Max_Position_Limit
   (whichever is tighter);
3. the step from the last sent value is clamped to ``max_speed_rad_s * dt_s``.

The rate limit runs on an exact (float) tick position and only the sent value is rounded, so slow
joints at high loop rates still move (a 0.65-tick step per cycle would otherwise round to 0
forever). Each sent step is therefore at most ``ceil(rate)`` ticks and the average speed never
exceeds the limit. Present positions are folded into one turn (0..4095), the window that
Operating Mode 3 works in: with torque off a servo reports a continuous multi-turn count, and
power-on re-folds it (GELLO #19), so the fold makes the reading independent of that history.
A joint whose range needs more than one turn runs multi-turn instead (`armik_hardware.modes`):
its count is not folded, its Homing_Offset puts it in the joint's turn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Flag, auto
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from armik_hardware.rig import ServoSpec

__all__ = [
    "TICKS_PER_REV",
    "TICK_MIN",
    "TICK_MAX",
    "EXTENDED_TICK_LIMIT",
    "Clamp",
    "JointCommandResult",
    "MappingCounters",
    "JointMapper",
    "ticks_from_rad",
    "rad_from_ticks",
    "signed32",
    "fold_ticks",
]

TICKS_PER_REV = 4096
"""Encoder pulses per servo revolution (not 4095: 0.088° per pulse)."""
TICK_MIN = 0
"""Lowest position in single-turn Position mode (Operating Mode 3)."""
TICK_MAX = TICKS_PER_REV - 1
"""Highest position in single-turn Position mode."""
EXTENDED_TICK_LIMIT = 1_048_575
"""Largest |Goal_Position| in extended and current-based position modes (±256 turns)."""


def ticks_from_rad(
    angle_rad: float,
    zero_ticks: int,
    direction: int,
    gear_ratio: float,
    ticks_per_rev: float = TICKS_PER_REV,
) -> float:
    """Servo position (exact, not rounded) for a joint angle.

    Args:
        angle_rad: Joint angle, radians.
        zero_ticks: Servo position at joint zero, ticks.
        direction: +1 or -1: the sign between joint angle and servo ticks.
        gear_ratio: Servo turns per joint turn.
        ticks_per_rev: The model's ticks per shaft turn (AX, XL-320: 1228.8, 1024 over 300°).

    Returns:
        The servo position, ticks (float).
    """
    return zero_ticks + direction * gear_ratio * angle_rad / (2.0 * math.pi) * ticks_per_rev


def rad_from_ticks(
    ticks: float,
    zero_ticks: int,
    direction: int,
    gear_ratio: float,
    ticks_per_rev: float = TICKS_PER_REV,
) -> float:
    """Joint angle for a servo position; the exact inverse of `ticks_from_rad`.

    Args:
        ticks: Servo position, ticks.
        zero_ticks: Servo position at joint zero, ticks.
        direction: +1 or -1.
        gear_ratio: Servo turns per joint turn.
        ticks_per_rev: The model's ticks per shaft turn.

    Returns:
        The joint angle, radians.
    """
    return (ticks - zero_ticks) * 2.0 * math.pi / (ticks_per_rev * gear_ratio * direction)


def signed32(raw: int) -> int:
    """Two's-complement value of a 4-byte register read as unsigned (lerobot PR #1534)."""
    raw &= 0xFFFF_FFFF
    return raw - (1 << 32) if raw & 0x8000_0000 else raw


def fold_ticks(ticks: int) -> int:
    """Fold a (signed, possibly multi-turn) position into one turn, 0..4095."""
    return ticks % TICKS_PER_REV


class Clamp(Flag):
    """Which guards changed a command on its way to the servo (combine with ``|``)."""

    NONE = 0
    JOINT_MIN = auto()
    JOINT_MAX = auto()
    SERVO_MIN = auto()
    SERVO_MAX = auto()
    RATE = auto()
    NON_FINITE = auto()


@dataclass(frozen=True, slots=True)
class JointCommandResult:
    """What one joint command became on the wire.

    Attributes:
        joint: Joint name.
        requested_rad: The command as asked, radians (may be NaN or inf).
        sent_ticks: The Goal_Position actually sent, ticks.
        sent_rad: `sent_ticks` as a joint angle, radians.
        clamps: The guards that were active (``Clamp.NONE`` if the command went through as is).
    """

    joint: str
    requested_rad: float
    sent_ticks: int
    sent_rad: float
    clamps: Clamp


@dataclass(slots=True)
class MappingCounters:
    """Per-joint command statistics (mutable; read a copy with `JointMapper.counters`).

    Attributes:
        commands: Commands processed.
        limit_clamped: Commands clamped by a joint or servo position limit.
        rate_clamped: Commands clamped by the rate limit.
        rejected_non_finite: NaN/inf commands rejected (the last value was held).
    """

    commands: int = 0
    limit_clamped: int = 0
    rate_clamped: int = 0
    rejected_non_finite: int = 0


class JointMapper:
    """Maps one joint's commands to ticks and its readings back to radians.

    The mapper must be seeded with the servo's present position (`seed`) before the first command:
    the rate limit needs a starting point, and starting from the present position is what makes
    torque-on jump-free.

    Args:
        spec: The servo's entry in the rig.
    """

    def __init__(self, spec: ServoSpec) -> None:
        from armik_hardware.register_map import register_map

        self.spec = spec
        self.units = register_map(spec.model)
        """The model's register map: resolution, window and speed unit."""
        a = self.ticks_from_rad(spec.min_rad)
        b = self.ticks_from_rad(spec.max_rad)
        # Inward rounding keeps the limit in ticks inside the limit in radians.
        self._joint_lo = math.ceil(min(a, b) - 1e-9)
        self._joint_hi = math.floor(max(a, b) + 1e-9)
        self._joint_exact = (min(a, b), max(a, b))  # a command between the two is at the limit
        self._servo_lo = TICK_MIN
        self._servo_hi = self.units.position_max
        if self._joint_lo < TICK_MIN or self._joint_hi > self._servo_hi:  # multi-turn (extended)
            self._servo_lo, self._servo_hi = -EXTENDED_TICK_LIMIT, EXTENDED_TICK_LIMIT
        self._exact: float | None = None
        self._counters = MappingCounters()

    # -- conversions -------------------------------------------------------------------------

    def ticks_from_rad(self, angle_rad: float) -> float:
        """Exact servo position for a joint angle (see `ticks_from_rad`)."""
        s = self.spec
        return ticks_from_rad(
            angle_rad, s.zero_ticks, s.direction, s.gear_ratio, self.units.ticks_per_rev
        )

    def rad_from_ticks(self, ticks: float) -> float:
        """Joint angle for a servo position (see `rad_from_ticks`)."""
        s = self.spec
        return rad_from_ticks(
            ticks, s.zero_ticks, s.direction, s.gear_ratio, self.units.ticks_per_rev
        )

    def rad_from_present(self, raw: int) -> float:
        """Joint angle from a raw Present_Position register value (unsigned 32-bit as read).

        The value is decoded as signed and folded into one turn before conversion.
        """
        return self.rad_from_ticks(fold_ticks(signed32(raw)))

    def rad_s_from_velocity(self, raw: int) -> float:
        """Joint speed, rad/s, from a raw present-velocity value (in the model's own unit)."""
        servo_rad_s = self.units.velocity_rad_s(raw)
        return servo_rad_s / (self.spec.gear_ratio * self.spec.direction)

    # -- limits ------------------------------------------------------------------------------

    @property
    def joint_limits_ticks(self) -> tuple[int, int]:
        """The joint limits in ticks (low, high), rounded inwards."""
        return self._joint_lo, self._joint_hi

    @property
    def limits_ticks(self) -> tuple[int, int]:
        """The effective limits (low, high): joint limits intersected with the servo's."""
        return max(self._joint_lo, self._servo_lo), min(self._joint_hi, self._servo_hi)

    def set_servo_limits(self, min_ticks: int, max_ticks: int) -> None:
        """Record the servo's own Min/Max_Position_Limit (as read back from it).

        Call it before `seed`: moving a limit under a running command would make the next goal
        jump.

        Raises:
            ValueError: The servo's window does not overlap the joint limits at all.
            RuntimeError: The mapper is already seeded.
        """
        if self.seeded:
            raise RuntimeError(f"joint {self.spec.joint!r}: set servo limits before seeding")
        if max(self._joint_lo, min_ticks) > min(self._joint_hi, max_ticks):
            raise ValueError(
                f"joint {self.spec.joint!r}: servo limits [{min_ticks}, {max_ticks}] ticks do not "
                f"overlap the joint limits [{self._joint_lo}, {self._joint_hi}] ticks"
            )
        self._servo_lo, self._servo_hi = min_ticks, max_ticks

    def is_within_limits(self, ticks: int, margin_ticks: int = 0) -> bool:
        """True if a position lies inside the effective limits, widened by a margin."""
        lo, hi = self.limits_ticks
        return lo - margin_ticks <= ticks <= hi + margin_ticks

    @property
    def ticks_per_rad(self) -> float:
        """Servo ticks per joint radian (always positive)."""
        return self.spec.gear_ratio * self.units.ticks_per_rev / (2.0 * math.pi)

    def max_step_ticks(self, dt_s: float) -> float:
        """The largest step allowed in ``dt_s`` seconds, ticks (exact)."""
        return self.ticks_per_rad * self.spec.max_speed_rad_s * dt_s

    # -- state -------------------------------------------------------------------------------

    @property
    def seeded(self) -> bool:
        """True once `seed` has been called."""
        return self._exact is not None

    @property
    def last_sent_ticks(self) -> int:
        """The last Goal_Position sent (or the seed), ticks.

        Raises:
            RuntimeError: The mapper was never seeded.
        """
        return round(self._require_seed())

    @property
    def counters(self) -> MappingCounters:
        """A copy of this joint's counters."""
        c = self._counters
        return MappingCounters(c.commands, c.limit_clamped, c.rate_clamped, c.rejected_non_finite)

    def seed(self, present_ticks: int) -> int:
        """Start from the servo's present position (clamped into the effective limits).

        Args:
            present_ticks: Present_Position folded into one turn, ticks.

        Returns:
            The starting goal, ticks; equal to ``present_ticks`` when that is inside the limits.
        """
        lo, hi = self.limits_ticks
        self._exact = float(min(max(present_ticks, lo), hi))
        return round(self._exact)

    def command(self, angle_rad: float, dt_s: float) -> JointCommandResult:
        """Turn a joint command into the goal to send this cycle.

        Args:
            angle_rad: Desired joint angle, radians.
            dt_s: Time since the previous command, seconds (sets the rate limit).

        Returns:
            What is sent and which guards were active.

        Raises:
            RuntimeError: The mapper was never seeded.
            ValueError: ``dt_s`` is negative or not finite.
        """
        last = self._require_seed()
        if not math.isfinite(dt_s) or dt_s < 0.0:
            raise ValueError(f"dt_s must be finite and >= 0, got {dt_s!r}")
        self._counters.commands += 1
        if not math.isfinite(angle_rad):
            self._counters.rejected_non_finite += 1
            return self._result(angle_rad, last, Clamp.NON_FINITE)
        clamps = Clamp.NONE
        target = self.ticks_from_rad(angle_rad)
        lo, hi = self.limits_ticks
        exact_lo, exact_hi = self._joint_exact
        if target < lo:
            # Name the servo's limit only where it is the tighter one; a command at the joint's
            # own limit (a fraction of a tick past its inward-rounded tick) is no clamp.
            if self._servo_lo > self._joint_lo:
                clamps |= Clamp.SERVO_MIN
            elif target < exact_lo - 1e-9:
                clamps |= Clamp.JOINT_MIN
        elif target > hi:
            if self._servo_hi < self._joint_hi:
                clamps |= Clamp.SERVO_MAX
            elif target > exact_hi + 1e-9:
                clamps |= Clamp.JOINT_MAX
        target = min(max(target, lo), hi)
        if clamps:
            self._counters.limit_clamped += 1
        step = self.max_step_ticks(dt_s)
        if abs(target - last) > step:
            target = last + math.copysign(step, target - last)
            clamps |= Clamp.RATE
            self._counters.rate_clamped += 1
        self._exact = target
        return self._result(angle_rad, target, clamps)

    def hold(self) -> JointCommandResult:
        """Send the last value again (for a joint without a new command this cycle).

        Raises:
            RuntimeError: The mapper was never seeded.
        """
        last = self._require_seed()
        return self._result(self.rad_from_ticks(round(last)), last, Clamp.NONE)

    def _result(self, requested: float, exact: float, clamps: Clamp) -> JointCommandResult:
        sent = round(exact)
        return JointCommandResult(
            joint=self.spec.joint,
            requested_rad=requested,
            sent_ticks=sent,
            sent_rad=self.rad_from_ticks(sent),
            clamps=clamps,
        )

    def _require_seed(self) -> float:
        if self._exact is None:
            raise RuntimeError(
                f"joint {self.spec.joint!r}: seed the mapper with the present position first"
            )
        return self._exact
