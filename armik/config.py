"""Loading the body file (segment lengths and joint-limit data) and the swivel prior from TOML.

The shipped ``config/body.toml`` is installed as the package ``armik_config``, so an installed
armik finds it without the repository. Angles in the file are degrees in ``_deg`` keys; everything
returned is SI (metres, radians).
"""

from __future__ import annotations

import logging
import math
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

from armik.errors import ConfigError, UsageError, check_known_keys
from armik.kinematics.body import ArmBody
from armik.kinematics.limits import (
    AxialRotationRange,
    JointLimits,
    RangeLimit,
    ShoulderCone,
    WristEllipse,
)
from armik.kinematics.swivel_prior import PRIOR_FEATURES, SwivelPrior

logger = logging.getLogger(__name__)

_T = TypeVar("_T")


@dataclass(frozen=True, slots=True)
class BodyConfig:
    """An arm's lengths and joint limits.

    Attributes:
        body: Link lengths, metres.
        limits: The joint limits of the human arm, radians.
    """

    body: ArmBody
    limits: JointLimits


def shipped_config_path(name: str) -> Path:
    """Path of a file shipped in ``config/`` (e.g. ``"rig.toml"``), installed or not."""
    return Path(str(resources.files("armik_config") / name))


def shipped_rig_notice(command: str) -> str:
    """The one line a command prints when it falls back to the shipped rig (no ``--rig``).

    The shipped rig sits inside the installed package; saying so, and how to get an editable
    copy, is what tells a new user where the servo IDs and the port come from.
    """
    return (
        f"armik {command}: no rig file given: using the shipped rig "
        f"{shipped_config_path('rig.toml')} (`armik init-rig my_rig.toml` writes a copy to edit)"
    )


#: How armik reads the text files a user edits: UTF-8, with a byte-order mark skipped if there.
TEXT_ENCODING = "utf-8-sig"


def read_toml(path: Path) -> dict[str, Any]:
    """A TOML file as a dict; a byte-order mark before it (Windows' Notepad writes one) is skipped.

    Raises:
        ConfigError: The file is missing or not valid TOML (message names the file).
    """
    try:
        return tomllib.loads(path.read_text(encoding=TEXT_ENCODING))
    except FileNotFoundError as err:
        raise ConfigError(f"config file {path} not found", path=str(path)) from err
    except OSError as err:  # a directory, no permission
        raise ConfigError(
            f"config file {path}: cannot read it ({err.strerror})", path=str(path)
        ) from err
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not a text file (TOML is UTF-8; byte {err.start})", path=str(path)
        ) from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}", path=str(path)) from err


class _Section:
    """A TOML table with key lookups that produce one-line errors naming file and key."""

    def __init__(self, data: dict[str, Any], where: str, dotted: str = "") -> None:
        self.data, self.where, self.dotted = data, where, dotted

    def key_path(self, key: str) -> str:
        """``key`` of this table, dotted from the file's top (``ConfigError.key``)."""
        return f"{self.dotted}.{key}" if self.dotted else key

    def error(self, message: str, key: str) -> ConfigError:
        """The one-line error about ``key`` of this table: where, then ``message``."""
        return ConfigError(f"{self.where}: {message}", key=self.key_path(key))

    def only(self, *keys: str) -> _Section:
        """This table, checked to hold no key but ``keys``: a typo is an error, not a default."""
        check_known_keys(self.dotted, self.data, keys, where=self.where)
        return self

    def table(self, key: str) -> _Section:
        value = self.data.get(key)
        if not isinstance(value, dict):
            raise self.error(f"missing table [{key}]", key)
        return _Section(value, f"{self.where} [{key}]", self.key_path(key))

    def number(self, key: str) -> float:
        if key not in self.data:
            raise self.error(f"'{key}' is missing (a number)", key)
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(f"'{key}' must be a number, got {value!r}", key)
        if not math.isfinite(value):
            raise self.error(f"'{key}' must be finite", key)
        return float(value)

    def degrees(self, key: str, low: float, high: float) -> float:
        """A number of degrees within [low, high] (what a joint can mean), in radians."""
        value = self.number(key)
        if not low <= value <= high:
            raise self.error(f"'{key}' = {value:g}° outside {low:g}..{high:g}°", key)
        return math.radians(value)

    def degrees_list(self, key: str, low: float, high: float) -> tuple[float, ...]:
        """A list of degrees, each within [low, high], in radians."""
        values = self.numbers(key)
        for value in values:
            if not low <= value <= high:
                raise self.error(f"'{key}' holds {value:g}°, outside {low:g}..{high:g}°", key)
        return tuple(math.radians(v) for v in values)

    def degree_range(self, low: float, high: float) -> RangeLimit:
        """The table's ``min_deg``..``max_deg``, each within [low, high], min ≤ max."""
        lo, hi = self.degrees("min_deg", low, high), self.degrees("max_deg", low, high)
        if lo > hi:
            raise self.error(
                f"min_deg {math.degrees(lo):g}° > max_deg {math.degrees(hi):g}°", "min_deg"
            )
        return RangeLimit(lo, hi)

    def optional_number(self, key: str, default: float) -> float:
        return self.number(key) if key in self.data else default

    def numbers(self, key: str) -> tuple[float, ...]:
        value = self.data.get(key)
        if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            raise self.error(f"'{key}' must be a list of numbers", key)
        return tuple(float(v) for v in value)

    def radians(self, key: str) -> tuple[float, ...]:
        return tuple(math.radians(v) for v in self.numbers(key))


#: The tables of a body file's ``[limits]``.
LIMIT_TABLES = (
    "shoulder_cone",
    "axial_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_ellipse",
)


def _body_of(root: _Section) -> ArmBody:
    """The ``[body]`` table: the segment lengths, or a stature they are scaled from."""
    body_table = root.table("body").only("stature_m", "upper_arm_m", "forearm_m", "hand_m")
    given = [k for k in ("upper_arm_m", "forearm_m", "hand_m") if k in body_table.data]
    try:
        if "stature_m" in body_table.data:
            if given:  # as the shipped file's comment says; but no longer silently
                logger.warning(
                    "%s: stature_m is given, so the lengths are scaled from it and %s ignored",
                    body_table.where,
                    ", ".join(given),
                )
            return ArmBody.from_stature(body_table.number("stature_m"))
        lengths = (body_table.number("upper_arm_m"), body_table.number("forearm_m"))
        if "hand_m" not in body_table.data:  # the IK never reads it (drawings, grip offsets)
            return ArmBody(*lengths)
        return ArmBody(*lengths, body_table.number("hand_m"))
    except ConfigError as err:  # the file's name first, as every other body-file error says it
        if str(err).startswith(body_table.where):
            raise
        key = f"body.{err.key}" if err.key else "body"  # ArmBody's own checks name the length
        raise ConfigError(f"{body_table.where}: {err}", key=key) from err


def body_config_from_dict(data: dict[str, Any], where: str = "body config") -> BodyConfig:
    """Build lengths and limits from the parsed body file.

    A file without ``[limits]`` takes the shipped ones: a person's joint limits do not change
    with the arm's size, and a file that only sets lengths (for `armik urdf`, or a taller
    person) should not have to copy every limit table.

    Raises:
        ConfigError: A table or key is missing or invalid (the message names it).
    """
    root = _Section(data, where).only("body", "limits")
    if "limits" not in data and where != str(shipped_config_path("body.toml")):
        return BodyConfig(_body_of(root), _default_body().limits)
    body = _body_of(root)
    limits = root.table("limits").only(*LIMIT_TABLES)
    cone = limits.table("shoulder_cone").only("plane_deg", "max_elevation_deg", "overhead_cap_deg")
    axial = limits.table("axial_rotation").only(
        "elevation_deg", "internal_deg", "external_deg", "overhead_plane_deg", "overhead_blend_deg"
    )
    elbow = limits.table("elbow_flexion").only("min_deg", "max_deg")
    pronation = limits.table("forearm_pronation").only("min_deg", "max_deg")
    wrist = limits.table("wrist_ellipse").only(
        "a_deg", "b_deg", "alpha_deg", "adduction_centre_deg", "extension_centre_deg"
    )
    try:
        joint_limits = JointLimits(
            shoulder_cone=ShoulderCone(
                cone.radians("plane_deg"),
                cone.degrees_list("max_elevation_deg", 0.0, 180.0),
                math.radians(cone.optional_number("overhead_cap_deg", 0.0)),
            ),
            axial_rotation=_axial_rotation(axial),
            elbow_flexion=elbow.degree_range(-30.0, 180.0),  # hyperextension to straight back
            forearm_pronation=pronation.degree_range(-180.0, 180.0),
            wrist=WristEllipse(
                wrist.degrees("a_deg", 0.5, 90.0),
                wrist.degrees("b_deg", 0.5, 90.0),
                wrist.degrees("alpha_deg", -360.0, 360.0),
                wrist.degrees("adduction_centre_deg", -90.0, 90.0),
                wrist.degrees("extension_centre_deg", -90.0, 90.0),
            ),
        )
    except ConfigError as err:  # the limit classes' own checks do not know the file
        message = str(err)
        raise ConfigError(
            message if message.startswith(where) else f"{where}: {message}", key=err.key or "limits"
        ) from err
    return BodyConfig(body, joint_limits)


def _axial_rotation(axial: _Section) -> AxialRotationRange:
    """The axial-rotation table; without ``overhead_blend_deg`` it keeps the hanging chart."""
    blend = (  # elevations, where the arm can be
        axial.degrees_list("overhead_blend_deg", 0.0, 180.0)
        if "overhead_blend_deg" in axial.data
        else None
    )
    if blend is not None and len(blend) != 2:
        raise axial.error("'overhead_blend_deg' must be [from, to]", "overhead_blend_deg")
    start, end = blend if blend is not None else (math.inf, math.inf)
    return AxialRotationRange(
        axial.degrees_list("elevation_deg", 0.0, 180.0),
        axial.degrees_list("internal_deg", 0.0, 180.0),
        axial.degrees_list("external_deg", 0.0, 180.0),
        overhead_plane_rad=(
            axial.degrees("overhead_plane_deg", -180.0, 360.0)
            if "overhead_plane_deg" in axial.data
            else math.radians(45.0)
        ),
        overhead_from_rad=start,
        overhead_to_rad=end,
    )


def load_body(path: str | Path | None = None) -> BodyConfig:
    """The body file at ``path``, or the shipped default when ``path`` is None.

    Raises:
        ConfigError: The file is missing or invalid.
    """
    if path is None:
        return _default_body()
    return _read_config(path, "body.toml", body_config_from_dict)


@cache
def _default_body() -> BodyConfig:
    return _read_config(None, "body.toml", body_config_from_dict)


def _read_config(
    path: str | Path | None, shipped: str, build: Callable[[dict[str, Any], str], _T]
) -> _T:
    """A config file (``path``, or the shipped one of that name) read and built."""
    file = shipped_config_path(shipped) if path is None else Path(path)
    try:
        return build(read_toml(file), str(file))
    except ConfigError as err:  # every error of the file names it, for code too
        err.path = err.path or str(file)
        raise


def _same_file(a: Path, b: Path) -> bool:
    """True when two paths name one file (that exists), or one path not yet written."""
    try:
        return a.samefile(b)
    except OSError:  # one of them does not exist (yet)
        return a.resolve() == b.resolve()


def default_limits() -> JointLimits:
    """The joint limits of the shipped body file."""
    return _default_body().limits


def swivel_prior_from_dict(data: dict[str, Any], source: str) -> SwivelPrior:
    """Build a `SwivelPrior` from a parsed ``swivel_prior.toml`` (degrees in ``_deg`` keys).

    Raises:
        ConfigError: A key is missing or malformed (the message names the file and the key).
    """
    model = data.get("model")
    if not isinstance(model, dict):
        raise ConfigError(f"{source}: missing table [model]", key="model")
    try:
        features = tuple(model["features"])
        if features != PRIOR_FEATURES:
            raise ConfigError(
                f"{source}: model.features {list(features)} != {list(PRIOR_FEATURES)}",
                key="model.features",
            )
        provenance = data.get("provenance", {})
        return SwivelPrior(
            intercept_rad=math.radians(float(model["intercept_deg"])),
            coefficients=tuple(math.radians(float(c)) for c in model["coefficients_deg"]),
            means=tuple(float(m) for m in model["means"]),
            scales=tuple(float(s) for s in model["scales"]),
            start_swivel_default_rad=math.radians(float(model["start_swivel_default_deg"])),
            ridge_lambda=float(model["ridge_lambda"]),
            provenance=tuple((str(k), str(v)) for k, v in provenance.items()),
        )
    except KeyError as err:
        raise ConfigError(
            f"{source}: model.{err.args[0]} is missing", key=f"model.{err.args[0]}"
        ) from err
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{source}: [model]: {err}", key="model") from err
    except ConfigError as err:  # SwivelPrior's own checks: the file's name first
        if str(err).startswith(source):
            raise
        raise ConfigError(f"{source}: [model]: {err}", key=err.key or "model") from err


def swivel_prior_toml(prior: SwivelPrior) -> str:
    """The text of a ``swivel_prior.toml`` for a prior (what ``armik fit-prior`` writes)."""
    lines = [
        "# The human swivel prior of `armik solve --method human` (kinematics/swivel_prior.py):",
        "# a ridge regression of the elbow's swivel (0 = lowest elbow, > 0 out/up, degrees) on",
        "# the wrist direction, the reach and the start posture's swivel. Written by",
        "# `armik fit-prior`; refit with the command below, never edit by hand.",
        "",
        "[provenance]",
        *(f"{key} = {_toml_string(value)}" for key, value in prior.provenance),
        "",
        "[model]",
        f"features = [{', '.join(_toml_string(f) for f in PRIOR_FEATURES)}]",
        f"intercept_deg = {math.degrees(prior.intercept_rad):.6f}",
        "coefficients_deg = ["
        + ", ".join(f"{math.degrees(c):.6f}" for c in prior.coefficients)
        + "]  # per standard deviation of each feature",
        f"means = [{', '.join(f'{m:.6f}' for m in prior.means)}]",
        f"scales = [{', '.join(f'{s:.6f}' for s in prior.scales)}]",
        f"start_swivel_default_deg = {math.degrees(prior.start_swivel_default_rad):.6f}",
        f"ridge_lambda = {exact_number(prior.ridge_lambda)}",
        "",
    ]
    return "\n".join(lines)


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def load_swivel_prior(path: str | Path | None = None) -> SwivelPrior:
    """The swivel prior at ``path``, or the shipped ``config/swivel_prior.toml``.

    Raises:
        ConfigError: The file is missing or invalid.
    """
    if path is None:
        return _shipped_prior()
    return _read_config(path, "swivel_prior.toml", swivel_prior_from_dict)


@cache
def _shipped_prior() -> SwivelPrior:
    return _read_config(None, "swivel_prior.toml", swivel_prior_from_dict)


def exact_number(value: float) -> str:
    """The shortest text that reads back as ``value`` exactly (``10`` for 10.0, not ``10.0``)."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def check_writable(
    path: str | None, option: str, inputs: Iterable[tuple[str, str | None]] = ()
) -> None:
    """Fail before a command runs, not after, when an output file it names cannot be written.

    ``inputs`` are the files the command reads, as (option, path): an output onto one would
    replace what the command is about to read (``--record poses.jsonl --source poses.jsonl``).

    Raises:
        UsageError: The folder is missing or not writable, the path is a folder, or it is one
            of ``inputs``.
    """
    if not path:
        return
    target = Path(path)
    for name, given in inputs:
        if given and _same_file(target, Path(given)):
            raise UsageError(f"{option} {path} is the {name} file: writing it would replace it")
    existed = target.exists()
    try:
        with target.open("a"):
            pass
    except OSError as err:
        raise UsageError(f"{option} {path}: cannot write it ({err.strerror})") from err
    if not existed:
        target.unlink()
