"""The ``[gripper]`` table of a rig file: the hand's servo, in the angles a user reads off it.

::

    [gripper]
    id = 8
    model = "xm430-w350"
    open_deg = 180.0           # the servo's position when open, degrees (0-360, 2048 ticks = 180)
    closed_deg = 240.0         # ... and when closed; either side of open_deg
    max_speed_deg_s = 180.0    # the host's rate limit (and the servo's profile velocity)
    current_limit_a = 0.4      # optional, models with current control: the squeeze, amperes

Degrees because they are what Dynamixel Wizard and ``armik check`` show for a servo's position;
the servo itself becomes an ordinary `ServoSpec` named `GRIPPER` whose joint angle is the
closing angle, radians: 0 at open, ``|closed - open|`` at closed (``zero_ticks`` at the open
position, ``direction`` towards closed). The bus then clamps, rate-limits, configures and applies
the torque policy to it like any other servo.
"""

from __future__ import annotations

import math

from armik_hardware.current import check_current_control
from armik_hardware.errors import RigError, UnknownModelError
from armik_hardware.register_map import register_map
from armik_hardware.rig import GRIPPER, ServoSpec

__all__ = ["GRIPPER_KEYS", "gripper_from_table"]

GRIPPER_KEYS = ("id", "model", "open_deg", "closed_deg", "max_speed_deg_s", "current_limit_a")
_REQUIRED = ("id", "model", "open_deg", "closed_deg", "max_speed_deg_s")
_MIN_STROKE_DEG = 1.0


def _number(table: dict[str, object], key: str, source: str) -> float:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RigError(source, f"gripper.{key}", f"must be a finite number, got {value!r}")
    return float(value)


def gripper_from_table(table: object, source: str) -> ServoSpec:
    """The gripper's servo from a ``[gripper]`` table (module docstring).

    Raises:
        RigError: A key is missing, unknown or out of range (the message names it).
    """
    if not isinstance(table, dict):
        raise RigError(source, "gripper", "must be a table")
    unknown = sorted(set(table) - set(GRIPPER_KEYS))
    if unknown:
        raise RigError(
            source, f"gripper.{unknown[0]}", f"unknown key; known: {', '.join(GRIPPER_KEYS)}"
        )
    missing = [key for key in _REQUIRED if key not in table]
    if missing:
        raise RigError(source, "gripper", f"missing key(s): {', '.join(missing)}")
    servo_id, model = table["id"], table["model"]
    if isinstance(servo_id, bool) or not isinstance(servo_id, int):
        raise RigError(source, "gripper.id", f"must be an integer, got {servo_id!r}")
    if not isinstance(model, str):
        raise RigError(source, "gripper.model", f"must be a string, got {model!r}")
    try:
        units = register_map(model)  # its resolution: 4096 a turn, AX/XL-320 1024 over 300°
    except UnknownModelError as err:
        raise RigError(source, "gripper.model", str(err)) from err
    top_deg = 360.0 * units.position_max / units.ticks_per_rev
    open_deg = _number(table, "open_deg", source)
    closed_deg = _number(table, "closed_deg", source)
    for key, value in (("open_deg", open_deg), ("closed_deg", closed_deg)):
        if not 0.0 <= value <= top_deg:
            raise RigError(source, f"gripper.{key}", f"{value}° outside [0°, {top_deg:.2f}°]")
    stroke_deg = abs(closed_deg - open_deg)
    if stroke_deg < _MIN_STROKE_DEG:
        raise RigError(source, "gripper.closed_deg", "must differ from open_deg by at least 1°")
    speed_deg_s = _number(table, "max_speed_deg_s", source)
    fastest_deg_s = math.degrees(units.fastest_rad_s)
    if not 0.0 < speed_deg_s <= fastest_deg_s:  # in the table's units, not ServoSpec's rad/s
        raise RigError(
            source,
            "gripper.max_speed_deg_s",
            f"{speed_deg_s:g}°/s outside (0, {fastest_deg_s:.1f}]°/s (the servo's Velocity_Limit "
            "range)",
        )
    current = None
    if "current_limit_a" in table:
        current = _number(table, "current_limit_a", source)
        problem = check_current_control(model)
        if problem is not None:
            raise RigError(source, "gripper.current_limit_a", problem)
    try:
        return ServoSpec(
            joint=GRIPPER,
            id=servo_id,
            model=model,
            min_rad=0.0,
            max_rad=math.radians(stroke_deg),
            max_speed_rad_s=math.radians(speed_deg_s),
            zero_ticks=round(open_deg / 360.0 * units.ticks_per_rev),
            direction=1 if closed_deg > open_deg else -1,
            current_limit_a=current,
        )
    except RigError as err:
        key = {"max_speed_rad_s": "max_speed_deg_s", "min_rad/max_rad": "closed_deg"}.get(
            err.key, err.key
        )
        raise RigError(source, f"gripper.{key}", err.problem) from err
