"""The Markdown sections of the ``armik validate`` report, one function a section.

Numbers are SI inside; millimetres and degrees appear only in the text built here.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from armik.validate.ergonomics import ergonomics_fields
from armik.validate.experiments import (
    CylinderExperiment,
    Finding,
    StartDependence,
    SteeringSequence,
)


def verdict(finding: Finding) -> str:
    """The one-line verdict of a finding: HOLDS or DOES NOT HOLD, then the claim."""
    return f"{'HOLDS' if finding.holds else 'DOES NOT HOLD'}: {finding.claim}"


# --- Markdown helpers ----------------------------------------------------------------------------


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return [*lines, ""]


def _mm(value_m: float) -> str:
    return f"{value_m * 1e3:+.1f}"


def _point_mm(point_m: Iterable[float]) -> str:
    return "(" + ", ".join(f"{c * 1e3:.0f}" for c in point_m) + ")"


def _deg(value_rad: float) -> str:
    return f"{math.degrees(value_rad):.0f}°"


def _findings(findings: Sequence[Finding]) -> list[str]:
    return [f"- **{verdict(f)}** — {f.evidence}" for f in findings] + [""]


# --- sections ------------------------------------------------------------------------------------


def cylinder_section(
    experiment: CylinderExperiment, sensitivity: Sequence[CylinderExperiment], figure: str
) -> list[str]:
    """§3 of the paper: Table 1's shape, the findings and a grip-distance sensitivity rerun."""
    orientations = [_deg(c.orientation_rad) for c in experiment.cases]
    lines = [
        "## 1 The cylinder grasp of Wang (1999) §3 (Table 1)",
        "",
        f"Task (`tasks.cylinder_target`): grip centre at {experiment.distance_fraction:.0%} of the "
        "upper-limb length (shoulder to grip centre) straight in front of the shoulder at shoulder "
        "height, cylinder axis along the thumb v, turned in the frontal plane: 0° vertical thumb "
        "up, 90° horizontal thumb medial, 180° vertical thumb down. The hand's turn about the "
        "cylinder axis (the subject's free choice) is the one leaving the widest feasible swivel "
        "range (`tasks.comfortable_grasp_turn`): fingers straight ahead leave almost none. "
        "That turn is armik's reading, not the paper's (Wang gives only the cylinder's "
        f"orientation); here it is {_grasp_turns(experiment)} (right-handed about v, from "
        "fingers straight ahead), and the findings below depend on it: how they change when it "
        "is offset by ±15° and ±30° is measured in `docs/interpretations.md` (armik sources). "
        "Start: rest (arm hanging). Wang compared predictions with his subjects' measured "
        "elbows; we have none of his data, so the optimisation prediction is the reference "
        "here (measured human elbows are compared in section 5).",
        "",
        "**Sign convention** (Table 1's footnote: the sign of the rotation about the "
        "shoulder–wrist axis that brings one elbow onto the other): axis n = unit(W − S), "
        "rotation right-handed about n (= the swivel ψ of derivations.md §6); signed distance = "
        "sign(Δψ)·|E − E_ref| with Δψ the rotation taking E onto E_ref. For a lateral elbow of "
        "a forward reach a positive value means E sits more out/up than E_ref "
        "(`experiments.signed_elbow_distance_m`).",
        "",
        "Elbow positions (mm, body frame):",
        "",
        *_table(
            ["method", *orientations],
            [
                [m, *(_point_mm(c.results[m].points.elbow) for c in experiment.cases)]
                for m in ("rules", "optimization", "middle")
            ],
        ),
        "Signed distances (mm) and the room the limits leave (feasible swivel arc):",
        "",
        *_cylinder_distances(experiment),
        *_findings(experiment.findings),
        f"![§3 postures]({figure})",
        "",
        f"**Sensitivity to the grip distance.** At {experiment.distance_fraction:.0%} the "
        f"shipped limits leave feasible swivel arcs of {_arc_widths(experiment)} (column "
        "'feasible arc' above). The same experiment with the cylinder further away:",
        "",
    ]
    for rerun in sensitivity:
        lines += [
            f"*Grip at {rerun.distance_fraction:.0%} of the upper-limb length (grasp turn "
            f"{_grasp_turns(rerun)}):*",
            "",
        ]
        lines += _cylinder_distances(rerun) + _findings(rerun.findings)
    return lines


def _grasp_turns(experiment: CylinderExperiment) -> str:
    """The hand's turn about the cylinder axis v in each case, as the targets hold it.

    Measured from the target itself: the angle, right-handed about v, from the untouched grasp
    (``tasks.cylinder_hand_frame``, fingers straight ahead) to the target's fingers u.
    """
    from armik.kinematics.tasks import cylinder_hand_frame

    turns = []
    for case in experiment.cases:
        untouched = cylinder_hand_frame(case.orientation_rad)
        v, u0, u = untouched[:, 1], untouched[:, 0], case.target.R_shoulder_hand[:, 0]
        turns.append(math.degrees(math.atan2(float(v @ np.cross(u0, u)), float(u0 @ u))))
    return ", ".join(
        f"{turn:+.0f}° at {_deg(case.orientation_rad)}"
        for turn, case in zip(turns, experiment.cases, strict=True)
    )


def _arc_widths(experiment: CylinderExperiment) -> str:
    """The feasible swivel arc widths of the cases, ``"34.9° at 0°, …"``."""
    return ", ".join(
        f"{math.degrees(case.arc_width_rad):.1f}° at {_deg(case.orientation_rad)}"
        for case in experiment.cases
    )


def _cylinder_distances(experiment: CylinderExperiment) -> list[str]:
    from armik.kinematics.swivel import swivel_circle

    rows = []
    for case in experiment.cases:
        body = case.results["optimization"].body
        circle = swivel_circle(case.target.position_m, body.upper_arm_m, body.forearm_m)
        psi = (
            "—"
            if circle is None
            else _deg(circle.psi_of(case.results["optimization"].points.elbow))
        )
        rows.append(
            [
                _deg(case.orientation_rad),
                f"{math.degrees(case.arc_width_rad):.1f}°",
                psi,
                _mm(case.rules_vs_optimization_m),
                _mm(case.middle_vs_optimization_m),
                _mm(case.middle_above_optimization_m),
                "/".join("y" if case.results[m].converged else "n" for m in case.results),
            ]
        )
    header = [
        "orientation",
        "feasible arc",
        "ψ optimisation",
        "rules vs opt (mm)",
        "middle vs opt (mm)",
        "z_middle − z_opt (mm)",
        "converged r/o/m",
    ]
    return _table(header, rows)


def ergonomics_section(experiment: CylinderExperiment) -> list[str]:
    """RULA / REBA / ISO 11226 / EN 1005-4 scores of the §3 predicted postures."""
    rows = []
    for case in experiment.cases:
        for method, result in case.results.items():
            scores = ergonomics_fields(result)["ergonomics"]
            rula, reba = scores["rula"], scores["reba"]
            rows.append(
                [
                    _deg(case.orientation_rad),
                    method,
                    f"{rula['upper_arm']}/{rula['lower_arm']}/{rula['wrist']}/{rula['wrist_twist']}",
                    str(rula["table_a"]),
                    f"{reba['upper_arm']}/{reba['lower_arm']}/{reba['wrist']}",
                    str(reba["table_b"]),
                    str(scores["iso11226_upper_arm"]),
                    str(scores["en1005_4_upper_arm_zone"]),
                ]
            )
    header = [
        "orientation",
        "method",
        "RULA UA/LA/wrist/twist",
        "RULA Table A",
        "REBA UA/LA/wrist",
        "REBA Table B",
        "ISO 11226 upper arm",
        "EN 1005-4 zone",
    ]
    return [
        "## 2 Ergonomic scores of the §3 predictions",
        "",
        "Arm and wrist parts only (`validate.ergonomics`; thresholds and tables: "
        "docs/ergonomics.md, 'RULA', 'REBA', 'ISO 11226', 'EN 1005-4'): "
        "RULA posture score A without muscle use or force, REBA Table B before coupling, the "
        "static upper-arm elevation zones of ISO 11226 and EN 1005-4. Neck, trunk and legs are "
        "not modelled; no arm support, shoulder not raised. The upper arm is scored by its "
        "elevation from the trunk, as extension only when it hangs more than 20° behind the "
        "frontal plane below the shoulder (a fix: any humerus behind the frontal plane was "
        "extension, so a sideways or overhead arm read as extension on the sign of rounding "
        "noise).",
        "",
        *_table(header, rows),
    ]


def start_section(result: StartDependence, figure: str) -> list[str]:
    """Fig. 3: one hand pose, two starts."""
    from armik.kinematics.posture import JOINT_NAMES, joints_from_posture

    rows = []
    for name, r in (("rest", result.from_rest), ("arm abducted 90°", result.from_lateral)):
        joints = joints_from_posture(r.posture)
        rows.append(
            [name, _point_mm(r.points.elbow), str(r.converged), str(r.iterations)]
            + [f"{math.degrees(joints[j]):.0f}" for j in JOINT_NAMES]
        )
    header = ["start", "final elbow (mm)", "converged", "iterations", *JOINT_NAMES]
    return [
        "## 3 Start dependence (Wang 1999 §4, Fig. 3)",
        "",
        f"Target: wrist {_point_mm(result.target.position_m)} mm (lateral and forward of the "
        "shoulder at shoulder height), fingers forward (u = +Y), thumb up (v = +Z); optimisation "
        "method, from rest and from the arm directed laterally (shoulder abduction 90°, all other "
        "joints 0). This target was picked because the start matters there; the paper does not "
        "give its target. Joint angles in degrees:",
        "",
        *_table(header, rows),
        *_findings([result.finding]),
        f"![Fig. 3]({figure})",
        "",
        "Dashed: the `dls` baseline's final postures from the same two starts. Right: each "
        "method's distance between its two final elbows (`figure_methods`; 0 = the start does "
        "not matter).",
        "",
    ]


def steering_section(sequence: SteeringSequence, postures: str, joints: str) -> list[str]:
    """Fig. 4: the steering wheel."""
    from armik.kinematics.tasks import SteeringWheel

    wheel = SteeringWheel()
    rows = [
        [
            _deg(turn),
            _point_mm(r.points.elbow),
            _point_mm(r.points.wrist),
            str(r.converged),
            r.fallback or "—",
        ]
        for index, (turn, r) in enumerate(zip(sequence.turns_rad, sequence.results, strict=True))
        if index % 3 == 0 or not r.converged
    ]
    return [
        "## 4 Turning a steering wheel (Wang 1999 §4, Fig. 4)",
        "",
        f"Wheel (`tasks.SteeringWheel()`): centre {_point_mm(wheel.centre_m)} mm, radius "
        f"{wheel.radius_m * 1e3:.0f} mm, tilted back {_deg(wheel.tilt_rad)}, right hand on the "
        f"rim at {_deg(wheel.grip_angle_rad)} from 12 o'clock, turned about the rim for the most "
        "comfortable grip (`with_comfortable_grip`); the hand turns rigidly with the rim. The "
        "first posture is solved from rest, every next one warm-started from the previous "
        "(`solve_path`, optimisation, the paper's loop alone: `trajectory_dependent=True`). "
        "Turn: 0° → +90° (clockwise) → 0°, 5° steps. Every third "
        "step and every non-converged step:",
        "",
        *_table(["wheel turn", "elbow (mm)", "wrist (mm)", "converged", "fallback"], rows),
        *_findings([sequence.finding]),
        f"![Fig. 4 postures]({postures})",
        "",
        "Dashed grey: the `dls` baseline at the same turns, warm-started the same way. Right: "
        "each method's largest elbow step over its median step along the turn, against the "
        "finding's threshold (`figure_methods`).",
        "",
        f"![Fig. 4 joint angles]({joints})",
        "",
    ]


def limitations_section() -> list[str]:
    """What this report does not show."""
    return [
        "## 6 What this does not show",
        "",
        "- Wang's own measurements are not available: §1 compares the methods with each other, "
        "not with his subjects; the measured data of §5 are other people doing other tasks "
        "(reaches and a cup grasp, not his five cylinder orientations).",
        "- The shoulder cone and humeral axial-rotation ranges are approximations "
        "(docs/joint_limits.md); "
        "they decide the feasible swivel arcs, hence the middle elbow and every fallback.",
        "- The measured shoulder centre is an estimate (20 mm medio-lateral error ≈ 6–9° of "
        "swivel), the measured hand frame is built from the styloids and one hand landmark, and "
        "the model's shoulder is fixed while the people's shoulder girdle moved (60–73 mm in the "
        "reaches).",
        "- Findings are checked with our own thresholds (stated with each); Wang's statements are "
        "qualitative.",
        "- The Eq. (3) weights are the paper's. `armik fit-weights` grid-fits k_sw, k_wf, k_wa on "
        "ADL001–ADL004 and scores them on ADL005–ADL008 only (not run here, a few seconds).",
        "",
    ]
