"""The validation figures: what they draw is read back from the artists and checked against the data.

The measured figure is built from hand-made scored rows (known errors per person, task and
predictor) with the registry's real predictors, so the expected medians, the sort order and the
styles are computed here, independently of ``scores.summarise``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import PathPatch

from armik.validate import figures
from armik.validate.protocol import ScoredRow
from armik.validate.registry import PREDICTORS
from armik.validate.scores import ALL_TASKS, MeasuredComparison, summarise

TASKS = ("reach_forward", "drink_grasp")
PEOPLE = ("P0", "P1", "P2")
ROWS_PER_CELL = 4  # rows per person and task
RESAMPLES = 200


def _error_scale_m(index: int) -> float:
    """Each predictor's typical error: distinct, and not in registry order (sorting is seen)."""
    return 0.004 * (1 + (index * 5) % len(PREDICTORS))


@pytest.fixture(scope="module")
def comparison() -> MeasuredComparison:
    rng = np.random.default_rng(7)
    scored = []
    case = 0
    for person in PEOPLE:
        for task in TASKS:
            for _ in range(ROWS_PER_CELL):
                for index, predictor in enumerate(PREDICTORS):
                    scored.append(
                        ScoredRow(
                            case_index=case,
                            participant=person,
                            task=task,
                            predictor=predictor.name,
                            elbow_error_m=_error_scale_m(index) * rng.uniform(0.5, 1.5),
                            swivel_error_rad=math.radians(rng.normal(3.0 * index - 10.0, 4.0)),
                            converged=None,
                            fallback=None,
                        )
                    )
                case += 1
    summaries = [
        summarise(scored, task, p.name, resamples=RESAMPLES, seed=1)
        for task in (*TASKS, ALL_TASKS)
        for p in PREDICTORS
    ]
    return MeasuredComparison(
        scored=tuple(scored),
        summaries=tuple(s for s in summaries if s is not None),
        predictors=PREDICTORS,
        tasks=TASKS,
        people=PEOPLE,
        rows=case,
        starts_from_rest=0,
        correct_landmarks=True,
        resamples=RESAMPLES,
        seed=1,
    )


@pytest.fixture(scope="module")
def figure(comparison: MeasuredComparison) -> Figure:
    return figures.measured_figure(comparison)


def _values(comparison: MeasuredComparison, task: str, name: str, field: str) -> np.ndarray:
    return np.array(
        [
            getattr(r, field)
            for r in comparison.scored
            if r.predictor == name and (task == ALL_TASKS or r.task == task)
        ]
    )


def _panel(figure: Figure, panel: str) -> Axes:
    for ax in figure.axes:
        if any(str(a.get_gid()).startswith(f"box:{panel}:") for a in ax.patches):
            return ax
    raise AssertionError(f"no panel {panel}")


def _estimates(ax: Axes, panel: str) -> dict[str, Line2D]:
    prefix = f"estimate:{panel}:"
    return {
        str(line.get_gid())[len(prefix) :]: line
        for line in ax.lines
        if str(line.get_gid()).startswith(prefix)
    }


def _boxes(ax: Axes, panel: str) -> dict[str, PathPatch]:
    prefix = f"box:{panel}:"
    return {
        str(p.get_gid())[len(prefix) :]: p
        for p in ax.patches
        if isinstance(p, PathPatch) and str(p.get_gid()).startswith(prefix)
    }


@pytest.mark.parametrize("task", [*TASKS, ALL_TASKS])
def test_each_error_panel_has_one_box_per_predictor_at_its_median(
    figure: Figure, comparison: MeasuredComparison, task: str
) -> None:
    panel = f"error:{task}"
    ax = _panel(figure, panel)
    assert sorted(_boxes(ax, panel)) == sorted(p.name for p in PREDICTORS)
    marked = _estimates(ax, panel)
    assert sorted(marked) == sorted(p.name for p in PREDICTORS)
    for name, line in marked.items():
        expected_mm = float(np.median(_values(comparison, task, name, "elbow_error_m"))) * 1e3
        assert float(line.get_xdata()[0]) == pytest.approx(expected_mm, abs=1e-9)


@pytest.mark.parametrize("task", [*TASKS, ALL_TASKS])
def test_error_panel_sorts_by_median_best_on_top(
    figure: Figure, comparison: MeasuredComparison, task: str
) -> None:
    panel = f"error:{task}"
    heights = {
        name: float(line.get_ydata()[0])
        for name, line in _estimates(_panel(figure, panel), panel).items()
    }
    medians = {
        p.name: float(np.median(_values(comparison, task, p.name, "elbow_error_m")))
        for p in PREDICTORS
    }
    top_down = sorted(heights, key=lambda name: -heights[name])
    assert top_down == sorted(medians, key=lambda name: medians[name])


def test_swivel_panels_mark_the_mean_around_a_zero_line(
    figure: Figure, comparison: MeasuredComparison
) -> None:
    for task in (*TASKS, ALL_TASKS):
        panel = f"swivel:{task}"
        ax = _panel(figure, panel)
        for name, line in _estimates(ax, panel).items():
            expected = math.degrees(
                float(np.mean(_values(comparison, task, name, "swivel_error_rad")))
            )
            assert float(line.get_xdata()[0]) == pytest.approx(expected, abs=1e-9)
        zero_lines = [line for line in ax.lines if list(line.get_xdata()) == [0.0, 0.0]]
        assert zero_lines, f"no zero line in {panel}"


def test_baselines_are_grey_and_hatched_methods_are_coloured(figure: Figure) -> None:
    panel = f"error:{ALL_TASKS}"
    boxes = _boxes(_panel(figure, panel), panel)
    method_colours = set()
    for predictor in PREDICTORS:
        box = boxes[predictor.name]
        red, green, blue, _ = box.get_facecolor()
        grey = red == green == blue
        if predictor.role == "baseline":
            assert grey and box.get_hatch(), predictor.name
        else:
            assert not grey and not box.get_hatch(), predictor.name
            method_colours.add((red, green, blue))
    assert len(method_colours) == sum(p.role == "method" for p in PREDICTORS)
