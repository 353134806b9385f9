"""The present posture of a rig's arms as a picture: ``armik check --plot``.

Each arm's joint angles, read from the bus, are drawn with the shipped body: a one-arm rig in its
arm's body frame, a two-arm rig with both arms in one scene, each from its own shoulder
(`armik.kinematics.arm_placement`: the right arm's body frame, the left shoulder along −X). A left
arm's angles are in the right-arm sense every solve uses, so its points are mirrored before they
are placed (`arm_points`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from armik.config import load_body
from armik.errors import ArmikError
from armik.kinematics.arm_placement import arm_points, shoulders_m
from armik.kinematics.body import ArmBody
from armik.kinematics.posture import ArmPoints

__all__ = ["plot_posture", "scene_points"]

_COLOURS = {"right": "tab:blue", "left": "tab:orange"}


def scene_points(
    joints_by_arm: Mapping[str | None, Mapping[str, float]], body: ArmBody
) -> dict[str, ArmPoints]:
    """Each arm's points in the picture's scene frame, keyed ``"right"``/``"left"``.

    Args:
        joints_by_arm: Arm (None for a one-arm rig, drawn as a right arm) -> joint name ->
            angle (rad); missing joints are taken at 0.
        body: The segment lengths the arms are drawn with.
    """
    shoulders = shoulders_m(joints_by_arm, body)
    points = {}
    for arm, joints in joints_by_arm.items():
        side = "right" if arm is None else arm
        points[side] = arm_points(joints, body, side, shoulders[side])
    return points


def plot_posture(joints_by_arm: Mapping[str | None, Mapping[str, float]], path: str | Path) -> None:
    """Draw the arms' present posture as a small 3-D stick figure (PNG, Agg).

    Args:
        joints_by_arm: Arm (None for a one-arm rig) -> joint name -> angle, radians.
        path: Output file.

    Raises:
        ArmikError: The file could not be written.
    """
    import mpl_toolkits.mplot3d  # noqa: F401 - registers the 3-D projection
    from matplotlib.figure import Figure

    body = load_body().body
    arms = scene_points(joints_by_arm, body)
    shoulders = shoulders_m(joints_by_arm, body)
    girdle = np.array([shoulders["left"], shoulders["right"]])
    fig = Figure(figsize=(4.0 + 1.5 * (len(arms) - 1), 4.0))
    ax = fig.add_subplot(projection="3d")
    ax.plot(girdle[:, 0], girdle[:, 1], girdle[:, 2], color="0.6", lw=3)  # shoulder girdle
    for side, points in arms.items():
        chain = np.array([points.shoulder, points.elbow, points.wrist, points.grip])
        label = f"{side} arm" if len(arms) > 1 else None
        x, y, z = chain.T
        ax.plot(x, y, z, "-o", color=_COLOURS[side], lw=2, label=label)
    reach = body.upper_arm_m + body.forearm_m + body.hand_m
    centre = girdle.mean(axis=0)
    half = reach + 0.5 * float(np.ptp(girdle[:, 0]))
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(-half, half), zlim=(-half, half))
    ax.set(xlabel="X lateral (m)", ylabel="Y anterior (m)", zlabel="Z up (m)")
    ax.set_title("present posture", fontsize=9)
    if len(arms) > 1:
        ax.legend(loc="upper left", fontsize=8)
    fig.subplots_adjust(left=0.0, right=0.86, bottom=0.05, top=0.95)
    try:
        fig.savefig(path, dpi=100, format="png")  # exactly to path, whatever its suffix
    except OSError as err:
        raise ArmikError(f"cannot write the plot {path}: {err.strerror}") from err
