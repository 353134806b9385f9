"""The measured-elbow section of the ``armik validate`` report (section 5) and its headline.

Numbers are SI inside; millimetres and degrees appear only in the text built here. The main table
with the sentences on where each method stands, and the with/without-correction table, sit
between ``<!-- NAME:begin -->`` / ``<!-- NAME:end -->`` markers (``marked``), so that
``docs/validation.md`` carries them exactly as the report prints them (``docs_sync``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from armik.kinematics.limits import JointLimits
from armik.validate.bootstrap import Interval
from armik.validate.experiments import Finding
from armik.validate.measured import (
    measured_final_posture,
    prepare_cases,
    start_wrist_deviations,
)
from armik.validate.protocol import people_of
from armik.validate.reference_data import MeasuredReach
from armik.validate.scores import ALL_TASKS, MeasuredComparison, summarise
from armik.validate.wrist_fit import held_out_limits

RESULTS_BLOCK = "measured-results"
CORRECTION_BLOCK = "measured-correction"


def marked(name: str, lines: Sequence[str]) -> list[str]:
    """``lines`` between the ``<!-- name:begin -->`` and ``<!-- name:end -->`` markers."""
    return [f"<!-- {name}:begin -->", "", *lines, f"<!-- {name}:end -->", ""]


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return [*lines, *("| " + " | ".join(row) + " |" for row in rows), ""]


def _signed(value: float) -> str:
    rounded = round(value, 1)
    return f"{rounded if rounded != 0 else 0.0:+.1f}"  # never "-0.0"


def mm_interval(interval: Interval) -> str:
    """``21.4 [17.6, 25.0]``: an interval in metres, printed in millimetres."""
    return f"{interval.estimate * 1e3:.1f} [{interval.low * 1e3:.1f}, {interval.high * 1e3:.1f}]"


def signed_mm_interval(interval: Interval) -> str:
    """``+3.2 [−1.0, +7.5]``: a signed interval in metres, printed in millimetres."""
    e, lo, hi = (_signed(v * 1e3) for v in (interval.estimate, interval.low, interval.high))
    return f"{e} [{lo}, {hi}]"


def deg_interval(interval: Interval) -> str:
    """``+17.1 [+11.9, +22.4]``: a signed angle interval in radians, printed in degrees."""
    e, lo, hi = (math.degrees(v) for v in (interval.estimate, interval.low, interval.high))
    return f"{_signed(e)} [{_signed(lo)}, {_signed(hi)}]"


def _task_label(comparison: MeasuredComparison, task: str) -> str:
    rows = comparison.summary(task, comparison.names[0]).rows
    return f"{task} ({rows})"


def measured_table(comparison: MeasuredComparison) -> list[str]:
    """The main table: per task and overall, each statistic of each predictor with its interval."""
    rows = []
    for task in (*comparison.tasks, ALL_TASKS):
        summaries = [comparison.summary(task, name) for name in comparison.names]
        label = _task_label(comparison, task)
        rows += [
            [label, "mean error (mm)", *(mm_interval(s.mean_m) for s in summaries)],
            ["", "median error (mm)", *(mm_interval(s.median_m) for s in summaries)],
            ["", "p90 error (mm)", *(mm_interval(s.p90_m) for s in summaries)],
            ["", "swivel bias (°)", *(deg_interval(s.swivel_bias_rad) for s in summaries)],
            [
                "",
                "fallback / not converged",
                *(
                    "—" if s.fallbacks is None else f"{s.fallbacks} / {s.not_converged}"
                    for s in summaries
                ),
            ],
        ]
    header = ["task (rows)", "statistic", *(f"`{name}`" for name in comparison.names)]
    return _table(header, rows)


def _verdict(difference: Interval) -> str:
    if difference.high < 0.0:
        return "better"
    if difference.low > 0.0:
        return "worse"
    return "not distinguishable"


def standing_sentences(comparison: MeasuredComparison) -> list[str]:
    """One sentence per method: where it stands against the best baseline of each task."""
    lines = []
    for method in (p.name for p in comparison.predictors if p.role == "method"):
        parts = []
        verdicts = []
        for task in (*comparison.tasks, ALL_TASKS):
            best = comparison.best_baseline(task)
            difference = comparison.versus(method, best, task)
            verdicts.append(_verdict(difference))
            parts.append(f"{task} {signed_mm_interval(difference)} mm vs `{best}` ({verdicts[-1]})")
        per_task = verdicts[:-1]
        if all(v == "better" for v in per_task):
            summary = "beats the best baseline on every task"
        elif all(v == "worse" for v in per_task):
            summary = "is worse than the best baseline on every task"
        else:
            counts = {v: per_task.count(v) for v in ("better", "worse", "not distinguishable")}
            summary = (
                f"beats the best baseline on {counts['better']} of {len(per_task)} tasks, is "
                f"worse on {counts['worse']} and not distinguishable on "
                f"{counts['not distinguishable']}"
            )
        lines.append(
            f"- **`{method}` {summary}** (mean elbow error minus the best baseline's, "
            f"95 % interval over people): {'; '.join(parts)}."
        )
    return [*lines, ""]


def measured_findings(comparison: MeasuredComparison) -> tuple[Finding, ...]:
    """The measured-data claims, on the mean elbow error, leave-one-person-out."""
    findings = []
    names = comparison.names
    for method in (p.name for p in comparison.predictors if p.role == "method"):
        gaps = {
            task: comparison.versus(method, comparison.best_baseline(task), task)
            for task in comparison.tasks
        }
        findings.append(
            Finding(
                f"measured elbows: `{method}` has a lower mean elbow error than the best "
                "baseline on every task, by more than the 95 % interval over people",
                all(_verdict(gap) == "better" for gap in gaps.values()),
                "; ".join(
                    f"{task}: {signed_mm_interval(gap)} mm vs `{comparison.best_baseline(task)}` "
                    f"({_verdict(gap)})"
                    for task, gap in gaps.items()
                ),
            )
        )
    if "middle" in names and "optimization" in names:
        gap = comparison.versus("optimization", "middle", ALL_TASKS)
        findings.append(
            Finding(
                "measured elbows: the middle elbow is worse than the behavioural prediction "
                "(§3, Table 1), by more than the 95 % interval over people",
                _verdict(gap) == "better",
                f"optimisation minus middle, all rows: {signed_mm_interval(gap)} mm "
                f"({_verdict(gap)})",
            )
        )
    return tuple(findings)


def measured_headline(comparison: MeasuredComparison) -> str:
    """The headline line of the measured comparison."""
    parts = [
        f"{name} {mm_interval(comparison.summary(ALL_TASKS, name).mean_m)}"
        for name in comparison.names
    ]
    return (
        f"measured elbows ({comparison.rows} rows, {len(comparison.people)} people, "
        f"leave-one-person-out), mean error mm [95% CI over people]: {', '.join(parts)}"
    )


def _findings(findings: Sequence[Finding]) -> list[str]:
    return [
        f"- **{'HOLDS' if f.holds else 'DOES NOT HOLD'}: {f.claim}** — {f.evidence}"
        for f in findings
    ] + [""]


def _predictor_table(comparison: MeasuredComparison) -> list[str]:
    rows = [
        [
            f"`{p.name}`",
            p.role,
            "leave-one-person-out" if p.fitted else "nothing",
            p.description,
        ]
        for p in comparison.predictors
    ]
    return _table(["predictor", "role", "fitted on", "what it is"], rows)


def _converged_table(comparison: MeasuredComparison, method: str) -> list[str]:
    subset = comparison.converged_rows(method)
    rows = []
    for task in (*comparison.tasks, ALL_TASKS):
        cells = []
        for name in comparison.names:
            s = summarise(
                comparison.scored,
                task,
                name,
                subset,
                resamples=comparison.resamples,
                seed=comparison.seed,
            )
            cells.append("—" if s is None else mm_interval(s.mean_m))
        count = sum(
            1
            for r in comparison.scored
            if r.predictor == method and r.case_index in subset and task in (ALL_TASKS, r.task)
        )
        rows.append([f"{task} ({count})", *cells])
    header = ["task (rows)", *(f"`{name}`" for name in comparison.names)]
    return _table(header, rows)


def measured_section(
    comparison: MeasuredComparison,
    uncorrected: MeasuredComparison,
    rows: Sequence[MeasuredReach],
    limits: JointLimits,
    figure: str,
    figure_uncorrected: str,
) -> list[str]:
    """Section 5: predicted against measured elbows, leave-one-person-out, with the baselines."""
    people = len(comparison.people)
    converged_method = "optimization" if "optimization" in comparison.names else None
    lines = [
        "## 5 Measured human elbows (UE_ADL end-of-reach and cup-grasp frames)",
        "",
        f"{comparison.rows} measured rows of {people} people (Huang 2021, UE_ADLdatabase, MIT; "
        "both arms, left arms mirrored; `reference_data.load_adl_endpoints`). As in Wang's §3, "
        "each prediction gets the measured start posture (`posture_from_points` of the start "
        f"elbow, wrist and hand frame; {comparison.starts_from_rest} rows fell back to the rest "
        "posture) and the measured final hand pose, with the row's own segment lengths |S−E|, "
        "|E−W| at the key frame, so the measured elbow lies on the row's own swivel circle.",
        "",
        f"**Protocol: leave one person out.** For each of the {people} people in turn, every "
        "predictor answers that person's rows; a predictor that fits anything sees only the "
        f"other {people - 1} people's rows (`protocol.leave_one_person_out`). "
        + (
            "The wrist ellipse of the joint limits, fitted on the shared data's postures, is "
            "refitted the same way without the person scored, so no person is answered with a "
            "limit made from their own wrists (`wrist_fit.held_out_limits`). "
            if comparison.wrist_held_out
            else ""
        )
        + f"**Intervals:** 95 % bootstrap over people ({comparison.resamples} resamples, seed "
        f"{comparison.seed}): people are drawn with replacement, each bringing all their rows, "
        "and the statistic is taken over the rows drawn (`bootstrap`). Every cell uses the same "
        "draws, so columns are paired. With 8 people the intervals are wide; they say how much "
        "a new group of 8 could move the numbers.",
        "",
        "Elbow error = |E_pred − E_meas|. Swivel bias = mean of swivel_out(E_pred) − "
        "swivel_out(E_meas) about the measured shoulder→wrist axis (0 = lowest elbow): "
        "**positive = the predicted elbow is more out/up than the person's**. The measured hand "
        "pose can lie outside the model's joint limits; a solver then ends on a fallback: "
        '"fallback / not converged" counts rows a fallback answered and rows not reached '
        "inside the limits (`dls`: inside its joint boxes); baselines on the circle have no "
        "limits (—). For scale: Wang's Table 1 mean absolute errors are 30–45 mm (rules, "
        "optimisation) and 32–58 mm (middle elbow), on his own cylinder task.",
        "",
        *_predictor_table(comparison),
        "With the landmark correction (5.2), leave-one-person-out:",
        "",
        *marked(
            RESULTS_BLOCK,
            [
                *measured_table(comparison),
                "**Where each method stands.** Paired difference of mean elbow errors to the "
                "best baseline of each task (the baseline with the least mean error there — "
                "picked after scoring, which slightly favours the baselines):",
                "",
                *standing_sentences(comparison),
            ],
        ),
        *_findings(measured_findings(comparison)),
        f"![measured elbows]({figure})",
        "",
        "Per task, every row's elbow error (top) and swivel error (bottom) per predictor, sorted "
        "by median error (by |swivel bias| below); ◇ and the bold black bar: the median (the "
        "mean swivel error below) and its 95 % interval over people; baselines grey, hatched.",
        "",
    ]
    if converged_method is not None:
        lines += [
            "### 5.1 Rows the behaviour decides",
            "",
            f"Mean elbow error (mm, 95 % interval) on the rows `{converged_method}` reached "
            "inside the limits without a fallback — there the behavioural loop, not a fallback, "
            "chose the elbow:",
            "",
            *_converged_table(comparison, converged_method),
        ]
    return lines + correction_section(
        comparison, uncorrected, rows, limits, figure, figure_uncorrected
    )


def correction_section(
    corrected: MeasuredComparison,
    uncorrected: MeasuredComparison,
    rows: Sequence[MeasuredReach],
    limits: JointLimits,
    figure: str,
    figure_uncorrected: str,
) -> list[str]:
    """Section 5.2: the hand-landmark deviation correction, and every number without it."""
    deviations = start_wrist_deviations(rows)
    offsets = [float(np.median(v)) for v in deviations.values()]
    spreads = [max(v) - min(v) for v in deviations.values()]
    inside_rows: dict[str, list[str]] = {}
    held_out = corrected.wrist_held_out
    cases_by = {correct: prepare_cases(rows, limits, correct_landmarks=correct)
                for correct in (True, False)}  # fmt: skip
    for fold_limits in (False, True) if held_out else (False,):
        for correct, cases in cases_by.items():
            folds = (
                held_out_limits(people_of(cases), limits, correct_landmarks=correct)
                if fold_limits
                else {c.participant: limits for c in cases}
            )
            reports = [folds[c.participant].check(measured_final_posture(c)) for c in cases]
            for check in reports[0].checks:
                count = sum(r[check.name].inside for r in reports)
                inside_rows.setdefault(check.name, [f"`{check.name}`"]).append(
                    f"{count}/{len(cases)}"
                )
            inside_rows.setdefault("every limit", ["every limit"]).append(
                f"{sum(r.ok for r in reports)}/{len(cases)}"
            )
    table_rows = []
    for task in (*corrected.tasks, ALL_TASKS):
        for label, comparison in (("with", corrected), ("without", uncorrected)):
            table_rows.append(
                [
                    task if label == "with" else "",
                    label,
                    *(mm_interval(comparison.summary(task, n).mean_m) for n in comparison.names),
                ]
            )
    header = ["task", "correction", *(f"`{name}`" for name in corrected.names)]
    return [
        "### 5.2 The hand-landmark correction",
        "",
        "The data set's hand landmark FB (which, with the styloids, builds the measured hand "
        "frame) is not on the hand's midline, and where it sits differs per arm. With the hands "
        f"resting on the table at the start, the {len(deviations)} arms' median start-frame "
        f"wrist deviations range from {math.degrees(min(offsets)):+.0f}° to "
        f"{math.degrees(max(offsets)):+.0f}° (> 0 ulnar), while within an arm the start frames "
        f"spread by a median {math.degrees(float(np.median(spreads))):.0f}° (max − min); radial "
        "deviation beyond about 20° is anatomically impossible. Each arm's median start-frame "
        "deviation is therefore taken as its neutral and removed from its start and final hand "
        "frames (a turn about the hand's dorsal axis, `measured.corrected_hand_frame`). Only "
        "start frames enter it — no final pose, no elbow — so nothing is fitted to the scores. "
        "It changes only what reads the hand frame (the solvers and `dls`); the baselines on "
        "the circle do not read it.",
        "",
        "Measured final postures (measured elbow, wrist and hand frame) inside the model's limits"
        + (
            " — the shipped ones, and each person's held out (the wrist ellipse fitted without "
            "them, as the scores use):"
            if held_out
            else ":"
        ),
        "",
        *_table(
            [
                "limit",
                "with the correction",
                "without",
                *(["with, held out", "without, held out"] if held_out else []),
            ],
            list(inside_rows.values()),
        ),  # fmt: skip
        "Mean elbow error (mm, 95 % interval), leave-one-person-out, with and without the "
        "correction:",
        "",
        *marked(CORRECTION_BLOCK, _table(header, table_rows)),
        f"![measured elbows, with the correction]({figure})",
        "",
        f"![measured elbows, without the correction]({figure_uncorrected})",
        "",
    ]
