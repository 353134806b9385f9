"""Measured human arm postures: the UE_ADL end-of-reach and cup-grasp key frames.

The data file `data/ue_adl_endpoints.csv` and its README (`data/ue_adl_endpoints.README.md`, which
carries the MIT licence and the citation of the source, Huang 2021, UE_ADLdatabase, San Francisco
State University) ship as package data. The file is in millimetres and degrees; this module turns
every value into metres and radians once, on load, and checks each cell (a bad cell is a one-line
`ReferenceDataError` naming the file, line and column).

Points are in the body frame of docs/algorithm.md (X lateral, Y anterior, Z up), origin at that
instant's estimated gleno-humeral centre; left-arm rows are already mirrored in the file (X
negated), so every row reads as a right arm and `side` only records which arm it was.
`swivel_out_rad` and `elbow_flexion_from_points_rad` recompute the README's derived columns from the
points.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from importlib.resources import files
from typing import TextIO

import numpy as np
from numpy.typing import NDArray

from armik.errors import InputError

DATA_FILE = "ue_adl_endpoints.csv"
#: SHA-256 of the shipped ``DATA_FILE``: every published figure comes from exactly these bytes
#: (``config/swivel_prior.toml`` records the same hash), so a changed or cut file is refused.
DATA_SHA256 = "1d8138723282707d2863eac7263ecf97c0c0d0b6f1a0448f0da486602653cdf6"

_KEY_POINTS = {
    "greater_tubercle_m": "GTH",
    "elbow_m": "E",  # mid-epicondyles
    "wrist_m": "W",  # mid-styloids
    "lateral_epicondyle_m": "LEP",
    "medial_epicondyle_m": "MEP",
    "radial_styloid_m": "SPR",
    "ulnar_styloid_m": "SPU",
    "finger_base_m": "FB",
    "thumb_m": "THUM",
    "fingertip_m": "FTP",  # index fingertip marker
    "sternum_m": "STRN",
}
_START_POINTS = ("elbow_m", "wrist_m", "radial_styloid_m", "ulnar_styloid_m", "finger_base_m")
_TEXT_COLUMNS = ("source_file", "participant", "sex", "side", "task")
_INT_COLUMNS = ("trial", "frame", "start_frame")
_FLOAT_COLUMNS = ("height_m", "upper_arm_mm", "lower_arm_mm", "cluster_fit_rms_mm")
_CHOICES = {"sex": ("F", "M"), "side": ("R", "L")}


class ReferenceDataError(InputError):
    """A reference-data file is missing a column or holds a bad cell.

    Attributes:
        path: The file, as given.
        line: 1-based line in the file (1 = the header).
        column: The column name.
    """

    def __init__(self, path: str, line: int, column: str, problem: str) -> None:
        super().__init__(
            f"{path}: line {line}, column '{column}': {problem}",
            field=column,
            source=path,
            line=line,
        )
        self.path, self.column, self.problem = path, column, problem

    def __reduce__(self) -> tuple[type, tuple[object, ...]]:
        return (type(self), (self.path, self.line, self.column, self.problem))  # pickles


@dataclass(frozen=True, slots=True, eq=False)
class Landmarks:
    """Landmarks of one instant, body frame, metres, each shape (3,), shoulder centre = origin.

    The key frame has all of them; the start frame only elbow, wrist, both styloids and the finger
    base (the others are None).

    Attributes:
        elbow_m: E, the mid-epicondyles (elbow centre).
        wrist_m: W, the mid-styloids (wrist centre).
        radial_styloid_m: SPR, radial styloid.
        ulnar_styloid_m: SPU, ulnar styloid.
        finger_base_m: FB, a hand landmark of the dataset (finger base).
        greater_tubercle_m: GTH, greater tubercle (the shoulder centre is estimated from it).
        lateral_epicondyle_m: LEP, lateral epicondyle.
        medial_epicondyle_m: MEP, medial epicondyle.
        thumb_m: THUM, a hand landmark of the dataset (thumb).
        fingertip_m: FTP, index fingertip marker.
        sternum_m: STRN, sternum marker.
    """

    elbow_m: NDArray[np.float64]
    wrist_m: NDArray[np.float64]
    radial_styloid_m: NDArray[np.float64]
    ulnar_styloid_m: NDArray[np.float64]
    finger_base_m: NDArray[np.float64]
    greater_tubercle_m: NDArray[np.float64] | None = None
    lateral_epicondyle_m: NDArray[np.float64] | None = None
    medial_epicondyle_m: NDArray[np.float64] | None = None
    thumb_m: NDArray[np.float64] | None = None
    fingertip_m: NDArray[np.float64] | None = None
    sternum_m: NDArray[np.float64] | None = None

    @property
    def shoulder_m(self) -> NDArray[np.float64]:
        """The shoulder centre S, the origin, shape (3,)."""
        return np.zeros(3)


@dataclass(frozen=True, slots=True, eq=False)
class MeasuredReach:
    """One row of the file: a measured right-arm (or mirrored left-arm) posture, SI units.

    Attributes:
        source_file: The dataset's trial file the row comes from (``ADL001/ADL001FR1.csv``).
        participant: The person (``ADL001`` … ``ADL008``).
        sex: ``"F"`` or ``"M"``, from the dataset's participant table.
        height_m: Stature, from the dataset's participant table.
        task: ``reach_forward``, ``reach_across`` or ``drink_grasp``.
        trial: The trial of that task and arm, 1–5.
        frame: The key frame (1-based, 100 Hz): end of the reach, or the cup grasped.
        start_frame: The start frame (hands resting on the table).
        cluster_fit_rms_m: The worst median fit residual of the three marker clusters.
        upper_arm_m: Tape-measured upper arm (from the acromion, so ≈ 30 mm longer than |S−E|).
        lower_arm_m: Tape-measured forearm.
        side: The arm recorded, "R" or "L"; the points are already mirrored to a right arm.
        key: Landmarks at the key frame (end of reach or cup grasped).
        start: Landmarks at the start frame, relative to that instant's shoulder centre.
        shoulder_shift_m: Shoulder centre at the key frame minus at the start, shape (3,).
        swivel_out_rad: The file's swivel angle (> 0 elbow out/up), see `swivel_out_rad`.
        elbow_flexion_rad: The file's elbow flexion (0 = straight).
    """

    source_file: str
    participant: str
    sex: str
    height_m: float
    upper_arm_m: float
    lower_arm_m: float
    side: str
    task: str
    trial: int
    frame: int
    start_frame: int
    cluster_fit_rms_m: float
    key: Landmarks
    start: Landmarks
    shoulder_shift_m: NDArray[np.float64]
    swivel_out_rad: float
    elbow_flexion_rad: float


def required_columns() -> list[str]:
    """Return the names of the columns the loader reads (all 65 of the shipped file)."""
    xyz = [f"{n}_{a}_mm" for n in _KEY_POINTS.values() for a in "xyz"]
    start = [f"start_{_KEY_POINTS[n]}_{a}_mm" for n in _START_POINTS for a in "xyz"]
    shift = [f"shoulder_shift_{a}_mm" for a in "xyz"]
    tail = ["swivel_out_deg", "elbow_flexion_deg"]
    return [*_TEXT_COLUMNS, *_INT_COLUMNS, *_FLOAT_COLUMNS, *xyz, *start, *shift, *tail]


class _Row:
    """One CSV row with the file position, for error messages."""

    def __init__(self, path: str, line: int, cells: dict[str, str | None]) -> None:
        self.path, self.line, self.cells = path, line, cells

    def text(self, column: str) -> str:
        value = (self.cells.get(column) or "").strip()
        choices = _CHOICES.get(column)
        if not value or (choices is not None and value not in choices):
            expected = f"one of {', '.join(choices)}" if choices else "a non-empty text"
            raise ReferenceDataError(self.path, self.line, column, f"'{value}' is not {expected}")
        return value

    def number(self, column: str) -> float:
        raw = (self.cells.get(column) or "").strip()
        try:
            value = float(raw)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise ReferenceDataError(self.path, self.line, column, f"'{raw}' is not a number")
        return value

    def integer(self, column: str) -> int:
        value = self.number(column)
        if not value.is_integer():
            raise ReferenceDataError(self.path, self.line, column, f"{value} is not an integer")
        return int(value)

    def point_m(self, prefix: str) -> NDArray[np.float64]:
        point = np.array([self.number(f"{prefix}_{a}_mm") / 1000.0 for a in "xyz"])
        point.setflags(write=False)  # the dataclasses are frozen; so are their arrays
        return point


def _reach(row: _Row) -> MeasuredReach:
    return MeasuredReach(
        source_file=row.text("source_file"),
        participant=row.text("participant"),
        sex=row.text("sex"),
        height_m=row.number("height_m"),
        upper_arm_m=row.number("upper_arm_mm") / 1000.0,
        lower_arm_m=row.number("lower_arm_mm") / 1000.0,
        side=row.text("side"),
        task=row.text("task"),
        trial=row.integer("trial"),
        frame=row.integer("frame"),
        start_frame=row.integer("start_frame"),
        cluster_fit_rms_m=row.number("cluster_fit_rms_mm") / 1000.0,
        key=Landmarks(**{name: row.point_m(col) for name, col in _KEY_POINTS.items()}),
        start=Landmarks(
            **{name: row.point_m(f"start_{_KEY_POINTS[name]}") for name in _START_POINTS}
        ),
        shoulder_shift_m=row.point_m("shoulder_shift"),
        swivel_out_rad=math.radians(row.number("swivel_out_deg")),
        elbow_flexion_rad=math.radians(row.number("elbow_flexion_deg")),
    )


def _parse(stream: TextIO, path: str) -> Iterator[MeasuredReach]:
    reader = csv.DictReader(stream)
    header = reader.fieldnames or []
    for column in required_columns():
        if column not in header:
            raise ReferenceDataError(path, 1, column, "missing from the header")
    for cells in reader:
        yield _reach(_Row(path, reader.line_num, cells))


def load_adl_endpoints(path: str | os.PathLike[str] | None = None) -> list[MeasuredReach]:
    """Load the measured postures (240 rows in the shipped file), in file order.

    Args:
        path: A CSV in the layout of `data/ue_adl_endpoints.README.md`; None = the shipped file.

    Returns:
        One `MeasuredReach` per data row, metres and radians.

    Raises:
        ReferenceDataError: A required column is missing, or a cell is empty, not a number
            (or not an integer / not an allowed value where one is required).
        InputError: The file cannot be read.
    """
    if path is None:
        return list(_parse(io.StringIO(shipped_data_text(), newline=""), SHIPPED_NAME))
    try:
        with open(path, encoding="utf-8", newline="") as stream:
            return list(_parse(stream, os.fspath(path)))
    except OSError as err:
        raise InputError(f"cannot read reference data '{os.fspath(path)}': {err.strerror}") from err


SHIPPED_NAME = f"armik.validate/data/{DATA_FILE}"


def shipped_data_text() -> str:
    """The shipped measured-data file, checked to be the bytes the figures were made from.

    Raises:
        InputError: The file is missing, unreadable, or not those bytes (cut short, edited):
            armik's install is damaged.
    """
    try:
        data = (files("armik.validate") / "data" / DATA_FILE).read_bytes()
    except OSError as err:
        raise InputError(
            f"the shipped reference data {SHIPPED_NAME} cannot be read ({err.strerror}): "
            "reinstall armik (pip install --force-reinstall armik)",
            source=SHIPPED_NAME,
        ) from err
    digest = hashlib.sha256(data).hexdigest()
    if digest != DATA_SHA256:
        raise InputError(
            f"the shipped reference data {SHIPPED_NAME} is not the published file (SHA-256 "
            f"{digest[:12]}…, {len(data)} bytes; expected {DATA_SHA256[:12]}…): reinstall armik "
            "(pip install --force-reinstall armik)",
            source=SHIPPED_NAME,
        )
    return data.decode("utf-8")


def _unit(vector: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    norm = float(np.linalg.norm(vector))
    if norm < 1e-9:
        raise InputError(f"cannot build a direction from {what}: the points coincide")
    return vector / norm


def hand_frame_from_landmarks(landmarks: Landmarks) -> NDArray[np.float64]:
    """Build the measured hand frame `H` (docs/algorithm.md), columns u, v, w in the body frame.

    Best effort, the same recipe for the key and the start frame (the start frame has no thumb):

    * `u = unit(FB − W)`: wrist centre to the dataset's hand landmark FB ("finger base"; the README
      only says it is a calibrated hand point), the hand long axis. The fingertip marker FTP is
      not used: the fingers curl around the cup in `drink_grasp`.
    * `v` = the radial direction `SPR − SPU` (ulnar to radial styloid), made orthogonal to `u`
      (Gram–Schmidt), as the thumb direction. The styloids ride on the forearm, but with the
      universal wrist of derivations.md §1 the forearm's radial axis lies in the hand's (u, v)
      plane, so this is the hand's v for any wrist flexion and deviation. THUM is not used: it moves
      with the thumb's own joints (its direction differs from this v by a median 73° on the
      shipped file).
    * `w = u × v` (dorsal for a right hand), so `H` is orthonormal and right-handed.

    Args:
        landmarks: Key-frame or start-frame landmarks (metres, body frame).

    Returns:
        The rotation matrix, shape (3, 3).

    Raises:
        InputError: The landmarks are degenerate (FB on W, or the styloid line along u).
    """
    u = _unit(landmarks.finger_base_m - landmarks.wrist_m, "wrist and finger base")
    radial = landmarks.radial_styloid_m - landmarks.ulnar_styloid_m
    v = _unit(radial - float(radial @ u) * u, "the styloid line orthogonal to the hand axis")
    return np.column_stack([u, v, np.cross(u, v)])


def segment_lengths_m(landmarks: Landmarks) -> tuple[float, float]:
    """Return the measured upper-arm |S−E| and forearm |E−W| lengths, metres."""
    upper = float(np.linalg.norm(landmarks.elbow_m - landmarks.shoulder_m))
    return upper, float(np.linalg.norm(landmarks.wrist_m - landmarks.elbow_m))


def elbow_flexion_from_points_rad(
    shoulder_m: NDArray[np.float64], elbow_m: NDArray[np.float64], wrist_m: NDArray[np.float64]
) -> float:
    """Return the angle between S→E and E→W, radians (0 = straight), as the README defines it."""
    upper = _unit(elbow_m - shoulder_m, "shoulder and elbow")
    fore = _unit(wrist_m - elbow_m, "elbow and wrist")
    return math.acos(max(-1.0, min(1.0, float(upper @ fore))))


def swivel_out_rad(
    shoulder_m: NDArray[np.float64], elbow_m: NDArray[np.float64], wrist_m: NDArray[np.float64]
) -> float:
    """Return the README's `swivel_out` angle of the elbow about the shoulder–wrist axis, radians.

    `n = unit(W − S)`; the circle centre `c` is the foot of E on that axis; `u = unit(−Z ⟂ n)`,
    `v = u × n`; angle `= atan2((E − c)·v, (E − c)·u)`: zero for the lowest elbow, > 0 when the
    elbow moves out/up. This is minus the right-handed swivel ψ of derivations.md §6.

    Raises:
        InputError: The shoulder–wrist axis is vertical or degenerate (the zero is undefined).
    """
    n = _unit(wrist_m - shoulder_m, "shoulder and wrist")
    down = np.array([0.0, 0.0, -1.0])
    u = _unit(down - float(down @ n) * n, "a vertical shoulder-wrist axis")
    v = np.cross(u, n)
    radial = (elbow_m - shoulder_m) - float((elbow_m - shoulder_m) @ n) * n
    return math.atan2(float(radial @ v), float(radial @ u))
