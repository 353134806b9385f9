"""The shared data's measured start and final postures, calibrated, for the joint-limit tests.

Each of the 240 rows of ``ue_adl_endpoints.csv`` gives two postures: the start (hands resting on
the table) and the final one (end of reach, or cup grasped), built from the measured elbow, wrist
and hand frame after the documented hand-landmark calibration (``armik.validate.measured``: each
arm's start-frame median wrist deviation is its neutral). ``EXCLUDED`` lists the rows that no
wrist can take (docs/joint_limits.md, "What is still excluded"); the postures and the fit
recipe live in ``armik.validate.wrist_fit``, which the validation refits per held-out person.

Run it to print the fractions inside each limit, the wrist fit of ``config/body.toml``, or the
rigid-hand check of the landmarks (``hand_centre_residuals``)::

    python tests/kinematics/measured_postures.py [--body FILE] [--fit-wrist] [--landmarks]
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from functools import cache

import numpy as np

from armik.config import default_limits, load_body
from armik.kinematics.limit_data import fraction_table, smallest_wrist_ellipse
from armik.kinematics.posture import ArmPosture
from armik.validate import wrist_fit
from armik.validate.measured import prepare_cases
from armik.validate.reference_data import load_adl_endpoints
from armik.validate.wrist_fit import EXCLUDED, MeasuredPosture

__all__ = ["EXCLUDED", "MeasuredPosture", "measured_postures", "posture_groups"]


@cache
def measured_postures() -> tuple[MeasuredPosture, ...]:
    """Start then final posture of every row, calibrated, in file order."""
    return wrist_fit.measured_postures(prepare_cases(load_adl_endpoints(), default_limits()))


def posture_groups(include_excluded: bool = True) -> dict[str, list[ArmPosture]]:
    """The postures by instant, and all of them; without the excluded rows if asked."""
    kept = [m for m in measured_postures() if include_excluded or m.excluded is None]
    return {
        "start": [m.posture for m in kept if m.instant == "start"],
        "final": [m.posture for m in kept if m.instant == "final"],
        "start + final": [m.posture for m in kept],
    }


def wrist_fit_points_rad() -> np.ndarray:
    """(adduction, extension) of the kept postures and the clinical maxima, radians, (N, 2)."""
    return wrist_fit.wrist_fit_points_rad(measured_postures())


#: Offsets of the hand's turning centre along the forearm axis tried (mm, distal of W).
CENTRE_OFFSETS_MM = np.arange(-40.0, 41.0, 1.0)


def hand_centre_residuals(
    centre_mm: float | None = None,
) -> tuple[float, list[tuple[tuple[str, str, str, str, int], float]]]:
    """How far each frame's hand landmark FB is from a rigid hand turning about the wrist.

    A hand that turns about a point P on the forearm axis (P = W + c·unit(W − E)) keeps FB at
    one distance from P: the arm's median over its 60 frames. The residual of each frame is its
    |P − FB| less that median, millimetres, signed. The forearm's roll (the styloid line) does
    not enter, so a misplaced styloid cannot move it. ``centre_mm`` is c; None fits it, one
    value for every arm, by least squares on the grid ``CENTRE_OFFSETS_MM``. Returns c and the
    residuals keyed (participant, side, task, instant, trial).
    """
    frames = []
    for row in load_adl_endpoints():
        for instant, landmarks in (("start", row.start), ("final", row.key)):
            axis = landmarks.wrist_m - landmarks.elbow_m
            axis = axis / np.linalg.norm(axis)
            offset = 1e3 * (landmarks.finger_base_m - landmarks.wrist_m)
            along = float(offset @ axis)
            across = float(np.linalg.norm(offset - along * axis))
            frames.append(
                ((row.participant, row.side, row.task, instant, row.trial), along, across)
            )

    def residuals(c: float) -> list[float]:
        by_arm: dict[tuple[str, str], list[float]] = defaultdict(list)
        for key, along, across in frames:
            by_arm[key[:2]].append(math.hypot(along - c, across))
        median = {arm: float(np.median(values)) for arm, values in by_arm.items()}
        return [math.hypot(a - c, r) - median[key[:2]] for key, a, r in frames]

    if centre_mm is None:
        centre_mm = float(
            min(CENTRE_OFFSETS_MM, key=lambda c: float(np.sum(np.square(residuals(c)))))
        )
    return centre_mm, [
        (key, r) for (key, _, _), r in zip(frames, residuals(centre_mm), strict=True)
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--body", help="body file (default: the shipped config/body.toml)")
    parser.add_argument("--fit-wrist", action="store_true", help="print the wrist-ellipse fit")
    parser.add_argument(
        "--landmarks", action="store_true", help="print the rigid-hand check of every frame"
    )
    args = parser.parse_args(argv)
    out = sys.stdout
    if args.landmarks:
        centre, found = hand_centre_residuals()
        found.sort(key=lambda item: -abs(item[1]))
        out.write(f"hand turning centre {centre:+.0f} mm along E->W from W; largest residuals:\n")
        for key, residual in found[:10]:
            out.write(f"  {' '.join(str(k) for k in key)}: {residual:+.1f} mm\n")
        return 0
    if args.fit_wrist:
        fit = smallest_wrist_ellipse(wrist_fit_points_rad())
        d = math.degrees
        out.write(
            f"smallest ellipse over {len(wrist_fit_points_rad())} points (degrees): "
            f"a {d(fit.a_rad):.2f}, b {d(fit.b_rad):.2f}, alpha {d(fit.alpha_rad):.2f}, "
            f"adduction centre {d(fit.adduction_centre_rad):.2f}, "
            f"extension centre {d(fit.extension_centre_rad):.2f}\n"
        )
        return 0
    limits = load_body(args.body).limits
    out.write("All measured postures:\n\n" + fraction_table(posture_groups(), limits) + "\n\n")
    excluded = sum(m.excluded is not None for m in measured_postures())
    out.write(f"Without the {excluded} excluded postures:\n\n")
    out.write(fraction_table(posture_groups(include_excluded=False), limits) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
