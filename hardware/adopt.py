"""Adopting another tool's calibration: keep a servo's Homing_Offset and reverse bit at connect.

By default connect writes Homing_Offset 0 and Drive_Mode 0, because the rig's joint mapping
(``zero_ticks``, ``direction``) lives host side. A calibration made with another tool (the
Dynamixel Wizard, LeRobot) lives in those two registers, and zeroing them undoes it: the two
tools keep undoing each other. With ``[bus] adopt_calibration = true`` connect keeps them and
folds them into the mapping instead.

The rig's ``zero_ticks`` and ``direction`` stay in armik's terms (what ``armik calibrate``
measures: no offset, not reversed). A servo with reverse bit ``d`` (-1 if set) and offset ``H``
reports ``fold(d * shaft) + H`` where armik's terms read ``fold(shaft)``, so the same joint is

    zero' = fold(d * zero_ticks) + H,   direction' = d * direction

and its range must stay inside the window the servo reports, ``[H, H + 4095]`` within
``[0, 4095]`` (else the reading would wrap inside the range). Single-turn Position mode ignores
an offset beyond ±1024, so such a servo cannot be adopted.
"""

from __future__ import annotations

from dataclasses import replace

from armik_hardware.errors import RigError
from armik_hardware.mapping import TICKS_PER_REV, JointMapper
from armik_hardware.rig import ServoSpec

__all__ = ["HOMING_MODE3_MAX", "REVERSE_BIT", "adopted_spec"]

HOMING_MODE3_MAX = 1024
"""Largest |Homing_Offset| single-turn Position mode applies (a larger one is ignored)."""
REVERSE_BIT = 0x01
"""Drive_Mode bit 0: the servo counts the other way."""


class AdoptError(RigError):
    """A servo's own calibration cannot be folded into the rig's mapping."""


def adopted_spec(spec: ServoSpec, homing: int, drive_mode: int) -> ServoSpec:
    """The rig entry in the terms of a servo that keeps its Homing_Offset and reverse bit.

    Args:
        spec: The rig's entry (armik's terms: no offset, not reversed).
        homing: The servo's Homing_Offset, ticks (signed).
        drive_mode: The servo's Drive_Mode (only the reverse bit matters).

    Raises:
        AdoptError: The offset is beyond ±1024, or the joint's range would leave the window
            the servo reports (one line naming the servo and what to do).
    """
    who = f"servo.{spec.joint}"
    if abs(homing) > HOMING_MODE3_MAX:
        raise AdoptError(
            "<rig>",
            who,
            f"Homing_Offset {homing} is beyond ±{HOMING_MODE3_MAX}, which single-turn Position "
            "mode ignores: set adopt_calibration = false or recalibrate with a smaller offset",
        )
    d = -1 if drive_mode & REVERSE_BIT else 1
    zero = (d * spec.zero_ticks) % TICKS_PER_REV + homing
    window = (max(0, homing), min(TICKS_PER_REV - 1, homing + TICKS_PER_REV - 1))
    problem = (
        f"with Homing_Offset {homing} and Drive_Mode {drive_mode} its range does not fit the "
        f"ticks {window[0]}..{window[1]} the servo reports: set adopt_calibration = false"
    )
    try:
        adopted = replace(spec, zero_ticks=zero, direction=d * spec.direction)
    except RigError as err:
        raise AdoptError("<rig>", who, problem) from err
    lo, hi = JointMapper(adopted).joint_limits_ticks
    if lo < window[0] or hi > window[1]:
        raise AdoptError("<rig>", who, problem)
    return adopted
