"""Ergonomic scores of one arm posture: RULA, REBA (arm and wrist parts), ISO 11226, EN 1005-4.

Thresholds, tables and the readings armik chose: docs/ergonomics.md ('RULA', 'REBA',
'ISO 11226', 'EN 1005-4'; the angles below in 'Angles armik reads from a posture').
Angles follow `docs/derivations.md` §1, radians inside; degrees only in `ErgonomicScores.to_dict`.

Upper arm, from θ and φ (humerus direction `e_h = (sin θ cos φ, sin θ sin φ, −cos θ)`):

* **Flexion/extension** (RULA, REBA) is θ itself, read as *extension* only when the humerus is
  below the shoulder (θ < 90°) and more than 20° behind the frontal plane,
  `asin(−e_h · Y) > 20°` (`UPPER_ARM_EXTENSION_MIN_RAD`), which scores 2 whatever θ; every other
  arm scores θ in the flexion bands. Why not the sign of `sin φ`, nor θ projected on the sagittal
  plane: docs/ergonomics.md, 'Angles armik reads from a posture'.
* **Abduction** is the angle between the humerus and the sagittal plane, `asin(e_h · X)`, > 0
  lateral; "abducted" (+1) above 45° for RULA and REBA (the same section says why 45°).

Band edges belong to the lower score (20° flexion is RULA 1, 100° elbow flexion lower-arm 1),
within `_EPS_RAD`. Shoulder raised, arm supported/leaning and REBA's "arm rotated" are explicit
inputs (`PostureContext`). The humeral rotation τ is reported, not scored: its zero depends on the
plane of elevation (Codman's paradox, joint_limits.md; at 90° flexion τ = 0 is "forearm up").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from enum import StrEnum
from typing import Any

from armik.errors import InputError
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import anatomical_from_posture, forward_kinematics
from armik.kinematics.solver import IKResult

_EPS_RAD = 1e-9
_DEG = math.pi / 180.0

UPPER_ARM_ABDUCTED_MIN_RAD = 45.0 * _DEG  # RULA and REBA "abducted" (module docstring)
# RULA and REBA "> 20° extension": the humerus, below the shoulder, this far behind the frontal
# plane (module docstring); closer to it the arm is scored by its elevation.
UPPER_ARM_EXTENSION_MIN_RAD = 20.0 * _DEG
# RULA neutral wrist ±5°, deviation too (docs/ergonomics.md, 'Angles armik reads from a posture').
WRIST_NEUTRAL_MAX_RAD = 5.0 * _DEG
PRONATION_MAX_RAD = 80.0 * _DEG  # forearm limits, derivations.md §5 (Wang 1999)
SUPINATION_MAX_RAD = 90.0 * _DEG
# Own choices, no number in the sources (docs/ergonomics.md, 'Angles armik reads from a posture').
# Wrist twist "at or near the end of the range" = past 75 % of the way from mid-position to a
# limit, i.e. pronation > 60° or supination > 67.5°.
TWIST_END_FRACTION = 0.75
# Lower arm "out to the side" = wrist more than 0.10 m lateral of the shoulder centre
# (a hanging arm has its wrist about under the shoulder).
OUT_TO_SIDE_MIN_M = 0.10

# RULA Table A as in docs/ergonomics.md, 'RULA': one line per upper-arm score, lower arm 1 | 2 | 3,
# wrist 1..4 within, each cell "twist 1/twist 2".
_RULA_TABLE_A_TEXT = (
    "1/2 2/2 2/3 3/3 | 2/2 2/2 3/3 3/3 | 2/3 3/3 3/3 4/4",  # upper arm 1
    "2/3 3/3 3/4 4/4 | 3/3 3/3 3/4 4/4 | 3/4 4/4 4/4 5/5",  # upper arm 2
    "3/3 4/4 4/4 5/5 | 3/4 4/4 4/4 5/5 | 4/4 4/4 4/5 5/5",  # upper arm 3
    "4/4 4/4 4/5 5/5 | 4/4 4/4 4/5 5/5 | 4/4 4/5 5/5 6/6",  # upper arm 4
    "5/5 5/5 5/6 6/7 | 5/6 6/6 6/7 7/7 | 6/6 6/7 7/7 7/8",  # upper arm 5
    "7/7 7/7 7/8 8/9 | 8/8 8/8 8/9 9/9 | 9/9 9/9 9/9 9/9",  # upper arm 6
)
# REBA Table B as in docs/ergonomics.md, 'REBA': upper arm 1..6 separated by ";", lower arm 1 | 2.
_REBA_TABLE_B_TEXT = (
    "1 2 2 | 1 2 3; 1 2 3 | 2 3 4; 3 4 5 | 4 5 5; 4 5 5 | 5 6 7; 6 7 8 | 7 8 8; 7 8 8 | 8 9 9"
)
_RULA_TABLE_A = [[group.split() for group in line.split("|")] for line in _RULA_TABLE_A_TEXT]
_REBA_TABLE_B = [[group.split() for group in ln.split("|")] for ln in _REBA_TABLE_B_TEXT.split(";")]


class Iso11226Zone(StrEnum):
    """ISO 11226 upper-arm elevation zone (docs/ergonomics.md, 'ISO 11226')."""

    ACCEPTABLE = "acceptable"
    CONDITIONAL = "conditional"  # 20–60° without full arm support: limited holding time
    NOT_RECOMMENDED = "not_recommended"


@dataclass(frozen=True, slots=True)
class ArmPostureAngles:
    """One right-arm posture in the anatomical angles of derivations.md §1 (radians).

    Attributes:
        elevation_rad: θ, angle of the upper arm from hanging, any plane, [0, π].
        plane_of_elevation_rad: φ; 0 lateral (abduction), +π/2 forward (flexion), −π/2 backward.
        humeral_rotation_rad: τ, > 0 internal; reported, not scored (see the module docstring).
        elbow_flexion_rad: 0 = straight, [0, π].
        forearm_pronation_rad: ρ, > 0 pronation, 0 = mid-position (thumb forward when hanging).
        wrist_flexion_rad: t_f, **> 0 extension**, < 0 flexion.
        wrist_abduction_rad: t_a, > 0 adduction (ulnar deviation), < 0 radial deviation.
        wrist_m: Wrist centre, body frame, metres; None: no RULA lower-arm "across the midline /
            out to the side" adjustment.
        shoulder_m: Shoulder centre, body frame, metres; None = the origin.
        midline_x_m: X of the midsagittal plane, body frame, metres (≈ −0.18 m: the reference
            data's sternum marker); None = unknown.

    Raises:
        InputError: An angle or point is not finite, or θ or the elbow is outside [0, π].
    """

    elevation_rad: float = 0.0
    plane_of_elevation_rad: float = 0.0
    humeral_rotation_rad: float = 0.0
    elbow_flexion_rad: float = 0.0
    forearm_pronation_rad: float = 0.0
    wrist_flexion_rad: float = 0.0
    wrist_abduction_rad: float = 0.0
    wrist_m: tuple[float, float, float] | None = None
    shoulder_m: tuple[float, float, float] | None = None
    midline_x_m: float | None = None

    def __post_init__(self) -> None:
        for name in ANGLE_NAMES:
            value = getattr(self, name)
            free = name not in ("elevation_rad", "elbow_flexion_rad")
            if not (math.isfinite(value) and (free or -_EPS_RAD <= value <= math.pi + _EPS_RAD)):
                raise InputError(
                    f"posture angle '{name}' = {value} rad is not finite or not in [0, π]"
                )
        coords = [*(self.wrist_m or ()), *(self.shoulder_m or ()), self.midline_x_m or 0.0]
        if not all(math.isfinite(c) for c in coords):
            raise InputError("posture points must be finite numbers (metres, body frame)")


ANGLE_NAMES = tuple(f.name for f in fields(ArmPostureAngles) if f.name.endswith("_rad"))

#: Output names of the angles whose sign is anatomical, not the rig joint's of the same name.
_OUTPUT_NAMES = {
    "wrist_flexion_rad": "wrist_extension",
    "wrist_abduction_rad": "wrist_ulnar_deviation",
}


@dataclass(frozen=True, slots=True)
class PostureContext:
    """What the arm's geometry cannot tell; every flag defaults to "no".

    Attributes:
        shoulder_raised: Shoulder girdle elevated (RULA and REBA upper arm +1).
        arm_supported: Arm supported or person leaning (REBA also: gravity-assisted): RULA and
            REBA upper arm −1; ISO 11226 counts it as full arm support.
        arm_rotated: Upper arm rotated (REBA upper arm +1, shared with "abducted").
    """

    shoulder_raised: bool = False
    arm_supported: bool = False
    arm_rotated: bool = False


@dataclass(frozen=True, slots=True)
class ErgonomicScores:
    """Scores of one posture; all scores are ints as in the tables of docs/ergonomics.md.

    Attributes:
        posture: The posture scored, radians.
        upper_arm_flexion_rad: θ signed: < 0 extension (humerus below the shoulder and more than
            20° behind the frontal plane), > 0 otherwise (scored in the flexion bands).
        upper_arm_abduction_rad: Angle of the humerus from the sagittal plane, > 0 lateral.
        rula_upper_arm: RULA upper-arm score, 1–6.
        rula_lower_arm: RULA lower-arm score, 1–3.
        rula_wrist: RULA wrist score, 1–4.
        rula_wrist_twist: RULA wrist twist, 1 mid-range, 2 at or near the end of the range.
        rula_table_a: RULA Table A, posture score A.
        reba_upper_arm: REBA upper-arm score, 1–6.
        reba_lower_arm: REBA lower-arm score, 1–2.
        reba_wrist: REBA wrist score, 1–3.
        reba_table_b: REBA Table B, before coupling.
        iso11226_zone: ISO 11226 upper-arm elevation zone.
        en1005_zone: EN 1005-4 upper-arm elevation zone: 1 acceptable, 2 conditionally
            acceptable, 3 not acceptable (static).
        notes: What could not be judged (e.g. no wrist point for the RULA lower-arm adjustment).
    """

    posture: ArmPostureAngles
    upper_arm_flexion_rad: float  # signed: < 0 extension (really behind the trunk)
    upper_arm_abduction_rad: float  # from the sagittal plane, > 0 lateral
    rula_upper_arm: int
    rula_lower_arm: int
    rula_wrist: int
    rula_wrist_twist: int
    rula_table_a: int
    reba_upper_arm: int
    reba_lower_arm: int
    reba_wrist: int
    reba_table_b: int  # before coupling
    iso11226_zone: Iso11226Zone
    en1005_zone: int  # 1 acceptable, 2 conditionally acceptable, 3 not acceptable (static)
    notes: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, object]:
        """Return a JSON-ready dict; angles in degrees under `_deg` names.

        The wrist's two angles are anatomical (extension and ulnar deviation positive), so they
        are named so (``_OUTPUT_NAMES``): under the joint names of ``joints_deg`` they read with
        the opposite sign of that output's same-named joints.
        """
        angles = {
            _OUTPUT_NAMES.get(name, name.removesuffix("_rad")) + "_deg": math.degrees(
                getattr(self.posture, name)
            )
            for name in ANGLE_NAMES
        }
        rula = ("upper_arm", "lower_arm", "wrist", "wrist_twist", "table_a")
        reba = ("upper_arm", "lower_arm", "wrist", "table_b")
        return {
            "posture": angles,
            "upper_arm_flexion_deg": math.degrees(self.upper_arm_flexion_rad),
            "upper_arm_abduction_deg": math.degrees(self.upper_arm_abduction_rad),
            "rula": {key: getattr(self, f"rula_{key}") for key in rula},
            "reba": {key: getattr(self, f"reba_{key}") for key in reba},
            "iso11226_upper_arm": self.iso11226_zone.value,
            "en1005_4_upper_arm_zone": self.en1005_zone,
            "notes": list(self.notes),
        }


def upper_arm_flexion_rad(elevation_rad: float, plane_of_elevation_rad: float) -> float:
    """Return the RULA/REBA upper-arm angle: −θ in extension, +θ otherwise (radians).

    Extension is the humerus below the shoulder and more than `UPPER_ARM_EXTENSION_MIN_RAD`
    behind the frontal plane (module docstring). An arm raised sideways or overhead, or only a
    little behind the frontal plane, is +θ, so the reading never flips on the sign of φ's noise.
    """
    behind = -math.sin(elevation_rad) * math.sin(plane_of_elevation_rad)  # −e_h · Y
    behind_rad = math.asin(max(-1.0, min(1.0, behind)))
    below_shoulder = elevation_rad < math.pi / 2 - _EPS_RAD
    extended = below_shoulder and behind_rad > UPPER_ARM_EXTENSION_MIN_RAD + _EPS_RAD
    return -elevation_rad if extended else elevation_rad


def upper_arm_abduction_rad(elevation_rad: float, plane_of_elevation_rad: float) -> float:
    """Return the angle between the humerus and the sagittal plane, > 0 lateral (radians).

    It peaks at the lateral horizontal and falls again overhead (an arm straight up lies in the
    sagittal plane), so a raised arm is scored by its elevation, not as "abducted".
    """
    lateral = math.sin(elevation_rad) * math.cos(plane_of_elevation_rad)
    return math.asin(max(-1.0, min(1.0, lateral)))


def _band(value_rad: float, upper_bounds_deg: tuple[float, ...]) -> int:
    """Return 1 + the number of band edges below `value_rad` (an edge belongs to the lower band)."""
    return 1 + sum(value_rad > bound * _DEG + _EPS_RAD for bound in upper_bounds_deg)


def _upper_arm_base(flexion_rad: float) -> int:
    """RULA and REBA share the base upper-arm bands (docs/ergonomics.md, 'RULA' and 'REBA')."""
    if flexion_rad < -20.0 * _DEG - _EPS_RAD:
        return 2  # > 20° extension
    return _band(flexion_rad, (20.0, 45.0, 90.0))


def _across_or_out(posture: ArmPostureAngles) -> tuple[bool, str | None]:
    """RULA lower-arm adjustment from the wrist point, with a note when it cannot be judged."""
    if posture.wrist_m is None:
        return False, "no wrist point: RULA lower-arm midline/side adjustment not applied"
    shoulder_x = 0.0 if posture.shoulder_m is None else posture.shoulder_m[0]
    wrist_x = posture.wrist_m[0]
    out_to_side = wrist_x - shoulder_x > OUT_TO_SIDE_MIN_M
    if posture.midline_x_m is None:
        return out_to_side, "no midline: RULA lower-arm 'across the midline' not checked"
    return out_to_side or wrist_x < posture.midline_x_m, None


def score_arm_posture(
    posture: ArmPostureAngles,
    context: PostureContext | None = None,
    forearm_range_rad: tuple[float, float] = (-SUPINATION_MAX_RAD, PRONATION_MAX_RAD),
) -> ErgonomicScores:
    """Score one arm posture with the arm and wrist parts of RULA, REBA, ISO 11226 and EN 1005-4.

    Args:
        posture: The posture, radians (and optional points in metres, body frame).
        context: Flags the geometry cannot give; default: all "no".
        forearm_range_rad: The person's forearm range (supination < 0, pronation > 0), whose
            end the wrist twist is scored against; default the shipped body's.

    Returns:
        The scores, with the derived upper-arm flexion and abduction (radians).
    """
    ctx = context if context is not None else PostureContext()
    theta, phi = posture.elevation_rad, posture.plane_of_elevation_rad
    flexion, abduction = upper_arm_flexion_rad(theta, phi), upper_arm_abduction_rad(theta, phi)
    abducted = abduction > UPPER_ARM_ABDUCTED_MIN_RAD + _EPS_RAD
    deviated = abs(posture.wrist_abduction_rad) > WRIST_NEUTRAL_MAX_RAD + _EPS_RAD
    rho = posture.forearm_pronation_rad
    rho_limit = abs(forearm_range_rad[1] if rho > 0 else forearm_range_rad[0])
    twisted = abs(rho) > TWIST_END_FRACTION * rho_limit + _EPS_RAD  # near the end of the range
    across_or_out, note = _across_or_out(posture)
    wrist_bend = abs(posture.wrist_flexion_rad)
    base_ua = _upper_arm_base(flexion)
    raised, supported = int(ctx.shoulder_raised), int(ctx.arm_supported)

    rula_ua = min(6, max(1, base_ua + raised + int(abducted) - supported))
    elbow = posture.elbow_flexion_rad
    reba_la = 1 if 60.0 * _DEG - _EPS_RAD <= elbow <= 100.0 * _DEG + _EPS_RAD else 2  # = RULA base
    rula_la = reba_la + int(across_or_out)
    rula_wrist = _band(wrist_bend, (5.0, 15.0)) + int(deviated)
    rula_twist = 2 if twisted else 1
    reba_ua = min(6, max(1, base_ua + int(abducted or ctx.arm_rotated) + raised - supported))
    reba_wrist = _band(wrist_bend, (15.0,)) + int(deviated or twisted)

    zone = _band(posture.elevation_rad, (20.0, 60.0))
    # ISO 11226: 20–60° is acceptable with full arm support, else for a limited holding time.
    iso = tuple(Iso11226Zone)[0 if zone == 2 and ctx.arm_supported else zone - 1]
    return ErgonomicScores(
        posture=posture,
        upper_arm_flexion_rad=flexion,
        upper_arm_abduction_rad=abduction,
        rula_upper_arm=rula_ua,
        rula_lower_arm=rula_la,
        rula_wrist=rula_wrist,
        rula_wrist_twist=rula_twist,
        rula_table_a=rula_table_a(rula_ua, rula_la, rula_wrist, rula_twist),
        reba_upper_arm=reba_ua,
        reba_lower_arm=reba_la,
        reba_wrist=reba_wrist,
        reba_table_b=reba_table_b(reba_ua, reba_la, reba_wrist),
        iso11226_zone=iso,
        en1005_zone=zone,
        notes=() if note is None else (note,),
    )


def rula_table_a(upper_arm: int, lower_arm: int, wrist: int, wrist_twist: int) -> int:
    """Return RULA Table A (posture score A) for partial scores 1–6, 1–3, 1–4, 1–2.

    Raises:
        InputError: A partial score is outside its range.
    """
    _check_cell("RULA Table A", (upper_arm, lower_arm, wrist, wrist_twist), (6, 3, 4, 2))
    cell = _RULA_TABLE_A[upper_arm - 1][lower_arm - 1][wrist - 1]
    return int(cell.split("/")[wrist_twist - 1])


def reba_table_b(upper_arm: int, lower_arm: int, wrist: int) -> int:
    """Return REBA Table B (before coupling) for partial scores 1–6, 1–2, 1–3.

    Raises:
        InputError: A partial score is outside its range.
    """
    _check_cell("REBA Table B", (upper_arm, lower_arm, wrist), (6, 2, 3))
    return int(_REBA_TABLE_B[upper_arm - 1][lower_arm - 1][wrist - 1])


def _check_cell(table: str, cell: tuple[int, ...], maxima: tuple[int, ...]) -> None:
    """Raise InputError unless every partial score lies in 1..its maximum."""
    if not all(1 <= value <= top for value, top in zip(cell, maxima, strict=True)):
        ranges = ", ".join(f"1–{top}" for top in maxima)
        raise InputError(f"{table} has no cell {cell}; valid partial scores, in order: {ranges}")


def ergonomics_fields(result: IKResult, limits: JointLimits | None = None) -> dict[str, Any]:
    """The ergonomic scores of a result's posture (``armik solve --ergonomics``).

    ``limits``: the body's; its forearm range is the one the wrist twist is scored against
    (default: the shipped body's).
    """
    a = anatomical_from_posture(result.posture)
    points = forward_kinematics(result.posture, result.body)  # right-arm sense, as scored
    angles = ArmPostureAngles(
        elevation_rad=a.elevation_rad,
        plane_of_elevation_rad=a.plane_of_elevation_rad,
        humeral_rotation_rad=a.axial_rotation_rad,
        elbow_flexion_rad=a.elbow_flexion_rad,
        forearm_pronation_rad=a.pronation_rad,
        wrist_flexion_rad=a.wrist_extension_rad,
        wrist_abduction_rad=a.wrist_adduction_rad,
        wrist_m=(float(points.wrist[0]), float(points.wrist[1]), float(points.wrist[2])),
        shoulder_m=(0.0, 0.0, 0.0),
    )
    forearm = (
        (-SUPINATION_MAX_RAD, PRONATION_MAX_RAD)
        if limits is None
        else (limits.forearm_pronation.low_rad, limits.forearm_pronation.high_rad)
    )
    return {"ergonomics": score_arm_posture(angles, forearm_range_rad=forearm).to_dict()}
