"""The model data armik adds to dynamixel-sdk's tables, read from ``models.toml`` (one file).

The SDK's `.model` files are the source of every address it knows. What it lacks is kept as data
in ``models.toml`` beside this module, never as code: register renames between families, the
model families armik refuses (other units), and the control tables of Protocol 1.0 firmware
(AX-12A/18A, MX-28/64/106 on 1.0 firmware) and of XL-320. This module only parses and checks that
file.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from importlib.resources import files
from typing import Any

__all__ = [
    "LegacyModel",
    "LegacyRow",
    "Layout",
    "renames",
    "refusal",
    "legacy_models",
    "layout",
    "layout_name",
]

LegacyRow = tuple[int, int, str, str, int, int, int]
"""``(address, size, name, access, default, low, high)``; low = high = -1 means no range check."""


@dataclass(frozen=True, slots=True)
class LegacyModel:
    """A model whose control table ``models.toml`` carries (Protocol 1.0 firmware, XL-320).

    Attributes:
        name: armik's model name, lower case with underscores (``"ax_12a"``, ``"mx_28_p1"``).
        model_number: Model_Number register value.
        ticks_per_rev: Position ticks per shaft revolution (AX: 1024 ticks over 300°).
        position_max: Largest Goal/Present Position in joint mode.
        speed_rpm: rev/min per Moving_Speed / Present_Speed unit.
        max_rpm: No-load speed, used for Moving_Speed 0 ("no speed control").
        eeprom_end: First RAM address.
        baud_default: Factory Baud_Rate register value.
        rows: The control table.
        bulk_read: The firmware answers a Bulk Read (MX does, AX does not).
        layout: The register layout its bus mapping uses (``[layout.NAME]``).
        protocol: The protocol its firmware speaks (1.0; XL-320: 2.0).
        baud_max: Fastest bit rate its firmware runs at (AX: 1 Mbps; MX 1.0: 3 Mbps).
    """

    name: str
    model_number: int
    ticks_per_rev: float
    position_max: int
    speed_rpm: float
    max_rpm: float
    eeprom_end: int
    baud_default: int
    rows: tuple[LegacyRow, ...]
    bulk_read: bool = True
    layout: str = "p1"
    protocol: float = 1.0
    baud_max: int = 3_000_000


@cache
def _data() -> dict[str, Any]:
    text = files("armik_hardware").joinpath("models.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def renames() -> dict[str, str]:
    """SDK register name (underscored) -> the name armik uses."""
    table: dict[str, Any] = _data().get("rename", {})
    return {str(old): str(new) for old, new in table.items()}


def refusal(model_name: str) -> str | None:
    """Why armik does not drive a model (by SDK model name), or None if it does."""
    table: dict[str, Any] = _data().get("refuse", {})
    for prefix, reason in table.items():
        if model_name.startswith(prefix):
            return str(reason)
    return None


def _rows(raw: list[list[Any]]) -> tuple[LegacyRow, ...]:
    rows = []
    for row in raw:
        address, size, name, access, default, low, high = row
        rows.append(
            (int(address), int(size), str(name), str(access), int(default), int(low), int(high))
        )
    return tuple(rows)


@cache
def legacy_models() -> dict[int, LegacyModel]:
    """Every ``[legacy.*]`` model in ``models.toml`` (Protocol 1.0 firmware, XL-320), by number."""
    raw: dict[str, dict[str, Any]] = _data().get("legacy", {})
    out: dict[int, LegacyModel] = {}
    for name, entry in raw.items():
        base = raw[entry["like"]] if "like" in entry else entry
        rows = _rows(base["table"]) + _rows(entry.get("extra", []))
        number = int(entry["model_number"])
        # A model "like" another keeps that table but reports its own Model_Number.
        rows = tuple(
            (a, s, n, acc, number if n == "Model_Number" else d, lo, hi)
            for a, s, n, acc, d, lo, hi in sorted(rows)
        )
        out[number] = LegacyModel(
            name=name,
            model_number=number,
            ticks_per_rev=float(entry["ticks_per_rev"]),
            position_max=int(entry["position_max"]),
            speed_rpm=float(entry["speed_rpm"]),
            max_rpm=float(entry["max_rpm"]),
            eeprom_end=int(entry["eeprom_end"]),
            baud_default=int(entry["baud_default"]),
            rows=rows,
            bulk_read=bool(entry.get("bulk_read", True)),
            layout=str(entry.get("layout", "p1")),
            protocol=float(entry.get("protocol", 1.0)),
            baud_max=int(entry.get("baud_max", 3_000_000)),
        )
    return out


@dataclass(frozen=True, slots=True)
class Layout:
    """One ``[layout.NAME]`` section: register roles and units shared by a family of models.

    Unit fields are None where the section leaves them to the model (``[legacy.*]`` entries carry
    their own resolution and speed unit).

    Attributes:
        name: The section name (``"x"``, ``"p1"``, ``"xl320"``).
        roles: Role -> register name (``"min_position"`` -> ``"CW_Angle_Limit"``).
        ticks_per_rev: Position ticks per shaft turn.
        position_max: Largest position in joint mode.
        velocity_rpm: rev/min per velocity unit.
        velocity_max: Largest velocity-limit value.
        sign_magnitude: Present speed is sign-magnitude (bit 10 = clockwise).
        joint_mode: Mode-register value of single-turn position control.
        extended_mode: Mode-register value of multi-turn (extended) position control (None:
            the model has none armik drives).
        bulk_read: The models answer a Protocol 1.0 Bulk Read.
        eeprom_end: First RAM address.
        min_firmware: Oldest Firmware_Version accepted (0 = any).
        baud_code_max: Largest Baud_Rate code (None: the family's whole code table).
        hardware_error_bits: Names of Hardware_Error_Status bits 0, 1, … (None: the X series').
    """

    name: str
    roles: dict[str, str]
    ticks_per_rev: float | None
    position_max: int | None
    velocity_rpm: float | None
    velocity_max: int
    sign_magnitude: bool
    joint_mode: int | None
    bulk_read: bool
    eeprom_end: int | None
    extended_mode: int | None = None
    min_firmware: int = 0
    baud_code_max: int | None = None
    hardware_error_bits: tuple[str, ...] | None = None


def _opt(entry: dict[str, Any], key: str, kind: type) -> Any:
    return kind(entry[key]) if key in entry else None


@cache
def layout(name: str) -> Layout:
    """The ``[layout.NAME]`` section of ``models.toml``.

    Raises:
        KeyError: No such layout (a typo in ``models.toml``).
    """
    raw: dict[str, Any] = _data()["layout"][name]
    sign = str(raw.get("velocity_sign", "twos"))
    if sign not in ("twos", "magnitude"):
        raise ValueError(f"models.toml [layout.{name}] velocity_sign {sign!r}: twos or magnitude")
    return Layout(
        name=name,
        roles={str(k): str(v) for k, v in raw.get("roles", {}).items()},
        ticks_per_rev=_opt(raw, "ticks_per_rev", float),
        position_max=_opt(raw, "position_max", int),
        velocity_rpm=_opt(raw, "velocity_rpm", float),
        velocity_max=int(raw["velocity_max"]),
        sign_magnitude=sign == "magnitude",
        joint_mode=_opt(raw, "joint_mode", int),
        extended_mode=_opt(raw, "extended_mode", int),
        bulk_read=bool(raw.get("bulk_read", True)),
        eeprom_end=_opt(raw, "eeprom_end", int),
        min_firmware=int(raw.get("min_firmware", 0)),
        baud_code_max=_opt(raw, "baud_code_max", int),
        hardware_error_bits=(
            tuple(str(w) for w in raw["hardware_error_bits"])
            if "hardware_error_bits" in raw
            else None
        ),
    )


def layout_name(model_name: str) -> str:
    """The layout of a model by its name: its ``[legacy.*]`` entry's, ``[layout_of]``'s, or x."""
    for legacy in legacy_models().values():
        if legacy.name == model_name:
            return legacy.layout
    table: dict[str, Any] = _data().get("layout_of", {})
    for prefix, name in table.items():
        if model_name.startswith(prefix):
            return str(name)
    return "x"
