"""Predicted against measured elbows: the statistics per task, with intervals over people.

``compare_measured`` prepares the rows (``measured.prepare_cases``), runs every predictor
leave-one-person-out (``protocol``) and summarises each task and all tasks together, per
predictor (``GroupSummary``): mean, median and 90th percentile of the elbow error and the signed
swivel bias, each with a bootstrap 95 % interval over people (``bootstrap``), plus how many rows a
solver answered by a fallback or did not converge on. ``MeasuredComparison.versus`` is the paired
difference of mean elbow errors between two predictors on the same rows, with its interval.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from armik.config import default_limits
from armik.kinematics.limits import JointLimits
from armik.kinematics.wang_parameters import WangParameters
from armik.validate.bootstrap import RESAMPLES, SEED, Interval, Statistic, bootstrap_interval
from armik.validate.measured import prepare_cases
from armik.validate.predictors import Predictor
from armik.validate.protocol import ScoredRow, leave_one_person_out, people_of
from armik.validate.reference_data import MeasuredReach
from armik.validate.registry import PREDICTORS
from armik.validate.wrist_fit import held_out_limits

ALL_TASKS = "all"


@dataclass(frozen=True, slots=True)
class GroupSummary:
    """One predictor on one task (or ``"all"``), leave-one-person-out.

    Attributes:
        task: The task, or ``"all"``.
        predictor: The predictor's name.
        rows: Rows in the group.
        mean_m, median_m, p90_m: Elbow error statistics (metres), each with its interval.
        swivel_bias_rad: Mean signed swivel error (> 0 predicted elbow more out/up), interval.
        swivel_mae_rad: Mean absolute swivel error (no interval).
        fallbacks: Rows a solver fallback answered; None for a predictor without limits.
        not_converged: Rows not reached inside the limits; None without limits.
    """

    task: str
    predictor: str
    rows: int
    mean_m: Interval
    median_m: Interval
    p90_m: Interval
    swivel_bias_rad: Interval
    swivel_mae_rad: float
    fallbacks: int | None
    not_converged: int | None


def _by_person(
    group: Sequence[ScoredRow], values: NDArray[np.float64]
) -> list[NDArray[np.float64]]:
    """``values`` (one per row of ``group``) split by person, people in order of appearance."""
    people = tuple(dict.fromkeys(r.participant for r in group))
    owner = np.array([r.participant for r in group])
    return [values[owner == person] for person in people]


def summarise(
    scored: Sequence[ScoredRow],
    task: str,
    predictor: str,
    row_indices: Collection[int] | None = None,
    *,
    resamples: int = RESAMPLES,
    seed: int = SEED,
) -> GroupSummary | None:
    """The statistics of one predictor on one task (``"all"``: every task), or None if no rows.

    Args:
        scored: ``leave_one_person_out`` output.
        task: A task name or ``"all"``.
        predictor: A predictor name.
        row_indices: Only these case indices (e.g. rows where a solver converged); None = all.
        resamples: Bootstrap resamples.
        seed: Bootstrap seed.
    """
    group = [
        r
        for r in scored
        if r.predictor == predictor
        and (task == ALL_TASKS or r.task == task)
        and (row_indices is None or r.case_index in row_indices)
    ]
    if not group:
        return None
    errors = np.array([r.elbow_error_m for r in group])
    swivel = np.array([r.swivel_error_rad for r in group])

    def interval(values: NDArray[np.float64], statistic: Statistic) -> Interval:
        return bootstrap_interval(
            _by_person(group, values), statistic, resamples=resamples, seed=seed
        )

    has_limits = any(r.converged is not None for r in group)
    return GroupSummary(
        task=task,
        predictor=predictor,
        rows=len(group),
        mean_m=interval(errors, "mean"),
        median_m=interval(errors, "median"),
        p90_m=interval(errors, "p90"),
        swivel_bias_rad=interval(swivel, "mean"),
        swivel_mae_rad=float(np.abs(swivel).mean()),
        fallbacks=sum(r.fallback is not None for r in group) if has_limits else None,
        not_converged=sum(r.converged is False for r in group) if has_limits else None,
    )


@dataclass(frozen=True, slots=True, eq=False)
class MeasuredComparison:
    """Every scored row and the summaries of ``compare_measured``.

    Attributes:
        scored: One row per case and predictor (``protocol.ScoredRow``).
        summaries: One per task (and ``"all"``) and predictor.
        predictors: The predictors, in report order.
        tasks: Tasks in order of first appearance.
        people: Participants in order of first appearance.
        rows: Measured rows.
        starts_from_rest: Rows whose start hand frame could not be built (rest was used).
        correct_landmarks: Whether the hand-landmark deviation correction was applied.
        resamples: Bootstrap resamples of every interval.
        seed: Bootstrap seed.
        wrist_held_out: Whether each person was answered with the wrist ellipse fitted without
            them (``wrist_fit.held_out_limits``) rather than the one given.
    """

    scored: tuple[ScoredRow, ...]
    summaries: tuple[GroupSummary, ...]
    predictors: tuple[Predictor, ...]
    tasks: tuple[str, ...]
    people: tuple[str, ...]
    rows: int
    starts_from_rest: int
    correct_landmarks: bool
    resamples: int
    seed: int
    wrist_held_out: bool = False

    @property
    def names(self) -> tuple[str, ...]:
        """The predictors' names, in report order."""
        return tuple(p.name for p in self.predictors)

    def summary(self, task: str, predictor: str) -> GroupSummary:
        """The summary of one task (or ``"all"``) and predictor.

        Raises:
            KeyError: No such group.
        """
        for item in self.summaries:
            if item.task == task and item.predictor == predictor:
                return item
        raise KeyError((task, predictor))

    def best_baseline(self, task: str) -> str:
        """The baseline with the least mean elbow error on ``task`` (or ``"all"``).

        Raises:
            KeyError: No baseline was run.
        """
        baselines = [p.name for p in self.predictors if p.role == "baseline"]
        if not baselines:
            raise KeyError("no baseline")
        return min(baselines, key=lambda name: self.summary(task, name).mean_m.estimate)

    def versus(self, predictor: str, other: str, task: str) -> Interval:
        """Mean elbow error of ``predictor`` minus that of ``other`` on the same rows (metres).

        The bootstrap resamples people and takes both predictors' errors of the same rows, so
        the interval is that of the paired difference: below zero means ``predictor`` is better.
        """
        first = {
            r.case_index: r
            for r in self.scored
            if r.predictor == predictor and task in (ALL_TASKS, r.task)
        }
        second = {r.case_index: r for r in self.scored if r.predictor == other}
        group = [first[i] for i in sorted(first)]
        differences = np.array(
            [r.elbow_error_m - second[r.case_index].elbow_error_m for r in group]
        )
        return bootstrap_interval(
            _by_person(group, differences), "mean", resamples=self.resamples, seed=self.seed
        )

    def converged_rows(self, predictor: str) -> frozenset[int]:
        """Case indices ``predictor`` reached inside the limits without a fallback."""
        return frozenset(
            r.case_index
            for r in self.scored
            if r.predictor == predictor and r.converged and r.fallback is None
        )


def compare_measured(
    rows: Sequence[MeasuredReach],
    limits: JointLimits,
    predictors: Sequence[Predictor] = PREDICTORS,
    params: WangParameters | None = None,
    *,
    correct_landmarks: bool = True,
    resamples: int = RESAMPLES,
    seed: int = SEED,
    wrist_held_out: bool | None = None,
) -> MeasuredComparison:
    """Score every predictor on every row, leave-one-person-out, and summarise (module docstring).

    Args:
        rows: Measured rows (``load_adl_endpoints()`` or a subset).
        limits: Joint limits of the model.
        predictors: Which predictors (default: ``registry.PREDICTORS``).
        params: Solver parameters (default: the paper's weights and steps).
        correct_landmarks: Apply the hand-landmark deviation correction (``measured``).
        resamples: Bootstrap resamples.
        seed: Bootstrap seed.
        wrist_held_out: Answer each person with the wrist ellipse fitted, as shipped, on the
            shared data without them (``wrist_fit.held_out_limits``). None: when ``limits`` has
            the shipped wrist ellipse, which was fitted on the shared data.

    Raises:
        InputError: A degenerate row, duplicate predictor names, or a fitted predictor without
            training rows (fewer than two people).
    """
    cases = prepare_cases(rows, limits, params, correct_landmarks=correct_landmarks)
    predictors = tuple(predictors)
    if wrist_held_out is None:
        wrist_held_out = limits.wrist == default_limits().wrist
    by_person = (
        held_out_limits(people_of(cases), limits, correct_landmarks=correct_landmarks)
        if wrist_held_out
        else None
    )
    scored = leave_one_person_out(cases, predictors, by_person)
    tasks = tuple(dict.fromkeys(c.task for c in cases))
    summaries = [
        summarise(scored, task, p.name, resamples=resamples, seed=seed)
        for task in (*tasks, ALL_TASKS)
        for p in predictors
    ]
    return MeasuredComparison(
        scored=scored,
        summaries=tuple(s for s in summaries if s is not None),
        predictors=predictors,
        tasks=tasks,
        people=people_of(cases),
        rows=len(cases),
        starts_from_rest=sum(c.start_from_rest for c in cases),
        correct_landmarks=correct_landmarks,
        resamples=resamples,
        seed=seed,
        wrist_held_out=wrist_held_out,
    )
