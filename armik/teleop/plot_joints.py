"""The demo figure's joint panels: commanded vs present per joint, the rig's range as bands.

Part of the figure `armik.teleop.plot` draws; one panel per joint, each arm of the run in it (a
two-arm run: the right arm blue/orange, the left green/purple; the left arm's angles are those
of its mirror-built arm, so a mirrored motion draws the same curves).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from armik.kinematics.posture import JOINT_NAMES

if TYPE_CHECKING:
    from armik.teleop.plot import ArmTrace

_BAND, _ALIGN, _HOLD = "#f2c4c4", "#dddddd", "#ffd7a8"


def underlay_width(index: int, count: int) -> float:
    """How much wider the ``index``-th of ``count`` arms' lines are drawn than the last one's.

    A mirrored two-handed motion gives both arms the same joint angles, so the arm drawn last
    hid the other's curves entirely ("the left arm is missing"). Each arm drawn
    earlier is wider, and shows as a border round the later ones where they coincide.
    """
    return 1.0 + 1.4 * (count - 1 - index)


def joint_panels(
    figure: Any, grid: Any, arms: Sequence[ArmTrace], t0_s: float, motion_s: float | None
) -> None:
    """One panel per joint: commanded (solid) vs present (dashed), the rig's ranges as bands.

    ``t0_s``: the first time shown; ``motion_s``: when the motion starts (alignment before it,
    grey), None if it never did.
    """
    cells = [(row, col) for row in range(4) for col in (2, 3)]
    first = None
    for (row, col), joint in zip(cells, JOINT_NAMES, strict=False):
        if not any(joint in arm.trace.commanded_rad for arm in arms):
            continue
        ax = figure.add_subplot(grid[row, col], sharex=first)
        first = first or ax
        values: list[np.ndarray | None] = []
        for index, arm in enumerate(arms):
            trace, shown = arm.trace, arm.trace.t_s >= t0_s
            wide = underlay_width(index, len(arms))
            if joint not in trace.commanded_rad:
                values.append(None)
                continue
            t = trace.t_s[shown]
            commanded = np.degrees(trace.commanded_rad[joint][shown])
            present = np.degrees(trace.present_rad[joint][shown])
            ax.plot(t, commanded, color=arm.commanded_colour, lw=1.5 * wide)
            ax.plot(t, present, "--", color=arm.present_colour, lw=1.3 * wide)
            values.append(np.concatenate([commanded, present]))
        _limit_bands(ax, joint, arms, values)
        if motion_s is not None and motion_s > t0_s:
            ax.axvspan(t0_s, motion_s, color=_ALIGN, lw=0)
        for arm in arms:
            hold_bands(ax, arm.trace, arm.trace.t_s >= t0_s)
        ax.set_title(joint.replace("_", " ") + " (°)", fontsize=9, loc="left", pad=2)
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
        if row == 3 or (row == 2 and col == 3):
            ax.set_xlabel("time (s)", fontsize=8)
    legend_ax = figure.add_subplot(grid[3, 3])
    legend_ax.axis("off")
    handles = []
    for arm in arms:
        name = "" if arm.arm is None else f"{arm.arm} arm: "
        handles += [
            plt_line(arm.commanded_colour, "-", f"{name}commanded"),
            plt_line(arm.present_colour, "--", f"{name}present (read back)"),
        ]
    handles += [
        plt_patch(_BAND, "outside the rig's range"),
        plt_patch(_ALIGN, "start-up alignment"),
        plt_patch(_HOLD, "HOLD"),
    ]
    legend_ax.legend(handles=handles, loc="center", fontsize=9, frameon=False)


def plt_line(colour: str, style: str, label: str) -> Any:
    """A legend entry for a line."""
    from matplotlib.lines import Line2D

    return Line2D([0], [0], color=colour, ls=style, lw=1.5, label=label)


def plt_patch(colour: str, label: str) -> Any:
    """A legend entry for a band."""
    from matplotlib.patches import Patch

    return Patch(color=colour, label=label)


def _limit_bands(
    ax: Any, joint: str, arms: Sequence[ArmTrace], shown_deg: Sequence[np.ndarray | None]
) -> None:
    """Shade beyond the rig's range; zoom on the data but keep a near limit in view.

    ``shown_deg``: per arm, the commanded and present values shown (None: the arm lacks the
    joint). Two arms with different ranges: shaded beyond the narrower one; the text gives the
    arm nearest its own limit.
    """
    ranges = [
        tuple(math.degrees(v) for v in arm.trace.ranges_rad.get(joint, (-math.inf, math.inf)))
        for arm in arms
    ]
    finite = [v[np.isfinite(v)] for v in shown_deg if v is not None]
    values = np.concatenate(finite) if finite else np.zeros(0)
    if not values.size:
        return
    low, high = max(r[0] for r in ranges), min(r[1] for r in ranges)
    lo, hi = float(values.min()), float(values.max())
    middle, half = (lo + hi) / 2.0, max(10.0, (hi - lo) / 2.0 * 1.25)
    y0, y1 = middle - half, middle + half
    # A limit within 15° of the shown window is brought into it: it is the story of that joint.
    if math.isfinite(low) and low > y0 - 15.0:
        y0 = min(y0, low - 3.0)
    if math.isfinite(high) and high < y1 + 15.0:
        y1 = max(y1, high + 3.0)
    if math.isfinite(low):
        ax.axhspan(y0 - 1e3, low, color=_BAND, lw=0)
    if math.isfinite(high):
        ax.axhspan(high, y1 + 1e3, color=_BAND, lw=0)
    ax.set_ylim(y0, y1)
    margin, nearest = math.inf, None
    for arm, (arm_low, arm_high), own in zip(arms, ranges, shown_deg, strict=True):
        own = None if own is None else own[np.isfinite(own)]
        if own is not None and own.size:
            gap = min(float(own.min()) - arm_low, arm_high - float(own.max()))
            if gap < margin:
                margin, nearest = gap, arm.arm
    whose = "" if nearest is None or len(arms) == 1 else f" ({nearest})"
    ax.text(
        0.99, 0.04, f"{margin:.0f}° from the rig's limit{whose}", transform=ax.transAxes,
        ha="right", va="bottom", fontsize=7.5, color="#8a2b2b",
    )  # fmt: skip


def hold_bands(ax: Any, trace: Any, shown: np.ndarray) -> None:
    """Orange bands where the loop was holding."""
    holding = np.array([s == "HOLD" for s in trace.states], dtype=bool) & shown
    edges = np.flatnonzero(np.diff(np.concatenate([[0], holding.astype(int), [0]])))
    for begin, end in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(trace.t_s[begin], trace.t_s[end - 1], color=_HOLD, alpha=0.8, lw=0)
