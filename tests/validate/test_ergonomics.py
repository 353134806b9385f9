"""Ergonomic scores at every band edge; expected values typed from docs/ergonomics.md.

Each method's thresholds are in the section of its name ('RULA', 'REBA', 'ISO 11226',
'EN 1005-4'), the readings armik chose in 'Angles armik reads from a posture'.
"""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from armik.errors import InputError
from armik.validate.ergonomics import (
    ArmPostureAngles,
    Iso11226Zone,
    PostureContext,
    reba_table_b,
    rula_table_a,
    score_arm_posture,
    upper_arm_abduction_rad,
    upper_arm_flexion_rad,
)

d = math.radians
FLEXION_PLANE = d(90.0)
EXTENSION_PLANE = d(-90.0)
ABDUCTION_PLANE = 0.0
# Neutral everything else: elbow in its best band, wrist straight, forearm mid-position.
GOOD_ELBOW = d(80.0)


def posture(**angles_deg: float) -> ArmPostureAngles:
    """Build a posture from degrees (test edge only); unspecified angles are neutral."""
    values = {"elbow_flexion": 80.0, "plane_of_elevation": 90.0} | angles_deg
    return ArmPostureAngles(**{f"{k}_rad": d(v) for k, v in values.items()})  # type: ignore[arg-type]


def with_points(wrist_x_m: float, midline_x_m: float | None = -0.18) -> ArmPostureAngles:
    return ArmPostureAngles(
        elbow_flexion_rad=GOOD_ELBOW,
        wrist_m=(wrist_x_m, 0.3, -0.2),
        shoulder_m=(0.0, 0.0, 0.0),
        midline_x_m=midline_x_m,
    )


# ---------------------------------------------------------------- upper arm (RULA and REBA bases)
# (elevation deg, plane deg, expected RULA upper arm, expected REBA upper arm), no adjustments.
UPPER_ARM_CASES = {
    "flex 0": (0.0, 90.0, 1, 1),
    "flex 19.9": (19.9, 90.0, 1, 1),
    "flex 20 (edge)": (20.0, 90.0, 1, 1),
    "flex 20.1": (20.1, 90.0, 2, 2),
    "flex 44.9": (44.9, 90.0, 2, 2),
    "flex 45 (edge)": (45.0, 90.0, 2, 2),
    "flex 45.1": (45.1, 90.0, 3, 3),
    "flex 89.9": (89.9, 90.0, 3, 3),
    "flex 90 (edge)": (90.0, 90.0, 3, 3),
    "flex 90.1": (90.1, 90.0, 4, 4),
    "flex 170": (170.0, 90.0, 4, 4),
    "ext 19.9": (19.9, -90.0, 1, 1),
    "ext 20 (edge)": (20.0, -90.0, 1, 1),
    "ext 20.1": (20.1, -90.0, 2, 2),
    "ext 60": (60.0, -90.0, 2, 2),
    # abduction plane: elevation scored as flexion, +1 once abducted > 45°
    "abd 44.9": (44.9, 0.0, 2, 2),
    "abd 45 (edge)": (45.0, 0.0, 2, 2),
    "abd 45.1": (45.1, 0.0, 4, 4),
    "abd 90": (90.0, 0.0, 4, 4),
    "abd 120 (overhead)": (120.0, 0.0, 5, 5),
    # abduction = asin(sin 90° cos φ) = 90° − φ at 90° elevation
    "horiz phi 45 -> abd 45 (edge)": (90.0, 45.0, 3, 3),
    "horiz phi 44 -> abd 46": (90.0, 44.0, 4, 4),
    "across body phi 135": (90.0, 135.0, 3, 3),
}


@pytest.mark.parametrize(
    ("elevation", "plane", "rula", "reba"), UPPER_ARM_CASES.values(), ids=UPPER_ARM_CASES.keys()
)
def test_upper_arm_bands(elevation: float, plane: float, rula: int, reba: int) -> None:
    scores = score_arm_posture(posture(elevation=elevation, plane_of_elevation=plane))
    assert (scores.rula_upper_arm, scores.reba_upper_arm) == (rula, reba)


# A review: the arm was "extended" (score 2) whenever sin φ < 0, however far it was raised, so a
# sideways or overhead arm a hair behind the frontal plane scored extension, and the score
# depended on the sign of rounding noise. Extension is now the humerus below the shoulder and more
# than 20° behind the frontal plane, asin(−e_h · Y) = asin(−sin θ sin φ) > 20°.
# (elevation deg, plane deg, RULA upper arm, REBA upper arm), no adjustments, hand-computed.
FRONTAL_PLANE_CASES = {
    # 150° > 90° flexion: 4; abduction 0 (sagittal plane)
    "overhead flexion 150": (150.0, 90.0, 4, 4),
    # 90° is the 45–90 band's top edge: 3; abduction asin(sin 90°) = 90° > 45°: +1
    "sideways 90, plane 0": (90.0, 0.0, 4, 4),
    "sideways 90, plane -1e-7": (90.0, -1e-7, 4, 4),
    # the reviewer's overhead reach: behind by asin(sin 132° sin 23.6°) = 17.3°, above the
    # shoulder anyway: > 90° → 4; abduction asin(sin 132° cos 23.6°) = 42.9° < 45°: no +1
    "overhead reach 132, plane -23.6": (132.0, -23.6, 4, 4),
    # straight up: abduction 0 in every plane, 180° > 90°: 4
    "straight up, plane +1e-7": (180.0, 1e-7, 4, 4),
    "straight up, plane -1e-7": (180.0, -1e-7, 4, 4),
    "straight up, plane +10": (180.0, 10.0, 4, 4),
    "straight up, plane -10": (180.0, -10.0, 4, 4),
    # real extension: hanging 30° behind the trunk (behind by 30° > 20°): > 20° extension → 2
    "extension 30, hanging back": (30.0, -90.0, 2, 2),
    # behind medially: behind by asin(sin 30° sin 135°) = 20.7° > 20°: 2
    "extension 30, behind medial": (30.0, -135.0, 2, 2),
    # at 60°, 20° behind the frontal plane is φ = −asin(sin 20°/sin 60°) = −23.2°:
    # φ −23 (19.8° behind) is 60° in the 45–90 band → 3, φ −24 (20.6° behind) extension → 2;
    # both abducted, asin(sin 60° cos 23°) = 52.8°, asin(sin 60° cos 24°) = 52.3° > 45°: +1
    "60, plane -23: 19.8 behind": (60.0, -23.0, 4, 4),
    "60, plane -24: 20.6 behind": (60.0, -24.0, 3, 3),
    # above the shoulder, 29.5° behind: not extension; > 90° → 4, abduction
    # asin(sin 100° cos 30°) = 58.5° > 45°: +1
    "100, plane -30: above the shoulder": (100.0, -30.0, 5, 5),
}


@pytest.mark.parametrize(
    ("elevation", "plane", "rula", "reba"),
    FRONTAL_PLANE_CASES.values(),
    ids=FRONTAL_PLANE_CASES.keys(),
)
def test_upper_arm_behind_the_frontal_plane(
    elevation: float, plane: float, rula: int, reba: int
) -> None:
    scores = score_arm_posture(posture(elevation=elevation, plane_of_elevation=plane))
    assert (scores.rula_upper_arm, scores.reba_upper_arm) == (rula, reba)


@pytest.mark.parametrize("elevation", [10.0, 30.0, 60.0, 89.9, 90.0, 90.1, 120.0, 150.0, 180.0])
def test_upper_arm_scores_continuous_across_the_frontal_plane(elevation: float) -> None:
    for plane in (0.0, 180.0):  # lateral and medial edges of the frontal plane
        before, behind = (
            score_arm_posture(posture(elevation=elevation, plane_of_elevation=plane + sign * 1e-7))
            for sign in (1.0, -1.0)
        )
        assert before.rula_upper_arm == behind.rula_upper_arm
        assert before.reba_upper_arm == behind.reba_upper_arm
        assert before.upper_arm_flexion_rad == behind.upper_arm_flexion_rad == d(elevation)


# (elevation, plane, context, RULA, REBA)
ADJUSTMENT_CASES = {
    "raised +1": (30.0, 90.0, PostureContext(shoulder_raised=True), 3, 3),
    "supported -1": (30.0, 90.0, PostureContext(arm_supported=True), 1, 1),
    "supported floor 1": (10.0, 90.0, PostureContext(arm_supported=True), 1, 1),
    "rotated REBA only": (30.0, 90.0, PostureContext(arm_rotated=True), 2, 3),
    "rotated and abducted count once": (60.0, 0.0, PostureContext(arm_rotated=True), 4, 4),
    "max 6": (120.0, 0.0, PostureContext(shoulder_raised=True), 6, 6),
    "all flags": (
        120.0,
        0.0,
        PostureContext(shoulder_raised=True, arm_supported=True, arm_rotated=True),
        5,
        5,
    ),
}


@pytest.mark.parametrize(
    ("elevation", "plane", "context", "rula", "reba"),
    ADJUSTMENT_CASES.values(),
    ids=ADJUSTMENT_CASES.keys(),
)
def test_upper_arm_adjustments(
    elevation: float, plane: float, context: PostureContext, rula: int, reba: int
) -> None:
    scores = score_arm_posture(posture(elevation=elevation, plane_of_elevation=plane), context)
    assert (scores.rula_upper_arm, scores.reba_upper_arm) == (rula, reba)


@pytest.mark.parametrize(
    ("elevation", "plane", "flexion", "abduction"),
    [
        (30.0, 90.0, 30.0, 0.0),
        (30.0, 0.0, 30.0, 30.0),
        (30.0, -90.0, -30.0, 0.0),
        (60.0, 60.0, 60.0, 25.66),  # asin(sin 60° · cos 60°) = asin(0.4330)
        (40.0, 180.0, 40.0, -40.0),  # adduction across the body
        (40.0, -135.0, -40.0, -27.03),  # asin(sin 40° · cos 135°) = asin(−0.4545)
        (90.0, -1e-7, 90.0, 90.0),  # sideways, a hair behind: not extension
        (132.0, -23.6, 132.0, 42.92),  # overhead, 17.3° behind: not extension
        (100.0, -30.0, 100.0, 58.53),  # above the shoulder: not extension
        (19.0, -90.0, 19.0, 0.0),  # 19° behind: within ±20°, read as its elevation
    ],
    ids=[
        "flexion",
        "abduction",
        "extension",
        "oblique",
        "adduction",
        "behind medial",
        "sideways",
        "overhead behind",
        "above shoulder behind",
        "slight extension",
    ],
)
def test_derived_flexion_and_abduction(
    elevation: float, plane: float, flexion: float, abduction: float
) -> None:
    assert math.degrees(upper_arm_flexion_rad(d(elevation), d(plane))) == pytest.approx(flexion)
    got = math.degrees(upper_arm_abduction_rad(d(elevation), d(plane)))
    assert got == pytest.approx(abduction, abs=0.01)


# ---------------------------------------------------------------- lower arm
LOWER_ARM_CASES = {
    "0 straight": (0.0, 2),
    "59.9": (59.9, 2),
    "60 (edge)": (60.0, 1),
    "60.1": (60.1, 1),
    "99.9": (99.9, 1),
    "100 (edge)": (100.0, 1),
    "100.1": (100.1, 2),
    "142": (142.0, 2),
}


@pytest.mark.parametrize(
    ("elbow", "expected"), LOWER_ARM_CASES.values(), ids=LOWER_ARM_CASES.keys()
)
def test_lower_arm_bands(elbow: float, expected: int) -> None:
    scores = score_arm_posture(posture(elbow_flexion=elbow))
    assert (scores.rula_lower_arm, scores.reba_lower_arm) == (expected, expected)


# (wrist x, midline x, RULA lower arm); elbow 80° (base 1); out to the side = x > 0.10 m
SIDE_CASES = {
    "out 0.0999": (0.0999, -0.18, 1),
    "out 0.10 (edge)": (0.10, -0.18, 1),
    "out 0.1001": (0.1001, -0.18, 2),
    "across -0.1799": (-0.1799, -0.18, 1),
    "across -0.18 (edge)": (-0.18, -0.18, 1),
    "across -0.1801": (-0.1801, -0.18, 2),
    "no midline, far medial": (-0.30, None, 1),
    "no midline, out": (0.2, None, 2),
}


@pytest.mark.parametrize(
    ("wrist_x", "midline_x", "expected"), SIDE_CASES.values(), ids=SIDE_CASES.keys()
)
def test_lower_arm_midline_and_side(wrist_x: float, midline_x: float | None, expected: int) -> None:
    scores = score_arm_posture(with_points(wrist_x, midline_x))
    assert scores.rula_lower_arm == expected
    assert scores.reba_lower_arm == 1  # REBA's lower arm has no such adjustment
    assert bool(scores.notes) == (midline_x is None)


def test_lower_arm_adjustment_adds_to_base_2() -> None:
    p = dataclasses.replace(with_points(-0.25), elbow_flexion_rad=d(120.0))
    assert score_arm_posture(p).rula_lower_arm == 3


def test_without_wrist_point_no_adjustment_and_a_note() -> None:
    scores = score_arm_posture(posture())
    assert scores.rula_lower_arm == 1
    assert "no wrist point" in scores.notes[0]


# ---------------------------------------------------------------- wrist
# (t_f deg (> 0 extension), t_a deg (> 0 ulnar), RULA wrist, REBA wrist)
WRIST_CASES = {
    "neutral 0": (0.0, 0.0, 1, 1),
    "ext 4.9": (4.9, 0.0, 1, 1),
    "ext 5 (edge)": (5.0, 0.0, 1, 1),
    "ext 5.1": (5.1, 0.0, 2, 1),
    "flex 5.1": (-5.1, 0.0, 2, 1),
    "ext 14.9": (14.9, 0.0, 2, 1),
    "ext 15 (edge)": (15.0, 0.0, 2, 1),
    "ext 15.1": (15.1, 0.0, 3, 2),
    "flex 15.1": (-15.1, 0.0, 3, 2),
    "flex 60": (-60.0, 0.0, 3, 2),
    "dev 4.9": (0.0, 4.9, 1, 1),
    "dev 5 (edge)": (0.0, 5.0, 1, 1),
    "dev 5.1 ulnar": (0.0, 5.1, 2, 2),
    "dev 5.1 radial": (0.0, -5.1, 2, 2),
    "ext 30 + dev 10": (30.0, 10.0, 4, 3),
}


@pytest.mark.parametrize(
    ("t_f", "t_a", "rula", "reba"), WRIST_CASES.values(), ids=WRIST_CASES.keys()
)
def test_wrist_bands(t_f: float, t_a: float, rula: int, reba: int) -> None:
    scores = score_arm_posture(posture(wrist_flexion=t_f, wrist_abduction=t_a))
    assert (scores.rula_wrist, scores.reba_wrist) == (rula, reba)


# (pronation deg (> 0 pronation), RULA twist, REBA wrist with a straight wrist)
TWIST_CASES = {
    "mid 0": (0.0, 1, 1),
    "pron 59.9": (59.9, 1, 1),
    "pron 60 (edge)": (60.0, 1, 1),
    "pron 60.1": (60.1, 2, 2),
    "pron 80 (limit)": (80.0, 2, 2),
    "sup 67.4": (-67.4, 1, 1),
    "sup 67.5 (edge)": (-67.5, 1, 1),
    "sup 67.6": (-67.6, 2, 2),
}


@pytest.mark.parametrize(("rho", "twist", "reba"), TWIST_CASES.values(), ids=TWIST_CASES.keys())
def test_wrist_twist(rho: float, twist: int, reba: int) -> None:
    scores = score_arm_posture(posture(forearm_pronation=rho))
    assert (scores.rula_wrist_twist, scores.reba_wrist) == (twist, reba)


def test_wrist_twist_is_scored_against_the_body_s_own_forearm_range() -> None:
    # A user's trial: with a body file allowing 40° of pronation, 40° still scored "mid-range"
    # (the shipped body's 80° was written into the score).
    narrow = (d(-90.0), d(40.0))
    inside = score_arm_posture(posture(forearm_pronation=29.9), forearm_range_rad=narrow)
    beyond = score_arm_posture(posture(forearm_pronation=30.1), forearm_range_rad=narrow)
    assert (inside.rula_wrist_twist, beyond.rula_wrist_twist) == (1, 2)  # 75 % of 40°: 30°
    assert score_arm_posture(posture(forearm_pronation=30.1)).rula_wrist_twist == 1


def test_ergonomics_fields_read_the_forearm_range_of_the_limits_given() -> None:
    import armik
    from armik.config import load_body
    from armik.kinematics.limits import RangeLimit
    from armik.kinematics.posture import posture_from_joints
    from armik.validate.ergonomics import ergonomics_fields

    limits = load_body().limits
    narrow = dataclasses.replace(limits, forearm_pronation=RangeLimit(d(-90.0), d(40.0)))
    result = armik.solve([0.0, 0.3, -0.3], [[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    turned = result._replace(posture=posture_from_joints({"forearm_pronation": d(35.0),
                                                          "elbow_flexion": 1.2}))  # fmt: skip
    assert ergonomics_fields(turned)["ergonomics"]["rula"]["wrist_twist"] == 1
    assert ergonomics_fields(turned, limits)["ergonomics"]["rula"]["wrist_twist"] == 1
    assert ergonomics_fields(turned, narrow)["ergonomics"]["rula"]["wrist_twist"] == 2


def test_reba_wrist_deviated_and_twisted_add_once() -> None:
    scores = score_arm_posture(
        posture(wrist_flexion=20.0, wrist_abduction=10.0, forearm_pronation=70.0)
    )
    assert scores.reba_wrist == 3


# ---------------------------------------------------------------- ISO 11226, EN 1005-4
# (elevation, plane, supported, ISO zone, EN zone)
ZONE_CASES = {
    "0": (0.0, 90.0, False, Iso11226Zone.ACCEPTABLE, 1),
    "19.9": (19.9, 90.0, False, Iso11226Zone.ACCEPTABLE, 1),
    "20 (edge)": (20.0, 90.0, False, Iso11226Zone.ACCEPTABLE, 1),
    "20.1": (20.1, 90.0, False, Iso11226Zone.CONDITIONAL, 2),
    "59.9": (59.9, 90.0, False, Iso11226Zone.CONDITIONAL, 2),
    "60 (edge)": (60.0, 90.0, False, Iso11226Zone.CONDITIONAL, 2),
    "60.1": (60.1, 90.0, False, Iso11226Zone.NOT_RECOMMENDED, 3),
    "20.1 supported": (20.1, 90.0, True, Iso11226Zone.ACCEPTABLE, 2),
    "60 supported": (60.0, 90.0, True, Iso11226Zone.ACCEPTABLE, 2),
    "60.1 supported": (60.1, 90.0, True, Iso11226Zone.NOT_RECOMMENDED, 3),
    "abduction plane 30": (30.0, 0.0, False, Iso11226Zone.CONDITIONAL, 2),
    "extension plane 30": (30.0, -90.0, False, Iso11226Zone.CONDITIONAL, 2),
    "abduction plane 61": (61.0, 0.0, False, Iso11226Zone.NOT_RECOMMENDED, 3),
}


@pytest.mark.parametrize(
    ("elevation", "plane", "supported", "iso", "en"), ZONE_CASES.values(), ids=ZONE_CASES.keys()
)
def test_iso_and_en_zones(
    elevation: float, plane: float, supported: bool, iso: Iso11226Zone, en: int
) -> None:
    context = PostureContext(arm_supported=supported)
    scores = score_arm_posture(posture(elevation=elevation, plane_of_elevation=plane), context)
    assert (scores.iso11226_zone, scores.en1005_zone) == (iso, en)


# ------------------------------------------------------- tables, typed from docs/ergonomics.md
# RULA Table A exactly as its rows are printed: "UA LA: wrist1 wrist2 wrist3 wrist4" (twist1/twist2)
RULA_TABLE_A_MD = """
1 1: 1/2 2/2 2/3 3/3
1 2: 2/2 2/2 3/3 3/3
1 3: 2/3 3/3 3/3 4/4
2 1: 2/3 3/3 3/4 4/4
2 2: 3/3 3/3 3/4 4/4
2 3: 3/4 4/4 4/4 5/5
3 1: 3/3 4/4 4/4 5/5
3 2: 3/4 4/4 4/4 5/5
3 3: 4/4 4/4 4/5 5/5
4 1: 4/4 4/4 4/5 5/5
4 2: 4/4 4/4 4/5 5/5
4 3: 4/4 4/5 5/5 6/6
5 1: 5/5 5/5 5/6 6/7
5 2: 5/6 6/6 6/7 7/7
5 3: 6/6 6/7 7/7 7/8
6 1: 7/7 7/7 7/8 8/9
6 2: 8/8 8/8 8/9 9/9
6 3: 9/9 9/9 9/9 9/9
"""
RULA_A_CELLS = [
    (int(key.split()[0]), int(key.split()[1]), wrist, twist, int(cell.split("/")[twist - 1]))
    for key, cells in (line.split(":") for line in RULA_TABLE_A_MD.strip().splitlines())
    for wrist, cell in enumerate(cells.split(), start=1)
    for twist in (1, 2)
]


@pytest.mark.parametrize(
    ("ua", "la", "wrist", "twist", "expected"),
    RULA_A_CELLS,
    ids=[f"UA{c[0]}-LA{c[1]}-W{c[2]}-T{c[3]}" for c in RULA_A_CELLS],
)
def test_rula_table_a_every_cell(ua: int, la: int, wrist: int, twist: int, expected: int) -> None:
    assert rula_table_a(ua, la, wrist, twist) == expected


REBA_TABLE_B_MD = "UA1: LA1 1 2 2 | LA2 1 2 3; UA2: 1 2 3 | 2 3 4; UA3: 3 4 5 | 4 5 5; UA4: 4 5 5 | 5 6 7; UA5: 6 7 8 | 7 8 8; UA6: 7 8 8 | 8 9 9"  # noqa: E501 — docs/ergonomics.md, 'REBA'
REBA_B_CELLS = [
    (ua, la, wrist, int(value))
    for ua, part in enumerate(REBA_TABLE_B_MD.replace("LA1", "").replace("LA2", "").split(";"), 1)
    for la, group in enumerate(part.split(":")[1].split("|"), 1)
    for wrist, value in enumerate(group.split(), 1)
]


@pytest.mark.parametrize(
    ("ua", "la", "wrist", "expected"),
    REBA_B_CELLS,
    ids=[f"UA{c[0]}-LA{c[1]}-W{c[2]}" for c in REBA_B_CELLS],
)
def test_reba_table_b_every_cell(ua: int, la: int, wrist: int, expected: int) -> None:
    assert reba_table_b(ua, la, wrist) == expected


def test_table_cells_counted() -> None:
    assert (len(RULA_A_CELLS), len(REBA_B_CELLS)) == (144, 36)


@pytest.mark.parametrize(
    "cell", [(0, 1, 1, 1), (7, 1, 1, 1), (1, 4, 1, 1), (1, 1, 5, 1), (1, 1, 1, 3)]
)
def test_rula_table_a_rejects_out_of_range(cell: tuple[int, int, int, int]) -> None:
    with pytest.raises(InputError, match="RULA Table A has no cell"):
        rula_table_a(*cell)


@pytest.mark.parametrize("cell", [(0, 1, 1), (7, 1, 1), (1, 3, 1), (1, 1, 4)])
def test_reba_table_b_rejects_out_of_range(cell: tuple[int, int, int]) -> None:
    with pytest.raises(InputError, match="REBA Table B has no cell"):
        reba_table_b(*cell)


def test_score_uses_table_a_and_b() -> None:
    # 60° flexion (UA 3), elbow 80 (LA 1), ext 20 + dev 10 (RULA wrist 4), pronation 70 (twist 2)
    p = posture(elevation=60.0, wrist_flexion=20.0, wrist_abduction=10.0, forearm_pronation=70.0)
    scores = score_arm_posture(p)
    assert (scores.rula_upper_arm, scores.rula_lower_arm) == (3, 1)
    assert (scores.rula_wrist, scores.rula_wrist_twist, scores.rula_table_a) == (4, 2, 5)
    assert (scores.reba_upper_arm, scores.reba_lower_arm, scores.reba_wrist) == (3, 1, 3)
    assert scores.reba_table_b == 5


# ---------------------------------------------------------------- output and validation
def test_to_dict_degrees_at_the_edge_and_json_ready() -> None:
    out = score_arm_posture(posture(elevation=30.0, plane_of_elevation=0.0)).to_dict()
    json.dumps(out)
    assert out["posture"]["elevation_deg"] == pytest.approx(30.0)  # type: ignore[index]
    assert out["upper_arm_abduction_deg"] == pytest.approx(30.0)
    assert out["rula"] == {
        "upper_arm": 2,
        "lower_arm": 1,
        "wrist": 1,
        "wrist_twist": 1,
        "table_a": 2,
    }
    assert out["reba"] == {"upper_arm": 2, "lower_arm": 1, "wrist": 1, "table_b": 1}
    assert out["iso11226_upper_arm"] == "conditional"
    assert out["en1005_4_upper_arm_zone"] == 2
    assert not any(key.endswith("_rad") for key in out["posture"])  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    "bad",
    [
        {"elevation_rad": math.nan},
        {"elevation_rad": -0.1},
        {"elbow_flexion_rad": d(190.0)},
        {"wrist_flexion_rad": math.inf},
        {"wrist_m": (math.nan, 0.0, 0.0)},
    ],
    ids=["nan", "negative elevation", "elbow > 180", "inf wrist", "nan point"],
)
def test_posture_rejects_bad_values(bad: dict[str, object]) -> None:
    with pytest.raises(InputError):
        ArmPostureAngles(**bad)  # type: ignore[arg-type]


def test_values_are_frozen() -> None:
    scores = score_arm_posture(posture())
    with pytest.raises(dataclasses.FrozenInstanceError):
        scores.rula_upper_arm = 9  # type: ignore[misc]


def test_the_wrist_angles_of_the_report_are_named_by_their_anatomical_sign():
    # A review: "--ergonomics" gave wrist_flexion_deg −30 for joints_deg wrist_flexion +30 (the
    # report's angle is extension-positive): the same name with the opposite sign.
    import math

    from armik.config import load_body
    from armik.kinematics import HandTarget, forward_kinematics, solve
    from armik.kinematics.posture import posture_from_joints
    from armik.validate.ergonomics import ergonomics_fields

    body = load_body()
    posture = posture_from_joints({"wrist_flexion": math.radians(30.0)})
    points = forward_kinematics(posture, body.body)
    result = solve(
        HandTarget(points.wrist, points.R_shoulder_hand), posture, body=body.body,
        limits=body.limits,
    )  # fmt: skip
    angles = ergonomics_fields(result)["ergonomics"]["posture"]
    assert "wrist_flexion_deg" not in angles and "wrist_abduction_deg" not in angles
    assert angles["wrist_extension_deg"] == pytest.approx(-30.0, abs=0.1)  # flexed 30°


def _page_table(section: str) -> list[list[str]]:
    """The rows of the first table under '## SECTION' of docs/ergonomics.md that starts a row
    with a digit (the scoring table, not the thresholds)."""
    from pathlib import Path

    page = (Path(__file__).resolve().parents[2] / "docs" / "ergonomics.md").read_text("utf-8")
    text = page.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    rows = [
        [cell.strip() for cell in line.strip().strip("|").split("|")]
        for line in text.splitlines()
        if line.startswith("| ") and line[2].isdigit()
    ]
    assert rows, f"no table in docs/ergonomics.md, '{section}'"
    return rows


def test_the_page_prints_the_tables_the_code_uses():
    # The code cites docs/ergonomics.md for its tables: the page must show exactly them.
    rula = _page_table("RULA")
    assert len(rula) == 18
    for ua, la, *cells in rula:
        for wrist, cell in enumerate(cells, start=1):
            twist1, twist2 = (int(v) for v in cell.split("/"))
            assert rula_table_a(int(ua), int(la), wrist, 1) == twist1
            assert rula_table_a(int(ua), int(la), wrist, 2) == twist2
    reba = _page_table("REBA")
    assert len(reba) == 6
    for ua, *cells in reba:
        for index, value in enumerate(cells):
            assert reba_table_b(int(ua), index // 3 + 1, index % 3 + 1) == int(value)
