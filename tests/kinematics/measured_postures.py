"""The shared data's measured start and final postures, calibrated, for the joint-limit tests.

Each of the 240 rows of ``ue_adl_endpoints.csv`` gives two postures: the start (hands resting on
the table) and the final one (end of reach, or cup grasped), built from the measured elbow, wrist
and hand frame after the documented hand-landmark calibration (``armik.validate.measured``: each
arm's start-frame median wrist deviation is its neutral). ``EXCLUDED`` lists the rows that no
wrist can take (docs/joint_limits.md, "What is still excluded"); the postures and the fit
recipe live in ``armik.validate.wrist_fit``, which the validation refits per held-out person.

Run it to print the fractions inside each limit, or the wrist fit of ``config/body.toml``::

    python tests/kinematics/measured_postures.py [--body FILE] [--fit-wrist]
"""

from __future__ import annotations

import argparse
import math
import sys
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--body", help="body file (default: the shipped config/body.toml)")
    parser.add_argument("--fit-wrist", action="store_true", help="print the wrist-ellipse fit")
    args = parser.parse_args(argv)
    out = sys.stdout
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
