"""Baud_Rate register values and the bit rates they select, per servo family.

X series, MX on 2.0 firmware and XL-320 use a code table (eManual "Baud Rate" of each model);
Protocol 1.0 firmware (AX, MX 1.0) uses ``2 000 000 / (value + 1)`` bps, plus three high-speed
codes on MX; AX runs at 1 Mbps at the most (``baud_max`` in ``models.toml``). A servo at
57 142 bps (value 34) talks to an adapter at 57 600 bps: UARTs tolerate a few percent, so rates
are compared with `same_baud`.
"""

from __future__ import annotations

from armik_hardware.control_table import ModelTable
from armik_hardware.model_data import layout, layout_name, legacy_models

__all__ = ["STANDARD_BAUDS", "SCAN_BAUDS", "baud_from_register", "register_from_baud", "same_baud"]

STANDARD_BAUDS = (57_600, 1_000_000, 115_200, 2_000_000, 3_000_000, 4_000_000, 9_600)
"""Every standard rate, most likely first (factory 57 600, then armik's recommended 1 Mbps)."""
SCAN_BAUDS = STANDARD_BAUDS[:-1]
"""Rates a scan without ``--baud`` tries: all but 9600 (seconds per try, and rarely used)."""

_CODES = {
    0: 9_600,
    1: 57_600,
    2: 115_200,
    3: 1_000_000,
    4: 2_000_000,
    5: 3_000_000,
    6: 4_000_000,
    7: 4_500_000,
}
_P1_HIGH = {250: 2_250_000, 251: 2_500_000, 252: 3_000_000}
_TOLERANCE = 0.03


def _legacy(table: ModelTable) -> bool:
    return bool(table.protocols == (1.0,))


def _legacy_baud_max(table: ModelTable) -> int:
    """The fastest rate a Protocol 1.0 model runs at (AX 1 Mbps, MX 3 Mbps)."""
    model = legacy_models().get(table.model_number)  # by number, as register_map finds it
    if model is not None and model.name == table.model_name:
        return model.baud_max
    return max(_P1_HIGH.values())


def baud_from_register(table: ModelTable, value: int) -> int:
    """Bits per second a Baud_Rate register value selects on a model (0 if undefined)."""
    if _legacy(table):
        rate = _P1_HIGH.get(value, round(2_000_000 / (value + 1)) if 0 <= value < 250 else 0)
        return rate if rate <= _legacy_baud_max(table) else 0
    return _CODES.get(value, 0)


def same_baud(a: int, b: int) -> bool:
    """True if two bit rates are close enough to talk (within 3 %)."""
    return a > 0 and b > 0 and abs(a - b) <= _TOLERANCE * max(a, b)


def register_from_baud(table: ModelTable, baud: int) -> int:
    """The Baud_Rate register value that makes a model talk at `baud`.

    Raises:
        ValueError: The model cannot run at that rate.
    """
    if _legacy(table):
        candidates = dict(_P1_HIGH)
        candidates.update({v: round(2_000_000 / (v + 1)) for v in range(250)})
        fastest = _legacy_baud_max(table)  # AX: 1 Mbps; its 0 and 250-252 select nothing usable
        candidates = {v: b for v, b in candidates.items() if b <= fastest}
    else:
        top = layout(layout_name(table.model_name)).baud_code_max  # XL-320: 3 (1 Mbps)
        candidates = {v: b for v, b in _CODES.items() if top is None or v <= top}
    value, rate = min(candidates.items(), key=lambda item: abs(item[1] - baud))
    if same_baud(rate, baud):
        return value
    name = table.model_name.replace("_", "-")
    raise ValueError(f"model {name} cannot run at {baud} bps")
