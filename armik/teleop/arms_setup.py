"""The armik side of a two-arm rig file: each arm's ``[arm.X.teleop]``, ``operator``, ``filter``.

An arm's table is the file's top-level table of the same name with the arm's keys laid over it,
so settings both arms share are written once (``[teleop] method``) and only what differs is
written per arm (each arm's own ``[arm.X.operator]`` calibration, say). Two keys stay the
session's: ``rate_hz`` (one cycle drives both arms) and ``side`` (an arm's side is its table's
name). The servo side of the same tables is `armik_hardware.arms_toml`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from armik_hardware.rig import Rig

from armik.errors import ConfigError
from armik.teleop.filters import PoseFilterParams
from armik.teleop.operator_map import OperatorMap
from armik.teleop.states import TeleopConfig

__all__ = ["ArmSetup", "arm_setups"]


@dataclass(frozen=True, slots=True, eq=False)
class ArmSetup:
    """One arm of a two-arm rig, parsed and validated.

    Attributes:
        arm: ``"left"`` or ``"right"``.
        rig: The arm as a one-arm rig (its servos under one-arm names: ranges, gripper).
        bus: Index of the bus (in ``SessionSetup.buses``) its servos are on.
        teleop: Its loop settings (``side`` = ``arm``).
        operator_map: Its operator → body mapping.
        filter_params: Its pose filter.
    """

    arm: str
    rig: Rig
    bus: int
    teleop: TeleopConfig
    operator_map: OperatorMap
    filter_params: PoseFilterParams


def _merged(raw: dict[str, Any], arm: str, name: str) -> dict[str, Any]:
    """The top-level table ``name`` with the arm's own keys laid over it."""
    shared, own = raw.get(name, {}), raw["arm"][arm].get(name, {})
    if not isinstance(own, dict) or not isinstance(shared, dict):
        key = f"arm.{arm}.{name}" if not isinstance(own, dict) else name
        raise ConfigError(f"[arm.{arm}.{name}] and [{name}] must be tables", key=key)
    return {**shared, **own}


def _as_written(own: dict[str, Any], arm: str, key: str | None) -> str | None:
    """A key of an arm's merged tables as the file has it: the arm's own, else the shared one.

    ``teleop.method`` is ``arm.left.teleop.method`` when ``[arm.left.teleop]`` sets it, and
    stays ``teleop.method`` when the shared ``[teleop]`` does.
    """
    if key is None:
        return None
    table: object = own
    for part in key.split("."):
        if not isinstance(table, dict) or part not in table:
            return key
        table = table[part]
    return f"arm.{arm}.{key}"


def arm_setups(raw: dict[str, Any], buses: tuple[Rig, ...], path: Path) -> tuple[ArmSetup, ...]:
    """Each arm's setup, in the order of `armik_hardware.rig.ARMS` (module docstring).

    Raises:
        ConfigError: A per-arm ``rate_hz`` or ``side``, or a bad armik-side value (named).
    """
    setups = []
    for index, bus in enumerate(buses):
        for arm in bus.arms:
            try:
                teleop_table, operator_table, filter_table = (
                    _merged(raw, arm, name) for name in ("teleop", "operator", "filter")
                )
            except ConfigError as err:
                raise ConfigError(f"{path}: {err}", path=str(path), key=err.key) from err
            for key in ("rate_hz", "side"):
                if key in raw["arm"][arm].get("teleop", {}):
                    why = "one cycle drives both arms" if key == "rate_hz" else "the table's name"
                    raise ConfigError(
                        f"{path}: [arm.{arm}.teleop] {key}: set by the session ({why}); "
                        + ("set it in [teleop]" if key == "rate_hz" else "leave it out"),
                        path=str(path),
                        key=f"arm.{arm}.teleop.{key}",
                    )
            teleop_table.pop("side", None)
            try:
                setups.append(
                    ArmSetup(
                        arm,
                        bus.arm(arm),
                        index,
                        TeleopConfig.from_table({**teleop_table, "side": arm}),
                        OperatorMap.from_table(operator_table),
                        PoseFilterParams.from_table(filter_table),
                    )
                )
            except (TypeError, ValueError, ConfigError) as err:
                written = _as_written(raw["arm"][arm], arm, getattr(err, "key", None))
                where = f"[arm.{arm}] " if written is None or written.startswith("arm.") else ""
                raise ConfigError(f"{path}: {where}{err}", path=str(path), key=written) from err
    return tuple(sorted(setups, key=lambda s: ("left", "right").index(s.arm)))
