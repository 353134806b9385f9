"""Dynamixel control tables, read from the tables that dynamixel-sdk ships.

The addresses and sizes come from `dynamixel_easy_sdk.control_table` (the `.model` files of the
official SDK), never typed by hand, so a new model is supported as soon as the SDK knows it.
Register names use the ROBOTIS manual spelling with underscores (`"Goal_Position"`), as the
LeRobot motors package does, so the eManual greps one to one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from armik_hardware.errors import UnknownModelError
from dynamixel_easy_sdk.control_table import ControlTable as _SdkControlTable

__all__ = [
    "EEPROM_END",
    "Register",
    "ModelTable",
    "model_table",
    "model_number_from_name",
    "model_names",
]

EEPROM_END = 64
"""First RAM address of the X series' control table (the eManual's EEPROM/RAM split)."""


@dataclass(frozen=True, slots=True)
class Register:
    """One control-table item: where it lives and how many bytes it takes."""

    name: str
    address: int
    size: int

    @property
    def eeprom(self) -> bool:
        """True in the EEPROM area (kept through power cycles, writable only with torque off)."""
        return self.address < EEPROM_END


@dataclass(frozen=True, slots=True)
class ModelTable:
    """The control table of one servo model.

    Attributes:
        model_number: The value of the servo's Model_Number register (e.g. 1020 for XM430-W350).
        model_name: The SDK's model name, lower case with underscores (e.g. ``"xm430_w350"``).
        registers: Register by manual name with underscores.
    """

    model_number: int
    model_name: str
    registers: dict[str, Register]

    def __getitem__(self, name: str) -> Register:
        try:
            return self.registers[name]
        except KeyError:
            raise KeyError(
                f"model {self.model_name} has no register {name!r}; "
                f"known: {', '.join(sorted(self.registers))}"
            ) from None

    def has(self, *names: str) -> bool:
        """True if the model has every named register."""
        return all(name in self.registers for name in names)


def _register_name(sdk_name: str) -> str:
    # "Secondary(Shadow) ID" -> "Secondary(Shadow)_ID": keep the manual's words, join with "_".
    return "_".join(sdk_name.split())


@cache
def _model_names_by_number() -> dict[int, str]:
    raw = _SdkControlTable.parsingModelList()
    return {number: filename.removesuffix(".model") for number, filename in raw.items()}


def model_names() -> dict[int, str]:
    """Every model the installed SDK knows: model number -> model name."""
    return dict(_model_names_by_number())


def model_number_from_name(name: str) -> int:
    """Model number of a model given as ``"xm430-w350"``, ``"XM430_W350"`` or ``"1020"``.

    Raises:
        UnknownModelError: The installed dynamixel-sdk has no table for that model.
    """
    text = name.strip()
    if text.isdigit():
        number = int(text)
        if number in _model_names_by_number():
            return number
    wanted = text.lower().replace("-", "_")
    for number, model in _model_names_by_number().items():
        if model == wanted:
            return number
    raise UnknownModelError(
        f"unknown Dynamixel model {name!r}; dynamixel-sdk knows e.g. "
        f"{', '.join(sorted(_model_names_by_number().values())[:6])}, …"
    )


@cache
def model_table(model: int | str) -> ModelTable:
    """The control table of a model, by model number or name.

    Raises:
        UnknownModelError: The installed dynamixel-sdk has no table for that model.
    """
    number = model if isinstance(model, int) else model_number_from_name(model)
    names = _model_names_by_number()
    if number not in names:
        raise UnknownModelError(f"unknown Dynamixel model number {number}")
    sdk_items = _SdkControlTable.getControlTable(number)
    registers: dict[str, Register] = {}
    for sdk_name, item in sdk_items.items():
        reg_name = _register_name(sdk_name)
        # The SDK lists the indirect-address aliases twice at the same address; keep the first.
        registers.setdefault(reg_name, Register(reg_name, int(item.address), int(item.size)))
    return ModelTable(model_number=number, model_name=names[number], registers=registers)
