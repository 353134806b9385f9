"""Joint limits: wrist-ellipse reference numbers (gaps.md §3.1), cone and axial table points."""

from __future__ import annotations

import math

import pytest

from armik.kinematics.limits import LIMIT_NAMES, RangeLimit
from armik.kinematics.posture import AnatomicalAngles, posture_from_anatomical, posture_from_joints

rad = math.radians


def deg_pair(pair):
    return tuple(round(math.degrees(x), 1) for x in pair)


# --- wrist ellipse, numbers typed from gaps.md §3.1 ---------------------------------------------


def test_wrist_neutral_is_inside_with_the_reference_value(limits):
    assert limits.wrist.value(0.0, 0.0) == pytest.approx(0.052, abs=5e-4)
    assert limits.wrist.violation(0.0, 0.0) < 0


@pytest.mark.parametrize(
    ("adduction_deg", "extension_range_deg"),
    [(0, (-60.9, 52.4)), (-20, (0.9, 23.0)), (30, (-49.0, -8.1))],
    ids=["neutral", "radial_20", "ulnar_30"],
)
def test_wrist_extension_range_at_fixed_adduction(limits, adduction_deg, extension_range_deg):
    assert deg_pair(limits.wrist.extension_range(rad(adduction_deg))) == extension_range_deg


def test_wrist_adduction_range_at_neutral_extension(limits):
    # gaps.md: at t_f = 0, t_a ∈ [−19.9, 28.6]
    for t_a, inside in [(-19.8, True), (-20.0, False), (28.5, True), (28.7, False)]:
        assert (limits.wrist.violation(rad(t_a), 0.0) <= 0) is inside, t_a


def test_wrist_extents(limits):
    # gaps.md: extents t_a ∈ [−20.5, 31.7], t_f ∈ [−70.5, 52.9]
    assert limits.wrist.extension_range(rad(-20.6)) is None
    assert limits.wrist.extension_range(rad(31.8)) is None
    assert limits.wrist.extension_range(rad(-20.4)) is not None
    assert limits.wrist.extension_range(rad(31.6)) is not None
    lowest = min(limits.wrist.extension_range(rad(a / 10))[0] for a in range(-200, 310))
    highest = max(limits.wrist.extension_range(rad(a / 10))[1] for a in range(-200, 310))
    assert math.degrees(lowest) == pytest.approx(-70.5, abs=0.1)
    assert math.degrees(highest) == pytest.approx(52.9, abs=0.1)


def test_wrist_violation_is_the_signed_distance_along_the_ray(limits):
    w = limits.wrist
    low, high = w.extension_range(w.adduction_centre_rad)
    centre = w.extension_centre_rad
    # On the vertical through the centre the ray is along t_f: distance beyond the boundary.
    assert w.violation(w.adduction_centre_rad, high + 0.1) == pytest.approx(0.1, abs=1e-12)
    assert w.violation(w.adduction_centre_rad, high - 0.1) == pytest.approx(-0.1, abs=1e-12)
    assert w.violation(w.adduction_centre_rad, low - 0.05) == pytest.approx(0.05, abs=1e-12)
    assert w.violation(w.adduction_centre_rad, centre) < 0


# --- shoulder cone and axial rotation at their table points --------------------------------------

CONE_POINTS = [
    (-135, 45),
    (-90, 60),
    (-45, 90),
    (0, 170),
    (45, 170),
    (90, 170),
    (135, 120),
    (180, 40),
]


@pytest.mark.parametrize(
    ("plane", "max_elevation"), CONE_POINTS, ids=[str(p) for p, _ in CONE_POINTS]
)
def test_cone_at_table_points(limits, plane, max_elevation):
    assert math.degrees(limits.shoulder_cone.max_elevation(rad(plane))) == pytest.approx(
        max_elevation
    )
    assert limits.shoulder_cone.violation(rad(plane), rad(max_elevation - 1)) == pytest.approx(
        rad(-1)
    )
    assert limits.shoulder_cone.violation(rad(plane), rad(max_elevation + 1)) == pytest.approx(
        rad(1)
    )


def test_cone_interpolates_and_wraps(limits):
    cone = limits.shoulder_cone
    assert math.degrees(cone.max_elevation(rad(112.5))) == pytest.approx(145)  # (170 + 120) / 2
    assert math.degrees(cone.max_elevation(rad(-180))) == pytest.approx(40)  # same as +180
    # Between +180 and −135 (= 225): halfway is 202.5 = −157.5, (40 + 45) / 2.
    assert math.degrees(cone.max_elevation(rad(-157.5))) == pytest.approx(42.5)
    assert math.degrees(cone.max_elevation(rad(202.5))) == pytest.approx(42.5)


AXIAL_POINTS = [(0, 80, 75), (90, 65, 95), (170, 20, 60), (45, 72.5, 85)]


@pytest.mark.parametrize(
    ("elevation", "internal", "external"), AXIAL_POINTS, ids=["0", "90", "170", "45"]
)
def test_axial_rotation_range(limits, elevation, internal, external):
    low, high = limits.axial_rotation.bounds(0.0, rad(elevation))
    assert math.degrees(high) == pytest.approx(internal)
    assert math.degrees(low) == pytest.approx(-external)
    v = limits.axial_rotation.violation
    assert v(0.0, rad(elevation), rad(internal + 2)) == pytest.approx(rad(2))
    assert v(0.0, rad(elevation), rad(-external - 3)) == pytest.approx(rad(3))
    assert v(0.0, rad(elevation), 0.0) < 0


def test_range_limits_of_elbow_and_forearm(limits):
    assert math.degrees(limits.elbow_flexion.low_rad) == pytest.approx(0)
    assert math.degrees(limits.elbow_flexion.high_rad) == pytest.approx(142)
    assert math.degrees(limits.forearm_pronation.low_rad) == pytest.approx(-90)
    assert math.degrees(limits.forearm_pronation.high_rad) == pytest.approx(80)
    r = RangeLimit(rad(0), rad(142))
    assert r.violation(rad(150)) == pytest.approx(rad(8))
    assert r.violation(rad(-5)) == pytest.approx(rad(5))
    assert r.clamp(rad(150)) == pytest.approx(rad(142))


# --- posture-level report ------------------------------------------------------------------------


def test_rest_posture_is_inside_every_limit(limits):
    report = limits.check(posture_from_joints({}))
    assert report.ok
    assert [c.name for c in report.checks] == list(LIMIT_NAMES)
    assert report.describe() == "ok"


def test_report_names_each_violated_limit_and_by_how_much(limits):
    angles = AnatomicalAngles(
        plane_of_elevation_rad=rad(-90),  # extension plane: cone 60°
        elevation_rad=rad(70),  # 10° beyond
        axial_rotation_rad=rad(0),
        elbow_flexion_rad=rad(150),  # 8° beyond
        pronation_rad=rad(85),  # 5° beyond
        wrist_extension_rad=rad(0),
        wrist_adduction_rad=rad(0),
    )
    report = limits.check(posture_from_anatomical(angles))
    assert not report.ok
    assert {c.name for c in report.violated} == {
        "shoulder_cone",
        "elbow_flexion",
        "forearm_pronation",
    }
    assert math.degrees(report["shoulder_cone"].violation_rad) == pytest.approx(10)
    assert math.degrees(report["elbow_flexion"].violation_rad) == pytest.approx(8)
    assert math.degrees(report["forearm_pronation"].violation_rad) == pytest.approx(5)
    assert math.degrees(report.total_violation_rad) == pytest.approx(23)
    assert "elbow_flexion +8.0°" in report.describe()


def test_wrist_limit_seen_through_the_joint_signs(limits):
    # wrist_flexion = −t_f: 65° flexion is t_f = −65 (inside, flexion reaches 70.5 only near
    # t_a ≈ 0-10); 65° extension is far outside (extension ends at 52.9).
    assert limits.check(posture_from_joints({"wrist_flexion": rad(55)}))["wrist_ellipse"].inside
    assert not limits.check(posture_from_joints({"wrist_flexion": rad(-65)}))[
        "wrist_ellipse"
    ].inside
