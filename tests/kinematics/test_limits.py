"""Joint limits: Wang's wrist-ellipse reference numbers (derivations.md §5), the shipped tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armik.kinematics.limits import (
    LIMIT_NAMES,
    AxialRotationRange,
    RangeLimit,
    ShoulderCone,
    WristEllipse,
)
from armik.kinematics.posture import AnatomicalAngles, posture_from_anatomical, posture_from_joints

rad = math.radians


def deg_pair(pair):
    return tuple(round(math.degrees(x), 1) for x in pair)


@pytest.fixture
def wang_wrist():
    """Wang's (1998) ellipse as derivations.md §5 corrects it (the shipped one is wider)."""
    return WristEllipse(rad(62.5), rad(24.2), rad(99.7), rad(5.6), rad(-8.8))


# --- wrist ellipse, numbers typed from derivations.md §5 ---------------------------------------------


def test_wrist_neutral_is_inside_with_the_reference_value(wang_wrist):
    assert wang_wrist.value(0.0, 0.0) == pytest.approx(0.052, abs=5e-4)
    assert wang_wrist.violation(0.0, 0.0) < 0


@pytest.mark.parametrize(
    ("adduction_deg", "extension_range_deg"),
    [(0, (-60.9, 52.4)), (-20, (0.9, 23.0)), (30, (-49.0, -8.1))],
    ids=["neutral", "radial_20", "ulnar_30"],
)
def test_wrist_extension_range_at_fixed_adduction(wang_wrist, adduction_deg, extension_range_deg):
    assert deg_pair(wang_wrist.extension_range(rad(adduction_deg))) == extension_range_deg


def test_wrist_adduction_range_at_neutral_extension(wang_wrist):
    # derivations.md §5: at t_f = 0, t_a ∈ [−19.9, 28.6]
    for t_a, inside in [(-19.8, True), (-20.0, False), (28.5, True), (28.7, False)]:
        assert (wang_wrist.violation(rad(t_a), 0.0) <= 0) is inside, t_a


def test_wrist_extents(wang_wrist):
    # derivations.md §5: extents t_a ∈ [−20.5, 31.7], t_f ∈ [−70.5, 52.9]
    assert wang_wrist.extension_range(rad(-20.6)) is None
    assert wang_wrist.extension_range(rad(31.8)) is None
    assert wang_wrist.extension_range(rad(-20.4)) is not None
    assert wang_wrist.extension_range(rad(31.6)) is not None
    lowest = min(wang_wrist.extension_range(rad(a / 10))[0] for a in range(-200, 310))
    highest = max(wang_wrist.extension_range(rad(a / 10))[1] for a in range(-200, 310))
    assert math.degrees(lowest) == pytest.approx(-70.5, abs=0.1)
    assert math.degrees(highest) == pytest.approx(52.9, abs=0.1)


def test_wrist_violation_is_the_signed_distance_along_the_ray(wang_wrist):
    w = wang_wrist
    low, high = w.extension_range(w.adduction_centre_rad)
    centre = w.extension_centre_rad
    # On the vertical through the centre the ray is along t_f: distance beyond the boundary.
    assert w.violation(w.adduction_centre_rad, high + 0.1) == pytest.approx(0.1, abs=1e-12)
    assert w.violation(w.adduction_centre_rad, high - 0.1) == pytest.approx(-0.1, abs=1e-12)
    assert w.violation(w.adduction_centre_rad, low - 0.05) == pytest.approx(0.05, abs=1e-12)
    assert w.violation(w.adduction_centre_rad, centre) < 0


# --- shoulder cone and axial rotation at their table points --------------------------------------

CONE_POINTS = [(-135, 45), (-90, 60), (-45, 90), (135, 120), (180, 40)]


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


@pytest.mark.parametrize("plane", [0, 45, 90], ids=["abduction", "scapular", "flexion"])
def test_cone_reaches_straight_up_in_the_flexion_and_abduction_planes(limits, plane):
    assert math.degrees(limits.shoulder_cone.max_elevation(rad(plane))) == pytest.approx(180)
    for elevation in (90, 150, 179, 180):
        assert limits.shoulder_cone.violation(rad(plane), rad(elevation)) < 0


@pytest.mark.parametrize("plane", [-180, -135, -90, -45, 0, 90, 135, 180])
def test_overhead_cap_holds_every_plane_near_straight_up(limits, plane):
    cone = limits.shoulder_cone
    assert math.degrees(cone.overhead_cap_rad) == pytest.approx(10)
    assert cone.violation(rad(plane), rad(171)) < 0
    assert cone.violation(rad(plane), math.pi) == pytest.approx(-cone.overhead_cap_rad)


def test_cone_outside_both_parts_reports_the_nearer_one(limits):
    cone = limits.shoulder_cone
    # Straight backwards (extension plane, table 60°, cap from 170°): 100° is 40° past the table.
    assert math.degrees(cone.violation(rad(-90), rad(100))) == pytest.approx(40)
    assert math.degrees(cone.violation(rad(-90), rad(150))) == pytest.approx(20)  # 20° to the cap
    assert math.degrees(cone.clamp_elevation(rad(-90), rad(100))) == pytest.approx(60)
    assert math.degrees(cone.clamp_elevation(rad(-90), rad(150))) == pytest.approx(170)
    assert cone.clamp_elevation(rad(-90), rad(30)) == rad(30)


def test_cone_interpolates_and_wraps(limits):
    cone = limits.shoulder_cone
    assert math.degrees(cone.max_elevation(rad(112.5))) == pytest.approx(150)  # (180 + 120) / 2
    assert math.degrees(cone.max_elevation(rad(-180))) == pytest.approx(40)  # same as +180
    # Between +180 and −135 (= 225): halfway is 202.5 = −157.5, (40 + 45) / 2.
    assert math.degrees(cone.max_elevation(rad(-157.5))) == pytest.approx(42.5)
    assert math.degrees(cone.max_elevation(rad(202.5))) == pytest.approx(42.5)


def test_a_cone_without_a_cap_is_the_table_alone():
    cone = ShoulderCone((rad(-90), rad(90)), (rad(60), rad(170)))
    assert cone.cap_start_rad == math.inf
    assert cone.violation(rad(90), math.pi) == pytest.approx(rad(10))


AXIAL_POINTS = [(0, 80, 75), (90, 65, 95), (45, 72.5, 85), (135, 82.5, 110), (180, 100, 125)]


@pytest.mark.parametrize(
    ("elevation", "internal", "external"), AXIAL_POINTS, ids=["0", "90", "45", "135", "180"]
)
def test_axial_rotation_range(limits, elevation, internal, external):
    # In the overhead plane (45°) the chart never turns, so these are the table's numbers.
    plane = limits.axial_rotation.overhead_plane_rad
    low, high = limits.axial_rotation.bounds(plane, rad(elevation))
    assert math.degrees(high) == pytest.approx(internal)
    assert math.degrees(low) == pytest.approx(-external)
    v = limits.axial_rotation.violation
    assert v(plane, rad(elevation), rad(internal + 2)) == pytest.approx(rad(2))
    assert v(plane, rad(elevation), rad(-external - 3)) == pytest.approx(rad(3))
    assert v(plane, rad(elevation), 0.0) < 0


def test_axial_rotation_below_90_is_the_hanging_chart_in_every_plane(limits):
    for plane in (-135, -90, 0, 90, 180):
        assert deg_pair(limits.axial_rotation.bounds(rad(plane), rad(45))) == (-85.0, 72.5)


def test_axial_chart_turns_with_twice_the_plane_overhead(limits):
    axial = limits.axial_rotation
    # At 130° elevation the chart is half turned: 2 · 0.5 · (φ − 45°).
    assert math.degrees(axial.chart_offset(rad(90), rad(130))) == pytest.approx(45)
    assert math.degrees(axial.chart_offset(rad(0), rad(130))) == pytest.approx(-45)
    # From 170° on it is the overhead chart: the arm raised with no twist in the flexion plane
    # (τ = 0) reads −90° there, in the abduction plane +90°: both inside.
    assert math.degrees(axial.chart_offset(rad(90), rad(175))) == pytest.approx(90)
    assert axial.violation(rad(90), rad(175), 0.0) < 0
    assert axial.violation(rad(0), rad(175), 0.0) < 0


def test_axial_violation_is_measured_on_the_circle():
    axial = AxialRotationRange((0.0, math.pi), (rad(100), rad(100)), (rad(125), rad(125)))
    # Range [−125°, 100°]: 170° is 70° past +100 one way but 65° short of −125 the other way.
    assert math.degrees(axial.violation(0.0, 1.0, rad(170))) == pytest.approx(65)
    assert math.degrees(axial.clamp(0.0, 1.0, rad(170))) == pytest.approx(-125)
    assert axial.clamp(0.0, 1.0, rad(20)) == rad(20)


def test_axial_table_is_validated():
    from armik.errors import ConfigError

    with pytest.raises(ConfigError, match="internal \\+ external"):
        AxialRotationRange((0.0, 1.0), (rad(200), rad(80)), (rad(170), rad(75)))
    with pytest.raises(ConfigError, match="overhead blend"):
        AxialRotationRange((0.0, 1.0), (1.0, 1.0), (1.0, 1.0), overhead_from_rad=2.0)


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
    # wrist_flexion = −t_f: the shipped ellipse reaches 80° of flexion and 70° of extension at
    # neutral deviation (AAOS), so 75° of flexion is inside and 75° of extension outside.
    assert limits.check(posture_from_joints({"wrist_flexion": rad(75)}))["wrist_ellipse"].inside
    assert not limits.check(posture_from_joints({"wrist_flexion": rad(-75)}))[
        "wrist_ellipse"
    ].inside


def test_the_loop_s_packed_tables_hold_each_limit_s_own_numbers(limits, rng):
    # The loop reads the limits as numbers taken out of the objects (and packed into one array
    # for numba): a field put in the wrong slot would show here, limit by limit.
    from armik.kinematics._fast.limits import packed_tables, unpack_tables, violations_from_tables

    unpacked = unpack_tables(packed_tables(limits))
    angles = rng.uniform(-4.0, 4.0, (2000, 7))
    angles[:500, 1] = rng.uniform(2.6, math.pi, 500)  # overhead, where the charts turn
    for plane, elevation, axial, elbow, pronation, extension, adduction in angles:
        own = (
            limits.shoulder_cone.violation(plane, elevation),
            limits.axial_rotation.violation(plane, elevation, axial),
            limits.elbow_flexion.violation(elbow),
            limits.forearm_pronation.violation(pronation),
            limits.wrist.violation(adduction, extension),
        )
        row = (plane, elevation, axial, elbow, pronation, extension, adduction)
        assert limits.violations_of(*row) == pytest.approx(own, abs=1e-12)
        assert violations_from_tables(unpacked, *row) == pytest.approx(own, abs=1e-12)


# --- the shipped limits hold people: straight overhead in, the impossible out ---------------------


def hand_frame(u, v):
    u, v = np.asarray(u, float), np.asarray(v, float)
    return np.column_stack([u, v, np.cross(u, v)])


OVERHEAD_HANDS = {
    "thumb_forward": (0, 1, 0),
    "thumb_medial": (-1, 0, 0),
    "thumb_back": (0, -1, 0),
    "thumb_lateral": (1, 0, 0),
}


@pytest.mark.parametrize("thumb", list(OVERHEAD_HANDS.values()), ids=list(OVERHEAD_HANDS))
@pytest.mark.parametrize("reach", [0.99, 0.999], ids=["elbow_24deg", "elbow_5deg"])
def test_straight_overhead_is_reachable_with_the_hand_turned_any_way(body, limits, thumb, reach):
    """The wrist straight above the shoulder, fingers up: an in-limit answer for every roll."""
    from armik.kinematics._fast.chain import chain_hand_from_design
    from armik.kinematics.solver import HandTarget, solve
    from armik.kinematics.swivel import feasible_arcs, swivel_circle

    wrist = np.array([0.0, 0.0, reach * (body.upper_arm_m + body.forearm_m)])
    H = hand_frame((0, 0, 1), thumb)
    circle = swivel_circle(wrist, body.upper_arm_m, body.forearm_m)
    arcs = feasible_arcs(circle, np.asarray(chain_hand_from_design(H)).reshape(3, 3), limits)
    assert sum(arc.width_rad for arc in arcs) > rad(20)
    result = solve(HandTarget(wrist, H), body=body, limits=limits)
    assert result.converged and result.limits.ok
    assert result.position_error_m < 1e-3


@pytest.mark.parametrize("method", ["optimization", "rules"])
def test_the_arm_straight_up_at_full_reach_is_answered_inside_the_limits(body, limits, method):
    # A review: the wrist at full reach straight overhead, thumb forward, got a "swivel"
    # fallback at an arc end that read forearm pronation as crossed by 0.0°: limits_ok false,
    # converged false, on an answer promised inside (the circle has no radius there).
    from armik.kinematics.solver import HandTarget, solve

    wrist = np.array([0.0, 0.0, body.upper_arm_m + body.forearm_m])
    target = HandTarget(wrist, np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0.0]]))
    result = solve(target, body=body, limits=limits, method=method)
    assert result.limits.ok and limits.check(result.posture).ok
    assert result.converged and result.position_error_m < 1e-3
    assert result.orientation_error_rad < rad(0.5)


@pytest.mark.parametrize("plane", [0, 90, 180, -90, -180], ids=lambda p: f"plane_{p}")
@pytest.mark.parametrize("forearm", ["forward", "medial", "back"])
def test_the_arm_exactly_straight_up_is_inside_whatever_plane_reads(limits, plane, forearm):
    """At the pole φ is arbitrary (signed zeros): the same humerus must read the same verdict."""
    # The overhead chart's zero is the arm raised in the 45° plane, forearm (elbow bent) medial;
    # τ = τ_b + 2 (φ − 45°) is what the hanging-chart reading shows for that humerus.
    twist_b = {"forward": 90, "medial": 0, "back": -90}[forearm]
    tau = rad(twist_b + 2 * (plane - 45))
    angles = AnatomicalAngles(rad(plane), math.pi, tau, rad(90), 0.0, 0.0, 0.0)
    report = limits.check(posture_from_anatomical(angles))
    assert report.ok, report.describe()


def test_axial_verdict_is_continuous_through_straight_up(limits):
    """A fixed humerus near vertical reads the same axial violation from every side."""
    from armik.kinematics.frames import rotation_about
    from armik.kinematics.posture import shoulder_angles, swing_rotation

    top = swing_rotation(0.0, math.pi)
    values = []
    for heading in np.radians(np.arange(0, 360, 30)):
        tilt = rotation_about(np.array([math.cos(heading), math.sin(heading), 0.0]), rad(0.2))
        plane, elevation, axial = shoulder_angles(tilt @ top)
        values.append(limits.axial_rotation.violation(plane, elevation, axial))
    assert max(values) - min(values) < rad(0.5)


IMPOSSIBLE = {
    "elbow_hyperextended_30": ({"elbow_flexion_rad": rad(-30)}, "elbow_flexion"),
    "wrist_extension_100": ({"wrist_extension_rad": rad(100)}, "wrist_ellipse"),
    "wrist_flexion_100": ({"wrist_extension_rad": rad(-100)}, "wrist_ellipse"),
    "radial_deviation_60": ({"wrist_adduction_rad": rad(-60)}, "wrist_ellipse"),
    "ulnar_deviation_60": ({"wrist_adduction_rad": rad(60)}, "wrist_ellipse"),
    "elevation_120_straight_back": (
        {"plane_of_elevation_rad": rad(-90), "elevation_rad": rad(120)},
        "shoulder_cone",
    ),
    "arm_horizontal_straight_across": (
        {"plane_of_elevation_rad": rad(180), "elevation_rad": rad(90)},
        "shoulder_cone",
    ),
    "pronation_120": ({"pronation_rad": rad(120)}, "forearm_pronation"),
    "external_rotation_150_at_side": ({"axial_rotation_rad": rad(-150)}, "shoulder_axial_rotation"),
}


@pytest.mark.parametrize(("change", "limit"), list(IMPOSSIBLE.values()), ids=list(IMPOSSIBLE))
def test_what_no_person_can_do_is_outside(limits, change, limit):
    """One impossible angle on an ordinary posture (arm forward, elbow bent): its limit says no."""
    ordinary = {
        "plane_of_elevation_rad": rad(70),
        "elevation_rad": rad(40),
        "axial_rotation_rad": rad(10),
        "elbow_flexion_rad": rad(60),
        "pronation_rad": rad(10),
        "wrist_extension_rad": rad(10),
        "wrist_adduction_rad": 0.0,
    }
    assert limits.check(AnatomicalAngles(**ordinary)).ok
    report = limits.check(AnatomicalAngles(**{**ordinary, **change}))
    # (Raised behind the back, the same humeral twist may also break the axial range.)
    assert limit in [check.name for check in report.violated]


def test_a_body_file_without_the_overhead_keys_keeps_the_plain_tables():
    import tomllib

    from armik.config import body_config_from_dict, shipped_config_path
    from armik.errors import ConfigError

    data = tomllib.loads(shipped_config_path("body.toml").read_text(encoding="utf-8"))
    del data["limits"]["shoulder_cone"]["overhead_cap_deg"]
    for key in ("overhead_plane_deg", "overhead_blend_deg"):
        del data["limits"]["axial_rotation"][key]
    limits = body_config_from_dict(data).limits
    assert limits.shoulder_cone.cap_start_rad == math.inf
    assert limits.axial_rotation.chart_offset(rad(90), rad(175)) == 0.0
    data["limits"]["axial_rotation"]["overhead_blend_deg"] = [90]
    with pytest.raises(ConfigError, match="overhead_blend_deg"):
        body_config_from_dict(data)


@pytest.mark.parametrize(
    ("table", "typo"),
    [
        ((), "limit"),
        (("body",), "stature"),
        (("limits", "shoulder_cone"), "overhead_cap"),
        (("limits", "axial_rotation"), "overhead_blend"),
        (("limits", "wrist_ellipse"), "a"),
    ],
)
def test_a_body_file_with_a_misspelt_key_is_refused_naming_it(table, typo):
    # Before, "stature = 1.75" kept the default lengths and "overhead_cap = 10" a cap of 0°.
    import tomllib

    from armik.config import body_config_from_dict, shipped_config_path
    from armik.errors import ConfigError

    data = tomllib.loads(shipped_config_path("body.toml").read_text(encoding="utf-8"))
    where = data
    for name in table:
        where = where[name]
    where[typo] = 1.75
    with pytest.raises(ConfigError, match=f"unknown key '{typo}' \\(valid keys: "):
        body_config_from_dict(data, "my_body.toml")


@pytest.mark.parametrize("content", [b"\xff\xfe[body]\n", None], ids=["not UTF-8", "a folder"])
def test_an_unreadable_body_file_is_a_config_error_naming_it(tmp_path, content):
    from armik.config import load_body
    from armik.errors import ConfigError

    path = tmp_path / "body.toml"
    if content is None:
        path.mkdir()
    else:
        path.write_bytes(content)
    with pytest.raises(ConfigError, match=str(path)):
        load_body(path)


@pytest.mark.parametrize(
    ("table", "key", "value", "says"),
    [
        ("elbow_flexion", "max_deg", 1420.0, "'max_deg' = 1420° outside -30..180°"),
        ("elbow_flexion", "min_deg", -50.0, "'min_deg' = -50° outside"),
        ("elbow_flexion", "min_deg", 150.0, "min_deg 150° > max_deg 142°"),
        ("forearm_pronation", "max_deg", 400.0, "outside -180..180°"),
        ("wrist_ellipse", "a_deg", 0.0, "'a_deg' = 0° outside"),
        ("shoulder_cone", "max_elevation_deg", [45, 60, 90, 180, 180, 180, 120, -40], "-40°"),
        ("axial_rotation", "internal_deg", [80, 65, 300], "300°"),
    ],
)
def test_a_body_limit_no_joint_can_mean_is_refused_in_degrees(table, key, value, says):
    # Before, an elbow max of 1420° solved to 160.7° of flexion with limits_ok true.
    import tomllib

    from armik.config import body_config_from_dict, shipped_config_path
    from armik.errors import ConfigError

    data = tomllib.loads(shipped_config_path("body.toml").read_text(encoding="utf-8"))
    data["limits"][table][key] = value
    with pytest.raises(ConfigError, match=f"my_body.toml \\[limits\\] \\[{table}\\]") as info:
        body_config_from_dict(data, "my_body.toml")
    assert says in str(info.value)


def test_an_arm_link_shorter_than_a_centimetre_is_refused():
    from armik.errors import ConfigError
    from armik.kinematics.body import ArmBody

    with pytest.raises(ConfigError, match="forearm_m = 1e-09: .*at least 1 cm"):
        ArmBody(0.3, 1e-9, 0.08)
    assert ArmBody(0.3, 0.01, 0.08).forearm_m == 0.01
