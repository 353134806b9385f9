"""The wrist ellipse refitted per held-out person: no person's postures in the limits they get."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from armik.config import default_limits
from armik.kinematics.posture import anatomical_from_posture
from armik.validate.measured import MeasuredCase, prepare_cases
from armik.validate.predictors import Prediction, Predictor
from armik.validate.protocol import leave_one_person_out
from armik.validate.scores import compare_measured
from armik.validate.wrist_fit import fitted_wrist_ellipse, held_out_limits, measured_postures


@pytest.fixture(scope="module")
def cases(adl_rows) -> tuple[MeasuredCase, ...]:
    return prepare_cases(adl_rows, default_limits())


@pytest.fixture(scope="module")
def by_person(cases):
    return held_out_limits({c.participant for c in cases}, default_limits())


def wrist_angles(postures):
    return [
        (a.wrist_adduction_rad, a.wrist_extension_rad)
        for a in (anatomical_from_posture(m.posture) for m in postures if m.excluded is None)
    ]


def test_each_fold_is_fitted_without_its_person(cases, by_person):
    assert sorted(by_person) == sorted({c.participant for c in cases})
    for person, limits in by_person.items():
        others = tuple(c for c in cases if c.participant != person)
        assert limits.wrist == fitted_wrist_ellipse(measured_postures(others))
        # ...and it holds everyone else's postures (the semi-axes' rounding up covers the 0.1°
        # rounding of the rest), the clinical maxima too
        angles = wrist_angles(measured_postures(others))
        clinical = [(0.0, 70.0), (0.0, -80.0), (-20.0, 0.0), (30.0, 0.0)]
        angles += [(math.radians(a), math.radians(f)) for a, f in clinical]
        assert max(limits.wrist.violation(a, f) for a, f in angles) <= 0.0
        assert limits.shoulder_cone == default_limits().shoulder_cone  # clinical: not refitted


def test_someone_outside_the_data_gets_the_shipped_fit_and_the_calibration_is_the_rows(adl_rows):
    shipped = default_limits()
    assert held_out_limits(["someone else"], shipped)["someone else"].wrist == shipped.wrist
    raw = held_out_limits(["someone else"], shipped, correct_landmarks=False)["someone else"]
    uncorrected = prepare_cases(adl_rows, shipped, correct_landmarks=False)
    assert raw.wrist == fitted_wrist_ellipse(measured_postures(uncorrected))
    assert raw.wrist != shipped.wrist


def test_without_adl004_the_ellipse_is_smaller_and_their_grasps_fall_outside(cases, by_person):
    shipped = default_limits().wrist
    fold = by_person["ADL004"].wrist
    assert fold.a_rad * fold.b_rad < shipped.a_rad * shipped.b_rad
    theirs = [m for m in measured_postures(cases) if m.participant == "ADL004"]
    outside_shipped = sum(shipped.violation(a, f) > 0 for a, f in wrist_angles(theirs))
    outside_fold = sum(fold.violation(a, f) > 0 for a, f in wrist_angles(theirs))
    assert outside_shipped == 0 and outside_fold > 0


def test_the_protocol_answers_each_person_with_their_folds_limits(cases, by_person):
    seen: dict[str, set] = {}

    def predict(case, training):
        seen.setdefault(case.participant, set()).add(case.limits.wrist)
        assert all(t.participant != case.participant for t in training)
        return Prediction(case.measured_elbow_m)

    spy = Predictor("spy", predict, "baseline", False, "records the limits it is given")
    leave_one_person_out(cases, [spy], by_person)
    assert seen == {p: {limits.wrist} for p, limits in by_person.items()}


def test_compare_measured_holds_the_wrist_out_for_the_shipped_ellipse_only(adl_rows, by_person):
    rows = [r for r in adl_rows if r.participant in ("ADL001", "ADL004") and r.trial == 1]
    spy_seen: dict[str, set] = {}

    def predict(case, training):
        spy_seen.setdefault(case.participant, set()).add(case.limits.wrist)
        return Prediction(case.measured_elbow_m)

    spy = Predictor("spy", predict, "baseline", False, "records the limits it is given")
    shipped = default_limits()
    held = compare_measured(rows, shipped, [spy], resamples=10)
    assert held.wrist_held_out
    assert spy_seen == {p: {by_person[p].wrist} for p in ("ADL001", "ADL004")}
    assert by_person["ADL004"].wrist != shipped.wrist
    spy_seen.clear()
    own = replace(shipped, wrist=replace(shipped.wrist, a_rad=shipped.wrist.a_rad + 0.1))
    kept = compare_measured(rows, own, [spy], resamples=10)
    assert not kept.wrist_held_out
    assert spy_seen == {"ADL001": {own.wrist}, "ADL004": {own.wrist}}
