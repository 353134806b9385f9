"""The wrist ellipse fitted to measured postures: the shipped one, and one per held-out person.

The shipped wrist ellipse (``config/body.toml``, [FIT]) is the least-area ellipse holding the
clinical wrist maxima and the calibrated start and final postures of all the shared data's
people. Scored on those same people it would flatter every solver: a person's own final wrist
angles would have widened the limit the solver answers them with. So the validation answers each
person with the ellipse fitted, the same way, on everyone else (``held_out_limits``), as it does
for every other fitted quantity (``protocol.leave_one_person_out``).

The postures are built as for the joint-limit figures (docs/joint_limits.md): the measured
elbow, wrist and hand frame, after the row's hand-landmark calibration; ``EXCLUDED`` are the
landmark artefacts no wrist can take.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from armik.config import default_limits
from armik.kinematics.limit_data import smallest_wrist_ellipse
from armik.kinematics.limits import JointLimits, WristEllipse
from armik.kinematics.posture import ArmPosture, anatomical_from_posture
from armik.validate.measured import MeasuredCase, measured_final_posture, prepare_cases
from armik.validate.reference_data import load_adl_endpoints

#: (participant, side, task, instant) → why no wrist can take these postures.
EXCLUDED: dict[tuple[str, str, str, str], str] = {
    ("ADL004", "L", "drink_grasp", "final"): (
        "W→FB lies 65–76° from the forearm axis (16–29° in the same arm's 10 reaches and 15 "
        "starts): 42–53° of radial deviation after the calibration, twice any wrist's"
    ),
}

#: Clinical wrist maxima that the wrist fit must hold (AAOS, Norkin & White Table A.1), degrees:
#: (adduction, extension) — extension 70, flexion 80, radial 20, ulnar 30.
CLINICAL_WRIST_DEG = ((0.0, 70.0), (0.0, -80.0), (-20.0, 0.0), (30.0, 0.0))


@dataclass(frozen=True)
class MeasuredPosture:
    """One calibrated posture of the measured data and where it comes from.

    Attributes:
        participant: The person.
        side: ``"L"`` or ``"R"``, the arm (a left arm mirrored into a right one).
        task: The row's task.
        trial: The row's trial number.
        instant: ``"start"`` (hands resting) or ``"final"`` (end of reach, cup grasped).
        posture: The posture (right-arm sense).
    """

    participant: str
    side: str
    task: str
    trial: int
    instant: str
    posture: ArmPosture

    @property
    def excluded(self) -> str | None:
        """Why this posture is left out of the fit and the 99 % target, or None."""
        return EXCLUDED.get((self.participant, self.side, self.task, self.instant))


def measured_postures(cases: Sequence[MeasuredCase]) -> tuple[MeasuredPosture, ...]:
    """Each case's measured start (unless it starts from rest) then its final posture."""
    postures = []
    for case in cases:
        row = case.row
        where = (row.participant, row.side, row.task, row.trial)
        if not case.start_from_rest:
            postures.append(MeasuredPosture(*where, "start", case.start))
        postures.append(MeasuredPosture(*where, "final", measured_final_posture(case)))
    return tuple(postures)


def wrist_fit_points_rad(postures: Sequence[MeasuredPosture]) -> NDArray[np.float64]:
    """(adduction, extension) of the postures not excluded and the clinical maxima, (N, 2)."""
    kept = [anatomical_from_posture(m.posture) for m in postures if m.excluded is None]
    measured = [(a.wrist_adduction_rad, a.wrist_extension_rad) for a in kept]
    clinical = [(math.radians(x), math.radians(y)) for x, y in CLINICAL_WRIST_DEG]
    return np.array(measured + clinical, dtype=float)


def fitted_wrist_ellipse(postures: Sequence[MeasuredPosture]) -> WristEllipse:
    """The shipped recipe: the least-area ellipse, semi-axes rounded up to 0.5°, others to 0.1°."""
    fit = smallest_wrist_ellipse(wrist_fit_points_rad(postures))

    def up(x: float) -> float:
        return math.radians(math.ceil(math.degrees(x) * 2.0 - 1e-9) / 2.0)

    def tenth(x: float) -> float:
        return math.radians(round(math.degrees(x), 1))

    return WristEllipse(
        up(fit.a_rad),
        up(fit.b_rad),
        tenth(fit.alpha_rad),
        tenth(fit.adduction_centre_rad),
        tenth(fit.extension_centre_rad),
    )


def held_out_limits(
    people: Iterable[str], limits: JointLimits, *, correct_landmarks: bool = True
) -> dict[str, JointLimits]:
    """Per person, ``limits`` with the wrist ellipse fitted on the shared data without them.

    The fit takes every posture of the shared data (``load_adl_endpoints``) but that person's,
    prepared with or without the hand-landmark calibration, as the rows scored are; a person
    not in the shared data gets the fit on all of it.

    Args:
        people: The participants to answer.
        limits: The limits whose wrist ellipse is the fitted one; the other limits are clinical
            and stay as they are.
        correct_landmarks: The calibration of the postures fitted (``measured.prepare_cases``).
    """
    return {
        person: dataclasses.replace(limits, wrist=_ellipse_without(person, correct_landmarks))
        for person in dict.fromkeys(people)
    }


@lru_cache(maxsize=32)
def _ellipse_without(person: str, correct_landmarks: bool) -> WristEllipse:
    others = [m for m in _shared_postures(correct_landmarks) if m.participant != person]
    return fitted_wrist_ellipse(others)


@lru_cache(maxsize=2)
def _shared_postures(correct_landmarks: bool) -> tuple[MeasuredPosture, ...]:
    rows = load_adl_endpoints()
    return measured_postures(
        prepare_cases(rows, default_limits(), correct_landmarks=correct_landmarks)  # any limits
    )


__all__ = [
    "CLINICAL_WRIST_DEG",
    "EXCLUDED",
    "MeasuredPosture",
    "fitted_wrist_ellipse",
    "held_out_limits",
    "measured_postures",
    "wrist_fit_points_rad",
]
