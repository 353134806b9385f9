"""Measured rows made ready for prediction: what every predictor gets for one UE_ADL row.

For every measured row (``reference_data.load_adl_endpoints``), a predictor gets what Wang (1999,
§3) gave his: the measured start posture and the measured final hand pose, and predicts the
elbow, which is compared with the measured elbow. ``prepare_cases`` builds, per row, a
``MeasuredCase``:

* body: the row's own segment lengths at the key frame, ``|S−E|`` and ``|E−W|``, so the measured
  wrist is exactly reachable and the measured elbow lies on the row's own swivel circle;
* start: ``posture_from_points(start elbow, start wrist, start hand frame)``; when the start hand
  frame cannot be built, the rest posture (``MeasuredCase.start_from_rest``);
* target: the measured wrist centre and hand frame (``hand_frame_from_landmarks``). It is measured,
  so it can lie outside the model's joint limits: a solver then returns a fallback posture;
* hand-landmark deviation correction (``wrist_deviation_offsets``): the data set's hand landmark
  FB is not on the hand's midline, and where it sits differs per arm — with the hands resting on
  the table at the start, the frames read −34° to +10° of wrist deviation from arm to arm, with a
  spread of only 1–4° within an arm, and radial deviation beyond ~20° is anatomically impossible.
  Each arm's start-frame median is taken as its neutral and removed from its start and final
  hand frames (a turn about the hand's dorsal axis w). Only start frames enter it, never a final
  pose or a measured elbow, so nothing is fitted to the scores; ``correct_landmarks=False``
  turns it off (the report shows both).

Swivel: ``swivel_out`` (``reference_data.swivel_out_rad``) is 0 at the lowest elbow of the circle
and > 0 when the elbow is out/up; it is −ψ of derivations.md §6 and of ``kinematics.swivel``, so
``MeasuredCase.elbow_at_swivel_out`` turns one into an elbow on the row's circle.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from armik.errors import InputError
from armik.kinematics.body import ArmBody
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import ArmPosture, posture_from_points, rest_posture
from armik.kinematics.solver import HandTarget
from armik.kinematics.swivel import SwivelCircle, swivel_circle
from armik.kinematics.wang_parameters import WangParameters
from armik.validate.reference_data import (
    MeasuredReach,
    hand_frame_from_landmarks,
    segment_lengths_m,
    swivel_out_rad,
)

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True, eq=False)
class MeasuredCase:
    """One measured row, prepared: everything a predictor may use, and the answer to score.

    Identity-hashed (``eq=False``), so a tuple of cases can key a cache of fits.

    Attributes:
        index: Position of the row in the sequence given to ``prepare_cases``.
        row: The measured row (its key-frame elbow is the answer; predictors must not read it).
        body: The row's own segment lengths (hand length: the model's 0.08 m).
        target: Measured wrist centre and hand frame (corrected when asked).
        start: Measured start posture (corrected hand frame), or rest.
        start_from_rest: The start hand frame could not be built; ``start`` is the rest posture.
        circle: The elbow circle of the measured wrist with the row's own lengths.
        deviation_offset_rad: The arm's landmark offset removed from the hand frames (0 if off).
        limits: Joint limits of the model.
        params: Solver parameters.
    """

    index: int
    row: MeasuredReach
    body: ArmBody
    target: HandTarget
    start: ArmPosture
    start_from_rest: bool
    circle: SwivelCircle
    deviation_offset_rad: float
    limits: JointLimits
    params: WangParameters

    @property
    def participant(self) -> str:
        """The person, e.g. ``"ADL001"``."""
        return self.row.participant

    @property
    def task(self) -> str:
        """``reach_forward``, ``reach_across`` or ``drink_grasp``."""
        return self.row.task

    @property
    def measured_elbow_m(self) -> NDArray[np.float64]:
        """The person's elbow at the key frame, shape (3,) (the answer)."""
        return self.row.key.elbow_m

    @property
    def measured_swivel_out_rad(self) -> float:
        """swivel_out of the person's elbow (the answer), radians."""
        key = self.row.key
        return swivel_out_rad(key.shoulder_m, key.elbow_m, key.wrist_m)

    def swivel_out_of(self, elbow_m: NDArray[np.float64]) -> float:
        """swivel_out of an elbow about the measured shoulder→wrist axis, radians."""
        return swivel_out_rad(self.row.key.shoulder_m, elbow_m, self.row.key.wrist_m)

    def elbow_at_swivel_out(self, swivel_out: float) -> NDArray[np.float64]:
        """The elbow on the row's circle at a swivel_out angle (radians), shape (3,)."""
        return np.asarray(self.circle.elbow(-swivel_out))


def start_wrist_deviations(rows: Iterable[MeasuredReach]) -> dict[tuple[str, str], list[float]]:
    """Per arm (participant, side): the wrist adduction of every start frame, radians.

    Read from the uncorrected start hand frame; rows whose start hand frame cannot be built are
    skipped, and an arm with none gets no entry.
    """
    values: dict[tuple[str, str], list[float]] = {}
    for row in rows:
        try:
            hand = hand_frame_from_landmarks(row.start)
        except InputError:
            continue
        posture = posture_from_points(row.start.elbow_m, row.start.wrist_m, hand)
        values.setdefault((row.participant, row.side), []).append(-posture.wrist_abduction_rad)
    return values


def wrist_deviation_offsets(rows: Iterable[MeasuredReach]) -> dict[tuple[str, str], float]:
    """Per arm (participant, side): the median wrist adduction of its start frames, radians."""
    return {arm: float(np.median(v)) for arm, v in start_wrist_deviations(rows).items()}


def corrected_hand_frame(hand: np.ndarray, deviation_offset_rad: float) -> np.ndarray:
    """The hand frame turned about its dorsal axis w, removing an arm's landmark offset.

    After the turn, ``deviation_offset_rad`` of wrist adduction reads as neutral.
    """
    c, s = math.cos(deviation_offset_rad), math.sin(deviation_offset_rad)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(hand @ turn)


def measured_start(
    row: MeasuredReach, deviation_offset_rad: float = 0.0
) -> tuple[ArmPosture, bool]:
    """The row's measured start posture, or (rest, True) if its hand frame cannot be built."""
    try:
        hand = corrected_hand_frame(hand_frame_from_landmarks(row.start), deviation_offset_rad)
        return posture_from_points(row.start.elbow_m, row.start.wrist_m, hand), False
    except InputError as err:
        logger.info("%s trial %d: start posture from rest (%s)", row.source_file, row.trial, err)
        return rest_posture(), True


def measured_body(row: MeasuredReach, hand_m: float = 0.08) -> ArmBody:
    """The row's arm: |S−E| and |E−W| measured at the key frame, metres."""
    upper, fore = segment_lengths_m(row.key)
    return ArmBody(upper, fore, hand_m)


def measured_final_posture(case: MeasuredCase) -> ArmPosture:
    """The person's own final posture (measured elbow and wrist, the case's hand frame).

    For reporting how many measured postures the limits hold; predictors must not use it.
    """
    key = case.row.key
    return posture_from_points(key.elbow_m, key.wrist_m, case.target.R_shoulder_hand)


def measured_case(
    index: int,
    row: MeasuredReach,
    limits: JointLimits,
    params: WangParameters | None = None,
    deviation_offset_rad: float = 0.0,
) -> MeasuredCase:
    """Prepare one row (module docstring).

    Raises:
        InputError: The key-frame hand frame cannot be built, or the wrist is out of the row's
            own reach (a broken row).
    """
    body = measured_body(row)
    circle = swivel_circle(row.key.wrist_m, body.upper_arm_m, body.forearm_m)
    if circle is None:
        raise InputError(f"{row.source_file}: measured wrist out of reach of its own arm")
    hand = corrected_hand_frame(hand_frame_from_landmarks(row.key), deviation_offset_rad)
    start, from_rest = measured_start(row, deviation_offset_rad)
    return MeasuredCase(
        index=index,
        row=row,
        body=body,
        target=HandTarget(row.key.wrist_m, hand),
        start=start,
        start_from_rest=from_rest,
        circle=circle,
        deviation_offset_rad=deviation_offset_rad,
        limits=limits,
        params=params or WangParameters(),
    )


def prepare_cases(
    rows: Sequence[MeasuredReach],
    limits: JointLimits,
    params: WangParameters | None = None,
    *,
    correct_landmarks: bool = True,
) -> tuple[MeasuredCase, ...]:
    """Prepare every row, with or without the hand-landmark deviation correction.

    Raises:
        InputError: A degenerate row (``measured_case``).
    """
    offsets = wrist_deviation_offsets(rows) if correct_landmarks else {}
    return tuple(
        measured_case(i, row, limits, params, offsets.get((row.participant, row.side), 0.0))
        for i, row in enumerate(rows)
    )
