"""Loading a rig file: TOML into a `armik_hardware.rig.Rig`, types checked, unknown keys named."""

from __future__ import annotations

import dataclasses
import importlib.resources
import os
import tomllib
from typing import Any

from armik_hardware.errors import RigError
from armik_hardware.gripper_toml import gripper_from_table
from armik_hardware.rig import GRIPPER, JOINT_NAMES, BusSpec, Rig, ServoSpec, TorquePolicy

__all__ = ["load_bus_rigs", "load_rig", "rig_from_dict"]

_KINDS: dict[str, tuple[type, ...]] = {
    "str": (str,),
    "int": (int,),
    "float": (int, float),
    "float | None": (int, float),  # optional keys (current_limit_a)
    "bool": (bool,),
    "TorquePolicyName": (str,),
}


def _kind_ok(value: object, kind: str) -> bool:
    if kind != "bool" and isinstance(value, bool):
        return False  # TOML true/false is not a number
    return isinstance(value, _KINDS[kind])


def _build(cls: Any, table: object, source: str, prefix: str, given: dict[str, Any]) -> Any:
    """Build a dataclass from a TOML table: type-check each key, reject unknown keys."""
    if not isinstance(table, dict):
        raise RigError(source, prefix, "must be a table")
    kwargs = dict(given)
    known = {f.name: str(f.type) for f in dataclasses.fields(cls) if f.name not in given}
    for key, value in table.items():
        if key not in known:
            raise RigError(
                source, f"{prefix}.{key}", f"unknown key; known: {', '.join(sorted(known))}"
            )
        kind = known[key]
        if kind not in _KINDS:
            raise RigError(source, f"{prefix}.{key}", "not settable here")
        if not _kind_ok(value, kind):
            raise RigError(
                source,
                f"{prefix}.{key}",
                f"must be {kind.replace('TorquePolicyName', 'str').replace(' | None', '')}, "
                f"got {type(value).__name__} {value!r}",
            )
        kwargs[key] = float(value) if kind.startswith("float") else value
    try:
        return cls(**kwargs)
    except TypeError as err:  # a required key is missing
        missing = [
            f.name
            for f in dataclasses.fields(cls)
            if f.name not in kwargs
            and f.default is dataclasses.MISSING
            and f.default_factory is dataclasses.MISSING
        ]
        raise RigError(source, prefix, f"missing key(s): {', '.join(missing)}") from err
    except RigError as err:
        raise RigError(source, f"{prefix}.{err.key}", err.problem) from err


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
        from armik_hardware.arms_toml import bus_rigs_from_dict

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


def bus_from_dict(data: dict[str, Any], source: str) -> BusSpec:
    """The ``[bus]`` table (defaults for missing keys)."""
    return _build(BusSpec, data.get("bus", {}), source, "bus", {})  # type: ignore[no-any-return]


def torque_from_dict(data: dict[str, Any], source: str, rest: dict[str, float]) -> TorquePolicy:
    """The ``[torque]`` table, with the rest angles given (``rest_rad``, parsed with the servos)."""
    torque_raw = data.get("torque", {})
    if not isinstance(torque_raw, dict):
        raise RigError(source, "torque", "must be a table")
    torque_table = {k: v for k, v in torque_raw.items() if k != "rest_rad"}
    rest_rad = tuple((str(j), float(a)) for j, a in rest.items())
    return _build(TorquePolicy, torque_table, source, "torque", {"rest_rad": rest_rad})  # type: ignore[no-any-return]


def arm_from_tables(
    tables: dict[str, Any], source: str, where: str = "", arm: str | None = None
) -> tuple[tuple[ServoSpec, ...], dict[str, float]]:
    """One arm's servos and rest angles: its ``servo.*`` and ``gripper`` tables, and ``rest_rad``.

    Args:
        tables: The file (one arm), or an ``[arm.X]`` table.
        source: Name of the file, for messages.
        where: The tables' prefix in messages (``"arm.left."``; empty for a one-arm file).
        arm: The arm (`armik_hardware.rig.ARMS`) whose servos these are: they are named
            ``ARM.NAME``. None for a one-arm file.

    Raises:
        RigError: A bad table, key or value (named with ``where``).
    """
    name = (lambda n: n) if arm is None else (lambda n: f"{arm}.{n}")
    servo_tables = tables.get("servo")
    if not isinstance(servo_tables, dict) or not servo_tables:
        raise RigError(
            source, f"{where}servo", f"missing: add one [{where}servo.<joint>] table per servo"
        )
    servos = []
    for joint, table in servo_tables.items():
        if joint not in JOINT_NAMES:
            raise RigError(
                source, f"{where}servo.{joint}", f"unknown joint; valid: {', '.join(JOINT_NAMES)}"
            )
        given = {"joint": name(joint)}
        servos.append(_build(ServoSpec, table, source, f"{where}servo.{joint}", given))
    if arm is None:
        torque = tables.get("torque", {})
        rest = torque.get("rest_rad", {}) if isinstance(torque, dict) else {}
        rest_key = "torque.rest_rad"
    else:
        rest, rest_key = tables.get("rest_rad", {}), f"{where}rest_rad"
    if not isinstance(rest, dict):
        raise RigError(source, rest_key, "must be a table of joint = radians")
    for joint, angle in rest.items():
        if str(joint) not in (*JOINT_NAMES, GRIPPER):  # named here, as the user's file has it
            raise RigError(
                source, f"{rest_key}.{joint}", f"unknown joint; valid: {', '.join(JOINT_NAMES)}"
            )
        if not _kind_ok(angle, "float"):
            raise RigError(source, f"{rest_key}.{joint}", f"must be a number, got {angle!r}")
    rest = {name(str(j)): float(a) for j, a in rest.items()}
    if "gripper" in tables:
        try:
            spec = gripper_from_table(tables["gripper"], source)
        except RigError as err:
            raise RigError(source, f"{where}{err.key}", err.problem) from err
        servos.append(dataclasses.replace(spec, joint=name(GRIPPER)))
        rest.setdefault(name(GRIPPER), 0.0)  # its rest is open (no gravity load)
    return tuple(servos), rest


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
        from armik_hardware.arms_toml import bus_rigs_from_dict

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
            with open(source, encoding="utf-8") as fh:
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
