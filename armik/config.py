"""Loading the body file (segment lengths and joint-limit data) from TOML.

The shipped ``config/body.toml`` is installed as the package ``armik_config``, so an installed
armik finds it without the repository. Angles in the file are degrees in ``_deg`` keys; everything
returned is SI (metres, radians).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from armik.errors import ConfigError
from armik.kinematics.body import ArmBody
from armik.kinematics.limits import (
    AxialRotationRange,
    JointLimits,
    RangeLimit,
    ShoulderCone,
    WristEllipse,
)


@dataclass(frozen=True, slots=True)
class BodyConfig:
    """An arm's lengths and joint limits."""

    body: ArmBody
    limits: JointLimits


def shipped_config_path(name: str) -> Path:
    """Path of a file shipped in ``config/`` (e.g. ``"rig.toml"``), installed or not."""
    return Path(str(resources.files("armik_config") / name))


def read_toml(path: Path) -> dict[str, Any]:
    """A TOML file as a dict.

    Raises:
        ConfigError: The file is missing or not valid TOML (message names the file).
    """
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError as err:
        raise ConfigError(f"config file {path} not found") from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}") from err


class _Section:
    """A TOML table with key lookups that produce one-line errors naming file and key."""

    def __init__(self, data: dict[str, Any], where: str) -> None:
        self.data, self.where = data, where

    def table(self, key: str) -> _Section:
        value = self.data.get(key)
        if not isinstance(value, dict):
            raise ConfigError(f"{self.where}: missing table [{key}]")
        return _Section(value, f"{self.where} [{key}]")

    def number(self, key: str) -> float:
        value = self.data.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{self.where}: '{key}' must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{self.where}: '{key}' must be finite")
        return float(value)

    def numbers(self, key: str) -> tuple[float, ...]:
        value = self.data.get(key)
        if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            raise ConfigError(f"{self.where}: '{key}' must be a list of numbers")
        return tuple(float(v) for v in value)

    def radians(self, key: str) -> tuple[float, ...]:
        return tuple(math.radians(v) for v in self.numbers(key))


def body_config_from_dict(data: dict[str, Any], where: str = "body config") -> BodyConfig:
    """Build lengths and limits from the parsed body file.

    Raises:
        ConfigError: A table or key is missing or invalid (the message names it).
    """
    root = _Section(data, where)
    body_table = root.table("body")
    if "stature_m" in body_table.data:
        body = ArmBody.from_stature(body_table.number("stature_m"))
    else:
        body = ArmBody(
            body_table.number("upper_arm_m"),
            body_table.number("forearm_m"),
            body_table.number("hand_m"),
        )
    limits = root.table("limits")
    cone = limits.table("shoulder_cone")
    axial = limits.table("axial_rotation")
    elbow = limits.table("elbow_flexion")
    pronation = limits.table("forearm_pronation")
    wrist = limits.table("wrist_ellipse")
    try:
        joint_limits = JointLimits(
            shoulder_cone=ShoulderCone(
                cone.radians("plane_deg"), cone.radians("max_elevation_deg")
            ),
            axial_rotation=AxialRotationRange(
                axial.radians("elevation_deg"),
                axial.radians("internal_deg"),
                axial.radians("external_deg"),
            ),
            elbow_flexion=RangeLimit(
                math.radians(elbow.number("min_deg")), math.radians(elbow.number("max_deg"))
            ),
            forearm_pronation=RangeLimit(
                math.radians(pronation.number("min_deg")), math.radians(pronation.number("max_deg"))
            ),
            wrist=WristEllipse(
                math.radians(wrist.number("a_deg")),
                math.radians(wrist.number("b_deg")),
                math.radians(wrist.number("alpha_deg")),
                math.radians(wrist.number("adduction_centre_deg")),
                math.radians(wrist.number("extension_centre_deg")),
            ),
        )
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from err
    return BodyConfig(body, joint_limits)


def load_body(path: str | Path | None = None) -> BodyConfig:
    """The body file at ``path``, or the shipped default when ``path`` is None.

    Raises:
        ConfigError: The file is missing or invalid.
    """
    if path is None:
        return _default_body()
    file = Path(path)
    return body_config_from_dict(read_toml(file), str(file))


@cache
def _default_body() -> BodyConfig:
    file = shipped_config_path("body.toml")
    return body_config_from_dict(read_toml(file), str(file))


def default_limits() -> JointLimits:
    """The joint limits of the shipped body file."""
    return _default_body().limits
