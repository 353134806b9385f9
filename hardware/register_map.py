"""Per-model register map: which register plays each part the bus needs, and in what units.

The bus layer (connect, the cycle, torque, the joint mapping) asks a `RegisterMap` for a *role*
(``"min_position"``, ``"velocity_limit"``, ``"watchdog"`` …) and gets the model's register, or
learns that the model has none. Roles and units are data, in the ``[layout.*]`` sections of
``models.toml`` (`armik_hardware.model_data`), resolved against the model's control table
(`armik_hardware.control_table`), so that the X series, AX/MX on 1.0 firmware and XL-320 differ
only in data:

============== =================== ================= ===================
role           X series, MX(2.0)   AX, MX (1.0 fw)   XL-320
============== =================== ================= ===================
mode           Operating_Mode (3)  none (joint mode  Control_Mode (2)
                                   by angle limits)
min_position   Min_Position_Limit  CW_Angle_Limit    CW_Angle_Limit
velocity_limit Velocity_Limit      Moving_Speed      Moving_Speed
homing_offset  Homing_Offset       none              none
watchdog       Bus_Watchdog        none              none
hardware_error Hardware_Error_St.  none (status      Hardware_Error_St.
                                   error bits)
present_curr.  Present_Current     none              none
present_load   XL430: Present_Load Present_Load      Present_Load
present_volt.  Present_Input_Volt. Present_Voltage   Present_Voltage
============== =================== ================= ===================

Multi-turn (extended position, mode 4) needs the layout's ``extended_mode`` and a Homing_Offset:
the X series and MX(2.0) only (`RegisterMap.extended_mode`).

Registers every drivable model has under its manual name (`COMMON`) are used by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

from armik_hardware.control_table import ModelTable, Register, model_table
from armik_hardware.health import HARDWARE_ERROR_BITS, hardware_error_words
from armik_hardware.model_data import layout, layout_name, legacy_models

__all__ = ["COMMON", "REQUIRED_ROLES", "RegisterMap", "register_map"]

COMMON = (
    "Torque_Enable",
    "Goal_Position",
    "Present_Position",
    "Return_Delay_Time",
    "Status_Return_Level",
)
"""Registers connect and the cycle use by name: every drivable model has them."""

REQUIRED_ROLES = ("min_position", "max_position", "velocity_limit")
"""Roles a model must fill to be driven (the position window and the speed limit)."""

_MAGNITUDE = 0x3FF
_CW_BIT = 0x400


@dataclass(frozen=True, slots=True)
class RegisterMap:
    """The bus's view of one model: roles -> registers, and the units of position and speed.

    Attributes:
        table: The model's control table.
        layout: The ``[layout.*]`` section it comes from.
        roles: Role -> register name, only for registers the table really has.
        ticks_per_rev: Position ticks per shaft turn (4096; AX/XL-320: 1024 over 300° = 1228.8).
        position_max: Largest joint-mode position; the window is ``[0, position_max]``.
        velocity_unit_rad_s: Shaft speed of one velocity unit, rad/s.
        velocity_max: Largest velocity-limit value.
        sign_magnitude: Present speed is sign-magnitude (bit 10 = clockwise), not two's complement.
        joint_mode: Mode-register value of single-turn position control (None: no mode register).
        extended_mode: Mode-register value of multi-turn (extended) position control, None
            where the model has none armik drives (AX, XL-320; MX on 1.0 firmware, whose own
            multi-turn mode by angle limits is simulated but not driven).
        bulk_read: The model answers a Protocol 1.0 Bulk Read.
        min_firmware: Oldest Firmware_Version `armik check` accepts (0 = any).
        error_bits: Names of the hardware-error bits, by bit (X series: 0 input voltage, 2
            overheating, 5 overload …; XL-320: 0 overload, 1 overheating, 2 input voltage).
    """

    table: ModelTable
    layout: str
    roles: dict[str, str]
    ticks_per_rev: float
    position_max: int
    velocity_unit_rad_s: float
    velocity_max: int
    sign_magnitude: bool
    joint_mode: int | None
    bulk_read: bool
    min_firmware: int = 0
    extended_mode: int | None = None
    error_bits: dict[int, str] = field(default_factory=lambda: dict(HARDWARE_ERROR_BITS))

    @property
    def model_name(self) -> str:
        """The model's name as the rig file spells it (``"ax-12a"``)."""
        return self.table.model_name.replace("_", "-")

    def has(self, role: str) -> bool:
        """True if the model has a register for the role."""
        return role in self.roles

    def name(self, role: str) -> str:
        """The register name playing a role.

        Raises:
            KeyError: The model has no register for it (one line naming model and role).
        """
        try:
            return self.roles[role]
        except KeyError:
            raise KeyError(f"model {self.model_name} has no register for {role!r}") from None

    def reg(self, role: str) -> Register:
        """The register playing a role (see `name`)."""
        return self.table[self.name(role)]

    def missing(self) -> list[str]:
        """What the bus needs and the model lacks: common registers and required roles."""
        absent = [n for n in COMMON if not self.table.has(n)]
        return absent + [r for r in REQUIRED_ROLES if r not in self.roles]

    def error_words(self, status: int) -> tuple[str, ...]:
        """The set hardware-error bits as words, in this model's bit order."""
        return hardware_error_words(status, self.error_bits)

    def only_supply_alarm(self, words: tuple[str, ...]) -> bool:
        """True when ``words`` are just Protocol 1.0 firmware's Input Voltage Error (AX/MX 1.0).

        That bit is live, not latched: set in every reply while the supply lies outside
        Min/Max_Voltage_Limit, gone once it is back (AX-12A eManual). The fix is the supply, not
        a power cycle.
        """
        return self.layout == "p1" and words == ("input voltage",)

    @property
    def fastest_rad_s(self) -> float:
        """The largest Velocity_Limit of the model, as a shaft speed, rad/s."""
        return self.velocity_max * self.velocity_unit_rad_s

    def velocity_rad_s(self, raw: int) -> float:
        """Shaft speed, rad/s, from a raw present-speed value (counter-clockwise positive)."""
        if self.sign_magnitude:
            units = -(raw & _MAGNITUDE) if raw & _CW_BIT else raw & _MAGNITUDE
        else:
            reg = self.reg("present_velocity")
            bits = 8 * reg.size
            units = raw - (1 << bits) if raw & (1 << (bits - 1)) else raw
        return units * self.velocity_unit_rad_s


@cache
def register_map(model: int | str) -> RegisterMap:
    """The register map of a model, by number or name.

    Raises:
        UnknownModelError: The model has no table (see `model_table`).
        UnsupportedModelError: The model is refused (other units).
    """
    table = model_table(model)
    lay = layout(layout_name(table.model_name))
    legacy = legacy_models().get(table.model_number)
    ticks: float | None
    top: int | None
    rpm: float | None
    if legacy is not None and legacy.name == table.model_name:
        ticks, top, rpm, bulk = (
            legacy.ticks_per_rev, legacy.position_max, legacy.speed_rpm, legacy.bulk_read
        )  # fmt: skip
    else:
        ticks, top, rpm, bulk = lay.ticks_per_rev, lay.position_max, lay.velocity_rpm, lay.bulk_read
    if ticks is None or top is None or rpm is None:
        raise ValueError(f"models.toml [layout.{lay.name}] lacks units for {table.model_name}")
    return RegisterMap(
        table=table,
        layout=lay.name,
        roles={role: name for role, name in lay.roles.items() if table.has(name)},
        ticks_per_rev=ticks,
        position_max=top,
        velocity_unit_rad_s=rpm * 2.0 * math.pi / 60.0,
        velocity_max=lay.velocity_max,
        sign_magnitude=lay.sign_magnitude,
        joint_mode=lay.joint_mode,
        bulk_read=bulk,
        min_firmware=lay.min_firmware,
        extended_mode=(
            lay.extended_mode if table.has(lay.roles.get("homing_offset", "")) else None
        ),  # the turn of a multi-turn joint lives in Homing_Offset (armik_hardware.modes)
        error_bits=(
            dict(enumerate(lay.hardware_error_bits))
            if lay.hardware_error_bits is not None
            else dict(HARDWARE_ERROR_BITS)
        ),
    )
