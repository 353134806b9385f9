"""Fitting the weights of Eq. (3) on some people and scoring them on others (``armik fit-weights``).

The fit never scores on the people it was fitted on: ``fit_weights`` takes the training
participants, grid-searches k_sw, k_wf, k_wa (k_ep = 1 fixed) on their rows and reports the
error of the paper's and of the fitted weights on the held-out rows, with bootstrap intervals over
the held-out people (``scores``).
"""

from __future__ import annotations

import logging
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from armik.errors import InputError
from armik.kinematics.limits import JointLimits
from armik.kinematics.wang_parameters import WangParameters
from armik.validate.reference_data import MeasuredReach
from armik.validate.registry import predictor_named
from armik.validate.scores import GroupSummary, compare_measured

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class WeightFit:
    """A grid fit of the Eq. (3) weights on some participants, scored on the others.

    Attributes:
        train_participants: Participants the weights were chosen on.
        test_participants: Participants they are scored on (disjoint from the training set).
        grid: Every (k_sw, k_wf, k_wa) tried, k_ep = 1.
        train_mean_m: Mean elbow error (optimisation method, training rows) per grid entry.
        fitted: The solver parameters with the best training error.
        paper_test: Test-set summary with the paper's weights (1.5, 2, 3).
        fitted_test: Test-set summary with the fitted weights.
        at_grid_edge: Names of the fitted weights that sit on an edge of the grid (the optimum
            may lie beyond it).
    """

    train_participants: tuple[str, ...]
    test_participants: tuple[str, ...]
    grid: tuple[tuple[float, float, float], ...]
    train_mean_m: tuple[float, ...]
    fitted: WangParameters
    paper_test: GroupSummary
    fitted_test: GroupSummary
    at_grid_edge: tuple[str, ...]


#: The coarse grid of ``fit_weights`` (k_ep = 1), log-spaced around the paper's (1.5, 2, 3).
WEIGHT_GRID: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]] = (
    (0.5, 1.5, 4.5, 13.5),
    (0.67, 2.0, 6.0),
    (1.0, 3.0, 9.0),
)


def fit_weights(
    rows: Sequence[MeasuredReach],
    limits: JointLimits,
    train_participants: Collection[str],
    grid: tuple[Sequence[float], Sequence[float], Sequence[float]] = WEIGHT_GRID,
) -> WeightFit:
    """Choose k_sw, k_wf, k_wa (k_ep = 1) on the training participants by grid search.

    The objective is the optimisation method's mean elbow error on the training rows; the fitted
    and the paper's weights are then scored on the other participants only.

    Raises:
        InputError: A training participant is not in the data, or the training or the test set
            is empty.
    """
    known = {r.participant for r in rows}
    unknown = sorted(set(train_participants) - known)
    if unknown:
        raise InputError(
            f"no participant {', '.join(unknown)} in the data (it has {', '.join(sorted(known))})"
        )
    train = [r for r in rows if r.participant in train_participants]
    test = [r for r in rows if r.participant not in train_participants]
    if not train or not test:
        raise InputError(
            f"training participants {sorted(train_participants)} leave "
            f"{len(train)} training and {len(test)} test rows; both must be non-empty"
        )
    optimization = (predictor_named("optimization"),)
    combos = tuple((a, b, c) for a in grid[0] for b in grid[1] for c in grid[2])
    means = []
    for k_sw, k_wf, k_wa in combos:
        params = WangParameters(k_sw=k_sw, k_ep=1.0, k_wf=k_wf, k_wa=k_wa)
        fit = compare_measured(train, limits, optimization, params, resamples=1)
        means.append(fit.summary("all", "optimization").mean_m.estimate)
        logger.debug("weights %s: train mean %.1f mm", (k_sw, k_wf, k_wa), means[-1] * 1e3)
    k_sw, k_wf, k_wa = combos[int(np.argmin(means))]
    fitted = WangParameters(k_sw=k_sw, k_ep=1.0, k_wf=k_wf, k_wa=k_wa)
    edges = tuple(
        name
        for name, value, axis in zip(
            ("k_sw", "k_wf", "k_wa"), (k_sw, k_wf, k_wa), grid, strict=True
        )
        if len(axis) > 1 and value in (min(axis), max(axis))
    )
    paper = compare_measured(test, limits, optimization, WangParameters())
    scored = compare_measured(test, limits, optimization, fitted)
    return WeightFit(
        tuple(sorted({r.participant for r in train})),
        tuple(sorted({r.participant for r in test})),
        combos,
        tuple(means),
        fitted,
        paper.summary("all", "optimization"),
        scored.summary("all", "optimization"),
        edges,
    )
