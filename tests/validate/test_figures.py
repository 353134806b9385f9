"""The validation figures: what they draw is read back from the artists and checked against the data.

The measured figure is built from hand-made scored rows (known errors per person, task and
predictor) with the registry's real predictors, so the expected medians, the sort order and the
styles are computed here, independently of ``scores.summarise``.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import PathPatch, Rectangle

from armik.config import load_body
from armik.kinematics.body import ArmBody
from armik.kinematics.posture import ArmPoints
from armik.validate import figure_methods, figures
from armik.validate.experiments import (
    StartDependence,
    SteeringSequence,
    run_start_dependence,
    run_steering_wheel,
)
from armik.validate.figure_methods import MethodNumber, MethodsAlongTurn, MethodsAtStarts
from armik.validate.protocol import ScoredRow
from armik.validate.registry import PREDICTORS
from armik.validate.scores import ALL_TASKS, MeasuredComparison, summarise

TASKS = ("reach_forward", "drink_grasp")
PEOPLE = ("P0", "P1", "P2")
ROWS_PER_CELL = 4  # rows per person and task
RESAMPLES = 200
#: A short wheel turn for the Fig. 4 tests: out to 90° and back, 10° steps (every 6th drawn).
TURNS_DEG = (
    0.0,
    10.0,
    20.0,
    30.0,
    40.0,
    50.0,
    60.0,
    70.0,
    80.0,
    90.0,
    80.0,
    70.0,
    60.0,
    50.0,
    40.0,
    30.0,
    20.0,
    10.0,
    0.0,
)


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


# --- Fig. 3 and Fig. 4: armik's postures, the DLS baseline behind them, one number per method


@pytest.fixture(scope="module")
def section4() -> tuple[StartDependence, MethodsAtStarts, SteeringSequence, MethodsAlongTurn]:
    config = load_body()
    body, limits = config.body, config.limits
    start = run_start_dependence(body, limits)
    wheel = run_steering_wheel(body, limits, TURNS_DEG)
    return (
        start,
        figure_methods.start_dependence_by_method(body, limits),
        wheel,
        figure_methods.steering_by_method(body, limits, wheel.turns_rad),
    )


def _bars(figure: Figure) -> dict[str, Rectangle]:
    return {
        str(p.get_gid())[len("number:") :]: p
        for ax in figure.axes
        for p in ax.patches
        if isinstance(p, Rectangle) and str(p.get_gid()).startswith("number:")
    }


def _check_number_bars(figure: Figure, numbers: tuple[MethodNumber, ...], scale: float) -> None:
    bars = _bars(figure)
    assert list(bars) == [n.name for n in numbers]
    assert list(bars)[-1] == "dls" and [n.name for n in numbers if n.baseline] == ["dls"]
    for number in numbers:
        bar = bars[number.name]
        assert bar.get_width() == pytest.approx(number.value * scale, abs=1e-12)
        red, green, blue, _ = bar.get_facecolor()
        assert (red == green == blue and bool(bar.get_hatch())) is number.baseline


def _has_chain(figure: Figure, points: ArmPoints) -> bool:
    """A line in the front view (X–Z) through the shoulder, elbow and wrist of ``points``."""
    chain = np.array([points.shoulder, points.elbow, points.wrist]) * 1e3
    front = figure.axes[0]
    return any(
        len(line.get_xdata()) == 3
        and np.allclose(line.get_xdata(), chain[:, 0])
        and np.allclose(line.get_ydata(), chain[:, 2])
        and line.get_linestyle() == "--"
        for line in front.lines
    )


def test_fig3_draws_the_baseline_behind_and_one_number_per_method(
    section4: tuple[StartDependence, MethodsAtStarts, SteeringSequence, MethodsAlongTurn],
    body: ArmBody,
) -> None:
    start, at_starts, _, _ = section4
    figure = figures.start_dependence_figure(start, body, at_starts)
    numbers = {n.name: n.value for n in at_starts.numbers}
    # The optimisation number is the experiment's own distance (another code path); the middle
    # of the feasible arc is the same whatever the start.
    assert numbers["optimization"] == pytest.approx(start.elbow_distance_m, abs=1e-9)
    assert numbers["middle"] == pytest.approx(0.0, abs=1e-6)
    _check_number_bars(figure, at_starts.numbers, 1e3)
    assert _has_chain(figure, at_starts.baseline_from_rest)
    assert _has_chain(figure, at_starts.baseline_from_lateral)
    labels = figure.legends[0].get_texts()
    assert len({t.get_text() for t in labels}) == len(labels) == 6


def test_fig4_marks_the_jump_threshold_and_labels_out_and_back(
    section4: tuple[StartDependence, MethodsAtStarts, SteeringSequence, MethodsAlongTurn],
) -> None:
    _, _, wheel, along_turn = section4
    figure = figures.steering_postures_figure(wheel, along_turn)
    _check_number_bars(figure, along_turn.numbers, 1.0)
    panel = figure.axes[3]
    assert any(list(line.get_xdata()) == [2.5, 2.5] for line in panel.lines)
    labels = [t.get_text() for t in figure.legends[0].get_texts()]
    assert labels == ["dls baseline, same turns", "out 0°", "out 60°", "back 60°", "back 0°"]
    for i in range(0, len(TURNS_DEG), 6):
        assert _has_chain(figure, along_turn.baseline_points[i])
    plt.close("all")


def test_jump_ratio_is_the_largest_over_the_median_step() -> None:
    elbows = [np.array([x, 0.0, 0.0]) for x in (0.0, 1.0, 2.0, 5.0, 6.0)]  # steps 1, 1, 3, 1
    assert figure_methods.jump_ratio(elbows) == pytest.approx(3.0)
