"""Loading a rig file: TOML into a `armik_hardware.rig.Rig`, types checked, unknown keys named."""

from __future__ import annotations

import importlib.resources
import os
import tomllib
from typing import Any

from armik_hardware.arms_toml import bus_rigs_from_dict
from armik_hardware.errors import RigError
from armik_hardware.rig import Rig
from armik_hardware.rig_tables import arm_from_tables, bus_from_dict, torque_from_dict

__all__ = ["load_bus_rigs", "load_rig", "rig_from_dict"]


def rig_from_dict(data: dict[str, Any], source: str = "<rig>") -> Rig:
    """Build a `Rig` from parsed TOML (``[bus]``, ``[torque]``, ``[servo.*]``, ``[gripper]``).

    An optional ``[gripper]`` table adds one more servo, `GRIPPER`, whose rest is open
    (`armik_hardware.gripper_toml`). A file with ``[arm.left]``/``[arm.right]`` tables is a
    two-arm rig (`armik_hardware.arms_toml`): on one bus it is one rig of both arms' servos.

    Other top-level sections belong to the armik side and are ignored.

    Args:
        data: The parsed file.
        source: Name of the file, for messages.

    Returns:
        The validated rig.

    Raises:
        RigError: A section, key or value is wrong (the message names file, key and valid range);
            or the arms of a two-arm rig are on two ports (`bus_rigs_from_dict` takes those).
    """
    if "arm" in data:
        rigs = bus_rigs_from_dict(data, source)
        if len(rigs) > 1:
            ports = " and ".join(r.bus.port for r in rigs)
            raise RigError(
                source,
                "arm.*.port",
                f"the arms are on two buses ({ports}); this command takes one bus (armik "
                "teleop drives both)",
            )
        return rigs[0]
    servos, rest = arm_from_tables(data, source)
    return Rig(servos=servos, bus=bus_from_dict(data, source), torque=torque_from_dict(
        data, source, rest), source=source)  # fmt: skip


def load_rig(path: str | os.PathLike[str] | None = None) -> Rig:
    """Load the servo side of a rig file.

    Args:
        path: A rig TOML file; None loads the shipped default (``armik_config/rig.toml``).

    Returns:
        The validated rig.

    Raises:
        RigError: The file is missing, is not TOML, or holds a bad value (the message names
            the file, the key and the valid range).
    """
    data, source = _read(path)
    return rig_from_dict(data, source)


def load_bus_rigs(path: str | os.PathLike[str] | None = None) -> tuple[Rig, ...]:
    """The rigs of a rig file, one per bus: one for a one-arm file, one or two for two arms.

    Raises:
        RigError: As `load_rig`.
    """
    data, source = _read(path)
    if "arm" in data:
        return bus_rigs_from_dict(data, source)
    return (rig_from_dict(data, source),)


def _read(path: str | os.PathLike[str] | None) -> tuple[dict[str, Any], str]:
    """A rig file's parsed TOML and its name for messages (module docstring of `load_rig`)."""
    if path is None:
        source = "armik_config/rig.toml"
        text = (importlib.resources.files("armik_config") / "rig.toml").read_text("utf-8")
    else:
        source = os.fspath(path)
        try:
            with open(source, encoding="utf-8-sig") as fh:  # a Notepad byte-order mark too
                text = fh.read()
        except OSError as err:
            raise RigError(source, "", f"cannot read the rig file ({err.strerror})") from err
        except UnicodeDecodeError as err:
            problem = f"not a text file (TOML is UTF-8; byte {err.start})"
            raise RigError(source, "", problem) from err
    try:
        return tomllib.loads(text), source
    except tomllib.TOMLDecodeError as err:
        raise RigError(source, "", f"not valid TOML: {err}") from err
