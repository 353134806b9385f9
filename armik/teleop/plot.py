"""The picture of a run: arm postures in 3-D, joint angles over time, commanded vs present.

Drawn from a recording (the same file ``--record`` writes), so any session can be plotted after
the fact, and the demo's figure shows what was really sent to and read from the servos.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from armik_hardware.mapping import rad_from_ticks
from armik_hardware.rig import Rig

from armik.kinematics.body import ArmBody
from armik.kinematics.posture import JOINT_NAMES, forward_kinematics, posture_from_joints
from armik.teleop.recording import read_recording


@dataclass(frozen=True, slots=True, eq=False)
class RunTrace:
    """A recording as arrays: time (s), states, commanded and present joint angles (rad)."""

    t_s: np.ndarray
    states: list[str]
    commanded_rad: dict[str, np.ndarray]
    present_rad: dict[str, np.ndarray]


def trace_from_recording(path: str | Path, rig: Rig) -> RunTrace:
    """Read a recording and turn its ticks back into joint angles with the rig's mapping."""
    _, cycles = read_recording(path)
    t, states = [], []
    commanded: dict[str, list[float]] = {s.joint: [] for s in rig.servos}
    present: dict[str, list[float]] = {s.joint: [] for s in rig.servos}
    for cycle in cycles:
        t.append(float(cycle["t"]))
        states.append(str(cycle["state"]))
        for spec in rig.servos:
            for source, sink in (("commanded_ticks", commanded), ("present_ticks", present)):
                ticks = cycle[source].get(spec.joint)
                value = (
                    math.nan
                    if ticks is None
                    else rad_from_ticks(ticks, spec.zero_ticks, spec.direction, spec.gear_ratio)
                )
                sink[spec.joint].append(value)
    return RunTrace(
        np.asarray(t),
        states,
        {j: np.asarray(v) for j, v in commanded.items()},
        {j: np.asarray(v) for j, v in present.items()},
    )


def _draw_arm(ax: object, joints: dict[str, float], body: ArmBody, colour: object) -> None:
    points = forward_kinematics(posture_from_joints(joints), body)
    chain = np.array([points.shoulder, points.elbow, points.wrist, points.grip])
    ax.plot(chain[:, 0], chain[:, 1], chain[:, 2], "-o", color=colour, lw=2, ms=3)  # type: ignore[attr-defined]
    thumb = points.wrist + 0.05 * points.R_shoulder_hand[:, 1]
    ax.plot(*np.array([points.wrist, thumb]).T, color=colour, lw=1, alpha=0.7)  # type: ignore[attr-defined]


def plot_run(trace: RunTrace, body: ArmBody, out: str | Path, title: str = "armik demo") -> Path:
    """Write the run's figure as a PNG and return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(13, 7.5))
    figure.suptitle(title)
    arm = figure.add_subplot(1, 2, 1, projection="3d")
    engaged = [i for i, s in enumerate(trace.states) if s in ("ENGAGED", "HOLD")]
    indices = engaged or list(range(len(trace.states)))
    picks = np.linspace(0, len(indices) - 1, min(6, len(indices))).round().astype(int)
    colours = plt.cm.viridis(np.linspace(0, 1, len(picks)))
    for colour, pick in zip(colours, picks, strict=True):
        i = indices[pick]
        joints = {j: float(v[i]) for j, v in trace.commanded_rad.items() if math.isfinite(v[i])}
        _draw_arm(arm, joints, body, colour)
        grip = forward_kinematics(posture_from_joints(joints), body).grip
        arm.text(*grip, f"{trace.t_s[i]:.1f}s", fontsize=7)
    wrists = np.array(
        [
            forward_kinematics(
                posture_from_joints({j: float(v[i]) for j, v in trace.commanded_rad.items()}), body
            ).wrist
            for i in indices[:: max(1, len(indices) // 300)]
        ]
    )
    arm.plot(*wrists.T, color="grey", lw=0.8, alpha=0.7, label="wrist path")
    arm.scatter([0], [0], [0], color="k", s=30)
    # A sketch of the trunk: the other shoulder and the spine, for orientation.
    arm.plot([0.0, -0.36], [0.0, 0.0], [0.0, 0.0], color="k", lw=3, alpha=0.3)
    arm.plot([-0.18, -0.18], [0.0, 0.0], [0.0, -0.5], color="k", lw=3, alpha=0.3)
    reach = body.upper_arm_m + body.forearm_m + body.hand_m
    arm.set_xlim(-0.45, reach - 0.2)
    arm.set_ylim(-0.15, reach)
    arm.set_zlim(-reach, 0.25)
    arm.set_box_aspect((reach + 0.25, reach + 0.15, reach + 0.25))
    arm.legend(loc="upper left", fontsize=7)
    arm.set_xlabel("X lateral (m)")
    arm.set_ylabel("Y anterior (m)")
    arm.set_zlabel("Z up (m)")
    arm.set_title("commanded postures (shoulder at the origin)")
    arm.view_init(elev=18, azim=-130)
    angles = figure.add_subplot(2, 2, 2)
    for joint in JOINT_NAMES:
        if joint in trace.commanded_rad:
            angles.plot(trace.t_s, np.degrees(trace.commanded_rad[joint]), label=joint, lw=1.2)
    angles.set_ylabel("commanded joint angle (°)")
    angles.legend(fontsize=7, ncol=2, loc="upper right")
    angles.grid(alpha=0.3)
    _shade_states(angles, trace)
    follow = figure.add_subplot(2, 2, 4, sharex=angles)
    for joint in ("shoulder_flexion", "elbow_flexion", "forearm_pronation"):
        if joint in trace.commanded_rad:
            line = follow.plot(trace.t_s, np.degrees(trace.commanded_rad[joint]), lw=1.2,
                               label=f"{joint} commanded")[0]  # fmt: skip
            follow.plot(trace.t_s, np.degrees(trace.present_rad[joint]), "--", lw=1.2,
                        color=line.get_color(), label=f"{joint} present")  # fmt: skip
    follow.set_xlabel("time (s)")
    follow.set_ylabel("joint angle (°)")
    follow.legend(fontsize=7, loc="upper right")
    follow.grid(alpha=0.3)
    _shade_states(follow, trace)
    figure.tight_layout()
    path = Path(out)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _shade_states(ax: object, trace: RunTrace) -> None:
    """Grey bands where the loop was aligning or holding."""
    shades = {"ALIGNING": "#dddddd", "HOLD": "#ffd7a8"}
    start = 0
    for i in range(1, len(trace.states) + 1):
        if i == len(trace.states) or trace.states[i] != trace.states[start]:
            colour = shades.get(trace.states[start])
            if colour is not None and i - 1 > start:
                ax.axvspan(trace.t_s[start], trace.t_s[i - 1], color=colour, alpha=0.6, lw=0)  # type: ignore[attr-defined]
            start = i
