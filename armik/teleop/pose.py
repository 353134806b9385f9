"""The hand pose value object and the parser of the pose stream message (docs/teleop.md).

Message (a UDP datagram, or one line of a JSON Lines file)::

    {"t": 12.25, "position": [x, y, z],
     "orientation": {"matrix": [[..], [..], [..]]} | {"quat_wxyz": [w, x, y, z]}
                    | {"quat_xyzw": [x, y, z, w]},
     "enabled": true}

``t`` is in seconds, ``position`` in metres. Optional: ``enabled`` (default ``true``; ``false``
means the dead-man switch is released: hold), ``seq`` (the sender's message counter), ``gripper``
(0–1, recorded; up to 0.01 past either end is clamped), ``elbow`` (``[x, y, z]``, a measured
elbow in the same frame as ``position``: the IK then takes the in-limit swivel nearest it),
``arm`` (``"left"`` or ``"right"``: the arm of a two-arm rig the pose is for; without it, the
rig's only arm, or its right one). Any other
top-level key is ignored and reported (`unknown_fields`, with the key it may misspell), never a
reason to drop a pose: senders add fields (``"position_m"`` beside ``"position"``, a debug
``"gripper_raw"``). Only a near miss of a key the message lacks and that decides where the arm
goes or whether it may move — ``enabled`` (``"enable"``, ``"ENABLED"``, or another common name of
a dead-man switch: ``"deadman"``, ``"isEnabled"``, ``"engaged"``), ``arm`` (``"arms"``), or a
required key — is a typo, not an extra, and drops the message, as does a second switch beside
``enabled`` (``"enable": 0``, ``"deadman": "released"``, any true/false or 0/1 under a key like
``enabled``): a misspelt ``enabled`` must never keep the arm moving after the
operator lets go, nor a misspelt ``arm`` move the other arm.

Orientation: exactly one of the three keys. Quaternions of any non-zero norm are normalised (a
zero or non-finite one is rejected); the quaternion order is in the key and converted once, here,
to scipy's ``xyzw``. A matrix within ``NEAR_ROTATION_TOLERANCE`` (1e-2) of orthonormal — a tracker
printing 3 decimals or more — is replaced by the nearest rotation (polar decomposition); a worse
one, or a reflection, means a wrong convention upstream and is rejected.

``HandPose.R_body_hand`` is a 3×3 matrix (columns u, v, w of the hand frame of docs/algorithm.md in
the body frame), not a scipy ``Rotation``: the hand frame ``H`` is a matrix everywhere else in the
project (IK targets, ``hand_matrix`` in JSON), and the validation contract is stated on the matrix.
``HandPose.rotation`` gives the ``Rotation`` when one is needed.
"""

from __future__ import annotations

import difflib
import json
import math
import numbers
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from armik.errors import InputError
from armik.kinematics.frames import (
    NEAR_ROTATION_TOLERANCE,
    ORTHONORMAL_TOLERANCE,
    exact_if_near_rotation,
    orthonormality_error,
    orthonormality_error_of,
)

FloatArray = NDArray[np.float64]

ORIENTATION_KEYS = ("matrix", "quat_wxyz", "quat_xyzw")
MESSAGE_KEYS = ("t", "position", "orientation", "enabled", "seq", "gripper", "elbow", "arm")
#: The values of a message's ``arm`` (the arms a two-arm rig may have).
ARM_NAMES = ("left", "right")


class MessageFieldError(InputError):
    """One field of a pose message (or target line) is missing or malformed.

    Attributes:
        field: Dotted path of the offending field, e.g. ``"orientation.quat_wxyz[2]"``.
        problem: What is wrong with it, in words.
    """

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}", field=field)
        self.problem = problem

    def __reduce__(self) -> tuple[type, tuple[object, ...], dict[str, object]]:
        return (type(self), (self.field, self.problem), self.__dict__)  # pickles, source too


@dataclass(frozen=True, slots=True, eq=False)
class HandPose:
    """A hand pose in one frame (the operator's or the body frame), SI units.

    Arrays are copied and made read-only, so a pose can be shared between the loop, the filter and
    the recorder. Equality is identity (``eq=False``): compare poses with ``numpy.allclose``.

    Attributes:
        t_s: Time stamp, seconds (the sender's clock; only differences are meaningful).
        position_m: Wrist centre W, metres, shape (3,).
        R_body_hand: Hand frame, shape (3, 3): columns u (wrist → fingertips), v (thumb),
            w = u × v, expressed in the pose's frame (the body frame after mapping).
        enabled: False when the operator's dead-man switch is released (hold).
        elbow_m: A measured elbow in the same frame as the position, shape (3,), or None.
        gripper: The sender's gripper command, 0 (open) to 1 (closed), or None.
        seq: The sender's message counter, or None.
        arm: The arm the pose is for (`ARM_NAMES`), or None: the rig's only arm, or its right.
        received_s: When the message arrived, on the loop's clock (set by the source), or None.

    Raises:
        InputError: On construction, for a non-finite time or position, a wrong shape, or a matrix
            that is not a rotation within ``ORTHONORMAL_TOLERANCE``.
    """

    t_s: float
    position_m: FloatArray
    R_body_hand: FloatArray
    enabled: bool = True
    elbow_m: FloatArray | None = None
    gripper: float | None = None
    seq: int | None = None
    received_s: float | None = None
    arm: str | None = None

    def __post_init__(self) -> None:
        if isinstance(self.t_s, bool) or not (
            isinstance(self.t_s, numbers.Real) and math.isfinite(self.t_s)
        ):
            raise InputError(f"HandPose t_s = {self.t_s!r}: must be a finite number of seconds")
        try:
            position = np.array(self.position_m, dtype=np.float64)
            matrix = np.array(self.R_body_hand, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise InputError(
                f"HandPose: position_m and R_body_hand must be numeric ({err})"
            ) from err
        # Checks on Python floats: four poses a cycle, and numpy costs microseconds per call.
        if position.shape != (3,) or not all(map(math.isfinite, position.tolist())):
            raise InputError(f"HandPose position_m = {self.position_m!r}: must be 3 finite numbers")
        values = matrix.ravel().tolist()
        if matrix.shape != (3, 3) or not all(map(math.isfinite, values)):
            raise InputError("HandPose R_body_hand: must be a finite 3×3 matrix")
        error = orthonormality_error_of(values)
        if error > ORTHONORMAL_TOLERANCE:
            raise InputError(
                f"HandPose R_body_hand is not a rotation (error {error:.2g} > "
                f"{ORTHONORMAL_TOLERANCE:g})"
            )
        position.flags.writeable = False
        matrix.flags.writeable = False
        if self.elbow_m is not None:
            elbow = np.array(self.elbow_m, dtype=np.float64)
            if elbow.shape != (3,) or not all(map(math.isfinite, elbow.tolist())):
                raise InputError(f"HandPose elbow_m = {self.elbow_m!r}: must be 3 finite numbers")
            elbow.flags.writeable = False
            object.__setattr__(self, "elbow_m", elbow)
        object.__setattr__(self, "t_s", float(self.t_s))
        object.__setattr__(self, "position_m", position)
        object.__setattr__(self, "R_body_hand", matrix)
        object.__setattr__(self, "enabled", bool(self.enabled))

    def derived(self, **changes: Any) -> HandPose:
        """A copy with ``changes``, not checked again: for the pipeline's own transforms.

        The mapping, the filter, the clutch and the sources turn a checked pose into another by
        rotations and affine maps, which keep it a pose; checking it again at every stage cost a
        quarter of the teleop loop's IK stage. Arrays given are made read-only float64 copies
        only when they are not already.
        """
        pose = object.__new__(HandPose)
        for name in _FIELDS:
            value = changes.pop(name) if name in changes else getattr(self, name)
            if isinstance(value, np.ndarray) and (
                value.flags.writeable or value.dtype != np.float64
            ):
                value = np.array(value, dtype=np.float64)
                value.flags.writeable = False
            object.__setattr__(pose, name, value)
        if changes:
            raise TypeError(f"HandPose has no field {next(iter(changes))!r}")
        return pose

    @property
    def rotation(self) -> Rotation:
        """The hand orientation as a scipy ``Rotation`` (body ← hand)."""
        return Rotation.from_matrix(self.R_body_hand)


_FIELDS = tuple(field.name for field in fields(HandPose))


def number_from_message(value: object, field: str) -> float:
    """A finite float from a JSON number; bools and strings are rejected."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageFieldError(field, f"expected a number, got {type(value).__name__} {value!r}")
    try:
        number = float(value)
    except OverflowError:  # a JSON integer beyond any float
        raise MessageFieldError(field, "is too large to be a number of this kind") from None
    if not math.isfinite(number):
        raise MessageFieldError(field, f"{value!r} is not finite")
    return number


def _numbers(value: object, field: str, count: int) -> FloatArray:
    """``count`` finite numbers from a JSON array, shape (count,)."""
    if not isinstance(value, (list, tuple)):
        raise MessageFieldError(
            field, f"expected an array of {count} numbers, got {type(value).__name__}"
        )
    if len(value) != count:
        raise MessageFieldError(field, f"expected {count} numbers, got {len(value)}")
    return np.array([number_from_message(item, f"{field}[{i}]") for i, item in enumerate(value)])


#: A device coordinate beyond this (metres) is no position: a room-scale tracker's origin is
#: metres away, never kilometres; 1e308 passed as "finite" and overflowed the filter's speed.
MAX_DEVICE_COORDINATE_M = 1000.0


def position_from_message(value: object, field: str = "position") -> FloatArray:
    """Parse a position ``[x, y, z]`` (metres) into an array, shape (3,).

    Raises:
        MessageFieldError: Not an array of 3 finite numbers, or one beyond
            ``MAX_DEVICE_COORDINATE_M`` (the message names ``field``).
    """
    position = _numbers(value, field, 3)
    if float(np.max(np.abs(position))) > MAX_DEVICE_COORDINATE_M:
        what = "elbow position" if field == "elbow" else "hand position"
        raise MessageFieldError(
            field, f"a coordinate beyond {MAX_DEVICE_COORDINATE_M:g} m is no {what}"
        )
    return position


def elbow_from_message(value: object) -> FloatArray:
    """Parse a measured elbow ``[x, y, z]`` (metres, the position's frame), shape (3,).

    It is a point of the device's frame, whose origin is not the shoulder: how far it lies from
    the shoulder is checked once mapped (the teleop loop drops a hint beyond
    ``armik.kinematics.target.MAX_ELBOW_HINT_M``, and keeps the pose).

    Raises:
        MessageFieldError: Not 3 finite numbers, or one beyond ``MAX_DEVICE_COORDINATE_M``.
    """
    return position_from_message(value, "elbow")


def matrix_from_rows(value: object, field: str) -> FloatArray:
    """Parse a rotation matrix given as 3 rows of 3 numbers, shape (3, 3).

    A matrix within ``NEAR_ROTATION_TOLERANCE`` of orthonormal is made exact (its nearest
    rotation: ``frames.exact_if_near_rotation``), unless it already is to ``EXACT_ENOUGH``: later
    products (the operator mapping, the clutch) must not grow a rounding error past the strict
    check of ``HandPose``.

    Raises:
        MessageFieldError: Wrong shape, a non-finite entry, a reflection, or farther than
            ``NEAR_ROTATION_TOLERANCE`` from a rotation.
    """
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise MessageFieldError(field, "expected 3 rows of 3 numbers")
    matrix = np.array([_numbers(row, f"{field}[{i}]", 3) for i, row in enumerate(value)])
    if np.linalg.det(matrix) < 0.0:
        raise MessageFieldError(field, "determinant is negative (a reflection, not a rotation)")
    error = orthonormality_error(matrix)
    if error > NEAR_ROTATION_TOLERANCE:
        raise MessageFieldError(
            field,
            f"not a rotation (max |RᵀR − I|, |det − 1| = {error:.2g} > "
            f"{NEAR_ROTATION_TOLERANCE:g}): check the convention (rows vs columns, units)",
        )
    return exact_if_near_rotation(matrix)


def orientation_from_message(value: object, field: str = "orientation") -> FloatArray:
    """Parse an orientation object into a rotation matrix ``R_body_hand``, shape (3, 3).

    Args:
        value: ``{"matrix": rows}``, ``{"quat_wxyz": [w, x, y, z]}`` or
            ``{"quat_xyzw": [x, y, z, w]}`` — exactly one key.
        field: Name used in error messages (``"orientation"`` in a pose message).

    Raises:
        MessageFieldError: Not an object, no key or several keys, an unknown key, a zero or
            non-finite quaternion, or a matrix that is not a rotation.
    """
    if not isinstance(value, dict):
        raise MessageFieldError(field, f"expected an object, got {type(value).__name__}")
    unknown = sorted(set(value) - set(ORIENTATION_KEYS))
    if unknown:
        raise MessageFieldError(
            field, f"unknown key {unknown[0]!r} (expected one of {', '.join(ORIENTATION_KEYS)})"
        )
    given = [key for key in ORIENTATION_KEYS if key in value]
    if len(given) != 1:
        found = " and ".join(repr(key) for key in given) if given else "none"
        raise MessageFieldError(
            field, f"give exactly one of {', '.join(ORIENTATION_KEYS)}; got {found}"
        )
    key = given[0]
    if key == "matrix":
        return matrix_from_rows(value[key], f"{field}.matrix")
    quat = _numbers(value[key], f"{field}.{key}", 4)
    largest = float(np.abs(quat).max())
    if largest == 0.0:
        raise MessageFieldError(f"{field}.{key}", "zero quaternion has no orientation")
    # Any non-zero norm is a direction (DESIGN.md): scaled by its largest component first, so
    # that neither 1e300 nor 1e-300 over- or underflows the norm.
    quat = quat / largest
    xyzw = np.roll(quat, -1) if key == "quat_wxyz" else quat
    matrix: FloatArray = Rotation.from_quat(xyzw / float(np.linalg.norm(xyzw))).as_matrix()
    return matrix


#: Other names a device may give its dead-man switch (compared as `_spelling` reads them): a
#: message carrying one is refused, as a typo of ``enabled`` is, never taken as "still enabled".
DEAD_MAN_NAMES = frozenset({"deadman", "isenabled", "enable", "engaged", "isengaged"})


#: How far past 0 or 1 a gripper value may be (a trigger's rounding, float arithmetic: 1.0000001
#: dropped the whole pose); it is clamped to 0..1.
GRIPPER_SLACK = 0.01
#: The keys whose misspelling, where the message lacks them, drops it (module docstring).
DECISIVE_KEYS = frozenset({"t", "position", "orientation", "enabled", "arm"})


def _spelling(key: str) -> str:
    """A key as compared with armik's: lower case, without ``_`` and ``-`` (``"Is_Enabled"``)."""
    return key.lower().replace("_", "").replace("-", "")


def misspelt_field(key: str) -> str | None:
    """The message key ``key`` may be a misspelling of (`MESSAGE_KEYS`), or None."""
    near = difflib.get_close_matches(_spelling(key), MESSAGE_KEYS, n=1, cutoff=0.8)
    if near:
        return near[0]
    return "enabled" if _spelling(key) in DEAD_MAN_NAMES else None


def pose_from_message(obj: object) -> HandPose:
    """Parse a decoded pose message (see the module docstring) into a ``HandPose``.

    Raises:
        MessageFieldError: A field is missing, unknown or malformed; the message names it.
    """
    if not isinstance(obj, dict):
        raise MessageFieldError("message", f"expected a JSON object, got {type(obj).__name__}")
    for key in unknown_fields(obj):
        meant = misspelt_field(key)
        value = obj[key]
        switch = meant == "enabled" and (  # a second switch beside enabled: which one is it?
            _spelling(key) in DEAD_MAN_NAMES or isinstance(value, bool) or value in (0, 1)
        )
        if meant in DECISIVE_KEYS and (meant not in obj or switch):  # never move on a typo
            raise MessageFieldError(key, f"unknown field; did you mean {meant!r}?")
    for key in ("t", "position", "orientation"):
        if key not in obj:
            raise MessageFieldError(key, "missing")
    enabled = obj.get("enabled", True)
    if not isinstance(enabled, bool):
        raise MessageFieldError("enabled", f"expected true or false, got {enabled!r}")
    gripper = None
    if obj.get("gripper") is not None:
        gripper = number_from_message(obj["gripper"], "gripper")
        if not -GRIPPER_SLACK <= gripper <= 1.0 + GRIPPER_SLACK:
            raise MessageFieldError("gripper", f"{gripper!r} outside 0 (open) .. 1 (closed)")
        gripper = min(max(gripper, 0.0), 1.0)
    seq = obj.get("seq")
    if seq is not None and (isinstance(seq, bool) or not isinstance(seq, int)):
        raise MessageFieldError("seq", f"expected an integer, got {seq!r}")
    elbow = obj.get("elbow")
    arm = obj.get("arm")
    if arm is not None and arm not in ARM_NAMES:
        raise MessageFieldError("arm", f'expected "left" or "right", got {arm!r}')
    return HandPose(
        t_s=number_from_message(obj["t"], "t"),
        position_m=position_from_message(obj["position"]),
        R_body_hand=orientation_from_message(obj["orientation"]),
        enabled=enabled,
        elbow_m=None if elbow is None else elbow_from_message(elbow),
        gripper=gripper,
        seq=seq,
        arm=arm,
    )


def unknown_fields(obj: object) -> tuple[str, ...]:
    """The top-level keys of a decoded message that armik does not read (ignored, reported)."""
    if not isinstance(obj, dict):
        return ()
    return tuple(sorted(str(k) for k in set(obj) - set(MESSAGE_KEYS)))


def _reject_constant(name: str) -> Any:
    """Refuse the non-standard JSON constants NaN and Infinity that Python accepts by default."""
    raise MessageFieldError("message", f"{name} is not valid JSON (numbers must be finite)")


def load_json(text: str | bytes) -> Any:
    """Decode strict JSON (no NaN/Infinity), raising a one-line ``MessageFieldError``.

    Raises:
        MessageFieldError: The text is not valid UTF-8 JSON.
    """
    try:
        if isinstance(text, bytes):
            text = text.decode("utf-8")  # RFC 8259: JSON exchanged between systems is UTF-8
        # A byte-order mark (a file saved by some Windows editors) is no part of the JSON:
        # RFC 8259 lets a parser ignore it, and rejecting the line would be needlessly strict.
        return json.loads(
            text.removeprefix("\ufeff"),
            parse_constant=_reject_constant,
            object_pairs_hook=_without_repeated_keys,
        )
    except UnicodeDecodeError as err:
        raise MessageFieldError("message", "not UTF-8 text") from err
    except json.JSONDecodeError as err:
        problem = f"not valid JSON: {err.msg} at column {err.colno}"
        raise MessageFieldError("message", problem) from err
    except RecursionError:  # "[[[[…" a thousand deep: a garbled datagram, not a pose
        raise MessageFieldError("message", "JSON nested too deeply to be a pose") from None
    except ValueError as err:  # an integer of over 4300 digits: Python's conversion limit
        raise MessageFieldError("message", "a number of over 4300 digits: no pose has one") from err


def _without_repeated_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object as a dict; a key given twice is refused, not taken last-wins.

    ``{"enabled": false, "enabled": true}`` would otherwise keep the arm moving on a message
    whose sender meant something else by one of them.
    """
    obj: dict[str, Any] = {}
    for key, value in pairs:
        if key in obj:
            raise MessageFieldError(key, "given twice in one object")
        obj[key] = value
    return obj


def pose_from_json(text: str | bytes) -> HandPose:
    """Parse one pose message from JSON text.

    Raises:
        MessageFieldError: Invalid JSON (NaN and Infinity included) or a bad field.
    """
    return pose_from_message(load_json(text))


def message_from_pose(pose: HandPose) -> dict[str, Any]:
    """The pose as a message dict (orientation as ``matrix``), the inverse of ``pose_from_message``.

    Used to record raw poses so a recording can be replayed through ``FilePoseSource``.
    """
    message: dict[str, Any] = {
        "t": pose.t_s,
        "position": pose.position_m.tolist(),
        "orientation": {"matrix": pose.R_body_hand.tolist()},
        "enabled": pose.enabled,
    }
    if pose.elbow_m is not None:
        message["elbow"] = pose.elbow_m.tolist()
    if pose.gripper is not None:
        message["gripper"] = pose.gripper
    if pose.seq is not None:
        message["seq"] = pose.seq
    if pose.arm is not None:
        message["arm"] = pose.arm
    return message
