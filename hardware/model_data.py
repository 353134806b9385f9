"""The model data armik adds to dynamixel-sdk's tables, read from ``models.toml`` (one file).

The SDK's `.model` files are the source of every address it knows. What it lacks is kept as data
in ``models.toml`` beside this module, never as code: register renames between families, the
model families armik refuses (other units), and the control tables of Protocol 1.0 firmware
(AX-12A/18A, MX-28/64/106 on 1.0 firmware). This module only parses and checks that file.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from importlib.resources import files
from typing import Any

__all__ = ["LegacyModel", "LegacyRow", "renames", "refusal", "legacy_models"]

LegacyRow = tuple[int, int, str, str, int, int, int]
"""``(address, size, name, access, default, low, high)``; low = high = -1 means no range check."""


@dataclass(frozen=True, slots=True)
class LegacyModel:
    """A Protocol 1.0 firmware model and its control table.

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
    """Every Protocol 1.0 firmware model in ``models.toml``, by model number."""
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
        )
    return out
