"""Measured rows made ready for prediction: body, start, correction, circle; fit-weights."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from armik.config import load_body
from armik.errors import InputError
from armik.kinematics.body import ArmBody
from armik.kinematics.posture import forward_kinematics, posture_from_points, rest_posture
from armik.validate.fit import fit_weights
from armik.validate.measured import (
    corrected_hand_frame,
    measured_body,
    measured_final_posture,
    measured_start,
    prepare_cases,
    start_wrist_deviations,
    wrist_deviation_offsets,
)
from armik.validate.reference_data import (
    MeasuredReach,
    hand_frame_from_landmarks,
    load_adl_endpoints,
)


def test_measured_start_and_body_reproduce_the_measured_points(
    two_people_rows: list[MeasuredReach],
) -> None:
    row = two_people_rows[0]
    start, from_rest = measured_start(row)
    assert not from_rest
    s = row.start
    start_body = ArmBody(
        float(np.linalg.norm(s.elbow_m)), float(np.linalg.norm(s.wrist_m - s.elbow_m))
    )
    points = forward_kinematics(start, start_body)
    np.testing.assert_allclose(points.elbow, s.elbow_m, atol=1e-9)
    np.testing.assert_allclose(points.wrist, s.wrist_m, atol=1e-9)
    body = measured_body(row)
    assert body.upper_arm_m == pytest.approx(float(np.linalg.norm(row.key.elbow_m)))


def test_degenerate_start_hand_frame_falls_back_to_rest(
    two_people_rows: list[MeasuredReach],
) -> None:
    row = two_people_rows[0]
    broken = replace(row, start=replace(row.start, finger_base_m=row.start.wrist_m))
    start, from_rest = measured_start(broken)
    assert from_rest
    np.testing.assert_allclose(start.R_shoulder_humerus, rest_posture().R_shoulder_humerus)


def test_deviation_offset_makes_the_start_wrist_neutral() -> None:
    row = load_adl_endpoints()[0]
    offsets = wrist_deviation_offsets([row])  # one row: its own start deviation
    offset = offsets[(row.participant, row.side)]
    assert offset == start_wrist_deviations([row])[(row.participant, row.side)][0]
    assert abs(offset) > 0.01  # the landmark offset is real on this row
    hand = corrected_hand_frame(hand_frame_from_landmarks(row.start), offset)
    np.testing.assert_allclose(hand.T @ hand, np.eye(3), atol=1e-12)
    posture = posture_from_points(row.start.elbow_m, row.start.wrist_m, hand)
    assert posture.wrist_abduction_rad == pytest.approx(0.0, abs=1e-9)
    # Only the deviation changes: the long axis stays in the plane it was in, flexion is kept.
    raw = posture_from_points(
        row.start.elbow_m, row.start.wrist_m, hand_frame_from_landmarks(row.start)
    )
    assert posture.wrist_flexion_rad == pytest.approx(raw.wrist_flexion_rad, abs=1e-9)


def test_cases_carry_the_row_its_circle_and_the_chosen_correction(
    two_people_rows: list[MeasuredReach],
) -> None:
    limits = load_body().limits
    corrected = prepare_cases(two_people_rows, limits)
    raw = prepare_cases(two_people_rows, limits, correct_landmarks=False)
    offsets = wrist_deviation_offsets(two_people_rows)
    for c, r, row in zip(corrected, raw, two_people_rows, strict=True):
        assert c.row is row and c.index == r.index
        assert c.deviation_offset_rad == offsets[(row.participant, row.side)]
        assert r.deviation_offset_rad == 0.0
        np.testing.assert_allclose(r.target.R_shoulder_hand, hand_frame_from_landmarks(row.key))
        # The measured elbow lies on the row's own circle, at its measured swivel.
        np.testing.assert_allclose(
            c.elbow_at_swivel_out(c.measured_swivel_out_rad), row.key.elbow_m, atol=1e-12
        )
        assert c.measured_swivel_out_rad == pytest.approx(row.swivel_out_rad, abs=1e-3)
        final = forward_kinematics(measured_final_posture(c), c.body)
        np.testing.assert_allclose(final.elbow, row.key.elbow_m, atol=1e-9)


def test_fit_weights_trains_and_scores_on_different_people(
    adl_rows: list[MeasuredReach],
) -> None:
    rows = [r for r in adl_rows if r.participant in ("ADL001", "ADL005")][::20]
    grid = ((1.5,), (2.0,), (3.0, 9.0))
    fit = fit_weights(rows, load_body().limits, {"ADL001"}, grid)
    assert fit.train_participants == ("ADL001",)
    assert fit.test_participants == ("ADL005",)
    assert fit.grid == ((1.5, 2.0, 3.0), (1.5, 2.0, 9.0))
    best = fit.grid[int(np.argmin(fit.train_mean_m))]
    assert (fit.fitted.k_sw, fit.fitted.k_wf, fit.fitted.k_wa) == best
    assert fit.fitted.k_ep == 1.0
    test_rows = sum(r.participant == "ADL005" for r in rows)
    assert fit.paper_test.rows == fit.fitted_test.rows == test_rows
    assert fit.at_grid_edge == ("k_wa",)
    assert math.isfinite(fit.paper_test.mean_m.estimate)
    with pytest.raises(InputError, match="both must be non-empty"):
        fit_weights(rows, load_body().limits, {"ADL001", "ADL005"}, grid)
    with pytest.raises(InputError, match="no participant ADL999 in the data"):
        fit_weights(rows, load_body().limits, {"ADL001", "ADL999"}, grid)
