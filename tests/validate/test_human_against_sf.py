"""``--method human`` on postures it was never fitted on: Soechting & Flanders' (1989) pointing.

SF's regressions give a whole arm for a fingertip target. Built here as a hand pose (the hand
along the SF forearm, the thumb as far up as it turns), solved from rest with the human prior,
the answer's swivel must come back near SF's (≤ 15° mean absolute error) and rise with the
target's elevation (0.1–1.0 degree of swivel per degree).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import armik
from armik.kinematics.swivel_prior import swivel_out_of
from armik.validate.soechting_flanders import (
    dark_regressions,
    forearm_direction,
    target_coordinates,
    upper_arm_direction,
)

UPPER, FORE = 0.30, 0.27  # the shipped body's segments


def sf_pointing_poses():
    """(wrist, hand frame, SF swivel_out) for fingertip targets in front of the shoulder."""
    out = []
    for reach in (0.45, 0.55, 0.65):
        for elevation in np.radians([-40, -20, 0, 20, 40]):
            for azimuth in np.radians([-20, 0, 20, 40]):
                c = math.cos(elevation)
                fingertip = reach * np.array(
                    [c * math.sin(azimuth), c * math.cos(azimuth), math.sin(elevation)]
                )
                angles = dark_regressions(target_coordinates(fingertip))
                elbow = UPPER * upper_arm_direction(angles)
                u = forearm_direction(angles)
                wrist = elbow + FORE * u
                v = np.array([0.0, 0.0, 1.0]) - u[2] * u  # the thumb as far up as it goes
                v /= np.linalg.norm(v)
                out.append(
                    (wrist, np.column_stack([u, v, np.cross(u, v)]), swivel_out_of(elbow, wrist))
                )
    return out


def test_human_gets_sf_swivels_back_and_rises_with_elevation():
    errors, elevations, swivels = [], [], []
    for wrist, hand, sf_out in sf_pointing_poses():
        result = armik.solve(wrist, hand, method="human")
        assert result.converged and result.limits.ok
        got = swivel_out_of(result.points.elbow, result.points.wrist)
        errors.append(abs(math.degrees(got - sf_out)))
        elevations.append(math.degrees(math.asin(wrist[2] / np.linalg.norm(wrist))))
        swivels.append(math.degrees(got))
    assert float(np.mean(errors)) <= 15.0, np.round(errors, 1)
    slope = float(np.polyfit(elevations, swivels, 1)[0])
    assert 0.1 <= slope <= 1.0, slope


def test_the_reports_round_trip_is_this_one():
    # armik validate's section 5.3 (`sf_round_trip`) scores the same postures the same way.
    from armik.config import load_body, load_swivel_prior
    from armik.validate.sf_round_trip import (
        constant_round_trip,
        reference_round_trip,
        round_trip,
    )
    from armik.validate.sf_round_trip import sf_pointing_poses as reports_poses

    config = load_body()
    poses = reports_poses(config.body)
    mine = sf_pointing_poses()
    assert len(poses) == len(mine) == 60
    for pose, (wrist, hand, sf_out) in zip(poses, mine, strict=True):
        assert np.allclose(pose.target.position_m, wrist) and np.allclose(
            pose.target.R_shoulder_hand, hand
        )
        assert pose.swivel_out_rad == sf_out
    human = round_trip("human", poses, config.body, config.limits, load_swivel_prior())
    errors, elevations, swivels = [], [], []
    for wrist, hand, sf_out in mine:
        result = armik.solve(wrist, hand, method="human")
        got = swivel_out_of(result.points.elbow, result.points.wrist)
        errors.append(abs(got - sf_out))
        elevations.append(math.degrees(math.asin(wrist[2] / np.linalg.norm(wrist))))
        swivels.append(math.degrees(got))
    assert human.mean_abs_error_rad == pytest.approx(float(np.mean(errors)), abs=1e-9)
    assert human.slope == pytest.approx(float(np.polyfit(elevations, swivels, 1)[0]), abs=1e-9)
    assert human.reached == 60
    assert constant_round_trip(poses, 0.3).slope == pytest.approx(0.0, abs=1e-9)
    assert reference_round_trip(poses).mean_abs_error_rad == 0.0
