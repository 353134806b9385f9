"""The paper's experiments: Table 1's sign convention, §3 cylinder, Fig. 3, Fig. 4."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armik.kinematics.body import ArmBody
from armik.kinematics.frames import rotation_about
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import JOINT_NAMES
from armik.kinematics.swivel import swivel_circle
from armik.validate.experiments import (
    CYLINDER_METHODS,
    MIDDLE_HIGHER_ORIENTATIONS_DEG,
    SIMILAR_ELBOWS_M,
    WHEEL_TURNS_DEG,
    CylinderExperiment,
    run_cylinder_experiment,
    run_start_dependence,
    run_steering_wheel,
    signed_elbow_distance_m,
)

WRIST = np.array([0.12, 0.35, -0.08])
ELBOW = np.array([0.22, 0.10, -0.18])


def test_positive_rotation_about_shoulder_wrist_gives_positive_chord() -> None:
    # The reference elbow is the predicted one turned +10° (right-handed) about S→W, so the
    # rotation that brings the prediction onto it is +10°: positive, of length 2 r sin 5°.
    n = WRIST / np.linalg.norm(WRIST)
    reference = rotation_about(n, math.radians(10.0)) @ ELBOW
    r = float(np.linalg.norm(ELBOW - (ELBOW @ n) * n))
    chord = 2.0 * r * math.sin(math.radians(5.0))
    assert signed_elbow_distance_m(ELBOW, reference, WRIST) == pytest.approx(chord, rel=1e-12)
    assert signed_elbow_distance_m(reference, ELBOW, WRIST) == pytest.approx(-chord, rel=1e-12)


def test_signed_distance_is_measured_about_the_shoulder_given() -> None:
    n = WRIST / np.linalg.norm(WRIST)
    reference = rotation_about(n, math.radians(-25.0)) @ ELBOW
    shift = np.array([0.5, -0.2, 0.1])
    moved = signed_elbow_distance_m(ELBOW + shift, reference + shift, WRIST + shift, shift)
    assert moved == pytest.approx(signed_elbow_distance_m(ELBOW, reference, WRIST))
    assert moved < 0.0
    assert abs(moved) == pytest.approx(float(np.linalg.norm(ELBOW - reference)))


def test_sign_follows_the_swivel_angle_of_the_derivations() -> None:
    # ψ of derivations.md §6 (kinematics.swivel) is right-handed about S→W: a larger ψ is "positive".
    circle = swivel_circle(WRIST, 0.30, 0.27)
    assert circle is not None
    low, high = circle.elbow(-0.4), circle.elbow(0.3)
    assert signed_elbow_distance_m(low, high, WRIST) > 0.0
    assert signed_elbow_distance_m(high, low, WRIST) < 0.0


@pytest.fixture(scope="module")
def cylinder(body: ArmBody, limits: JointLimits) -> CylinderExperiment:
    return run_cylinder_experiment(body, limits)


@pytest.fixture(scope="module")
def body() -> ArmBody:
    from armik.config import load_body

    return load_body().body


@pytest.fixture(scope="module")
def limits() -> JointLimits:
    from armik.config import load_body

    return load_body().limits


def test_cylinder_has_every_orientation_and_method(cylinder: CylinderExperiment) -> None:
    degrees = [round(math.degrees(c.orientation_rad)) for c in cylinder.cases]
    assert degrees == [0, 45, 90, 135, 180]
    for case in cylinder.cases:
        assert tuple(case.results) == CYLINDER_METHODS
        for result in case.results.values():
            np.testing.assert_allclose(result.points.wrist, case.target.position_m, atol=2e-3)


def test_cylinder_table_numbers_recompute(cylinder: CylinderExperiment) -> None:
    for case in cylinder.cases:
        e = {m: r.points.elbow for m, r in case.results.items()}
        gap = float(np.linalg.norm(e["rules"] - e["optimization"]))
        assert abs(case.rules_vs_optimization_m) == pytest.approx(gap)
        assert abs(case.middle_vs_optimization_m) == pytest.approx(
            float(np.linalg.norm(e["middle"] - e["optimization"]))
        )
        assert case.middle_above_optimization_m == pytest.approx(
            e["middle"][2] - e["optimization"][2]
        )
        assert 0.0 < case.arc_width_rad < 2.0 * math.pi


def test_cylinder_findings_agree_with_their_numbers(cylinder: CylinderExperiment) -> None:
    similar, higher = cylinder.findings
    gaps = [abs(c.rules_vs_optimization_m) for c in cylinder.cases]
    assert similar.holds == (max(gaps) <= SIMILAR_ELBOWS_M)
    wanted = [
        c.middle_above_optimization_m
        for c in cylinder.cases
        if round(math.degrees(c.orientation_rad)) in MIDDLE_HIGHER_ORIENTATIONS_DEG
    ]
    assert len(wanted) == 4
    assert higher.holds == all(h > 0.0 for h in wanted)
    assert "mm" in similar.evidence and "mm" in higher.evidence


def test_start_dependence_two_different_postures_same_hand(
    body: ArmBody, limits: JointLimits
) -> None:
    result = run_start_dependence(body, limits)
    assert result.from_rest.converged and result.from_lateral.converged
    np.testing.assert_allclose(
        result.from_rest.points.wrist, result.from_lateral.points.wrist, atol=2e-3
    )
    distance = float(
        np.linalg.norm(result.from_rest.points.elbow - result.from_lateral.points.elbow)
    )
    assert result.elbow_distance_m == pytest.approx(distance)
    assert result.finding.holds == (distance > 0.020)
    assert distance > 0.020  # the target was chosen so that the start matters


def test_steering_wheel_sequence(body: ArmBody, limits: JointLimits) -> None:
    sequence = run_steering_wheel(body, limits)
    assert len(sequence.results) == len(WHEEL_TURNS_DEG)
    assert sequence.joints_rad.shape == (len(WHEEL_TURNS_DEG), len(JOINT_NAMES))
    assert sequence.results[0].converged
    elbows = np.array([r.points.elbow for r in sequence.results])
    steps = np.linalg.norm(np.diff(elbows, axis=0), axis=1)
    assert sequence.max_elbow_step_m == pytest.approx(float(steps.max()))
    assert sequence.finding.holds == (steps.max() <= 2.5 * np.median(steps))
    assert all(r.converged for r in sequence.results)  # the comfortable grip is feasible all turn
    # The hand stays on the rim: every wrist target is the wheel's, reached.
    assert max(r.position_error_m for r in sequence.results) < 1e-3
