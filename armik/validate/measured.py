"""Predicted elbows against measured human elbows (UE_ADL end-of-reach and cup-grasp frames).

For every measured row (``reference_data.load_adl_endpoints``), the solver gets what Wang (1999,
§3) gave his: the measured start posture and the measured final hand pose; it predicts the elbow,
which is compared with the measured elbow. Per row:

* body: the row's own segment lengths at the key frame, ``|S−E|`` and ``|E−W|``, so the measured
  wrist is exactly reachable and every predicted elbow on the swivel circle is a candidate;
* start: ``posture_from_points(start elbow, start wrist, start hand frame)``; when the start hand
  frame cannot be built, the rest posture (``MeasuredPrediction.start_from_rest``);
* target: the measured wrist centre and hand frame (``hand_frame_from_landmarks``). It is measured,
  so it can lie outside the model's joint limits: the solver then returns a fallback posture, and
  ``converged`` says so;
* hand-frame deviation offset (``wrist_deviation_offsets``): the data set's hand landmark FB is
  not on the hand's midline, and where it sits differs per arm — with the hands resting on the
  table at the start, the frames read −34° to +10° of wrist deviation from arm to arm, with a
  spread of only 1–4° within an arm, and radial deviation beyond ~20° is anatomically impossible.
  Each arm's start-frame median is taken as its neutral and removed from its start and final hand
  frames (a turn about the hand's dorsal axis w). Only start frames enter it, never a final pose
  or a measured elbow, so nothing is fitted to the scores.

Methods (``PREDICTORS``): the solver's ``optimization``, ``rules`` and ``middle`` (middle of the
feasible swivel arc), the ``lowest`` elbow of the swivel circle (ψ = 0, no limits, no behaviour)
and ``dls``, the generic damped-least-squares IK (``kinematics.dls``) started from rest.

Errors: the elbow error is ``|E_pred − E_meas|``. The swivel error is
``swivel_out(E_pred) − swivel_out(E_meas)``, both about the *measured* shoulder→wrist axis
(``reference_data.swivel_out_rad``: 0 = lowest elbow, > 0 = elbow out/up, i.e. −ψ of gaps.md §4),
so a **positive swivel error means the predicted elbow is more out/up than the person's**.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from armik.errors import InputError
from armik.kinematics.body import ArmBody
from armik.kinematics.dls import solve_dls
from armik.kinematics.frames import wrap_angle
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import (
    ArmPosture,
    forward_kinematics,
    posture_from_points,
    rest_posture,
)
from armik.kinematics.solver import HandTarget, Method, solve
from armik.kinematics.swivel import swivel_circle
from armik.kinematics.wang1999 import WangParameters
from armik.validate.reference_data import (
    MeasuredReach,
    hand_frame_from_landmarks,
    segment_lengths_m,
    swivel_out_rad,
)

logger = logging.getLogger(__name__)

#: Every predictor compare_measured knows, in report order.
PREDICTORS: tuple[str, ...] = ("optimization", "rules", "middle", "lowest", "dls")
_SOLVER_METHODS = ("optimization", "rules", "middle")


@dataclass(frozen=True, slots=True)
class MeasuredPrediction:
    """One predictor's elbow for one measured row.

    Attributes:
        row_index: Index of the row in the sequence given to ``compare_measured``.
        participant: e.g. ``"ADL001"``.
        task: ``reach_forward``, ``reach_across`` or ``drink_grasp``.
        method: A name of ``PREDICTORS``.
        elbow_error_m: |E_pred − E_meas|, metres.
        swivel_error_rad: swivel_out(E_pred) − swivel_out(E_meas); > 0 predicted more out/up.
        converged: The predictor reached the measured hand pose inside its limits (``lowest``:
            always True, it has no limits; ``dls``: reached the pose inside its joint boxes).
        fallback: The solver's fallback (None, ``"swivel"``, ``"closest_in_limits"``).
        start_from_rest: The measured start hand frame could not be built; rest was used.
    """

    row_index: int
    participant: str
    task: str
    method: str
    elbow_error_m: float
    swivel_error_rad: float
    converged: bool
    fallback: str | None
    start_from_rest: bool


@dataclass(frozen=True, slots=True)
class ErrorSummary:
    """Statistics of a group of predictions (one task × method, or all tasks).

    Attributes:
        task: The task, or ``"all"``.
        method: The predictor.
        count: Rows in the group.
        mean_m, median_m, p90_m: Elbow error statistics, metres.
        swivel_bias_rad: Mean signed swivel error (> 0 predicted elbow more out/up).
        swivel_mae_rad: Mean absolute swivel error.
        converged: Rows whose target was reached inside the limits.
        fallbacks: Rows finished by a solver fallback.
    """

    task: str
    method: str
    count: int
    mean_m: float
    median_m: float
    p90_m: float
    swivel_bias_rad: float
    swivel_mae_rad: float
    converged: int
    fallbacks: int


@dataclass(frozen=True, slots=True)
class MeasuredComparison:
    """All predictions and their summaries (``compare_measured``)."""

    predictions: tuple[MeasuredPrediction, ...]
    summaries: tuple[ErrorSummary, ...]
    methods: tuple[str, ...]
    tasks: tuple[str, ...]
    rows: int
    starts_from_rest: int

    def summary(self, task: str, method: str) -> ErrorSummary:
        """The summary of one task (or ``"all"``) and method.

        Raises:
            KeyError: No such group.
        """
        for item in self.summaries:
            if item.task == task and item.method == method:
                return item
        raise KeyError((task, method))

    def converged_rows(self, method: str = "optimization") -> frozenset[int]:
        """Rows whose target ``method`` reached inside the limits without a fallback."""
        return frozenset(
            p.row_index
            for p in self.predictions
            if p.method == method and p.converged and p.fallback is None
        )


def wrist_deviation_offsets(rows: Iterable[MeasuredReach]) -> dict[tuple[str, str], float]:
    """Per arm (participant, side): the median wrist adduction of its start frames, radians.

    Rows whose start hand frame cannot be built are skipped; an arm with none gets no entry.
    """
    values: dict[tuple[str, str], list[float]] = {}
    for row in rows:
        try:
            hand = hand_frame_from_landmarks(row.start)
        except InputError:
            continue
        posture = posture_from_points(row.start.elbow_m, row.start.wrist_m, hand)
        values.setdefault((row.participant, row.side), []).append(-posture.wrist_abduction_rad)
    return {arm: float(np.median(v)) for arm, v in values.items()}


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


def predict_elbow(
    row: MeasuredReach,
    method: str,
    limits: JointLimits,
    params: WangParameters | None = None,
    deviation_offset_rad: float = 0.0,
) -> tuple[np.ndarray, bool, str | None, bool]:
    """(predicted elbow (3,), converged, fallback, start_from_rest) of one predictor for a row.

    ``params`` are the solver's (default: the paper's); they do not affect ``lowest`` and ``dls``.
    ``deviation_offset_rad`` is the row's arm offset (``wrist_deviation_offsets``).

    Raises:
        InputError: Unknown method, or the key-frame hand frame cannot be built.
    """
    body = measured_body(row)
    wrist = row.key.wrist_m
    hand = corrected_hand_frame(hand_frame_from_landmarks(row.key), deviation_offset_rad)
    if method == "lowest":
        circle = swivel_circle(wrist, body.upper_arm_m, body.forearm_m)
        if circle is None:
            raise InputError(f"{row.source_file}: measured wrist out of reach of its own arm")
        return circle.elbow(0.0), True, None, False
    if method == "dls":
        outcome = solve_dls(wrist, hand, rest_posture(), body)
        return forward_kinematics(outcome.posture, body).elbow, outcome.converged, None, False
    if method not in _SOLVER_METHODS:
        raise InputError(f"unknown predictor {method!r}; choose from {', '.join(PREDICTORS)}")
    start, from_rest = measured_start(row, deviation_offset_rad)
    solver_method = cast(Method, method)  # checked against _SOLVER_METHODS above
    target = HandTarget(wrist, hand)
    result = solve(target, start, body=body, limits=limits, method=solver_method, params=params)
    return result.points.elbow, result.converged, result.fallback, from_rest


def compare_measured(
    rows: Sequence[MeasuredReach],
    limits: JointLimits,
    methods: Iterable[str] = PREDICTORS,
    params: WangParameters | None = None,
) -> MeasuredComparison:
    """Predict every row's elbow with every method and compare it with the measured elbow.

    Args:
        rows: Measured rows (``load_adl_endpoints()`` or a subset).
        limits: Joint limits of the model.
        methods: Names from ``PREDICTORS``.
        params: Solver parameters (default: the paper's weights and steps).

    Returns:
        Every prediction, and summaries per task and over all tasks (module docstring).

    Raises:
        InputError: An unknown method or a degenerate row.
    """
    methods = tuple(methods)
    predictions = []
    from_rest_rows = set()
    offsets = wrist_deviation_offsets(rows)
    for index, row in enumerate(rows):
        measured_out = swivel_out_rad(row.key.shoulder_m, row.key.elbow_m, row.key.wrist_m)
        offset = offsets.get((row.participant, row.side), 0.0)
        for method in methods:
            elbow, converged, fallback, from_rest = predict_elbow(
                row, method, limits, params, offset
            )
            if from_rest:
                from_rest_rows.add(index)
            predicted_out = swivel_out_rad(row.key.shoulder_m, elbow, row.key.wrist_m)
            predictions.append(
                MeasuredPrediction(
                    row_index=index,
                    participant=row.participant,
                    task=row.task,
                    method=method,
                    elbow_error_m=float(np.linalg.norm(elbow - row.key.elbow_m)),
                    swivel_error_rad=wrap_angle(predicted_out - measured_out),
                    converged=converged,
                    fallback=fallback,
                    start_from_rest=from_rest,
                )
            )
    tasks = tuple(dict.fromkeys(row.task for row in rows))
    summaries = [
        summarise(predictions, task, method) for task in (*tasks, "all") for method in methods
    ]
    return MeasuredComparison(
        tuple(predictions),
        tuple(s for s in summaries if s is not None),
        methods,
        tasks,
        len(rows),
        len(from_rest_rows),
    )


def summarise(
    predictions: Sequence[MeasuredPrediction],
    task: str,
    method: str,
    row_indices: Collection[int] | None = None,
) -> ErrorSummary | None:
    """Statistics of one method's predictions for one task (``"all"``: every task), or None.

    Args:
        predictions: ``MeasuredComparison.predictions``.
        task: A task name or ``"all"``.
        method: A predictor name.
        row_indices: Only these rows (e.g. those where the solver converged); None = all.
    """
    group = [
        p
        for p in predictions
        if p.method == method
        and (task == "all" or p.task == task)
        and (row_indices is None or p.row_index in row_indices)
    ]
    if not group:
        return None
    errors = np.array([p.elbow_error_m for p in group])
    swivel = np.array([p.swivel_error_rad for p in group])
    return ErrorSummary(
        task=task,
        method=method,
        count=len(group),
        mean_m=float(errors.mean()),
        median_m=float(np.median(errors)),
        p90_m=float(np.percentile(errors, 90)),
        swivel_bias_rad=float(swivel.mean()),
        swivel_mae_rad=float(np.abs(swivel).mean()),
        converged=sum(p.converged for p in group),
        fallbacks=sum(p.fallback is not None for p in group),
    )
