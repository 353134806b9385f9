"""Leave-one-person-out: every predictor answers every row knowing only the other people's rows.

For each person P in turn, the training rows are the rows of everyone but P (one tuple, built
once per person), and every row of P is predicted by every predictor from that tuple. Nothing of
P — not a final pose, not an elbow — can reach a fitted predictor while P is scored; a predictor
that fits nothing simply ignores the training rows. Limits fitted on the same people are refitted
without P the same way (``limits_by_person``).

Scores per row (``ScoredRow``): the elbow error ``|E_pred − E_meas|`` and the swivel error
``swivel_out(E_pred) − swivel_out(E_meas)``, both about the *measured* shoulder→wrist axis
(0 = lowest elbow, > 0 = out/up), so a **positive swivel error means the predicted elbow is more
out/up than the person's**.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from armik.errors import InputError
from armik.kinematics.frames import wrap_angle
from armik.kinematics.limits import JointLimits
from armik.validate.measured import MeasuredCase
from armik.validate.predictors import Prediction, Predictor


@dataclass(frozen=True, slots=True)
class ScoredRow:
    """One predictor's answer for one row, scored.

    Attributes:
        case_index: ``MeasuredCase.index`` of the row.
        participant: The person (the unit of the bootstrap).
        task: The row's task.
        predictor: The predictor's name.
        elbow_error_m: |E_pred − E_meas|, metres.
        swivel_error_rad: swivel_out(E_pred) − swivel_out(E_meas), wrapped; > 0 more out/up.
        converged: The prediction's verdict (None: the predictor has no limits).
        fallback: The solver's fallback, or None.
    """

    case_index: int
    participant: str
    task: str
    predictor: str
    elbow_error_m: float
    swivel_error_rad: float
    converged: bool | None
    fallback: str | None


def people_of(cases: Sequence[MeasuredCase]) -> tuple[str, ...]:
    """The participants, in order of first appearance."""
    return tuple(dict.fromkeys(c.participant for c in cases))


def leave_one_person_out(
    cases: Sequence[MeasuredCase],
    predictors: Sequence[Predictor],
    limits_by_person: Mapping[str, JointLimits] | None = None,
) -> tuple[ScoredRow, ...]:
    """Score every predictor on every row, each fitted only on the other people.

    Args:
        cases: The prepared rows.
        predictors: Who answers them.
        limits_by_person: Joint limits to answer each person's rows with, when the case's own
            were fitted on these people (``wrist_fit.held_out_limits``); None: the case's.

    Returns:
        One ``ScoredRow`` per row and predictor, rows in case order, predictors in the given
        order within a row.

    Raises:
        InputError: Two predictors share a name, or a predictor cannot answer (e.g. a fitted one
            with only one person in ``cases``).
    """
    names = [p.name for p in predictors]
    if len(set(names)) != len(names):
        raise InputError(f"predictor names must be unique: {names}")
    scored: dict[int, list[ScoredRow]] = {}
    for person in people_of(cases):
        training = tuple(c for c in cases if c.participant != person)
        for case in (c for c in cases if c.participant == person):
            if limits_by_person is not None:
                case = replace(case, limits=limits_by_person[person])
            scored[case.index] = [score(case, p, p.predict(case, training)) for p in predictors]
    return tuple(row for case in cases for row in scored[case.index])


def score(case: MeasuredCase, predictor: Predictor, prediction: Prediction) -> ScoredRow:
    """Score one prediction against the row's measured elbow (module docstring)."""
    elbow = np.asarray(prediction.elbow_m, dtype=float)
    swivel = wrap_angle(case.swivel_out_of(elbow) - case.measured_swivel_out_rad)
    return ScoredRow(
        case_index=case.index,
        participant=case.participant,
        task=case.task,
        predictor=predictor.name,
        elbow_error_m=float(np.linalg.norm(elbow - case.measured_elbow_m)),
        swivel_error_rad=swivel,
        converged=prediction.converged,
        fallback=prediction.fallback,
    )
