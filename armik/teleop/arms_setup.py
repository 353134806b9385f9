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
        raise ConfigError(
            f"[arm.{arm}.{name}] and [{name}] must be tables", key=f"arm.{arm}.{name}"
        )
    return {**shared, **own}


def arm_setups(raw: dict[str, Any], buses: tuple[Rig, ...], path: Path) -> tuple[ArmSetup, ...]:
    """Each arm's setup, in the order of `armik_hardware.rig.ARMS` (module docstring).

    Raises:
        ConfigError: A per-arm ``rate_hz`` or ``side``, or a bad armik-side value (named).
    """
    setups = []
    for index, bus in enumerate(buses):
        for arm in bus.arms:
            teleop_table = _merged(raw, arm, "teleop")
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
                        OperatorMap.from_table(_merged(raw, arm, "operator")),
                        PoseFilterParams.from_table(_merged(raw, arm, "filter")),
                    )
                )
            except (TypeError, ValueError, ConfigError) as err:
                inner = getattr(err, "key", None)  # teleop.rate_hz: the arm's own, or shared
                raise ConfigError(
                    f"{path}: [arm.{arm}] {err}", path=str(path), key=inner and f"arm.{arm}.{inner}"
                ) from err
    return tuple(sorted(setups, key=lambda s: ("left", "right").index(s.arm)))
