"""PNG figures of the validation report (matplotlib, Agg backend: no display needed).

Every figure is drawn in the body frame of docs/algorithm.md (X lateral, Y anterior, Z up,
shoulder at the origin), in millimetres on the axes. Arms are stick figures: shoulder–elbow–wrist,
plus the hand frame's axes at the wrist (u = fingers red, v = thumb green, w = u × v blue).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402 - the backend must be chosen first
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from mpl_toolkits.mplot3d.axes3d import Axes3D  # noqa: E402

from armik.kinematics.body import ArmBody  # noqa: E402
from armik.kinematics.frames import FloatArray  # noqa: E402
from armik.kinematics.posture import (  # noqa: E402
    JOINT_NAMES,
    ArmPoints,
    forward_kinematics,
    rest_posture,
)
from armik.validate.bootstrap import Interval  # noqa: E402
from armik.validate.experiments import (  # noqa: E402
    MAX_STEP_OVER_MEDIAN,
    CylinderExperiment,
    StartDependence,
    SteeringSequence,
    lateral_start,
)
from armik.validate.figure_methods import (  # noqa: E402
    MethodNumber,
    MethodsAlongTurn,
    MethodsAtStarts,
)
from armik.validate.scores import ALL_TASKS, MeasuredComparison  # noqa: E402

_AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")
_HAND_AXIS_M = 0.06
_DPI = 110
# Projections of the 2-D panels: (title, horizontal axis index, vertical axis index).
_VIEWS = (("front view (X–Z)", 0, 2), ("top view (X–Y)", 0, 1), ("side view (Y–Z)", 1, 2))
_LABELS = ("X lateral (mm)", "Y anterior (mm)", "Z up (mm)")
#: Face colour and hatch of a baseline's box: grey, so armik's methods stand out in colour.
BASELINE_FACE = "0.85"
BASELINE_HATCH = "///"
#: Colours of armik's methods, in the order the comparison lists them.
_METHOD_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:red")


@dataclass(frozen=True, slots=True, eq=False)
class _Arm:
    """One posture to draw."""

    points: ArmPoints
    colour: object
    label: str | None = None
    alpha: float = 1.0
    style: str = "-o"
    hand_axes: bool = True


def _segments(arm: _Arm) -> tuple[FloatArray, list[tuple[FloatArray, str]]]:
    """The S–E–W polyline (3, 3) and the hand-axis segments, millimetres."""
    p = arm.points
    chain = np.array([p.shoulder, p.elbow, p.wrist]) * 1e3
    axes = []
    if arm.hand_axes:
        for column, colour in enumerate(_AXIS_COLOURS):
            tip = p.wrist + _HAND_AXIS_M * p.R_shoulder_hand[:, column]
            axes.append((np.array([p.wrist, tip]) * 1e3, colour))
    return chain, axes


def _draw_3d(ax: Axes3D, arms: Sequence[_Arm]) -> None:
    everything = []
    for arm in arms:
        chain, axes = _segments(arm)
        ax.plot(*chain.T, arm.style, color=arm.colour, alpha=arm.alpha, lw=2, ms=3)
        for segment, colour in axes:
            ax.plot(*segment.T, color=colour, alpha=arm.alpha, lw=1.5)
        everything.append(chain)
    points = np.vstack(everything)
    centre = 0.5 * (points.max(axis=0) + points.min(axis=0))
    half = 0.5 * float((points.max(axis=0) - points.min(axis=0)).max()) + 60.0
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel(_LABELS[0])
    ax.set_ylabel(_LABELS[1])
    ax.set_zlabel(_LABELS[2])
    ax.view_init(elev=20, azim=35)
    ax.set_title("3-D, seen from front-right")


def _draw_2d(ax: Axes, arms: Sequence[_Arm], view: tuple[str, int, int]) -> None:
    title, h, v = view
    for arm in arms:
        chain, axes = _segments(arm)
        ax.plot(
            chain[:, h],
            chain[:, v],
            arm.style,
            color=arm.colour,
            alpha=arm.alpha,
            label=arm.label,
            lw=2,
            ms=3,
        )
        for segment, colour in axes:
            ax.plot(segment[:, h], segment[:, v], color=colour, alpha=arm.alpha, lw=1.5)
    ax.plot([0], [0], "ko", ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(_LABELS[h])
    ax.set_ylabel(_LABELS[v])
    ax.grid(alpha=0.3)
    ax.set_title(title)


def _arm_figure(arms: Sequence[_Arm], title: str) -> Figure:
    """A 3-D view and three projections of some postures, with a shared legend."""
    fig = plt.figure(figsize=(13.0, 3.9))
    _draw_3d(cast(Axes3D, fig.add_subplot(1, 4, 1, projection="3d")), arms)
    for index, view in enumerate(_VIEWS):
        _draw_2d(fig.add_subplot(1, 4, index + 2), arms, view)
    handles, labels = fig.axes[1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=8)
    fig.suptitle(title + "  (hand axes: u fingers red, v thumb green, w blue)", fontsize=10)
    # Fixed margins, not tight_layout: a 3-D axes makes tight_layout slow (≈ 0.4 s a figure).
    fig.subplots_adjust(left=0.03, right=0.99, bottom=0.24, top=0.84, wspace=0.35)
    return fig


@dataclass(frozen=True, slots=True)
class _NumberPanel:
    """The side panel of a §4 figure: one number per method, the baseline greyed."""

    numbers: Sequence[MethodNumber]
    title: str
    xlabel: str
    scale: float
    unit: str
    threshold: float | None = None


def _draw_numbers(ax: Axes, panel: _NumberPanel) -> None:
    """Horizontal bars, armik's methods coloured, the baseline grey and hatched; values printed.

    Bars carry ``gid`` ``"number:<name>"`` (their width the plotted value) for the tests.
    """
    rows = np.arange(len(panel.numbers))[::-1]
    method_index = 0
    values = [n.value * panel.scale for n in panel.numbers]
    for row, number, value in zip(rows, panel.numbers, values, strict=True):
        colour: object = BASELINE_FACE
        if not number.baseline:
            colour = _METHOD_COLOURS[method_index % len(_METHOD_COLOURS)]
            method_index += 1
        (bar,) = ax.barh(
            row,
            value,
            0.6,
            color=colour,
            edgecolor="0.45",
            hatch=BASELINE_HATCH if number.baseline else None,
        )
        bar.set_gid(f"number:{number.name}")
        note = "" if number.converged else " (not converged)"
        ax.text(value, row, f" {value:.1f}{panel.unit}{note}", va="center", fontsize=8)
    ax.set_yticks(rows, [n.name for n in panel.numbers], fontsize=8)
    for label, number in zip(ax.get_yticklabels(), panel.numbers, strict=True):
        if not number.baseline:
            label.set_fontweight("bold")
    if panel.threshold is not None:
        ax.axvline(panel.threshold, color="tab:red", ls="--", lw=1.0)
    high = max([*values, panel.threshold or 0.0])
    longest_note = 1.0 if all(n.converged for n in panel.numbers) else 1.7
    ax.set_xlim(0.0, (1.3 + 0.4 * longest_note) * high if high > 0 else 1.0)  # room for text
    ax.set_xlabel(panel.xlabel, fontsize=8)
    ax.set_title(panel.title, fontsize=9)
    ax.grid(axis="x", alpha=0.3)


def _section4_figure(arms: Sequence[_Arm], title: str, panel: _NumberPanel) -> Figure:
    """Three projections of the postures and the per-method number panel, legend below.

    No 3-D view: with a dozen postures its labels and lines overlap; the projections say it.
    """
    fig = plt.figure(figsize=(14.0, 4.6))
    grid = fig.add_gridspec(1, 4, width_ratios=(1.0, 1.0, 1.0, 0.85))
    for index, view in enumerate(_VIEWS):
        _draw_2d(fig.add_subplot(grid[0, index]), arms, view)
    _draw_numbers(fig.add_subplot(grid[0, 3]), panel)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=8)
    fig.suptitle(title + "\n(hand axes: u fingers red, v thumb green, w blue)", fontsize=10)
    rows = math.ceil(len(labels) / 6)
    fig.subplots_adjust(left=0.05, right=0.98, bottom=0.16 + 0.05 * rows, top=0.85, wspace=0.45)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


def draw_cylinder(experiment: CylinderExperiment, body: ArmBody, path: Path) -> Path:
    """§3: the optimisation (solid) and middle-elbow (dashed) postures of every orientation."""
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(experiment.cases)))
    arms = []
    for case, colour in zip(experiment.cases, colours, strict=True):
        label = f"{math.degrees(case.orientation_rad):.0f}°"
        arms.append(_Arm(case.results["optimization"].points, colour, f"{label} optimisation"))
        arms.append(_Arm(case.results["middle"].points, colour, None, 0.8, "--", False))
    title = (
        f"§3 cylinder at {experiment.distance_fraction:.0%} of the upper-limb length, from rest; "
        "solid: optimisation, dashed: middle elbow"
    )
    return _save(_arm_figure(arms, title), path)


def draw_start_dependence(
    result: StartDependence,
    body: ArmBody,
    path: Path,
    methods: MethodsAtStarts | None = None,
) -> Path:
    """Write ``start_dependence_figure`` to ``path``."""
    return _save(start_dependence_figure(result, body, methods), path)


def start_dependence_figure(
    result: StartDependence, body: ArmBody, methods: MethodsAtStarts | None = None
) -> Figure:
    """Fig. 3: the final postures from rest and from the lateral start, starts drawn faint.

    With ``methods``, the DLS baseline's final postures are drawn faint and dashed behind
    armik's, and a side panel gives every method's distance between its two final elbows.
    """
    arms = [
        _Arm(forward_kinematics(rest_posture(), body), "tab:gray", "start: rest", 0.35, ":"),
        _Arm(
            forward_kinematics(lateral_start(), body),
            "tab:orange",
            "start: abducted 90°",
            0.35,
            ":",
        ),
    ]
    if methods is not None:
        arms += [
            _Arm(methods.baseline_from_rest, "0.55", "dls baseline, from rest", 0.5, "--", False),
            _Arm(
                methods.baseline_from_lateral,
                "tab:brown",
                "dls baseline, from abducted 90°",
                0.5,
                "--",
                False,
            ),
        ]
    arms += [
        _Arm(result.from_rest.points, "k", "optimization, from rest"),
        _Arm(result.from_lateral.points, "tab:orange", "optimization, from abducted 90°"),
    ]
    wrist_mm = ", ".join(f"{c * 1e3:.0f}" for c in result.target.position_m)
    title = (
        f"Fig. 3: wrist ({wrist_mm}) mm, fingers forward, thumb up, from two starts: "
        f"optimization's final elbows {result.elbow_distance_m * 1e3:.0f} mm apart"
    )
    if methods is None:
        return _arm_figure(arms, title)
    panel = _NumberPanel(
        methods.numbers,
        "final elbows apart (mm)",
        "|E from rest − E from abducted 90°| (mm)",
        1e3,
        " mm",
    )
    return _section4_figure(arms, title, panel)


def draw_steering_postures(
    sequence: SteeringSequence, path: Path, methods: MethodsAlongTurn | None = None
) -> Path:
    """Write ``steering_postures_figure`` to ``path``."""
    return _save(steering_postures_figure(sequence, methods), path)


def steering_postures_figure(
    sequence: SteeringSequence, methods: MethodsAlongTurn | None = None
) -> Figure:
    """Fig. 4: every sixth posture along the wheel turn.

    With ``methods``, the DLS baseline's postures at the same turns are drawn faint and dashed
    behind armik's, and a side panel gives every method's jump ratio (largest elbow step over
    the median step) against the finding's threshold.
    """
    count = len(sequence.results)
    colours = plt.get_cmap("plasma")(np.linspace(0.0, 0.85, count))
    shown = range(0, count, 6)
    turns = [math.degrees(t) for t in sequence.turns_rad]
    peak = int(np.argmax(turns))
    arms = []
    if methods is not None:
        arms += [
            _Arm(
                methods.baseline_points[i],
                "0.55",
                "dls baseline, same turns" if i == 0 else None,
                0.45,
                "--",
                False,
            )
            for i in shown
        ]
    arms += [
        _Arm(
            sequence.results[i].points,
            colours[i],
            f"{'out' if i <= peak else 'back'} {turns[i]:.0f}°",
        )
        for i in shown
    ]
    title = "Fig. 4: optimization postures along the wheel turn (colour = time)"
    if methods is None:
        return _arm_figure(arms, title)
    panel = _NumberPanel(
        methods.numbers,
        "jumps along the turn",
        f"largest / median elbow step; red: {MAX_STEP_OVER_MEDIAN:g}× limit",
        1.0,
        "×",
        MAX_STEP_OVER_MEDIAN,
    )
    return _section4_figure(arms, title, panel)


def draw_steering_joints(sequence: SteeringSequence, path: Path) -> Path:
    """Fig. 4: the seven joint angles and the wheel turn over the steps of the turn."""
    count = len(sequence.results)
    fig, joints = plt.subplots(figsize=(9.0, 4.5))
    steps = np.arange(count)
    for column, name in enumerate(JOINT_NAMES):
        joints.plot(steps, np.degrees(sequence.joints_rad[:, column]), label=name)
    joints.plot(steps, np.degrees(sequence.turns_rad), "k--", lw=2, label="wheel turn")
    failed = [i for i, r in enumerate(sequence.results) if not r.converged]
    if failed:
        joints.scatter(failed, np.zeros(len(failed)), marker="x", color="r", label="not converged")
    joints.set_xlabel("step along the turn (5° of wheel per step)")
    joints.set_ylabel("angle (°)")
    joints.grid(alpha=0.3)
    joints.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    joints.set_title("Fig. 4: joint angles over the wheel turn")
    fig.tight_layout()
    return _save(fig, path)


@dataclass(frozen=True, slots=True)
class _Distribution:
    """One predictor's values in one panel, with the statistic and interval marked on top."""

    name: str
    values: FloatArray
    estimate: float
    interval: Interval
    baseline: bool
    colour: object


def _distributions(
    comparison: MeasuredComparison, task: str, field: str, scale: float
) -> list[_Distribution]:
    """Per predictor: its row values on ``task`` and the ``GroupSummary`` interval ``field``."""
    value_of = "elbow_error_m" if field == "median_m" else "swivel_error_rad"
    method_index = 0
    out = []
    for predictor in comparison.predictors:
        values = np.array(
            [
                getattr(r, value_of)
                for r in comparison.scored
                if r.predictor == predictor.name and task in (ALL_TASKS, r.task)
            ]
        )
        cell: Interval = getattr(comparison.summary(task, predictor.name), field)
        baseline = predictor.role == "baseline"
        colour: object = BASELINE_FACE
        if not baseline:
            colour = _METHOD_COLOURS[method_index % len(_METHOD_COLOURS)]
            method_index += 1
        scaled = Interval(cell.estimate * scale, cell.low * scale, cell.high * scale, cell.people)
        out.append(
            _Distribution(predictor.name, values * scale, scaled.estimate, scaled, baseline, colour)
        )
    return out


def _draw_distributions(
    ax: Axes, items: Sequence[_Distribution], panel: str, number: str, rng: np.random.Generator
) -> None:
    """Horizontal box + strip per predictor, best (first) on top, statistic and interval marked.

    Artists carry ``gid`` ``"box:<panel>:<name>"`` (the box) and ``"estimate:<panel>:<name>"``
    (the marked statistic, its x data the value) so that tests can read back what is drawn.
    Each tick label is the name and the marked statistic, formatted with ``number``.
    """
    rows = np.arange(len(items))[::-1]  # first item at the top
    boxes = ax.boxplot(
        [d.values for d in items],
        positions=rows,
        orientation="horizontal",
        widths=0.62,
        patch_artist=True,
        showfliers=False,
        whis=(5.0, 95.0),
        medianprops={"color": "0.3", "lw": 1.0},
        whiskerprops={"color": "0.5"},
        capprops={"color": "0.5"},
    )
    for patch, d in zip(boxes["boxes"], items, strict=True):
        patch.set_facecolor(d.colour)
        patch.set_alpha(0.55 if not d.baseline else 1.0)
        patch.set_edgecolor("0.45")
        if d.baseline:
            patch.set_hatch(BASELINE_HATCH)
        patch.set_gid(f"box:{panel}:{d.name}")
    for row, d in zip(rows, items, strict=True):
        jitter = rng.uniform(-0.2, 0.2, len(d.values))
        ax.scatter(d.values, row + jitter, s=4, color="0.25", alpha=0.35, lw=0, zorder=3)
        ax.plot([d.interval.low, d.interval.high], [row, row], color="k", lw=2.6, zorder=4)
        (marker,) = ax.plot(
            [d.estimate], [row], "D", color="k", mfc="white", ms=5.5, mew=1.5, zorder=5
        )
        marker.set_gid(f"estimate:{panel}:{d.name}")
    labels = [f"{d.name}  {round(d.estimate, 1) or 0.0:{number}}" for d in items]  # no "-0.0"
    ax.set_yticks(rows, labels, fontsize=8)
    for label, d in zip(ax.get_yticklabels(), items, strict=True):
        if not d.baseline:
            label.set_fontweight("bold")
    ax.set_ylim(-0.6, len(items) - 0.4)
    ax.grid(axis="x", alpha=0.3)


def _reach(d: _Distribution) -> float:
    """How far from zero a panel must reach to show the whisker ends and the interval."""
    ends = np.percentile(d.values, [5.0, 95.0])
    return float(max(np.abs(ends).max(), abs(d.interval.low), abs(d.interval.high)))


def _clip_dots(axes: Sequence[Axes], low: float, high: float) -> None:
    """Set the shared x range of a row; dots beyond it are redrawn as ◂/▸ at the edge."""
    axes[0].set_xlim(low, high)
    for ax in axes:
        for dots in list(ax.collections):
            offsets = np.asarray(dots.get_offsets())
            if offsets.size == 0:
                continue
            for side, bound, marker in (
                (offsets[:, 0] > high, high, ">"),
                (offsets[:, 0] < low, low, "<"),
            ):
                if side.any():
                    ax.scatter(
                        np.full(int(side.sum()), bound),
                        offsets[side, 1],
                        s=12,
                        marker=marker,
                        color="0.25",
                        lw=0,
                        zorder=3,
                        clip_on=False,
                    )
            dots.set_offsets(offsets[(offsets[:, 0] <= high) & (offsets[:, 0] >= low)])


def measured_figure(comparison: MeasuredComparison, title: str = "") -> Figure:
    """Per task and all rows: elbow-error and swivel-error distributions of every predictor.

    Top row: elbow error |E_pred − E_meas| (mm) per row, predictors sorted by median error (best
    on top), the median (◇) and its 95 % bootstrap interval over people (black bar) marked.
    Bottom row: swivel error (°) per row around zero, sorted by |mean| (the swivel bias), the
    mean and its interval marked. Boxes span the quartiles, whiskers the 5th–95th percentiles,
    dots are rows. armik's methods are coloured with bold names; baselines are grey, hatched.
    """
    tasks = [*comparison.tasks, ALL_TASKS]
    fig, grid = plt.subplots(
        2, len(tasks), figsize=(3.6 * len(tasks) + 1.0, 8.2), sharex="row", squeeze=False
    )
    rng = np.random.default_rng(0)
    largest = widest = 0.0
    for column, task in enumerate(tasks):
        rows = comparison.summary(task, comparison.names[0]).rows
        errors = sorted(_distributions(comparison, task, "median_m", 1e3), key=lambda d: d.estimate)
        _draw_distributions(grid[0, column], errors, f"error:{task}", ".1f", rng)
        grid[0, column].set_title(f"{task} ({rows} rows)", fontsize=10)
        swivel = sorted(
            _distributions(comparison, task, "swivel_bias_rad", 180.0 / math.pi),
            key=lambda d: abs(d.estimate),
        )
        _draw_distributions(grid[1, column], swivel, f"swivel:{task}", "+.1f", rng)
        grid[1, column].axvline(0.0, color="k", lw=0.9, zorder=2)
        largest = max(largest, *(_reach(d) for d in errors))
        widest = max(widest, *(_reach(d) for d in swivel))
    # Rows share an axis; a few far rows would squash every box, so they sit at the edge (▸).
    _clip_dots(grid[0], 0.0, 1.1 * largest)
    _clip_dots(grid[1], -1.1 * widest, 1.1 * widest)
    for ax in grid[0]:
        ax.set_xlabel("elbow error (mm)")
    for ax in grid[1]:
        ax.set_xlabel("swivel error (°), > 0 = more out/up")
    grid[0, 0].set_ylabel("sorted by median error")
    grid[1, 0].set_ylabel("sorted by |swivel bias|")
    correction = "with" if comparison.correct_landmarks else "without"
    heading = (
        f"Measured elbows: {comparison.rows} rows, {len(comparison.people)} people, "
        f"leave-one-person-out, {correction} the landmark correction; "
        "bold coloured = armik's methods, grey hatched = baselines\n"
        "◇ and the number by the name: median elbow error, mm (top), mean swivel error = "
        "swivel bias, ° (bottom); black bar: its 95 % interval over people; "
        "box: quartiles, whiskers: 5–95 %, dots: rows (▸ beyond the axis)"
    )
    fig.suptitle(title or heading, fontsize=9.5)
    # Fixed margins: tight_layout would measure every tick label of the 2 × 4 panels (≈ 2 s).
    fig.subplots_adjust(left=0.1, right=0.985, bottom=0.065, top=0.88, wspace=0.56, hspace=0.25)
    return fig


def draw_measured(comparison: MeasuredComparison, path: Path, title: str = "") -> Path:
    """Write ``measured_figure`` (error and swivel distributions per task) to ``path``."""
    return _save(measured_figure(comparison, title), path)
