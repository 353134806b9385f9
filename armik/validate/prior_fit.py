"""Fitting the human swivel prior (``armik fit-prior``) on measured people, and scoring it fairly.

Each measured row gives the prior what a solve has — the wrist target, the arm's length, the start
posture (its swivel) — and the swivel the person took (``swivel_out`` of the measured elbow about
the measured shoulder–wrist axis). `fit_prior` fits on some rows. `human_predictor` and
`prior_only_predictor` are predictors of the validation protocol (``protocol.
leave_one_person_out``), fitted inside each fold on the other people only, so no figure is scored
on the people it was fitted on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from armik.kinematics.posture import forward_kinematics
from armik.kinematics.swivel_prior import SwivelPrior, fit_ridge, prior_features, swivel_out_of
from armik.validate.measured import (
    MeasuredCase,
    measured_body,
    measured_start,
    wrist_deviation_offsets,
)
from armik.validate.predictors import Prediction, Predictor, solver_predictor
from armik.validate.reference_data import DATA_SHA256, MeasuredReach, swivel_out_rad

__all__ = [
    "PriorRow",
    "prior_rows",
    "fit_prior",
    "data_sha256",
    "prior_on",
    "human_predictor",
    "prior_only_predictor",
]


@dataclass(frozen=True, slots=True)
class PriorRow:
    """What the prior sees of one measured row, and what the person did.

    Attributes:
        row: The measured row.
        features: `prior_features` (undefined start swivels are NaN until filled).
        swivel_out_rad: The person's swivel at the key frame.
        deviation_offset_rad: The arm's hand-landmark correction (``wrist_deviation_offsets``).
    """

    row: MeasuredReach
    features: NDArray[np.float64]
    swivel_out_rad: float
    deviation_offset_rad: float


def prior_rows(rows: Sequence[MeasuredReach]) -> list[PriorRow]:
    """The prior's view of every row (start swivel from the solver's own start posture)."""
    offsets = wrist_deviation_offsets(rows)
    out = []
    for row in rows:
        offset = offsets.get((row.participant, row.side), 0.0)
        body = measured_body(row)
        start, _ = measured_start(row, offset)
        begin = forward_kinematics(start, body)
        start_out = swivel_out_of(begin.elbow, begin.wrist)
        features = prior_features(
            row.key.wrist_m,
            body.upper_arm_m + body.forearm_m,
            math.nan if start_out is None else start_out,
        )
        measured = swivel_out_rad(row.key.shoulder_m, row.key.elbow_m, row.key.wrist_m)
        out.append(PriorRow(row, features, measured, offset))
    return out


def fit_prior(
    training: Sequence[PriorRow],
    ridge_lambda: float = 10.0,
    provenance: tuple[tuple[str, str], ...] = (),
) -> SwivelPrior:
    """Fit the prior on some rows (an undefined start swivel takes the training mean)."""
    features = np.array([r.features for r in training])
    starts = features[:, -1]
    features[np.isnan(starts), -1] = float(np.nanmean(starts))
    swivels = np.array([r.swivel_out_rad for r in training])
    return fit_ridge(features, swivels, ridge_lambda, provenance)


def data_sha256() -> str:
    """SHA-256 of the shipped measured-data file (recorded with the prior).

    The file's every read is checked to be these bytes (``reference_data.shipped_data_text``).
    """
    return DATA_SHA256


def prior_on(training: Sequence[MeasuredCase], ridge_lambda: float = 10.0) -> SwivelPrior:
    """The prior fitted on some prepared rows (the training people of a fold)."""
    return fit_prior(prior_rows([case.row for case in training]), ridge_lambda)


def human_predictor(ridge_lambda: float = 10.0) -> Predictor:
    """``--method human`` with its prior fitted on each fold's training people only."""
    return solver_predictor(
        "human",
        "method",
        "optimisation answer moved along its arc to the swivel prior (fitted on the others)",
        fit=lambda training: {"prior": prior_on(training, ridge_lambda)},
    )


def prior_only_predictor(ridge_lambda: float = 10.0) -> Predictor:
    """The prior's swivel put straight on the row's circle: no limits, no behaviour."""
    fitted = lru_cache(maxsize=16)(lambda training: prior_on(training, ridge_lambda))

    def predict(case: MeasuredCase, training: tuple[MeasuredCase, ...]) -> Prediction:
        begin = forward_kinematics(case.start, case.body)
        start_out = swivel_out_of(begin.elbow, begin.wrist)  # as prior_rows reads it
        arm_m = case.body.upper_arm_m + case.body.forearm_m
        out = fitted(training).predict_out_rad(case.target.position_m, arm_m, start_out)
        return Prediction(case.elbow_at_swivel_out(out))

    return Predictor("prior_only", predict, "baseline", True, "the prior's swivel on the circle")
