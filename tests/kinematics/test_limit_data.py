"""The shipped limits hold the measured people; fraction_inside and the wrist fit behind them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armik.kinematics.limit_data import (
    EVERY_LIMIT,
    fraction_inside,
    fraction_table,
    smallest_wrist_ellipse,
)
from armik.kinematics.limits import LIMIT_NAMES
from armik.kinematics.posture import AnatomicalAngles, anatomical_from_posture

rad = math.radians


def angles(**change):
    values = dict.fromkeys(AnatomicalAngles.__dataclass_fields__, 0.0)
    values["elbow_flexion_rad"] = rad(60)
    return AnatomicalAngles(**{**values, **change})


def test_fraction_inside_counts_each_limit_and_all_of_them(limits):
    postures = [
        angles(),
        angles(elbow_flexion_rad=rad(160)),
        angles(elbow_flexion_rad=rad(160), pronation_rad=rad(100)),
        angles(pronation_rad=rad(100)),
    ]
    fractions = fraction_inside(postures, limits)
    assert list(fractions) == [*LIMIT_NAMES, EVERY_LIMIT]
    assert fractions["elbow_flexion"] == 0.5
    assert fractions["forearm_pronation"] == 0.5
    assert fractions["wrist_ellipse"] == 1.0
    assert fractions[EVERY_LIMIT] == 0.25
    assert all(math.isnan(v) for v in fraction_inside([], limits).values())


def test_fraction_table_prints_counts_per_group(limits):
    table = fraction_table({"a": [angles()], "b": [angles(), angles(pronation_rad=3.0)]}, limits)
    assert "| `forearm_pronation` | 1/1 (100.0 %) | 1/2 (50.0 %) |" in table
    assert table.splitlines()[-1].startswith(f"| `{EVERY_LIMIT}` |")


def test_the_data_gives_every_start_and_final_posture(measured):
    postures = measured.measured_postures()
    assert len(postures) == 480  # 240 rows, none whose start hand frame fails
    assert sum(m.excluded is not None for m in postures) == 5


@pytest.mark.parametrize("group", ["start", "final", "start + final"])
def test_shipped_limits_hold_99_percent_of_the_measured_postures(limits, measured, group):
    """After the hand-landmark calibration, excluded rows aside (docs/joint_limits.md)."""
    kept = measured.posture_groups(include_excluded=False)[group]
    fractions = fraction_inside(kept, limits)
    assert fractions[EVERY_LIMIT] >= 0.99, fraction_table({group: kept}, limits)
    # Every row counted: 475 of 480 postures (98.96 %) when the excluded ones are counted too.
    everything = measured.posture_groups()["start + final"]
    assert fraction_inside(everything, limits)[EVERY_LIMIT] == pytest.approx(475 / 480)


def test_excluded_postures_are_what_no_wrist_can_take(limits, measured):
    """Listed, and still outside: a limit widened to take them would be beyond physiology."""
    excluded = [m for m in measured.measured_postures() if m.excluded is not None]
    keys = {(m.participant, m.side, m.task, m.instant) for m in excluded}
    assert keys == set(measured.EXCLUDED)
    assert len(excluded) == 5
    for m in excluded:
        assert [check.name for check in limits.check(m.posture).violated] == ["wrist_ellipse"]
        assert math.degrees(anatomical_from_posture(m.posture).wrist_adduction_rad) < -40


def test_the_excluded_rows_are_the_ones_whose_hand_landmarks_are_not_a_rigid_hand(measured):
    # Evidence from the raw landmarks, not the limits: FB rides the hand, so a hand turning about
    # a point on the forearm axis keeps it at one distance from that point. With the centre
    # fitted on all 480 frames (24 mm distal of W), the five excluded cup grasps are 16-24 mm
    # off where every other frame is within 13 mm; for any centre 20-35 mm distal they are still
    # the five farthest. (At 15 mm and nearer they are not: the check has its own fitted number.)
    centre, found = measured.hand_centre_residuals()
    assert 20 <= centre <= 30
    found.sort(key=lambda item: -abs(item[1]))
    assert min(abs(r) for _, r in found[:5]) > 15.0
    assert max(abs(r) for _, r in found[5:]) < 13.5
    for c in (centre, 20.0, 35.0):
        _, found = measured.hand_centre_residuals(c)
        found.sort(key=lambda item: -abs(item[1]))
        worst = {key[:4] for key, _ in found[:5]}
        assert worst == set(measured.EXCLUDED) and len({key for key, _ in found[:5]}) == 5


def test_shipped_wrist_ellipse_is_the_documented_fit_rounded_outward(limits, measured):
    """``measured_postures.py --fit-wrist`` makes config/body.toml's ellipse, axes rounded up."""
    points = measured.wrist_fit_points_rad()
    fit = smallest_wrist_ellipse(points)
    w = limits.wrist
    assert math.degrees(w.a_rad - fit.a_rad) == pytest.approx(0.25, abs=0.25)
    assert math.degrees(w.b_rad - fit.b_rad) == pytest.approx(0.25, abs=0.25)
    assert math.degrees(w.alpha_rad) == pytest.approx(math.degrees(fit.alpha_rad), abs=0.05)
    assert math.degrees(w.adduction_centre_rad) == pytest.approx(
        math.degrees(fit.adduction_centre_rad), abs=0.05
    )
    assert math.degrees(w.extension_centre_rad) == pytest.approx(
        math.degrees(fit.extension_centre_rad), abs=0.05
    )
    assert max(w.violation(a, f) for a, f in points) < 0


def test_shipped_wrist_ellipse_contains_wangs():
    from armik.config import default_limits

    w = default_limits().wrist
    a, b, alpha = rad(62.5), rad(24.2), rad(99.7)
    t = np.linspace(0, 2 * math.pi, 720, endpoint=False)
    c, s = math.cos(alpha), math.sin(alpha)
    t_a = rad(5.6) + a * np.cos(t) * c - b * np.sin(t) * s
    t_f = rad(-8.8) + a * np.cos(t) * s + b * np.sin(t) * c
    assert max(w.violation(x, y) for x, y in zip(t_a, t_f, strict=True)) < 0


def test_smallest_wrist_ellipse_recovers_an_ellipse_from_its_boundary():
    a, b, alpha, centre = 0.9, 0.4, rad(100), (0.05, -0.1)
    t = np.linspace(0, 2 * math.pi, 40, endpoint=False)
    c, s = math.cos(alpha), math.sin(alpha)
    points = np.column_stack(
        [
            centre[0] + a * np.cos(t) * c - b * np.sin(t) * s,
            centre[1] + a * np.cos(t) * s + b * np.sin(t) * c,
        ]
    )
    fit = smallest_wrist_ellipse(points)
    assert (fit.a_rad, fit.b_rad) == pytest.approx((a, b), abs=1e-4)
    assert fit.alpha_rad == pytest.approx(alpha, abs=1e-3)
    assert (fit.adduction_centre_rad, fit.extension_centre_rad) == pytest.approx(centre, abs=1e-4)
    with pytest.raises(ValueError):
        smallest_wrist_ellipse(points[:3])


def test_the_fit_recipe_on_everyone_gives_the_shipped_ellipse_exactly(limits, measured):
    """``wrist_fit.fitted_wrist_ellipse``, the recipe the validation reruns per held-out person."""
    from armik.validate.wrist_fit import fitted_wrist_ellipse

    fit = fitted_wrist_ellipse(measured.measured_postures())
    shipped = limits.wrist
    for got, want in zip(
        (fit.a_rad, fit.b_rad, fit.alpha_rad, fit.adduction_centre_rad, fit.extension_centre_rad),
        (81.5, 32.5, 100.3, -2.3, -3.2),  # config/body.toml [limits.wrist_ellipse], degrees
        strict=True,
    ):
        assert math.degrees(got) == pytest.approx(want, abs=1e-9)
    assert fit == shipped
