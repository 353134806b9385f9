"""Predicted vs measured elbows: the baselines, the recomputable errors, the summaries."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.typing import NDArray

from armik.config import load_body
from armik.errors import InputError
from armik.kinematics.body import ArmBody
from armik.kinematics.posture import forward_kinematics, rest_posture
from armik.validate.fit import fit_weights
from armik.validate.measured import (
    PREDICTORS,
    MeasuredComparison,
    compare_measured,
    measured_body,
    measured_start,
    predict_elbow,
    summarise,
)
from armik.validate.reference_data import MeasuredReach, load_adl_endpoints, swivel_out_rad


@pytest.fixture(scope="module")
def rows() -> list[MeasuredReach]:
    everything = load_adl_endpoints()
    # One of each task, from two participants.
    wanted = [("ADL001", "reach_forward"), ("ADL002", "reach_across"), ("ADL003", "drink_grasp")]
    return [next(r for r in everything if (r.participant, r.task) == key) for key in wanted]


@pytest.fixture(scope="module")
def comparison(rows: list[MeasuredReach]) -> MeasuredComparison:
    return compare_measured(rows, load_body().limits)


def _lowest_elbow_by_hand(row: MeasuredReach) -> NDArray[np.float64]:
    """The ψ = 0 elbow, written out: circle centre, radius, lowest direction."""
    upper = float(np.linalg.norm(row.key.elbow_m))
    fore = float(np.linalg.norm(row.key.wrist_m - row.key.elbow_m))
    w = row.key.wrist_m
    d = float(np.linalg.norm(w))
    n = w / d
    cos_b = (upper**2 + d**2 - fore**2) / (2 * upper * d)
    down = np.array([0.0, 0.0, -1.0]) - (-n[2]) * n
    lowest: NDArray[np.float64] = upper * cos_b * n + upper * math.sqrt(
        1 - cos_b**2
    ) * down / np.linalg.norm(down)
    return lowest


def test_lowest_baseline_is_psi_zero_on_the_measured_circle(rows: list[MeasuredReach]) -> None:
    for row in rows:
        elbow, converged, fallback, _ = predict_elbow(row, "lowest", load_body().limits)
        np.testing.assert_allclose(elbow, _lowest_elbow_by_hand(row), atol=1e-12)
        assert swivel_out_rad(np.zeros(3), elbow, row.key.wrist_m) == pytest.approx(0.0, abs=1e-9)
        assert converged and fallback is None


def test_lowest_baseline_errors_recompute(
    comparison: MeasuredComparison, rows: list[MeasuredReach]
) -> None:
    lowest = [p for p in comparison.predictions if p.method == "lowest"]
    for prediction, row in zip(lowest, rows, strict=True):
        expected = float(np.linalg.norm(_lowest_elbow_by_hand(row) - row.key.elbow_m))
        assert prediction.elbow_error_m == pytest.approx(expected, rel=1e-9)
        # swivel_out(lowest) = 0, so the error is minus the file's own swivel_out_deg column.
        assert prediction.swivel_error_rad == pytest.approx(
            -row.swivel_out_rad, abs=math.radians(0.02)
        )


def test_errors_on_the_circle_are_chords(
    comparison: MeasuredComparison, rows: list[MeasuredReach]
) -> None:
    # A converged prediction holds the measured wrist with the measured segment lengths, so its
    # elbow lies on the measured elbow's circle: error = 2 r sin(|swivel error| / 2).
    checked = 0
    for p in comparison.predictions:
        if p.method not in ("optimization", "rules", "middle") or not p.converged:
            continue
        row = rows[p.row_index]
        n = row.key.wrist_m / np.linalg.norm(row.key.wrist_m)
        e = row.key.elbow_m
        r = float(np.linalg.norm(e - (e @ n) * n))
        chord = 2 * r * math.sin(abs(p.swivel_error_rad) / 2)
        assert p.elbow_error_m == pytest.approx(chord, abs=2e-3)
        checked += 1
    assert checked >= 3


def test_summaries_are_the_statistics_of_the_predictions(comparison: MeasuredComparison) -> None:
    assert comparison.methods == PREDICTORS
    assert comparison.tasks == ("reach_forward", "reach_across", "drink_grasp")
    for method in PREDICTORS:
        errors = [p.elbow_error_m for p in comparison.predictions if p.method == method]
        swivel = [p.swivel_error_rad for p in comparison.predictions if p.method == method]
        s = comparison.summary("all", method)
        assert s.count == 3
        assert s.mean_m == pytest.approx(np.mean(errors))
        assert s.median_m == pytest.approx(np.median(errors))
        assert s.swivel_bias_rad == pytest.approx(np.mean(swivel))
        assert s.swivel_mae_rad == pytest.approx(np.mean(np.abs(swivel)))
        assert comparison.summary("drink_grasp", method).count == 1
    first_row = summarise(comparison.predictions, "all", "dls", row_indices=[0])
    assert first_row is not None and first_row.count == 1
    with pytest.raises(KeyError):
        comparison.summary("all", "nope")


def test_measured_start_and_body_reproduce_the_measured_points(rows: list[MeasuredReach]) -> None:
    row = rows[0]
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


def test_degenerate_start_hand_frame_falls_back_to_rest(rows: list[MeasuredReach]) -> None:
    row = rows[0]
    broken = replace(row, start=replace(row.start, finger_base_m=row.start.wrist_m))
    start, from_rest = measured_start(broken)
    assert from_rest
    np.testing.assert_allclose(start.R_shoulder_humerus, rest_posture().R_shoulder_humerus)


def test_unknown_predictor_is_an_input_error(rows: list[MeasuredReach]) -> None:
    with pytest.raises(InputError, match="unknown predictor 'psychic'"):
        predict_elbow(rows[0], "psychic", load_body().limits)


def test_fit_weights_trains_and_scores_on_different_people() -> None:
    everything = load_adl_endpoints()
    rows = [r for r in everything if r.participant in ("ADL001", "ADL005")][::20]
    grid = ((1.5,), (2.0,), (3.0, 9.0))
    fit = fit_weights(rows, load_body().limits, {"ADL001"}, grid)
    assert fit.train_participants == ("ADL001",)
    assert fit.test_participants == ("ADL005",)
    assert fit.grid == ((1.5, 2.0, 3.0), (1.5, 2.0, 9.0))
    best = fit.grid[int(np.argmin(fit.train_mean_m))]
    assert (fit.fitted.k_sw, fit.fitted.k_wf, fit.fitted.k_wa) == best
    assert fit.fitted.k_ep == 1.0
    test_rows = sum(r.participant == "ADL005" for r in rows)
    assert fit.paper_test.count == fit.fitted_test.count == test_rows
    assert fit.at_grid_edge == ("k_wa",)
    with pytest.raises(InputError, match="both must be non-empty"):
        fit_weights(rows, load_body().limits, {"ADL001", "ADL005"}, grid)


def test_deviation_offset_makes_the_start_wrist_neutral() -> None:
    from armik.kinematics.posture import posture_from_points
    from armik.validate.measured import corrected_hand_frame, wrist_deviation_offsets
    from armik.validate.reference_data import hand_frame_from_landmarks, load_adl_endpoints

    row = load_adl_endpoints()[0]
    offsets = wrist_deviation_offsets([row])  # one row: its own start deviation
    offset = offsets[(row.participant, row.side)]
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
